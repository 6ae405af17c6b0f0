"""The one registry of algorithms: name -> learner class and what it is."""

from __future__ import annotations

from dataclasses import dataclass, fields

from fle.algos.fle import FLE, FLEIndependent
from fle.algos.maddpg import IDDPG, MADDPG, PSDDPG
from fle.config import Config
from fle.fields import ConfigError


@dataclass(frozen=True)
class AlgoSpec:
    name: str
    cls: type
    description: str


ALGOS: dict[str, AlgoSpec] = {}


def register_algo(spec: AlgoSpec) -> AlgoSpec:
    if spec.name in ALGOS:
        raise ValueError(f"algorithm '{spec.name}' is already registered")
    unknown = sorted(spec.cls.unread - {f.name for f in fields(Config)})
    if unknown:
        raise ValueError(f"algorithm '{spec.name}': unread names no config field: {', '.join(unknown)}")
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


def unread(name: str) -> frozenset[str]:
    """The settings algorithm ``name`` does not read (none for a name not registered): they do not
    make a run's identity (``fle.config.identity``)."""
    spec = ALGOS.get(name)
    return spec.cls.unread if spec else frozenset()


for _spec in (
    AlgoSpec("fle", FLE, "FLE-MADDPG: feudal commander, one shared latent z_g, no action noise (Sec. 3)"),
    AlgoSpec("fle_indep", FLEIndependent, "FLE without a shared latent: one eps per agent (Sec. 4.4)"),
    AlgoSpec("maddpg", MADDPG, "MADDPG: per-agent actors, centralised critics, OU noise (Sec. 2.3)"),
    AlgoSpec("ps_ddpg", PSDDPG, "Parameter-sharing DDPG: one actor with agent index, one shared local critic "
             "(Sec. 4.2's text)"),
    AlgoSpec("iddpg", IDDPG, "Independent DDPG: per-agent actors, per-agent local critics Q_i(o_i, a_i), OU noise"),
):
    register_algo(_spec)
