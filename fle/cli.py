"""The ``fle`` command: train, eval, render, list, bench. Bad input is one line and exit code 2."""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import os
import shutil
import sys
from pathlib import Path

from fle.config import FORKABLE, PRESETS, RECIPES, Config, build_config, check_file_layer, load_yaml, to_dict
from fle.evalmodes import EVAL_MODES, LATENT_MODES
from fle.fields import ArgParser, ConfigError, bounded, did_you_mean, parse_sets

EXIT_BAD_INPUT = 2
EXIT_FAULT = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT


def field_default(f: dataclasses.Field):
    return f.default if f.default is not dataclasses.MISSING else f.default_factory()


def default(name: str):
    """A Config field's default: the help texts quote the field instead of repeating its value."""
    return field_default(next(f for f in dataclasses.fields(Config) if f.name == name))


def either(names) -> str:
    """``a, b or c``."""
    names = list(names)
    return ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else "".join(names)


def field_help() -> str:
    lines = ["settings (YAML keys and --set KEY=VALUE):"]
    for f in dataclasses.fields(Config):
        lines.append(f"  {f.name} (default {field_default(f)!r}): {f.metadata['doc']}")
    lines.append("  env.<key>: a setting of the environment (see `fle list --env NAME`)")
    return "\n".join(lines)


LATENT_HELP = ("FLE: z_g sampled from q(z|s), z_g = mu, or z_g from the prior N(0, I) (default: the run's "
               "eval_latent); only for runs with a latent")
NOISE_HELP = "the baselines: act with their training exploration noise (default: without); not for runs with a latent"


def build_parser() -> ArgParser:
    from fle.algos import algo_names
    from fle.envs.registry import env_names

    more = "\n".join(f"  {name:10s}{what}" for name, (_, what) in PASSTHROUGH.items())
    p = ArgParser(prog="fle", description="Feudal Latent-space Exploration for multi-agent RL.",
                  epilog=f"commands that parse their own arguments (fle COMMAND --help):\n{more}",
                  formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="store_true", help="print the fle, torch and PettingZoo releases")
    sub = p.add_subparsers(dest="command", parser_class=ArgParser)

    t = sub.add_parser("train", help="train a run", epilog=field_help(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    preset_steps = "".join(f"; the {name} preset's {layer['steps']}" for name, layer in PRESETS.items()
                           if "steps" in layer)
    t.add_argument("--env", help=f"environment: {', '.join(env_names())} (see `fle list`) "
                   f"pettingzoo:<module path> or vmas:<scenario> (default {default('env')})")
    t.add_argument("--agents", type=str, help=f"number of agents (default {default('agents')}); "
                   "each env's range: `fle list`")
    t.add_argument("--algo", help=f"{either(algo_names())} (default {default('algo')})")
    t.add_argument("--preset", help=f"size preset: {either(PRESETS)}, sizes and budget only "
                   f"(default {default('preset')})")
    own = ", ".join(f"{name}: {layer['recipe']}" for name, layer in PRESETS.items())
    t.add_argument("--recipe", help=f"training recipe: {either(RECIPES)} (default: the preset's own; {own})")
    t.add_argument("--steps", type=str, help=f"env steps to train for (default {default('steps')}{preset_steps})")
    t.add_argument("--seed", type=str, help=f"seed of every random generator (default {default('seed')})")
    t.add_argument("--out", help="run folder (default runs/<env>-<algo>-n<agents>-s<seed>)")
    t.add_argument("--device", help=f"auto, cpu, cuda or cuda:N (default {default('device')})")
    t.add_argument("--config", help="YAML file of settings")
    t.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a setting")
    t.add_argument("--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR")
    t.add_argument("--fork", metavar="RUN_DIR", help="a new run in --out that continues RUN_DIR's latest checkpoint "
                   "(its networks, optimisers, replay buffer and generators) with the --set changes, of the "
                   "settings that `fle list` shows as forkable")
    t.add_argument("--overwrite", action="store_true", help="replace an existing run in --out")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")

    e = sub.add_parser("eval", help="evaluate a run's checkpoint")
    e.add_argument("run_dir")
    e.add_argument("--episodes", type=bounded(int, min=1), default=20)
    e.add_argument("--seed", type=bounded(int, min=0), default=12345)
    e.add_argument("--latent", choices=LATENT_MODES, help=LATENT_HELP)
    e.add_argument("--noise", action="store_true", help=NOISE_HELP)
    e.add_argument("--checkpoint", choices=["latest", "best"], default="latest")

    r = sub.add_parser("render", help="a video (GIF or MP4) of a run's trained team")
    r.add_argument("run_dir")
    r.add_argument("--out", required=True, metavar="FILE.gif|FILE.mp4", help="the video to write")
    r.add_argument("--episodes", type=bounded(int, min=1), default=1, help="episodes, one after the other (default 1)")
    r.add_argument("--seed", type=bounded(int, min=0), default=0, help="env seed of the first episode (then K+1, ...) and "
                   "seed of the latent samples (default 0)")
    r.add_argument("--latent", choices=LATENT_MODES, help=LATENT_HELP)
    r.add_argument("--checkpoint", choices=["latest", "best"], default="latest")
    r.add_argument("--samples", type=bounded(int, min=1), default=1, help="FLE: S latent samples of the same start, side by "
                   "side in one frame (default 1)")
    r.add_argument("--fps", type=bounded(int, min=1), default=25, help="frames per second (default 25)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")

    ls = sub.add_parser("list", help="registered environments, algorithms, presets and recipes")
    ls.add_argument("--env", help="also list this environment's settings")
    p.commands = [*sub.choices, *PASSTHROUGH]  # every command, for the messages that name them
    return p


def config_from_args(args) -> tuple[Config, dict[str, str]]:
    """The config ``fle train`` resolves from its flags, and the library releases recorded in the
    ``--config`` file where it is a run's own config.yaml (``{}`` otherwise)."""
    from fle.runs import LEGACY_KEY, RECORD_KEY, RunError, run_settings
    from fle.training import make_config

    layers, recorded = [], {}
    if args.config:
        values = load_yaml(args.config)
        if RECORD_KEY in values or LEGACY_KEY in values:  # a run's config: read as a resume reads it
            try:
                values, recorded = run_settings(values)
            except RunError as exc:
                raise ConfigError(f"config file '{args.config}': {exc}") from None
        layers.append(check_file_layer(values, args.config))
    flags = {k: getattr(args, k) for k in ("env", "agents", "algo", "preset", "recipe", "steps", "seed", "out", "device")
             if getattr(args, k) is not None}
    if args.no_progress:
        flags["progress"] = False
    layers.append(flags)
    layers.append(parse_sets(args.set))
    return make_config(*layers), recorded


def warn_releases(path: str, recorded: dict[str, str], cfg: Config) -> None:
    """One line per library whose release differs from the one the run recorded: a rerun there is
    valid, but need not reproduce the run (docs/reliability.md, "Reruns")."""
    from fle.envs.registry import get_env_spec
    from fle.versions import changed

    spec = get_env_spec(cfg.env)
    for name, was, now in changed(recorded, spec.release() if spec.release else None):
        print(f"warning: '{path}' was written with {name} {was}, this environment has {name} {now}: "
              f"the rerun need not reproduce the run", file=sys.stderr)


def cmd_train(args) -> int:
    from fle.runs import RunError, RunFolder
    from fle.training import make_config, train

    fork = None
    if args.fork:
        run, fork, cfg = prepare_fork(args)
    elif args.resume:
        run = RunFolder(args.resume)
        saved = run.read_config()
        if args.set or args.config or any(getattr(args, k) is not None for k in
                                          ("env", "agents", "algo", "preset", "recipe", "seed", "out", "device")):
            raise ConfigError("--resume continues a run with its own config: only --steps (to extend it) "
                              "and --no-progress may be given")
        extra = {"steps": args.steps} if args.steps is not None else {}
        cfg = make_config(saved, extra, {"progress": False} if args.no_progress else {})
        status = run.status()
        if status.get("status") == "complete" and cfg.steps <= status.get("env_steps", 0):
            # nothing to train: leave every file as it is (a resume rewrites run.json and latest.pt)
            print(f"'{run.path}' is already complete at {status['env_steps']} env steps; "
                  f"pass --steps above {status['env_steps']} to extend it")
            return 0
        if not run.latest.exists():
            raise RunError(f"'{run.path}' has no checkpoint to resume from")
        write_config(run, cfg)
    else:
        cfg, recorded = config_from_args(args)
        warn_releases(args.config, recorded, cfg)
        out = Path(cfg.out or f"runs/{cfg.env.replace(':', '_').replace('/', '_')}-{cfg.algo}-n{cfg.agents}-s{cfg.seed}")
        run = RunFolder(out)
        if run.exists() and not args.overwrite:
            raise RunError(f"'{out}' already holds a run: pass --resume {out} to continue it or --overwrite to replace it")
        make_run_folder(cfg, out, args.overwrite)
        write_config(run, cfg)
    print(f"run folder: {run.path}", flush=True)
    try:
        train(cfg, run, resume=bool(args.resume), fork=fork)
    except (RunError, ConfigError):
        if fork is not None and "forked_from" not in run.status():
            shutil.rmtree(run.path)  # the checkpoint did not load: no half-made fork stays behind
        raise
    print_evaluations(run, cfg.eval_episodes)
    status = run.status()
    if status.get("status") == "stopped" and status.get("stopped_by") == "SIGINT":
        return EXIT_INTERRUPTED  # as interrupted programs do, after the checkpoint
    return 0


def make_run_folder(cfg: Config, out: Path, overwrite: bool) -> None:
    """The checks a new run passes before its folder exists (settings the env rejects, a replay
    buffer or critics too big for memory, an unwritable place), then the folder, emptied first
    with ``overwrite``."""
    from fle.training import check_memory, make_env, resolve_device

    probe = make_env(cfg, 1, cfg.seed)  # settings the env rejects fail here, before any folder exists
    try:
        check_replay_memory(cfg, probe)
        check_memory(cfg, probe, resolve_device(cfg.device))
    finally:
        probe.close()
    check_writable(out)
    if overwrite and out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def prepare_fork(args):
    """``fle train --fork RUN_DIR --out NEW``: NEW starts as a copy of RUN_DIR's record up to its
    latest checkpoint (metrics.csv, TensorBoard events, best.pt) and its config with the --set
    changes, each a ``FORKABLE`` setting; the training loads RUN_DIR's latest.pt (``restore``).
    Returns the new run, the parent and the new config."""
    from fle.algos import unread
    from fle.runs import RunError, RunFolder, load_checkpoint
    from fle.training import make_config

    if args.resume or args.config or any(getattr(args, k) is not None for k in
                                         ("env", "agents", "algo", "preset", "recipe", "seed", "device")):
        raise ConfigError("--fork continues RUN_DIR with its own config: only --out, --set (of a forkable "
                          "setting), --steps, --overwrite and --no-progress may be given")
    if not args.out:
        raise ConfigError("--fork needs --out, the new run's folder")
    parent = RunFolder(args.fork)
    saved = parent.read_config()
    sets = parse_sets(args.set)
    fixed = sorted(k for k in sets if k.split(".")[0] not in FORKABLE)
    if fixed:
        raise ConfigError(f"--fork: {', '.join(fixed)} cannot change in a fork (the checkpoint fixes it); "
                          f"forkable: {', '.join(sorted(FORKABLE - {'steps'}))}")
    if not parent.latest.exists():
        raise RunError(f"'{parent.path}' has no checkpoint to fork from")
    unread_here = sorted(k for k in sets if k in unread(saved.get("algo", "")))
    if unread_here:
        raise ConfigError(f"--fork: {saved.get('algo')} does not read {', '.join(unread_here)}: the change "
                          f"would do nothing")
    extra = {"steps": args.steps} if args.steps is not None else {}
    cfg = make_config(saved, sets, extra, {"out": args.out}, {"progress": False} if args.no_progress else {})
    out = Path(args.out)
    if parent.path.resolve().is_relative_to(out.resolve()):
        raise ConfigError("--out: a fork needs a folder of its own, not RUN_DIR or a folder holding it "
                          "(use --resume to continue RUN_DIR)")
    run = RunFolder(out)
    if run.exists() and not args.overwrite:
        raise RunError(f"'{out}' already holds a run: pass --overwrite to replace it")
    if out.is_dir() and any(out.iterdir()) and not args.overwrite:
        raise RunError(f"--out: '{out}' is a folder with files in it, not a run: choose another or pass --overwrite")
    if out.exists() and not out.is_dir():
        raise RunError(f"--out: '{out}' is a file, not a folder")
    at = int(load_checkpoint(parent.latest)["counters"]["env_steps"])  # run.json may lag behind it
    if cfg.steps <= at:
        raise ConfigError(f"steps: {cfg.steps} is not above the checkpoint's {at} env steps: pass --steps above {at}")
    make_run_folder(cfg, out, args.overwrite)
    # the parent's record up to the checkpoint: the curves read on across the fork (rows after
    # the checkpoint, and TensorBoard events after it, are dropped as a resume drops them); its
    # best.pt stays behind, since the fork's best is its own from the fork on
    for name in ("metrics.csv", "tb"):
        src = parent.path / name
        if src.is_dir():
            shutil.copytree(src, out / name)
        elif src.exists():
            shutil.copy2(src, out / name)
    write_config(run, cfg)
    return run, parent, cfg


def print_evaluations(run, episodes: int) -> None:
    """The first, best and final evaluation in the run's metrics.csv, with their steps: whether
    the run learned, in three lines."""
    from fle.runs import read_metrics

    evals = [(int(r["env_steps"]), float(r["eval/return_mean"]), float(r["eval/return_se"]))
             for r in read_metrics(run.metrics) if r.get("eval/return_mean") not in (None, "")]
    if not evals:
        return
    best = max(evals, key=lambda e: e[1])
    for name, (step, mean, se) in (("first", evals[0]), ("best", best), ("final", evals[-1])):
        print(f"{name} eval return: {mean:.2f} ± {se:.2f} over {episodes} episodes at {step} env steps")


def write_config(run, cfg: Config) -> None:
    """The run's fully resolved ``config.yaml``, written atomically, with the library releases
    this session runs on under ``versions:`` (read back by nothing but people and reports)."""
    import yaml

    from fle.envs.registry import get_env_spec
    from fle.runs import atomic_write_text
    from fle.versions import versions

    spec = get_env_spec(cfg.env)
    record = {**to_dict(cfg), "versions": versions(spec.release() if spec.release else None)}
    atomic_write_text(run.config, yaml.safe_dump(record, sort_keys=False))


def check_replay_memory(cfg: Config, env) -> None:
    """A replay buffer that cannot fit in this machine's memory is a bad setting, not a crash."""
    from fle.buffer import ReplayBuffer

    per = ReplayBuffer.bytes_per_transition(env.n_agents, env.obs_dim, env.act_dim, cfg.replay_float16)
    need = per * cfg.buffer_size
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError):
        return
    if need > 0.8 * total:
        raise ConfigError(f"buffer_size: {cfg.buffer_size} transitions need {need / 2**30:.1f} GiB, more than "
                          f"80% of this machine's {total / 2**30:.1f} GiB")


def check_writable(out: Path) -> None:
    from fle.runs import RunError

    probe = out if out.exists() else next((p for p in out.parents if p.exists()), Path("."))
    if not probe.is_dir():
        raise RunError(f"--out: '{probe}' is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise RunError(f"--out: '{probe}' is not writable")


def cmd_eval(args) -> int:
    import torch

    from fle.runs import atomic_write_text
    from fle.training import evaluate, read_trained

    episodes, seed = args.episodes, args.seed
    trained = read_trained(args.run_dir, args.checkpoint)
    cfg, path = trained.cfg, trained.path
    mode = chosen_eval_mode(cfg.algo, args.latent, args.noise)
    learner = trained.learner()
    with torch.no_grad():
        result = evaluate(learner, cfg, episodes, seed=seed, mode=mode, progress=episodes > 16)
    result.update({"checkpoint": str(path), "seed": seed, "env_steps": trained.env_steps})
    atomic_write_text(trained.run.path / "eval.json", json.dumps(result, indent=2) + "\n")
    print(f"return: {result['return_mean']:.2f} ± {result['return_se']:.2f} over {episodes} episodes")
    for k, v in result["stats"].items():
        print(f"{k}: {v:.4g}")
    return 0


def chosen_eval_mode(algo: str, latent: str | None, noise: bool):
    """``fle eval``'s mode from ``--latent`` and ``--noise`` (None: the run's primary mode), each
    refused where the run's algorithm has no such mode (so never both)."""
    from fle.algos import ALGOS, require_latent

    if latent:
        require_latent(algo, "--latent")
    noisy = [m for m in ALGOS[algo].cls.eval_modes if m.noise]
    if noise and not noisy:
        raise ConfigError(f"--noise: this run's algorithm, {algo}, has no action noise (it explores through "
                          f"z_g); choose how z_g is drawn with --latent {either(LATENT_MODES)}")
    if latent:
        return EVAL_MODES[latent]
    return noisy[0] if noise else None


def cmd_render(args) -> int:
    from fle.render import render, summary

    try:
        result = render(args.run_dir, args.out, episodes=args.episodes, seed=args.seed, latent=args.latent,
                        checkpoint=args.checkpoint, samples=args.samples, fps=args.fps,
                        progress=not args.no_progress)
    except KeyboardInterrupt:
        print(f"interrupted: no video written to {args.out}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(summary(result))
    return 0


def cmd_list(args) -> int:
    from fle.algos import ALGOS
    from fle.envs.registry import env_names, get_env_spec
    from fle.versions import installed

    print("environments:")
    for name in env_names():
        spec = get_env_spec(name)
        hi = "any" if spec.max_agents is None else spec.max_agents
        print(f"  {name:12s} agents {spec.min_agents}..{hi}; presets: default, {', '.join(spec.presets)}; {spec.description}")
    print("  pettingzoo:<module path>  any PettingZoo ParallelEnv with Box actions, e.g. pettingzoo:mpe2.simple_spread_v4")
    vmas = f"vmas {installed('vmas')} installed" if installed("vmas") else "needs pip install -e '.[vmas]'"
    print(f"  vmas:<scenario>  a VMAS scenario with continuous actions, batched natively ({vmas}), e.g. vmas:transport")
    print("algorithms:")
    for name, spec in ALGOS.items():
        print(f"  {name:12s} {spec.description}")
    print("presets (--preset: sizes and budget; a few of its values):")
    for name in PRESETS:
        c = build_config({"preset": name})
        print(f"  {name:12s} steps {c.steps}, n_envs {c.n_envs}, batch {c.batch_size}, actor {list(c.actor_hidden)}, "
              f"critic {list(c.critic_hidden)}; its own recipe: {c.recipe}")
    print("recipes (--recipe: how it trains, over the preset):")
    for name, layer in RECIPES.items():
        values = ", ".join(f"{k}={v}" for k, v in layer.items()) or "(none: the fields' own defaults)"
        print(f"  {name:12s} {values}")
    print("forkable settings (fle train --fork RUN_DIR --out NEW --set KEY=VALUE):")
    print("  " + ", ".join(sorted(FORKABLE)))
    if args.env:
        spec = get_env_spec(args.env)
        print(f"settings of {args.env} (--set env.<key>=<value>):")
        if spec.settings is None:
            print("  (passed through to the environment unchecked)")
        else:
            for f in dataclasses.fields(spec.settings):
                print(f"  {f.name} (default {f.default!r}): {f.metadata.get('doc', '')}")
    return 0


PASSTHROUGH = {  # command -> (the module whose main(argv) runs it, what it does)
    "bench": ("fle.bench", "benchmarks: env speed, trainer speed"),
    "sweep": ("fle.sweep", "multi-seed sweeps on Ray"),
    "report": ("fle.analysis.report", "tables and plots from run folders"),
    "probe": ("fle.probe", "can an exploration scheme find the reward? (a zero or untrained policy)"),
    "inspect": ("fle.inspection", "latent heatmaps, sampled trajectories, t-SNE (Sec. 4.4)"),
}


def one_line(message: str) -> str:
    """User-supplied text inside a message (a key with a line break) must not split it."""
    return message.replace("\r", "\\r").replace("\n", "\\n")


def print_version() -> int:
    from fle.versions import versions

    v = versions()
    print(f"fle {v['fle']}, torch {v['torch']}, pettingzoo {v['pettingzoo']}, "
          f"gymnasium {v['gymnasium']}, numpy {v['numpy']}")
    return 0


def main(argv: list[str] | None = None) -> int:
    from fle.versions import DependencyError, check_libraries

    try:
        check_libraries()  # before the first import of torch or PettingZoo
    except DependencyError as exc:
        print(one_line(f"error: {exc}"), file=sys.stderr)
        return EXIT_BAD_INPUT
    from fle.envs.registry import EnvError
    from fle.runs import RunError
    from fle.training import NumericalFault

    try:
        argv = sys.argv[1:] if argv is None else list(argv)
        if argv and argv[0] in PASSTHROUGH:  # these parse their own arguments, --help included
            return importlib.import_module(PASSTHROUGH[argv[0]][0]).main(argv[1:])
        parser = build_parser()
        command = next((a for a in argv if not a.startswith("-")), None)  # fle's own options take no value
        if command is not None and command not in parser.commands:
            raise ConfigError(f"fle: unknown command {command!r}{did_you_mean(command, parser.commands)}: "
                              f"choose one of {either(parser.commands)} (fle --help)")
        args = parser.parse_args(argv)
        if args.version:
            return print_version()
        if args.command is None:
            raise ConfigError(f"fle: choose a command: {either(parser.commands)} (fle --help)")
        return {"train": cmd_train, "eval": cmd_eval, "render": cmd_render, "list": cmd_list}[args.command](args)
    except (ConfigError, EnvError, RunError, DependencyError) as exc:
        print(one_line(f"error: {exc}"), file=sys.stderr)
        return EXIT_BAD_INPUT
    except NumericalFault as exc:
        print(f"error: {exc}; the run stopped, its last checkpoint is intact", file=sys.stderr)
        return EXIT_FAULT
    except MemoryError:
        print("error: out of memory: reduce buffer_size, batch_size, n_envs or the network sizes", file=sys.stderr)
        return EXIT_FAULT


def entry() -> None:
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:  # `fle list | head`: the reader left, nothing is wrong
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    sys.exit(code)
