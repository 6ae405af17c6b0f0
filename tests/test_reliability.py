"""Crash safety: SIGKILL then --resume equals an uninterrupted run; damaged checkpoints; a
numerical fault; random configs and command lines never give a traceback."""

import csv
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from conftest import TINY
from fle.cli import main
from fle.config import Config

SMALL = [*TINY, "--set", "checkpoint_every=30", "--set", "eval_every=100", "--set", "log_every=20"]


def cmd(out, env="multiwalker", algo="fle", steps=300, extra=()):
    env_set = ["--set", "env.max_cycles=45"] if env == "multiwalker" else []
    return [sys.executable, "-m", "fle", "train", "--env", env, "--agents", "2", "--algo", algo,
            "--steps", str(steps), "--out", str(out), *SMALL, *env_set, *extra]


def table(out):
    with open(Path(out) / "metrics.csv") as fh:
        return [{k: v for k, v in r.items() if k not in ("wall_s", "steps_per_s")} for r in csv.DictReader(fh)]


# Runs ``fle train`` and SIGKILLs itself right after writing the first metrics row at or past a
# chosen env step (not a checkpoint step, so that rows after the last checkpoint exist and a
# resume must redo them): the crash lands at the same place every time, so the test always tests.
KILL_AFTER_ROW = """
import os, signal, sys
import fle.training as training
from fle.cli import main
at = int(sys.argv[1])
real = training.MetricsWriter.write
def write_then_die(self, row):
    real(self, row)
    if row["env_steps"] >= at:
        os.kill(os.getpid(), signal.SIGKILL)
training.MetricsWriter.write = write_then_die
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("algo", ["maddpg", "fle"])
def test_a_shorter_run_is_the_start_of_a_longer_one(tmp_path, algo):
    """Nothing in training reads the step budget and an evaluation leaves the training RNG alone,
    so the evaluation at step b of a long run is the final evaluation of a b-step run: what the
    experiments' pilot reads off one run per seed (docs/experiments.md)."""
    short, long = tmp_path / "short", tmp_path / "long"
    subprocess.run(cmd(short, "turnplate", algo, 600), check=True, capture_output=True)
    subprocess.run(cmd(long, "turnplate", algo, 1200), check=True, capture_output=True)
    a = table(short)
    b = [r for r in table(long) if int(r["env_steps"]) <= 600]
    assert sum(1 for r in a if r["eval/return_mean"]) >= 5  # evaluations were compared
    assert a == b


@pytest.mark.parametrize("env,algo,steps,kill_at", [("multiwalker", "fle", 300, 160),
                                                    ("turnplate", "maddpg", 1500, 700)])
def test_sigkill_then_resume_equals_uninterrupted(tmp_path, env, algo, steps, kill_at):
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    subprocess.run(cmd(ref, env, algo, steps), check=True, capture_output=True)
    proc = subprocess.run([sys.executable, "-c", KILL_AFTER_ROW, str(kill_at), *cmd(killed, env, algo, steps)[3:]],
                          capture_output=True, text=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    state = torch.load(killed / "checkpoints" / "latest.pt", weights_only=True)
    assert 0 < state["counters"]["env_steps"] < kill_at  # the crash came after the checkpoint
    assert int(table(killed)[-1]["env_steps"]) == kill_at  # with a row the resume must redo
    assert json.loads((killed / "run.json").read_text())["status"] == "running"  # never passed off as complete
    resumed = subprocess.run([sys.executable, "-m", "fle", "train", "--resume", str(killed), "--no-progress"],
                             capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads((killed / "run.json").read_text())["status"] == "complete"
    a, b = table(ref), table(killed)
    assert [r["env_steps"] for r in b] == [r["env_steps"] for r in a]  # none missing, none twice
    assert any(r["loss/critic"] for r in a if int(r["env_steps"]) > kill_at)  # updates after the crash
    assert a == b  # bitwise on CPU


def test_ctrl_c_saves_and_says_how_to_resume(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(cmd(out, steps=100_000), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (out / "metrics.csv").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr  # 128 + SIGINT, after the checkpoint
    assert stdout.startswith(f"run folder: {out}\n")  # where things go, said first
    assert f"fle train --resume {out}" in stdout
    assert json.loads((out / "run.json").read_text())["status"] == "stopped"
    state = torch.load(out / "checkpoints" / "latest.pt", weights_only=True)
    assert state["counters"]["env_steps"] > 0


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "done"
    assert main(["train", "--env", "multiwalker", "--agents", "2", "--algo", "fle", "--steps", "60",
                 "--out", str(out), *SMALL, "--set", "env.max_cycles=30"]) == 0
    return out


@pytest.mark.parametrize("damage", ["truncated", "corrupted", "foreign", "empty"])
def test_damaged_checkpoint_is_one_line_exit_2(tmp_path, finished_run, capsys, damage):
    import shutil

    run = tmp_path / "copy"
    shutil.copytree(finished_run, run)
    ckpt = run / "checkpoints" / "latest.pt"
    data = ckpt.read_bytes()
    if damage == "truncated":
        ckpt.write_bytes(data[: len(data) // 2])
    elif damage == "corrupted":
        rng = np.random.default_rng(0)
        buf = bytearray(data)
        for i in rng.integers(0, len(buf), 200):
            buf[i] ^= 0xFF
        ckpt.write_bytes(bytes(buf))
    elif damage == "foreign":
        torch.save({"weights": torch.zeros(3)}, ckpt)
    else:
        ckpt.write_bytes(b"")
    capsys.readouterr()
    # a resume that extends the run (one that does not, on a complete run, touches nothing)
    for argv in (["eval", str(run), "--episodes", "1"], ["train", "--resume", str(run), "--steps", "120"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "checkpoint" in err, err


def test_checkpoint_from_another_config_is_refused(tmp_path, finished_run, capsys):
    import shutil

    other = tmp_path / "other"
    assert main(["train", "--env", "multiwalker", "--agents", "2", "--algo", "fle", "--steps", "40",
                 "--out", str(other), *SMALL, "--set", "env.max_cycles=30", "--set", "beta=0.5"]) == 0
    shutil.copy(finished_run / "checkpoints" / "latest.pt", other / "checkpoints" / "latest.pt")
    capsys.readouterr()
    assert main(["train", "--resume", str(other), "--steps", "80"]) == 2  # extends it, so reads the checkpoint
    assert "written with another config (differs in: beta)" in capsys.readouterr().err


def test_checkpoint_loads_without_code_execution(finished_run):
    # weights_only=True refuses pickled code; our own checkpoints load under it.
    torch.load(finished_run / "checkpoints" / "latest.pt", weights_only=True)


class _OpensAFile:
    """Unpickling this calls ``open(path, 'w')``: code a checkpoint must never run."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_load_checkpoint_refuses_pickled_code(tmp_path):
    from fle.runs import CHECKPOINT_FORMAT, RunError, load_checkpoint

    marker = tmp_path / "code-ran"
    evil = tmp_path / "latest.pt"
    torch.save({"format": CHECKPOINT_FORMAT, "payload": _OpensAFile(marker)}, evil)
    with pytest.raises(RunError, match="damaged or not an fle checkpoint"):
        load_checkpoint(evil)
    assert not marker.exists()


def test_load_checkpoint_names_another_format(tmp_path):
    from fle.runs import CHECKPOINT_FORMAT, RunError, load_checkpoint

    old = tmp_path / "old.pt"
    torch.save({"format": "fle-checkpoint-v1", "learner": {}}, old)
    with pytest.raises(RunError, match=f"has format fle-checkpoint-v1; this version of fle reads {CHECKPOINT_FORMAT}"):
        load_checkpoint(old)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(2)}, foreign)
    with pytest.raises(RunError, match="is not an fle checkpoint"):
        load_checkpoint(foreign)


def test_replay_buffer_saved_only_within_replay_max_mb(tmp_path, finished_run):
    assert "buffer" in torch.load(finished_run / "checkpoints" / "latest.pt", weights_only=True)
    assert "buffer" not in torch.load(finished_run / "checkpoints" / "best.pt", weights_only=True)
    out = tmp_path / "lean"
    assert main(["train", "--env", "multiwalker", "--agents", "2", "--algo", "fle", "--steps", "60",
                 "--out", str(out), *SMALL, "--set", "env.max_cycles=30", "--set", "replay_max_mb=0"]) == 0
    assert "buffer" not in torch.load(out / "checkpoints" / "latest.pt", weights_only=True)


def test_nan_observation_stops_with_step_and_keeps_checkpoint(tmp_path, monkeypatch, capsys):
    from fle.envs.pettingzoo_adapter import PettingZooVec

    real_step = PettingZooVec.step
    calls = {"n": 0}

    def poisoned(self, actions):
        res = real_step(self, actions)
        calls["n"] += 1
        if calls["n"] == 50:  # iteration 50 = env steps 98..100 with 2 envs
            res.obs[0, 0, 0] = np.nan
        return res

    monkeypatch.setattr(PettingZooVec, "step", poisoned)
    out = tmp_path / "nan"
    rc = main(["train", "--env", "multiwalker", "--agents", "2", "--algo", "fle", "--steps", "400",
               "--out", str(out), *SMALL, "--set", "env.max_cycles=45"])
    assert rc == 1
    err = capsys.readouterr().err.strip()
    assert "non-finite observation at env step 98" in err and len(err.splitlines()) == 1
    assert json.loads((out / "run.json").read_text())["status"] == "failed"
    state = torch.load(out / "checkpoints" / "latest.pt", weights_only=True)
    assert 0 < state["counters"]["env_steps"] <= 98
    assert all(torch.isfinite(v).all() for v in state["learner"]["modules"].values())


RUN_IDS = __import__("itertools").count()
FIELDS = [f.name for f in __import__("dataclasses").fields(Config)]
values = st.one_of(st.integers(-3, 300), st.floats(allow_nan=True, allow_infinity=True, width=32),
                   st.booleans(), st.text(max_size=6), st.lists(st.integers(-2, 40), max_size=3),
                   st.sampled_from(["null", "[", "{a: 1}", "1e-3", "cpu", "fle", "paper", "multiwalker"]))
keys = st.one_of(st.sampled_from(FIELDS), st.sampled_from(["env.max_cycles", "env.bogus", "x.y"]), st.text(max_size=5))


# derandomize: a CI run replays the same command lines, and a failure found once is found again
@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(sets=st.lists(st.tuples(keys, values), max_size=4), algo=st.sampled_from(["fle", "maddpg", "zz"]),
       agents=st.sampled_from(["2", "0", "x", "3"]))
# found by earlier random draws: OU noise that diverged into NaN actions, which Box2D met with an
# assertion of its own (ou_theta is now bounded), and a NaN noise scale
@example(sets=[("ou_theta", 42)], algo="maddpg", agents="2")
@example(sets=[("ou_sigma", float("inf"))], algo="maddpg", agents="2")
def test_random_command_lines_never_traceback(tmp_path, capsys, sets, algo, agents):
    out = tmp_path / f"h{next(RUN_IDS)}"  # hypothesis seeds `random`: count instead
    argv = ["train", "--env", "multiwalker", "--agents", agents, "--algo", algo, "--steps", "30", "--out", str(out),
            *TINY, "--set", "env.max_cycles=30"]
    for k, v in sets:
        if k in ("steps", "buffer_size", "eval_episodes", "n_envs", "env_settings", "agents"):
            continue  # keep every valid run tiny (too many agents: test_a_run_too_big_for_memory_is_refused)
        if k == "out":
            continue  # the run goes to the test's --out: `--set out=paper` wrote a run into the working directory
        argv += ["--set", f"{k}={v}"]
    capsys.readouterr()
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc in (0, 2), err
    if rc == 2:
        assert len(err.splitlines()) == 1 and "Traceback" not in err
        assert not out.exists() or not (out / "run.json").exists()
    else:
        assert json.loads((out / "run.json").read_text())["status"] == "complete"


def test_a_run_too_big_for_memory_is_refused_before_anything_is_allocated(tmp_path, capsys, monkeypatch):
    # 1017 walkers' centralised critics need hundreds of GiB: without the check the system
    # killed the process mid-allocation, with nothing the user could read.
    import fle.training

    monkeypatch.setattr(fle.training, "available_memory", lambda device: 2**25)
    out = tmp_path / "big"
    rc = main(["train", "--env", "waterworld", "--agents", "40", "--algo", "maddpg", "--steps", "30",
               "--out", str(out), *TINY])  # 40 agents at critic_hidden [16]: about 51 MiB
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "40 agents' critics" in err and "32 MiB available" in err
    assert not out.exists()  # refused before the run folder
    monkeypatch.setattr(fle.training, "available_memory", lambda device: 2**27)
    assert main(["train", "--env", "waterworld", "--agents", "40", "--algo", "maddpg", "--steps", "30",
                 "--out", str(tmp_path / "fits"), *TINY]) == 0


def test_killed_after_the_final_checkpoint_resumes_to_complete(tmp_path, finished_run, capsys):
    # SIGKILL between the last checkpoint and the status update leaves a full run marked
    # "running": resuming it has no step left to take and must still finish cleanly.
    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    status = json.loads((run / "run.json").read_text())
    (run / "run.json").write_text(json.dumps({**status, "status": "running"}))
    rows_before = (run / "metrics.csv").read_text()
    assert main(["train", "--resume", str(run), "--no-progress"]) == 0
    assert json.loads((run / "run.json").read_text())["status"] == "complete"
    assert (run / "metrics.csv").read_text() == rows_before  # nothing redone, nothing lost
    assert "final eval return:" in capsys.readouterr().out


@pytest.mark.parametrize("replay_max_mb,replay", [("512", "restored"), ("0", "restarted empty")])
def test_a_resume_says_and_records_whether_the_replay_buffer_came_back(tmp_path, capsys, replay_max_mb, replay):
    # A replay buffer above replay_max_mb stays out of the checkpoints, so a resume restarts it
    # empty: a valid run, but not the uninterrupted one. That must be said when the run starts,
    # said again at the resume, and kept in run.json, where a results folder can show it.
    run = tmp_path / "run"
    args = ["--env", "multiwalker", "--agents", "2", "--algo", "maddpg", "--out", str(run), *SMALL,
            "--set", "env.max_cycles=30", "--set", f"replay_max_mb={replay_max_mb}"]
    assert main(["train", "--steps", "60", *args]) == 0
    started = capsys.readouterr().out
    assert ("checkpoints leave it out" in started) == (replay == "restarted empty")
    assert main(["train", "--resume", str(run), "--steps", "120", "--no-progress"]) == 0
    resumed = capsys.readouterr().out
    assert ("with an empty replay buffer" in resumed) == (replay == "restarted empty")
    status = json.loads((run / "run.json").read_text())
    assert status["status"] == "complete" and status["resumes"] == [{"env_steps": 60, "replay": replay}]


# -- reruns from a run's own config ---------------------------------------------------------------
ROOT = Path(__file__).resolve().parents[1]
COMMITTED_CONFIGS = sorted((ROOT / "results").glob("**/config.yaml"))
# Fields that name where the rerun goes and whether it shows a bar, and the budget --steps sets
RERUN_FLAGS = ("out", "progress", "steps")


def test_every_committed_run_config_resolves_to_what_the_run_recorded(tmp_path):
    """``fle train --config RUN/config.yaml --steps 1 --out NEW`` on each committed run: the
    ``versions:`` record is read as a record, not refused as a setting, and the resolved config is
    the run's own, field by field."""
    import yaml

    from fle.cli import build_parser, config_from_args
    from fle.config import to_dict
    from fle.training import FIELD_DEFAULTS

    assert len(COMMITTED_CONFIGS) > 700  # every study's runs, not a folder that moved
    for path in COMMITTED_CONFIGS:
        args = build_parser().parse_args(["train", "--config", str(path), "--steps", "1",
                                          "--out", str(tmp_path / "rerun"), "--no-progress"])
        cfg, recorded = config_from_args(args)
        record = yaml.safe_load(path.read_text())
        assert recorded == record.pop("versions"), path
        # runs made before recipes: the recipe that filled what they did not record, as it was then;
        # a field added after a run resolves to its default, which keeps the behaviour before it
        legacy = record.pop("algo_defaults", False)
        record = {**FIELD_DEFAULTS, **record, "recipe": record.get("recipe", "fle" if legacy else "text")}
        resolved = to_dict(cfg)
        assert (cfg.steps, cfg.out, cfg.progress) == (1, str(tmp_path / "rerun"), False)
        assert ({k: v for k, v in resolved.items() if k not in RERUN_FLAGS}
                == {k: v for k, v in record.items() if k not in RERUN_FLAGS}), path


def test_a_rerun_from_a_runs_config_warns_of_each_other_release_and_reproduces_it(tmp_path, capsys):
    """The same commit, CPU and one torch thread (the cpu preset's): the rerun's metrics are the
    run's, bit for bit, timing aside; a release that differs from the record is one warning line."""
    import yaml

    from fle.versions import installed

    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["train", "--env", "turnplate", "--agents", "2", "--algo", "fle", "--steps", "300",
                 "--out", str(first), *SMALL]) == 0
    record = yaml.safe_load((first / "config.yaml").read_text())
    record["versions"]["torch"] = "2.4.0"
    edited = tmp_path / "config.yaml"
    edited.write_text(yaml.safe_dump(record, sort_keys=False))
    capsys.readouterr()
    assert main(["train", "--config", str(edited), "--out", str(again)]) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning:")]
    assert warnings == [f"warning: '{edited}' was written with torch 2.4.0, this environment has torch "
                        f"{installed('torch')}: the rerun need not reproduce the run"]
    assert sum(1 for r in table(first) if r["eval/return_mean"]) >= 3 and table(again) == table(first)
    rerun = yaml.safe_load((again / "config.yaml").read_text())
    assert {k: v for k, v in rerun.items() if k not in ("out", "versions")} == \
        {k: v for k, v in record.items() if k not in ("out", "versions")}


@pytest.mark.parametrize("block", ["[torch, numpy]", "2.13"])
def test_a_versions_block_that_is_no_record_is_one_line_exit_2(tmp_path, capsys, block):
    bad = tmp_path / "config.yaml"
    bad.write_text(f"env: turnplate\nversions: {block}\n")
    assert main(["train", "--config", str(bad), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: config file '{bad}': versions: expected a mapping")
    assert not (tmp_path / "run").exists()
