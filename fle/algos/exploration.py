"""The exploration processes, and what they add to the policy's action while collecting.

The baselines explore with Ornstein-Uhlenbeck action noise (:class:`OUNoise`, Sec. 4.2); FLE with
no action noise, through eps of its latent z_g (Eq. 5), drawn afresh at every step or from a
:class:`LatentNoise` that holds over time. :class:`ExploreStats` measures either the same way.
"""

from __future__ import annotations

import math

import numpy as np
import torch


class OUNoise:
    """Ornstein-Uhlenbeck exploration noise, one process per env, agent and action dimension
    (dt = 1): x <- x - theta * x + sigma * N(0, 1).

    ``corr`` > 0 (``ou_corr``) shares it across agents: every agent's noise is
    sqrt(1 - corr) x_i + sqrt(corr) c, with c one more process per env copy and action dimension,
    seen by all agents. Each agent's noise is then the same OU process as without sharing (a sum of
    independent OU processes with one theta is one, its variances adding up) and two agents'
    noises correlate by ``corr``; 1 broadcasts one process to the whole team. Agents share an action
    space here (``[n_envs, N, act_dim]``), so component k means the same for every agent.

    ``sigma_end`` (``ou_sigma_end``) anneals sigma linearly to it over ``anneal_steps`` env steps
    (each ``sample`` is one step of every copy, ``shape[0]`` env steps), as BenchMARL's MADDPG
    anneals its Gaussian noise; with theta = 1 the process is that white noise, sigma * N(0, 1)."""

    def __init__(self, shape, theta: float, sigma: float, rng: np.random.Generator, corr: float = 0.0,
                 sigma_end: float | None = None, anneal_steps: int = 0):
        self.theta, self.sigma0, self.rng, self.corr = theta, sigma, rng, corr
        self.sigma_end, self.anneal_steps = sigma_end, anneal_steps
        self.steps = 0  # env steps sampled so far (the annealing's clock)
        self.x = np.zeros(shape, np.float32)
        # drawn only when shared, so that ou_corr = 0 keeps the generator's stream as it was
        self.shared = np.zeros((shape[0], 1, shape[2]), np.float32) if corr > 0 else None

    @property
    def sigma(self) -> float:
        if self.sigma_end is None:
            return self.sigma0
        done = min(self.steps / self.anneal_steps, 1.0) if self.anneal_steps > 0 else 1.0
        return self.sigma0 + (self.sigma_end - self.sigma0) * done

    def sample(self) -> np.ndarray:
        sigma = self.sigma
        self.steps += self.x.shape[0]
        self.x += -self.theta * self.x + sigma * self.rng.standard_normal(self.x.shape, np.float32)
        if self.shared is None:
            return self.x
        self.shared += -self.theta * self.shared + sigma * self.rng.standard_normal(self.shared.shape, np.float32)
        return np.float32(math.sqrt(1.0 - self.corr)) * self.x + np.float32(math.sqrt(self.corr)) * self.shared

    def reset(self, mask: np.ndarray) -> None:
        self.x[mask] = 0.0
        if self.shared is not None:
            self.shared[mask] = 0.0

    def state_dict(self) -> dict:
        shared = {"shared": torch.from_numpy(self.shared.copy())} if self.shared is not None else {}
        return {"x": torch.from_numpy(self.x.copy()), "steps": self.steps, **shared}

    def load_state_dict(self, s: dict) -> None:
        self.x[...] = s["x"].numpy()
        self.steps = int(s.get("steps", 0))  # a checkpoint from before annealing: constant sigma
        if self.shared is not None:
            self.shared[...] = s["shared"].numpy()


# The metrics.csv columns of ExploreStats: every algorithm's, whatever its log_columns (training.metric_columns)
EXPLORE_COLUMNS = ("explore/action_std", "explore/corr")


class ExploreStats:
    """What exploration adds to the policy's action while collecting (the clipped OU noise of
    the baselines; for FLE the action at the sampled z_g minus the action at z_g = mu), over
    the steps and env copies since the last log row:

    - ``explore/action_std``: its std per agent and action dimension, averaged;
    - ``explore/corr``: the correlation of two agents' additions in the same action dimension,
      averaged over agent pairs and dimensions (1: the team explores as one; 0: each agent alone;
      NaN with one agent or no exploration)."""

    def __init__(self):
        self.count, self.total, self.squares, self.cross = 0, 0.0, 0.0, 0.0

    def add(self, added: np.ndarray) -> None:
        """``added`` ``[n_envs, N, act_dim]``."""
        self.count += added.shape[0]
        self.total = self.total + added.sum(0, dtype=np.float64)
        self.squares = self.squares + np.square(added, dtype=np.float64).sum(0)
        d = added.astype(np.float64)
        self.cross = self.cross + np.einsum("eia,eja->ija", d, d)  # [N, N, act_dim]

    def std(self) -> float:
        if self.count == 0:
            return math.nan
        mean = self.total / self.count
        return float(np.sqrt(np.maximum(self.squares / self.count - mean * mean, 0.0)).mean())

    def corr(self) -> float:
        if self.count == 0 or np.ndim(self.cross) < 3 or self.cross.shape[0] < 2:
            return math.nan
        mean = self.total / self.count                                        # [N, A]
        cov = self.cross / self.count - mean[:, None, :] * mean[None, :, :]    # [N, N, A]
        var = np.maximum(np.diagonal(cov).T, 0.0)                              # [N, A]
        i, j = np.triu_indices(mean.shape[0], 1)
        denom = np.sqrt(var[i] * var[j])
        valid = denom > 1e-12
        return float((cov[i, j][valid] / denom[valid]).mean()) if valid.any() else math.nan

    def clear(self) -> None:
        self.__init__()

    def state_dict(self) -> dict:
        return {"count": self.count, "total": torch.as_tensor(self.total), "squares": torch.as_tensor(self.squares),
                "cross": torch.as_tensor(self.cross)}

    def load_state_dict(self, s: dict) -> None:
        self.count, self.total, self.squares = s["count"], s["total"].numpy(), s["squares"].numpy()
        # a checkpoint from before explore/corr: the row it continues has no correlation
        self.cross = s["cross"].numpy() if "cross" in s else 0.0


def with_noise(act: np.ndarray, noise: OUNoise) -> np.ndarray:
    """The action collected: the policy's plus one step of the OU process, clipped to the action box."""
    return np.clip(act + noise.sample(), -1.0, 1.0)


class LatentNoise:
    """eps of Eq. 5 when collecting, one process per env copy ``[n_envs, 1 or N, latent_dim]``, that
    holds over time instead of being drawn afresh at every step (Algorithm 1):

    - ``corr`` > 0: AR(1), eps_t = corr * eps_{t-1} + sqrt(1 - corr^2) * xi_t, xi_t ~ N(0, I), and
      eps_0 ~ N(0, I) at an episode start: N(0, I) at every step, lag-k correlation corr^k.
    - else eps drawn at an episode start and every ``hold`` steps, held in between; ``hold`` 0
      holds it for the whole episode (MAVEN's committed exploration, Mahajan et al. 2019).

    Draws come from torch's generator, as the white latent's do. The replay stores no latent: the
    updates still draw a fresh z_g for every sampled state."""

    def __init__(self, shape, corr: float, hold: int, device):
        self.corr, self.hold = corr, hold
        self.eps = torch.zeros(shape, device=device)
        self.age = torch.zeros(shape[0], dtype=torch.long, device=device)  # steps since the episode start
        self.start = torch.ones(shape[0], dtype=torch.bool, device=device)

    def sample(self) -> torch.Tensor:
        xi = torch.randn(self.eps.shape, device=self.eps.device)
        if self.corr > 0:
            new = self.corr * self.eps + math.sqrt(1.0 - self.corr ** 2) * xi
            redraw = self.start
        else:
            new = self.eps
            redraw = self.start | (self.age % self.hold == 0) if self.hold > 0 else self.start
        self.eps = torch.where(redraw.view(-1, 1, 1), xi, new)
        self.age += 1
        self.start[:] = False
        return self.eps

    def reset(self, mask: np.ndarray) -> None:
        """Episodes that ended in the copies ``mask``: their next eps starts afresh."""
        m = torch.as_tensor(mask, device=self.start.device)
        self.start[m] = True
        self.age[m] = 0

    def state_dict(self) -> dict:
        return {"eps": self.eps.cpu(), "age": self.age.cpu(), "start": self.start.cpu()}

    def load_state_dict(self, s: dict) -> None:
        self.eps = s["eps"].to(self.eps.device)
        self.age = s["age"].to(self.age.device)
        self.start = s["start"].to(self.start.device)
