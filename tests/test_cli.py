"""The CLI end to end: smoke runs of every algorithm on every environment, determinism, eval,
and every bad-input case (one line, exit code 2, no traceback, no run folder)."""

import csv
import dataclasses
import json
import os
import subprocess
import sys

import pytest

from conftest import TINY
from fle.algos import ALGOS
from fle.algos import algo_names, latent_algos
from fle.cli import main
from fle.envs.registry import env_names, get_env_spec


def short_episodes(env: str) -> list[str]:
    spec = get_env_spec(env)
    names = {f.name for f in dataclasses.fields(spec.settings)} if spec.settings else set()
    for key, value in (("max_cycles", 40), ("max_steps", 40)):
        if key in names:
            return ["--set", f"env.{key}={value}"]
    return []


def agents_for(env: str) -> str:
    spec = get_env_spec(env)
    return str(max(2, spec.min_agents))


def train(tmp_path, env, algo, steps=100, extra=(), name="run"):
    out = tmp_path / name
    rc = main(["train", "--env", env, "--agents", agents_for(env), "--algo", algo, "--steps", str(steps),
               "--out", str(out), *TINY, *short_episodes(env), *extra])
    return rc, out


def rows(out):
    with open(out / "metrics.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.smoke
@pytest.mark.parametrize("env", env_names())
@pytest.mark.parametrize("algo", algo_names())
def test_smoke_every_algo_on_every_env(tmp_path, env, algo):
    rc, out = train(tmp_path, env, algo, steps=200)
    assert rc == 0
    assert main(["eval", str(out), "--episodes", "2"]) == 0
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    r = rows(out)
    assert int(r[-1]["env_steps"]) == 200 and r[-1]["eval/return_mean"] != ""
    assert int(r[-1]["updates"]) > 0 and r[-1]["loss/critic"] != ""
    if ALGOS[algo].cls.has_latent:
        assert r[-1]["fle/kl"] != "" and r[-1]["fle/latent_std"] != ""
    assert (out / "checkpoints" / "latest.pt").exists() and (out / "checkpoints" / "best.pt").exists()
    assert any(p.name.startswith("events.out.tfevents") for p in (out / "tb").iterdir())


@pytest.mark.smoke
def test_generic_pettingzoo_adapter_trains(tmp_path):
    from fle.envs.multiwalker import multiwalker_release

    out = tmp_path / "generic"
    module = f"pettingzoo.sisl.{multiwalker_release().name}"  # v9 or v10, whichever is installed
    rc = main(["train", "--env", f"pettingzoo:{module}", "--agents", "2", "--algo", "fle",
               "--steps", "60", "--out", str(out), *TINY, "--set", "env.n_walkers=2", "--set", "env.max_cycles=30"])
    assert rc == 0 and int(rows(out)[-1]["env_steps"]) == 60


MPE_SPREAD = ["--env", "pettingzoo:mpe2.simple_spread_v4", "--agents", "3", "--set", "env.max_cycles=25"]


@pytest.mark.smoke
@pytest.mark.parametrize("algo", ["fle", "maddpg"])
def test_third_party_task_trains_and_evaluates(tmp_path, algo):
    # A continuous task from another package, tuned by nobody here: MPE2's Simple Spread.
    pytest.importorskip("mpe2", reason="mpe2 (the test extra, Python 3.11+) is not installed")
    out = tmp_path / algo
    assert main(["train", *MPE_SPREAD, "--algo", algo, "--steps", "200", "--out", str(out), *TINY,
                 "--set", "env.continuous_actions=true"]) == 0
    assert int(rows(out)[-1]["env_steps"]) == 200
    assert main(["eval", str(out), "--episodes", "2"]) == 0


def test_discrete_actions_are_refused_in_one_line(tmp_path, capsys):
    pytest.importorskip("mpe2", reason="mpe2 (the test extra, Python 3.11+) is not installed")
    out = tmp_path / "discrete"
    assert main(["train", *MPE_SPREAD, "--algo", "fle", "--steps", "20", "--out", str(out), *TINY]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Discrete action space" in err and "continuous (Box) actions only" in err
    assert "env.continuous_actions=true" in err and not out.exists()


def strip_timing(table):
    return [{k: v for k, v in row.items() if k not in ("wall_s", "steps_per_s")} for row in table]


def test_same_seed_same_metrics(tmp_path):
    _, a = train(tmp_path, "multiwalker", "fle", steps=160, name="a")
    _, b = train(tmp_path, "multiwalker", "fle", steps=160, name="b")
    _, c = train(tmp_path, "multiwalker", "fle", steps=160, name="c", extra=["--seed", "1"])
    assert strip_timing(rows(a)) == strip_timing(rows(b))
    assert strip_timing(rows(a)) != strip_timing(rows(c))


def test_eval_prints_and_writes_json(tmp_path, capsys):
    _, out = train(tmp_path, "multiwalker", "fle")
    capsys.readouterr()
    assert main(["eval", str(out), "--episodes", "2", "--seed", "3"]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.startswith("return: ") and "± " in line and line.endswith("over 2 episodes")
    data = json.loads((out / "eval.json").read_text())
    assert data["episodes"] == 2 and len(data["returns"]) == 2 and data["latent"] == "sample"
    assert main(["eval", str(out), "--episodes", "2", "--latent", "mean"]) == 0
    assert json.loads((out / "eval.json").read_text())["latent"] == "mean"


def test_list_names_everything(capsys):
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    for name in [*env_names(), *algo_names(), "cpu", "paper", "pettingzoo:"]:
        assert name in text
    from fle.config import PRESETS, RECIPES

    lines = text.splitlines()
    presets, recipes = lines.index(next(ln for ln in lines if ln.startswith("presets"))), \
        lines.index(next(ln for ln in lines if ln.startswith("recipes")))
    # one line each: a preset with its own recipe, a recipe with what it sets
    assert [ln.split()[0] for ln in lines[presets + 1:recipes]] == list(PRESETS)
    assert [ln.split()[0] for ln in lines[recipes + 1:recipes + 1 + len(RECIPES)]] == list(RECIPES)
    assert "its own recipe: fle" in lines[presets + 1] and "mi_coef=1.0" in lines[recipes + 3]


BAD = [
    (["--env", "nope"], "unknown env 'nope'"),
    (["--algo", "dqn"], "algo: unknown 'dqn'"),
    (["--preset", "huge"], "preset: got 'huge'"),
    (["--recipe", "authors"], "recipe: got 'authors', expected one of text, paper, fle"),
    (["--set", "algo_defaults=false"], "unknown setting 'algo_defaults'"),
    (["--set", "learning_rate=1"], "unknown setting 'learning_rate'"),
    (["--set", "env.gravity=1"], "unknown setting 'env.gravity'"),
    (["--set", "batch_size=abc"], "batch_size: got 'abc', expected an integer"),
    (["--set", "actor_lr=-0.1"], "actor_lr: got -0.1, must be > 0"),
    (["--set", "gamma=1.5"], "gamma: got 1.5, must be <= 1"),
    (["--set", "latent_dim=0"], "latent_dim: got 0, must be >= 1"),
    (["--set", "batch_size=5000", "--set", "buffer_size=100"], "batch_size: 5000 is larger than buffer_size"),
    (["--agents", "1"], "cannot take 1 agents"),
    (["--agents", "two"], "agents: got 'two', expected an integer"),
    (["--steps", "0"], "steps: got 0, must be >= 1"),
    (["--set", "actor_hidden=[64, -1]"], "actor_hidden: got [64, -1], expected a list of positive integers"),
    (["--set", "eval_latent=median"], "eval_latent: got 'median'"),
    (["--set", "nokey"], "--set: got 'nokey', expected KEY=VALUE"),
    (["--set", "env.terrain_length=5"], "env.terrain_length: 5 is degenerate"),
    (["--device", "tpu"], "device: got 'tpu'"),
    (["--config", "missing.yaml"], "config file 'missing.yaml' does not exist"),
]


def test_vmas_without_its_extra_is_one_line_naming_the_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "vmas", None)  # as if not installed: importing it fails
    out = tmp_path / "run"
    assert main(["train", "--env", "vmas:transport", "--agents", "4", "--out", str(out), *TINY]) == 2
    err = capsys.readouterr().err
    assert err == "error: env 'vmas:transport' needs vmas, which is not installed: pip install -e '.[vmas]'\n"
    assert not out.exists()


@pytest.mark.parametrize("args,message", BAD, ids=[m for _, m in BAD])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    argv = ["train", "--env", "multiwalker", "--agents", "2", "--algo", "fle", "--out", str(out), *args]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and message in err, err
    assert not out.exists()


def test_malformed_yaml_and_unknown_yaml_key(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps: [1, 2\n")
    assert main(["train", "--config", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "is not valid YAML" in capsys.readouterr().err
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("steps: 10\nlr: 0.1\n")
    assert main(["train", "--config", str(unknown), "--out", str(tmp_path / "x")]) == 2
    assert "unknown setting 'lr'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_existing_run_needs_resume_or_overwrite(tmp_path, capsys):
    rc, out = train(tmp_path, "multiwalker", "maddpg", steps=40)
    assert rc == 0
    rc, _ = train(tmp_path, "multiwalker", "maddpg", steps=40)
    assert rc == 2 and "already holds a run" in capsys.readouterr().err
    rc, _ = train(tmp_path, "multiwalker", "maddpg", steps=40, extra=["--overwrite"])
    assert rc == 0


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere: permissions cannot be tested")
def test_unwritable_out_folder(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    assert main(["train", "--out", str(locked / "run")]) == 2
    assert "is not writable" in capsys.readouterr().err


def test_out_folder_under_a_file(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["train", "--out", str(blocker / "run")]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


def test_real_process_prints_no_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "fle", "train", "--env", "nope", "--out", str(tmp_path / "r")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr


def test_train_help_states_the_config_defaults(capsys):
    from fle.config import Config

    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines anywhere
    for flag in ("env", "agents", "algo", "preset", "steps", "seed", "device"):
        assert f"(default {getattr(Config, flag)}" in text, flag
    assert "--recipe RECIPE training recipe: text, paper or fle (default: the preset's own; cpu: fle, paper: paper)" in text
    assert "default multiwalker" not in text and "(default fle)" not in text


def folder_state(out):
    return {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in sorted(out.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("steps", [[], ["--steps", "40"], ["--steps", "20"]])
def test_resuming_a_complete_run_says_so_and_touches_nothing(tmp_path, capsys, steps):
    rc, out = train(tmp_path, "two_cars", "maddpg", steps=40)
    assert rc == 0
    before = folder_state(out)
    capsys.readouterr()
    assert main(["train", "--resume", str(out), "--no-progress", *steps]) == 0
    printed = capsys.readouterr()
    assert printed.out.strip() == f"'{out}' is already complete at 40 env steps; pass --steps above 40 to extend it"
    assert printed.err == "" and folder_state(out) == before


@pytest.mark.parametrize("argv", [["trian"], ["reprot", "runs"], []])
def test_a_mistyped_or_missing_command_names_every_command(capsys, argv):
    from fle.cli import PASSTHROUGH

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: fle: "), err
    for command in ["train", "eval", "render", "list", *PASSTHROUGH]:
        assert command in err, command
    if argv:
        assert f"unknown command '{argv[0]}'" in err and "did you mean" in err


@pytest.mark.parametrize("algo", [a for a in algo_names() if a not in latent_algos()])
def test_eval_latent_on_a_run_without_a_latent_is_bad_input(tmp_path, capsys, algo):
    _, out = train(tmp_path, "two_cars", algo, steps=40)
    capsys.readouterr()
    assert main(["eval", str(out), "--episodes", "1", "--latent", "mean"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"error: --latent: this run's algorithm, {algo}, has no latent z_g; --latent applies only "
                   f"to {', '.join(latent_algos()[:-1])} and {latent_algos()[-1]} runs")
    assert "fle_indep" in err
    assert not (out / "eval.json").exists()


@pytest.mark.parametrize("argv,message", [
    (["eval"], "fle eval: the following arguments are required: run_dir"),
    (["train", "--bogus"], "fle: unrecognized arguments: --bogus"),
    (["render", "run", "--out", "v.gif", "--samples", "0"], "fle render: argument --samples: got 0, must be >= 1"),
])
def test_argument_errors_start_with_error_too(capsys, argv, message):
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == f"error: {message}"
