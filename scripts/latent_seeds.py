"""What separates the runs that learn from those that do not (docs/latent.md, issue 12): early
exploration and latent diagnostics of each run against its final return, over the complete runs
of one setting of a sweep.

    python scripts/latent_seeds.py SWEEP_DIR --env turnplate --agents 5 [--out DIR]

Per run: *learned* (the final evaluation's ``--learned-stat`` at least ``--learned-at``), the
final return, and three predictors read early: ``explore/action_std`` averaged over the log rows
up to ``--early`` env steps, and ``fle/z_spread`` and ``fle/saturation`` at the first evaluation.
Per algorithm (all its arms pooled, one point per run): Spearman's rank correlation of each
predictor with the final return, and each predictor's mean ± s.e. in runs that learned and runs
that did not, with Welch's t; per arm, the share of runs that learned. Writes ``seeds.md`` and
``seeds.csv`` (one row per run) to ``--out``. Runs are read as data (``fle.analysis``).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

from fle.analysis.runs import curve, final_value, find_runs, group_runs, mean_between
from fle.analysis.stats import finite, mean_se, spearman, welch
from fle.analysis.tables import fmt, fmt_num, fmt_p

METRIC = "eval/return_mean"
PREDICTORS = ("early explore/action_std", "first-eval fle/z_spread", "first-eval fle/saturation")


def at_first_eval(run, name: str) -> float:
    _, y = curve(run, METRIC, name)
    return float(y[0]) if len(y) else math.nan


def run_rows(groups, args) -> list[dict]:
    rows = []
    for g in groups:
        for r in g.complete:
            final = final_value(r, METRIC, "metrics")
            stat = final_value(r, args.learned_stat, "metrics")
            rows.append({"arm": g.arm, "algo": g.algo, "seed": r.config.get("seed"), METRIC: final,
                         args.learned_stat: stat, "learned": bool(stat >= args.learned_at),
                         PREDICTORS[0]: mean_between(r, "explore/action_std", -math.inf, args.early),
                         PREDICTORS[1]: at_first_eval(r, "fle/z_spread"),
                         PREDICTORS[2]: at_first_eval(r, "fle/saturation")})
    return rows


def analyse(rows: list[dict]) -> list[dict]:
    out = []
    for algo in dict.fromkeys(r["algo"] for r in rows):
        mine = [r for r in rows if r["algo"] == algo]
        for name in PREDICTORS:
            values = [r[name] for r in mine]
            if not len(finite(values)):
                continue
            rho, p = spearman(values, [r[METRIC] for r in mine])
            yes, no = [r[name] for r in mine if r["learned"]], [r[name] for r in mine if not r["learned"]]
            t, dof, p_t = welch(yes, no)
            out.append({"algo": algo, "predictor": name, "runs": len(finite(values)), "rho": rho, "p": p,
                        "learned": len(finite(yes)), "learned mean": mean_se(yes), "not learned": len(finite(no)),
                        "not learned mean": mean_se(no), "t": t, "p_t": p_t})
    return out


def markdown(rows: list[dict], stats: list[dict], args) -> str:
    lines = [f"Complete runs of {args.env}, N = {args.agents}. Learned: final `{args.learned_stat}` >= "
             f"{args.learned_at}. Predictors: `explore/action_std` averaged over the log rows up to {args.early:,} "
             "env steps; `fle/z_spread` and `fle/saturation` at the first evaluation. rho: Spearman's rank "
             f"correlation with the final `{METRIC}` (p two-sided); t, p_t: Welch's t-test of the predictor, "
             "learned against not learned. Mean ± s.e. over runs.", "",
             "| algo | predictor | runs | rho | p | learned (n) | mean | not learned (n) | mean | t | p_t |",
             "|" + " --- |" * 11]
    for s in stats:
        lines.append(f"| {s['algo']} | {s['predictor']} | {s['runs']} | {fmt_num(s['rho'])} | {fmt_p(s['p'])} | "
                     f"{s['learned']} | {fmt(*s['learned mean'], 3)} | {s['not learned']} | "
                     f"{fmt(*s['not learned mean'], 3)} | {fmt_num(s['t'])} | {fmt_p(s['p_t'])} |")
    lines += ["", "| arm | runs | learned | final return |", "| --- | --- | --- | --- |"]
    for arm in dict.fromkeys(r["arm"] for r in rows):
        mine = [r for r in rows if r["arm"] == arm]
        lines.append(f"| `{arm}` | {len(mine)} | {sum(r['learned'] for r in mine)} | "
                     f"{fmt(*mean_se(r[METRIC] for r in mine))} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sweep")
    p.add_argument("--env", required=True)
    p.add_argument("--agents", type=int, required=True)
    p.add_argument("--learned-stat", default="eval/turned")
    p.add_argument("--learned-at", type=float, default=0.5)
    p.add_argument("--early", type=int, default=10_000, help="env steps of the early window")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    runs, _ = find_runs([args.sweep])
    groups = [g for g in group_runs(runs) if g.env == args.env and g.agents == args.agents]
    if not groups:
        p.error(f"no runs of {args.env} with {args.agents} agents under {args.sweep}")
    rows = run_rows(groups, args)
    stats = analyse(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "seeds.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (args.out / "seeds.md").write_text(markdown(rows, stats, args), encoding="utf-8")
    print((args.out / "seeds.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
