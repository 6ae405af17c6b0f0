"""Multi-Walker (Sec. 4.1): PettingZoo's ``multiwalker_v9`` behind an adapter.

The adapter fixes what the paper's setting needs and PettingZoo does differently: reaching
``max_cycles`` is reported by PettingZoo as a *termination*; here it is a *truncation*, so the
critic bootstraps at the time limit (Eq. 7). It can append a one-hot agent id to each walker's
observation, as the first author's configuration did.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from pettingzoo.utils.wrappers import BaseParallelWrapper

from fle.config import F
from fle.envs.pettingzoo_adapter import PettingZooVec
from fle.envs.registry import EnvError, EnvSpec, register_env

# Smallest non-degenerate terrain per walker count, measured on PettingZoo 1.27: shorter
# terrains start the package past the finish line and every episode lasts one step.
MIN_TERRAIN = {1: 25, 2: 25, 3: 30, 4: 40}


@dataclass
class MultiWalkerSettings:
    position_noise: float = F(1e-3, "Noise on the walkers' initial positions.", min=0.0)
    angle_noise: float = F(1e-3, "Noise on the walkers' initial angles.", min=0.0)
    forward_reward: float = F(1.0, "Reward for moving the package forward (paper: +1).")
    terminate_reward: float = F(-100.0, "Reward to every walker when the package drops or a walker falls (paper: -100).")
    fall_reward: float = F(-10.0, "Extra reward to a walker that falls.")
    shared_reward: bool = F(True, "Every walker gets the team mean reward (paper: false, local rewards).")
    terminate_on_fall: bool = F(True, "One walker falling ends the episode for all.")
    remove_on_fall: bool = F(True, "A fallen walker is removed (only without terminate_on_fall).")
    terrain_length: int = F(200, "Terrain length in terrain steps; 'auto' rule in the paper preset.", min=1)
    max_cycles: int = F(500, "Steps per episode; reaching it is a truncation.", min=1)
    agent_id: bool = F(False, "Append a one-hot agent id to each observation (paper preset: true).")


def paper_preset(n_agents: int) -> dict:
    """The first author's configuration (see docs/environments.md for every deviation)."""
    return {
        "shared_reward": False, "forward_reward": 1.0, "terminate_reward": -100.0,
        "fall_reward": -100.0, "terminate_on_fall": True, "position_noise": 0.0, "angle_noise": 0.0,
        "agent_id": True, "max_cycles": 300,
        # MADRL's rule int(700 * n / 8): the paper's "20" is degenerate in PettingZoo's units.
        "terrain_length": max(int(700 * n_agents / 8), MIN_TERRAIN.get(n_agents, 40)),
    }


class MultiWalkerAdapter(BaseParallelWrapper):
    """Time limit as truncation, optional one-hot id. A PettingZoo ParallelEnv itself."""

    def __init__(self, env, agent_id: bool):
        super().__init__(env)
        self._agent_id = agent_id
        self._ids = {a: np.eye(len(env.possible_agents), dtype=np.float32)[i]
                     for i, a in enumerate(env.possible_agents)}

        self._spaces = {a: self._space(a) for a in env.possible_agents}

    def _space(self, agent):
        space = self.env.observation_space(agent)
        if not self._agent_id:
            return space
        n = len(self.possible_agents)
        low = np.concatenate([space.low, np.zeros(n, np.float32)])
        high = np.concatenate([space.high, np.ones(n, np.float32)])
        return spaces.Box(low, high, dtype=np.float32)

    def observation_space(self, agent):
        return self._spaces[agent]

    def _obs(self, obs: dict) -> dict:
        if not self._agent_id:
            return obs
        return {a: np.concatenate([o, self._ids[a]]).astype(np.float32) for a, o in obs.items()}

    def reset(self, seed=None, options=None):
        obs, infos = self.env.reset(seed=seed, options=options)
        return self._obs(obs), infos

    def step(self, actions):
        obs, rew, term, trunc, infos = self.env.step(actions)
        base = self.env.unwrapped.env
        if base.frames >= base.max_cycles and not all(base.last_dones):
            # PettingZoo marks the time limit as a termination; it is a truncation.
            trunc = {a: True for a in term}
            term = {a: False for a in term}
        return self._obs(obs), {a: float(r) for a, r in rew.items()}, term, trunc, infos

    def state(self):
        return self.env.state()


class MultiWalkerVec(PettingZooVec):
    """Multi-Walker copies stepped through PettingZoo's simulation object itself
    (``multiwalker_base.MultiWalkerEnv``, the ``env`` inside its AEC ``raw_env``), with the same
    calls in the same order as the ParallelEnv path makes: each walker's ``step(action, i,
    is_last)``, then the last rewards, dones and observations. Why: the AEC-to-parallel
    conversion, its wrappers and their per-attribute lookups were about 40% of a step here
    (profiled); training collects millions of steps. Resets still go through the ParallelEnv,
    and tests/test_multiwalker.py checks that both paths give identical episodes (time limits,
    falls and the agent id included)."""

    def __init__(self, settings: MultiWalkerSettings, n_agents: int, n_envs: int, seed: int | None,
                 first_index: int = 0):
        super().__init__(lambda: make_multiwalker(settings, n_agents), n_envs, seed, first_index)
        self._sims = [env.unwrapped.env for env in self.envs]
        self._ids = np.eye(n_agents, dtype=np.float32) if settings.agent_id else None

    def _step_one(self, k: int, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, bool]:
        sim, n = self._sims[k], self.n_agents
        for i in range(n):
            sim.step(action[i], i, i == n - 1)
        obs = np.asarray(sim.last_obs, np.float32).reshape(n, -1)
        if self._ids is not None:
            obs = np.concatenate([obs, self._ids], 1)
        rew = np.asarray(sim.last_rewards, np.float64).astype(np.float32)
        if sim.frames >= sim.max_cycles and not all(sim.last_dones):
            return obs, rew, False, True  # the time limit: a truncation (see MultiWalkerAdapter)
        return obs, rew, any(sim.last_dones), False


def make_multiwalker(settings: MultiWalkerSettings, n_agents: int) -> MultiWalkerAdapter:
    import pettingzoo

    if settings.terrain_length < MIN_TERRAIN.get(n_agents, 40):
        raise EnvError(
            f"env.terrain_length: {settings.terrain_length} is degenerate for {n_agents} walkers (the package "
            f"starts past the finish); use at least {MIN_TERRAIN.get(n_agents, 40)}"
        )
    kwargs = {k: getattr(settings, k) for k in settings.__dataclass_fields__ if k != "agent_id"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = pettingzoo.make("parallel", "sisl/multiwalker-v9", n_walkers=n_agents,
                              render_mode="rgb_array", **kwargs)
    return MultiWalkerAdapter(env, settings.agent_id)


register_env(EnvSpec(
    name="multiwalker",
    description="PettingZoo SISL Multi-Walker (Box2D): walkers carry a package over terrain (Sec. 4.1)",
    settings=MultiWalkerSettings,
    make_vec=MultiWalkerVec,
    make_parallel=make_multiwalker,
    min_agents=2, max_agents=None,
    presets={"paper": paper_preset},
))
