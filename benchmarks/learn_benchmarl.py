"""Learning side by side: BenchMARL's MADDPG and ours on the same VMAS task, the same frames and,
as far as the two expose them, the same settings (issue 29). Returns against frames, not speed
alone.

    python benchmarks/learn_benchmarl.py run --task balance --frames 1200000 --seeds 0 1 2 --out DIR
    python benchmarks/learn_benchmarl.py report DIR

``run`` trains, seed by seed, BenchMARL (in its own environment, ``benchmarl_learn_worker.py``)
and then ours (``fle train`` in this one, a normal run folder) and skips what ``DIR`` already
holds complete, so an interrupted run is continued by the same command. ``report`` overlays the
two learning curves (team evaluation return against frames, mean ± s.e. over seeds) and tabulates
the final evaluations and frames per second (``DIR/report.md``, ``curves.png``, ``summary.json``).

Our side's settings are derived from what BenchMARL resolved for the task (``matched_config``);
``NOT_MATCHED`` lists what differs and cannot be set on one side or the other.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

import benchmarl_ref
import refenv
from refenv import BenchError

from fle.fields import ArgParser, ConfigError, bounded

WORKER = Path(__file__).resolve().with_name("benchmarl_learn_worker.py")
FRAMES_PER_BATCH = 6000  # BenchMARL's off_policy_collected_frames_per_batch (its yaml default)

NOT_MATCHED = (
    ("loss reduction", "BenchMARL: each loss a mean over the batch and the agents", "ours: a mean over the batch, "
     "summed over the agents, so every gradient is N times BenchMARL's; Adam is invariant to that scale (but for "
     "its eps), and the clipping norm is set to N x 5 to clip where BenchMARL does"),
    ("update order", "BenchMARL: actor and critic losses from the same parameters, the actor stepped first",
     "ours: the critic stepped first, the actor's loss then read from the updated critic"),
    ("Adam eps", "BenchMARL: 1e-6", "ours: torch's default, 1e-8 (and, with the summed losses, N times smaller "
     "relative to the gradient)"),
    ("noise schedule", "BenchMARL: sigma steps down once per collected batch (6,000 frames)",
     "ours: sigma steps down at every env step, on the same line"),
    ("initialisation", "BenchMARL: torchrl's MultiAgentMLP (torch's default Linear init, per agent)",
     "ours: init=torch, the same distribution, other draws"),
    ("parameter sharing", "BenchMARL's defaults share the policy and the critic across agents; turned off here",
     "ours: one actor and one critic per agent (MADDPG)"),
)
# Also different, but not on the tasks this is meant for (one group of agents whose actions span
# [-1, 1]): BenchMARL trains each agent group on its own with a critic over its group, ours one
# critic over all agents; our noise is in units of the [-1, 1] action, BenchMARL's in the env's
# (the same where u_range is 1). check_action_range refuses other tasks.


def benchmarl_task_config(task: str) -> dict:
    """BenchMARL's yaml for ``vmas/<task>`` (max_steps and the scenario's keyword arguments)."""
    py = benchmarl_ref.ensure_benchmarl_venv()
    r = subprocess.run([str(py), str(WORKER), "task-config", task], capture_output=True, text=True,
                       env=refenv.isolated_env(), cwd=WORKER.parent)
    if r.returncode != 0:
        raise BenchError(f"BenchMARL's task config for {task!r}: {refenv.last_error_line(r.stderr or r.stdout)}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def matched_config(task: str, agents: int, frames: int, eval_interval: int, task_config: dict,
                   threads: int = 1) -> dict:
    """Our settings for BenchMARL 1.5.2's MADDPG defaults (experiment, algorithm and MLP yaml)
    on ``vmas:<task>``, with parameter sharing off on its side: the same frames, networks,
    optimiser, discount, target rate, clipping, exploration, replay, update schedule and horizon."""
    # VMAS on the CPU, as BenchMARL samples there
    env_settings = {**{k: v for k, v in task_config.items() if k != "n_agents"}, "device": "cpu"}
    return {
        "env": f"vmas:{task}", "agents": agents, "algo": "maddpg", "recipe": "text", "device": "cpu",
        "steps": frames,
        # off_policy_n_envs_per_worker 10; 6,000 frames collected (600 steps of the 10 copies), then
        # off_policy_n_optimizer_steps 1000 updates of off_policy_train_batch_size 128
        "n_envs": 10, "update_every": FRAMES_PER_BATCH // 10, "updates_per_round": 1000, "batch_size": 128,
        "learning_starts": FRAMES_PER_BATCH, "buffer_size": 1_000_000,  # off_policy_memory_size
        # MlpConfig: num_cells [256, 256], Tanh; the critic takes the same config
        "actor_hidden": [256, 256], "critic_hidden": [256, 256], "activation": "tanh", "init": "torch",
        "actor_lr": 5e-5, "critic_lr": 5e-5,                      # lr (one for every loss)
        "gamma": 0.99, "tau": 0.005,                             # gamma, polyak_tau
        # clip_grad_norm with clip_grad_val 5, one norm per loss over all agents; our losses are summed
        # over agents where BenchMARL's are averaged, so our gradients are N times larger
        "grad_clip": 5.0 * agents, "grad_clip_scope": "global",
        "reward_norm": False,                                     # BenchMARL does not normalise rewards
        # torchrl's DDPGLoss on the group: the actors on -mean_i Q_i(s, pi_1(o_1)..pi_N(o_N)), every
        # action fresh, so every Q_i's gradient reaches every actor; the online actors' actions at s'
        # (delay_actor off); torchrl's VmasEnv marks the horizon terminated (no bootstrap there)
        "actor_q": "all", "target_action": "online", "time_limit": "terminate",
        # AdditiveGaussianModule: sigma * N(0, 1), sigma 0.8 -> 0.01 over a third of the frames
        "ou_theta": 1.0, "ou_sigma": 0.8, "ou_sigma_end": 0.01, "ou_anneal_steps": frames // 3,
        "eval_every": eval_interval, "eval_episodes": 10, "eval_modes": "primary",  # deterministic actions
        "log_every": FRAMES_PER_BATCH, "checkpoint_every": frames, "torch_threads": threads,
        "env_settings": env_settings,  # max_steps and the scenario's arguments, as BenchMARL's yaml
    }


def with_task_sets(task: str, task_config: dict, sets: list[str]) -> dict:
    """BenchMARL's task yaml with ``--task-set KEY=VALUE`` applied (values read as YAML), for both
    sides; a key the yaml does not have, or ``n_agents`` (``--agents``), is refused."""
    out = dict(task_config)
    for item in sets:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--task-set: got {item!r}, expected KEY=VALUE")
        if key == "n_agents":
            raise ConfigError("--task-set n_agents: the team size is --agents")
        if key not in task_config:
            raise ConfigError(f"--task-set {key}: BenchMARL's {task} yaml has no such setting; it has "
                              f"{', '.join(k for k in task_config if k != 'n_agents')}")
        out[key] = yaml.safe_load(text)
    return out


def check_action_range(task: str, agents: int, task_config: dict) -> None:
    """Refuse a task whose agents' actions do not span [-1, 1]: there the two sides' noise scales
    would differ (ours is in units of the [-1, 1] action, BenchMARL's in the env's)."""
    import numpy as np
    import vmas

    kwargs = {k: v for k, v in task_config.items() if k not in ("n_agents", "max_steps")}
    env = vmas.make_env(task, num_envs=1, device="cpu", continuous_actions=True, n_agents=agents, **kwargs)
    odd = [a.name for a in env.agents if not a.silent or not np.allclose(np.asarray(a.u_range, float), 1.0)]
    if odd:
        raise ConfigError(f"--task {task}: agents {', '.join(odd)} have actions outside [-1, 1] or a communication "
                          "part, where the two sides' exploration noise differs in scale; choose a task whose "
                          "actions span [-1, 1] (balance, navigation, transport, wheel)")


def _run_benchmarl(out: Path, task: str, agents: int, frames: int, eval_interval: int, seed: int, threads: int,
                   task_overrides: dict | None = None) -> None:
    py = benchmarl_ref.ensure_benchmarl_venv()
    settings = {"task": task, "n_agents": agents, "frames": frames, "eval_interval": eval_interval,
                "eval_episodes": 10, "seed": seed, "threads": threads, "share_params": False,
                "task_overrides": task_overrides or {},
                "out": str(out.resolve())}  # the worker runs in a folder of its own
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="benchmarl-learn-") as cwd:
        env = {**refenv.isolated_env(), "TQDM_DISABLE": "1"}
        r = subprocess.run([str(py), str(WORKER), "learn", json.dumps(settings)], capture_output=True, text=True,
                           cwd=cwd, env=env)
    if r.returncode != 0:
        raise BenchError(f"BenchMARL's run (seed {seed}) exited {r.returncode}: {refenv.last_error_line(r.stderr)}")


def _complete_benchmarl(path: Path) -> bool:
    try:
        return bool(json.loads(path.read_text()).get("complete"))
    except (OSError, json.JSONDecodeError):
        return False


def _complete_ours(run: Path) -> bool:
    try:
        return json.loads((run / "run.json").read_text()).get("status") == "complete"
    except (OSError, json.JSONDecodeError):
        return False


def cmd_run(args) -> int:
    if args.frames % FRAMES_PER_BATCH or args.eval_interval % FRAMES_PER_BATCH:
        raise ConfigError(f"--frames ({args.frames}) and --eval-interval ({args.eval_interval}) must be multiples "
                          f"of BenchMARL's {FRAMES_PER_BATCH} frames per collected batch")
    if args.frames % args.eval_interval:
        # else BenchMARL's last evaluation comes before the end and ours at it: finals at other frames
        raise ConfigError(f"--frames ({args.frames}) must be a multiple of --eval-interval ({args.eval_interval})")
    out = Path(args.out)
    yaml_config = benchmarl_task_config(args.task)
    task_config = with_task_sets(args.task, yaml_config, args.task_set)
    overrides = {k: v for k, v in task_config.items() if yaml_config.get(k) != v}
    agents = args.agents or int(task_config["n_agents"])
    check_action_range(args.task, agents, task_config)
    config = matched_config(args.task, agents, args.frames, args.eval_interval, task_config, args.threads)
    study = {"task": args.task, "agents": agents, "frames": args.frames, "eval_interval": args.eval_interval,
             "task_overrides": overrides}
    seeds = list(args.seeds)
    if (out / "plan.json").exists():  # a resumed study: its seeds must not be mixed with another's
        old = json.loads((out / "plan.json").read_text())
        old.setdefault("task_overrides", {})
        differ = [k for k in study if old.get(k) != study[k]]
        if differ:
            raise ConfigError(f"--out: '{out}' holds a study with other {', '.join(differ)}; use another --out")
        # the study's seeds are every invocation's: `--seeds 1 2` after `--seeds 0` keeps seed 0 in the report
        seeds = sorted(set(old.get("seeds", [])) | set(seeds))
    out.mkdir(parents=True, exist_ok=True)
    (out / "fle_config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    (out / "plan.json").write_text(json.dumps({"task": args.task, "agents": agents, "frames": args.frames,
                                               "eval_interval": args.eval_interval, "seeds": seeds,
                                               "benchmarl_task_config": task_config,
                                               "task_overrides": overrides,
                                               "not_matched": NOT_MATCHED}, indent=1))
    for seed in args.seeds:
        theirs = out / "benchmarl" / f"s{seed}.json"
        if args.side in ("both", "benchmarl") and not _complete_benchmarl(theirs):
            print(f"BenchMARL, seed {seed} ...", file=sys.stderr, flush=True)
            _run_benchmarl(theirs, args.task, agents, args.frames, args.eval_interval, seed, args.threads, overrides)
        ours = out / "fle" / f"s{seed}"
        if args.side in ("both", "fle") and not _complete_ours(ours):
            print(f"fle, seed {seed} ...", file=sys.stderr, flush=True)
            cmd = [sys.executable, "-m", "fle", "train", "--config", str(out / "fle_config.yaml"), "--seed", str(seed),
                   "--out", str(ours), "--no-progress", "--overwrite"]
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                raise BenchError(f"fle train (seed {seed}) exited {r.returncode}: {refenv.last_error_line(r.stderr)}")
    return 0


def _ours_curve(run: Path) -> tuple[list[tuple[int, float]], float | None]:
    """A run folder's evaluations (env steps, return) and its whole-run frames per second, read
    as ``fle report`` reads runs."""
    from fle.analysis.runs import curve, read_run

    r = read_run(run)
    steps, returns = curve(r, "env_steps", "eval/return_mean")
    logged, wall = curve(r, "env_steps", "wall_s")
    points = [(int(x), float(y)) for x, y in zip(steps, returns)]
    return points, (float(logged[-1] / wall[-1]) if len(wall) and wall[-1] else None)


def _draw_band(ax, curves: list[list[tuple[int, float]]], label: str, alpha: float, **style) -> list[int]:
    """One side's or variant's evaluations, mean ± s.e. over its seeds at the frames every seed has
    (returned); a single seed draws no band."""
    frames = sorted(set.intersection(*(set(f for f, _ in pts) for pts in curves)))
    ms = [_mean_se([dict(pts)[f] for pts in curves]) for f in frames]
    m, se = [x[0] for x in ms], [0.0 if math.isnan(x[1]) else x[1] for x in ms]
    ax.plot(frames, m, label=label, **style)
    ax.fill_between(frames, [x - y for x, y in zip(m, se)], [x + y for x, y in zip(m, se)], alpha=alpha)
    return frames


def _last3(points: list[tuple[int, float]]) -> float:
    """A seed's mean of its last three evaluations."""
    return sum(y for _, y in points[-3:]) / len(points[-3:])


def _mw_floor(n: int, m: int) -> str:
    """What the exact two-sided Mann-Whitney test can show with n and m seeds: its smallest p,
    every one of one side above every one of the other, is 2 / C(n + m, n)."""
    if min(n, m) < 1:
        return ""
    return f"With {n} and {m} seeds the exact two-sided Mann-Whitney p is never below {2 / math.comb(n + m, n):.3g}."


def _mean_se(values: list[float]) -> tuple[float, float]:
    n = len(values)
    mean = sum(values) / n
    return mean, (math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1) / n) if n > 1 else math.nan)


def cmd_report(args) -> int:
    from fle.analysis.plots import pyplot
    from fle.analysis.stats import mann_whitney, welch, welch_above
    from fle.analysis.tables import fmt, fmt_p

    out = Path(args.dir)
    plan = json.loads((out / "plan.json").read_text())
    sides: dict[str, dict[int, tuple[list, float | None]]] = {"BenchMARL": {}, "fle": {}}
    for seed in plan["seeds"]:
        theirs = out / "benchmarl" / f"s{seed}.json"
        if _complete_benchmarl(theirs):
            rec = json.loads(theirs.read_text())
            sides["BenchMARL"][seed] = ([(e["frames"], e["return_mean"]) for e in rec["evals"]], rec["frames_per_s"])
        if _complete_ours(out / "fle" / f"s{seed}"):
            sides["fle"][seed] = _ours_curve(out / "fle" / f"s{seed}")
    if not any(sides.values()):
        raise ConfigError(f"{out} holds no complete run of either side")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    summary = {"plan": plan, "sides": {}}
    both = sorted(set.intersection(*(set(f for f, _ in pts) for runs in sides.values() for pts, _ in runs.values())))
    for name, runs in sides.items():
        if not runs:
            continue
        frames = _draw_band(ax, [pts for pts, _ in runs.values()], f"{name} MADDPG ({len(runs)} seeds)", alpha=0.25)
        finals = [pts[-1][1] for pts, _ in runs.values()]
        first = both[0] if both else frames[0]  # the first evaluation both sides have
        firsts = [dict(pts)[first] for pts, _ in runs.values()]
        last3 = [_last3(pts) for pts, _ in runs.values()]  # descriptive: less noisy
        fps = [r for _, r in runs.values() if r]
        summary["sides"][name] = {"seeds": sorted(runs), "final": finals, "final_mean_se": _mean_se(finals),
                                  "first_frames": first, "first": firsts, "first_mean_se": _mean_se(firsts),
                                  "above_first_p": welch_above(finals, firsts),
                                  "last3": last3, "last3_mean_se": _mean_se(last3),
                                  "final_frames": [pts[-1][0] for pts, _ in runs.values()],
                                  "frames_per_s": fps, "frames_per_s_mean": sum(fps) / len(fps) if fps else None}
    ax.set_xlabel("frames (env steps over all copies)")
    ax.set_ylabel("evaluation return (team, 10 episodes)")
    changed = "".join(f", {k} {v}" for k, v in plan.get("task_overrides", {}).items())
    ax.set_title(f"vmas:{plan['task']}, N = {plan['agents']}{changed}: MADDPG, BenchMARL's settings")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=120)
    rows = ["| side | seeds | first evaluation | final evaluation (mean ± s.e.) | per seed | p above first | "
            "last 3 evaluations | frames/s (whole run) |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, s in summary["sides"].items():
        rows.append(f"| {name} | {len(s['seeds'])} | {fmt(*s['first_mean_se'])} at {s['first_frames']} | "
                    f"{fmt(*s['final_mean_se'])} | {', '.join(f'{v:.2f}' for v in s['final'])} | "
                    f"{fmt_p(s['above_first_p'])} | {fmt(*s['last3_mean_se'])} | {s['frames_per_s_mean']:.0f} |")
    rows += ["", "p above first: Welch, one-sided, final evaluation against the first one both sides have. Last 3 "
             "evaluations: each seed's mean of its last three, descriptive (one evaluation of 10 episodes is noisy)."]
    if len(summary["sides"]) == 2 and all(len(s["final"]) >= 2 for s in summary["sides"].values()):
        a, b = summary["sides"]["fle"]["final"], summary["sides"]["BenchMARL"]["final"]
        _, _, p_w = welch(a, b)
        _, p_mw = mann_whitney(a, b)
        summary["welch_p"], summary["mann_whitney_p"] = p_w, p_mw
        _, _, p_last3 = welch(summary["sides"]["fle"]["last3"], summary["sides"]["BenchMARL"]["last3"])
        summary["last3_welch_p"] = p_last3
        ratio = summary["sides"]["fle"]["frames_per_s_mean"] / summary["sides"]["BenchMARL"]["frames_per_s_mean"]
        summary["frames_per_s_ratio"] = ratio
        rows += ["", f"fle − BenchMARL, final evaluation: Welch p = {p_w:.3g}, Mann-Whitney p = {p_mw:.3g} (two-sided); "
                 f"last 3 evaluations (descriptive): Welch p = {p_last3:.3g}; "
                 f"frames per second, fle / BenchMARL: {ratio:.2f}x. {_mw_floor(len(a), len(b))}"]
    rows += ["", "Not matched:", ""] + [f"- {what}: {a}; {b}." for what, a, b in plan["not_matched"]]
    (out / "report.md").write_text("\n".join(rows) + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print("\n".join(rows))
    return 0


def _variant_settings(run: Path, base: dict) -> str:
    """What a run of a variant changes in the study's matched settings, as ``key=value`` pairs
    (its seed and where it went aside): a variant is named by what it sets, not by its folder."""
    from fle.algos import unread
    from fle.config import build_config, identity, to_dict
    from fle.runs import run_settings

    mine, _ = run_settings(yaml.safe_load((run / "config.yaml").read_text()))
    a, b = (to_dict(build_config(c)) for c in (base, mine))
    a, b = identity(a, unread(a["algo"])), identity(b, unread(b["algo"]))
    return ",".join(f"{k}={b[k]}" for k in sorted(b) if k != "seed" and b[k] != a.get(k)) or "(as matched)"


def cmd_variants(args) -> int:
    """Our side rerun with settings changed (diagnostics of a gap): every ``DIR/fle_*/s<seed>``
    folder of complete runs is one variant, named by the settings its runs change. Each variant's
    final evaluation against our matched side (``DIR/fle``) and against BenchMARL's, Welch and
    Mann-Whitney, two-sided, each family Holm-corrected over the variants."""
    from fle.analysis.plots import pyplot
    from fle.analysis.stats import holm, mann_whitney, welch
    from fle.analysis.tables import fmt, fmt_p

    out = Path(args.dir)
    plan = json.loads((out / "plan.json").read_text())
    base = yaml.safe_load((out / "fle_config.yaml").read_text())

    def ours(folder: Path) -> dict[int, Path]:
        return {int(r.name[1:]): r for r in sorted(folder.glob("s*")) if r.name[1:].isdigit() and _complete_ours(r)}

    arms: dict[str, dict] = {}
    theirs = {}
    for seed in plan["seeds"]:
        f = out / "benchmarl" / f"s{seed}.json"
        if _complete_benchmarl(f):
            theirs[seed] = [(e["frames"], e["return_mean"]) for e in json.loads(f.read_text())["evals"]]
    if len(theirs) < 2 or len(ours(out / "fle")) < 2:
        raise ConfigError(f"{out} needs at least 2 complete seeds of BenchMARL's side and of ours (fle/)")
    arms["BenchMARL"] = {"folder": "benchmarl", "curves": theirs, "q": {}}
    for folder in [out / "fle", *sorted(p for p in out.glob("fle_*") if p.is_dir())]:
        runs = ours(folder)
        if not runs:
            continue
        names = {_variant_settings(r, base) for r in runs.values()}
        if len(names) > 1:
            raise ConfigError(f"{folder}: its runs change different settings ({'; '.join(sorted(names))}); one "
                              "variant per folder")
        from fle.analysis.runs import curve, read_run
        curves, q = {}, {}
        for seed, r in runs.items():
            curves[seed] = _ours_curve(r)[0]
            steps, qs = curve(read_run(r), "env_steps", "q/pred")
            q[seed] = float(qs[-1]) if len(qs) else math.nan
        arms[names.pop() if folder.name != "fle" else "fle (as matched)"] = {"folder": folder.name, "curves": curves,
                                                                           "q": q}
    common = set.intersection(*(set(f for f, _ in p) for a in arms.values() for p in a["curves"].values()))
    first = min(common) if common else None  # the first evaluation every run has
    for a in arms.values():
        pts = a["curves"].values()
        a["final"] = [p[-1][1] for p in pts]
        a["first"] = [dict(p)[first] for p in pts] if first is not None else []
        a["last3"] = [_last3(p) for p in pts]
    variants = [k for k in arms if k not in ("BenchMARL", "fle (as matched)")]
    tests = {}
    for ref in ("fle (as matched)", "BenchMARL"):
        pw = [welch(arms[v]["final"], arms[ref]["final"])[2] for v in variants]
        pm = [mann_whitney(arms[v]["final"], arms[ref]["final"])[1] for v in variants]
        tests[ref] = {v: {"welch_p": w, "mann_whitney_p": m, "holm_welch": hw, "holm_mw": hm}
                      for v, w, m, hw, hm in zip(variants, pw, pm, holm(pw), holm(pm))}
    rows = [f"vmas:{plan['task']}, N = {plan['agents']}, {plan['frames']:,} frames: our MADDPG with BenchMARL's "
            "settings, each variant changing what its name says.", "",
            f"| arm | folder | seeds | first evaluation ({first:,} frames) | final (mean ± s.e.) | per seed | last 3 evaluations | "
            "final q/pred per seed | vs ours as matched: Welch, MW (Holm) | vs BenchMARL: Welch, MW (Holm) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, a in arms.items():
        def cell(ref):
            t = tests[ref].get(name)
            if t is None:
                return ""
            return (f"{fmt_p(t['welch_p'])}, {fmt_p(t['mann_whitney_p'])} ({fmt_p(t['holm_welch'])}, "
                    f"{fmt_p(t['holm_mw'])})")
        qs = ", ".join(f"{a['q'][s]:.1f}" for s in sorted(a["q"])) if a["q"] else ""
        rows.append(f"| {name} | {a['folder']} | {len(a['final'])} | {fmt(*_mean_se(a['first']))} | "
                    f"{fmt(*_mean_se(a['final']))} | {', '.join(f'{v:.1f}' for v in a['final'])} | "
                    f"{fmt(*_mean_se(a['last3']))} | {qs} | {cell('fle (as matched)')} | {cell('BenchMARL')} |")
    floors = sorted({_mw_floor(len(arms[v]["final"]), len(arms[ref]["final"])) for v in variants
                     if len(arms[v]["final"]) > 1
                     for ref in ("fle (as matched)", "BenchMARL")})
    rows += ["", "Tests: the final evaluation, two-sided; Holm over the variants within each column's family. "
             + " ".join(floors) + " Last 3 evaluations: each seed's mean of its last three, descriptive."]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, a in arms.items():
        n = len(a["final"])
        _draw_band(ax, list(a["curves"].values()), f"{name} ({n} seed{'s' if n != 1 else ''})", alpha=0.15,
                   lw=2.5 if name == "BenchMARL" else 1.5)
    ax.set_xlabel("frames (env steps over all copies)")
    ax.set_ylabel("evaluation return (team, 10 episodes)")
    ax.set_title(f"vmas:{plan['task']}, N = {plan['agents']}: our MADDPG's variants and BenchMARL's")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "variants.png", dpi=120)
    (out / "variants.md").write_text("\n".join(rows) + "\n")
    (out / "variants.json").write_text(json.dumps(
        {"arms": {k: {kk: vv for kk, vv in a.items() if kk != "curves"} for k, a in arms.items()},
         "curves": {k: {str(s): p for s, p in a["curves"].items()} for k, a in arms.items()}, "tests": tests},
        indent=1))
    print("\n".join(rows))
    return 0


def build_parser() -> ArgParser:
    p = ArgParser(prog="learn_benchmarl.py", description="MADDPG learning side by side with BenchMARL's on VMAS.")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="train both sides, seed by seed (resumable)")
    r.add_argument("--task", required=True, help="a VMAS task BenchMARL configures, e.g. balance, navigation")
    r.add_argument("--agents", type=bounded(int, min=1), default=0, help="agents (default: the task yaml's)")
    r.add_argument("--frames", type=bounded(int, min=FRAMES_PER_BATCH), required=True, help="frames per run")
    r.add_argument("--eval-interval", type=bounded(int, min=FRAMES_PER_BATCH), default=120_000,
                   help="frames between evaluations (BenchMARL's default 120000)")
    r.add_argument("--seeds", type=bounded(int, min=0), nargs="+", default=[0, 1, 2])
    r.add_argument("--side", choices=("both", "benchmarl", "fle"), default="both")
    r.add_argument("--threads", type=bounded(int, min=1), default=1, help="torch threads on both sides")
    r.add_argument("--task-set", action="append", default=[], metavar="KEY=VALUE",
                   help="a scenario setting of BenchMARL's task yaml changed on both sides (e.g. package_mass=5)")
    r.add_argument("--out", required=True, help="the study's folder")
    rep = sub.add_parser("report", help="curves, finals and frames/s of a study's folder")
    rep.add_argument("dir")
    var = sub.add_parser("variants", help="our side's variants (DIR/fle_*/s<seed>) against our matched side and "
                         "BenchMARL's")
    var.add_argument("dir")
    return p


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    return {"run": cmd_run, "report": cmd_report, "variants": cmd_variants}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(refenv.run(main, sys.argv[1:]))
