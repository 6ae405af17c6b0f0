"""What keeps a Waterworld team from catching food together (issue 28, after the 60,000-step N = 10
part and the 500,000-step N = 5 part): the team's own statistics, read by `fle probe`, at step 0
and after training, with and without each design's exploration.

    python scripts/team_spread.py SWEEP --out DIR [--arms LABEL ...] [--agents N] [--episodes 16] [--seed 0]

Per arm, on the same episodes (probe seed ``--seed``): the untrained learner of the arm's config
under its own exploration (step 0; its weights drawn from the probe's seed, so one per arm); then
for every run, its final checkpoint under its own exploration as training left it, and the
checkpoint's policy alone (FLE at z_g = mu). Beside them, a zero policy with no exploration, with
independent OU and with broadcast OU on the same env and team. Per probe: joint captures,
`food_crowd` (the most pursuers on any one food, averaged over steps: a joint capture needs all
N), `spread` (the pursuers' mean distance from their centroid), `solo_touches`, poison hits, the
perturbations' cross-agent correlation (`corr`), that of the whole action taken (`act_corr`) and
the agents' distance of their episode-mean action from the team's (`act_gap`), and the share of the
policy's own action components at the box's edge (`act_sat`).
Writes ``team_spread.md`` and ``team_spread.json`` (every probe's summary, per run).

The question it answers: when a design stops making joint captures, is it because its exploration
no longer moves the team together (the perturbations decorrelate), or because the trained policy
itself takes the agents apart (the spread and crowd of the policy alone)?
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from coordinated_summary import ARMS, arm_of  # noqa: E402  (the arm labels, one place)

from fle.analysis.runs import find_runs  # noqa: E402
from fle.analysis.stats import mean_se  # noqa: E402
from fle.analysis.tables import fmt  # noqa: E402
from fle.config import ConfigError  # noqa: E402
from fle.probe import probe  # noqa: E402
from fle.system import cpu_model  # noqa: E402
from fle.training import read_trained  # noqa: E402

COLUMNS = ("captures", "food_crowd", "spread", "solo_touches", "poison_hits", "corr", "act_corr", "act_gap", "act_sat")
PHASES = (("after", "own exploration"), ("policy", "no exploration"))


def probe_run(run, episodes: int, seed: int) -> dict:
    """A run's final checkpoint with and without its exploration; each a ``{column: [mean, se]}``
    over the episodes."""
    trained = read_trained(run.path)
    return {"after": probe(trained.cfg, "algo", episodes, seed, trained)["summary"],
            "policy": probe(trained.cfg, "none", episodes, seed, trained)["summary"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep", help="a sweep folder (or its copy) holding runs with final checkpoints")
    ap.add_argument("--out", required=True)
    ap.add_argument("--arms", nargs="+", help=f"arm labels (default every arm present): {', '.join(ARMS)}")
    ap.add_argument("--agents", type=int, help="only the runs with this many agents (a sweep of several teams)")
    ap.add_argument("--episodes", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.arms and (bad := [a for a in args.arms if a not in ARMS]):
        print(f"team_spread: unknown arm {bad[0]!r}; arms: {', '.join(ARMS)}", file=sys.stderr)
        return 2
    try:
        runs, _ = find_runs([args.sweep])
    except ConfigError as exc:
        print(f"team_spread: {exc}", file=sys.stderr)
        return 2
    by_arm: dict[str, list] = {}
    for run in runs:
        label = arm_of(run.config)
        if (label is not None and (not args.arms or label in args.arms) and args.agents in (None, run.config["agents"])
                and (run.path / "checkpoints" / "latest.pt").exists()):
            by_arm.setdefault(label, []).append(run)
    if not by_arm:
        print(f"team_spread: no run of {'the named arms' if args.arms else 'any arm'} with a final checkpoint "
              f"under '{args.sweep}'", file=sys.stderr)
        return 2
    order = [a for a in (args.arms or ARMS) if a in by_arm]
    # one env, team and env settings: the references are probed on the first run's
    envs = {(r.config["env"], r.config["agents"], json.dumps(r.config.get("env_settings") or {}, sort_keys=True))
            for rs in by_arm.values() for r in rs}
    if len(envs) != 1:
        print(f"team_spread: the runs are of several envs, teams or env settings {sorted(envs)}: name one with "
              "--arms or --agents", file=sys.stderr)
        return 2
    first = by_arm[order[0]][0]
    base = read_trained(first.path).cfg
    if base.torch_threads:  # as fle probe does: small networks run faster on one thread here
        torch.set_num_threads(base.torch_threads)
    ref = {}  # the zero policy's floors, OU at the first run's theta and sigma
    for name, scheme, rho in (("zero policy, no exploration", "none", 0.0),
                              ("zero policy, independent OU", "ou", 0.0),
                              ("zero policy, broadcast OU", "ou", 1.0)):
        ref[name] = probe(dataclasses.replace(base, ou_corr=rho), scheme, args.episodes, args.seed)["summary"]
    data = {"sweep": args.sweep, "episodes": args.episodes, "probe_seed": args.seed, "cpu": cpu_model(),
            "references": ref, "arms": {}}
    for label in order:
        rs = sorted(by_arm[label], key=lambda r: r.config["seed"])
        # the untrained learner's weights come from the probe's seed, not the run's: one per arm
        data["arms"][label] = {"step0": probe(read_trained(rs[0].path).cfg, "algo", args.episodes, args.seed)["summary"],
                               "runs": {str(r.path.relative_to(args.sweep)): {"env_steps": r.env_steps,
                                                                             **probe_run(r, args.episodes, args.seed)}
                                        for r in rs}}

    n = base.agents
    n_coop = base.env_settings.get("n_coop") or n  # Waterworld's default: every agent
    lines = [f"# What keeps the team apart: `fle probe` statistics, {base.env} N = {n}", "",
             f"    python scripts/team_spread.py {' '.join(argv if argv is not None else sys.argv[1:])}", "",
             f"{args.episodes} episodes per probe, probe seed {args.seed}, on {cpu_model()}. Per arm, mean ± s.e. "
             "over its seeds of each seed's episode mean. `food_crowd`: the most pursuers on any one food, "
             f"averaged over the episode's steps (a capture needs {n_coop}); `spread`: the pursuers' mean "
             "distance from their centroid (the square is 1 x 1); `corr`: the perturbations' cross-agent "
             "correlation (none without exploration); `act_corr`: that of the whole action taken, policy and exploration; "
             "`act_gap`: the agents' mean distance of their episode-mean action from the team's (0 when "
             "every agent holds the team's course); `act_sat`: the share of the policy's own action components "
             "at the box's edge, |a| > 0.99.", "",
             "| arm | probe | seeds | " + " | ".join(COLUMNS) + " |", "| --- | --- | --- |" + " --- |" * len(COLUMNS)]
    for name, s in ref.items():
        lines.append(f"| {name} | step 0 | – | " + " | ".join(fmt(*s[c], digits=3) for c in COLUMNS) + " |")
    for label in order:
        step0 = data["arms"][label]["step0"]
        lines.append(f"| {label} | step 0, own exploration | – | " + " | ".join(fmt(*step0[c], digits=3) for c in COLUMNS) + " |")
        per_run = list(data["arms"][label]["runs"].values())
        steps = ", ".join(f"{s:,}" for s in sorted({r["env_steps"] for r in per_run}))
        for key, title in PHASES:
            cells = [fmt(*mean_se([r[key][c][0] for r in per_run]), digits=3) for c in COLUMNS]
            lines.append(f"| {label} | trained {steps}, {title} | {len(per_run)} | " + " | ".join(cells) + " |")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "team_spread.md").write_text("\n".join(lines) + "\n")
    (out / "team_spread.json").write_text(json.dumps(data, indent=1) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
