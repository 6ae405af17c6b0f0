"""The one registry of environments.

Each entry declares what it supports: a typed settings dataclass (the ``env.<key>`` fields of
the config), the agent counts it accepts, its presets, and how to build a batched
:class:`~fle.envs.base.VecEnv` for training and a PettingZoo ``ParallelEnv`` for users.
Adding an environment is one ``fle.envs.spec.register_env`` call (recipe in ``docs/extending.md``).
"""

from __future__ import annotations

from typing import Any

import yaml

from fle.envs.base import VecEnv
from fle.envs.spec import REGISTRY, EnvError, EnvSpec
from fle.fields import coerce_fields, did_you_mean

_GENERIC_PREFIX = "pettingzoo:"
_VMAS_PREFIX = "vmas:"


def env_names() -> list[str]:
    _load_builtins()
    return sorted(REGISTRY)


def get_env_spec(name: str) -> EnvSpec:
    _load_builtins()
    if name.startswith(_GENERIC_PREFIX):
        from fle.envs.pettingzoo_adapter import generic_spec  # imports Gymnasium: see _load_builtins

        return generic_spec(name[len(_GENERIC_PREFIX):])
    if name.startswith(_VMAS_PREFIX):
        from fle.envs.vmas_adapter import vmas_spec  # imports VMAS (an optional extra) only when asked

        return vmas_spec(name[len(_VMAS_PREFIX):])
    if name not in REGISTRY:
        raise EnvError(
            f"unknown env '{name}'{did_you_mean(name, env_names())}: choose one of {', '.join(env_names())}, "
            f"'{_GENERIC_PREFIX}<module path>' or '{_VMAS_PREFIX}<scenario>'"
        )
    return REGISTRY[name]


def resolve_settings(spec: EnvSpec, n_agents: int, preset: str, overrides: dict[str, Any]):
    """Build the settings dataclass: defaults, then the preset's values, then ``overrides``."""
    spec.check_agents(n_agents)
    values: dict[str, Any] = {}
    if preset in spec.presets:
        values.update(spec.presets[preset](n_agents))
    values.update(overrides)
    if spec.settings is None:
        return {k: _yaml_scalar(v) for k, v in values.items()}
    return coerce_fields(spec.settings, values, prefix="env.")


def _yaml_scalar(value):
    """A ``--set`` string read as YAML (``3`` -> 3, ``true`` -> True); kept as text otherwise."""
    if not isinstance(value, str):
        return value
    try:
        return yaml.safe_load(value)
    except yaml.YAMLError:
        return value


def make_vec_env(name: str, n_agents: int, n_envs: int = 1, seed: int | None = None,
                 preset: str = "default", **overrides) -> VecEnv:
    spec = get_env_spec(name)
    return spec.make_vec(resolve_settings(spec, n_agents, preset, overrides), n_agents, n_envs, seed)


def make_env(name: str, n_agents: int = 2, preset: str = "default", **overrides):
    """A PettingZoo ``ParallelEnv`` for any registered environment."""
    spec = get_env_spec(name)
    return spec.make_parallel(resolve_settings(spec, n_agents, preset, overrides), n_agents)


_loaded = False


def _load_builtins() -> None:
    """The built-in environments register themselves when imported; imported at the first look-up,
    not with this module, so that ``import fle`` does not import PettingZoo before
    ``fle.versions`` has checked it."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    from fle.envs import multiwalker, turnplate, two_cars, waterworld  # noqa: F401
