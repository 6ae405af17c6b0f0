"""A causal test by forks (issue 28; configs/coordinated_fork.yaml): train each seed's base run to
the fork point, fork it into arms that differ in one setting from there (`fle train --fork`),
train each arm in stages, and read each checkpoint with ``scripts/latent_decorrelation.py``.
``summary`` reads the runs and the readings out as the spec fixed them.

    python scripts/fork_study.py run SPEC --out RUNS [--workers 2]
    python scripts/fork_study.py summary SPEC --runs RUNS --out RESULTS --commit COMMIT [--along STEPS]

``run`` is resumable: a base or stage that is complete is kept, a stopped one resumed, a fork
stopped before its first checkpoint forked again; a reading that exists is kept. Each base and
each arm's chain of stages is one job; ``--workers`` run at a time, each process on one torch
thread (the runs' own ``torch_threads``).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from collect_sweep import provenance  # noqa: E402  (the sweeps' record of commit, machine, releases)
from coordinated_summary import by_window  # noqa: E402  (the descriptive table along the run)

from fle.analysis.runs import Run, at_last_eval, first_and_final, mean_between  # noqa: E402
from fle.analysis.stats import adjust, compare, mean_se, welch_above  # noqa: E402
from fle.analysis.tables import fmt, fmt_p  # noqa: E402
from fle.runs import RunFolder, read_metrics  # noqa: E402
from fle.system import cpu_model  # noqa: E402

FLE = [sys.executable, "-m", "fle"]
CONTROL = "as_trained"  # the spec's arm with no change, every comparison's reference
EVAL = "eval/return_mean"  # the evaluation's return: its rows are the evaluations


def fail(message: str) -> None:
    print(f"fork_study: {message}", file=sys.stderr)
    sys.exit(2)


def read_spec(path: str) -> dict:
    try:
        spec = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        fail(f"spec '{path}' cannot be read ({type(exc).__name__})")
    for key in ("base", "stages", "arms", "readout"):
        if not isinstance(spec, dict) or key not in spec:
            fail(f"spec '{path}' has no '{key}' (expected base, stages, arms, readout)")
    if CONTROL not in spec["arms"]:
        fail(f"spec '{path}' has no arm '{CONTROL}' (the control every arm is compared with)")
    if sorted(spec["stages"]) != spec["stages"] or spec["stages"][0] <= spec["base"]["steps"]:
        fail("stages must rise, each above the base's steps")
    return spec


def status(run: Path) -> tuple[str, int]:
    s = RunFolder(run).status()
    return s.get("status", ""), int(s.get("env_steps", 0))


def train(args: list[str], log: Path) -> None:
    with log.open("a") as fh:
        subprocess.run([*FLE, "train", *args, "--no-progress"], stdout=fh, stderr=subprocess.STDOUT, check=True)


def read(run: Path, steps: int, out: Path, readout: dict) -> None:
    """``latent_decorrelation`` at the run's checkpoint of ``steps`` env steps, once."""
    if out.exists():
        return
    if status(run) != ("complete", steps):
        raise RuntimeError(f"'{run}' is not complete at {steps} env steps")
    # a process of its own: the reading seeds the global generators, which threads would share
    done = subprocess.run([sys.executable, str(Path(__file__).with_name("latent_decorrelation.py")), str(run),
                           "--episodes", str(readout["episodes"]), "--seed", str(readout["seed"]), "--json", str(out)],
                          capture_output=True, text=True)
    if done.returncode:
        raise RuntimeError(f"latent_decorrelation failed on '{run}': {done.stderr.strip()[-300:]}")


def base_job(spec: dict, root: Path, seed: int) -> None:
    run, steps = root / "base" / f"s{seed}", spec["base"]["steps"]
    state, at = status(run)
    if not (state == "complete" and at == steps):
        if (run / "checkpoints" / "latest.pt").exists():
            train(["--resume", str(run), "--steps", str(steps)], root / "logs" / f"base_s{seed}.log")
        else:
            train(["--config", spec["base"]["config"], "--set", f"seed={seed}", "--steps", str(steps),
                   "--out", str(run), "--overwrite"], root / "logs" / f"base_s{seed}.log")
    read(run, steps, root / "readouts" / f"base_s{seed}_{steps}.json", spec["readout"])


def arm_job(spec: dict, root: Path, arm: str, seed: int) -> None:
    run, base = root / arm / f"s{seed}", root / "base" / f"s{seed}"
    sets = [a for k, v in spec["arms"][arm].items() for a in ("--set", f"{k}={v}")]
    log = root / "logs" / f"{arm}_s{seed}.log"
    for stage in spec["stages"]:
        state, at = status(run)
        if not (state == "complete" and at >= stage):
            if (run / "checkpoints" / "latest.pt").exists():
                train(["--resume", str(run), "--steps", str(stage)], log)
            else:  # never forked, or stopped before its first checkpoint
                train(["--fork", str(base), "--out", str(run), "--steps", str(stage), "--overwrite", *sets], log)
        read(run, stage, root / "readouts" / f"{arm}_s{seed}_{stage}.json", spec["readout"])


def run_all(spec: dict, root: Path, workers: int) -> int:
    (root / "logs").mkdir(parents=True, exist_ok=True)
    (root / "readouts").mkdir(exist_ok=True)
    seeds = spec["base"]["seeds"]
    with ThreadPoolExecutor(workers) as pool:
        for f in [pool.submit(base_job, spec, root, s) for s in seeds]:
            f.result()
        # the control's chains first: if the session ends midway, every arm has its reference
        jobs = [pool.submit(arm_job, spec, root, arm, s) for arm in spec["arms"] for s in seeds]
        failed = [f.exception() for f in jobs if f.exception() is not None]
    for exc in failed:
        print(f"fork_study: {exc}", file=sys.stderr)
    return 1 if failed else 0


# -- summary ------------------------------------------------------------------------------------
# The comparisons of the specs written before `families` existed (configs/coordinated_fork*.yaml at
# 200,000 steps): each arm against the control. A spec's own `families` replaces them.
FAMILIES = {"primary": {"K1": ["no_usage", CONTROL, "common_corr"], "K2": ["team_usage", CONTROL, "common_corr"]},
            "secondary": {"L1": ["no_usage", CONTROL, "captures_last"], "L2": ["team_usage", CONTROL, "captures_last"],
                          "L3": ["no_usage", CONTROL, "final"], "L4": ["team_usage", CONTROL, "final"]}}
METRIC_NAMES = {"common_corr": "common_corr at the last stage", "captures_last": "joint captures per training "
                "episode, the last stage's window", "final": "final evaluation return"}
READ_COLUMNS = ("common_corr", "full_corr", "full_std", "decoder_std", "skip_std", "saturated")


def reading(root: Path, name: str) -> dict:
    path = root / "readouts" / f"{name}.json"
    if not path.exists():
        fail(f"no reading '{path}': run `fork_study.py run` to the end first")
    rows = json.loads(path.read_text())
    return rows[0] if isinstance(rows, list) else rows


def as_run(path: Path) -> Run:
    return Run(path, {}, "", 0, read_metrics(path / "metrics.csv"), None)


def window(spec: dict) -> tuple[int, int]:
    """The captures' last window: the spec's ``window`` steps before the last stage, or (older specs)
    the last stage's own span."""
    last = spec["stages"][-1]
    if "window" in spec:
        return last - int(spec["window"]), last
    return (spec["stages"][-2] if len(spec["stages"]) > 1 else spec["base"]["steps"]), last


def run_values(spec: dict, path: Path) -> dict:
    """What metrics.csv says of one run: captures in the windows, the first and final evaluations."""
    last = spec["stages"][-1]
    if status(path) != ("complete", last):
        fail(f"'{path}' is not complete at {last} env steps")
    r = as_run(path)
    start, end = window(spec)
    if at_last_eval(r, "env_steps", EVAL) != last:
        fail(f"'{path}': its last evaluation is not at {last:,} env steps (the final evaluation the spec reads)")
    (first,), (final,) = first_and_final([r], EVAL)
    values = {"captures_last": mean_between(r, "train/captures", start, end), "first": first, "final": final,
              # Waterworld's joint captures, which the learning rule reads (NaN where not logged)
              "final_captures": at_last_eval(r, "eval/captures", EVAL),
              "explore_corr_last": mean_between(r, "explore/corr", start, end),
              "explore_std_last": mean_between(r, "explore/action_std", start, end)}
    if not math.isnan(mean := at_last_eval(r, "eval_mean/return_mean", EVAL)):  # FLE at z_g = mu, descriptive
        values["final_mean"] = mean
    if "first_window" in spec:
        values["captures_first"] = mean_between(r, "train/captures", 0, int(spec["first_window"]))
    return values


def per_seed(spec: dict, root: Path) -> dict:
    """Per arm and seed, the spec's metrics and the readings at every stage; per reference (committed
    runs, not run by the study) and seed, what their metrics.csv say."""
    last = spec["stages"][-1]
    out = {}
    for arm in spec["arms"]:
        for seed in spec["base"]["seeds"]:
            run = root / arm / f"s{seed}"
            values = run_values(spec, run)
            stages = {spec["base"]["steps"]: reading(root, f"base_s{seed}_{spec['base']['steps']}")}
            stages.update({s: reading(root, f"{arm}_s{seed}_{s}") for s in spec["stages"]})
            values["read"] = {s: {c: stages[s][c] for c in READ_COLUMNS} for s in stages}
            values["common_corr"] = stages[last]["common_corr"]
            values["forked_from"] = RunFolder(run).status().get("forked_from", {})
            out.setdefault(arm, {})[seed] = values
    for name, template in spec.get("references", {}).items():
        if name in spec["arms"] or name == "base":
            fail(f"reference '{name}' has an arm's name: name the committed runs apart from the study's arms")
        for seed in spec["base"]["seeds"]:
            path = Path(template.format(seed=seed))
            if not (path / "metrics.csv").exists():
                fail(f"reference '{name}': no metrics.csv in '{path}'")
            out.setdefault(name, {})[seed] = run_values(spec, path)
    return out


def learns(spec: dict, data: dict) -> dict | None:
    """The spec's learning rule on one arm: its final evaluation above its first (Welch, one-sided,
    over seeds), and the seeds whose final evaluation makes at least ``min_captures`` joint captures."""
    rule = spec.get("learns")
    if not rule:
        return None
    d = data[rule["arm"]]
    seeds = spec["base"]["seeds"]
    if any(math.isnan(d[s]["final_captures"]) for s in seeds):
        fail(f"learns: arm '{rule['arm']}' logs no eval/captures (the rule counts joint captures: a Waterworld run)")
    final, first = [d[s]["final"] for s in seeds], [d[s]["first"] for s in seeds]
    p = welch_above(final, first)
    if not math.isfinite(p):
        fail(f"learns: Welch's t of '{rule['arm']}''s final evaluations over its first is undefined "
             f"({final} against {first})")
    catching = [s for s in seeds if d[s]["final_captures"] >= rule["min_captures"]]
    verdict = p < rule["p"] and len(catching) >= rule["seeds"]
    return {"arm": rule["arm"], "p_final_above_first": p, "seeds_catching": catching, "learns": verdict, **rule}


def summary(spec: dict, spec_path: str, root: Path, out: Path, commit: str, along: int | None = None) -> int:
    data = per_seed(spec, root)
    seeds = spec["base"]["seeds"]
    family = {}
    own = "families" in spec
    for members in spec.get("families", FAMILIES).values():
        comps = []
        for name, (arm, ref, metric) in members.items():
            if not own and (arm not in data or ref not in data):  # an arm an older spec does not run
                continue
            if arm not in data or ref not in data or metric not in METRIC_NAMES:
                fail(f"families: {name} = [{arm}, {ref}, {metric}]: expected an arm or reference of the spec "
                     f"({', '.join(data)}) twice and a metric ({', '.join(METRIC_NAMES)})")
            a = [data[arm][s][metric] for s in seeds]
            b = [data[ref][s][metric] for s in seeds]
            if not all(math.isfinite(v) for v in a + b):  # a window without rows, a column not logged
                fail(f"{name}: {metric} is not a number in every seed of '{arm}' and '{ref}' ({a} against {b})")
            c = compare(a, b)
            comps.append(c)
            family[name] = {"arm": arm, "reference": ref, "metric": metric,
                            "difference": float(sum(a) / len(a) - sum(b) / len(b)), "a": a, "b": b, "comparison": c}
        adjust(comps)
    rule = learns(spec, data)
    out.mkdir(parents=True, exist_ok=True)
    stages = [spec["base"]["steps"], *spec["stages"]]
    start, end = window(spec)
    extra = [m for m in ("captures_first", "final_mean") if any(m in data[a][seeds[0]] for a in spec["arms"])]
    extra += ["explore_std_last"] if "window" in spec else []
    extra_names = {"captures_first": "captures / training episode, first window", "final_mean": "final evaluation, z_g = mu",
                   "explore_std_last": "explore/action_std, last window"}
    names = {**METRIC_NAMES, "captures_last": f"joint captures per training episode, {start:,}-{end:,}"} \
        if "window" in spec else METRIC_NAMES
    lines = [f"# {spec_path}: forks at {spec['base']['steps']:,} env steps", "",
             f"Read by `scripts/fork_study.py summary` (CPU: {cpu_model()}). Mean ± s.e. over seeds "
             f"{', '.join(map(str, seeds))}; Welch's t and Mann-Whitney U, two-sided, Holm within each family.", "",
             "| arm | " + " | ".join(f"common_corr at {s:,}" for s in stages) + " | full corr at the end | "
             "captures / training episode, last window | final evaluation | explore/corr, last window |"
             + "".join(f" {extra_names[m]} |" for m in extra),
             "| --- " * (len(stages) + 5 + len(extra)) + "|"]
    for arm in spec["arms"]:
        d = data[arm]
        cells = [fmt(*mean_se([d[s]["read"][st]["common_corr"] for s in seeds])) for st in stages]
        lines.append(f"| {arm} | " + " | ".join(cells) + " | "
                     + " | ".join(fmt(*mean_se([d[s][m] if m != "full_corr" else d[s]["read"][stages[-1]]["full_corr"]
                                                for s in seeds]))
                                  for m in ("full_corr", "captures_last", "final", "explore_corr_last", *extra)) + " |")
    for ref in spec.get("references", {}):
        d = data[ref]
        lines.append(f"| {ref} (committed runs) | " + " | ".join("" for _ in stages) + " | | "
                     + " | ".join(fmt(*mean_se([d[s][m] for s in seeds]))
                                  for m in ("captures_last", "final", "explore_corr_last")) + " |"
                     + "".join(f" {fmt(*mean_se([d[s][m] for s in seeds])) if m in d[seeds[0]] else ''} |"
                               for m in extra))
    if "window" in spec:
        lines += ["", f"The last window is {start:,}-{end:,} env steps"
                  + (f"; the first, 0-{int(spec['first_window']):,}." if "first_window" in spec else ".")]
    lines += ["", "| | comparison | difference | Welch p | Mann-Whitney p | Holm (Welch) | Holm (MW) |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, f in family.items():
        c = f["comparison"]
        lines.append(f"| {name} | {f['arm']} − {f['reference']}, {names[f['metric']]} | {f['difference']:+.3g} | "
                     f"{fmt_p(c.p)} | {fmt_p(c.p_mw)} | {fmt_p(c.p_holm)} | {fmt_p(c.p_mw_holm)} |")
    if rule:
        lines += ["", f"Learning rule ({rule['arm']}): final evaluation above the first, Welch one-sided over seeds, "
                  f"p {fmt_p(rule['p_final_above_first'])}; seeds whose final evaluation makes at least "
                  f"{rule['min_captures']} joint captures per episode: {len(rule['seeds_catching'])} of {len(seeds)} "
                  f"({', '.join(f's{s}' for s in rule['seeds_catching']) or 'none'}). "
                  f"By the rule: {'learns' if rule['learns'] else 'does not learn'}."]
    if along:  # descriptive: each arm (and reference) per window of `along` steps, from step 0
        runs_of = {arm: [as_run(root / arm / f"s{s}") for s in seeds] for arm in spec["arms"]}
        runs_of.update({ref: [as_run(Path(t.format(seed=s))) for s in seeds]
                        for ref, t in spec.get("references", {}).items()})
        lines += ["", *by_window(runs_of, stages[-1], along, "captures")]
    lines += ["", "Per seed (common_corr at each stage; captures; final evaluation):", ""]
    for arm in spec["arms"]:
        for s in seeds:
            d = data[arm][s]
            lines.append(f"- {arm} s{s}: " + ", ".join(f"{d['read'][st]['common_corr']:+.2f}" for st in stages)
                         + f"; {d['captures_last']:.2f}; {d['final']:.1f}")
    for ref in spec.get("references", {}):
        for s in seeds:
            d = data[ref][s]
            lines.append(f"- {ref} s{s}: {d['captures_last']:.2f}; {d['final']:.1f}")
    (out / "comparisons.md").write_text("\n".join(lines) + "\n")
    dump = {"spec": spec_path, "cpu": cpu_model(), "seeds": seeds,
            "per_seed": {arm: {str(s): {k: v for k, v in d.items()} for s, d in data[arm].items()} for arm in data},
            "comparisons": {k: {**{x: y for x, y in f.items() if x != "comparison"}, **f["comparison"].row()}
                            for k, f in family.items()}}
    if rule:
        dump["learns"] = rule
    (out / "comparisons.json").write_text(json.dumps(dump, indent=1, default=float) + "\n")
    shutil.copytree(root / "readouts", out / "readouts", dirs_exist_ok=True)
    for arm in ["base", *spec["arms"]]:
        for s in seeds:
            dst = out / "runs" / arm / f"s{s}"
            dst.mkdir(parents=True, exist_ok=True)
            for name in ("config.yaml", "metrics.csv", "run.json"):
                shutil.copy2(root / arm / f"s{s}" / name, dst / name)
    runs = [str(root / arm / f"s{s}") for arm in ["base", *spec["arms"]] for s in seeds]
    # each run's own training time (its last row's wall_s): the study ran two at a time
    wall = sum(float(read_metrics(Path(r) / "metrics.csv")[-1]["wall_s"]) for r in runs)
    record = provenance({"started": None, "wall_s": None}, commit, runs)
    (out / "provenance.json").write_text(json.dumps({**record, "runs_wall_s": round(wall, 1)}, indent=1) + "\n")
    print((out / "comparisons.md").read_text())
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("spec")
    r.add_argument("--out", required=True)
    r.add_argument("--workers", type=int, default=2)
    s = sub.add_parser("summary")
    s.add_argument("spec")
    s.add_argument("--runs", required=True)
    s.add_argument("--out", required=True)
    s.add_argument("--commit", required=True, help="the commit of the package the runs were made with")
    s.add_argument("--along", type=int, metavar="STEPS", help="a descriptive table along the run, per window of STEPS")
    args = p.parse_args(argv)
    spec = read_spec(args.spec)
    if args.command == "run":
        if args.workers < 1:
            fail(f"--workers: got {args.workers}, expected 1 or more")
        return run_all(spec, Path(args.out), args.workers)
    if args.along is not None and args.along < 1:
        fail(f"--along: got {args.along}, expected a window of 1 env step or more")
    return summary(spec, args.spec, Path(args.runs), Path(args.out), args.commit, args.along)


if __name__ == "__main__":
    sys.exit(main())
