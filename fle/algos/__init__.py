"""The one registry of algorithms: name -> learner class and what it is.

Reading the registry imports no torch: a learner class is named by ``module:Class`` and
imported when a learner is made, so that ``fle report`` can ask which settings an algorithm
reads (``unread``) without the trainer."""

from __future__ import annotations

import importlib
from dataclasses import dataclass, fields

from fle.config import LATENT_FIELDS, NOISE_FIELDS, Config
from fle.fields import ConfigError


@dataclass(frozen=True)
class AlgoSpec:
    name: str
    learner: str | type  # the learner class, or its "module:Class"
    description: str
    # Config fields the learner never reads: they do not tell two of its runs apart
    # (fle.config.identity), so a recipe may set them for every algorithm
    unread: frozenset[str] = frozenset()

    @property
    def cls(self) -> type:
        if isinstance(self.learner, type):
            return self.learner
        module, _, name = self.learner.partition(":")
        return getattr(importlib.import_module(module), name)


ALGOS: dict[str, AlgoSpec] = {}


def register_algo(spec: AlgoSpec) -> AlgoSpec:
    if spec.name in ALGOS:
        raise ValueError(f"algorithm '{spec.name}' is already registered")
    unknown = sorted(spec.unread - {f.name for f in fields(Config)})
    if unknown:
        raise ValueError(f"algorithm '{spec.name}': unread names no config field: {', '.join(unknown)}")
    ALGOS[spec.name] = spec
    return spec


def algo_names() -> list[str]:
    return list(ALGOS)


def latent_algos() -> list[str]:
    """The algorithms whose policies act through a latent z_g (FLE and its variants): the runs
    that ``--latent`` of ``fle eval`` and ``fle render`` applies to."""
    return [name for name, spec in ALGOS.items() if spec.cls.has_latent]


def require_latent(algo: str, flag: str) -> None:
    """``flag`` chooses how a run uses its latent: for an algorithm without one it is bad input,
    not an option silently ignored."""
    if algo not in latent_algos():
        raise ConfigError(f"{flag}: this run's algorithm, {algo}, has no latent z_g; {flag} applies only to "
                          f"{', '.join(latent_algos()[:-1])} and {latent_algos()[-1]} runs")


def unread(name: str) -> frozenset[str]:
    """The settings algorithm ``name`` does not read (none for a name not registered): they do not
    make a run's identity (``fle.config.identity``)."""
    spec = ALGOS.get(name)
    return spec.unread if spec else frozenset()


for _spec in (
    AlgoSpec("fle", "fle.algos.fle:FLE", "FLE-MADDPG: feudal commander, one shared latent z_g, no action noise "
             "(Sec. 3)", NOISE_FIELDS),
    AlgoSpec("fle_indep", "fle.algos.fle:FLEIndependent", "FLE without a shared latent: one eps per agent "
             "(Sec. 4.4)", NOISE_FIELDS),
    AlgoSpec("ps_fle", "fle.algos.fle:PSFLE", "FLE with one decoder for the team and one shared local critic "
             "Q(o_i, a_i), as PS-DDPG's (not in the paper)", NOISE_FIELDS),
    AlgoSpec("maddpg", "fle.algos.maddpg:MADDPG", "MADDPG: per-agent actors, centralised critics, OU noise "
             "(Sec. 2.3)", LATENT_FIELDS),
    AlgoSpec("ps_ddpg", "fle.algos.maddpg:PSDDPG", "Parameter-sharing DDPG: one actor with agent index, one "
             "shared local critic (Sec. 4.2's text)", LATENT_FIELDS),
    AlgoSpec("ps_maddpg", "fle.algos.maddpg:PSMADDPG", "MADDPG with one actor for all agents (agent index in "
             "its input) and centralised critics per agent (not in the paper)", LATENT_FIELDS),
    AlgoSpec("iddpg", "fle.algos.maddpg:IDDPG", "Independent DDPG: per-agent actors, per-agent local critics "
             "Q_i(o_i, a_i), OU noise", LATENT_FIELDS),
):
    register_algo(_spec)
