"""When does a Waterworld team part? One run trained again in stages from a committed run's
config, its policy probed alone (`fle probe --run --explore none`) at every stop (issue 28, after
the poison test: the team's spread is already 0.33 in the first eight training episodes).

    python scripts/team_over_training.py RUN_DIR --out DIR [--work RUN_OUT] [--set KEY=VALUE ...] [--stops 1000,2000,4000,8000,16000] [--episodes 8] [--seed 0]

RUN_DIR is a run folder (its config.yaml is read; nothing in it is changed). The run is trained
anew under RUN_OUT (default DIR/run; a results folder names one outside it, so that the
checkpoints stay out of it) with that config (``--set``: with these settings changed, as
`fle train --set` takes them: a variant of the run), to each stop in turn by `fle train --resume` (the settings
untouched but `steps`), and at every stop its latest checkpoint acts on the same probe episodes
under its own exploration (as training acts) and alone (`--explore none`): the team's `spread`, `act_gap` (each agent's episode-mean action against the
team's), `act_sat` (the share of the policy's components at the box's edge), the policy's
`act_std` over the episode and joint captures. Writes ``over_training.md`` and ``.json``, and
says whether the staged run's metrics.csv agrees with RUN_DIR's over the rows both have (the
training columns: a resumed stage ends on an evaluation the single run may not have made).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import yaml

from fle.cli import main as fle_main
from fle.system import cpu_model

PHASES = (("algo", "own exploration"), ("none", "policy alone"))
COLUMNS = ("spread", "act_gap", "act_sat", "act_std", "captures", "poison_hits")
TRAIN_COLUMNS = ("episodes", "updates", "train/episode_return", "train/captures", "loss/critic", "loss/actor",
                 "q/pred", "explore/action_std", "explore/corr")


def rows(path: Path) -> dict[str, dict]:
    with path.open(newline="", encoding="utf-8") as fh:
        return {r["env_steps"]: r for r in csv.DictReader(fh)}


def agreement(ours: Path, theirs: Path) -> str:
    """Whether the two metrics.csv agree in the training columns over the env steps both logged."""
    a, b = rows(ours), rows(theirs)
    shared = [k for k in a if k in b]
    for k in shared:
        for c in TRAIN_COLUMNS:
            if a[k].get(c, "") != b[k].get(c, ""):
                return f"differs from the original at env step {k} in {c}"
    return f"identical to the original in {', '.join(TRAIN_COLUMNS)} over its {len(shared)} rows"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="a run folder whose config is trained again")
    ap.add_argument("--out", required=True)
    ap.add_argument("--work", help="where the staged run is trained (default OUT/run)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a setting changed from the run's config (as fle train --set)")
    ap.add_argument("--stops", default="1000,2000,4000,8000,16000", help="env steps to probe at, ascending")
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0, help="the probe's seed")
    args = ap.parse_args(argv)
    src = Path(args.run)
    try:
        stops = [int(s) for s in args.stops.split(",")]
    except ValueError:
        stops = []
    if not stops or stops != sorted(set(stops)) or stops[0] < 1:
        print(f"team_over_training: --stops: got {args.stops!r}, expected ascending positive env steps, "
              "e.g. 1000,2000,4000", file=sys.stderr)
        return 2
    if not (src / "config.yaml").is_file():
        print(f"team_over_training: '{src}' is not a run folder (no config.yaml)", file=sys.stderr)
        return 2
    out = Path(args.out)
    run = Path(args.work) if args.work else out / "run"
    if run.exists():
        print(f"team_over_training: '{run}' exists: give a new {'--work' if args.work else '--out'}", file=sys.stderr)
        return 2
    cfg = yaml.safe_load((src / "config.yaml").read_text())
    out.mkdir(parents=True, exist_ok=True)
    config = out / "config.yaml"
    config.write_text(yaml.safe_dump({k: v for k, v in cfg.items() if k not in ("out", "steps")}))
    probes = []
    for i, stop in enumerate(stops):
        changed = [a for kv in args.set for a in ("--set", kv)]
        train = (["train", "--config", str(config), "--steps", str(stop), "--out", str(run), *changed] if i == 0
                 else ["train", "--resume", str(run), "--steps", str(stop)])
        code = fle_main([*train, "--no-progress"])
        if code != 0:  # fle train has said why (a bad --set: one line, exit 2)
            print(f"team_over_training: training to {stop} steps failed", file=sys.stderr)
            return code
        for scheme, title in PHASES:
            path = out / f"probe_{stop}_{scheme}.json"
            if fle_main(["probe", "--run", str(run), "--explore", scheme, "--episodes", str(args.episodes),
                         "--seed", str(args.seed), "--summary-only", "--json", str(path)]) != 0:
                return 1
            probes.append({"env_steps": stop, "probe": title, **json.loads(path.read_text())["summary"]})
    same = agreement(run / "metrics.csv", src / "metrics.csv") if (src / "metrics.csv").is_file() else "no original"
    cfg = yaml.safe_load((run / "config.yaml").read_text())  # as trained, --set included
    lines = [f"# When the team parts: {cfg['algo']} on {cfg['env']} N = {cfg['agents']}, seed {cfg['seed']}", "",
             f"    python scripts/team_over_training.py {' '.join(argv if argv is not None else sys.argv[1:])}", "",
             f"The config of `{src.name}` ({src.parent.parent.name})"
             + (f" with {', '.join(f'`{kv}`' for kv in args.set)}" if args.set else "")
             + " trained again in stages; at each stop the "
             f"checkpoint under its own exploration and its policy alone (`fle probe --run [--explore none]`), "
             f"{args.episodes} episodes, probe seed {args.seed}, "
             f"mean ± s.e. over the episodes; on {cpu_model()}. The staged run's metrics.csv: {same}.", "",
             "| env steps | probe | " + " | ".join(COLUMNS) + " |", "| --- | --- |" + " --- |" * len(COLUMNS)]
    for p in probes:
        lines.append(f"| {p['env_steps']:,} | {p['probe']} | " + " | ".join(f"{p[c][0]:.3f} ± {p[c][1]:.3f}" for c in COLUMNS) + " |")
    (out / "over_training.md").write_text("\n".join(lines) + "\n")
    (out / "over_training.json").write_text(json.dumps({"run": str(src), "agreement": same, "probes": probes},
                                                       indent=1) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
