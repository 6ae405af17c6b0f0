"""Issue 28's experiment read out as its spec fixed it (configs/coordinated.yaml): per arm the
final evaluation, joint captures while training and what exploration added; the four planned
comparisons (Welch's t and Mann-Whitney U, Holm-corrected); curves of return, captures and the
cross-agent correlation. Reads run folders only (`fle report`'s reading functions).

    python scripts/coordinated_summary.py runs/coordinated --out results/coordinated/n5 --agents 5 [--eval-seed 777]

With ``--evaluate``, each run's final checkpoint is also evaluated by `fle eval` at one seed for
every arm (10 episodes): FLE with sampled z_g and with z_g = mu, the baselines without noise; the
results go to the run folder as ``eval_sample.json``, ``eval_mean.json`` or ``eval_policy.json``
and are tabulated beside the metrics' own final evaluation.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np

from fle.algos import latent_algos
from fle.analysis.plots import draw_band, pyplot
from fle.analysis.runs import final_value, find_runs, first_and_final, mean_between
from fle.analysis.stats import adjust, compare, mean_se, welch_above
from fle.analysis.tables import fmt, fmt_p
from fle.cli import main as fle_main
from fle.fields import ConfigError
from fle.system import cpu_model

COORDINATED = {"latent_skip": 0.5, "latent_corr": 0.85, "out_init": 0.003, "mi_coef": 1.0}
# label -> what a run's config must hold (the spec's arms, in its order)
ARMS = {
    "MADDPG (independent OU)": {"algo": "maddpg", "ou_corr": 0.0, "out_init": None, "preact_l2": 0.0},
    "MADDPG, broadcast OU": {"algo": "maddpg", "ou_corr": 1.0, "out_init": None, "preact_l2": 0.0},
    "MADDPG, broadcast OU + out_init": {"algo": "maddpg", "ou_corr": 1.0, "out_init": 0.003, "preact_l2": 0.0},
    "PS-DDPG": {"algo": "ps_ddpg", "ou_corr": 0.0, "out_init": None, "preact_l2": 0.0},
    "FLE (paper's text)": {"algo": "fle", "share_decoder": False, "mi_coef": 0.0, "latent_skip": 0.0,
                           "latent_corr": 0.0, "out_init": None,
                           "preact_l2": 0.0},
    "FLE, fle's defaults (mi_coef 1)": {"algo": "fle", "share_decoder": False, "mi_coef": 1.0, "latent_skip": 0.0,
                                        "latent_corr": 0.0,
                                        "out_init": None, "preact_l2": 0.0, "mi_reads": "joint"},
    "FLE coordinated": {"algo": "fle", **COORDINATED, "share_decoder": False, "preact_l2": 0.0, "mi_reads": "joint"},
    # configs/coordinated_long.yaml's added arm: no latent-usage term, the first author's pre-tanh penalty
    "FLE coordinated-2": {"algo": "fle", **COORDINATED, "share_decoder": False, "mi_coef": 0.0, "preact_l2": 0.001},
    # configs/coordinated_team.yaml's: the usage term read on the team's mean action, and the penalty
    "FLE coordinated-3": {"algo": "fle", **COORDINATED, "share_decoder": False, "mi_reads": "team_mean",
                          "preact_l2": 0.001},
    # configs/coordinated_poison.yaml's: two arms above with the poison penalty set to 0
    "MADDPG, broadcast OU + out_init, no poison penalty": {"algo": "maddpg", "ou_corr": 1.0, "out_init": 0.003,
                                                           "preact_l2": 0.0, "env_settings": {"poison_reward": 0.0}},
    "FLE coordinated, no poison penalty": {"algo": "fle", **COORDINATED, "share_decoder": False, "preact_l2": 0.0,
                                           "mi_reads": "joint",
                                           "env_settings": {"poison_reward": 0.0}},
    # configs/coordinated_saturation.yaml's: the broadcast arm with the first author's pre-tanh penalty
    "MADDPG, broadcast OU + out_init, pre-tanh penalty": {"algo": "maddpg", "ou_corr": 1.0, "out_init": 0.003,
                                                          "preact_l2": 0.001},
    # configs/coordinated_shared_actor.yaml's: one actor for the team, with the broadcast arm's noise
    "PS-DDPG, broadcast OU + out_init": {"algo": "ps_ddpg", "ou_corr": 1.0, "out_init": 0.003, "preact_l2": 0.0},
    # and its added arm: the shared actor alone, the centralised critics kept
    "PS-MADDPG, broadcast OU + out_init": {"algo": "ps_maddpg", "ou_corr": 1.0, "out_init": 0.003, "preact_l2": 0.0},
    # configs/coordinated_shared_decoder.yaml's: the coordinated FLE with one decoder for the team
    "FLE coordinated, one decoder": {"algo": "fle", **COORDINATED, "preact_l2": 0.0, "mi_reads": "joint",
                                     "share_decoder": True},
    # configs/coordinated_ps_fle.yaml's: the coordinated FLE on PS-DDPG's learner
    "PS-FLE coordinated": {"algo": "ps_fle", **COORDINATED, "preact_l2": 0.0, "mi_reads": "joint"},
}
# what a config written before a setting existed holds for it
UNSET = {"ou_corr": 0.0, "latent_skip": 0.0, "latent_corr": 0.0, "mi_coef": 0.0, "preact_l2": 0.0, "mi_reads": "joint",
         "share_decoder": False}
# the env settings some arm names: an arm that leaves one out holds it at the env's default, so a
# run that changes it is not of that arm (other env settings, say a shorter episode, do not count)
ARM_ENV_KEYS = sorted({k for want in ARMS.values() for k in want.get("env_settings", {})})
# the planned comparisons, one Holm family: (name, arm a, arm b)
PLANNED = [("C1", "FLE coordinated", "MADDPG (independent OU)"),
           ("C2", "FLE coordinated", "MADDPG, broadcast OU + out_init"),
           ("C3", "FLE coordinated", "FLE (paper's text)"),
           ("C4", "MADDPG, broadcast OU", "MADDPG (independent OU)")]
# configs/coordinated_long.yaml's second family, Holm over its own two
SECOND = [("C5", "FLE coordinated-2", "MADDPG, broadcast OU + out_init"),
          ("C6", "FLE coordinated-2", "FLE coordinated")]
# configs/coordinated_team.yaml's family, Holm over its own two
THIRD = [("D1", "FLE coordinated-3", "FLE coordinated"),
         ("D2", "FLE coordinated-3", "MADDPG, broadcast OU + out_init")]
# configs/coordinated_poison.yaml's family, Holm over its own two, of joint captures per training
# episode over the last third (its returns count different rewards, so they are not compared)
POISON = [("E1", "MADDPG, broadcast OU + out_init, no poison penalty", "MADDPG, broadcast OU + out_init"),
          ("E2", "FLE coordinated, no poison penalty", "FLE coordinated")]
# configs/coordinated_saturation.yaml's one comparison, of the same metric as the poison test's
SATURATION = [("S1", "MADDPG, broadcast OU + out_init, pre-tanh penalty", "MADDPG, broadcast OU + out_init")]
# configs/coordinated_shared_actor.yaml's one comparison, of the same metric
SHARED_ACTOR = [("A1", "PS-DDPG, broadcast OU + out_init", "MADDPG, broadcast OU + out_init"),
                ("A2", "PS-MADDPG, broadcast OU + out_init", "MADDPG, broadcast OU + out_init")]
# configs/coordinated_shared_decoder.yaml's family of two, Holm over its own two, the same metric
SHARED_DECODER = [("B1", "FLE coordinated, one decoder", "FLE coordinated"),
                  ("B2", "FLE coordinated, one decoder", "PS-DDPG, broadcast OU + out_init")]
# configs/coordinated_ps_fle.yaml's family of two, Holm over its own two, the same metric
PS_FLE = [("P1", "PS-FLE coordinated", "PS-DDPG, broadcast OU + out_init"),
          ("P2", "PS-FLE coordinated", "FLE coordinated")]
# configs/coordinated_ps_long.yaml's family of two, each member on its own metric (a fourth field)
PS_LONG = [("Q1", "PS-FLE coordinated", "PS-DDPG, broadcast OU + out_init", "captures_last"),
           ("Q2", "PS-FLE coordinated", "PS-DDPG, broadcast OU + out_init", "final")]
FAMILIES = {"tests": PLANNED, "second_family": SECOND, "team_family": THIRD, "poison_family": POISON,
            "saturation_family": SATURATION, "shared_actor_family": SHARED_ACTOR,
            "shared_decoder_family": SHARED_DECODER, "ps_fle_family": PS_FLE, "ps_long_family": PS_LONG}
# what a family compares (default: the final evaluation)
FAMILY_METRIC = {"poison_family": "captures_last", "saturation_family": "captures_last",
                 "shared_actor_family": "captures_last", "shared_decoder_family": "captures_last",
                 "ps_fle_family": "captures_last"}
FAMILY_TITLES = {"tests": "Planned comparisons (final evaluation; one Holm family of four)",
                 "second_family": "The added arm's comparisons (configs/coordinated_long.yaml; a Holm family of two)",
                 "team_family": "The team-mean design's comparisons (configs/coordinated_team.yaml; a Holm family of "
                                "two)",
                 "poison_family": "The poison test's comparisons (configs/coordinated_poison.yaml; joint captures per "
                                  "training episode over the last third; a Holm family of two)",
                 "saturation_family": "The saturation test's comparison (configs/coordinated_saturation.yaml; joint "
                                      "captures per training episode over the last third; one test, no correction)",
                 "shared_actor_family": "The shared-actor test's comparison (configs/coordinated_shared_actor.yaml; "
                                        "joint captures per training episode over the last third; each test by its own rule, Holm over the two "
                                        "beside them)",
                 "shared_decoder_family": "The shared-decoder test's comparisons (configs/coordinated_shared_decoder.yaml; "
                                          "joint captures per training episode over the last third; a Holm family of two)",
                 "ps_fle_family": "The PS-FLE test's comparisons (configs/coordinated_ps_fle.yaml; joint captures per "
                                  "training episode over the last third; a Holm family of two)",
                 "ps_long_family": "The shared learners' comparisons (configs/coordinated_ps_long.yaml; Q1 on joint "
                                   "captures per training episode over the last window, Q2 on the final evaluation; "
                                   "a Holm family of two)"}
# the families each spec planned; any other spec, or none named: the first two, each where its
# arms are present (as before configs/coordinated_team.yaml)
SPEC_FAMILIES = {"coordinated_team.yaml": ["team_family"], "coordinated_poison.yaml": ["poison_family"],
                 "coordinated_saturation.yaml": ["saturation_family"],
                 "coordinated_shared_actor.yaml": ["shared_actor_family"],
                 "coordinated_shared_decoder.yaml": ["shared_decoder_family"],
                 "coordinated_ps_fle.yaml": ["ps_fle_family"], "coordinated_ps_long.yaml": ["ps_long_family"]}
DEFAULT_FAMILIES = ["tests", "second_family"]


def fail(message: str) -> None:
    """One line on stderr and exit 2: the runs given cannot be read out as asked."""
    print(f"coordinated_summary: {message}", file=sys.stderr)
    raise SystemExit(2)


def arm_of(config: dict) -> str | None:
    """The one arm whose settings ``config`` holds (None: a run of no arm)."""
    env = {k: v for k, v in (config.get("env_settings") or {}).items() if k in ARM_ENV_KEYS}
    found = [label for label, want in ARMS.items()
             if env == want.get("env_settings", {})
             and all(config.get(k, UNSET.get(k)) == v for k, v in want.items() if k != "env_settings")]
    if len(found) > 1:
        fail(f"a run's config matches the arms {found}: make their settings tell them apart")
    return found[0] if found else None


def evaluate_final(run, seed: int, episodes: int) -> None:
    """`fle eval` of the final checkpoint at one seed, kept beside the run under its mode's name;
    redone where the file kept is of an earlier checkpoint (a run extended by a later stage)."""
    modes = ["sample", "mean"] if run.config["algo"] in latent_algos() else [None]
    for mode in modes:
        name = f"eval_{mode or 'policy'}.json"
        if kept(run, name) is not None:
            continue
        argv = ["eval", str(run.path), "--episodes", str(episodes), "--seed", str(seed)]
        if mode:
            argv += ["--latent", mode]
        if fle_main(argv) != 0:
            fail(f"fle eval failed on {run.path}")
        shutil.move(run.path / "eval.json", run.path / name)


AFTER_ARMS = ("MADDPG (independent OU)", "MADDPG, broadcast OU + out_init", "FLE (paper's text)", "FLE coordinated")
AFTER_COLUMNS = ("return", "captures", "poison_hits", "action_std", "corr")


def probe_final(run, episodes: int) -> dict:
    """`fle probe --run` of the final checkpoint (its own exploration at the clock it reached;
    probe seed 0), kept beside the run as ``probe_after.json`` and redone for a later checkpoint."""
    found = kept(run, "probe_after.json")
    if found is not None:
        return found
    path = run.path / "probe_after.json"
    if fle_main(["probe", "--run", str(run.path), "--episodes", str(episodes), "--summary-only",
                 "--json", str(path)]) != 0:
        fail(f"fle probe failed on {run.path}")
    return json.loads(path.read_text())


def after_training(arms: dict, episodes: int, steps: int, agents: int, out: Path) -> None:
    """after_training.md / .json: per arm the seeds' probe means, then mean ± s.e. over seeds."""
    lines = [f"# What each arm explores after {steps:,} steps: `fle probe --run`, Waterworld N = {agents}", "",
             f"    python scripts/coordinated_summary.py {' '.join(sys.argv[1:])}", "",
             f"Each seed's final checkpoint under its own exploration ({episodes} episodes, seed 0 of the probe; "
             f"kept in the run folder as `probe_after.json`), then mean ± s.e. over the seeds; measured on "
             f"{cpu_model()}.", "",
             f"| arm (seeds, {episodes} episodes each) | " + " | ".join(AFTER_COLUMNS) + " |",
             "| --- |" + " --- |" * len(AFTER_COLUMNS)]
    kept = {}
    for label in AFTER_ARMS:
        if not arms.get(label):
            continue
        probes = [probe_final(r, episodes) for r in arms[label]]
        kept[label] = probes
        cells = [fmt(*mean_se([p["summary"][c][0] for p in probes]), digits=3) for c in AFTER_COLUMNS]
        lines.append(f"| {label} ({len(probes)}) | " + " | ".join(cells) + " |")
    (out / "after_training.md").write_text("\n".join(lines) + "\n")
    (out / "after_training.json").write_text(json.dumps(kept, indent=1) + "\n")


WINDOW_COLUMNS = (("eval/return_mean", "evaluations"), ("train/{stat}", "{stat} / training episode"),
                  ("explore/action_std", "std"), ("explore/corr", "corr"), ("train/spread", "spread"))


def by_window(arms: dict, steps: int, window: int, stat: str) -> list[str]:
    """Descriptive: per arm and per window of ``window`` env steps, the mean over the window's
    rows of each column, then mean ± s.e. over seeds (how the arms change along the run)."""
    cols = [(c.format(stat=stat), name.format(stat=stat)) for c, name in WINDOW_COLUMNS]
    cols = [(c, name) for c, name in cols if logged(arms, c, steps)]  # train/spread: Waterworld, since 91415b4
    lines = [f"## Along the run, per {window:,} steps (descriptive)", "",
             "| arm | steps | " + " | ".join(name for _, name in cols) + " |", "| --- | --- |" + " --- |" * len(cols)]
    for label, rs in arms.items():
        for lo in range(0, steps, window):
            # rows after lo up to lo + window: the first window also holds step 0's row where one was logged
            cells = [fmt(*mean_se([mean_between(r, c, lo + (lo > 0), lo + window) for r in rs]),
                         digits=1 if c == "eval/return_mean" else 3) for c, _ in cols]
            lines.append(f"| {label} | {lo:,}-{lo + window:,} | " + " | ".join(cells) + " |")
    return lines


def logged(arms: dict, column: str, steps: int) -> bool:
    """Whether any run of any arm logged ``column`` (a statistic newer than some runs)."""
    return any(not math.isnan(mean_between(r, column, 0, steps)) for rs in arms.values() for r in rs)


def kept(run, name: str) -> dict | None:
    """What the run folder keeps under ``name`` (an evaluation or a probe), if it was made of the
    run's final checkpoint; None where there is none, or one of an earlier checkpoint."""
    try:
        data = json.loads((run.path / name).read_text())
        return data if int(data["env_steps"]) == run.env_steps else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def eval_file(run, name: str) -> float:
    """The kept evaluation's return; NaN where there is none of the run's final checkpoint."""
    found = kept(run, name)
    return math.nan if found is None else found["return_mean"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", nargs="+", help="the sweep folder (or its committed copy); several: their runs "
                                             "together (an arm's committed reference beside new runs)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--evaluate", action="store_true", help="run fle eval on every final checkpoint first")
    ap.add_argument("--eval-seed", type=int, default=777)
    ap.add_argument("--eval-episodes", type=int, default=10)
    ap.add_argument("--stat", default="captures", help="the task's success statistic (Turnplate: turned)")
    ap.add_argument("--agents", type=int, help="only the runs of this team size (a sweep holding several)")
    ap.add_argument("--window", type=int, help="captures over the first and the last WINDOW env steps "
                                               "(configs/coordinated_long.yaml: 100000); default: the last third")
    ap.add_argument("--along", type=int, metavar="STEPS", help="the descriptive table along the run in windows "
                                                               "of STEPS env steps (default: --window's)")
    ap.add_argument("--spec", help="the spec the runs came from, named in the summary (default: "
                                   "configs/coordinated.yaml, or coordinated_turnplate.yaml for Turnplate)")
    ap.add_argument("--steps", type=int, help="only the runs trained to this budget (a sweep in the middle of a "
                                              "stage holds runs of two)")
    ap.add_argument("--probe-after", type=int, metavar="EPISODES", help="also `fle probe --run` the final "
                    "checkpoints of four arms, EPISODES episodes each, into after_training.md")
    args = ap.parse_args()
    try:
        runs, _ = find_runs(args.sweep)
    except ConfigError as exc:  # a folder that is missing or holds no run: one line, nothing written
        fail(str(exc))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    arms: dict[str, list] = {a: [] for a in ARMS}
    seen: dict[tuple, Path] = {}
    for r in runs:
        label = arm_of(r.config)
        if label is not None and r.complete and args.agents in (None, r.config["agents"]) and \
                args.steps in (None, r.config["steps"]):
            key = (label, r.config["env"], r.config["agents"], r.config["steps"], r.config["seed"])
            if key in seen:  # several folders given: one of them holds a copy of the other's run
                fail(f"two runs of '{label}' seed {r.config['seed']}: {seen[key]} and {r.path}")
            seen[key] = r.path
            arms[label].append(r)
    if args.evaluate:
        for rs in arms.values():
            for r in rs:
                evaluate_final(r, args.eval_seed, args.eval_episodes)
    settings = {(r.config["env"], r.config["agents"], r.config["steps"]) for rs in arms.values() for r in rs}
    if len(settings) != 1:
        fail(f"expected the runs of one setting and budget, found {sorted(settings)}")
    env, agents, steps = settings.pop()
    # the spec's "last 20,000 steps" of 60,000 (10,000 of Turnplate's 30,000); the long spec's
    # windows are issue 28's, the first and the last 100,000
    last = args.window or steps // 3
    spec = args.spec or f"configs/{'coordinated_turnplate' if env == 'turnplate' else 'coordinated'}.yaml"

    rows, finals, lasts = [], {}, {}
    for label, rs in arms.items():
        if not rs:
            continue
        first, final = first_and_final(rs, "eval/return_mean")
        finals[label] = final
        lasts[label] = [mean_between(r, f"train/{args.stat}", steps - last, steps) for r in rs]
        row = {"arm": label, "seeds": len(rs), "first": mean_se(first), "final": mean_se(final),
               "above_first_p": welch_above(final, first),
               "final_eval_captures": mean_se([final_value(r, f"eval/{args.stat}", "metrics") for r in rs]),
               "captures_all": mean_se([mean_between(r, f"train/{args.stat}", 0, steps) for r in rs]),
               "captures_first": mean_se([mean_between(r, f"train/{args.stat}", 0, last) for r in rs]),
               "captures_last": mean_se(lasts[label]),
               "action_std": mean_se([mean_between(r, "explore/action_std", 0, steps) for r in rs]),
               "corr": mean_se([mean_between(r, "explore/corr", 0, steps) for r in rs]),
               "corr_last": mean_se([mean_between(r, "explore/corr", steps - last, steps) for r in rs]),
               # descriptive (configs/coordinated_poison.yaml): the team's spread while training
               "spread_last": mean_se([mean_between(r, "train/spread", steps - last, steps) for r in rs]),
               # descriptive, not a planned metric: one evaluation of 10 episodes swings by tens
               # between neighbouring evaluations, the mean over the window less so
               "eval_last": mean_se([mean_between(r, "eval/return_mean", steps - last, steps) for r in rs])}
        fle_arm = rs[0].config["algo"] in latent_algos()
        row["eval_a"] = mean_se([eval_file(r, "eval_sample.json" if fle_arm else "eval_policy.json") for r in rs])
        row["eval_mean"] = mean_se([eval_file(r, "eval_mean.json") for r in rs]) if fle_arm else (math.nan, math.nan)
        rows.append(row)

    # each spec's families of planned comparisons, each Holm-corrected over its own members
    # per arm, the per-seed values of each metric a family member may compare: its own where it
    # names one (a fourth field), else its family's
    metrics = {"final": finals, "captures_last": lasts}
    families = {}
    for name in SPEC_FAMILIES.get(Path(spec).name, DEFAULT_FAMILIES):
        families[name] = []
        for n, a, b, *own in FAMILIES[name]:
            metric = own[0] if own else FAMILY_METRIC.get(name, "final")
            values = metrics[metric]
            if a in values and b in values:
                families[name].append((n, a, b, compare(values[a], values[b]), metric))
    for family in families.values():
        adjust([c for _, _, _, c, _ in family])

    spread = logged(arms, "train/spread", steps)
    lines = [f"# Coordinated exploration: {env}, N = {agents}, {steps:,} env steps per run", "",
             f"`python scripts/coordinated_summary.py {' '.join(sys.argv[1:])}` from the runs of "
             f"`{spec}`; measured on {cpu_model()} (the summary; the runs' own machine is in "
             "provenance.json). Mean ± s.e. over seeds. `final`: the last evaluation in metrics.csv (10 episodes; "
             "baselines without noise, FLE with sampled z_g), `p above first`: Welch, one-sided, final against "
             f"the first evaluation; `captures`: `{args.stat}` per training episode over the run, its first "
             f"{last:,} and its last {last:,} steps (`eval captures`: at the final evaluation); `std`, `corr`: what exploration added to the actions while training "
             "(explore/action_std, explore/corr), over the run and (corr) its last rows; `eval@seed`: `fle eval` of "
             f"the final checkpoint at seed {args.eval_seed}, the same episodes for every arm (FLE sampled; "
             f"`z_g = mu` beside it); `evals (last)`: the mean of the evaluations over the last {last:,} steps "
             "(descriptive, outside the planned tests)"
             + (f"; `spread (last)`: train/spread, the pursuers' mean distance from their centroid, over the last "
                f"{last:,} steps (descriptive)" if spread else "") + ".", "",
             "| arm | seeds | first | final | p above first | eval captures | captures (run) | captures (first) | captures (last) "
             "| std | corr | corr (last) | eval@seed | eval@seed, z_g = mu | evals (last) |" + (" spread (last) |" if spread else ""),
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
             + (" --- |" if spread else "")]
    for r in rows:
        lines.append(f"| {r['arm']} | {r['seeds']} | {fmt(*r['first'])} | {fmt(*r['final'])} | "
                     f"{fmt_p(r['above_first_p'])} | {fmt(*r['final_eval_captures'])} | {fmt(*r['captures_all'])} | "
                     f"{fmt(*r['captures_first'])} | {fmt(*r['captures_last'])} | {fmt(*r['action_std'], digits=3)} | {fmt(*r['corr'], digits=3)} | "
                     f"{fmt(*r['corr_last'], digits=3)} | {fmt(*r['eval_a'])} | {fmt(*r['eval_mean'])} | "
                     f"{fmt(*r['eval_last'])} |" + (f" {fmt(*r['spread_last'], digits=3)} |" if spread else ""))
    def test_rows(family):
        for name, a, b, c, metric in family:
            diff = np.mean(metrics[metric][a]) - np.mean(metrics[metric][b])
            yield (f"| {name} | {a} | {b} | {diff:.2f} | {c.t:.2f} | {fmt_p(c.p)} | {c.u:.1f} | {fmt_p(c.p_mw)} | "
                   f"{fmt_p(c.p_holm)} | {fmt_p(c.p_mw_holm)} |")

    for key, family in families.items():
        if family:
            lines += ["", f"## {FAMILY_TITLES[key]}", "",
                      "| | a | b | a - b | t | p (Welch) | U | p (MW) | Holm p (Welch) | Holm p (MW) |",
                      "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |", *test_rows(family)]
    if args.along or args.window:
        lines += ["", *by_window({k: v for k, v in arms.items() if v}, steps, args.along or args.window, args.stat)]
    (out / "comparisons.md").write_text("\n".join(lines) + "\n")
    (out / "comparisons.json").write_text(json.dumps({
        "env": env, "agents": agents, "steps": steps, "arms": rows,
        "finals": finals, "captures_last": lasts, **{key: [{"name": n, "a": a, "b": b, "metric": metric, **c.row()}
                                                            for n, a, b, c, metric in family]
                             for key, family in families.items()}},
        indent=1, default=float) + "\n")

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
    for ax, (col, title) in zip(axes, [("eval/return_mean", "evaluation return (baselines noise-free, FLE sampled z_g)"),
                                       (f"train/{args.stat}", f"{args.stat} per training episode"),
                                       ("explore/corr", "cross-agent correlation of exploration")]):
        for i, (label, rs) in enumerate(arms.items()):
            draw_band(ax, rs, "env_steps", col, label, color=f"C{i}")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("env steps")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{env}, N = {agents}: mean ± s.e. over seeds", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / f"curves_{env}_n{agents}.png", dpi=110)
    if args.probe_after:
        after_training(arms, args.probe_after, steps, agents, out)
    print((out / "comparisons.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
