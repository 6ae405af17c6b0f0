"""``fle sweep``: many seeds of several algorithms (and a grid of settings), trained on Ray.

    fle sweep CONFIG.yaml [--seeds K | --seed-list 0,1,2] [--algos fle,maddpg] [--out SWEEP_DIR]
                          [--ray-address ADDR] [--workers W] [--set key=value ...]

CONFIG.yaml is a training config (the fields of :class:`fle.config.Config`, flat, plus
``env.<key>``) with an optional ``sweep:`` mapping of setting -> list of values; the grid is
their product. ``sweep:`` may also list ``algo`` and ``seed``, the defaults of ``--algos`` and
``--seeds``. Every (grid point, algo, seed) is one run folder ``SWEEP_DIR/<point>/<algo>/s<seed>``,
trained by ``python -m fle train`` in a subprocess, the same code path as ``fle train``; a
subprocess also keeps each run's torch threads, memory and signals its own.

Re-running the same command continues the sweep: complete runs are skipped, stopped or
interrupted ones resumed (``fle train --resume``), missing ones started. The whole sweep is
validated (every run's config, every existing folder) before anything starts.
"""

from __future__ import annotations

import datetime
import fcntl
import itertools
import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from fle.algos import algo_names
from fle.config import flatten_env, load_yaml, to_dict
from fle.fields import ArgParser, ConfigError, bounded, parse_sets
from fle.runs import RunFolder, atomic_write_text
from fle.training import differences, make_config

DEFAULT_SEEDS = 5
POLL_S = 0.5
"""How often a worker looks at its training subprocess, and the driver at its runs; between
looks each can be interrupted."""

RAY_MISSING = "ray is not installed: pip install 'fle[sweep]'"
# The run's own settings, set per run by the sweep itself: a base config may not fix them.
PER_RUN_KEYS = {"algo": "--algos or sweep: {algo: [...]}", "seed": "--seeds, --seed-list or sweep: {seed: [...]}",
                "out": "--out"}


def build_parser() -> ArgParser:
    p = ArgParser(prog="fle sweep", description="Multi-seed sweeps over algorithms and a grid of settings, on Ray.",
               epilog="CONFIG.yaml holds the settings of `fle train --help` (plus env.<key>) and an optional "
                      "sweep: mapping of setting -> [values], or a list of such grids; sweep: may also list "
                      "algo and seed. Runs go to SWEEP_DIR/<point>/<algo>/s<seed>; running the same command "
                      "again skips complete runs and resumes stopped ones. Ctrl-C or kill stops the runs in "
                      "flight at a checkpoint.")
    p.add_argument("config", help="YAML training config; an optional 'sweep:' mapping gives the grid")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", metavar="K", type=bounded(int, min=1), help=f"seeds 0..K-1 (default: sweep.seed, else {DEFAULT_SEEDS})")
    seeds.add_argument("--seed-list", metavar="S,S,...", help="these seeds, e.g. 0,1,2")
    p.add_argument("--algos", metavar="A,A,...",
                   help="algorithms (default: sweep.algo, else every one); a grid that lists its algorithms "
                        "runs those of them named here")
    p.add_argument("--out", metavar="SWEEP_DIR", help="sweep folder (default: runs/sweep-<config name>)")
    p.add_argument("--ray-address", metavar="ADDR",
                   help="an existing Ray cluster: 'auto' on a cluster node, or ray://host:port")
    p.add_argument("--workers", metavar="W", type=bounded(int, min=1),
                   help="runs at once (default: local CPUs, or the cluster's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a setting in every run")
    p.add_argument("--only", metavar="KEY=VALUE,...",
                   help="only the grid points with all of these settings, written as in their folder names "
                        "(e.g. env=two_cars,agents=8): a large spec run in parts")
    return p


# -- the plan -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Run:
    point: str        # the grid point's folder name
    algo: str
    seed: int
    path: Path        # the run folder
    point_config: Path
    steps: int
    action: str       # skip | skip-failed | start | restart | resume


def parse_int_list(flag: str, text: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError(f"{flag}: got {text!r}, expected comma-separated integers, e.g. 0,1,2") from None
    if any(v < 0 for v in values) or len(set(values)) != len(values):
        raise ConfigError(f"{flag}: got {text!r}, expected distinct integers >= 0")
    return values


def read_sweep_config(path: str) -> tuple[dict[str, Any], list[dict[str, list]]]:
    """CONFIG.yaml -> (base settings, grids). ``sweep:`` is one grid (setting -> values) or a
    list of them, whose union is swept: a list lets one file hold settings that do not form a
    product, such as each environment with its own agent counts."""
    data = load_yaml(path)
    grids = data.pop("sweep", None) or {}
    grids = grids if isinstance(grids, list) else [grids]
    for i, grid in enumerate(grids):
        where = "sweep" if len(grids) == 1 else f"sweep[{i}]"
        if not isinstance(grid, dict):
            raise ConfigError(f"{where}: in '{path}' expected a mapping of setting: [values], "
                              f"e.g. sweep: {{agents: [2, 5]}}")
        for key, values in grid.items():
            if not isinstance(values, list) or not values:
                raise ConfigError(f"{where}.{key}: got {values!r}, expected a non-empty list of values")
            if len({yaml.safe_dump(v) for v in values}) != len(values):
                raise ConfigError(f"{where}.{key}: lists a value twice")
    for key, where in PER_RUN_KEYS.items():
        if key in data:
            raise ConfigError(f"{key}: a sweep sets it per run ({where}); remove it from '{path}'")
    return flat(data), [dict(g) for g in grids]


def flat(layer: dict[str, Any]) -> dict[str, Any]:
    """One layer with every environment setting as an ``env.<key>`` entry."""
    layer = flatten_env(layer)
    env = layer.pop("env_settings", {})
    return {**layer, **{f"env.{k}": v for k, v in env.items()}}


def choose_algos(args, grid: dict[str, list]) -> list[str]:
    """A grid's algorithms: those it lists (every one if it lists none); ``--algos`` picks among
    them, so that a spec whose grids list different algorithms runs only the asked-for ones
    where they are listed (``--algos maddpg`` on Table 1 is its MADDPG runs, not MADDPG added
    to the grids of FLE's own arms)."""
    listed = grid.pop("algo", None)
    if args.algos is None:
        algos = listed or algo_names()
    else:
        algos = [a.strip() for a in args.algos.split(",")]
    if not all(a in algo_names() for a in algos) or len(set(algos)) != len(algos):
        flag = "--algos" if args.algos is not None else "sweep.algo"
        raise ConfigError(f"{flag}: got {','.join(map(str, algos))!r}, expected distinct names "
                          f"from {', '.join(algo_names())}")
    return [a for a in algos if a in listed] if args.algos is not None and listed else algos


def choose_seeds(args, grid: dict[str, list]) -> list[int]:
    listed = grid.pop("seed", None)
    if args.seeds is not None:
        return list(range(args.seeds))
    if args.seed_list is not None:
        return parse_int_list("--seed-list", args.seed_list)
    if listed is not None:
        return parse_int_list("sweep.seed", ",".join(map(str, listed)))
    return list(range(DEFAULT_SEEDS))


_SAFE = re.compile(r"[^A-Za-z0-9._=,+-]")  # what a folder name keeps; anything else becomes _


def point_name(point: dict[str, Any]) -> str:
    """``{agents: 2, actor_hidden: [64, 64]}`` -> ``agents=2,actor_hidden=64x64``: readable and
    safe as a folder name on any filesystem."""
    if not point:
        return "base"

    def text(v):
        return "x".join(map(str, v)) if isinstance(v, (list, tuple)) else str(v)

    name = ",".join(f"{k}={text(v)}" for k, v in point.items())
    return _SAFE.sub("_", name)


def point_has(name: str, settings: str) -> bool:
    """Whether the point folder ``name`` has every one of the comma-separated ``settings``, each
    written as in the folder name (``agents=1`` is not ``agents=10``) or as in the spec
    (``env=vmas:wheel`` is the folder's ``env=vmas_wheel``); ``""`` is every point."""
    wanted = {_SAFE.sub("_", s) for s in settings.split(",")} - {""}
    return wanted <= set(name.split(","))


def grid_points(grid: dict[str, list]) -> list[dict[str, Any]]:
    keys = list(grid)
    return [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]


def plan(args) -> tuple[Path, list[Run], dict[Path, dict]]:
    """Every run of the sweep with what to do about it, and each point's config layer; raises
    ConfigError for anything wrong before a single run starts."""
    base, grids = read_sweep_config(args.config)
    sets = flat(parse_sets(args.set))
    swept = {k for g in grids for k in flat(g)}
    clash = sorted(set(sets) & ({*PER_RUN_KEYS} | swept))
    if clash:
        raise ConfigError(f"--set {clash[0]}: the sweep sets it per run; change it in '{args.config}' instead")
    out = Path(args.out or f"runs/sweep-{Path(args.config).stem}").absolute()
    runs, layers, names = [], {}, {}
    for grid in grids:
        algos = choose_algos(args, grid)  # takes algo and seed out of the grid
        seeds = choose_seeds(args, grid)
        for point in grid_points(grid):
            name = point_name(point)
            if name in names:
                raise ConfigError(f"sweep: grid points {names[name]} and {point} share the folder name '{name}'")
            names[name] = point
            if args.only and not point_has(name, args.only):
                continue
            layer = {**base, **flat(point), **sets}
            layer_path = out / name / "point.yaml"
            layers[layer_path] = layer
            for algo in algos:
                for seed in seeds:
                    runs.append(plan_run(out, name, layer, layer_path, algo, seed))
    if args.only and not runs:
        raise ConfigError(f"--only {args.only}: no grid point of '{args.config}' has all of these settings; "
                          f"point names look like '{next(iter(names), 'base')}'")
    if not runs:
        raise ConfigError(f"--algos {args.algos}: no grid of '{args.config}' lists any of these algorithms")
    return out, runs, layers


def plan_run(out: Path, name: str, layer: dict, layer_path: Path, algo: str, seed: int) -> Run:
    where = f"{name}/{algo}/s{seed}"
    try:
        cfg = make_config(layer, {"algo": algo, "seed": seed})
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    path = out / name / algo / f"s{seed}"
    return Run(name, algo, seed, path, layer_path, cfg.steps, existing_action(path, cfg, where))


def existing_action(path: Path, cfg, where: str) -> str:
    """What a folder already there asks for; a run made with other settings is an error (the
    sweep would otherwise mix two experiments under one name)."""
    run = RunFolder(path)
    if not run.exists():
        return "start"
    status = run.status().get("status")
    try:
        saved = to_dict(make_config(run.read_config()))
    except ConfigError as exc:
        raise ConfigError(f"{where}: the existing run's config.yaml is not valid ({exc})") from None
    diff = differences(saved, cfg)
    if saved["steps"] > cfg.steps:
        diff.append("steps")
    if diff:
        raise ConfigError(f"{where}: '{path}' holds a run with other settings ({', '.join(diff)}); "
                          f"use another --out or remove it")
    if status == "failed":
        return "skip-failed"
    if status == "complete" and saved["steps"] == cfg.steps:
        return "skip"
    # A run killed before its first checkpoint has nothing to resume from: start it afresh.
    return "resume" if run.latest.exists() else "restart"


def train_args(run: Run) -> list[str]:
    """The ``fle train`` arguments that carry out ``run.action``."""
    if run.action == "resume":
        return ["train", "--resume", str(run.path), "--steps", str(run.steps), "--no-progress"]
    fresh = ["train", "--config", str(run.point_config), "--algo", run.algo, "--seed", str(run.seed),
             "--out", str(run.path), "--no-progress"]
    return fresh + (["--overwrite"] if run.action == "restart" else [])


# -- one run, on a Ray worker -------------------------------------------------------------------
def train_in_subprocess(argv: list[str], log_path: str) -> int:
    """``python -m fle train ...`` with one torch thread, so that W workers share the cores
    rather than each grabbing all of them. Cancelled (Ctrl-C on the sweep, ``ray.cancel``), it
    sends SIGTERM and waits: ``fle train`` then checkpoints and marks the run 'stopped', so the
    next sweep resumes it instead of losing it. The environment and the interpreter are the
    worker's own, as they must be on a cluster node."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "fle", *argv]
    with open(log_path, "a", encoding="utf-8") as log:
        log.write(f"$ {' '.join(cmd)}\n")
        log.flush()
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        try:
            # Polling, not a blocking wait: a cancellation is delivered between two looks.
            while proc.poll() is None:
                time.sleep(POLL_S)
        except BaseException:
            proc.send_signal(signal.SIGTERM)
            proc.wait()
            raise
    return proc.returncode


# -- the sweep ----------------------------------------------------------------------------------
def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    out, runs, layers = plan(args)
    try:
        import ray
    except ImportError:
        raise ConfigError(RAY_MISSING) from None
    todo = [r for r in runs if r.action in ("start", "restart", "resume")]
    counts = {a: sum(r.action == a for r in runs) for a in ("skip", "skip-failed", "start", "restart", "resume")}
    print(f"sweep {out}: {len(runs)} runs; {counts['skip']} complete, {counts['skip-failed']} failed before "
          f"(kept), {counts['resume']} to resume, {counts['start'] + counts['restart']} to start")
    out.mkdir(parents=True, exist_ok=True)
    with sweep_lock(out):
        for path, layer in layers.items():
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, yaml.safe_dump(layer, sort_keys=False))
        summary = Summary(out, argv, runs)
        if todo:
            run_on_ray(ray, todo, summary, args.workers, args.ray_address)
        summary.write()
    unfinished = [r for r in summary.rows if r["status"] != "complete"]
    print(f"{len(runs) - len(unfinished)} of {len(runs)} runs complete; summary: {summary.path}")
    for row in unfinished:
        if row["status"] != "pending":  # the ones an interruption kept from starting are counted below
            print(f"  {row['path']}: {row['status']} {row['message']}".rstrip())
    print(f"tables and curves: fle report {out}")
    if summary.interrupted:
        waiting = sum(r["status"] == "pending" for r in summary.rows)
        print(f"interrupted: the runs in flight were checkpointed and {waiting} not started; "
              f"run the same command to go on")
        return 130
    return 1 if unfinished else 0


class sweep_lock:
    """One sweep at a time per folder: two would train the same run folders at once."""

    def __init__(self, out: Path):
        self.path = out / ".sweep.lock"

    def __enter__(self):
        self.fh = open(self.path, "w")
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.fh.close()
            raise ConfigError(f"--out: another fle sweep is running in '{self.path.parent}'") from None
        return self

    def __exit__(self, *exc):
        fcntl.flock(self.fh, fcntl.LOCK_UN)
        self.fh.close()


class Summary:
    """``SWEEP_DIR/sweep.json``: each run's action and outcome, rewritten as runs finish so that
    it can be watched."""

    def __init__(self, out: Path, argv: list[str], runs: list[Run]):
        self.path, self.out, self.interrupted = out / "sweep.json", out, False
        self.started = time.time()
        self.header = {"command": ["fle", "sweep", *argv],
                       "started": datetime.datetime.now().astimezone().isoformat(timespec="seconds")}
        self.rows = [self._row(r, "pending" if r.action in ("start", "restart", "resume") else None) for r in runs]
        self.index = {r.path: i for i, r in enumerate(runs)}

    def _row(self, run: Run, status: str | None, wall_s: float = 0.0, message: str = "") -> dict:
        return {"path": str(run.path.relative_to(self.out)), "point": run.point, "algo": run.algo,
                "seed": run.seed, "action": run.action,
                "status": status or RunFolder(run.path).status().get("status", "missing"),
                "wall_s": round(wall_s, 1), "message": message}

    def record(self, run: Run, wall_s: float, message: str = "") -> dict:
        row = self._row(run, None, wall_s, message)
        self.rows[self.index[run.path]] = row
        self.write()
        return row

    def write(self) -> None:
        doc = {**self.header, "wall_s": round(time.time() - self.started, 1),
               "interrupted": self.interrupted, "runs": self.rows}
        atomic_write_text(self.path, json.dumps(doc, indent=2) + "\n")


def log_path(run: Run) -> Path:
    """Beside the run folder, not in it: a restart (``--overwrite``) replaces the folder."""
    return run.path.parent / f"s{run.seed}.log"


def last_line(path: Path) -> str:
    try:
        lines = [ln for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1].strip() if lines else ""


def run_on_ray(ray, todo: list[Run], summary: Summary, workers: int | None, address: str | None) -> None:
    """Keep ``workers`` runs in flight until all are done; a progress bar counts finished runs."""
    from tqdm import tqdm

    start_ray(ray, address, workers)
    stop_on_sigterm = signal.signal(signal.SIGTERM, raise_interrupt)
    try:
        if workers is None:
            workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        task = ray.remote(num_cpus=1, max_retries=0)(train_in_subprocess)
        queue, pending = list(todo), {}
        done_before = len(summary.rows) - len(todo)
        with tqdm(total=len(summary.rows), initial=done_before, unit="run", desc="sweep", dynamic_ncols=True) as bar:
            try:
                while queue or pending:
                    while queue and len(pending) < workers:
                        run = queue.pop(0)
                        run.path.parent.mkdir(parents=True, exist_ok=True)
                        pending[task.remote(train_args(run), str(log_path(run)))] = (run, time.time())
                    # A timeout, so that Ctrl-C and SIGTERM are handled while runs go on.
                    ready, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_S)
                    for ref in ready:
                        run, t0 = pending.pop(ref)
                        row = finish(ray, ref, run, t0, summary)
                        bar.update(1)
                        bar.write(f"{row['path']}: {row['status']} ({row['wall_s']:.0f} s) {row['message']}".rstrip())
            except KeyboardInterrupt:
                summary.interrupted = True
                bar.write("interrupted: stopping the runs in flight (they checkpoint first)")
                for ref in pending:
                    ray.cancel(ref)
                for ref, (run, t0) in pending.items():
                    finish(ray, ref, run, t0, summary)
    finally:
        signal.signal(signal.SIGTERM, stop_on_sigterm)
        ray.shutdown()


def raise_interrupt(signum, frame):
    """`kill` stops a sweep as Ctrl-C does (a sweep in the background, under nohup, ignores
    SIGINT): the runs in flight checkpoint before it exits."""
    raise KeyboardInterrupt


def finish(ray, ref, run: Run, t0: float, summary: Summary) -> dict:
    """Record a finished (or cancelled) run from its folder's run.json and its log."""
    try:
        rc = ray.get(ref)
        message = "" if rc == 0 else f"(exit {rc}) {last_line(log_path(run))}"
    except (ray.exceptions.TaskCancelledError, ray.exceptions.RayTaskError) as exc:
        message = "" if isinstance(exc, ray.exceptions.TaskCancelledError) else last_line(log_path(run))
    except ray.exceptions.RayError as exc:  # the worker itself died (a node lost, out of memory)
        message = f"worker lost: {str(exc).splitlines()[0]}"
    return summary.record(run, time.time() - t0, message)


def start_ray(ray, address: str | None, workers: int | None) -> None:
    import logging

    quiet = {"logging_level": logging.ERROR, "log_to_driver": False}
    try:
        if address:
            ray.init(address=address, **quiet)
        else:
            # 'local' always starts a private instance, never joining a `ray start` cluster
            # found on this machine, so that --workers is what bounds the local CPU use.
            ray.init(address="local", num_cpus=workers or os.cpu_count() or 1, include_dashboard=False, **quiet)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        where = address or "a local Ray instance"
        raise ConfigError(f"--ray-address: cannot start or reach {where}: {str(exc).splitlines()[0]}") from None
