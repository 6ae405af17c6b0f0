"""``fle sweep`` on local Ray (complete folders, skipping, resuming, bad input) and ``fle report``
(its numbers checked by hand on made-up run folders, and its files on a real sweep)."""

import csv
import json
import math
import shutil
import sys

import pytest
import yaml

from fle.cli import main
from fle.runs import RunFolder

STEPS = 200
# A sweep of tiny runs (as conftest.TINY): a few seconds each.
TINY = {
    "env": "turnplate", "steps": STEPS, "actor_hidden": [16], "critic_hidden": [16], "commander_hidden": [16],
    "local_latent_hidden": [8], "latent_dim": 3, "local_latent_dim": 3, "batch_size": 16, "buffer_size": 1000,
    "learning_starts": 32, "n_envs": 2, "update_every": 2, "updates_per_round": 1, "eval_every": 0,
    "eval_episodes": 2, "mode_samples": 10, "log_every": 50, "checkpoint_every": 100, "env.max_steps": 20,
    "sweep": {"agents": [2]},
}
ALGOS = ["fle", "maddpg"]
SEEDS = [0, 1]
POINT = "agents=2"


def write_yaml(path, data):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def sweep(config, out, *extra):
    return main(["sweep", str(config), "--seeds", str(len(SEEDS)), "--algos", ",".join(ALGOS),
                 "--out", str(out), "--workers", "2", *extra])


def summary(out) -> dict:
    """The sweep's own record of what it did: (algo, seed) -> its row."""
    rows = json.loads((out / "sweep.json").read_text())["runs"]
    return {(r["algo"], r["seed"]): r for r in rows}


def metrics(run_dir) -> list[dict]:
    with open(run_dir / "metrics.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    pytest.importorskip("ray", reason="fle sweep runs on Ray, an optional extra: pip install 'fle[sweep]'")
    root = tmp_path_factory.mktemp("sweep")
    config = write_yaml(root / "tiny.yaml", TINY)
    out = root / "sweep"
    assert sweep(config, out) == 0
    return config, out


# -- fle sweep ----------------------------------------------------------------------------------
def test_sweep_trains_every_algo_and_seed_to_a_complete_folder(swept):
    _, out = swept
    for algo in ALGOS:
        for seed in SEEDS:
            run = RunFolder(out / POINT / algo / f"s{seed}")
            assert run.status()["status"] == "complete"
            saved = run.read_config()
            assert (saved["algo"], saved["seed"], saved["agents"]) == (algo, seed, 2)
            assert int(metrics(run.path)[-1]["env_steps"]) == STEPS
            assert run.latest.exists()
    assert {(k, r["action"], r["status"]) for k, r in summary(out).items()} == {
        ((a, s), "start", "complete") for a in ALGOS for s in SEEDS}


def test_rerunning_the_sweep_skips_complete_runs(swept):
    config, out = swept
    files = [out / POINT / a / f"s{s}" / "metrics.csv" for a in ALGOS for s in SEEDS]
    before = [f.stat().st_mtime_ns for f in files]
    assert sweep(config, out) == 0
    assert [f.stat().st_mtime_ns for f in files] == before
    assert {r["action"] for r in summary(out).values()} == {"skip"}


def test_a_stopped_run_is_resumed_to_completion(swept):
    config, out = swept
    run = RunFolder(out / POINT / "maddpg" / "s1")
    # Make the folder a run stopped half-way, as Ctrl-C or SIGTERM would leave it: a checkpoint
    # at STEPS / 2, config.yaml still asking for STEPS, run.json 'stopped'.
    assert main(["train", "--config", str(out / POINT / "point.yaml"), "--algo", "maddpg", "--seed", "1",
                 "--steps", str(STEPS // 2), "--out", str(run.path), "--overwrite", "--no-progress"]) == 0
    saved = run.read_config()
    run.config.write_text(yaml.safe_dump({**saved, "steps": STEPS}, sort_keys=False))
    run.set_status(status="stopped")

    assert sweep(config, out) == 0
    rows = summary(out)
    assert rows["maddpg", 1]["action"] == "resume" and rows["maddpg", 1]["status"] == "complete"
    assert {r["action"] for k, r in rows.items() if k != ("maddpg", 1)} == {"skip"}
    steps = [int(r["env_steps"]) for r in metrics(run.path)]
    assert steps[-1] == STEPS and steps == sorted(set(steps))  # continued, no row logged twice


BAD = [
    ({"sweep": {"agents": 2}}, [], "sweep.agents"),
    ({"sweep": {"agentz": [2]}}, [], "agentz"),
    ({"sweep": {"agents": [2, 1]}}, [], "agents=1/fle/s0"),
    ({"sweep": [{"agents": [2]}, "x"]}, [], "sweep[1]"),
    ({"algo": "fle"}, [], "algo"),
    ({}, ["--algos", "fle,nope"], "--algos"),
    ({}, ["--seeds", "0"], "--seeds"),
    ({}, ["--set", "agents=3"], "--set agents"),
    ({}, ["--workers", "two"], "--workers"),
    ({}, ["--only", "agents=20"], "--only agents=20"),
]


@pytest.mark.parametrize("change,flags,names", BAD, ids=[b[2].split("/")[0] for b in BAD])
def test_a_bad_sweep_is_one_line_exit_2_before_anything_starts(tmp_path, capsys, change, flags, names):
    config = write_yaml(tmp_path / "bad.yaml", {**TINY, **change})
    out = tmp_path / "sweep"
    assert main(["sweep", str(config), "--out", str(out), *flags]) == 2
    assert names in one_line_error(capsys)
    assert not out.exists()


def test_algos_picks_among_the_algorithms_each_grid_lists(tmp_path, capsys):
    """A spec whose grids list different algorithms (Table 1: the four algorithms, then FLE's own
    arms with `fle`'s defaults): --algos maddpg runs MADDPG where a grid lists it and nowhere
    else; a grid that lists none takes --algos whole; --algos that no grid lists is one line, exit 2."""
    from argparse import Namespace

    from fle.sweep import plan

    grids = [{"agents": [2], "algo": ["fle", "maddpg"]}, {"agents": [2], "algo": ["fle"], "mi_coef": [1.0]},
             {"agents": [3]}]
    config = write_yaml(tmp_path / "two.yaml", {**TINY, "sweep": grids})

    def runs(algos):
        args = Namespace(config=str(config), set=[], seeds=1, seed_list=None, algos=algos,
                         out=str(tmp_path / "out"), only=None)
        return sorted((r.point, r.algo) for r in plan(args)[1])

    assert runs("maddpg") == [("agents=2", "maddpg"), ("agents=3", "maddpg")]
    assert runs("fle") == [("agents=2", "fle"), ("agents=2,mi_coef=1.0", "fle"), ("agents=3", "fle")]
    assert len(runs(None)) == 3 + len(__import__("fle.algos", fromlist=["ALGOS"]).ALGOS)
    only_listed = write_yaml(tmp_path / "listed.yaml", {**TINY, "sweep": grids[:2]})
    out = tmp_path / "refused"
    assert main(["sweep", str(only_listed), "--algos", "ps_ddpg", "--out", str(out)]) == 2
    assert "--algos ps_ddpg" in one_line_error(capsys) and not out.exists()


def test_a_folder_holding_another_experiment_is_refused(swept, tmp_path, capsys):
    _, out = swept
    config = write_yaml(tmp_path / "other.yaml", {**TINY, "batch_size": 8})
    assert sweep(config, out) == 2
    assert "batch_size" in one_line_error(capsys)


def test_what_a_checkpoint_keeps_does_not_make_another_experiment(swept, tmp_path):
    # Raising replay_max_mb (so that a big replay buffer goes into the checkpoints and a resume
    # stays exact) changes no learned number: complete runs made with the old limit are kept.
    out = tmp_path / "copy"
    shutil.copytree(swept[1], out)  # the shared sweep stays as the other tests expect it
    config = write_yaml(tmp_path / "keep_replay.yaml", {**TINY, "replay_max_mb": 4096.0, "checkpoint_replay": False})
    assert sweep(config, out) == 0
    assert {r["action"] for r in summary(out).values()} == {"skip"}


def test_without_ray_the_sweep_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` fail
    config = write_yaml(tmp_path / "tiny.yaml", TINY)
    assert main(["sweep", str(config), "--out", str(tmp_path / "sweep")]) == 2
    assert "ray is not installed: pip install 'fle[sweep]'" in one_line_error(capsys)


# -- fle report ---------------------------------------------------------------------------------
def fake_run(root, algo, seed, final, modes, status="complete"):
    """A run folder as the trainer writes it, with a chosen final eval return and mode shares."""
    run = root / algo / f"s{seed}"
    run.mkdir(parents=True)
    write_yaml(run / "config.yaml", {"env": "turnplate", "agents": 2, "algo": algo, "seed": seed, "steps": 20})
    (run / "run.json").write_text(json.dumps({"status": status, "env_steps": 20}))
    header = ["env_steps", "eval/return_mean", "eval/turned", "eval/mode_anticlockwise", "eval/mode_clockwise",
              "eval/mode_not_turned"]
    rows = [[10, final - 1, 0.5, 0.5, 0.5, 0.0], [15, "", "", "", "", ""], [20, final, 1.0, *modes]]
    with open(run / "metrics.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([header, *rows])


def test_report_averages_complete_seeds_and_lists_the_others(tmp_path, capsys):
    root = tmp_path / "runs"
    fake_run(root, "fle", 0, 1.0, (1.0, 0.0, 0.0))
    fake_run(root, "fle", 1, 2.0, (0.0, 1.0, 0.0))
    fake_run(root, "fle", 2, 6.0, (0.25, 0.25, 0.5))
    fake_run(root, "fle", 3, 100.0, (1.0, 0.0, 0.0), status="stopped")
    fake_run(root, "maddpg", 0, 3.0, (1.0, 0.0, 0.0))
    assert main(["report", str(root), "--out", str(tmp_path / "report")]) == 0
    with open(tmp_path / "report" / "summary.csv", newline="") as fh:
        rows = {r["algo"]: r for r in csv.DictReader(fh)}
    fle = rows["fle"]
    assert (fle["seeds"], fle["incomplete"]) == ("3", "1")
    assert float(fle["mean"]) == pytest.approx(3.0)
    assert float(fle["se"]) == pytest.approx(math.sqrt(7.0) / math.sqrt(3.0))  # std([1, 2, 6]) / sqrt(3)
    assert float(fle["eval/mode_anticlockwise mean"]) == pytest.approx((1.0 + 0.0 + 0.25) / 3)
    # Each run's own split: 0, 0 and 0.25 / (0.25 + 0.25); not_turned is a failure, not a mode.
    assert float(fle["split mean"]) == pytest.approx(0.5 / 3)
    assert rows["maddpg"]["seeds"] == "1" and rows["maddpg"]["se"] == ""
    table = (tmp_path / "report" / "summary.md").read_text()
    assert "| 2 | fle | 3 (+1 incomplete) | 3.00 ± 1.53 |" in table
    assert "fle/s3`: stopped" in table
    assert (tmp_path / "report" / "curves_turnplate_n2.png").stat().st_size > 0


def test_report_on_a_sweep_writes_table_csv_and_curves(swept, tmp_path):
    _, out = swept
    report = tmp_path / "report"
    assert main(["report", str(out), "--out", str(report)]) == 0
    with open(report / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted((r["algo"], r["seeds"], r["incomplete"]) for r in rows) == [
        (a, str(len(SEEDS)), "0") for a in ALGOS]
    table = (report / "summary.md").read_text()
    for algo in ALGOS:
        assert f"| 2 | {algo} | {len(SEEDS)} |" in table
    assert (report / "curves_turnplate_n2.png").stat().st_size > 0
    with open(report / "runs.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == len(ALGOS) * len(SEEDS)


def test_report_names_the_runs_resumed_without_their_replay_buffer(tmp_path):
    # Such a run is valid but, from its resume on, not the uninterrupted one: the report keeps it
    # in the means and says which run and from which step, so nobody reads it as exact.
    root = tmp_path / "runs"
    fake_run(root, "fle", 0, 1.0, (1.0, 0.0, 0.0))
    fake_run(root, "fle", 1, 2.0, (0.0, 1.0, 0.0))
    status = root / "fle" / "s1" / "run.json"
    status.write_text(json.dumps({**json.loads(status.read_text()), "resumes": [
        {"env_steps": 10, "replay": "restored"}, {"env_steps": 15, "replay": "restarted empty"}]}))
    assert main(["report", str(root), "--out", str(tmp_path / "report")]) == 0
    table = (tmp_path / "report" / "summary.md").read_text()
    named = [line for line in table.splitlines() if line.startswith("- `") and "env steps" in line]
    assert named == [f"- `{root / 'fle' / 's1'}`: at 15 env steps"]
    with open(tmp_path / "report" / "runs.csv", newline="") as fh:
        assert {r["seed"]: r["replay_restarts"] for r in csv.DictReader(fh)} == {"0": "", "1": "15"}
    with open(tmp_path / "report" / "summary.csv", newline="") as fh:
        assert next(csv.DictReader(fh))["seeds"] == "2"  # averaged with the others, not dropped


@pytest.mark.parametrize("args,names", [
    (["{missing}"], "is not a folder"),
    (["{empty}"], "no run folders"),
    (["{runs}", "--metric", "eval/nope"], "--metric"),
    (["{runs}", "--x", "nope"], "--x"),
    (["{runs}", "--final", "eval"], "eval.json"),
    (["{runs}", "--out", "{runs}/fle/s0/config.yaml"], "--out"),
])
def test_report_bad_input_is_one_line_exit_2(tmp_path, capsys, args, names):
    fake_run(tmp_path / "runs", "fle", 0, 1.0, (1.0, 0.0, 0.0))
    (tmp_path / "empty").mkdir()
    paths = {"missing": tmp_path / "missing", "empty": tmp_path / "empty", "runs": tmp_path / "runs"}
    assert main(["report", *(a.format(**paths) for a in args)]) == 2
    assert names in one_line_error(capsys)
