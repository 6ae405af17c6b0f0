"""``fle report`` on hand-made sweep folders (means, standard errors and Welch's t checked by
hand, arms from point folder names, the paper's Table 1, the plots, the runs left out), and the
Figure 4 / Table 1 sweep specs in configs/sweeps/ (what they expand to)."""

import csv
import json
import math
import re
import shutil
from argparse import Namespace
from pathlib import Path

import numpy as np
import pytest
import yaml

from fle.cli import main
from fle.fields import ConfigError
from fle.analysis.tables import read_paper_results
from fle.sweep import plan
from fle.training import make_config

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "configs" / "sweeps"
ALGOS = {"fle", "fle_indep", "maddpg", "ps_ddpg"}
TABLE1_SETTINGS = {("waterworld", 2), ("waterworld", 5), ("waterworld", 10),
                   ("multiwalker", 2), ("multiwalker", 3), ("multiwalker", 4)}


def script(name: str):
    """``scripts/<name>.py`` imported as a module (the scripts folder is not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# -- the sweep specs ----------------------------------------------------------------------------
def expand(name: str, tmp_path, only: str | None = None):
    """Every run of a spec (or of its part ``--only``), with its resolved config (as the sweep
    resolves it: presets and recipes included)."""
    args = Namespace(config=str(SPECS / name), set=[], seeds=None, seed_list=None, algos=None,
                     out=str(tmp_path / name), only=only)
    _, runs, layers = plan(args)
    return [(r, make_config(layers[r.point_config], {"algo": r.algo, "seed": r.seed})) for r in runs]


def stated_runs(name: str) -> int:
    """The run count a spec's header states ("... = N runs"); 0 where it states none."""
    header = (SPECS / name).read_text().split("\nsweep:")[0]
    stated = re.search(r"= (\d+) runs", header)
    return int(stated.group(1)) if stated else 0


@pytest.mark.parametrize("name,settings,seeds,preset,with_defaults", [
    ("figure4.yaml", {("waterworld", 5), ("multiwalker", 2)}, 5, "cpu", True),
    ("table1.yaml", TABLE1_SETTINGS, 5, "cpu", True),
    ("figure4_paper.yaml", {("waterworld", 5), ("multiwalker", 2)}, 50, "paper", False),
    ("table1_paper.yaml", TABLE1_SETTINGS, 5, "paper", False),
])
def test_sweep_spec_expands_to_the_runs_its_header_states(tmp_path, name, settings, seeds, preset, with_defaults):
    """The four algorithms as the paper states them (CPU specs) or as it ran them (paper specs) in
    every setting and, in the CPU specs, FLE and FLE without a shared latent once more with
    `fle`'s extensions (the `fle` recipe)."""
    runs = expand(name, tmp_path)
    arms = len(ALGOS) + 2 * with_defaults
    assert stated_runs(name) == len(runs) == len(settings) * arms * seeds
    assert {(c.env, c.agents) for _, c in runs} == settings
    paper = "text" if preset == "cpu" else "paper"
    assert {(c.env, c.agents, c.algo, c.seed, c.recipe) for _, c in runs} == {
        (e, n, a, s, paper) for e, n in settings for a in ALGOS for s in range(seeds)} | {
        (e, n, a, s, "fle") for e, n in settings for a in ("fle", "fle_indep") for s in range(seeds) if with_defaults}
    assert {c.preset for _, c in runs} == {preset}
    assert {c.env_preset for _, c in runs} == {"paper"}  # the envs as the paper set them


def test_table1_with_the_authors_recipe_is_table1_at_recipe_paper(tmp_path):
    """configs/sweeps/table1_recipe_paper.yaml: Table 1's settings and budget with the paper's
    algorithms as the authors trained them, in folders of their own beside table1.yaml's."""
    runs = expand("table1_recipe_paper.yaml", tmp_path)
    assert stated_runs("table1_recipe_paper.yaml") == len(runs) == 120
    assert {(c.env, c.agents, c.algo, c.seed) for _, c in runs} == {
        (e, n, a, s) for e, n in TABLE1_SETTINGS for a in ("maddpg", "fle", "fle_indep", "iddpg") for s in range(5)}
    assert {(c.recipe, c.preset, c.steps, c.agent_updates, c.preact_l2) for _, c in runs} == {
        ("paper", "cpu", 30_000, "sequential", 1e-3)}
    table1 = {r.point for r, _ in expand("table1.yaml", tmp_path / "t")}
    assert not table1 & {r.point for r, _ in runs}  # never the folders of the recipe-text runs
    part = expand("table1_recipe_paper.yaml", tmp_path / "part", only="env=waterworld,agents=2,recipe=paper")
    assert len(part) == 20


def test_the_vmas_spec_is_four_arms_on_each_task_as_its_header_states(tmp_path):
    pytest.importorskip("vmas")
    runs = expand("../vmas.yaml", tmp_path)
    assert stated_runs("../vmas.yaml") == len(runs) == 100
    arms = {("maddpg", 0.0, 0.0), ("maddpg", 1.0, 0.0), ("fle", 0.0, 0.0), ("fle", 0.0, 1.0)}
    tasks = {("vmas:transport", 2), ("vmas:transport", 4), ("vmas:transport", 8), ("vmas:wheel", 4),
             ("vmas:give_way", 2)}
    assert {(c.env, c.agents, c.algo, c.ou_corr, c.mi_coef, c.seed) for _, c in runs} == {
        (e, n, *arm, s) for e, n in tasks for arm in arms for s in range(5)}
    assert {(c.recipe, c.preset, c.steps) for _, c in runs} == {("text", "cpu", 60_000)}
    transport = [c for _, c in runs if c.env == "vmas:transport"]
    assert {(c.env_settings["package_mass"], c.env_settings["max_steps"]) for c in transport} == {(15, 300)}
    assert len(expand("../vmas.yaml", tmp_path / "part", only="env=vmas:transport,agents=4")) == 20


def test_the_long_pilot_is_maddpg_on_the_two_cheapest_settings_as_its_header_states(tmp_path):
    runs = expand("pilot_long.yaml", tmp_path)
    assert stated_runs("pilot_long.yaml") == len(runs) == 6
    assert {(c.env, c.agents, c.steps) for _, c in runs} == {("waterworld", 2, 1_000_000), ("multiwalker", 2, 300_000)}
    assert {(c.algo, c.preset, c.env_preset, c.eval_every) for _, c in runs} == {("maddpg", "cpu", "paper", 25_000)}
    assert sorted(c.seed for _, c in runs) == [0, 0, 1, 1, 2, 2]


def test_the_2m_pilot_is_maddpg_to_the_ceiling_where_no_onset_is_committed_and_runs_by_setting(tmp_path):
    runs = expand("pilot_2m.yaml", tmp_path)
    assert stated_runs("pilot_2m.yaml") == len(runs) == 15
    assert {(c.env, c.agents) for _, c in runs} == TABLE1_SETTINGS - {("waterworld", 2)}
    assert {(c.algo, c.steps, c.preset, c.eval_every) for _, c in runs} == {("maddpg", 2_000_000, "cpu", 25_000)}
    for env, n in TABLE1_SETTINGS - {("waterworld", 2)}:  # each part of the header's commands
        part = expand("pilot_2m.yaml", tmp_path / "part", only=f"env={env},agents={n}")
        assert sorted(c.seed for _, c in part) == [0, 1, 2] and {(c.env, c.agents) for _, c in part} == {(env, n)}


def test_table1_at_the_pilot_budget_runs_each_setting_at_its_committed_onset(tmp_path):
    """configs/sweeps/table1_onset.yaml: the six arms of table1.yaml, 5 seeds, only in the settings
    where the committed pilot found MADDPG's onset, each at that onset (the first step with p < 0.05
    in onset.csv), and with the pilot's evaluation, so that its MADDPG runs are the pilot's."""
    runs = expand("table1_onset.yaml", tmp_path)
    assert stated_runs("table1_onset.yaml") == len(runs) == 30
    with open(ROOT / "results" / "pilot" / "long" / "waterworld_2m" / "onset.csv", newline="") as f:
        first = next(r for r in csv.DictReader(f) if r["above_first"] == "True")
    assert {(c.env, c.agents, c.steps) for _, c in runs} == {(first["env"], int(first["agents"]), int(float(first["env_steps"])))}
    assert {(c.algo, c.seed, c.recipe) for _, c in runs} == {
        (a, s, "text") for a in ALGOS for s in range(5)} | {(a, s, "fle") for a in ("fle", "fle_indep") for s in range(5)}
    pilot = {(c.preset, c.env_preset, c.eval_every, c.eval_episodes) for _, c in expand("pilot_long.yaml", tmp_path / "p")}
    assert {(c.preset, c.env_preset, c.eval_every, c.eval_episodes) for _, c in runs} == pilot == {("cpu", "paper", 25_000, 10)}
    assert all(c.mi_coef == (1.0 if c.recipe == "fle" else 0.0) for _, c in runs if c.algo.startswith("fle"))


def test_latent_study_expands_to_450_runs_and_runs_in_parts_by_setting(tmp_path):
    """configs/latent_study.yaml: 18 arms x 5 settings x 5 seeds; `--only` picks one setting's
    90 runs by its folder-name settings (agents=1 is not agents=10, and a setting must be one of
    the point's, not a prefix of it)."""
    def points(only=None):
        args = Namespace(config=str(ROOT / "configs" / "latent_study.yaml"), set=[], seeds=None, seed_list=None,
                         algos=None, out=str(tmp_path / "latent"), only=only)
        return plan(args)[1]

    every = points()
    assert len(every) == 450 and len({r.point for r in every}) == 5 * 16  # 18 arms: two points hold maddpg and fle
    part = points("env=two_cars,agents=8")
    assert len(part) == 90 and {(r.algo, r.seed) for r in part} == {(a, s) for a in ("fle", "maddpg") for s in range(5)}
    assert all(r.point.startswith("env=two_cars,agents=8") for r in part)
    assert len(points("env=turnplate,agents=10")) == 90 and len(points("env_preset=didactic")) == 90
    with pytest.raises(ConfigError, match="--only agents=1:"):
        points("agents=1")


def test_paper_budget_specs_take_the_paper_preset_and_budget(tmp_path):
    for name in ("figure4_paper.yaml", "table1_paper.yaml"):
        for _, c in expand(name, tmp_path):
            # Sec. 4.2's sizes come from the preset, not from the spec
            assert (c.actor_hidden, c.critic_hidden, c.batch_size, c.buffer_size) == (
                (512, 128), (1024, 512, 256), 1000, 900_000)
            assert (c.update_every, c.updates_per_round, c.n_envs) == (1, 1, 1)
            assert c.steps == {"waterworld": 20_000_000, "multiwalker": 3_000_000}[c.env]
            assert c.agent_updates == ("joint" if c.algo == "ps_ddpg" else "sequential")


def test_the_paper_preset_benchmark_times_the_specs_own_configs(tmp_path):
    """`fle bench train --items 8` times the 2-agent points of table1_paper.yaml as they run."""
    from fle.bench.train_bench import PAPER_BUDGET_STEPS, paper_config
    from fle.config import to_dict

    spec = {(c.env, c.algo): c for _, c in expand("table1_paper.yaml", tmp_path) if c.agents == 2 and c.seed == 0}
    assert {env for env, _ in spec} == set(PAPER_BUDGET_STEPS)
    not_in_an_update = {"eval_every", "eval_episodes", "checkpoint_every"}
    for (env, algo), c in spec.items():
        ours, theirs = to_dict(paper_config(env, algo)), to_dict(c)
        assert {k: v for k, v in ours.items() if k not in not_in_an_update} == \
            {k: v for k, v in theirs.items() if k not in not_in_an_update}, (env, algo)


def test_curve_bands_are_the_mean_and_standard_error_over_seeds_by_hand():
    """The learning curves' line and band (Figure 4's layout): mean and s.e. over seeds at each x,
    rows without the metric skipped, a run on another grid interpolated onto the union grid,
    which is cut to the range every run covers."""
    from fle.analysis.runs import Run, band

    def run(points):  # (x, y) rows, with a logging row in between that has no evaluation
        rows = []
        for x, y in points:
            rows += [{"env_steps": str(x), "eval/return_mean": str(y)}, {"env_steps": str(x + 1), "eval/return_mean": ""}]
        return Run(Path("r"), {}, "complete", points[-1][0], rows, None)

    a = run([(0, 1.0), (10, 3.0), (20, 5.0)])
    b = run([(0, 3.0), (10, 7.0), (20, 9.0)])
    c = run([(0, 2.0), (20, 4.0), (30, 0.0)])  # no row at 10: 3.0 there by interpolation
    x, mean, se = band([a, b, c], "env_steps", "eval/return_mean")
    assert x.tolist() == [0, 10, 20]  # 30 is past the range of a and b
    at10 = np.array([3.0, 7.0, 3.0])
    assert mean.tolist() == pytest.approx([2.0, at10.mean(), 6.0])
    assert se[1] == pytest.approx(at10.std(ddof=1) / math.sqrt(3))
    assert se[0] == pytest.approx(1.0 / math.sqrt(3))  # values 1, 3, 2: std 1
    x1, m1, s1 = band([a], "env_steps", "eval/return_mean")
    assert m1.tolist() == [1.0, 3.0, 5.0] and s1.tolist() == [0.0, 0.0, 0.0]  # one seed: no band


# The committed runs of the CPU specs: the paper's algorithms, then the arms with `fle`'s defaults
# as far as they have run (results/table1/README.md, results/figure4/README.md)
TABLE1_COMPLETE, FIGURE4_COMPLETE, TABLE1_ONSET_COMPLETE = 180, 60, 30
PILOT_2M_COMPLETE = 15  # all five settings, Waterworld N = 5, 10 and Multi-Walker N = 2, 3, 4 (results/pilot/2m/README.md)
# Table 1 with the first author's recipe: all six settings (results/table1/README.md)
TABLE1_RECIPE_PAPER_COMPLETE = 120
# Table 1's Multi-Walker rows with the first author's reward: all three settings (results/table1/README.md)
TABLE1_WALKER_COMPLETE = 60

EVERY_SPEC = [*(SPECS / n for n in ("figure4.yaml", "table1.yaml", "figure4_paper.yaml", "table1_paper.yaml",
                                     "pilot_long.yaml", "table1_onset.yaml", "pilot_2m.yaml",
                                     "pilot_walker.yaml", "table1_recipe_paper.yaml", "table1_walker.yaml")),
              ROOT / "configs" / "figure1.yaml", ROOT / "configs" / "latent_study.yaml"]


@pytest.mark.parametrize("spec", EVERY_SPEC, ids=lambda p: p.name)
def test_committed_specs_keep_their_runs_whatever_the_fle_recipe_becomes(spec, tmp_path, monkeypatch):
    """A later study may change what `fle`'s extensions are (the `fle` recipe, the `cpu` preset's
    own); every committed spec must resolve to the same runs whatever it becomes, but for the arms
    that ask for it, or the committed results would change meaning. The candidate below turns on
    every setting the latent study varies."""
    from fle.config import RECIPES, to_dict

    def resolved():
        args = Namespace(config=str(spec), set=[], seeds=None, seed_list=None, algos=None,
                         out=str(tmp_path / "out"), only=None)
        _, runs, layers = plan(args)
        return {(r.point, r.algo, r.seed): to_dict(make_config(layers[r.point_config], {"algo": r.algo, "seed": r.seed}))
                for r in runs}

    before = resolved()
    candidate = {"others_actions": "policy", "preact_l2": 1e-3, "out_init": 3e-3, "grad_clip": 1.0,
                 "grad_clip_scope": "per_agent", "reward_norm_mode": "buffer", "agent_updates": "sequential",
                 "mi_coef": 1.0, "latent_corr": 0.9, "share_local_latent": True}
    monkeypatch.setitem(RECIPES, "fle", candidate)
    assert make_config({"algo": "fle"}).latent_corr == 0.9  # the candidate does reach a bare `fle`
    after = resolved()
    changed = sorted(k for k in before if before[k] != after[k])
    # only the arms that ask for the recipe (recipe: fle, in their point's folder name) take it
    assert changed == sorted(k for k in before if before[k]["recipe"] == "fle"), changed[:3]
    assert all(after[k]["mi_coef"] == 1.0 for k in changed)


@pytest.mark.parametrize("spec,folder,options,complete,planned", [
    (SPECS / "table1.yaml", "table1", {}, TABLE1_COMPLETE, 180),
    (SPECS / "figure4.yaml", "figure4", {}, FIGURE4_COMPLETE, 60),
    (SPECS / "table1.yaml", "pilot", {"algos": "maddpg", "seed_list": "0,1,2"}, 18, 18),
    (SPECS / "table1_onset.yaml", "table1_onset", {}, TABLE1_ONSET_COMPLETE, 30),
    (SPECS / "pilot_2m.yaml", "pilot/2m", {}, PILOT_2M_COMPLETE, 15),
    (SPECS / "pilot_walker.yaml", "pilot/walker", {}, 3, 3),
    (SPECS / "table1_recipe_paper.yaml", "table1/recipe_paper", {}, TABLE1_RECIPE_PAPER_COMPLETE, 120),
    (SPECS / "table1_walker.yaml", "table1/walker", {}, TABLE1_WALKER_COMPLETE, 60),
    *((ROOT / "configs" / "latent_study.yaml", "latent", {"only": only}, 90, 90) for only in (
        "env=two_cars,agents=2", "env=turnplate,agents=5", "env_preset=didactic", "env=two_cars,agents=8")),
], ids=lambda v: getattr(v, "name", None))
def test_committed_runs_still_belong_to_their_spec(spec, folder, options, complete, planned):
    """`fle sweep` on the committed run folders finds the committed runs complete and made with
    the spec's settings as it resolves today (a changed default would make it refuse them); the
    runs not committed yet are the ones it would start."""
    args = Namespace(config=str(spec), set=[], seeds=None, seed_list=options.get("seed_list"),
                     algos=options.get("algos"), out=str(ROOT / "results" / folder / "runs"),
                     only=options.get("only"))
    _, runs, _ = plan(args)  # reads the folders, writes nothing
    actions = [r.action for r in runs]
    assert (actions.count("skip"), actions.count("start"), len(runs)) == (complete, planned - complete, planned)


def test_cpu_specs_give_one_budget_per_environment(tmp_path):
    steps = {(c.env, c.agents): c.steps for _, c in expand("table1.yaml", tmp_path)}
    assert set(steps.values()) == {30_000}  # the same at every N: the scaling plot compares like with like


def test_figure4_runs_are_table1_runs(tmp_path):
    """Figure 4's curves come from Table 1's runs of its two settings: same folders, same configs."""
    from fle.config import to_dict

    def runs(name):
        return {(r.point, r.algo, r.seed): to_dict(c) for r, c in expand(name, tmp_path / name)}

    figure4, table1 = runs("figure4.yaml"), runs("table1.yaml")
    assert len(figure4) == 60 and set(figure4) <= set(table1)
    assert all(figure4[k] == table1[k] for k in figure4)


# -- fle report on hand-made run folders --------------------------------------------------------
def write_run(sweep, point, algo, seed, finals, env, agents, status="complete", z_spread=None, action_std=0.3,
              modes=None):
    """A run folder as ``fle sweep`` lays it out: SWEEP/<point>/<algo>/s<seed>, evaluated at
    10 and 20 env steps (final return ``finals``) and logged once more at 25 without evaluating."""
    point_dir = sweep / point
    point_dir.mkdir(parents=True, exist_ok=True)
    (point_dir / "point.yaml").write_text(yaml.safe_dump({"env": env, "agents": agents}))
    run = point_dir / algo / f"s{seed}"
    run.mkdir(parents=True)
    config = {"env": env, "agents": agents, "env_preset": "paper", "algo": algo, "seed": seed, "steps": 25}
    if "others_actions=policy" in point:
        config["others_actions"] = "policy"
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    (run / "run.json").write_text(json.dumps({"status": status, "env_steps": 25 if status == "complete" else 10}))
    header = ["env_steps", "eval/return_mean", "explore/action_std"]
    first, last, after = [10, finals - 1, 9.0], [20, finals, action_std], [25, "", 7.0]
    if z_spread is not None:
        header.append("fle/z_spread")
        first, last, after = first + [9.0], last + [z_spread], after + [""]
    if modes is not None:
        header += ["eval/mode_left_left", "eval/mode_right_right", "eval/mode_collided"]
        first, last, after = first + [0.5, 0.5, 0.0], last + list(modes), after + ["", "", ""]
    with open(run / "metrics.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([header, first, last, after])
    return run


@pytest.fixture
def sweep(tmp_path):
    """Waterworld N = 2 and 5 (FLE, MADDPG, one PS-DDPG seed, a failed FLE seed, a complete run
    without an evaluation, a run the sweep never started) and Two Cars with a second FLE arm."""
    root = tmp_path / "sweep"
    ww2, ww5 = "env=waterworld,agents=2", "env=waterworld,agents=5"
    for seed, (f, m) in enumerate(zip([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])):
        write_run(root, ww2, "fle", seed, f, "waterworld", 2, z_spread=0.1 * (seed + 1), action_std=0.2 * (seed + 1))
        write_run(root, ww2, "maddpg", seed, m, "waterworld", 2)
    write_run(root, ww2, "fle", 3, 100.0, "waterworld", 2, status="failed", z_spread=0.0)
    write_run(root, ww2, "ps_ddpg", 0, 0.5, "waterworld", 2)
    for seed, (f, m) in enumerate(zip([1.0, 2.0, 6.0], [4.0, 5.0, 6.0])):
        write_run(root, ww5, "fle", seed, f, "waterworld", 5, z_spread=0.5)
        write_run(root, ww5, "maddpg", seed, m, "waterworld", 5)
    no_eval = write_run(root, ww5, "maddpg", 3, 0.0, "waterworld", 5)
    with open(no_eval / "metrics.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([["env_steps", "eval/return_mean", "explore/action_std"], [25, "", 0.3]])
    tc, tc_policy = "env=two_cars,agents=2", "env=two_cars,agents=2,others_actions=policy"
    for seed, modes in enumerate([(0.75, 0.25, 0.0), (0.5, 0.0, 0.5)]):
        write_run(root, tc, "fle", seed, 1.0, "two_cars", 2, z_spread=0.2, modes=modes)
        write_run(root, tc_policy, "fle", seed, 1.5 + seed, "two_cars", 2, z_spread=0.4, modes=(0.5, 0.5, 0.0))
        write_run(root, tc, "maddpg", seed, 2.0, "two_cars", 2, modes=(0.0, 1.0, 0.0))
    runs = [{"path": f"{ww2}/maddpg/s3", "point": ww2, "algo": "maddpg", "seed": 3, "status": "pending",
             "message": ""}]
    (root / "sweep.json").write_text(json.dumps({"runs": runs}))
    return root


def report(sweep, out, *extra):
    assert main(["report", str(sweep), "--out", str(out), *extra]) == 0
    with open(out / "summary.csv", newline="") as fh:
        return {(r["env"], int(r["agents"]), r["arm"]): r for r in csv.DictReader(fh)}


def test_report_means_standard_errors_and_diagnostics_by_hand(sweep, tmp_path):
    rows = report(sweep, tmp_path / "out", "--baseline", "maddpg")
    fle = rows["waterworld", 2, "fle"]
    assert (fle["seeds"], fle["incomplete"]) == ("3", "1")  # the failed seed is not averaged
    assert float(fle["mean"]) == pytest.approx(2.0)
    assert float(fle["se"]) == pytest.approx(1.0 / math.sqrt(3))  # std([1, 2, 3]) = 1
    # at the last evaluation (env step 20), not the later row without one
    assert float(fle["fle/z_spread mean"]) == pytest.approx(0.2)
    assert float(fle["explore/action_std mean"]) == pytest.approx(0.4)
    assert float(fle["explore/action_std se"]) == pytest.approx(0.2 / math.sqrt(3))
    assert rows["waterworld", 2, "maddpg"]["fle/z_spread mean"] == ""  # MADDPG has no latent
    assert rows["waterworld", 2, "ps_ddpg"]["se"] == "" and rows["waterworld", 2, "ps_ddpg"]["t"] == ""
    # a complete run without an evaluation is no seed of its arm
    assert rows["waterworld", 5, "maddpg"]["seeds"] == "3"


def test_report_welch_t_against_the_baseline_by_hand(sweep, tmp_path):
    rows = report(sweep, tmp_path / "out", "--baseline", "maddpg")
    # [1, 2, 3] against [4, 5, 6]: equal spreads, so dof = 2 (n - 1) = 4 and t = -3 / sqrt(1/3 + 1/3)
    fle = rows["waterworld", 2, "fle"]
    t = -3.0 / math.sqrt(2.0 / 3.0)
    x = abs(t) / math.sqrt(4.0 + t * t)
    p = 1.0 - (3.0 * x - x ** 3) / 2.0  # two-sided p of Student's t with 4 dof, in closed form
    assert (float(fle["t"]), float(fle["dof"]), float(fle["p"])) == pytest.approx((t, 4.0, p))
    assert p == pytest.approx(0.02131, abs=1e-5)
    # [1, 2, 6] against [4, 5, 6]: s^2 / n = 7/3 and 1/3, so unequal spreads
    fle5 = rows["waterworld", 5, "fle"]
    va, vb = 7.0 / 3.0, 1.0 / 3.0
    assert float(fle5["t"]) == pytest.approx(-2.0 / math.sqrt(va + vb))
    assert float(fle5["dof"]) == pytest.approx((va + vb) ** 2 / (va ** 2 / 2 + vb ** 2 / 2))  # 2.56, not 4
    assert float(fle5["dof"]) == pytest.approx(2.56)
    assert 0.3 < float(fle5["p"]) < 0.35
    assert rows["waterworld", 2, "maddpg"]["t"] == ""  # the baseline against itself
    table = (tmp_path / "out" / "summary.md").read_text()
    assert "| 2 | fle | 3 (+1 incomplete) | 2.00 ± 0.58 | -3.67 | 4.0 | 0.0213 |" in table


def test_holm_adjusts_a_family_step_down_by_hand():
    from fle.analysis.stats import holm

    # sorted 0.01, 0.03, 0.04: 3 * 0.01, 2 * 0.03, then max(0.06, 1 * 0.04)
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    adjusted = holm([0.01, math.nan, 0.04, 0.03])  # no test: not counted in m, and stays NaN
    assert math.isnan(adjusted[1]) and [adjusted[i] for i in (0, 2, 3)] == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, 0.6]) == [1.0, 1.0]  # capped at 1
    assert holm([]) == []


def test_mann_whitney_u_and_its_exact_p_by_hand():
    from fle.analysis.stats import mann_whitney

    # [1, 5, 6] against [2, 3, 4]: 1 beats none, 5 and 6 beat all three, so U = 6. Of the C(6, 3) = 20
    # equally likely rankings, U = 0..9 occurs 1, 1, 2, 3, 3, 3, 3, 2, 1, 1 times: P(U >= 6) = 7 / 20,
    # and the two-sided p is twice that
    assert mann_whitney([1.0, 5.0, 6.0], [2.0, 3.0, 4.0]) == pytest.approx((6.0, 0.7))
    assert mann_whitney([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]) == pytest.approx((0.0, 2 / 20))  # the extreme ranking
    assert all(math.isnan(v) for v in mann_whitney([1.0], [2.0, 3.0]))  # fewer than 2 on a side
    assert all(math.isnan(v) for v in mann_whitney([2.0, 2.0], [2.0, 2.0]))  # nothing to rank


def test_report_gives_mann_whitney_and_holm_beside_welch_by_hand(sweep, tmp_path):
    rows = report(sweep, tmp_path / "out", "--baseline", "maddpg")
    fle = rows["waterworld", 2, "fle"]
    # [1, 2, 3] below all of [4, 5, 6]: U = 0, exact p = 2 / C(6, 3)
    assert (float(fle["U"]), float(fle["p_mw"])) == pytest.approx((0.0, 0.1))
    # Welch's family: Waterworld N = 2 and 5 and Two Cars' second arm (Two Cars' fle has no spread
    # on either side, PS-DDPG one seed, the baseline none): m = 3, and 0.0213 is the smallest
    assert float(fle["p_holm"]) == pytest.approx(3 * 0.02131, abs=1e-4)
    # Two Cars, [1, 1] against [2, 2]: U = 0 with ties, so the normal approximation: mean n1 n2 / 2 = 2,
    # variance n1 n2 / 12 * (n + 1 - sum(t^3 - t) / (n (n - 1))) = 4 / 3, continuity 1/2
    tc = rows["two_cars", 2, "fle"]
    z = (2.0 - 0.5) / math.sqrt(4.0 / 3.0)
    assert tc["p"] == "" and float(tc["p_mw"]) == pytest.approx(math.erfc(z / math.sqrt(2)))
    # the rank tests' family has 4 (Two Cars' fle is one): 0.1 is the smallest (N = 5: 0.51, Two Cars
    # 0.19 and 1.0), so 4 * 0.1
    assert float(fle["p_mw_holm"]) == pytest.approx(0.4)
    assert rows["waterworld", 2, "maddpg"]["p_mw"] == "" and rows["waterworld", 2, "ps_ddpg"]["p_mw"] == ""
    table = (tmp_path / "out" / "summary.md").read_text()
    assert "| t | dof | p (Welch) | U | p (MW) | Holm p (Welch) | Holm p (MW) |" in table
    assert "| 2 | fle | 3 (+1 incomplete) | 2.00 ± 0.58 | -3.67 | 4.0 | 0.0213 | 0.0 | 0.1 | 0.0639 | 0.4 |" in table


def test_report_names_arms_from_point_folders_and_measures_the_mode_split(sweep, tmp_path):
    rows = report(sweep, tmp_path / "out", "--baseline", "fle")
    assert {arm for env, _, arm in rows if env == "two_cars"} == {"fle", "fle,others_actions=policy", "maddpg"}
    plain, policy = rows["two_cars", 2, "fle"], rows["two_cars", 2, "fle,others_actions=policy"]
    # split per run: 0.25 / (0.75 + 0.25) and 0 / 0.5 (collided is no mode), then the mean
    assert float(plain["split mean"]) == pytest.approx(0.125)
    assert float(policy["split mean"]) == pytest.approx(0.5)
    assert float(policy["mean"]) == pytest.approx(2.0) and float(policy["fle/z_spread mean"]) == pytest.approx(0.4)
    assert float(rows["two_cars", 2, "maddpg"]["split mean"]) == 0.0
    # no spread on either side ([1, 1] against [2, 2]): the test is undefined, not infinite
    assert rows["two_cars", 2, "maddpg"]["t"] == ""
    assert float(policy["t"]) == pytest.approx((2.0 - 1.0) / math.sqrt(0.5 / 2)) and float(policy["dof"]) == 1.0
    assert rows["two_cars", 2, "fle"]["mixed settings"] == ""  # the two arms are not averaged together


def test_report_averages_the_heatmap_shares_made_at_the_final_step(sweep, tmp_path):
    """``inspect/heatmap.json`` of each seed, averaged per arm; one made at an earlier checkpoint
    (env_steps 10, not the run's 25) is not the run's result and is left out."""
    ww2 = sweep / "env=waterworld,agents=2"
    for seed, (same, t1, steps) in enumerate([(0.9, 0.6, 25), (0.5, 0.1, 25), (0.0, 0.0, 10)]):
        folder = ww2 / "fle" / f"s{seed}" / "inspect"
        folder.mkdir()
        shares = {"same_target": same, "both_target_1": t1, "both_target_2": same - t1, "split": 1 - same}
        (folder / "heatmap.json").write_text(json.dumps({"env_steps": steps, "shares": shares}))
    rows = report(sweep, tmp_path / "out", "--baseline", "maddpg")
    fle = rows["waterworld", 2, "fle"]
    assert float(fle["heatmap/same_target mean"]) == pytest.approx(0.7)
    assert float(fle["heatmap/same_target se"]) == pytest.approx(0.2)  # std([0.9, 0.5]) / sqrt(2)
    assert float(fle["heatmap/both_target_1 mean"]) == pytest.approx(0.35)
    assert float(fle["heatmap/both_target_2 mean"]) == pytest.approx(0.35)
    assert rows["waterworld", 2, "maddpg"]["heatmap/same_target mean"] == ""
    table = (tmp_path / "out" / "summary.md").read_text()
    assert "| same_target | both_target_1 | both_target_2 |" in table and "0.70 ± 0.20" in table


def test_report_averages_each_pairs_split_from_inspect_modes(sweep, tmp_path):
    """``inspect/modes.json``: per run, each pair's smaller-mode share of its passes (collisions are
    no mode), averaged over the pairs, then over seeds; one made at an earlier step is left out."""
    tc = sweep / "env=two_cars,agents=2"
    pairs = [[{"left_left": 1.0, "right_right": 0.0, "collided": 0.0},   # split 0
              {"left_left": 0.25, "right_right": 0.25, "collided": 0.5}],  # split 0.5
             [{"left_left": 0.6, "right_right": 0.2, "collided": 0.2}]]   # split 0.25
    for seed, (p, steps) in enumerate(zip(pairs, [25, 25])):
        (tc / "fle" / f"s{seed}" / "inspect").mkdir()
        (tc / "fle" / f"s{seed}" / "inspect" / "modes.json").write_text(json.dumps({"env_steps": steps, "pairs": p}))
    (tc / "maddpg" / "s0" / "inspect").mkdir()
    (tc / "maddpg" / "s0" / "inspect" / "modes.json").write_text(json.dumps({"env_steps": 10, "pairs": pairs[0]}))
    rows = report(sweep, tmp_path / "out", "--baseline", "maddpg")
    assert float(rows["two_cars", 2, "fle"]["pair_split mean"]) == pytest.approx((0.25 + 0.25) / 2)
    assert float(rows["two_cars", 2, "fle"]["pair_split se"]) == pytest.approx(0.0)
    assert rows["two_cars", 2, "maddpg"]["pair_split mean"] == ""  # made at step 10, not the run's 25
    assert "| split | pair_split |" in (tmp_path / "out" / "summary.md").read_text()


def test_report_lists_failed_missing_and_unevaluated_runs(sweep, tmp_path, capsys):
    report(sweep, tmp_path / "out")
    table = (tmp_path / "out" / "summary.md").read_text()
    assert "env=waterworld,agents=2/fle/s3`: failed at 10 env steps" in table
    assert "env=waterworld,agents=2/maddpg/s3`: pending in the sweep's sweep.json, no run folder" in table
    assert "env=waterworld,agents=5/maddpg/s3`: complete, but no `eval/return_mean` logged" in table
    with open(tmp_path / "out" / "runs.csv", newline="") as fh:
        statuses = sorted(r["status"] for r in csv.DictReader(fh))
    assert statuses.count("failed") == 1 and statuses.count("pending") == 1
    assert "failed at 10 env steps" in capsys.readouterr().out


def test_report_says_how_far_a_running_run_has_got(sweep, tmp_path):
    """run.json names the step a running run started from (0, or where it resumed); the report's
    line for it names its last metrics row, which is how far it has got."""
    run = write_run(sweep, "env=waterworld,agents=5", "fle", 3, 0.0, "waterworld", 5, status="running")
    (run / "run.json").write_text(json.dumps({"status": "running", "env_steps": 0}))
    report(sweep, tmp_path / "out")
    assert "env=waterworld,agents=5/fle/s3`: running at 25 env steps" in (tmp_path / "out" / "summary.md").read_text()


def test_report_writes_the_figure4_scaling_and_diagnostic_plots(sweep, tmp_path):
    from PIL import Image

    out = tmp_path / "out"
    report(sweep, out)
    for name in ("curves.png", "curves_explore_action_std.png", "curves_fle_z_spread.png", "scaling.png",
                 "curves_waterworld_n2.png", "curves_waterworld_n5.png", "curves_two_cars_n2.png"):
        with Image.open(out / name) as im:
            assert im.size[0] > 300 and im.size[1] > 200
    # Figure 4's layout: three settings side by side in one figure, wider than one panel
    with Image.open(out / "curves.png") as many, Image.open(out / "curves_waterworld_n2.png") as one:
        assert many.size[0] > 2 * one.size[0]


def test_report_without_several_n_writes_no_scaling_plot(tmp_path):
    root = tmp_path / "sweep"
    for seed in range(2):
        write_run(root, "env=waterworld,agents=5", "fle", seed, 1.0 + seed, "waterworld", 5, z_spread=0.1)
    report(root, tmp_path / "out")
    assert not (tmp_path / "out" / "scaling.png").exists()
    assert (tmp_path / "out" / "curves.png").exists()


def test_paper_table_sets_ours_beside_table1(sweep, tmp_path):
    out = tmp_path / "out"
    report(sweep, out, "--paper-table")
    text = (out / "table1.md").read_text()
    assert "| Waterworld | 2 | ours | 0.50 (n = 1) | 5.00 ± 0.58 (n = 3) | 2.00 ± 0.58 (n = 3) | not run |" in text
    assert "|  |  | paper | 508.4 ± 88.9 | **3870.6 ± 176.2** | 3721.3 ± 187.4 | 3694.3 ± 180.1 |" in text
    # FLE against MADDPG, Waterworld N = 2; Holm over the table's two tests (N = 5's: Welch 0.33, rank 0.51)
    assert "t = -3.67, dof 4.0, p = 0.0213 (Holm 0.0426); U = 0.0, p = 0.1 (Holm 0.2)" in text
    assert "| Multi-Walker | 4 | ours | not run | not run | not run | not run |" in text
    with open(out / "table1.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    vs = {(r["env"], r["agents"], r["algo"]): r for r in rows}
    assert float(vs["waterworld", "5", "fle vs maddpg"]["dof"]) == pytest.approx(2.56)
    fle_maddpg = vs["waterworld", "2", "fle vs maddpg"]
    assert (float(fle_maddpg["U"]), float(fle_maddpg["p_mw_holm"])) == pytest.approx((0.0, 0.2))
    assert vs["waterworld", "2", "fle"]["paper ref"] == "Table 1, Waterworld, 2 agents, FLE"
    assert ("waterworld", "2", "fle vs fle_indep") not in vs  # no FLE w/o sharing runs: no test


def test_paper_table_adds_the_arms_with_fles_defaults_where_they_ran(sweep, tmp_path):
    """A point with recipe=fle (Table 1's FLE arms with `fle`'s extensions) gets its own
    row under ours: FLE and FLE w/o sharing from those arms, tested against MADDPG's and PS-DDPG's
    own arms and against FLE w/o sharing with the same defaults; a setting without it gets none."""
    ww2 = "env=waterworld,agents=2,recipe=fle"
    for seed, final in enumerate([7.0, 8.0, 9.0]):
        write_run(sweep, ww2, "fle", seed, final, "waterworld", 2, z_spread=0.3)
    for seed, final in enumerate([2.0, 4.0]):
        write_run(sweep, ww2, "fle_indep", seed, final, "waterworld", 2, z_spread=0.3)
        # beside FLE w/o sharing as the paper states it (an algorithm's only point would be no arm of its own)
        write_run(sweep, "env=waterworld,agents=2", "fle_indep", seed, final - 1, "waterworld", 2, z_spread=0.3)
    out = tmp_path / "out"
    report(sweep, out, "--paper-table")
    text = (out / "table1.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("|") and "ours, fle defaults" in line)
    cells = [c.strip() for c in row.strip("|").split("|")]
    # the paper's columns: PS-DDPG, MADDPG, FLE, FLE w/o sharing, then FLE against each of the others
    assert cells[3:7] == ["–", "–", "8.00 ± 0.58 (n = 3)", "3.00 ± 1.00 (n = 2)"]
    # against MADDPG's 4, 5, 6: t = 3 / sqrt(1/3 + 1/3), dof 4; against FLE w/o sharing's
    # defaults 2, 4: t = 5 / sqrt(1/3 + 2/2) = 4.33, dof (4/3)^2 / ((1/3)^2 / 2 + 1) = 1.68
    assert cells[8].startswith("t = 3.67, dof 4.0, p = 0.0213 (Holm ")
    assert cells[9].startswith("t = 4.33, dof 1.7, p = ")
    assert text.count("ours, fle defaults") == 2  # the heading's mention and Waterworld N = 2's row
    with open(out / "table1.csv", newline="") as fh:
        vs = {(r["env"], r["agents"], r["algo"]): r for r in csv.DictReader(fh)}
    t = vs["waterworld", "2", "fle,recipe=fle vs fle_indep,recipe=fle"]
    assert float(t["t"]) == pytest.approx(5 / math.sqrt(4 / 3)) and float(t["dof"]) == pytest.approx((4 / 3) ** 2 / (1 / 18 + 1))
    assert float(vs["waterworld", "2", "fle_indep,recipe=fle"]["ours mean"]) == 3.0


def test_paper_results_transcribe_table1():
    paper = read_paper_results()
    assert set(paper["algos"]) == ALGOS
    assert {(r["env"], r["agents"]) for r in paper["rows"]} == TABLE1_SETTINGS
    rows = {(r["env"], r["agents"]): r for r in paper["rows"]}
    assert rows["waterworld", 10]["fle"] == [2883.7, 146.9]
    assert rows["multiwalker", 3]["ps_ddpg"] == [-20.1, 10.6]
    for r in paper["rows"]:  # the bold entry is the row's best mean
        assert r["best"] == max(ALGOS, key=lambda a: r[a][0])


@pytest.mark.parametrize("args,names", [
    (["--baseline", "nope"], "--baseline: 'nope' is no arm"),
    (["--baseline", "fle,others_actions=batch"], "--baseline"),
    (["--onset", "nope"], "--onset: 'nope' is no arm"),
])
def test_report_bad_baseline_is_one_line_exit_2(sweep, tmp_path, capsys, args, names):
    assert main(["report", str(sweep), "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and names in err


def test_onset_finds_the_first_evaluation_above_the_first_by_hand(tmp_path):
    """Three seeds evaluated at 10, 20 and 30 env steps: [1, 2, 3], then [1.5, 2.5, 3.5] (higher,
    t = 0.61, not significant), then [4, 5, 6] (t = 3.67, 4 dof, p = 0.0213): the onset is 30."""
    root = tmp_path / "sweep"
    for seed in range(3):
        run = write_run(root, "env=waterworld,agents=2", "maddpg", seed, 0.0, "waterworld", 2)
        with open(run / "metrics.csv", "w", newline="") as fh:
            csv.writer(fh).writerows([["env_steps", "eval/return_mean", "explore/action_std"],
                                      [10, 1 + seed, 0.3], [15, "", 0.3], [20, 1.5 + seed, 0.3], [30, 4 + seed, 0.3]])
        # a second setting that never rises: no onset
        run = write_run(root, "env=waterworld,agents=5", "maddpg", seed, 0.0, "waterworld", 5)
        with open(run / "metrics.csv", "w", newline="") as fh:
            csv.writer(fh).writerows([["env_steps", "eval/return_mean", "explore/action_std"],
                                      [10, 3 - seed, 0.3], [20, 1 + seed, 0.3]])
    out = tmp_path / "out"
    assert main(["report", str(root), "--out", str(out), "--onset", "maddpg"]) == 0
    with open(out / "onset.csv", newline="") as fh:
        rows = {(int(r["agents"]), float(r["env_steps"])): r for r in csv.DictReader(fh)}
    assert set(rows) == {(2, 20.0), (2, 30.0), (5, 20.0)}  # every evaluation after the first
    assert float(rows[2, 20.0]["t"]) == pytest.approx(0.5 / math.sqrt(2 / 3)) and rows[2, 20.0]["above_first"] == "False"
    t = 3.0 / math.sqrt(2.0 / 3.0)
    assert (float(rows[2, 30.0]["t"]), float(rows[2, 30.0]["dof"]), float(rows[2, 30.0]["p"])) == pytest.approx(
        (t, 4.0, 0.02131), abs=1e-5)
    assert rows[2, 30.0]["above_first"] == "True" and rows[5, 20.0]["above_first"] == "False"
    # the rank test: at 20, [1.5, 2.5, 3.5] against [1, 2, 3] is U = 6, exact p = 0.7 (7 of the 20
    # rankings have U >= 6); at 30 U = 9, p = 0.1. Holm within each setting (m = 2 for N = 2, 1 for N = 5)
    assert (float(rows[2, 20.0]["U"]), float(rows[2, 20.0]["p_mw"])) == pytest.approx((6.0, 0.7))
    assert (float(rows[2, 30.0]["U"]), float(rows[2, 30.0]["p_mw"])) == pytest.approx((9.0, 0.1))
    assert (float(rows[2, 30.0]["p_mw_holm"]), float(rows[2, 20.0]["p_mw_holm"])) == pytest.approx((0.2, 0.7))
    assert float(rows[2, 30.0]["p_holm"]) == pytest.approx(2 * 0.02131, abs=1e-4)
    assert float(rows[5, 20.0]["p_holm"]) == pytest.approx(float(rows[5, 20.0]["p"]))
    text = (out / "onset.md").read_text()
    assert "onset: 30 env_steps" in text and "no onset within 20 env_steps" in text


def test_latent_seeds_ranks_early_exploration_against_the_final_return(tmp_path):
    """scripts/latent_seeds.py (docs/latent.md, "What separates the runs that learn"): the early
    window's mean action std per run, Spearman's rho against the final return (1 for a monotone
    relation, -1 reversed), and the runs that learned, per algorithm and per arm."""
    seeds = script("latent_seeds")
    root = tmp_path / "sweep"
    point = "env=turnplate,agents=5"
    for seed, (final, std) in enumerate([(1.0, 0.1), (2.0, 0.3), (3.0, 0.5), (4.0, 0.7)]):
        write_run(root, point, "fle", seed, final, "turnplate", 5, z_spread=0.2, action_std=std)
        write_run(root, point, "maddpg", seed, final, "turnplate", 5, action_std=1.0 - std)
    out = tmp_path / "out"
    assert seeds.main([str(root), "--env", "turnplate", "--agents", "5", "--learned-stat", "eval/return_mean",
                       "--learned-at", "2.5", "--early", "20", "--out", str(out)]) == 0
    with open(out / "seeds.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    fle = [r for r in rows if r["algo"] == "fle"]
    # rows at 10 (action std 9.0) and 20 (the run's own) are in the window, 25 is not
    assert [float(r["early explore/action_std"]) for r in fle] == pytest.approx([4.55, 4.65, 4.75, 4.85])
    assert [r["learned"] for r in fle] == ["False", "False", "True", "True"]
    stats = {(s["algo"], s["predictor"]): s for s in seeds.analyse(seeds.run_rows(
        [g for g in seeds.group_runs(seeds.find_runs([str(root)])[0])],
        Namespace(learned_stat="eval/return_mean", learned_at=2.5, early=20)))}
    assert stats["fle", "early explore/action_std"]["rho"] == pytest.approx(1.0)
    assert stats["maddpg", "early explore/action_std"]["rho"] == pytest.approx(-1.0)
    assert ("fle", "first-eval fle/z_spread") not in {k for k, s in stats.items() if not math.isnan(s["rho"])}
    assert "| `fle` | 4 | 2 | 2.50 ± 0.65 |" in (out / "seeds.md").read_text()


def test_explore_phases_averages_each_phase_per_run_then_over_seeds(tmp_path, capsys):
    """scripts/explore_phases.py (docs/experiments.md, "Table 1 at the pilot's budget"): each run's
    mean over the rows of a phase (bounds included), mean ± s.e. over an arm's seeds, blanks where
    an algorithm does not log the metric, and Spearman's rho over the FLE runs only."""
    phases = script("explore_phases")
    root, point = tmp_path / "sweep", "env=waterworld,agents=2"
    for seed, (final, std) in enumerate([(1.0, 0.1), (2.0, 0.3), (3.0, 0.5)]):
        write_run(root, point, "fle", seed, final, "waterworld", 2, z_spread=0.2, action_std=std)
        write_run(root, point, "maddpg", seed, final, "waterworld", 2, action_std=1.0 - std)
    assert phases.main([str(root), "--early", "20", "--late", "25"]) == 0
    out = capsys.readouterr().out
    # early: the rows at 10 (9.0) and 20 (the run's own); late: the row at 25 (7.0) alone
    early = [(9.0 + s) / 2 for s in (0.1, 0.3, 0.5)]
    se = np.std(early, ddof=1) / math.sqrt(3)
    assert f"| waterworld N = 2 | fle | 3 | 2.000 ± 0.577 | {np.mean(early):.3f} ± {se:.3f} | 7.000 ± 0.000 | " in out
    assert "| maddpg | 3 | 2.000 ± 0.577 | " in out and out.split("| maddpg |")[1].split("\n")[0].endswith("| – | – | – | – |")
    assert "FLE runs (3): Spearman's rho of early explore/action_std with the final evaluation: 1.000" in out
    # other columns by --metric; without FLE runs, no Spearman line
    shutil.rmtree(root / point / "fle")
    assert phases.main([str(root), "--early", "20", "--late", "25", "--metric", "explore/action_std"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == "| setting | arm | seeds | final | explore/action_std early | explore/action_std late |"
    early = [(9.0 + 1.0 - s) / 2 for s in (0.1, 0.3, 0.5)]
    assert f"| maddpg | 3 | 2.000 ± 0.577 | {np.mean(early):.3f} ± {np.std(early, ddof=1) / math.sqrt(3):.3f} | 7.000 ± 0.000 |" in out
    assert "Spearman" not in out
    assert phases.main([str(tmp_path / "absent")]) == 2
    assert capsys.readouterr().err.strip() == f"explore_phases.py: '{tmp_path / 'absent'}' is not a folder"


def test_collect_sweep_merges_parts_and_names_each_points_commit(tmp_path, capsys):
    """scripts/collect_sweep.py on a sweep run in two parts from two commits: each run's row comes
    from the part that ran it (not the later part that skipped it), each point gets the commit its
    settings name, no absolute path survives, and a point no --commit names is one line, exit 2."""
    collect = script("collect_sweep")
    root = tmp_path / "sweep"
    small, large = "env=turnplate,agents=5", "env=turnplate,agents=10"
    for point, agents in ((small, 5), (large, 10)):
        write_run(root, point, "fle", 0, 1.0, "turnplate", agents)
    (root / small / "fle" / "s0" / "inspect").mkdir()
    (root / small / "fle" / "s0" / "inspect" / "modes.json").write_text(
        json.dumps({"run": str(root / small / "fle" / "s0"), "pairs": [{"left_left": 1.0}]}))

    def row(point, action, status, wall_s):
        return {"path": f"{point}/fle/s0", "point": point, "algo": "fle", "seed": 0, "action": action,
                "status": status, "wall_s": wall_s, "message": ""}

    command = ["fle", "sweep", "/frozen/copy/latent_study.yaml", "--out", str(root), "--workers", "2"]
    first = {"command": command, "started": "t0", "wall_s": 10.0, "interrupted": True,
             "runs": [row(small, "start", "complete", 7.0), row(large, "start", "pending", 0.0)]}
    second = {"command": command, "started": "t1", "wall_s": 20.0, "interrupted": False,
              "runs": [row(small, "skip", "complete", 0.0), row(large, "start", "complete", 19.0)]}
    (tmp_path / "first.json").write_text(json.dumps(first))
    (tmp_path / "second.json").write_text(json.dumps(second))
    out = tmp_path / "results"
    parts = ["--index", str(tmp_path / "first.json"), str(tmp_path / "second.json")]
    assert collect.main([str(root), str(out), "--commit", "aaa", "--commit", "agents=10@bbb", *parts]) == 0
    merged = json.loads((out / "runs" / "sweep.json").read_text())
    by_path = {r["path"]: r for r in merged["runs"]}
    assert by_path[f"{small}/fle/s0"]["wall_s"] == 7.0 and by_path[f"{large}/fle/s0"]["wall_s"] == 19.0
    assert {r["point"]: r["commit"] for r in merged["runs"]} == {small: "aaa", large: "bbb"}
    assert merged["wall_s"] == 30.0 and [p["started"] for p in merged["parts"]] == ["t0", "t1"]
    assert str(tmp_path) not in (out / "runs" / "sweep.json").read_text()
    assert merged["parts"][0]["command"][2] == "latent_study.yaml"
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["commits"] == {"aaa": [small], "bbb": [large]} and "commit" not in provenance
    assert (out / "runs" / large / "fle" / "s0" / "metrics.csv").is_file()
    modes = json.loads((out / "runs" / small / "fle" / "s0" / "inspect" / "modes.json").read_text())
    assert modes["pairs"] == [{"left_left": 1.0}] and modes["run"] == f"sweep/{small}/fle/s0"
    # a later part continued from the collected copy: the copy's sweep.json is a part, its parts kept flat
    third = {"command": command, "started": "t2", "wall_s": 5.0, "interrupted": False,
             "runs": [row(small, "skip", "complete", 0.0), row(large, "skip", "complete", 0.0)]}
    (tmp_path / "third.json").write_text(json.dumps(third))
    assert collect.main([str(root), str(tmp_path / "r3"), "--commit", "aaa", "--commit", "agents=10@bbb", "--index",
                         str(out / "runs" / "sweep.json"), str(tmp_path / "third.json")]) == 0
    again = json.loads((tmp_path / "r3" / "runs" / "sweep.json").read_text())
    assert [p["started"] for p in again["parts"]] == ["t0", "t1", "t2"] and again["wall_s"] == 35.0
    assert collect.main([str(root), str(tmp_path / "r4"), "--commit", "aaa", "--cpu", "CPU A (t0-t1), CPU B (t2)"]) == 0
    assert json.loads((tmp_path / "r4" / "provenance.json").read_text())["machine"]["cpu"] == "CPU A (t0-t1), CPU B (t2)"
    assert {r["path"]: r["wall_s"] for r in again["runs"]} == {r["path"]: r["wall_s"] for r in merged["runs"]}
    # "agents=1" is not a setting of agents=10: nothing names that point's commit
    capsys.readouterr()
    assert collect.main([str(root), str(tmp_path / "r2"), "--commit", "agents=5@aaa", "--commit", "agents=1@b",
                         *parts]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"'{large}'" in err


def test_collect_sweep_relativises_a_run_path_through_a_linked_folder(tmp_path):
    """A sweep folder reached through a symbolic link: the runs recorded the linked path, the
    collector also resolves it; both forms must leave no machine path in what is committed."""
    collect = script("collect_sweep")
    (tmp_path / "disk" / "sw").mkdir(parents=True)
    (tmp_path / "home").mkdir()
    (tmp_path / "home" / "runs").symlink_to(tmp_path / "disk")
    folder = tmp_path / "home" / "runs" / "sw"
    roots = collect.sweep_roots(folder, {"command": ["fle", "sweep", "x.yaml", "--out", "runs/sw"]})
    assert collect.relative(f"out: {folder}/p/maddpg/s0", roots) == "out: sw/p/maddpg/s0"
    assert collect.relative(f"out: {tmp_path}/disk/sw/p", roots) == "out: sw/p"


def test_vmas_summary_applies_the_specs_verdict_rules(tmp_path, capsys):
    """scripts/vmas_summary.py: the four arms found by their settings, V1-V4 Holm-corrected in one
    family per task, and each verdict of configs/vmas.yaml's header: FLE's latent ahead of both
    MADDPG arms, shared noise ahead of independent noise and of FLE, no arm above its first
    evaluation; a task short of its seeds is incomplete, a folder without runs one line, exit 2."""
    summary = script("vmas_summary")
    arms = {"maddpg": ("maddpg", {}), "shared": ("maddpg", {"ou_corr": 1.0}),
            "text": ("fle", {"mi_coef": 0.0}), "fle": ("fle", {"mi_coef": 1.0})}

    def task(root, env, agents, finals, firsts, seeds=5):
        for arm, (algo, extra) in arms.items():
            for seed in range(seeds):
                run = root / f"env={env},{arm}" / algo / f"s{seed}"
                run.mkdir(parents=True)
                (run / "config.yaml").write_text(yaml.safe_dump(
                    {"env": env, "agents": agents, "algo": algo, "seed": seed, "steps": 20, **extra}))
                (run / "run.json").write_text(json.dumps({"status": "complete", "env_steps": 20}))
                rows = [["env_steps", "eval/return_mean"], [10, firsts[arm] + seed], [20, finals[arm] + seed]]
                with open(run / "metrics.csv", "w", newline="") as fh:
                    csv.writer(fh).writerows(rows)

    low = {a: 0.0 for a in arms}
    task(tmp_path / "s", "vmas:a", 2, {"maddpg": 0.0, "shared": 0.0, "text": 0.0, "fle": 10.0}, low)
    task(tmp_path / "s", "vmas:b", 4, {"maddpg": 0.0, "shared": 10.0, "text": 0.0, "fle": 0.0}, low)
    task(tmp_path / "s", "vmas:c", 2, low, {a: 5.0 for a in arms})
    task(tmp_path / "s", "vmas:d", 2, {a: 10.0 for a in arms}, low, seeds=3)
    assert summary.main([str(tmp_path / "s"), "--out", str(tmp_path / "out")]) == 0
    found = {(t["env"], t["agents"]): t for t in json.loads((tmp_path / "out" / "comparisons.json").read_text())}
    assert {k: t["verdict"] for k, t in found.items()} == {
        ("vmas:a", 2): "FLE's latent helps", ("vmas:b", 4): "shared noise suffices",
        ("vmas:c", 2): "nothing learns", ("vmas:d", 2): "incomplete"}
    a = {t["name"]: t for t in found[("vmas:a", 2)]["tests"]}
    assert [a[n]["favours"] for n in ("V1", "V2", "V3", "V4")] == [0, 1, 0, 1]
    # 5 seeds against 5, fully apart: exact two-sided U p = 2/252; V2 and V4 tie for the smallest
    # of the family's four, so Holm gives both max(4 p, 3 p) = 8/252 (V1, V3: equal seeds, p = 1)
    assert a["V2"]["p_mw"] == pytest.approx(2 / 252) and a["V2"]["p_mw_holm"] == pytest.approx(8 / 252)
    assert a["V1"]["p_mw_holm"] == pytest.approx(1.0)
    b = {t["name"]: t["favours"] for t in found[("vmas:b", 4)]["tests"]}
    assert (b["V3"], b["V4"]) == (1, -1)
    # who won is said even where the verdict's vocabulary has no word for it
    assert found[("vmas:b", 4)]["decided"] == "V3, V4: MADDPG, broadcast OU"
    assert found[("vmas:c", 2)]["decided"] == "none"
    assert (tmp_path / "out" / "comparisons_vmas_a_n2.png").is_file()
    assert not (tmp_path / "out" / "curves_vmas_a_n2.png").exists()  # `fle report`'s name, left to it
    capsys.readouterr()
    (tmp_path / "empty").mkdir()
    assert summary.main([str(tmp_path / "empty"), "--out", str(tmp_path / "o2")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_latent_defaults_applies_the_rule_fixed_before_the_study(tmp_path, capsys):
    """scripts/latent_defaults.py: an arm better (p < 0.05, higher mean) on the most settings
    and worse on none; ties to the higher mean z spread; MADDPG arms are no candidates; no arm
    better anywhere keeps the baseline; a file that is no summary is one line, exit 2."""
    rule = script("latent_defaults")
    header = ["env", "agents", "env_preset", "arm", "algo", "seeds", "mean", "fle/z_spread mean", "baseline", "p"]

    def write(rows, name):
        path = tmp_path / name
        with open(path, "w", newline="") as fh:
            csv.writer(fh).writerows([header, *rows])
        return path

    def setting(env, seeds, arms):  # arms: (arm, algo, mean, z spread, p)
        return [[env, 2, "paper", a, algo, seeds, m, z, "fle", p] for a, algo, m, z, p in
                [("fle", "fle", 1.0, 0.01, ""), *arms]]

    rows = (setting("turnplate", 5, [("fle,tie_low", "fle", 5.0, 0.10, 0.01), ("fle,tie_high", "fle", 5.0, 0.30, 0.02),
                                     ("fle,both", "fle", 6.0, 0.05, 0.001), ("maddpg,all", "maddpg", 9.0, "", 0.0001)])
            + setting("two_cars", 5, [("fle,tie_low", "fle", 1.1, 0.10, 0.5), ("fle,tie_high", "fle", 1.2, 0.30, 0.4),
                                      ("fle,both", "fle", 7.0, 0.05, 0.01), ("maddpg,all", "maddpg", 9.0, "", 0.001)])
            + setting("waterworld", 3, [("fle,tie_low", "fle", 1.0, 0.10, 0.9), ("fle,tie_high", "fle", 1.0, 0.10, 0.9),
                                        ("fle,both", "fle", 0.1, 0.05, 0.03)]))
    base, arms, settings, uneven = rule.verdicts(rule.read_summary(write(rows, "s.csv")))
    assert base == "fle" and "maddpg,all" not in arms and len(settings) == 3 and uneven == []
    # "both" is better on two settings but worse on one: out; the tie goes to the higher z spread
    assert arms["fle,both"]["better"] == ["turnplate N=2", "two_cars N=2"] and arms["fle,both"]["worse"]
    assert rule.pick(base, arms) == "fle,tie_high"
    assert rule.mean_z(arms["fle,tie_high"]) == pytest.approx((0.30 + 0.30 + 0.10) / 3)
    # nothing better anywhere: the defaults stay
    flat = [r[:9] + [0.5] if r[3] != "fle" else r for r in rows]
    assert rule.pick(*rule.verdicts(rule.read_summary(write(flat, "flat.csv")))[:2]) == "fle"
    rows[-1][5] = 2  # one arm of the waterworld setting with fewer seeds: that setting is left out
    _, arms, settings, uneven = rule.verdicts(rule.read_summary(write(rows, "uneven.csv")))
    assert uneven == ["waterworld N=2"] and "waterworld N=2" not in settings and not arms["fle,both"]["worse"]
    assert rule.pick("fle", arms) == "fle,both"  # better on two settings, now worse on none
    rows[-1][5] = 3
    assert rule.main([str(write(rows, "s.csv")), "--out", str(tmp_path / "rule.md")]) == 0
    assert "The rule picks **`fle,tie_high`**" in (tmp_path / "rule.md").read_text()
    capsys.readouterr()
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    assert rule.main([str(tmp_path / "bad.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "not an `fle report` summary.csv" in err


def test_same_runs_ignores_the_clock_and_finds_the_first_difference(tmp_path, capsys):
    # scripts/same_runs.py: the check behind "a rerun reproduces the committed runs bit for bit"
    same_runs = script("same_runs")
    header = "env_steps,episodes,updates,wall_s,steps_per_s,eval/return_mean\n"
    for side, wall, value in (("a", "10.5", "-7.25"), ("b", "99.0", "-7.25"), ("c", "10.5", "-7.2500001")):
        run = tmp_path / side / "point" / "fle" / "s0"
        run.mkdir(parents=True)
        (run / "metrics.csv").write_text(header + f"1000,1,10,{wall},95.2,\n2000,2,20,{wall},96.0,{value}\n")
    a, b, c = (str(tmp_path / x) for x in "abc")
    assert same_runs.main([a, b]) == 0  # only the clock differs
    assert "point/fle/s0: identical" in capsys.readouterr().out
    assert same_runs.main([a, c]) == 1
    assert "row 2 (env_steps 2000), eval/return_mean: -7.25 against -7.2500001" in capsys.readouterr().out
    (tmp_path / "a" / "other" / "s1").mkdir(parents=True)
    (tmp_path / "a" / "other" / "s1" / "metrics.csv").write_text(header)
    assert same_runs.main([a, b]) == 1  # a run of A without its twin
    assert "other/s1: no such run under B" in capsys.readouterr().out
    assert same_runs.main([a, b, "--points", "point"]) == 0
    assert same_runs.main([a, str(tmp_path / "none")]) == 2
    assert "B_DIR" in capsys.readouterr().err


def test_same_runs_shared_columns_compares_what_both_files_log(tmp_path, capsys):
    # a rerun at a later commit logs a new column (train/spread): by default the files differ,
    # with --shared-columns the common columns decide and the new one is named
    same_runs = script("same_runs")
    old = "env_steps,wall_s,train/captures\n1000,1.0,0.5\n2000,2.0,0.25\n"
    new = "env_steps,wall_s,train/captures,train/spread\n1000,3.0,0.5,0.4\n2000,4.0,{}\n"
    for side, text in (("a", new.format("0.25,0.41")), ("b", old), ("c", new.format("0.3,0.41"))):
        run = tmp_path / side / "point" / "maddpg" / "s0"
        run.mkdir(parents=True)
        (run / "metrics.csv").write_text(text)
    a, b, c = (str(tmp_path / x) for x in "abc")
    assert same_runs.main([a, b]) == 1
    assert "columns differ (4 against 3)" in capsys.readouterr().out
    assert same_runs.main([a, b, "--shared-columns"]) == 0
    assert "identical (left out, in one file only: train/spread)" in capsys.readouterr().out
    assert same_runs.main([c, b, "--shared-columns"]) == 1
    assert "row 2 (env_steps 2000), train/captures: 0.3 against 0.25" in capsys.readouterr().out


def test_compare_revisions_times_both_waterworlds_in_alternating_slices(monkeypatch):
    # scripts/compare_revisions.py --waterworld: each side steps its own env copy on the same actions,
    # 20 slices each in the process's CPU time; a side whose step fails or is never timed shows here
    compare = script("compare_revisions")
    import fle.envs.waterworld as ww

    calls = {"rev": 0}

    class Counting:  # a stand-in for the exported revision's module, counting its env's steps
        PAPER, WaterworldSettings = ww.PAPER, ww.WaterworldSettings

        class WaterworldVec(ww.WaterworldVec):
            def step(self, actions):
                calls["rev"] += 1
                return super().step(actions)

    rates = compare.env_rates(ww, Counting, 2, 0.2, n_envs=2)
    assert set(rates) == {"this", "rev"} and all(len(r["slices"]) == 20 for r in rates.values())
    assert calls["rev"] >= 20 + 3 and all(r["best"] > 0 for r in rates.values())
