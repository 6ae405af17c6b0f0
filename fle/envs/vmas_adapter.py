"""VMAS scenarios (``vmas:<scenario>``) behind the batched :class:`~fle.envs.base.VecEnv`
interface, VMAS's own batch kept: one ``vmas.make_env(scenario, num_envs=n_envs, ...)`` holds
every copy and each step is one batched VMAS step, no loop over copies.

Conventions:

- Actions in ``[-1, 1]`` are scaled to each agent's Box, ``[-u_range, u_range]`` for the
  physical part (read from the scenario's agents) and ``[0, 1]`` for a communication part.
- Rewards are each agent's own; VMAS's ``done`` is the termination; the horizon ``max_steps``
  (VMAS's own is unbounded) ends an episode as a truncation, unless it terminated in the same step.
- Finished copies are reset inside ``step`` through VMAS's per-copy ``reset_at`` (VMAS 1.5 has
  no reset of a subset of copies in one call): a loop over the copies that finished, not over
  the batch, and one batched ``reset`` when all finished at once (the usual case with a fixed
  horizon and no termination).
- VecEnv speaks NumPy: the simulation stays on ``env.device`` and each step's results (final
  and next observations, rewards, flags, statistics) are packed into one tensor and copied to
  the host once for the whole batch; the actions go the other way, one copy per step.
- Team statistics: each scalar ``info`` entry of the scenario (e.g. Balance's ``pos_rew`` and
  ``ground_rew``), averaged over the agents and summed over the episode.
- Random numbers: VMAS keeps one random state for all its environments in a process (a class
  attribute); each batch here keeps its own, swapped in around every VMAS call, so that an
  evaluation's environments do not move the training batch's stream. On CUDA the scenarios also
  draw from torch's global CUDA generator, which this does not isolate.
- Settings: ``env.max_steps`` and ``env.device`` are the adapter's; every other ``env.<key>`` is
  a keyword argument the scenario's ``make_world`` reads (found in its source), ``n_agents``
  excepted: that is ``--agents``.
- Checkpoints: VMAS has no state dict; the batch's state is every per-copy tensor (first axis
  ``n_envs``) that the environment, the scenario, the world and its entities hold as attributes
  (``_holders``), so that a resumed run continues bitwise. Python-level state a scenario keeps
  outside tensors would not be saved; the four scenarios of the tests keep none.

Agents whose observation or action sizes differ, or whose observations are dicts, are refused.
"""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import functools
import importlib
import inspect
import random
import textwrap
import warnings
from typing import Any

import numpy as np
import torch

from fle.envs.base import StepResult, VecEnv
from fle.envs.parallel_view import VecEnvParallelView
from fle.envs.spec import EnvError, EnvSpec
from fle.fields import F, did_you_mean
from fle.versions import installed, missing_extra

DEFAULT_MAX_STEPS = 100
"""The horizon when ``env.max_steps`` is not set: what BenchMARL's task configurations use (its
wheel.yaml and give_way.yaml: ``max_steps: 100``)."""

ADAPTER_SETTINGS = ("max_steps", "device")
"""The ``env.<key>`` settings of the adapter itself; every other key is the scenario's."""

_UNUSED_KWARGS = "passed but not used by the scenario"  # VMAS's warning for a key it did not read


def _vmas(name: str):
    try:
        import vmas
    except ImportError:
        raise missing_extra("vmas", "vmas", f"env '{name}'") from None
    return vmas


def scenario_names(name: str = "vmas:<scenario>") -> list[str]:
    vmas = _vmas(name)
    return sorted({*vmas.scenarios, *vmas.mpe_scenarios, *vmas.debug_scenarios})


@functools.lru_cache(maxsize=None)
def scenario_kwargs(scenario: str) -> dict[str, tuple[Any, str]]:
    """The keyword arguments the scenario's ``make_world`` reads, ``kwargs.pop("key", default)``
    or ``kwargs.get(...)``: key -> (default, the default's source text). A default that is not
    a literal (``torch.pi / 2``) is None here: then the scenario computes it."""
    _vmas(f"vmas:{scenario}")
    loader = importlib.import_module("vmas.scenarios")  # the package; ``vmas.scenarios`` is a list of names
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        module = loader.load(f"{scenario}.py")
    source = textwrap.dedent(inspect.getsource(module.Scenario.make_world))
    out: dict[str, tuple[Any, str]] = {}
    for node in ast.walk(ast.parse(source)):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr in ("pop", "get") and isinstance(node.func.value, ast.Name)
                and node.func.value.id == "kwargs" and node.args and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)):
            continue
        default, text = None, "none"
        if len(node.args) > 1:
            text = ast.get_source_segment(source, node.args[1]) or "?"
            try:
                default = ast.literal_eval(node.args[1])
            except ValueError:
                default = None
        out.setdefault(node.args[0].value, (default, text))
    return out


def settings_class(scenario: str) -> type:
    """The ``env.<key>`` settings of ``vmas:<scenario>``: the adapter's ``max_steps`` and
    ``device``, then the scenario's keyword arguments (``n_agents`` comes from ``--agents``).
    A float default types its field as a number; an integer one may be a count or a mass, so it
    takes any number; a non-literal default is None, meaning the scenario's own."""
    fields = [
        ("max_steps", int, F(DEFAULT_MAX_STEPS, "Steps per episode; the cut is a truncation (VMAS's own "
                             f"horizon is unbounded; default {DEFAULT_MAX_STEPS}).", min=1)),
        ("device", str, F("auto", "Where VMAS simulates the batch: auto (CUDA when present, else CPU: the "
                          "rule of the run's own `device`), cpu, cuda or cuda:N. The trainer reads NumPy, "
                          "so each step's results are copied to the host once.")),
    ]
    for key, (default, text) in scenario_kwargs(scenario).items():
        if key == "n_agents" or key in ADAPTER_SETTINGS:
            continue
        tp = type(default) if isinstance(default, (bool, str, float)) else Any  # int: checked in _scenario_kwargs
        doc = f"keyword argument '{key}' of VMAS scenario '{scenario}' (its default: {text})"
        fields.append((key, tp, F(default, doc)))
    return dataclasses.make_dataclass(f"Vmas_{scenario}_Settings", fields)


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except RuntimeError:
        raise EnvError(f"env.device: got {name!r}, expected auto, cpu, cuda or cuda:N") from None
    if device.type not in ("cpu", "cuda"):
        raise EnvError(f"env.device: got {name!r}, expected auto, cpu, cuda or cuda:N")
    if device.type == "cuda" and not torch.cuda.is_available():
        raise EnvError(f"env.device: '{name}' asked for, but no CUDA device is available; use auto or cpu")
    return device


def _scenario_kwargs(scenario: str, settings) -> dict[str, Any]:
    """The settings that are the scenario's keyword arguments, None (the scenario's own default)
    left out. A key whose default is an integer takes any number (a count or a mass: the
    scenario says which), but a number."""
    out = {}
    for key, (default, _) in scenario_kwargs(scenario).items():
        value = getattr(settings, key, None)
        if key in ADAPTER_SETTINGS or value is None:
            continue
        if isinstance(default, int) and not isinstance(default, bool) and (
                isinstance(value, bool) or not isinstance(value, (int, float))):
            raise EnvError(f"env.{key}: got {value!r}, expected a number (the scenario's default is {default})")
        out[key] = value
    return out


def make_env_kwargs(scenario: str, settings, n_agents: int) -> dict[str, Any]:
    """The keyword arguments of ``vmas.make_env(scenario, num_envs, seed, ...)`` for these
    settings: continuous actions, the horizon, terminated and truncated apart, the device, the
    scenario's settings and, where the scenario takes it, ``n_agents``."""
    kwargs = {"device": _device(settings.device), "continuous_actions": True, "max_steps": settings.max_steps,
              "terminated_truncated": True, **_scenario_kwargs(scenario, settings)}
    if "n_agents" in scenario_kwargs(scenario):
        kwargs["n_agents"] = n_agents
    return kwargs


def _stream(seed: int | None) -> list:
    """A fresh VMAS random state (torch CPU, NumPy legacy, Python), seeded from ``seed`` or the
    OS, in the layout of VMAS's ``Environment.vmas_random_state``."""
    s = int(np.random.SeedSequence(seed).generate_state(1)[0])
    return [torch.Generator().manual_seed(s).get_state(), np.random.RandomState(s).get_state(),
            random.Random(s).getstate()]


class VmasVec(VecEnv):
    """``n_envs`` copies of one VMAS scenario, simulated as one VMAS batch (module docstring).

    ``VmasVec(scenario, settings, n_agents, n_envs, seed)``; ``seed`` seeds VMAS's generators
    (``vmas.make_env(seed=...)``), ``reset(seed)`` reseeds them."""

    def __init__(self, scenario: str, settings, n_agents: int, n_envs: int = 1, seed: int | None = None):
        vmas = _vmas(f"vmas:{scenario}")
        from vmas.simulator.environment import Environment

        self.name = f"vmas:{scenario}"
        self._shared_stream = Environment.vmas_random_state
        self._rng = _stream(seed)
        kwargs = make_env_kwargs(scenario, settings, n_agents)
        self.device, self.max_steps = kwargs["device"], settings.max_steps
        self.n_envs = n_envs
        with self._own_stream(), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                self.env = vmas.make_env(scenario, num_envs=n_envs, seed=seed, **kwargs)
            except Exception as exc:  # a scenario rejecting its settings
                raise EnvError(f"'{self.name}' rejected its settings: {exc.__class__.__name__}: {exc}") from None
        unused = [str(w.message) for w in caught if _UNUSED_KWARGS in str(w.message)]
        if unused:
            raise EnvError(f"'{self.name}': {unused[0].split(' This will')[0]}")
        agents = self.env.agents
        if len(agents) != n_agents:
            raise EnvError(f"'{self.name}' has {len(agents)} agents{'' if 'n_agents' in kwargs else ' (fixed)'} but --agents is "
                           f"{n_agents}: use --agents {len(agents)}")
        self.n_agents = n_agents
        self._agent_ids = [a.name for a in agents]
        self._check_spaces()
        self.episode_stat_names = self._info_keys()
        self._stats = torch.zeros(n_envs, len(self.episode_stat_names), device=self.device)

    # -- VMAS's random state -------------------------------------------------------------------
    @contextlib.contextmanager
    def _own_stream(self):
        """Swap this batch's random state into VMAS's process-wide one for one call."""
        shared = self._shared_stream
        others = list(shared)
        shared[:] = self._rng
        try:
            yield
        finally:
            self._rng = list(shared)
            shared[:] = others

    # -- spaces ------------------------------------------------------------------------------
    def _check_spaces(self) -> None:
        # VMAS's spaces are Gym's (not Gymnasium's); the observations themselves say whether
        # they are flat: a tensor per agent, or a dict of them.
        env = self.env
        with self._own_stream():
            obs = env.get_from_scenario(get_observations=True, get_rewards=False, get_infos=False,
                                        get_dones=False)[0]
        if not all(isinstance(o, torch.Tensor) for o in obs):
            raise EnvError(f"'{self.name}' has dict observations: only flat (tensor) observations are supported")
        boxes = [env.get_agent_action_space(a) for a in env.agents]
        obs_dims = {int(np.prod(o.shape[1:])) for o in obs}
        act_dims = {int(b.shape[0]) for b in boxes}
        if len(obs_dims) != 1 or len(act_dims) != 1:
            raise EnvError(f"'{self.name}': agents have different observation or action sizes "
                           f"({sorted(obs_dims)}, {sorted(act_dims)}): not supported")
        self.obs_dim, self.act_dim = obs_dims.pop(), act_dims.pop()
        # [n_agents, act_dim]: a = mid + half * a_unit, so that [-1, 1] covers each agent's Box;
        # the physical part is [-u_range, u_range] (its mid 0, half u_range), a communication
        # part [0, 1].
        low = torch.as_tensor(np.stack([b.low for b in boxes]), dtype=torch.float32)
        high = torch.as_tensor(np.stack([b.high for b in boxes]), dtype=torch.float32)
        self._act_mid = ((low + high) / 2).to(self.device)
        self._act_half = ((high - low) / 2).to(self.device)

    def _info_keys(self) -> tuple[str, ...]:
        """The scenario's scalar ``info`` entries (per copy), read once at construction."""
        with self._own_stream():
            infos = self.env.get_from_scenario(get_observations=False, get_rewards=False, get_infos=True,
                                               get_dones=False)[0]
        first = infos[0] if infos else {}
        return tuple(k for k, v in first.items()
                     if isinstance(v, torch.Tensor) and v.numel() == self.n_envs)

    @property
    def agent_ids(self) -> list[str]:
        return self._agent_ids

    # -- the VecEnv interface ---------------------------------------------------------------
    def reset(self, seed: int | None = None) -> np.ndarray:
        with self._own_stream():
            obs = self.env.reset(seed=seed)
        self._stats.zero_()
        return torch.stack(obs, 1).cpu().numpy()

    def step(self, actions: np.ndarray) -> StepResult:
        e_n, n, d = self.n_envs, self.n_agents, self.obs_dim
        if np.shape(actions) != (e_n, n, self.act_dim):
            raise ValueError(f"actions must be [n_envs, n_agents, act_dim] = {(e_n, n, self.act_dim)}, "
                             f"got {np.shape(actions)}")
        unit = torch.as_tensor(actions, dtype=torch.float32).to(self.device).clamp(-1.0, 1.0)
        scaled = self._act_mid + self._act_half * unit
        with self._own_stream():
            obs, rew, terminated, truncated, infos = self.env.step(list(scaled.unbind(1)))
        final_obs = torch.stack(obs, 1)  # [n_envs, n_agents, obs_dim]
        reward = torch.stack([r.reshape(e_n) for r in rew], 1)
        truncated = truncated & ~terminated  # a terminal step is a termination, even at the horizon
        done = terminated | truncated
        if self.episode_stat_names:
            self._stats += torch.stack([torch.stack([i[k].reshape(e_n) for i in infos]).mean(0)
                                        for k in self.episode_stat_names], 1)
        next_obs = final_obs
        finished = done.nonzero().flatten().tolist()
        if finished:
            next_obs = torch.where(done[:, None, None], self._reset_copies(finished), final_obs)
        # one copy to the host for the whole batch
        packed = torch.cat([final_obs.reshape(e_n, -1), next_obs.reshape(e_n, -1), reward,
                            terminated[:, None].float(), truncated[:, None].float(), self._stats], 1).cpu().numpy()
        if finished:
            self._stats[done] = 0.0
        o = n * d
        stats = {k: packed[:, 2 * o + n + 2 + j] for j, k in enumerate(self.episode_stat_names)}
        return StepResult(obs=packed[:, o:2 * o].reshape(e_n, n, d), reward=packed[:, 2 * o:2 * o + n],
                          terminated=packed[:, 2 * o + n] > 0.5, truncated=packed[:, 2 * o + n + 1] > 0.5,
                          final_obs=packed[:, :o].reshape(e_n, n, d), episode_stats=stats)

    def _reset_copies(self, index: list[int]) -> torch.Tensor:
        """Reset copies ``index``; the observations of the whole batch afterwards."""
        with self._own_stream():
            if len(index) == self.n_envs:
                self.env.reset(return_observations=False)
            else:
                for i in index:
                    self.env.reset_at(i, return_observations=False)
            obs = self.env.get_from_scenario(get_observations=True, get_rewards=False, get_infos=False,
                                             get_dones=False)[0]
        return torch.stack(obs, 1)

    def state_dict(self) -> dict:
        """The batch's state, as tensors and numbers (checkpoints load ``weights_only``): every
        per-copy tensor (first axis ``n_envs``) held by the environment, the scenario, the world,
        its entities and their states and actions (module docstring), the episode statistics
        and the random state."""
        torch_state, (kind, keys, pos, has_gauss, gauss), (version, internal, py_gauss) = self._rng
        return {"tensors": {k: t.detach().cpu().clone() for k, t in self._state_tensors().items()},
                "stats": self._stats.cpu().clone(), "torch": torch_state.clone(),
                "numpy": {"kind": kind, "keys": torch.from_numpy(keys.astype(np.int64)), "pos": int(pos),
                          "has_gauss": int(has_gauss), "gauss": float(gauss)},
                "python": {"version": version, "internal": list(internal), "gauss": py_gauss}}

    def load_state_dict(self, state: dict) -> None:
        holders = self._holders()
        for key, saved in state["tensors"].items():
            label, attr = key.rsplit(".", 1)
            if label not in holders or tuple(saved.shape[:1]) != (self.n_envs,):
                raise ValueError(f"env state '{key}' does not fit this batch ({self.n_envs} copies of {self.name})")
            current = getattr(holders[label], attr, None)
            if isinstance(current, torch.Tensor) and current.shape == saved.shape:
                current.copy_(saved)  # in place: whatever else holds this tensor sees the change
            else:  # made at the first step (VMAS assigns these afresh each step)
                setattr(holders[label], attr, saved.to(self.device).clone())
        self._stats.copy_(state["stats"])
        n, p = state["numpy"], state["python"]
        self._rng = [state["torch"].clone(),
                     (n["kind"], n["keys"].numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["gauss"]),
                     (p["version"], tuple(p["internal"]), p["gauss"])]

    def _holders(self) -> dict[str, Any]:
        """The objects that hold the simulation's state: the environment (its step counter), the
        scenario (shaping terms, goals), the world, each entity and the objects it holds (its
        state, action, dynamics, a velocity controller's integral term)."""
        env, world = self.env, self.env.world
        holders = {"env": env, "scenario": env.scenario, "world": world}
        for i, entity in enumerate(world.entities):
            holders[f"entity{i}"] = entity
            for attr, value in vars(entity).items():
                if hasattr(value, "__dict__") and not isinstance(value, (torch.Tensor, type)) and not callable(value):
                    holders[f"entity{i}.{attr}"] = value
        return holders

    def _state_tensors(self) -> dict[str, torch.Tensor]:
        """``holder.attribute`` -> every per-copy tensor (first axis the batch) of the holders."""
        return {f"{label}.{attr}": value for label, obj in self._holders().items() for attr, value in vars(obj).items()
                if isinstance(value, torch.Tensor) and value.dim() > 0 and value.shape[0] == self.n_envs}

    def render(self, index: int = 0) -> np.ndarray:
        try:
            frame = self.env.render(mode="rgb_array", env_index=index)
        except Exception as exc:  # pyglet without a display or an OpenGL context
            raise EnvError(f"'{self.name}' cannot render here ({exc.__class__.__name__}: {exc}): VMAS draws "
                           "through pyglet and OpenGL, which need a display; on a headless machine run "
                           "under xvfb-run") from None
        return np.ascontiguousarray(frame)

    def close(self) -> None:
        viewer = getattr(self.env, "viewer", None)
        if viewer is not None:
            viewer.close()
            self.env.viewer = None


def vmas_spec(scenario: str) -> EnvSpec:
    """The registry entry of ``vmas:<scenario>``, built on demand."""
    names = scenario_names(f"vmas:{scenario}")
    if scenario not in names:
        raise EnvError(f"unknown VMAS scenario '{scenario}'{did_you_mean(scenario, names)}: "
                       f"choose one of {', '.join(names)}")
    settings_cls = settings_class(scenario)

    def make_vec(settings, n_agents, n_envs, seed, first_index=0):
        return VmasVec(scenario, settings, n_agents, n_envs, seed)

    def make_parallel(settings, n_agents):
        return VecEnvParallelView(lambda seed: VmasVec(scenario, settings, n_agents, 1, seed), render_mode="rgb_array")

    return EnvSpec(
        name=f"vmas:{scenario}", description=f"VMAS scenario {scenario}, batched natively",
        settings=settings_cls, make_vec=make_vec, make_parallel=make_parallel,
        presets={"paper": lambda n: {}}, vectorised=True,
        release=lambda: f"vmas {installed('vmas')}",
    )
