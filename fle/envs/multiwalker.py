"""Multi-Walker (Sec. 4.1): PettingZoo's SISL Multi-Walker behind an adapter.

PettingZoo 1.28 ships ``multiwalker_v10`` and no ``multiwalker_v9``; older releases ship v9 only.
:func:`multiwalker_release` picks the one installed. The two differ in one thing the paper's
setting needs: reaching ``max_cycles`` must be a *truncation*, so that the critic bootstraps at
the time limit (Eq. 7). v10 reports it so; v9 reports a *termination*, which the adapter then
rewrites, and only then. The adapter can also append a one-hot agent id to each walker's
observation, as the first author's configuration did.

The reward is PettingZoo's by default. Two settings turn it into the first author's (their
``envs/multi_walker.py`` in ``ShawnLue/MA_Control``): ``progress_reward``, each walker's own
forward progress in its reward, and ``fall_penalty``, who pays for a fall. :class:`RewardTerms`
computes what they change from the simulation's Box2D bodies after each step and adds it to
PettingZoo's reward; with both at their defaults it is not built and PettingZoo's reward passes
through untouched.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
from gymnasium import spaces
from pettingzoo.utils.wrappers import BaseParallelWrapper

from fle.fields import F
from fle.envs.pettingzoo_adapter import PettingZooVec
from fle.envs.spec import EnvError, EnvSpec, register_env
from fle.versions import MINIMUM, DependencyError, installed, require

# Smallest non-degenerate terrain per walker count, measured on PettingZoo 1.27: shorter
# terrains start the package past the finish line and every episode lasts one step.
MIN_TERRAIN = {1: 25, 2: 25, 3: 30, 4: 40}

# Box2D units per reward point of forward progress: PettingZoo's package term is
# forward_reward * 130 * x / SCALE (multiwalker_base.py, SCALE = 30), the author's walker term
# 130 * x / SCALE; progress_reward weighs a walker's progress in the same unit.
PROGRESS_PER_X = 130 / 30.0


@dataclass(frozen=True)
class MultiWalkerRelease:
    """The Multi-Walker version that the installed PettingZoo release ships."""

    name: str
    """Its name, ``multiwalker_v9`` or ``multiwalker_v10`` (the environment's own metadata)."""
    reports_time_limit_as_truncation: bool
    """False for v9: reaching ``max_cycles`` comes out as a termination and is rewritten."""


def multiwalker_release(name: str | None = None) -> MultiWalkerRelease:
    """The release installed, read from the environment's metadata, or the one ``name``d
    (tests of the release that is not installed). v10 and later report the time limit as a
    truncation (PettingZoo 1.28's changelog); v9 and earlier as a termination."""
    if name is None:
        name = _multiwalker_module().raw_env.metadata["name"]
    version = int(name.rpartition("_v")[2])
    return MultiWalkerRelease(name, reports_time_limit_as_truncation=version >= 10)


@dataclass
class MultiWalkerSettings:
    position_noise: float = F(1e-3, "Noise on the walkers' initial positions.", min=0.0)
    angle_noise: float = F(1e-3, "Noise on the walkers' initial angles.", min=0.0)
    forward_reward: float = F(1.0, "Weight of the package's progress, forward_reward * 130 * dx / 30 to every "
                                   "walker per step (paper: +1; first author's config: 10).")
    progress_reward: float = F(0.0, "Weight of each walker's own progress in its own reward, progress_reward * 130 * "
                                    "dx / 30 per step of its hull (PettingZoo: 0; first author: 1). Needs "
                                    "remove_on_fall false.", min=0.0)
    fall_penalty: Literal["team", "faller"] = F(
        "team", "Who pays for a fall: 'team' (PettingZoo) fall_reward to the walker that fell and terminate_reward "
                "to every walker (to the fallen one alone without terminate_on_fall); 'faller' (first author) "
                "fall_reward to the walker that fell, nothing else. A package drop costs every walker "
                "terminate_reward in both.")
    terminate_reward: float = F(-100.0, "Reward to every walker when the package drops, and for a fall as "
                                        "fall_penalty says (paper: -100).")
    fall_reward: float = F(-10.0, "Reward to a walker that falls (first author: -100).")
    shared_reward: bool = F(True, "Every walker gets the team mean reward (paper: false, local rewards).")
    terminate_on_fall: bool = F(True, "One walker falling ends the episode for all.")
    remove_on_fall: bool = F(True, "A fallen walker's body is removed (PettingZoo does so with terminate_on_fall "
                                   "too, after the step's reward).")
    terrain_length: int = F(200, "Terrain length in terrain steps; 'auto' rule in the paper preset.", min=1)
    max_cycles: int = F(500, "Steps per episode; reaching it is a truncation.", min=1)
    agent_id: bool = F(False, "Append a one-hot agent id to each observation (paper preset: true).")


def paper_preset(n_agents: int) -> dict:
    """The paper's setting with the first author's reward (``config_walker.yaml`` and
    ``envs/multi_walker.py``); docs/environments.md gives each value's source and every deviation."""
    return {
        "shared_reward": False, "forward_reward": 10.0, "progress_reward": 1.0, "fall_penalty": "faller",
        "terminate_reward": -100.0, "fall_reward": -100.0, "terminate_on_fall": True,
        # The author's env never removes a walker; the fall ends the episode anyway, and the body
        # stays readable for the fallen walker's progress on that step.
        "remove_on_fall": False,
        "position_noise": 0.0, "angle_noise": 0.0, "agent_id": True, "max_cycles": 300,
        # MADRL's rule int(700 * n / 8): the paper's "20" is degenerate in PettingZoo's units.
        "terrain_length": max(int(700 * n_agents / 8), MIN_TERRAIN.get(n_agents, 40)),
    }


class RewardTerms:
    """What ``progress_reward`` and ``fall_penalty`` change in PettingZoo's reward, per walker and
    step, read from the simulation (``MultiWalkerEnv``) after its step; :meth:`reset` after each
    of its resets. PettingZoo's own terms (the package's progress, each walker's hull-angle
    change, fall_reward, terminate_reward) stay as it computes them; the same sharing
    (``shared_reward``) is applied to what is added, so the sum is the reward of the settings."""

    def __init__(self, settings: MultiWalkerSettings):
        self.progress_reward = settings.progress_reward
        self.faller_pays = settings.fall_penalty == "faller"
        self._x = None

    @staticmethod
    def wanted(settings: MultiWalkerSettings) -> bool:
        return settings.progress_reward != 0.0 or settings.fall_penalty != "team"

    def reset(self, sim) -> None:
        self._x = self._hull_x(sim)

    def after_step(self, sim) -> np.ndarray:
        x = self._hull_x(sim)
        added = self.progress_reward * PROGRESS_PER_X * (x - self._x)
        self._x = x  # the next step's progress starts here
        if self.faller_pays:
            added = added - self._charged_for_falls(sim)
        return added.mean() * (1.0 - sim.local_ratio) + added * sim.local_ratio  # PettingZoo's sharing

    def _hull_x(self, sim) -> np.ndarray:
        if self.progress_reward == 0.0:
            return np.zeros(sim.n_walkers)
        return np.array([w.hull.position.x for w in sim.walkers])

    @staticmethod
    def _charged_for_falls(sim) -> np.ndarray:
        """The terminate_reward that PettingZoo charged this step for falls, not for a drop
        (``multiwalker_base.MultiWalkerEnv.scroll_subroutine``): to every walker when a fall ends
        the episode and the package did not drop too; to each fallen walker without
        terminate_on_fall."""
        fallen = np.asarray(sim.fallen_walkers, bool)
        if not sim.terminate_on_fall:
            return sim.terminate_reward * fallen.astype(np.float64)
        dropped = sim.game_over or sim.package.position.x < 0
        return np.full(sim.n_walkers, sim.terminate_reward if fallen.any() and not dropped else 0.0)


class MultiWalkerAdapter(BaseParallelWrapper):
    """Time limit as truncation, optional one-hot id, the settings' reward terms. A PettingZoo
    ParallelEnv itself.

    ``fix_time_limit`` (v9 only) rewrites the time limit into what v10 reports natively: every
    walker still in the game truncated, terminated only where its own episode ended on that step
    (a fall, the package dropped, the end of the terrain). ``reward_terms``, when given, are added
    to PettingZoo's rewards."""

    def __init__(self, env, agent_id: bool, fix_time_limit: bool, reward_terms: RewardTerms | None = None):
        super().__init__(env)
        self._agent_id = agent_id
        self._fix_time_limit = fix_time_limit
        self.reward_terms = reward_terms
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
        if self.reward_terms is not None:
            self.reward_terms.reset(self.env.unwrapped.env)
        return self._obs(obs), infos

    def step(self, actions):
        obs, rew, term, trunc, infos = self.env.step(actions)
        base = self.env.unwrapped.env
        index = self.env.unwrapped.agent_name_mapping
        if self.reward_terms is not None:
            added = self.reward_terms.after_step(base)
            rew = {a: r + added[index[a]] for a, r in rew.items()}
        if self._fix_time_limit and base.frames >= base.max_cycles:
            # v9 marks the time limit as a termination of every walker; it is a truncation.
            term = {a: bool(base.last_dones[index[a]]) for a in term}
            trunc = {a: True for a in term}
        return self._obs(obs), {a: float(r) for a, r in rew.items()}, term, trunc, infos

    def state(self):
        return self.env.state()


# PettingZoo's course (multiwalker_base.py): terrain steps of 14 / SCALE, the last TERRAIN_GRASS of
# them past the finish line.
TERRAIN_STEP, TERRAIN_GRASS = 14 / 30.0, 10


class MultiWalkerVec(PettingZooVec):
    """Multi-Walker copies stepped through PettingZoo's simulation object itself
    (``multiwalker_base.MultiWalkerEnv``, the ``env`` inside its AEC ``raw_env``), with the same
    calls in the same order as the ParallelEnv path makes: each walker's ``step(action, i,
    is_last)``, then the last rewards, dones and observations. Why: the AEC-to-parallel
    conversion, its wrappers and their per-attribute lookups were about 40% of a step here
    (profiled); training collects millions of steps. The simulation object is the same in v9 and
    v10, so this path needs no release check. Resets still go through the ParallelEnv, and
    tests/test_multiwalker.py checks that both paths give identical episodes (time limits,
    falls and the agent id included).

    Each finished episode's task statistics, whatever the reward: ``course``, the share of the
    course from the package's start to the finish line that the package travelled (1 at the
    finish, negative backwards), and whether it ended with a walker fallen (``fell``) or the
    package dropped (``dropped``)."""

    episode_stat_names = ("course", "fell", "dropped")

    def __init__(self, settings: MultiWalkerSettings, n_agents: int, n_envs: int, seed: int | None,
                 first_index: int = 0):
        super().__init__(lambda: make_multiwalker(settings, n_agents), n_envs, seed, first_index)
        self._sims = [env.unwrapped.env for env in self.envs]
        self._terms = [env.reward_terms for env in self.envs]  # reset by the adapter's reset
        self._ids = np.eye(n_agents, dtype=np.float32) if settings.agent_id else None
        self._ended = np.zeros((n_envs, len(self.episode_stat_names)), np.float32)

    def step(self, actions: np.ndarray):
        res = super().step(actions)
        res.episode_stats = {k: self._ended[:, j].copy() for j, k in enumerate(self.episode_stat_names)}
        return res

    def _episode_end(self, k: int) -> None:
        sim = self._sims[k]
        start = float(np.mean(sim.start_x))  # where PettingZoo places the package
        finish = (sim.terrain_length - TERRAIN_GRASS) * TERRAIN_STEP
        x = sim.package.position.x
        self._ended[k] = ((x - start) / (finish - start), float(np.any(sim.fallen_walkers)),
                          float(sim.game_over or x < 0))

    def _step_one(self, k: int, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, bool]:
        sim, n = self._sims[k], self.n_agents
        for i in range(n):
            sim.step(action[i], i, i == n - 1)
        obs = np.asarray(sim.last_obs, np.float32).reshape(n, -1)
        if self._ids is not None:
            obs = np.concatenate([obs, self._ids], 1)
        rew = np.asarray(sim.last_rewards, np.float64)
        if self._terms[k] is not None:
            rew = rew + self._terms[k].after_step(sim)
        rew = rew.astype(np.float32)
        if any(sim.last_dones):
            self._episode_end(k)
            return obs, rew, True, False  # a walker's own episode ended, at the time limit too
        truncated = sim.frames >= sim.max_cycles  # the time limit: a truncation
        if truncated:
            self._episode_end(k)
        return obs, rew, False, truncated


def _multiwalker_module():
    """The module behind both ``sisl/multiwalker-v9`` and ``-v10`` (PettingZoo 1.24.3 to 1.28):
    one code path, whatever the public module's version suffix."""
    require("pettingzoo", "env 'multiwalker'", "[sisl]")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from pettingzoo.sisl.multiwalker import multiwalker
    except ImportError as exc:  # Box2D or pygame, PettingZoo's [sisl] extra
        raise DependencyError(f"env 'multiwalker' needs PettingZoo's SISL extra ({exc.name or exc} is missing): "
                       f"pip install 'pettingzoo[sisl]>={MINIMUM['pettingzoo']}'") from None
    return multiwalker


def make_multiwalker(settings: MultiWalkerSettings, n_agents: int) -> MultiWalkerAdapter:
    release = multiwalker_release()
    if settings.terrain_length < MIN_TERRAIN.get(n_agents, 40):
        raise EnvError(
            f"env.terrain_length: {settings.terrain_length} is degenerate for {n_agents} walkers (the package "
            f"starts past the finish); use at least {MIN_TERRAIN.get(n_agents, 40)}"
        )
    if settings.progress_reward != 0.0 and settings.remove_on_fall:
        raise EnvError("env.progress_reward needs env.remove_on_fall=false: PettingZoo removes a fallen walker's "
                       "body before its progress on that step can be read")
    ours = ("agent_id", "progress_reward", "fall_penalty")
    kwargs = {k: getattr(settings, k) for k in settings.__dataclass_fields__ if k not in ours}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = _multiwalker_module().parallel_env(n_walkers=n_agents, render_mode="rgb_array", **kwargs)
    terms = RewardTerms(settings) if RewardTerms.wanted(settings) else None
    return MultiWalkerAdapter(env, settings.agent_id, fix_time_limit=not release.reports_time_limit_as_truncation,
                              reward_terms=terms)


register_env(EnvSpec(
    name="multiwalker",
    description="PettingZoo SISL Multi-Walker (Box2D): walkers carry a package over terrain (Sec. 4.1)",
    settings=MultiWalkerSettings,
    make_vec=MultiWalkerVec,
    make_parallel=make_multiwalker,
    min_agents=2, max_agents=None,
    presets={"paper": paper_preset},
    release=lambda: f"pettingzoo {installed('pettingzoo')} {multiwalker_release().name}",
))
