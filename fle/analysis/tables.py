"""The tables of a report: the summary per setting and arm (``summarise``, ``markdown``), the
CSV files, the paper's Table 1 beside the runs (``paper_table``) and where an arm starts to
learn (``onset``)."""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml

from fle.analysis.runs import (DIAGNOSTICS, HEATMAP, MODE_PREFIX, OTHER_MODES, Group, Missing, at_last_eval, curve,
                               final_value, number, other_mode_value, setting_label)
from fle.analysis.stats import Comparison, adjust, compare, finite, mean_se, within_run_split
from fle.evalmodes import EVAL_MODES, PRIMARY_PREFIX, mode_prefix

# Modes that are failures rather than an answer: the within-run split is measured between the
# other modes (``not_turned`` in Turnplate, ``collided`` in Two Cars).
DEFAULT_FAILURE_MODES = "not_turned,collided"
DEFAULT_STATS = "eval/turned,eval/passed"
# The paper's Table 1 (``fle/paper_results.yaml``, beside the package's modules).
PAPER_RESULTS = Path(__file__).parent.parent / "paper_results.yaml"
PAPER_ENV_PRESET = "paper"  # Table 1's settings are the envs' paper presets
FLE = "fle"
# The arms a spec runs with `fle`'s own defaults (the latent study's choice) beside the paper's
# FLE: their sweep points set algo_defaults: true (configs/sweeps/table1.yaml).
WITH_DEFAULTS = "algo_defaults=True"


TEST_HEAD = ["t", "dof", "p (Welch)", "U", "p (MW)", "Holm p (Welch)", "Holm p (MW)"]


def test_cells(row: dict) -> list[str]:
    """``TEST_HEAD``'s cells from a row holding ``Comparison.row()``."""
    return [fmt_num(row["t"]), fmt_num(row["dof"], 1), fmt_p(row["p"]), fmt_num(row["U"], 1), fmt_p(row["p_mw"]),
            fmt_p(row["p_holm"]), fmt_p(row["p_mw_holm"])]



def summarise(groups: list[Group], metric: str, stats: list[str], modes: list[str], source: str,
              failure_modes: set[str], baseline: str | None) -> tuple[list[dict], list[dict]]:
    """One row per group and one per run, as flat dicts of numbers and names."""
    group_rows, run_rows, finals = [], [], {}
    for g in groups:
        per_run = []
        for r in g.runs:
            row = {"env": g.env, "agents": g.agents, "env_preset": g.env_preset, "arm": g.arm, "algo": g.algo,
                   "seed": r.config.get("seed"), "status": r.status, "env_steps": r.env_steps,
                   "path": str(r.path), metric: final_value(r, metric, source),
                   "replay_restarts": " ".join(map(str, r.replay_restarts))}
            row.update({d: at_last_eval(r, d, metric) for d in DIAGNOSTICS})
            for column, modes_of in OTHER_MODES.items():
                row[column], row[f"{column} name"] = other_mode_value(r, metric, modes_of, source)
            row.update({s: final_value(r, s, source) for s in stats})
            shares = {m: final_value(r, MODE_PREFIX + m, source) for m in modes}
            row.update({MODE_PREFIX + m: v for m, v in shares.items()})
            row["split"] = within_run_split(shares, failure_modes)
            # each pair's own split, averaged over the pairs (`fle inspect modes`): with several
            # pairs the pooled shares above also count pairs that pass different ways
            row["pair_split"] = (float(np.nanmean([within_run_split({k: number(v) for k, v in pair.items()},
                                                                    failure_modes) for pair in r.modes["pairs"]]))
                                 if r.modes and r.modes["pairs"] else math.nan)
            row.update({f"heatmap/{h}": number(r.heatmap["shares"].get(h)) if r.heatmap else math.nan
                        for h in HEATMAP})
            per_run.append((r, row))
            run_rows.append(row)
        done = [row for r, row in per_run if r.complete]
        finals[g.setting, g.arm] = [row[metric] for row in done]
        out = {"env": g.env, "agents": g.agents, "env_preset": g.env_preset, "arm": g.arm, "algo": g.algo,
               "seeds": len(finite(finals[g.setting, g.arm])), "incomplete": len(g.incomplete), "metric": metric}
        out["mean"], out["se"] = mean_se(finals[g.setting, g.arm])
        for name in [*DIAGNOSTICS, *stats, *(MODE_PREFIX + m for m in modes), "split", "pair_split",
                     *(f"heatmap/{h}" for h in HEATMAP), *OTHER_MODES]:
            out[f"{name} mean"], out[f"{name} se"] = mean_se(row[name] for row in done)
        for column in OTHER_MODES:  # which mode the column holds for this arm
            out[f"{column} name"] = " ".join(sorted({row[f"{column} name"] for row in done} - {""}))
        out["point settings"] = g.point_settings()
        out["mixed settings"] = " ".join(g.mixed_settings())
        group_rows.append(out)
    if baseline is not None:
        tests = []
        for out in group_rows:
            base = finals.get(((out["env"], out["agents"], out["env_preset"]), baseline))
            out["baseline"] = baseline if base is not None else ""
            tests.append(compare(finals[(out["env"], out["agents"], out["env_preset"]), out["arm"]], base)
                         if base is not None and out["arm"] != baseline else Comparison())
        adjust(tests)  # the family: every arm against the baseline, in every setting of the report
        for out, c in zip(group_rows, tests):
            out.update(c.row())
    return group_rows, run_rows


def fmt(mean: float, se: float, digits: int = 2) -> str:
    if math.isnan(mean):
        return "–"
    return f"{mean:.{digits}f}" if math.isnan(se) else f"{mean:.{digits}f} ± {se:.{digits}f}"


def fmt_p(p: float) -> str:
    return "–" if math.isnan(p) else f"{p:.3g}"


def fmt_num(x: float, digits: int = 2) -> str:
    return "–" if math.isnan(x) else f"{x:.{digits}f}"


def markdown(group_rows: list[dict], run_rows: list[dict], missing: list[Missing], metric: str,
             stats: list[str], modes: list[str], source: str, baseline: str | None) -> str:
    """One table per environment, with the columns that environment's runs have."""
    where = "the last evaluation in metrics.csv" if source == "metrics" else "eval.json"
    lines = [f"Final `{metric}` (from {where}): mean ± standard error over the complete seeds (n = *seeds*). "
             "`z_spread`, `action_std`: `fle/z_spread` and `explore/action_std` at the last evaluation, "
             "mean ± s.e. over seeds. Mode shares: each run's share of episodes from one fixed start, averaged "
             "over seeds; *split*: the within-policy mode split, the smaller coordinated mode's share of the "
             "run's successful episodes (0: it always gives the same answer, 0.5: half and half), averaged "
             "over seeds; *pair_split*: the same split for each pair of cars apart (`fle inspect modes`, at the "
             "final step), averaged over the pairs and then the seeds that have one. *same_target*, "
             "*both_target_1*, *both_target_2* (the didactic scene): "
             "`fle inspect heatmap`'s shares of latent samples at the final step in which both agents head "
             "for the same target, for target 1 and for target 2, averaged over the seeds that have one."]
    others = other_modes_shown(metric, source)
    if others:
        lines[0] += (f" `{metric}` is each run's primary evaluation mode: FLE with {EVAL_MODES['sample'].label} "
                     f"(or the run's `eval_latent`), the baselines {EVAL_MODES['plain'].label}. *{other_mode_label('second_mode')}* "
                     f"(second_mode in summary.csv): the same at the last evaluation in the other mode, FLE with {EVAL_MODES['mean'].label} "
                     f"(`{mode_prefix('mean')}/`), the baselines {EVAL_MODES['noisy'].label} "
                     f"(`{mode_prefix('noisy')}/`); *{other_mode_label('prior_mode')}* (prior_mode): FLE with {EVAL_MODES['prior'].label} "
                     f"(`{mode_prefix('prior')}/`); mean ± s.e. over seeds, – where the runs did not log "
                     "the mode (runs from before it, or `eval_modes: primary`).")
    if baseline is not None:
        lines[0] += (f" *t*, *dof*, *p (Welch)*: Welch's t-test (unequal variances, two-sided) of each arm's final "
                     f"`{metric}` against `{baseline}` in the same setting, over seeds; – where undefined "
                     "(the baseline itself, fewer than 2 seeds on a side, or no spread on either). "
                     "*U*, *p (MW)*: the Mann-Whitney U test of the same seeds (two-sided; exact where a side "
                     "has at most 8 seeds and no ties); – where undefined (fewer than 2 seeds on a side, or "
                     "all values equal). *Holm p*: each test's p after Holm's correction over the table's "
                     f"comparisons (every arm against `{baseline}`, in every setting).")
    for env in dict.fromkeys(r["env"] for r in group_rows):
        rows = [r for r in group_rows if r["env"] == env]

        def has(name):
            return any(not math.isnan(r[f"{name} mean"]) for r in rows)

        shown = [d for d in DIAGNOSTICS if has(d)] + [s for s in stats if has(s)]
        shown_modes = [MODE_PREFIX + m for m in modes if has(MODE_PREFIX + m)]
        shown += shown_modes + (["split"] if shown_modes else [])
        shown += ["pair_split"] if has("pair_split") else []
        shown += [f"heatmap/{h}" for h in HEATMAP if has(f"heatmap/{h}")]
        shown += others
        presets = len({r["env_preset"] for r in rows}) > 1
        arm_head = "arm" if any(r["arm"] != r["algo"] for r in rows) else "algo"
        test = TEST_HEAD if baseline is not None else []
        head = ["agents", *(["env_preset"] if presets else []), arm_head, "seeds", metric, *test,
                *(other_mode_label(n) if n in OTHER_MODES else
                  n.removeprefix("eval/").removeprefix("fle/").removeprefix("explore/").removeprefix("heatmap/")
                  for n in shown)]
        lines += ["", f"## {env}", "", "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
        for r in rows:
            seeds = f"{r['seeds']}" + (f" (+{r['incomplete']} incomplete)" if r["incomplete"] else "")
            cells = [str(r["agents"]), *([r["env_preset"]] if presets else []), r["arm"], seeds,
                     fmt(r["mean"], r["se"])]
            if baseline is not None:
                cells += test_cells(r)
            cells += [fmt(r[f"{n} mean"], r[f"{n} se"], 3 if n in DIAGNOSTICS else 2) for n in shown]
            lines.append("| " + " | ".join(cells) + " |")
    if baseline is not None:
        absent = sorted({setting_label(r["env"], r["agents"], r["env_preset"]) for r in group_rows
                         if not r["baseline"]})
        if absent:
            lines += ["", f"No `{baseline}` runs (no t-test) in: {'; '.join(absent)}."]
    unnamed = unnamed_settings(group_rows)
    if unnamed:
        lines += ["", "Sweep-point settings that an arm's name leaves out (the same in all of the algorithm's "
                  "points of that setting, and not in every other algorithm's):", ""]
        lines += [f"- {label} {arm}: {extra}" for label, arm, extra in unnamed]
    mixed = [r for r in group_rows if r["mixed settings"]]
    if mixed:
        lines += ["", "Warning: the runs of these groups differ in more than the seed, and are averaged together:", ""]
        lines += [f"- {setting_label(r['env'], r['agents'], r['env_preset'])} {r['arm']}: {r['mixed settings']}"
                  for r in mixed]
    left_out = problems(run_rows, missing, metric)
    if left_out:
        lines += ["", "Runs not averaged:", "", *left_out]
    restarted = [r for r in run_rows if r["replay_restarts"]]
    if restarted:
        lines += ["", "Runs resumed with their replay buffer restarted empty (its checkpoint held none), so "
                  "valid but not the uninterrupted run from that step on (averaged with the others):", ""]
        lines += [f"- `{r['path']}`: at {r['replay_restarts'].replace(' ', ', ')} env steps" for r in restarted]
    return "\n".join(lines) + "\n"


def other_mode_label(column: str) -> str:
    """A table's heading of an other-mode column: its modes' labels (``z_g = mu / with training noise``)."""
    return " / ".join(EVAL_MODES[m].label for m in OTHER_MODES[column])


def other_modes_shown(metric: str, source: str) -> list[str]:
    """The other-mode columns of the tables: every one, for an ``eval/`` metric from metrics.csv
    (– in runs without it), else none."""
    return list(OTHER_MODES) if metric.startswith(PRIMARY_PREFIX + "/") and source == "metrics" else []


def unnamed_settings(group_rows: list[dict]) -> list[tuple[str, str, str]]:
    """(setting, arm, settings) for the point settings an arm's name leaves out, less those every
    arm of the setting has (a budget set per environment)."""
    by_setting: dict[tuple, list[dict]] = defaultdict(list)
    for r in group_rows:
        by_setting[r["env"], r["agents"], r["env_preset"]].append(r)
    out = []
    for setting, rows in by_setting.items():
        pieces = {r["arm"]: set(filter(None, r["point settings"].replace(" | ", ",").split(","))) for r in rows}
        common = set.intersection(*pieces.values())
        for r in rows:
            extra = sorted(pieces[r["arm"]] - common - set(r["arm"].split(",")))
            if extra:
                out.append((setting_label(*setting), r["arm"], ",".join(extra)))
    return out


def problems(run_rows: list[dict], missing: list[Missing], metric: str) -> list[str]:
    """Every run that is not in the means, with why: nothing is dropped without a line."""
    out = [f"- `{r['path']}`: {r['status']} at {r['env_steps']} env steps" for r in run_rows if r["status"] != "complete"]
    out += [f"- `{r['path']}`: complete, but no `{metric}` logged" for r in run_rows
            if r["status"] == "complete" and math.isnan(r[metric])]
    out += [f"- `{m.path}`: {m.status} in the sweep's sweep.json, no run folder" + (f" ({m.message})" if m.message else "")
            for m in missing]
    return out


def write_csv(path: Path, rows: list[dict]) -> None:
    header = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=header)
        w.writeheader()
        w.writerows({k: ("" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()} for r in rows)


def read_paper_results(path: Path = PAPER_RESULTS) -> dict:
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def paper_table(group_rows: list[dict], finals: dict, metric: str, paper: dict) -> tuple[str, list[dict]]:
    """Table 1's layout: per paper row, our final metric (the algorithms' own arms, the env's
    paper preset) above the paper's, and Welch's t and the Mann-Whitney U test of FLE against each
    other algorithm, Holm-adjusted over all of the table's comparisons."""
    algos = list(paper["algos"])
    ours = {(r["env"], r["agents"], r["arm"]): r for r in group_rows if r["env_preset"] == PAPER_ENV_PRESET}
    others = [a for a in algos if a != FLE]
    head = ["env", "N", "", *(paper["algos"][a] for a in algos), *(f"FLE vs {paper['algos'][a]}" for a in others)]
    lines = [f"Table 1 of the paper beside these runs. *ours*: final `{metric}` (the team's return per "
             "evaluation episode, summed over agents), mean ± s.e. over n complete seeds, each algorithm "
             f"without extra settings, env_preset `{PAPER_ENV_PRESET}`; *ours, fle defaults*, where run: FLE "
             f"and FLE w/o sharing with `fle`'s own defaults (points with {WITH_DEFAULTS}), tested against "
             "the other algorithms' rows above them (FLE w/o sharing: its own with the defaults); "
             f"*paper*: {paper['metric']}, mean ± s.e. "
             f"as printed ({paper['source']}; **bold**: the paper's best of the row). FLE vs X: Welch's t-test "
             "of our FLE seeds against X's (t, degrees of freedom, two-sided p), then the Mann-Whitney U "
             "test of the same seeds (U, two-sided p; exact where a side has at most 8 seeds and no ties); "
             "in brackets each p after Holm's correction over every FLE vs X cell of the table. Budgets "
             "differ from the paper's; see the sweep spec. *ours* is each algorithm's primary evaluation "
             f"mode (FLE with {EVAL_MODES['sample'].label}, the others {EVAL_MODES['plain'].label}); "
             f"*ours, {other_mode_label('second_mode')}*: the same seeds' final evaluation in the other "
             f"mode (FLE with {EVAL_MODES['mean'].label}, the others {EVAL_MODES['noisy'].label}), – where "
             "the runs did not log it (runs from before it).",
             "", "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    csv_rows, table, family = [], [], []

    def tests_of(env: str, n: int, fle_arm: str, arm_of_algo: dict[str, str]) -> list[str | Comparison]:
        """``fle_arm`` against each other algorithm's arm, as cells (a comparison is written once the
        family is complete and Holm's correction known); adds them to the family and the CSV rows."""
        cells: list[str | Comparison] = []
        for a in others:
            key_fle, key_a = ((env, n, PAPER_ENV_PRESET), fle_arm), ((env, n, PAPER_ENV_PRESET), arm_of_algo[a])
            if key_fle in finals and key_a in finals:
                c = compare(finals[key_fle], finals[key_a])
                family.append(c)
                cells.append(c)
                csv_rows.append({"env": env, "agents": n, "algo": f"{fle_arm} vs {arm_of_algo[a]}", "test": c})
            else:
                cells.append("not run")
        return cells

    for prow in paper["rows"]:
        env, n = prow["env"], int(prow["agents"])
        ours_cells, paper_cells = [], []
        for a in algos:
            r = ours.get((env, n, a))
            ours_cells.append("not run" if r is None else f"{fmt(r['mean'], r['se'])} (n = {r['seeds']})")
            mean, se = prow[a]
            paper_cells.append(f"**{mean} ± {se}**" if prow.get("best") == a else f"{mean} ± {se}")
            csv_rows.append({"env": env, "agents": n, "algo": a, "paper mean": mean, "paper se": se,
                             "paper ref": f"{prow['ref']}, {paper['algos'][a]}",
                             "ours mean": math.nan if r is None else r["mean"],
                             "ours se": math.nan if r is None else r["se"], "ours n": 0 if r is None else r["seeds"],
                             "ours second_mode mean": math.nan if r is None else r["second_mode mean"],
                             "ours second_mode se": math.nan if r is None else r["second_mode se"]})
        tests = tests_of(env, n, FLE, {a: a for a in others})
        label = "Waterworld" if env == "waterworld" else "Multi-Walker" if env == "multiwalker" else env
        table.append([label, str(n), "ours", *ours_cells, *tests])
        second = [ours.get((env, n, a)) for a in algos]
        table.append(["", "", f"ours, {other_mode_label('second_mode')}",
                      *("not run" if r is None else fmt(r["second_mode mean"], r["second_mode se"]) for r in second),
                      *([""] * len(others))])
        defaults = {a: f"{a},{WITH_DEFAULTS}" for a in algos if (env, n, f"{a},{WITH_DEFAULTS}") in ours}
        if FLE in defaults:
            cells = []
            for a in algos:
                r = ours.get((env, n, defaults.get(a, "")))
                cells.append("–" if r is None else f"{fmt(r['mean'], r['se'])} (n = {r['seeds']})")
                if r is not None:
                    csv_rows.append({"env": env, "agents": n, "algo": defaults[a], "ours mean": r["mean"],
                                     "ours se": r["se"], "ours n": r["seeds"]})
            tests = tests_of(env, n, defaults[FLE], {a: defaults.get(a, a) for a in others})
            table.append(["", "", "ours, fle defaults", *cells, *tests])
        table.append(["", "", "paper", *paper_cells, *([""] * len(others))])
    adjust(family)
    lines += ["| " + " | ".join(c if isinstance(c, str) else test_text(c) for c in row) + " |" for row in table]
    csv_rows = [{**{k: v for k, v in r.items() if k != "test"}, **r["test"].row()} if "test" in r else r
                for r in csv_rows]
    return "\n".join(lines) + "\n", csv_rows


def test_text(c: Comparison) -> str:
    """One FLE vs X cell: Welch's t-test, then the Mann-Whitney U test, each p with Holm's beside it."""
    welch_text = ("–" if math.isnan(c.t)
                  else f"t = {c.t:.2f}, dof {c.dof:.1f}, p = {fmt_p(c.p)} (Holm {fmt_p(c.p_holm)})")
    rank_text = "" if math.isnan(c.p_mw) else f"; U = {c.u:.1f}, p = {fmt_p(c.p_mw)} (Holm {fmt_p(c.p_mw_holm)})"
    return welch_text + rank_text


ONSET_P = 0.05


def onset(groups: list[Group], arm: str, metric: str, x_name: str) -> tuple[str, list[dict]]:
    """Per setting, ``arm``'s metric at each evaluation step after the first against the first
    (Welch's t over the complete seeds, and the Mann-Whitney U test beside it), and the smallest
    step with a higher mean and Welch's p < 0.05. Holm's correction runs over each setting's
    evaluations: each setting's onset is a question of its own."""
    rows, lines = [], [f"# Where `{arm}` starts to learn: `{metric}` at each evaluation against the first",
                       "", f"Welch's two-sided t-test over the seeds; onset: the first step with a higher "
                           f"mean and p < {ONSET_P}. *U*, *p (MW)*: the Mann-Whitney U test of the same seeds "
                           "(two-sided; exact where a side has at most 8 seeds and no ties). *Holm p*: each "
                           "test's p after Holm's correction over the setting's evaluations after the first "
                           "(the onset is found without it).", ""]
    for g in (g for g in groups if g.arm == arm):
        curves = [dict(zip(*curve(r, x_name, metric))) for r in g.complete]
        steps = sorted({x for c in curves for x in c})
        label = setting_label(*g.setting)
        if len(steps) < 2:
            lines += [f"## {label}", "", "fewer than two evaluations: no onset to find", ""]
            continue
        first = [c.get(steps[0], math.nan) for c in curves]
        f_mean, f_se = mean_se(first)
        found = None
        lines += [f"## {label}", "", f"first evaluation ({x_name} {steps[0]:.0f}): {fmt(f_mean, f_se)}, "
                  f"{len(finite(first))} seeds", "", f"| {x_name} | seeds | {metric} | {' | '.join(TEST_HEAD)} | "
                  "above the first |", "|" + " --- |" * (len(TEST_HEAD) + 4)]
        later = [[c.get(x, math.nan) for c in curves] for x in steps[1:]]
        tests = [compare(values, first) for values in later]
        adjust(tests)
        for x, values, c in zip(steps[1:], later, tests):
            m, se = mean_se(values)
            above = not math.isnan(c.p) and c.p < ONSET_P and m > f_mean
            if above and found is None:
                found = x
            rows.append({"env": g.env, "agents": g.agents, "env_preset": g.env_preset, "arm": arm, x_name: x,
                         "seeds": len(finite(values)), "mean": m, "se": se, "first_mean": f_mean, "t": c.t,
                         "dof": c.dof, "p": c.p, "above_first": above, **c.added()})
            lines.append(f"| {x:.0f} | {len(finite(values))} | {fmt(m, se)} | {' | '.join(test_cells(c.row()))} | "
                         f"{'yes' if above else 'no'} |")
        verdict = (f"onset: {found:.0f} {x_name}" if found is not None
                   else f"no onset within {steps[-1]:.0f} {x_name}")
        lines += ["", verdict, ""]
    return "\n".join(lines), rows
