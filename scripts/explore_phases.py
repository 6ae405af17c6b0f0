"""How much each arm of a sweep explores, and how saturated its actions are, early and late in
training: per run the mean of ``explore/action_std``, ``fle/z_spread`` and ``fle/saturation``
over the logged rows up to ``--early`` env steps and from ``--late`` on, then mean ± s.e. over
the seeds of each arm; and, over the FLE runs (every arm whose algorithm starts with ``fle``),
Spearman's rho of the early action spread and the early z spread with the final evaluation.

    python scripts/explore_phases.py results/table1_onset/runs --early 300000 --late 600000
"""

from __future__ import annotations

import argparse
import csv
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy import stats

PHASED = ("explore/action_std", "fle/z_spread", "fle/saturation")


def mean_between(rows: list[dict], key: str, lo: float, hi: float) -> float:
    values = [float(r[key]) for r in rows if r.get(key) and lo <= float(r["env_steps"]) <= hi]
    return float(np.mean(values)) if values else math.nan


def arm_of(metrics: Path) -> str:
    """``algo`` or ``algo,setting=value...``: the run folder's algorithm and its point's extra settings."""
    point, algo = metrics.parents[2].name, metrics.parents[1].name
    extra = [kv for kv in point.split(",") if kv.split("=")[0] not in ("env", "agents", "steps")]
    return ",".join([algo, *extra])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", type=Path, help="a sweep folder (or a committed copy of one)")
    p.add_argument("--early", type=float, default=300_000, help="end of the early phase, env steps")
    p.add_argument("--late", type=float, default=600_000, help="start of the late phase, env steps")
    args = p.parse_args(argv)

    per_arm: dict[str, list[dict]] = defaultdict(list)
    for metrics in sorted(args.runs.glob("*/*/s*/metrics.csv")):
        with open(metrics, newline="") as f:
            rows = list(csv.DictReader(f))
        evals = [r for r in rows if r.get("eval/return_mean")]
        run = {"final": float(evals[-1]["eval/return_mean"])}
        for key in PHASED:
            run[key, "early"] = mean_between(rows, key, 0, args.early)
            run[key, "late"] = mean_between(rows, key, args.late, math.inf)
        per_arm[arm_of(metrics)].append(run)

    columns = [("final", None)] + [(k, phase) for k in PHASED for phase in ("early", "late")]
    print("| arm | seeds | " + " | ".join(k if ph is None else f"{k} {ph}" for k, ph in columns) + " |")
    print("| --- " * (len(columns) + 2) + "|")
    for arm, runs in per_arm.items():
        cells = []
        for key, phase in columns:
            v = np.array([r[key] if phase is None else r[key, phase] for r in runs])
            cells.append("" if np.isnan(v).all() else f"{v.mean():.3f} ± {v.std(ddof=1) / math.sqrt(len(v)):.3f}")
        print(f"| {arm} | {len(runs)} | " + " | ".join(cells) + " |")

    fle_runs = [r for arm, runs in per_arm.items() if arm.startswith("fle") for r in runs]
    for key in ("explore/action_std", "fle/z_spread"):
        rho, pval = stats.spearmanr([r[key, "early"] for r in fle_runs], [r["final"] for r in fle_runs])
        print(f"FLE runs ({len(fle_runs)}): Spearman's rho of early {key} with the final evaluation: "
              f"{rho:.3f} (p = {pval:.2g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
