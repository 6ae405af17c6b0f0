"""Reading run folders as an analysis sees them: a run's config, status, metrics and
inspections (``Run``), the runs a sweep planned but never started (``Missing``), their grouping
into settings and arms (``Group``), and the curves and final values read from their metrics.
Nothing here imports the trainer: runs are data."""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from fle.algos import unread
from fle.config import Config, identity
from fle.evalmodes import PRIMARY_PREFIX, SECOND_MODES, mode_prefix
from fle.fields import ConfigError

# The runs of one group are seeds of one run: the same identity (fle.config.identity) but the seed,
# or the group mixes two experiments.
PER_SEED = "seed"
# What a setting is; the other settings of a sweep point make the arm.
SETTING_KEYS = ("env", "agents", "env_preset")
MODE_PREFIX = "eval/mode_"
# Per-arm diagnostics at the last evaluation, tabulated and plotted where the runs log them
# (``fle/z_spread`` only FLE runs: the spread of the action over samples of z_g).
DIAGNOSTICS = ("fle/z_spread", "explore/action_std")
# ``fle inspect heatmap``'s shares of latent samples (inspect/heatmap.json), per run.
HEATMAP = ("same_target", "both_target_1", "both_target_2")
# The final metric in the runs' other evaluation modes (fle.evalmodes), beside the primary one:
# the second mode (FLE's z_g = mu, the baselines' with their noise) and FLE's prior; each column
# takes, per run, the first of its modes that the run logged ("–" in runs from before them).
OTHER_MODES = {"second_mode": SECOND_MODES, "prior_mode": ("prior",)}


@dataclass
class Run:
    path: Path
    config: dict
    status: str
    env_steps: int
    rows: list[dict[str, str]]
    eval_json: dict | None
    point: dict[str, str] = field(default_factory=dict)  # the sweep point's settings, from its folder name
    heatmap: dict | None = None  # inspect/heatmap.json, when it was made at the run's final step
    modes: dict | None = None  # inspect/modes.json (each pair's mode shares), likewise
    # env steps at which a resume restarted the replay buffer empty (run.json's `resumes`): from
    # there the run is valid but not the uninterrupted one
    replay_restarts: list[int] = field(default_factory=list)

    @property
    def setting(self) -> tuple[str, int, str]:
        return self.config["env"], int(self.config["agents"]), str(self.config.get("env_preset", Config.env_preset))

    @property
    def algo(self) -> str:
        return self.config["algo"]

    @property
    def complete(self) -> bool:
        return self.status == "complete"


@dataclass
class Missing:
    """A run a sweep planned (``sweep.json``) that has no run folder."""
    path: Path
    status: str
    message: str


def find_runs(dirs: list[str]) -> tuple[list[Run], list[Missing]]:
    paths: list[Path] = []
    missing: list[Missing] = []
    for d in dirs:
        root = Path(d)
        if not root.is_dir():
            raise ConfigError(f"'{d}' is not a folder")
        found = sorted({p.parent for p in root.rglob("config.yaml")})
        if not found:
            raise ConfigError(f"no run folders (with a config.yaml) under '{d}'")
        paths.extend(p for p in found if p not in paths)
        missing += planned_but_absent(root)
    from tqdm import tqdm

    runs = [read_run(p) for p in tqdm(paths, desc="reading runs", unit="run", disable=None, leave=False)]
    return runs, missing


def planned_but_absent(root: Path) -> list[Missing]:
    """The runs ``root/sweep.json`` lists whose folder holds no ``config.yaml`` (never started)."""
    doc = read_json(root / "sweep.json") or {}
    out = []
    for row in doc.get("runs", []):
        if isinstance(row, dict) and "path" in row and not (root / row["path"] / "config.yaml").exists():
            out.append(Missing(root / row["path"], str(row.get("status", "missing")), str(row.get("message", ""))))
    return out


def read_run(path: Path) -> Run:
    try:
        config = yaml.safe_load((path / "config.yaml").read_text())
    except (OSError, yaml.YAMLError):
        raise ConfigError(f"'{path}/config.yaml' cannot be read as YAML") from None
    if not isinstance(config, dict) or not {"env", "agents", "algo"} <= set(config):
        raise ConfigError(f"'{path}/config.yaml' is not an fle run config (needs env, agents, algo)")
    status = read_json(path / "run.json") or {}
    rows = []
    if (path / "metrics.csv").exists():
        try:
            with open(path / "metrics.csv", newline="", encoding="utf-8") as fh:
                rows = list(csv.DictReader(fh))
        except (OSError, csv.Error, UnicodeDecodeError):
            raise ConfigError(f"'{path}/metrics.csv' cannot be read as CSV") from None
    env_steps = int(status.get("env_steps", 0))
    if status.get("status") == "running" and rows:
        # run.json names the step a running run (re)started from; its metrics say how far it has got
        try:
            env_steps = max(env_steps, int(float(rows[-1].get("env_steps") or 0)))
        except ValueError:
            pass
    heatmap = read_json(path / "inspect" / "heatmap.json")
    if heatmap is not None and (heatmap.get("env_steps") != env_steps or not isinstance(heatmap.get("shares"), dict)):
        heatmap = None
    modes = read_json(path / "inspect" / "modes.json")
    if modes is not None and (modes.get("env_steps") != env_steps or not isinstance(modes.get("pairs"), list)):
        modes = None
    restarts = [int(r.get("env_steps", 0)) for r in status.get("resumes", [])
                if isinstance(r, dict) and r.get("replay") == "restarted empty"]
    return Run(path, config, status.get("status", "unknown"), env_steps, rows, read_json(path / "eval.json"),
               sweep_point(path, config["algo"]), heatmap, modes, restarts)


def sweep_point(path: Path, algo: str) -> dict[str, str]:
    """``SWEEP_DIR/<point>/<algo>/s<seed>`` (a ``point.yaml`` beside the algorithm folders) ->
    the point's settings from its folder name (``fle sweep``'s ``point_name``); {} elsewhere."""
    point_dir = path.parent.parent
    if path.parent.name != algo or not (point_dir / "point.yaml").exists() or point_dir.name == "base":
        return {}
    point: dict[str, str] = {}
    last = None
    for piece in point_dir.name.split(","):
        key, sep, value = piece.partition("=")
        if sep:
            point[key], last = value, key
        elif last is not None:  # a value that held a comma
            point[last] += "," + piece
    return point


def read_json(path: Path) -> dict | None:
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        raise ConfigError(f"'{path}' cannot be read as JSON") from None
    return data if isinstance(data, dict) else None


def number(text) -> float:
    """A metrics.csv cell: empty (not logged in that row) is NaN."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def curve(run: Run, x_name: str, y_name: str) -> tuple[np.ndarray, np.ndarray]:
    """The rows where both columns were logged (evaluations are not in every row)."""
    x = np.array([number(r.get(x_name)) for r in run.rows])
    y = np.array([number(r.get(y_name)) for r in run.rows])
    keep = ~np.isnan(x) & ~np.isnan(y)
    return x[keep], y[keep]


def final_value(run: Run, name: str, source: str) -> float:
    """The metric at the run's last evaluation (``metrics``), or in its ``eval.json``."""
    if source == "eval":
        ev, key = run.eval_json or {}, name.removeprefix("eval/")
        value = ev.get(key, ev.get("stats", {}).get(key))
        return math.nan if value is None else float(value)
    logged = [v for v in (number(r.get(name)) for r in run.rows) if not math.isnan(v)]
    return logged[-1] if logged else math.nan


def first_and_final(runs: list[Run], name: str) -> tuple[list[float], list[float]]:
    """Per run, ``name`` at its first and at its last evaluation in metrics.csv: did it learn?"""
    return [curve(r, "env_steps", name)[1][0] for r in runs], [final_value(r, name, "metrics") for r in runs]


def other_mode_value(run: Run, metric: str, modes: tuple[str, ...], source: str) -> tuple[float, str]:
    """``metric`` (an ``eval/`` column) at the run's last evaluation in the first of ``modes``
    that it logged, and that mode's name; NaN and "" where it logged none (a run from before the
    modes, ``eval_modes: primary``), and always with ``--final eval`` (eval.json holds one mode)."""
    head, sep, tail = metric.partition("/")
    if head != PRIMARY_PREFIX or not sep or source != "metrics":
        return math.nan, ""
    logged = set(run.rows[0]) if run.rows else set()
    for name in modes:
        column = f"{mode_prefix(name)}/{tail}"
        if column in logged:
            return final_value(run, column, source), name
    return math.nan, ""


def mean_between(run: Run, name: str, lo: float, hi: float) -> float:
    """The mean of ``name`` over the rows logged from ``lo`` to ``hi`` env steps (both included):
    a phase of training, e.g. the exploration before a baseline starts to learn."""
    x, y = curve(run, "env_steps", name)
    y = y[(x >= lo) & (x <= hi)]
    return float(y.mean()) if len(y) else math.nan


def at_last_eval(run: Run, name: str, metric: str) -> float:
    """``name`` in the row of the last evaluation (the last row that logged ``metric``):
    ``explore/action_std`` is logged in every row, and the one beside the final return is wanted."""
    evaluated = [r for r in run.rows if not math.isnan(number(r.get(metric)))]
    return number(evaluated[-1].get(name)) if evaluated else math.nan


@dataclass
class Group:
    env: str
    agents: int
    env_preset: str
    arm: str
    algo: str
    runs: list[Run] = field(default_factory=list)

    @property
    def setting(self) -> tuple[str, int, str]:
        return self.env, self.agents, self.env_preset

    @property
    def complete(self) -> list[Run]:
        return [r for r in self.runs if r.complete]

    @property
    def incomplete(self) -> list[Run]:
        return [r for r in self.runs if not r.complete]

    def point_settings(self) -> str:
        """The sweep point's settings beyond the setting's own, whether or not the arm's name
        lists them (those shared by all of an algorithm's points in a setting are not)."""
        points = {",".join(f"{k}={v}" for k, v in r.point.items() if k not in SETTING_KEYS) for r in self.runs}
        return " | ".join(sorted(points))

    def mixed_settings(self) -> list[str]:
        """Settings (other than the per-seed ones) on which the group's runs disagree."""
        settings = [identity(r.config, unread(r.algo)) for r in self.runs]
        keys = {k for s in settings for k in s} - {PER_SEED}
        return sorted(k for k in keys if len({json.dumps(s.get(k), sort_keys=True) for s in settings}) > 1)


def arm_keys(runs: list[Run]) -> set[str]:
    """The point settings that tell one algorithm's points in one setting apart: those whose
    value is not the same in all of ``runs``. A budget a spec sets per environment (``steps``),
    or a setting one algorithm needs in every point (PS-DDPG's ``agent_updates=joint`` under the
    ``paper`` preset), is then no arm of its own, and ``others_actions=policy`` beside a point
    without it makes one."""
    keys = {k for r in runs for k in r.point} - set(SETTING_KEYS)
    return {k for k in keys if len({r.point.get(k) for r in runs}) > 1}


def arm_of(run: Run, keys: set[str]) -> str:
    """``fle,others_actions=policy``: the algorithm and the run's point settings among ``keys``."""
    return ",".join([run.algo, *(f"{k}={v}" for k, v in run.point.items() if k in keys)])


def group_runs(runs: list[Run]) -> list[Group]:
    by_algo: dict[tuple, list[Run]] = defaultdict(list)
    for r in runs:
        by_algo[(*r.setting, r.algo)].append(r)
    groups: dict[tuple, Group] = {}
    for (*setting, algo), rs in by_algo.items():
        keys = arm_keys(rs)
        for r in rs:
            arm = arm_of(r, keys)
            groups.setdefault((*setting, algo, arm), Group(*setting, arm, algo)).runs.append(r)
    return [groups[k] for k in sorted(groups)]


def columns_of(runs: list[Run]) -> list[str]:
    """The metrics.csv columns of these runs, in their order (mode columns in the env's order)."""
    return list(dict.fromkeys(k for r in runs for row in r.rows[:1] for k in row))


def setting_label(env: str, agents: int, env_preset: str) -> str:
    preset = "" if env_preset == Config.env_preset else f" ({env_preset})"
    return f"{env}{preset}, N = {agents}"


def band(runs: list[Run], x_name: str, y_name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Mean and s.e. over runs on one x grid: the union of their x values over the range that
    every run covers, each run linearly interpolated onto it (a no-op when they share a grid)."""
    curves = [c for c in (curve(r, x_name, y_name) for r in runs) if len(c[0])]
    if not curves:
        return None
    lo, hi = max(c[0].min() for c in curves), min(c[0].max() for c in curves)
    x = np.unique(np.concatenate([c[0] for c in curves]))
    x = x[(x >= lo) & (x <= hi)]
    ys = np.stack([np.interp(x, cx, cy) for cx, cy in curves])
    se = ys.std(0, ddof=1) / math.sqrt(len(ys)) if len(ys) > 1 else np.zeros_like(x)
    return x, ys.mean(0), se
