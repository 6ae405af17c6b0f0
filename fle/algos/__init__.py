"""The one registry of algorithms: name -> learner class and what it is."""

from __future__ import annotations

from dataclasses import dataclass

from fle.algos.fle import FLE, FLEIndependent
from fle.algos.maddpg import MADDPG, PSDDPG


@dataclass(frozen=True)
class AlgoSpec:
    name: str
    cls: type
    description: str


ALGOS: dict[str, AlgoSpec] = {}


def register_algo(spec: AlgoSpec) -> AlgoSpec:
    if spec.name in ALGOS:
        raise ValueError(f"algorithm '{spec.name}' is already registered")
    ALGOS[spec.name] = spec
    return spec


def algo_names() -> list[str]:
    return list(ALGOS)


for _spec in (
    AlgoSpec("fle", FLE, "FLE-MADDPG: feudal commander, one shared latent z_g, no action noise (Sec. 3)"),
    AlgoSpec("fle_indep", FLEIndependent, "FLE without a shared latent: one eps per agent (Sec. 4.4)"),
    AlgoSpec("maddpg", MADDPG, "MADDPG: per-agent actors, centralised critics, OU noise (Sec. 2.3)"),
    AlgoSpec("ps_ddpg", PSDDPG, "Parameter-sharing DDPG: one actor with agent index, local critic (Sec. 4.2)"),
):
    register_algo(_spec)
