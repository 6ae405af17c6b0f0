"""Replay buffer in preallocated contiguous arrays, next observations not stored twice.

Transitions from the ``n_envs`` copies are written one row per iteration into time-major rings
``[rows, n_envs, n_agents, dim]``. The next observation of slot ``(t, e)`` is the observation of
slot ``(t + 1, e)``, except at an episode end: after a *termination* no next observation is
needed (the target does not bootstrap, Eq. 7), and after a *truncation* the final observation is
kept in a small side table, since slot ``(t + 1, e)`` holds the first observation of the next
episode. The newest row is never sampled: its successor is not written yet.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch


class Batch(NamedTuple):
    """A sampled minibatch, ``B`` transitions, ``N`` agents."""

    obs: torch.Tensor       # [B, N, obs_dim] float32
    act: torch.Tensor       # [B, N, act_dim] float32
    rew: torch.Tensor       # [B, N] float32, each agent's own reward
    next_obs: torch.Tensor  # [B, N, obs_dim] float32 (arbitrary where done == 1)
    done: torch.Tensor      # [B] float32, 1 where the episode terminated (not truncated)


class ReplayBuffer:
    def __init__(self, capacity: int, n_envs: int, n_agents: int, obs_dim: int, act_dim: int,
                 float16_obs: bool = False):
        self.n_envs = n_envs
        self.rows = max(2, -(-capacity // n_envs))  # ceil; 2 rows at least so one is samplable
        obs_dtype = np.float16 if float16_obs else np.float32
        self.obs = np.zeros((self.rows, n_envs, n_agents, obs_dim), obs_dtype)
        self.act = np.zeros((self.rows, n_envs, n_agents, act_dim), np.float32)
        self.rew = np.zeros((self.rows, n_envs, n_agents), np.float32)
        self.term = np.zeros((self.rows, n_envs), bool)
        self.trunc = np.zeros((self.rows, n_envs), bool)
        self.side_ref = np.zeros((self.rows, n_envs), np.int32)
        # Side table of final observations at truncations; it grows only as truncations occur,
        # so its memory follows the number of episodes, not the capacity.
        self.side_obs = np.zeros((0, n_agents, obs_dim), obs_dtype)
        self.side_next = 0
        self.side_max = self.rows * n_envs
        self.head = 0   # next row to write
        self.size = 0   # rows written, at most self.rows
        # per-agent sums of the stored rewards and their squares, for reward_moments()
        self.rew_sum = np.zeros(n_agents)
        self.rew_sq = np.zeros(n_agents)

    @staticmethod
    def bytes_per_transition(n_agents: int, obs_dim: int, act_dim: int, float16_obs: bool = False) -> int:
        """Memory of one stored transition (obs, act, reward, flags, side reference)."""
        return n_agents * (obs_dim * (2 if float16_obs else 4) + act_dim * 4 + 4) + 2 + 4

    def __len__(self) -> int:
        """Transitions that can be sampled now."""
        return max(0, self.size - 1) * self.n_envs

    def add(self, obs, act, rew, terminated, truncated, final_obs) -> None:
        """Store one iteration: ``obs`` / ``final_obs`` ``[E, N, obs_dim]``, ``act`` ``[E, N, A]``,
        ``rew`` ``[E, N]``, flags ``[E]``. ``final_obs`` is read only where ``truncated``."""
        t = self.head
        if self.size == self.rows:  # the oldest row leaves the buffer
            self.rew_sum -= self.rew[t].sum(0, dtype=np.float64)
            self.rew_sq -= np.square(self.rew[t], dtype=np.float64).sum(0)
        self.rew_sum += np.sum(rew, 0, dtype=np.float64)
        self.rew_sq += np.square(rew, dtype=np.float64).sum(0)
        self.obs[t] = obs
        self.act[t] = act
        self.rew[t] = rew
        self.term[t] = terminated
        self.trunc[t] = truncated & ~terminated
        for e in np.flatnonzero(self.trunc[t]):  # one per finished episode, not per step
            self.side_ref[t, e] = self._store_final(final_obs[e])
        self.head = (t + 1) % self.rows
        self.size = min(self.size + 1, self.rows)

    def _store_final(self, final_obs) -> int:
        # With one slot per transition the table never wraps onto a live entry: a truncation
        # happens at most once per slot, so its oldest entry is older than the whole ring.
        if self.side_next == len(self.side_obs) and len(self.side_obs) < self.side_max:
            grow = min(max(16, 2 * len(self.side_obs)), self.side_max)
            self.side_obs = np.concatenate([self.side_obs, np.zeros((grow - len(self.side_obs),
                                            *self.side_obs.shape[1:]), self.side_obs.dtype)])
        i = self.side_next % len(self.side_obs)
        self.side_obs[i] = final_obs
        self.side_next = i + 1
        return i

    def sample(self, batch_size: int, rng: np.random.Generator, device: torch.device | str = "cpu") -> Batch:
        if len(self) == 0:
            raise ValueError("the replay buffer has no complete transition yet")
        # Row k steps back from the newest row (k >= 1: the newest has no successor yet).
        k = rng.integers(1, self.size, size=batch_size)
        t = (self.head - 1 - k) % self.rows
        e = rng.integers(0, self.n_envs, size=batch_size)
        t1 = (t + 1) % self.rows
        next_obs = self.obs[t1, e]
        tr = self.trunc[t, e]
        if tr.any():
            next_obs[tr] = self.side_obs[self.side_ref[t[tr], e[tr]]]
        to = lambda a: torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32)).to(device)
        return Batch(to(self.obs[t, e]), to(self.act[t, e]), to(self.rew[t, e]), to(next_obs),
                     to(self.term[t, e]))

    _RINGS = ("obs", "act", "rew", "term", "trunc", "side_ref")

    def reward_moments(self, device: torch.device | str = "cpu") -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and std ``[n_agents]`` of every reward stored now, per agent: the authors' reward
        normalisation (``reward_norm_mode: buffer``), kept as running sums instead of a pass over
        the whole buffer at every update."""
        count = max(self.size * self.n_envs, 1)
        mean = self.rew_sum / count
        std = np.sqrt(np.maximum(self.rew_sq / count - mean * mean, 0.0))
        to = lambda a: torch.as_tensor(a, dtype=torch.float32).to(device)
        return to(mean), to(std)

    def nbytes(self) -> int:
        """Memory held, the preallocated rings included."""
        arrays = [getattr(self, k) for k in self._RINGS] + [self.side_obs]
        return sum(a.nbytes for a in arrays)

    def _rings_nbytes(self, rows: int) -> int:
        return sum(getattr(self, k)[:rows].nbytes for k in self._RINGS)

    def nbytes_at(self, env_steps: int) -> int:
        """What :meth:`filled_nbytes` will be after ``env_steps`` steps (the side table aside)."""
        return self._rings_nbytes(min(self.rows, -(-env_steps // self.n_envs)))

    def filled_nbytes(self) -> int:
        """What :meth:`state_dict` holds: the rows written so far and the side table."""
        return self._rings_nbytes(self.size) + self.side_obs.nbytes

    def state_dict(self) -> dict:
        """The ``size`` rows written so far, not the empty rest of the rings: until the ring
        wraps, rows ``size..`` are zeros that nothing reads (sampling draws from the written
        rows only). The side table is whole: it grows with the episodes, not the capacity."""
        arrays = {k: torch.from_numpy(np.ascontiguousarray(getattr(self, k)[: self.size])) for k in self._RINGS}
        return {**arrays, "side_obs": torch.from_numpy(self.side_obs.copy()), "head": self.head, "size": self.size,
                "side_next": self.side_next}

    def load_state_dict(self, state: dict) -> None:
        size = int(state["size"])
        for k in self._RINGS:
            src, dst = state[k].numpy(), getattr(self, k)
            if src.shape[1:] != dst.shape[1:] or len(src) != size or size > len(dst):
                raise ValueError(f"replay buffer '{k}' has shape {tuple(src.shape)}, "
                                 f"this config needs up to {dst.shape}")
            dst[:size] = src
            dst[size:] = 0
        self.side_obs = state["side_obs"].numpy().copy()
        self.head, self.size, self.side_next = int(state["head"]), size, int(state["side_next"])
        stored = self.rew[:self.size].astype(np.float64)  # rows 0..size-1 are the written ones
        self.rew_sum = stored.sum((0, 1))
        self.rew_sq = np.square(stored).sum((0, 1))
