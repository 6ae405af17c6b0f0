"""Foreign (PettingZoo) environments stepped in worker processes.

The batch of ``n_envs`` copies is split into ``n_workers`` contiguous chunks; each worker holds a
:class:`~fle.envs.pettingzoo_adapter.PettingZooVec` of its chunk, built from the registry by name
(nothing unpicklable crosses the process boundary), and the main process sends one action array
per step and concatenates the replies. Copy k draws its seeds as copy k of an in-process batch
would, so results do not depend on the number of workers.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp

import numpy as np

from fle.envs.base import StepResult, VecEnv
from fle.envs.registry import get_env_spec
from fle.fields import coerce_fields


def _worker(conn, env_name: str, settings: dict, n_agents: int, n_envs: int, seed, first_index: int):
    spec = get_env_spec(env_name)
    s = settings if spec.settings is None else coerce_fields(spec.settings, settings)
    vec = spec.make_vec(s, n_agents, n_envs, seed, first_index=first_index)
    conn.send((vec.obs_dim, vec.act_dim, vec.possible_agents, tuple(vec.episode_stat_names)))
    while True:
        cmd, arg = conn.recv()
        if cmd == "step":
            r = vec.step(arg)
            conn.send((r.obs, r.reward, r.terminated, r.truncated, r.final_obs, r.episode_stats))
        elif cmd == "reset":
            conn.send(vec.reset(arg))
        elif cmd == "state":
            conn.send(vec.state_dict())
        elif cmd == "load":
            vec.load_state_dict(arg)
            conn.send(vec._obs.copy())
        elif cmd == "close":
            vec.close()
            conn.close()
            return


class SubprocVec(VecEnv):
    def __init__(self, env_name: str, settings, n_agents: int, n_envs: int, seed, n_workers: int):
        n_workers = max(1, min(n_workers, n_envs))
        bounds = np.linspace(0, n_envs, n_workers + 1).astype(int)
        self.chunks = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        plain = settings if isinstance(settings, dict) else dataclasses.asdict(settings)
        ctx = mp.get_context("spawn")  # no fork of a process that runs torch threads
        self.conns, self.procs = [], []
        for a, b in self.chunks:
            parent, child = ctx.Pipe()
            p = ctx.Process(target=_worker, args=(child, env_name, plain, n_agents, b - a, seed, a), daemon=True)
            p.start()
            child.close()
            self.conns.append(parent)
            self.procs.append(p)
        replies = [c.recv() for c in self.conns]
        self.obs_dim, self.act_dim, self._agents, self.episode_stat_names = replies[0]
        self.n_envs, self.n_agents = n_envs, n_agents

    @property
    def agent_ids(self) -> list[str]:
        return self._agents

    def reset(self, seed=None) -> np.ndarray:
        for c in self.conns:
            c.send(("reset", seed))
        return np.concatenate([c.recv() for c in self.conns])

    def step(self, actions: np.ndarray) -> StepResult:
        for c, (a, b) in zip(self.conns, self.chunks):
            c.send(("step", actions[a:b]))
        parts = [c.recv() for c in self.conns]  # workers step concurrently
        stats = {k: np.concatenate([p[5][k] for p in parts]) for k in self.episode_stat_names}
        return StepResult(*(np.concatenate([p[i] for p in parts]) for i in range(5)), episode_stats=stats)

    def state_dict(self) -> dict:
        for c in self.conns:
            c.send(("state", None))
        parts = [c.recv() for c in self.conns]
        return {"seeds": [s for p in parts for s in p["seeds"]],
                "episode_seed": [s for p in parts for s in p["episode_seed"]],
                "actions": [s for p in parts for s in p["actions"]]}

    def load_state_dict(self, state: dict) -> None:
        if len(state["seeds"]) != self.n_envs:
            raise ValueError(f"env state holds {len(state['seeds'])} copies, this batch has {self.n_envs}")
        for c, (a, b) in zip(self.conns, self.chunks):
            c.send(("load", {k: v[a:b] for k, v in state.items()}))
        for c in self.conns:
            c.recv()

    def close(self) -> None:
        for c in self.conns:
            try:
                c.send(("close", None))
            except (BrokenPipeError, OSError):
                pass
        for p in self.procs:
            p.join(timeout=5)
            if p.is_alive():
                p.terminate()
