"""``fle report``: tables, statistics and learning curves from run folders, and from nothing else.

    fle report SWEEP_OR_RUN_DIRS... [--out DIR] [--baseline ALGO_OR_ARM] [--paper-table]
               [--metric eval/return_mean] [--x env_steps] [--final metrics|eval]
               [--stats eval/turned,eval/passed] [--onset ALGO_OR_ARM]

Every folder given is searched for run folders (those holding a ``config.yaml``); each run is
read from its ``config.yaml``, ``run.json``, ``metrics.csv``, with ``--final eval`` its
``eval.json``, and ``inspect/heatmap.json`` and ``inspect/modes.json`` where ``fle inspect
heatmap`` or ``fle inspect modes`` wrote one at the run's final step (an inspection of an earlier
checkpoint is not the run's result); a sweep's ``sweep.json`` names the runs it planned, so that
one that never started is listed too. The trainer is never imported (runs are data).

Runs are grouped by **setting** (env, agents, env_preset) and **arm**: the algorithm plus those
settings of the run's sweep point, read from the point's folder name
(``SWEEP_DIR/<point>/<algo>/s<seed>``), that differ between that algorithm's points in the
setting (the others are listed, not named). With the points ``env=two_cars,agents=2`` and
``env=two_cars,agents=2,others_actions=policy``, FLE's runs make the arms ``fle`` and
``fle,others_actions=policy``. A run outside a sweep is its algorithm's arm. Only complete runs
are averaged; failed, stopped, unfinished and never-started runs are listed.

Writes to ``--out`` (default: the first folder given):

- ``summary.md``: per setting and arm, the final metric as mean ± standard error over the
  complete seeds (n), Welch's t-test against ``--baseline`` (t, degrees of freedom, two-sided
  p) and the Mann-Whitney U test beside it (U, two-sided p), each p also Holm-adjusted over the
  table's comparisons (every arm against the baseline, in every setting), the last
  evaluation's ``fle/z_spread`` and ``explore/action_std``, the games' success stats
  (``--stats``), mode shares and within-run mode split (and per pair of cars, from
  ``fle inspect modes``), and on the didactic scene the heatmap's shares (both agents head for
  the same target; for target 1; for target 2); then the runs left out;
- ``summary.csv``: the same numbers, one row per (setting, arm); ``runs.csv``: one row per run;
- ``curves.png``: the metric against ``--x``, mean ± s.e. band over seeds, one panel per
  setting (the paper's Figure 4 layout), and ``curves_<env>_n<agents>.png``, one per setting;
- ``curves_explore_action_std.png`` and, for FLE runs, ``curves_fle_z_spread.png``;
- ``scaling.png``: the final metric against N, one line per arm, where an env has several N;
- with ``--paper-table``: ``table1.md`` and ``table1.csv``, the paper's Table 1 beside ours
  (``fle/paper_results.yaml``), with Welch's t and the Mann-Whitney U test of FLE against each
  other algorithm, Holm-adjusted over the table's comparisons;
- with ``--onset ARM``: ``onset.md`` and ``onset.csv``, where that arm starts to learn in each
  setting: at every evaluation step after the first, the metric over the seeds that reached it,
  Welch's t-test against the first evaluation (and the Mann-Whitney U test, both Holm-adjusted
  over the setting's evaluations), and the smallest step with a higher mean and Welch's
  p < 0.05 (the evaluation at step b of a run is the final one of a b-step run: training never
  reads the budget, so this is the smallest budget that learns).
"""

from __future__ import annotations

from pathlib import Path

from fle.analysis.plots import plot_all
from fle.analysis.runs import MODE_PREFIX, columns_of, final_value, find_runs, group_runs
from fle.analysis.tables import (DEFAULT_FAILURE_MODES, DEFAULT_STATS, markdown, onset, paper_table,
                                 read_paper_results, summarise, write_csv)
from fle.fields import ArgParser, ConfigError


def build_parser() -> ArgParser:
    p = ArgParser(prog="fle report", description="Tables, statistics and learning curves from run folders.")
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run folders, or folders holding them (a sweep)")
    p.add_argument("--out", help="where to write (default: the first DIR)")
    p.add_argument("--baseline", metavar="ALGO_OR_ARM",
                   help="Welch's t-test and the Mann-Whitney U test of every arm against this one in each "
                        "setting: an algorithm (its arm without extra settings) or an arm as the table names it")
    p.add_argument("--paper-table", action="store_true",
                   help="also write table1.md / table1.csv: the paper's Table 1 beside these runs")
    p.add_argument("--metric", default="eval/return_mean", help="metrics.csv column to tabulate and plot")
    p.add_argument("--x", default="env_steps", help="metrics.csv column of the curves' x axis")
    p.add_argument("--final", choices=["metrics", "eval"], default="metrics",
                   help="final values from the last evaluation in metrics.csv, or from eval.json (`fle eval`)")
    p.add_argument("--stats", default=DEFAULT_STATS,
                   help="success stats to tabulate where runs have them (comma-separated columns)")
    p.add_argument("--onset", metavar="ALGO_OR_ARM",
                   help="also write onset.md / onset.csv: per setting, the first evaluation step at which "
                        "this arm's metric is above its first evaluation (Welch's t-test, p < 0.05)")
    p.add_argument("--failure-modes", default=DEFAULT_FAILURE_MODES,
                   help="modes that are failures, left out of the within-run split (comma-separated)")
    return p


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    runs, missing = find_runs(args.dirs)
    known = columns_of(runs)
    for flag, name in (("--metric", args.metric), ("--x", args.x)):
        if name not in known:
            raise ConfigError(f"{flag}: '{name}' is not a metrics.csv column of these runs "
                              f"(e.g. {', '.join(sorted(c for c in known if c.startswith('eval/'))[:6])})")
    if args.final == "eval":
        if not args.metric.startswith("eval/"):
            raise ConfigError(f"--final eval: eval.json holds only eval/ metrics, not '{args.metric}'")
        absent = [r.path for r in runs if r.complete and r.eval_json is None]
        if absent:
            raise ConfigError(f"--final eval: '{absent[0]}' has no eval.json (run `fle eval` on it)")
    groups = group_runs(runs)
    arms = sorted({g.arm for g in groups})
    if args.baseline is not None and args.baseline not in arms:
        raise ConfigError(f"--baseline: '{args.baseline}' is no arm of these runs; choose one of {', '.join(arms)}")
    if args.onset is not None and args.onset not in arms:
        raise ConfigError(f"--onset: '{args.onset}' is no arm of these runs; choose one of {', '.join(arms)}")
    if args.baseline is not None or args.paper_table or args.onset is not None:
        from fle.versions import require

        require("scipy", "fle report's tests (Welch's t, Mann-Whitney U)")
    stats = [s for s in args.stats.split(",") if s in known]
    modes = [c[len(MODE_PREFIX):] for c in known if c.startswith(MODE_PREFIX)]
    out = Path(args.out or args.dirs[0])
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: '{out}' is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    group_rows, run_rows = summarise(groups, args.metric, stats, modes, args.final,
                                     set(args.failure_modes.split(",")), args.baseline)
    table = markdown(group_rows, run_rows, missing, args.metric, stats, modes, args.final, args.baseline)
    (out / "summary.md").write_text(table, encoding="utf-8")
    write_csv(out / "summary.csv", group_rows)
    write_csv(out / "runs.csv", run_rows + [{"path": str(m.path), "status": m.status} for m in missing])
    written = ["summary.md", "summary.csv", "runs.csv"]
    if args.paper_table:
        finals = {(g.setting, g.arm): [final_value(r, args.metric, args.final) for r in g.complete] for g in groups}
        text, rows = paper_table(group_rows, finals, args.metric, read_paper_results())
        (out / "table1.md").write_text(text, encoding="utf-8")
        write_csv(out / "table1.csv", rows)
        written += ["table1.md", "table1.csv"]
        table += "\n" + text
    if args.onset is not None:
        text, rows = onset(groups, args.onset, args.metric, args.x)
        (out / "onset.md").write_text(text, encoding="utf-8")
        write_csv(out / "onset.csv", rows)
        written += ["onset.md", "onset.csv"]
    figures = plot_all(groups, group_rows, out, args.x, args.metric)
    print(table, end="")
    print(f"wrote {', '.join(written)} and {len(figures)} figure(s) in {out}")
    return 0
