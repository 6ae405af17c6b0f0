"""Issue 29's FLE experiment on VMAS read out as its spec fixed it (configs/vmas.yaml, written
before the runs): per task the four arms' first and final evaluations, whether each arm learned
(final above first, Welch one-sided), the planned comparisons V1-V4 (Welch's t and Mann-Whitney U,
two-sided, one Holm family per task), the verdict by the spec's rules, and the curves. Reads run
folders only (`fle report`'s reading functions).

    python scripts/vmas_summary.py runs/vmas --out results/vmas/fle
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from fle.analysis.plots import draw_band, pyplot
from fle.analysis.runs import final_value, find_runs, first_and_final, mean_between
from fle.analysis.stats import Comparison, adjust, compare, mean_se, welch_above
from fle.analysis.tables import fmt, fmt_p
from fle.fields import ConfigError
from fle.system import cpu_model

# label -> what a run's config must hold (the spec's arms, in its order); unset keys read 0
ARMS = {
    "MADDPG (independent OU)": {"algo": "maddpg", "ou_corr": 0.0},
    "MADDPG, broadcast OU": {"algo": "maddpg", "ou_corr": 1.0},
    "FLE (paper's text)": {"algo": "fle", "mi_coef": 0.0},
    "FLE, fle's defaults (mi_coef 1)": {"algo": "fle", "mi_coef": 1.0},
}
# the planned comparisons of each task, one Holm family: (name, arm a, arm b)
PLANNED = [("V1", "FLE (paper's text)", "MADDPG (independent OU)"),
           ("V2", "FLE, fle's defaults (mi_coef 1)", "MADDPG (independent OU)"),
           ("V3", "MADDPG, broadcast OU", "MADDPG (independent OU)"),
           ("V4", "FLE, fle's defaults (mi_coef 1)", "MADDPG, broadcast OU")]
LEVEL = 0.05


def arm_of(config: dict) -> str | None:
    for label, want in ARMS.items():
        if all(config.get(k, 0.0) == v for k, v in want.items()):
            return label
    return None


def favours(c: Comparison, diff: float) -> int:
    """+1 if a is ahead of b with Holm p < LEVEL by both tests, -1 if b is, else 0."""
    if c.p_holm < LEVEL and c.p_mw_holm < LEVEL:
        return 1 if diff > 0 else -1
    return 0


def verdict(learned: list[float], tests: dict[str, int]) -> str:
    """The spec's verdict rules (configs/vmas.yaml's header), in its order."""
    if not any(p < LEVEL for p in learned):
        return "nothing learns"
    latent = (tests.get("V1") == 1 or tests.get("V2") == 1) and tests.get("V4") != -1
    shared = tests.get("V3") == 1 and tests.get("V4") != 1
    if latent:
        return "FLE's latent helps"
    if shared:
        return "shared noise suffices"
    return "no difference at this budget"


def task_summary(env: str, agents: int, arms: dict[str, list]) -> dict:
    steps = {r.config["steps"] for rs in arms.values() for r in rs}
    if len(steps) != 1:
        raise SystemExit(f"error: {env} N = {agents}: expected one budget, found {sorted(steps)}")
    budget = steps.pop()
    stat_cols = sorted({c for rs in arms.values() for r in rs for c in (r.rows[0] if r.rows else {}) if c.startswith("eval/")
                        and c not in ("eval/return_mean", "eval/return_se")
                        and not c.startswith("eval/mode_")})
    rows, finals = [], {}
    for label, rs in ((label, rs) for label, rs in arms.items() if rs):  # the arms that ran
        first, finals[label] = first_and_final(rs, "eval/return_mean")
        final = finals[label]
        rows.append({"arm": label, "seeds": len(rs), "first": mean_se(first), "final": mean_se(final),
                     "above_first_p": welch_above(final, first),
                     "stats": {c: mean_se([final_value(r, c, "metrics") for r in rs]) for c in stat_cols},
                     "train_return": mean_se([mean_between(r, "train/episode_return", 0, budget) for r in rs]),
                     "corr": mean_se([mean_between(r, "explore/corr", 0, budget) for r in rs]),
                     "wall_s": mean_se([final_value(r, "wall_s", "metrics") for r in rs])})
    tests = [(n, a, b, compare(finals[a], finals[b])) for n, a, b in PLANNED if a in finals and b in finals]
    adjust([c for *_, c in tests])
    signs = {n: favours(c, float(np.mean(finals[a]) - np.mean(finals[b]))) for n, a, b, c in tests}
    complete = len(tests) == len(PLANNED) and all(r["seeds"] >= 5 for r in rows)
    return {"env": env, "agents": agents, "steps": budget, "rows": rows, "finals": finals, "tests": tests,
            "stat_cols": stat_cols, "favours": signs,
            "verdict": verdict([r["above_first_p"] for r in rows], signs) if complete else "incomplete"}


def winners(s: dict) -> str:
    """Which arm each decided comparison favours ("V1, V2: arm; V4: arm"), or "none": the verdict
    rules name only the outcomes the spec hoped for, so a task where the baseline side wins reads
    "no difference" by them; this says who won."""
    by_arm: dict[str, list[str]] = {}
    for name, a, b, _ in s["tests"]:
        if s["favours"][name]:
            by_arm.setdefault(a if s["favours"][name] == 1 else b, []).append(name)
    return "; ".join(f"{', '.join(ns)}: {arm}" for arm, ns in by_arm.items()) or "none"


def task_markdown(s: dict) -> list[str]:
    cols = s["stat_cols"]
    lines = [f"## {s['env']}, N = {s['agents']}: {s['verdict']}", "",
             "| arm | seeds | first | final | p above first | " + " | ".join(f"final {c}" for c in cols)
             + (" | " if cols else "") + "train return | corr | wall s |",
             "| --- " * (8 + len(cols)) + "|"]
    for r in s["rows"]:
        stats = "".join(f"{fmt(*r['stats'][c])} | " for c in cols)
        lines.append(f"| {r['arm']} | {r['seeds']} | {fmt(*r['first'])} | {fmt(*r['final'])} | "
                     f"{fmt_p(r['above_first_p'])} | {stats}{fmt(*r['train_return'])} | "
                     f"{fmt(*r['corr'], digits=3)} | {fmt(*r['wall_s'], digits=0)} |")
    lines += ["", "| | a | b | a - b | t | p (Welch) | U | p (MW) | Holm p (Welch) | Holm p (MW) | favours |",
              "| --- " * 11 + "|"]
    for name, a, b, c in s["tests"]:
        diff = np.mean(s["finals"][a]) - np.mean(s["finals"][b])
        who = {1: "a", -1: "b", 0: "neither"}[s["favours"][name]]
        lines.append(f"| {name} | {a} | {b} | {diff:.2f} | {c.t:.2f} | {fmt_p(c.p)} | {c.u:.1f} | {fmt_p(c.p_mw)} | "
                     f"{fmt_p(c.p_holm)} | {fmt_p(c.p_mw_holm)} | {who} |")
    return lines + [""]


def plot(s: dict, arms: dict[str, list], out: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, (label, rs) in enumerate(arms.items()):
        draw_band(ax, rs, "env_steps", "eval/return_mean", label, color=f"C{i}")
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation return")
    ax.set_title(f"{s['env']}, N = {s['agents']}: mean ± s.e. over seeds ({s['verdict']})", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    # not curves_*: `fle report` writes its own learning curves under that name in the same folder
    fig.savefig(out / f"comparisons_{s['env'].replace(':', '_')}_n{s['agents']}.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", help="the sweep folder (or its committed copy)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        runs, _ = find_runs([args.sweep])
    except ConfigError as e:
        print(f"vmas_summary: {e}", file=sys.stderr)
        return 2
    tasks: dict[tuple, dict[str, list]] = {}
    for r in runs:
        label = arm_of(r.config)
        if label is not None and r.complete:
            tasks.setdefault((r.config["env"], r.config["agents"]), {a: [] for a in ARMS})[label].append(r)
    if not tasks:
        print(f"vmas_summary: no complete runs of the spec's arms under '{args.sweep}'", file=sys.stderr)
        return 2
    summaries = []
    for (env, agents), arms in sorted(tasks.items()):
        s = task_summary(env, agents, arms)
        plot(s, arms, out)
        summaries.append(s)
    lines = ["# FLE on VMAS: issue 29's spec (configs/vmas.yaml)", "",
             f"`python scripts/vmas_summary.py {' '.join(sys.argv[1:] if argv is None else argv)}`; summary on {cpu_model()} (the runs' "
             "machine is in provenance.json). Mean ± s.e. over seeds. `first`, `final`: the first and last "
             "evaluation in metrics.csv (20 episodes; baselines without noise, FLE with sampled z_g); `p above "
             "first`: Welch, one-sided; `train return`: training episodes' return over the run; `corr`: the "
             "cross-agent correlation of what exploration added (explore/corr) over the run; `favours`: Holm p "
             f"< {LEVEL} by both tests. Verdict rules: the spec's header; `decided`: the planned comparisons "
             "that favour an arm, and which.", "",
             "| task | budget | verdict | decided |", "| --- | --- | --- | --- |"]
    lines += [f"| {s['env']}, N = {s['agents']} | {s['steps']:,} | {s['verdict']} | {winners(s)} |" for s in summaries]
    lines.append("")
    for s in summaries:
        lines += task_markdown(s)
    (out / "comparisons.md").write_text("\n".join(lines))
    (out / "comparisons.json").write_text(json.dumps([{
        "env": s["env"], "agents": s["agents"], "steps": s["steps"], "verdict": s["verdict"], "decided": winners(s),
        "arms": s["rows"],
        "finals": s["finals"], "tests": [{"name": n, "a": a, "b": b, "favours": s["favours"][n], **c.row()}
                                         for n, a, b, c in s["tests"]]} for s in summaries],
        indent=1, default=float) + "\n")
    print((out / "comparisons.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
