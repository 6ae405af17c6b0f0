"""``fle report``: tables, statistics and learning curves from run folders, and from nothing else.

    fle report SWEEP_OR_RUN_DIRS... [--out DIR] [--baseline ALGO_OR_ARM] [--paper-table]
               [--metric eval/return_mean] [--x env_steps] [--final metrics|eval]
               [--stats eval/turned,eval/passed] [--onset ALGO_OR_ARM]

Every folder given is searched for run folders (those holding a ``config.yaml``); each run is
read from its ``config.yaml``, ``run.json``, ``metrics.csv``, with ``--final eval`` its
``eval.json``, and ``inspect/heatmap.json`` and ``inspect/modes.json`` where ``fle inspect
heatmap`` or ``fle inspect modes`` wrote one at the run's final step (an inspection of an earlier
checkpoint is not the run's result); a sweep's ``sweep.json`` names the runs it planned, so that
one that never started is listed too. The trainer is never imported (runs are data).

Runs are grouped by **setting** (env, agents, env_preset) and **arm**: the algorithm plus those
settings of the run's sweep point, read from the point's folder name
(``SWEEP_DIR/<point>/<algo>/s<seed>``), that differ between that algorithm's points in the
setting (the others are listed, not named). With the points ``env=two_cars,agents=2`` and
``env=two_cars,agents=2,others_actions=policy``, FLE's runs make the arms ``fle`` and
``fle,others_actions=policy``. A run outside a sweep is its algorithm's arm. Only complete runs
are averaged; failed, stopped, unfinished and never-started runs are listed.

Writes to ``--out`` (default: the first folder given):

- ``summary.md``: per setting and arm, the final metric as mean ± standard error over the
  complete seeds (n), Welch's t-test against ``--baseline`` (t, degrees of freedom, two-sided
  p) and the Mann-Whitney U test beside it (U, two-sided p), each p also Holm-adjusted over the
  table's comparisons (every arm against the baseline, in every setting), the last
  evaluation's ``fle/z_spread`` and ``explore/action_std``, the games' success stats
  (``--stats``), mode shares and within-run mode split (and per pair of cars, from
  ``fle inspect modes``), and on the didactic scene the heatmap's shares (both agents head for
  the same target; for target 1; for target 2); then the runs left out;
- ``summary.csv``: the same numbers, one row per (setting, arm); ``runs.csv``: one row per run;
- ``curves.png``: the metric against ``--x``, mean ± s.e. band over seeds, one panel per
  setting (the paper's Figure 4 layout), and ``curves_<env>_n<agents>.png``, one per setting;
- ``curves_explore_action_std.png`` and, for FLE runs, ``curves_fle_z_spread.png``;
- ``scaling.png``: the final metric against N, one line per arm, where an env has several N;
- with ``--paper-table``: ``table1.md`` and ``table1.csv``, the paper's Table 1 beside ours
  (``fle/paper_results.yaml``), with Welch's t and the Mann-Whitney U test of FLE against each
  other algorithm, Holm-adjusted over the table's comparisons;
- with ``--onset ARM``: ``onset.md`` and ``onset.csv``, where that arm starts to learn in each
  setting: at every evaluation step after the first, the metric over the seeds that reached it,
  Welch's t-test against the first evaluation (and the Mann-Whitney U test, both Holm-adjusted
  over the setting's evaluations), and the smallest step with a higher mean and Welch's
  p < 0.05 (the evaluation at step b of a run is the final one of a b-step run: training never
  reads the budget, so this is the smallest budget that learns).
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from fle.algos import unread
from fle.config import Config, identity
from fle.evalmodes import EVAL_MODES, PRIMARY_PREFIX, SECOND_MODES, mode_prefix
from fle.fields import ArgParser, ConfigError
from fle.runs import run_settings

# The runs of one group are seeds of one run: the same identity (fle.config.identity) but the seed,
# or the group mixes two experiments.
PER_SEED = "seed"
# What a setting is; the other settings of a sweep point make the arm.
SETTING_KEYS = ("env", "agents", "env_preset")
# Modes that are failures rather than an answer: the within-run split is measured between the
# other modes (``not_turned`` in Turnplate, ``collided`` in Two Cars).
DEFAULT_FAILURE_MODES = "not_turned,collided"
DEFAULT_STATS = "eval/turned,eval/passed"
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
PAPER_RESULTS = Path(__file__).with_name("paper_results.yaml")
PAPER_ENV_PRESET = "paper"  # Table 1's settings are the envs' paper presets
FLE = "fle"
# The arms a spec runs with `fle`'s extensions (the latent study's choice) beside the paper's FLE:
# their sweep points set recipe: fle (configs/sweeps/table1.yaml).
WITH_DEFAULTS = "recipe=fle"
DPI = 100
PANEL_COLUMNS = 3
LINE_STYLES = ("-", "--", ":", "-.")


def build_parser() -> ArgParser:
    p = ArgParser(prog="fle report", description="Tables, statistics and learning curves from run folders.")
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run folders, or folders holding them (a sweep)")
    p.add_argument("--out", help="where to write (default: the first DIR)")
    p.add_argument("--baseline", metavar="ALGO_OR_ARM",
                   help="Welch's t-test and the Mann-Whitney U test of every arm against this one in each "
                        "setting: an algorithm (its arm without extra settings) or an arm as the table names it")
    p.add_argument("--paper-table", action="store_true",
                   help="also write table1.md / table1.csv: the paper's Table 1 beside these runs")
    p.add_argument("--metric", default="eval/return_mean", help="metrics.csv column to tabulate and plot")
    p.add_argument("--x", default="env_steps", help="metrics.csv column of the curves' x axis")
    p.add_argument("--final", choices=["metrics", "eval"], default="metrics",
                   help="final values from the last evaluation in metrics.csv, or from eval.json (`fle eval`)")
    p.add_argument("--stats", default=DEFAULT_STATS,
                   help="success stats to tabulate where runs have them (comma-separated columns)")
    p.add_argument("--onset", metavar="ALGO_OR_ARM",
                   help="also write onset.md / onset.csv: per setting, the first evaluation step at which "
                        "this arm's metric is above its first evaluation (Welch's t-test, p < 0.05)")
    p.add_argument("--failure-modes", default=DEFAULT_FAILURE_MODES,
                   help="modes that are failures, left out of the within-run split (comma-separated)")
    return p


# -- reading runs -------------------------------------------------------------------------------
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


# -- numbers ------------------------------------------------------------------------------------
def finite(values) -> np.ndarray:
    return np.asarray([x for x in values if not math.isnan(x)], float)


def mean_se(values) -> tuple[float, float]:
    """Mean and standard error (sample std / sqrt(n)) of the finite values; s.e. NaN below 2."""
    v = finite(values)
    if len(v) == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan


def welch(a, b) -> tuple[float, float, float]:
    """Welch's t-test of mean(a) against mean(b), unequal variances: t, the Welch-Satterthwaite
    degrees of freedom and the two-sided p. NaN where it is undefined: fewer than 2 finite
    values on a side, or no spread on either side."""
    a, b = finite(a), finite(b)
    if len(a) < 2 or len(b) < 2 or (a.var() == 0 and b.var() == 0):
        return math.nan, math.nan, math.nan
    from scipy import stats

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = stats.ttest_ind(a, b, equal_var=False)
    # Welch-Satterthwaite, written out (SciPy's result carries it only from 1.11 on):
    # dof = (va + vb)^2 / (va^2 / (na - 1) + vb^2 / (nb - 1)), v = s^2 / n per side.
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    dof = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    return float(res.statistic), float(dof), float(res.pvalue)


def mann_whitney(a, b) -> tuple[float, float]:
    """The Mann-Whitney U test of a against b, two-sided: U (the pairs (a_i, b_j) with a_i > b_j,
    ties counting one half) and p, exact where one side has at most 8 values and none are tied,
    else the normal approximation with tie and continuity corrections (SciPy's ``auto``). It
    compares ranks, so it does not lean on the normal approximation that bimodal outcomes (a seed
    learns or it does not) fit badly. NaN where it is undefined: fewer than 2 finite values on a
    side (as Welch's), or every value the same."""
    a, b = finite(a), finite(b)
    if len(a) < 2 or len(b) < 2 or np.ptp(np.concatenate([a, b])) == 0:
        return math.nan, math.nan
    from scipy import stats

    res = stats.mannwhitneyu(a, b, alternative="two-sided", method="auto")
    return float(res.statistic), float(res.pvalue)


def holm(p_values) -> list[float]:
    """Holm's step-down adjustment of one family of p-values: with the m defined ones sorted,
    p_(1) <= ... <= p_(m), the adjusted p_(i) = max over j <= i of min(1, (m - j + 1) p_(j)). It
    bounds the chance of any false rejection in the family at the level, whatever the tests'
    dependence. NaN (no test) stays NaN and is not counted in m."""
    p = np.asarray(p_values, float)
    out = np.full(len(p), math.nan)
    order = sorted(np.flatnonzero(~np.isnan(p)), key=lambda k: p[k])
    running = 0.0
    for i, k in enumerate(order):
        running = max(running, min(1.0, (len(order) - i) * p[k]))  # the max keeps the order of the p's
        out[k] = running
    return out.tolist()


@dataclass
class Comparison:
    """One planned comparison of two groups of seeds: Welch's t-test (t, dof, p) and the
    Mann-Whitney U test (u, p_mw), and each p Holm-adjusted within its table's family of
    comparisons (``adjust``). NaN where a test is undefined."""
    t: float = math.nan
    dof: float = math.nan
    p: float = math.nan
    u: float = math.nan
    p_mw: float = math.nan
    p_holm: float = math.nan
    p_mw_holm: float = math.nan

    def row(self) -> dict[str, float]:
        """The CSV columns: Welch's first (as before the rank test), then the rank test, then Holm."""
        return {"t": self.t, "dof": self.dof, "p": self.p, **self.added()}

    def added(self) -> dict[str, float]:
        return {"U": self.u, "p_mw": self.p_mw, "p_holm": self.p_holm, "p_mw_holm": self.p_mw_holm}


def compare(a, b) -> Comparison:
    return Comparison(*welch(a, b), *mann_whitney(a, b))


def adjust(family: list[Comparison]) -> None:
    """Holm's adjustment of each test's p over one family (every comparison a table reports)."""
    for c, p in zip(family, holm([c.p for c in family])):
        c.p_holm = p
    for c, p in zip(family, holm([c.p_mw for c in family])):
        c.p_mw_holm = p


TEST_HEAD = ["t", "dof", "p (Welch)", "U", "p (MW)", "Holm p (Welch)", "Holm p (MW)"]


def test_cells(row: dict) -> list[str]:
    """``TEST_HEAD``'s cells from a row holding ``Comparison.row()``."""
    return [fmt_num(row["t"]), fmt_num(row["dof"], 1), fmt_p(row["p"]), fmt_num(row["U"], 1), fmt_p(row["p_mw"]),
            fmt_p(row["p_holm"]), fmt_p(row["p_mw_holm"])]


def within_run_split(shares: dict[str, float], failure_modes: set[str]) -> float:
    """How evenly one policy splits between the successful modes: the smaller's share of the
    successful episodes (0 = always the same answer, 0.5 = half and half; NaN if none succeeded).
    Averaging shares over seeds cannot tell this apart from seeds that each commit to a
    different answer."""
    ok = [v for k, v in shares.items() if k not in failure_modes and not math.isnan(v)]
    total = sum(ok)
    return min(ok) / total if len(ok) >= 2 and total > 0 else math.nan


def spearman(x, y) -> tuple[float, float]:
    """Spearman's rho and its two-sided p over the pairs where both are finite; NaN below 3 pairs
    or without spread."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = ~np.isnan(x) & ~np.isnan(y)
    if keep.sum() < 3 or np.ptp(x[keep]) == 0 or np.ptp(y[keep]) == 0:
        return math.nan, math.nan
    from scipy import stats

    res = stats.spearmanr(x[keep], y[keep])
    return float(res.statistic), float(res.pvalue)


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
        settings = [identity(run_settings(r.config)[0], unread(r.algo)) for r in self.runs]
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


# -- the report ---------------------------------------------------------------------------------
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


# -- the paper's Table 1 ------------------------------------------------------------------------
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


# -- plots --------------------------------------------------------------------------------------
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


def pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


def arm_styles(groups: list[Group]) -> dict[str, dict]:
    """One colour and line style per arm, the same in every figure."""
    arms = sorted({g.arm for g in groups})
    return {a: {"color": f"C{i % 10}", "linestyle": LINE_STYLES[(i // 10) % len(LINE_STYLES)]}
            for i, a in enumerate(arms)}


def draw_bands(ax, groups: list[Group], x_name: str, y_name: str, styles: dict, seeds_in_label: bool) -> None:
    for g in groups:
        b = band(g.complete, x_name, y_name)
        if b is None:
            continue
        x, mean, se = b
        label = f"{g.arm} ({len(g.complete)} seeds)" if seeds_in_label else g.arm
        ax.plot(x, mean, label=label, **styles[g.arm])
        ax.fill_between(x, mean - se, mean + se, color=styles[g.arm]["color"], alpha=0.2, linewidth=0)


def by_setting(groups: list[Group]) -> dict[tuple, list[Group]]:
    out: dict[tuple, list[Group]] = defaultdict(list)
    for g in groups:
        out[g.setting].append(g)
    return dict(sorted(out.items()))


def file_stem(env: str, agents: int, env_preset: str) -> str:
    preset = "" if env_preset == Config.env_preset else f"_{env_preset}"
    return f"{env.replace(':', '_').replace('/', '_')}{preset}_n{agents}"


def legend_room(names, panels_width: float) -> tuple[int, float, float]:
    """Legend columns, figure width and the height the legend needs below the panels (inches).
    Long arm names (the latent study's) get one column and a figure wide enough to show them whole."""
    longest = max(map(len, names), default=0)
    ncol = 1 if longest > 40 else max(min(len(names), 4), 1)
    width = max(panels_width, min(16.0, 0.065 * longest * ncol + 1.0))
    return ncol, width, 0.2 * math.ceil(len(names) / ncol)


def plot_settings(groups: list[Group], out: Path, x_name: str, y_name: str, styles: dict) -> list[Path]:
    """One figure per setting, as Figure 1's report wrote them."""
    plt = pyplot()
    written = []
    for (env, agents, env_preset), gs in by_setting(groups).items():
        names = [f"{g.arm} ({len(g.complete)} seeds)" for g in gs]
        ncol, width, legend_h = legend_room(names, 6.0)
        fig, ax = plt.subplots(figsize=(width, 4 + legend_h), layout="constrained")
        draw_bands(ax, gs, x_name, y_name, styles, seeds_in_label=True)
        ax.set_title(f"{setting_label(env, agents, env_preset)}: {y_name}\n(mean ± s.e. over seeds)", fontsize=10)
        ax.set_xlabel(x_name)
        ax.set_ylabel(y_name)
        ax.grid(alpha=0.3)
        if ax.lines:
            fig.legend(loc="outside lower center", ncol=ncol, fontsize=8)
        path = out / f"curves_{file_stem(env, agents, env_preset)}.png"
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
        written.append(path)
    return written


def plot_panels(groups: list[Group], path: Path, x_name: str, y_name: str, styles: dict) -> Path | None:
    """One panel per setting in one figure (the paper's Figure 4: Waterworld N = 5 left,
    Multi-Walker N = 2 right), one legend for all; None where no group logs ``y_name``."""
    settings = {k: gs for k, gs in by_setting(groups).items() if any(band(g.complete, x_name, y_name) for g in gs)}
    if not settings:
        return None
    plt = pyplot()
    cols = min(len(settings), PANEL_COLUMNS)
    rows = math.ceil(len(settings) / cols)
    ncol, width, legend_h = legend_room({g.arm for gs in settings.values() for g in gs}, 5.0 * cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width, 3.6 * rows + 0.6 + legend_h), squeeze=False,
                             layout="constrained")
    for ax, ((env, agents, env_preset), gs) in zip(axes.flat, settings.items()):
        draw_bands(ax, gs, x_name, y_name, styles, seeds_in_label=False)
        ax.set_title(setting_label(env, agents, env_preset), fontsize=10)
        ax.set_xlabel(x_name)
        ax.set_ylabel(y_name)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(settings):]:
        ax.set_visible(False)
    labels = {}
    for ax in axes.flat:
        for line in ax.lines:
            labels.setdefault(line.get_label(), line)
    fig.suptitle(f"{y_name} against {x_name} (mean ± s.e. over seeds)", fontsize=11)
    fig.legend(list(labels.values()), list(labels), loc="outside lower center", ncol=ncol, fontsize=8)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_scaling(group_rows: list[dict], path: Path, metric: str, styles: dict) -> Path | None:
    """The final metric against N per arm, one panel per env (and env preset) run at several N."""
    envs: dict[tuple, list[dict]] = defaultdict(list)
    for r in group_rows:
        envs[r["env"], r["env_preset"]].append(r)
    envs = {k: rs for k, rs in envs.items() if len({r["agents"] for r in rs}) > 1}
    if not envs:
        return None
    plt = pyplot()
    ncol, width, legend_h = legend_room({r["arm"] for rs in envs.values() for r in rs}, 5.5 * len(envs))
    fig, axes = plt.subplots(1, len(envs), figsize=(width, 4.4 + legend_h), squeeze=False, layout="constrained")
    labels = {}
    for ax, ((env, env_preset), rs) in zip(axes.flat, sorted(envs.items())):
        for arm in sorted({r["arm"] for r in rs}):
            pts = sorted((r["agents"], r["mean"], r["se"]) for r in rs if r["arm"] == arm and r["seeds"])
            if not pts:
                continue
            n, mean, se = (np.array(v, float) for v in zip(*pts))
            line = ax.errorbar(n, mean, yerr=np.nan_to_num(se), marker="o", capsize=3, label=arm, **styles[arm])
            labels.setdefault(arm, line)
        ax.set_title(env if env_preset == Config.env_preset else f"{env} ({env_preset})", fontsize=10)
        ax.set_xlabel("N (agents)")
        ax.set_ylabel(f"final {metric}")
        ax.set_xticks(sorted({r["agents"] for r in rs}))
        ax.grid(alpha=0.3)
    fig.suptitle(f"Final {metric} against the number of agents\n(mean ± s.e. over seeds)", fontsize=11)
    fig.legend(list(labels.values()), list(labels), loc="outside lower center", ncol=ncol, fontsize=8)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_all(groups: list[Group], group_rows: list[dict], out: Path, x_name: str, metric: str) -> list[Path]:
    styles = arm_styles(groups)
    written = plot_settings(groups, out, x_name, metric, styles)
    written.append(plot_panels(groups, out / "curves.png", x_name, metric, styles))
    for name in DIAGNOSTICS:
        written.append(plot_panels(groups, out / f"curves_{name.replace('/', '_')}.png", x_name, name, styles))
    written.append(plot_scaling(group_rows, out / "scaling.png", metric, styles))
    return [p for p in written if p is not None]


# -- where an arm starts to learn ----------------------------------------------------------------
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


# -- the command --------------------------------------------------------------------------------
def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    runs, missing = find_runs(args.dirs)
    known = columns_of(runs)
    for flag, name in (("--metric", args.metric), ("--x", args.x)):
        if name not in known:
            raise ConfigError(f"{flag}: '{name}' is not a metrics.csv column of these runs "
                              f"(e.g. {', '.join(sorted(c for c in known if c.startswith('eval/'))[:6])})")
    if args.final == "eval":
        if not args.metric.startswith("eval/"):
            raise ConfigError(f"--final eval: eval.json holds only eval/ metrics, not '{args.metric}'")
        absent = [r.path for r in runs if r.complete and r.eval_json is None]
        if absent:
            raise ConfigError(f"--final eval: '{absent[0]}' has no eval.json (run `fle eval` on it)")
    groups = group_runs(runs)
    arms = sorted({g.arm for g in groups})
    if args.baseline is not None and args.baseline not in arms:
        raise ConfigError(f"--baseline: '{args.baseline}' is no arm of these runs; choose one of {', '.join(arms)}")
    if args.onset is not None and args.onset not in arms:
        raise ConfigError(f"--onset: '{args.onset}' is no arm of these runs; choose one of {', '.join(arms)}")
    if args.baseline is not None or args.paper_table or args.onset is not None:
        from fle.versions import require

        require("scipy", "fle report's tests (Welch's t, Mann-Whitney U)")
    stats = [s for s in args.stats.split(",") if s in known]
    modes = [c[len(MODE_PREFIX):] for c in known if c.startswith(MODE_PREFIX)]
    out = Path(args.out or args.dirs[0])
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: '{out}' is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    group_rows, run_rows = summarise(groups, args.metric, stats, modes, args.final,
                                     set(args.failure_modes.split(",")), args.baseline)
    table = markdown(group_rows, run_rows, missing, args.metric, stats, modes, args.final, args.baseline)
    (out / "summary.md").write_text(table, encoding="utf-8")
    write_csv(out / "summary.csv", group_rows)
    write_csv(out / "runs.csv", run_rows + [{"path": str(m.path), "status": m.status} for m in missing])
    written = ["summary.md", "summary.csv", "runs.csv"]
    if args.paper_table:
        finals = {(g.setting, g.arm): [final_value(r, args.metric, args.final) for r in g.complete] for g in groups}
        text, rows = paper_table(group_rows, finals, args.metric, read_paper_results())
        (out / "table1.md").write_text(text, encoding="utf-8")
        write_csv(out / "table1.csv", rows)
        written += ["table1.md", "table1.csv"]
        table += "\n" + text
    if args.onset is not None:
        text, rows = onset(groups, args.onset, args.metric, args.x)
        (out / "onset.md").write_text(text, encoding="utf-8")
        write_csv(out / "onset.csv", rows)
        written += ["onset.md", "onset.csv"]
    figures = plot_all(groups, group_rows, out, args.x, args.metric)
    print(table, end="")
    print(f"wrote {', '.join(written)} and {len(figures)} figure(s) in {out}")
    return 0
