"""The agent-by-agent update's reference: every network after three sequential updates, for the
algorithms that support it, with every setting that touches a step turned on.

``tests/data/sequential_reference.json`` was written by this script with main's code (the
package as at 4f0ac1e; main's later commits up to 2104123 touched no code), where the
sequential update was ``MADDPG.update_sequential`` (Adam stepped on group i's slices
through torch's functional ``adam``)::

    PYTHONPATH=<main's checkout> python tests/sequential_reference.py --write tests/data/sequential_reference.json

``tests/test_latent.py`` runs the same cases with the code of the checkout and compares
(``fle.algos.sequential``, issue 26). It lives beside the tests, not in ``scripts/``, so that the
copies ``scripts/mutants.py`` tests carry it. The script uses only what both revisions have:
``ALGOS``, ``build_config``, ``Batch``, ``update`` and the learner's parameters.
"""

from __future__ import annotations

import argparse
import json

import torch

from fle.algos import ALGOS
from fle.buffer import Batch
from fle.config import build_config

N, OBS, ACT, B = 3, 5, 2, 8
UPDATES = 3
SIZES = {"env": "multiwalker", "agents": N, "actor_hidden": [8], "critic_hidden": [8], "commander_hidden": [8],
         "local_latent_hidden": [4], "latent_dim": 3, "local_latent_dim": 3, "batch_size": B,
         "actor_lr": 1e-2, "critic_lr": 1e-2, "commander_lr": 1e-2, "recipe": "text"}
STEP = {"agent_updates": "sequential", "others_actions": "policy", "preact_l2": 0.1, "grad_clip": 0.5,
        "grad_clip_scope": "per_agent"}
CASES = {
    "maddpg": {"algo": "maddpg", **STEP},
    "iddpg": {"algo": "iddpg", **STEP},
    "fle": {"algo": "fle", **STEP, "mi_coef": 1.0},
    "fle_shared_batch": {"algo": "fle", **STEP, "mi_coef": 1.0, "agent_batch": "shared",
                         "grad_clip_scope": "global"},
    "fle_indep": {"algo": "fle_indep", **STEP, "latent_skip": 0.5, "share_local_latent": True},
}


def run(case: str) -> dict[str, list[float]]:
    """Each trained parameter of the learner of ``case`` after ``UPDATES`` updates (the target
    networks follow from them, Eq. 10), flattened; each value written as the shortest decimal
    that reads back as the same float32."""
    cfg = build_config({**SIZES, **CASES[case]})
    torch.manual_seed(0)
    learner = ALGOS[cfg.algo].cls(cfg, N, OBS, ACT, torch.device("cpu"))
    for k in range(UPDATES):
        rows = learner.batch_rows
        g = torch.Generator().manual_seed(100 + k)
        batch = Batch(torch.randn(rows, N, OBS, generator=g), torch.rand(rows, N, ACT, generator=g) * 2 - 1,
                      torch.randn(rows, N, generator=g), torch.randn(rows, N, OBS, generator=g),
                      (torch.rand(rows, generator=g) < 0.2).float())
        torch.manual_seed(k)  # the latent's eps
        learner.update(batch)
    return {name: [float(str(v)) for v in p.detach().flatten().numpy()]
            for name, p in learner.named_parameters() if p.requires_grad}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", required=True, help="the JSON file to write")
    args = parser.parse_args()
    with open(args.write, "w") as f:
        json.dump({case: run(case) for case in CASES}, f)
        f.write("\n")


if __name__ == "__main__":
    main()
