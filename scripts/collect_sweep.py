"""Copy what a committed result needs from a sweep folder: per run its metrics.csv, run.json,
resolved config.yaml and, where `fle inspect heatmap` or `fle inspect modes` made one,
inspect/heatmap.json (without its per-sample arrays), inspect/modes.json and the final
checkpoint's evaluations that scripts/coordinated_summary.py wrote (no checkpoints,
replay data or TensorBoard files), with the points' point.yaml and the sweep's sweep.json,
under RESULTS_DIR/runs (so that `fle report RESULTS_DIR/runs` reads them as it read the
sweep), and RESULTS_DIR/provenance.json (commit, machine, releases, wall time; the machine is
the one collecting unless --cpu names the runs' own). Absolute paths become paths relative to
the sweep folder's parent, so that nothing names the machine it ran on.

    python scripts/collect_sweep.py runs/table1 results/table1 --commit 433be83
    python scripts/collect_sweep.py runs/table1 results/figure4 --commit 433be83 \\
        --points env=waterworld,agents=5 env=multiwalker,agents=2

A sweep run in parts (each part its own `fle sweep` command, e.g. one setting at a time, or
from another commit) is collected from the parts' sweep.json files, oldest first, and each
point's commit is named by its settings:

    python scripts/collect_sweep.py runs/latent results/latent --commit 3b5d69b \\
        --commit env=two_cars,agents=8@8ed03d8 --index part1.json part2.json runs/latent/sweep.json

Run it after `fle report SWEEP_DIR --out RESULTS_DIR`, which writes the tables and plots.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from importlib import metadata
from pathlib import Path

import yaml

from fle.bench.common import machine_info
from fle.sweep import point_has
from fle.system import cpu_model

PER_RUN = ("metrics.csv", "run.json", "config.yaml", "inspect/heatmap.json", "inspect/modes.json",
           # scripts/coordinated_summary.py --evaluate: `fle eval` of the final checkpoint per mode
           "eval_sample.json", "eval_mean.json", "eval_policy.json")
# ``fle inspect heatmap``'s per-sample arrays (1000 actions and next positions) stay with the run;
# the copy keeps what ``fle report`` reads (its step, shares, cosines) and the scene.
HEATMAP_ARRAYS = ("actions", "next_positions")


def relative(text: str, roots: list[Path]) -> str:
    """``text`` with the sweep folders' absolute parents removed (``/x/runs/t1/p`` -> ``runs/t1/p``)."""
    for root in roots:
        text = text.replace(str(root.parent) + "/", "")
    return text


def command_arg(arg: str, roots: list[Path]) -> str:
    """A sweep command's argument without machine paths: relative to the sweep's parent, or, for
    a path elsewhere (a spec read from a frozen copy of the package), its file name."""
    arg = relative(arg, roots)
    return Path(arg).name if Path(arg).is_absolute() else arg


def sweep_roots(folder: Path, sweep: dict) -> list[Path]:
    """The folder read now and the one the sweep wrote (its ``--out``: a copied sweep names the original)."""
    commands = [sweep.get("command", []), *(part.get("command", []) for part in sweep.get("parts", []))]
    out = {Path(c[i + 1]) for c in commands for i, a in enumerate(c[:-1]) if a == "--out"}
    # the folder as named and with its links resolved: a run records the path it was given
    return list(dict.fromkeys([folder.absolute(), folder.resolve(), *sorted(p for p in out if p.is_absolute())]))


def merge_parts(parts: list[dict]) -> dict:
    """One sweep.json from the parts of one sweep, oldest first: each run's row from the part that
    last did something to it (a part that skipped a complete run says nothing new about it). A
    committed results/<name>/runs/sweep.json may be a part: a sweep continued from its copied runs."""
    rows: dict[str, dict] = {}
    for part in parts:
        for r in part["runs"]:
            if r["path"] not in rows or r.get("action") != "skip":
                rows[r["path"]] = r
    if len(parts) == 1:
        return parts[0]
    # a part may itself be a merged index (an earlier collection's sweep.json): its own parts count
    meta = [m for part in parts for m in (part.get("parts") or [{k: v for k, v in part.items() if k != "runs"}])]
    return {"command": parts[-1].get("command", []), "started": meta[0].get("started"),
            "wall_s": round(sum(m.get("wall_s") or 0.0 for m in meta), 1),
            "interrupted": parts[-1].get("interrupted", False), "parts": meta, "runs": list(rows.values())}


def commit_of(point: str, commits: list[str]) -> str | None:
    """``--commit C`` (every point) and ``--commit SETTINGS@C`` (the points that have all of the
    comma-separated settings, as ``fle sweep --only`` reads them), the last match winning."""
    found = [c for settings, _, c in (v.rpartition("@") for v in commits) if point_has(point, settings)]
    return found[-1] if found else None


def provenance(sweep: dict, commit: str | dict[str, list[str]], runs: list[str], cpu: str | None = None) -> dict:
    machine = machine_info()  # the benchmarks' description, without its date (the sweep's own is kept)
    versions = {}
    for pkg in ("torch", "numpy", "ray", "pettingzoo", "gymnasium"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    which = {"commit": commit} if isinstance(commit, str) else {"commits": commit}
    return {**which, "started": sweep.get("started"), "sweep_wall_s": sweep.get("wall_s"),
            "runs": len(runs), "machine": {"cpu": cpu or cpu_model(), "gpu": None, **{k: machine[k] for k in (
                "cpu_count", "platform", "python")}},
            "versions": versions, "torch_threads_per_run": 1}


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sweep", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--commit", required=True, action="append",
                   help="the commit of the package the runs were made with; SETTINGS@COMMIT for the "
                        "points with all of these comma-separated settings (repeatable, the last match wins)")
    p.add_argument("--index", nargs="+", type=Path,
                   help="the sweep.json of each part of the sweep, oldest first (default: SWEEP/sweep.json)")
    p.add_argument("--points", nargs="*", help="only these point folders (default: all)")
    p.add_argument("--cpu", help="the CPU the runs ran on, where that is not this machine's (parts run on "
                                 "several machines: say which ran which)")
    args = p.parse_args(argv)
    indexes = args.index or [args.sweep / "sweep.json"]
    missing = [str(i) for i in indexes if not i.is_file()]
    if args.index and missing:
        print(f"collect_sweep: --index {missing[0]}: no such file", file=sys.stderr)
        return 2
    if not missing:
        sweep = merge_parts([json.loads(i.read_text()) for i in indexes])
    elif args.sweep.is_dir():  # run folders made without a sweep (e.g. resumed by hand): every one found
        found = sorted(p.parent.relative_to(args.sweep) for p in args.sweep.rglob("config.yaml"))
        sweep = {"runs": [{"path": str(p), "point": str(p.parent.parent)} for p in found]}
    else:
        print(f"collect_sweep: '{args.sweep}' is not a folder", file=sys.stderr)
        return 2
    rows = [r for r in sweep["runs"] if not args.points or r["point"] in args.points]
    commit = {point: commit_of(point, args.commit) for point in sorted({r["point"] for r in rows})}
    unnamed = [point for point, c in commit.items() if c is None]
    if unnamed:
        print(f"collect_sweep: no --commit names the commit of point '{unnamed[0]}'; give a plain "
              f"--commit C for every point, or SETTINGS@C", file=sys.stderr)
        return 2
    rows = [{**r, "commit": commit[r["point"]]} for r in rows]
    by_commit: dict[str, list[str]] = {}
    for point, c in commit.items():
        by_commit.setdefault(c, []).append(point)
    root, roots = args.sweep, sweep_roots(args.sweep, sweep)
    for r in rows:
        src, dst = root / r["path"], args.out / "runs" / r["path"]
        dst.mkdir(parents=True, exist_ok=True)
        for name in PER_RUN:
            if not (src / name).is_file():
                continue  # a run that never started: listed in sweep.json, reported as such
            if name == "config.yaml":
                cfg = yaml.safe_load((src / name).read_text())
                cfg["out"] = relative(str(cfg.get("out", "")), roots)
                (dst / name).write_text(yaml.safe_dump(cfg, sort_keys=False))
            elif name.startswith("inspect/"):  # an inspection: its run path relative, heatmap arrays left
                found = json.loads((src / name).read_text())
                found = {k: v for k, v in found.items() if k not in HEATMAP_ARRAYS}
                found["run"] = relative(str(found.get("run", "")), roots)
                (dst / "inspect").mkdir(exist_ok=True)
                (dst / name).write_text(json.dumps(found) + "\n")
            elif name.endswith(".json"):  # fle eval's record names its checkpoint's path
                (dst / name).write_text(relative((src / name).read_text(), roots))
            else:
                shutil.copyfile(src / name, dst / name)
    for point in {r["point"] for r in rows}:  # each grid point's settings, once
        if (root / point / "point.yaml").is_file():
            shutil.copyfile(root / point / "point.yaml", args.out / "runs" / point / "point.yaml")
    sweep = {**sweep, "runs": rows,
             "command": [command_arg(a, roots) for a in sweep.get("command", [])]}
    if "parts" in sweep:
        sweep["parts"] = [{**m, "command": [command_arg(a, roots) for a in m.get("command", [])]}
                          for m in sweep["parts"]]
    # beside the runs, as in the sweep folder: `fle report RESULTS_DIR/runs` reads them as it read the sweep
    (args.out / "runs" / "sweep.json").write_text(json.dumps(sweep, indent=1) + "\n")
    (args.out / "provenance.json").write_text(
        json.dumps(provenance(sweep, next(iter(by_commit)) if len(by_commit) == 1 else by_commit,
                              [r["path"] for r in rows], args.cpu), indent=1) + "\n")
    print(f"{len(rows)} runs from {args.sweep} -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
