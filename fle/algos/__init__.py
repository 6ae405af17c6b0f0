"""The one registry of algorithms: name -> learner class and what it is."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from fle.algos.fle import FLE, FLEIndependent
from fle.algos.maddpg import IDDPG, MADDPG, PSDDPG
from fle.config import Config
from fle.fields import ConfigError


@dataclass(frozen=True)
class AlgoSpec:
    name: str
    cls: type
    description: str
    # Settings this algorithm uses unless a preset, a file, a flag or --set says otherwise (a layer
    # just above the fields' own defaults, below the preset: `fle.config.build_config`). Fields such
    # as others_actions apply to several algorithms, so an algorithm's choice lives here, not in
    # the field's default.
    defaults: dict[str, Any] = field(default_factory=dict)


ALGOS: dict[str, AlgoSpec] = {}
NOT_AN_ALGORITHMS_DEFAULT = {"algo", "algo_defaults", "preset", "env", "agents", "env_preset", "env_settings",
                             "seed", "out", "device", "steps"}


def register_algo(spec: AlgoSpec) -> AlgoSpec:
    if spec.name in ALGOS:
        raise ValueError(f"algorithm '{spec.name}' is already registered")
    unknown = sorted(set(spec.defaults) - {f.name for f in fields(Config)})
    if unknown:
        raise ValueError(f"algorithm '{spec.name}': defaults name no config field: {', '.join(unknown)}")
    meta = sorted(set(spec.defaults) & NOT_AN_ALGORITHMS_DEFAULT)
    if meta:  # these choose what runs and where, or resolve the layers themselves
        raise ValueError(f"algorithm '{spec.name}': defaults may not set {', '.join(meta)}")
    ALGOS[spec.name] = spec
    return spec


def algo_names() -> list[str]:
    return list(ALGOS)


def latent_algos() -> list[str]:
    """The algorithms whose policies act through a latent z_g (FLE and its variants): the runs
    that ``--latent`` of ``fle eval`` and ``fle render`` applies to."""
    return [name for name, spec in ALGOS.items() if issubclass(spec.cls, FLE)]


def require_latent(algo: str, flag: str) -> None:
    """``flag`` chooses how a run uses its latent: for an algorithm without one it is bad input,
    not an option silently ignored."""
    if algo not in latent_algos():
        raise ConfigError(f"{flag}: this run's algorithm, {algo}, has no latent z_g; {flag} applies only to "
                          f"{' and '.join(latent_algos())} runs")


def defaults_of(name: str) -> dict[str, Any]:
    """An algorithm's own defaults ({} for a name not registered: the config check reports it)."""
    spec = ALGOS.get(name)
    return dict(spec.defaults) if spec else {}


# FLE's own defaults, the latent study's choice (docs/latent.md, "The `fle` defaults": the rule
# fixed before the study, applied to its five settings, picks the latent-usage term alone; our
# extension, not the paper's: `--set algo_defaults=false` or the `paper` preset leave it out).
# fle_indep takes the same, so that the Sec. 4.4 ablation differs from fle in the shared latent alone.
FLE_DEFAULTS: dict[str, Any] = {"mi_coef": 1.0}

for _spec in (
    AlgoSpec("fle", FLE, "FLE-MADDPG: feudal commander, one shared latent z_g, no action noise (Sec. 3)",
             FLE_DEFAULTS),
    AlgoSpec("fle_indep", FLEIndependent, "FLE without a shared latent: one eps per agent (Sec. 4.4)",
             FLE_DEFAULTS),
    AlgoSpec("maddpg", MADDPG, "MADDPG: per-agent actors, centralised critics, OU noise (Sec. 2.3)"),
    AlgoSpec("ps_ddpg", PSDDPG, "Parameter-sharing DDPG: one actor with agent index, one shared local critic "
             "(Sec. 4.2's text)"),
    AlgoSpec("iddpg", IDDPG, "Independent DDPG: per-agent actors, per-agent local critics Q_i(o_i, a_i), OU noise"),
):
    register_algo(_spec)
