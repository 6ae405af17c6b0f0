"""How much each arm of a sweep explores, and how saturated its actions are, early and late in
training: per run the mean of ``explore/action_std``, ``fle/z_spread`` and ``fle/saturation``
over the logged rows up to ``--early`` env steps and from ``--late`` on, then mean ± s.e. over
the complete seeds of each arm; and, over the FLE runs (every arm of ``fle`` or ``fle_indep``),
Spearman's rho of the early action spread and the early z spread with the final evaluation.
``--metric`` names other logged columns to average the same way (e.g. the critics' ``q/pred``).

    python scripts/explore_phases.py results/table1_onset/runs --early 300000 --late 600000
    python scripts/explore_phases.py results/pilot/2m/runs --early 1000000 --late 1000000 \
        --metric eval/captures --metric train/captures --metric eval/poison_hits \
        --metric train/episode_return --metric q/pred --metric explore/action_std
"""

from __future__ import annotations

import argparse
import math
import sys

from fle.fields import ConfigError
from fle.analysis.runs import final_value, find_runs, group_runs, mean_between
from fle.analysis.stats import mean_se, spearman
from fle.analysis.tables import fmt

METRIC = "eval/return_mean"
PHASED = ("explore/action_std", "fle/z_spread", "fle/saturation")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", help="a sweep folder (or a committed copy of one)")
    p.add_argument("--early", type=float, default=300_000, help="end of the early phase, env steps")
    p.add_argument("--late", type=float, default=600_000, help="start of the late phase, env steps")
    p.add_argument("--metric", action="append", metavar="NAME",
                   help=f"a logged column to average per phase (repeatable; default: {', '.join(PHASED)})")
    args = p.parse_args(argv)
    try:
        runs, _ = find_runs([args.runs])
    except ConfigError as e:  # not a folder, no run folders, an unreadable config: one line, exit 2
        print(f"explore_phases.py: {e}", file=sys.stderr)
        return 2
    phases = {"early": (-math.inf, args.early), "late": (args.late, math.inf)}
    metrics = args.metric or PHASED

    print("| setting | arm | seeds | final | " + " | ".join(f"{k} {ph}" for k in metrics for ph in phases) + " |")
    print("| --- " * (4 + len(metrics) * len(phases)) + "|")
    fle_runs, fle_finals = [], []
    for g in group_runs(runs):
        finals = [final_value(r, METRIC, "metrics") for r in g.complete]
        cells = [fmt(*mean_se(finals), 3)]
        cells += [fmt(*mean_se(mean_between(r, k, *phases[ph]) for r in g.complete), 3) for k in metrics for ph in phases]
        print(f"| {g.env} N = {g.agents} | {g.arm} | {len(g.complete)} | " + " | ".join(cells) + " |")
        if g.algo.startswith("fle"):
            fle_runs += g.complete
            fle_finals += finals

    if fle_runs:
        for k in ("explore/action_std", "fle/z_spread"):
            rho, pval = spearman([mean_between(r, k, *phases["early"]) for r in fle_runs], fle_finals)
            print(f"FLE runs ({len(fle_runs)}): Spearman's rho of early {k} with the final evaluation: "
                  f"{rho:.3f} (p = {pval:.2g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
