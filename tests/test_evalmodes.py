"""Symmetric evaluation: every evaluation plays each mode a learner declares (fle.evalmodes),
the extra modes never touch the training RNG streams, every algorithm logs the same
exploration columns, and `fle eval` and `fle report` know the modes."""
import csv
import json

import numpy as np
import pytest
import torch

from conftest import TINY
from fle import training
from fle.algos import ALGOS, latent_algos
from fle.algos.exploration import EXPLORE_COLUMNS
from fle.cli import main
from fle.evalmodes import EVAL_MODES, eval_prefix
from fle.runs import MetricsWriter

SMALL = {"env": "two_cars", "agents": 2, "actor_hidden": [8], "critic_hidden": [8], "commander_hidden": [8],
         "local_latent_hidden": [4], "latent_dim": 3, "local_latent_dim": 3, "eval_episodes": 4, "mode_samples": 8}


def make_learner(algo, **over):
    cfg = training.make_config({**SMALL, "algo": algo, **over})  # with the algorithm's own defaults
    env = training.make_env(cfg, 1, 0)
    learner = training.make_learner(cfg, env, torch.device("cpu"))
    return cfg, env, learner


def rows(out):
    with open(out / "metrics.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def train(out, algo, steps, *extra):
    assert main(["train", "--env", "two_cars", "--agents", "2", "--algo", algo, "--steps", str(steps),
                 "--out", str(out), *TINY, "--set", "eval_episodes=2", "--set", "mode_samples=8", *extra]) == 0
    return out


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """Every algorithm trained for 120 steps, below one log period (log_every 1000): one row."""
    root = tmp_path_factory.mktemp("short")
    return {a: train(root / a, a, 120, "--set", "log_every=1000") for a in ALGOS}


# -- the modes of each learner ----------------------------------------------------------------
@pytest.mark.parametrize("algo", list(ALGOS))
def test_every_learner_declares_its_primary_mode_among_its_modes(algo):
    _, _, learner = make_learner(algo)
    assert learner.primary_eval_mode in learner.eval_modes
    latent = algo in latent_algos()
    assert all((m.latent is not None) == latent for m in learner.eval_modes)
    assert any(m.noise for m in learner.eval_modes) != latent  # the baselines evaluate with their noise too


def test_fle_primary_mode_is_its_eval_latent():
    _, _, learner = make_learner("fle", eval_latent="mean")
    assert learner.primary_eval_mode == EVAL_MODES["mean"]
    assert eval_prefix(EVAL_MODES["sample"], learner.primary_eval_mode) == "eval_sample"


@pytest.mark.parametrize("algo", ["fle", "fle_indep"])
def test_prior_mode_draws_z_g_from_n01_and_ignores_the_commander(monkeypatch, algo):
    _, _, learner = make_learner(algo)
    commander = learner.actor.commander

    def far_away(s):  # a commander whose mu is huge: the prior mode must not see it
        mu, log_var = type(commander).forward(commander, s)
        return mu + 1e6, log_var

    monkeypatch.setattr(commander, "forward", far_away)
    seen = []
    decoder = learner.actor.decoder
    real = type(decoder).forward
    monkeypatch.setattr(decoder, "forward", lambda obs, z_g, preact=False: (seen.append(z_g), real(decoder, obs, z_g, preact))[1])
    obs = np.random.default_rng(0).normal(size=(4000, 2, learner.obs_dim)).astype(np.float32)
    torch.manual_seed(0)
    learner.eval_actor(EVAL_MODES["prior"], len(obs), np.random.default_rng(0))(obs)
    z = seen[-1]
    assert z.abs().max() < 10  # not near mu
    assert z.mean().item() == pytest.approx(0.0, abs=0.05) and z.std().item() == pytest.approx(1.0, abs=0.05)
    shared = (z[:, 0] == z[:, 1]).all().item()
    assert shared == getattr(ALGOS[algo].cls, "shared_latent", False)  # one draw for the team, or one per agent without a shared latent
    learner.eval_actor(EVAL_MODES["sample"], len(obs), np.random.default_rng(0))(obs)
    assert seen[-1].mean().item() > 1e5  # the sampled mode does follow the commander


def test_mean_mode_is_deterministic_and_sample_mode_is_not():
    _, _, learner = make_learner("fle")
    obs = np.random.default_rng(0).normal(size=(8, 2, learner.obs_dim)).astype(np.float32)

    def acts(mode, seed):
        torch.manual_seed(seed)
        return learner.eval_actor(EVAL_MODES[mode], len(obs), np.random.default_rng(seed))(obs)

    assert (acts("mean", 0) == acts("mean", 1)).all()
    assert not (acts("sample", 0) == acts("sample", 1)).all()
    assert not (acts("prior", 0) == acts("prior", 1)).all()


def test_noisy_evaluation_differs_and_leaves_the_training_streams_alone():
    cfg, _, learner = make_learner("maddpg")
    rng = np.random.default_rng(5)
    learner.start_exploring(2, rng)
    learner.noise.sample()
    before_np, before_noise = rng.bit_generator.state, learner.noise.state_dict()["x"].clone()
    before_torch = torch.get_rng_state()
    plain = training.evaluate(learner, cfg, 4, seed=11)
    noisy = training.evaluate(learner, cfg, 4, seed=11, mode=EVAL_MODES["noisy"])
    again = training.evaluate(learner, cfg, 4, seed=11, mode=EVAL_MODES["noisy"])
    assert (plain["mode"], noisy["mode"]) == ("plain", "noisy") and "latent" not in noisy
    assert noisy["returns"] != plain["returns"]
    assert noisy["returns"] == again["returns"]  # its own generator, seeded from the evaluation seed
    assert rng.bit_generator.state == before_np
    assert torch.equal(learner.noise.state_dict()["x"], before_noise)  # the collecting process is untouched
    assert torch.equal(torch.get_rng_state(), before_torch)


# -- the loop ---------------------------------------------------------------------------------
@pytest.mark.parametrize("algo", ["maddpg", "fle"])
def test_training_is_bitwise_the_same_whatever_the_evaluation_logs(tmp_path, algo):
    every = ["--set", "eval_every=100", "--set", "log_every=50"]
    a = rows(train(tmp_path / "all", algo, 300, *every))
    b = rows(train(tmp_path / "primary", algo, 300, *every, "--set", "eval_modes=primary"))
    compared = ["env_steps", "episodes", "updates", "train/episode_return", "loss/critic", "loss/actor", "q/pred",
                "q/target", *EXPLORE_COLUMNS, "eval/return_mean", "eval/return_se"]
    assert [[r[k] for k in compared] for r in a] == [[r[k] for k in compared] for r in b]
    extra = "eval_mean" if algo == "fle" else "eval_noisy"
    assert f"{extra}/return_mean" in a[0] and f"{extra}/return_mean" not in b[0]
    evaluated = [r for r in a if r["eval/return_mean"]]
    assert len(evaluated) == 3 and all(r[f"{extra}/return_mean"] and r[f"{extra}/passed"] for r in evaluated)


@pytest.mark.parametrize("algo", list(ALGOS))
def test_every_algorithm_logs_the_exploration_and_each_modes_columns(short_runs, algo):
    r = rows(short_runs[algo])
    assert len(r) == 1  # the run is shorter than one log period
    for column in EXPLORE_COLUMNS:
        assert column in r[0]
    assert r[0]["explore/action_std"] != ""  # measured in the only row
    _, env, learner = make_learner(algo)
    for mode in learner.eval_modes:
        prefix = eval_prefix(mode, learner.primary_eval_mode)
        for name in ("return_mean", "return_se", "passed", "mode_collided"):
            assert r[0][f"{prefix}/{name}"] != ""
    assert set(training.metric_columns(learner, env)) == set(r[0])


def test_every_algorithm_has_the_same_exploration_columns():
    columns = [training.metric_columns(make_learner(a)[2], make_learner(a)[1]) for a in ALGOS]
    assert all([c for c in cols if c.startswith("explore/")] == list(EXPLORE_COLUMNS) for cols in columns)


def test_a_resumed_run_with_an_older_header_keeps_its_rows(tmp_path):
    path = tmp_path / "metrics.csv"
    path.write_text("env_steps,eval/return_mean,old\r\n10,1.5,x\r\n")
    w = MetricsWriter(path, ["env_steps", "eval/return_mean", "eval_noisy/return_mean"])
    w.write({"env_steps": 20, "eval/return_mean": 2.5, "eval_noisy/return_mean": 2.0})
    w.close()
    assert rows(tmp_path) == [{"env_steps": "10", "eval/return_mean": "1.5", "eval_noisy/return_mean": "", "old": "x"},
                              {"env_steps": "20", "eval/return_mean": "2.5", "eval_noisy/return_mean": "2.0", "old": ""}]


# -- fle eval ---------------------------------------------------------------------------------
def test_eval_takes_the_prior_for_fle_and_the_noise_for_the_baselines(short_runs):
    fle, maddpg = short_runs["fle"], short_runs["maddpg"]
    assert main(["eval", str(fle), "--episodes", "2", "--latent", "prior"]) == 0
    data = json.loads((fle / "eval.json").read_text())
    assert (data["mode"], data["latent"]) == ("prior", "prior")
    assert main(["eval", str(maddpg), "--episodes", "2"]) == 0
    plain = json.loads((maddpg / "eval.json").read_text())
    assert main(["eval", str(maddpg), "--episodes", "2", "--noise"]) == 0
    noisy = json.loads((maddpg / "eval.json").read_text())
    assert (plain["mode"], noisy["mode"]) == ("plain", "noisy") and plain["returns"] != noisy["returns"]


@pytest.mark.parametrize("algo,args,says", [
    ("fle", ["--noise"], "--noise: this run's algorithm, fle, has no action noise"),
    ("fle", ["--noise", "--latent", "mean"], "--noise: this run's algorithm, fle"),
    ("maddpg", ["--latent", "prior"], "--latent: this run's algorithm, maddpg, has no latent z_g"),
    ("maddpg", ["--latent", "mean", "--noise"], "--latent: this run's algorithm, maddpg"),
])
def test_eval_refuses_a_mode_the_run_has_not_in_one_line(short_runs, capsys, algo, args, says):
    capsys.readouterr()
    assert main(["eval", str(short_runs[algo]), "--episodes", "1", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: " + says) and err.count("\n") == 1


# -- fle report -------------------------------------------------------------------------------
def test_report_shows_the_second_mode_and_a_dash_for_runs_without_it(short_runs, tmp_path):
    old = tmp_path / "old"  # a run from before the extra modes: its metrics.csv without their columns
    old.mkdir()
    for name in ("config.yaml", "run.json"):
        (old / name).write_text((short_runs["ps_ddpg"] / name).read_text())
    kept = [{k: v for k, v in r.items() if k.startswith(("env_steps", "eval/", "explore/"))}
            for r in rows(short_runs["ps_ddpg"])]
    with open(old / "metrics.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(kept[0]))
        w.writeheader()
        w.writerows(kept)
    out = tmp_path / "report"
    assert main(["report", str(short_runs["fle"]), str(short_runs["maddpg"]), str(old), "--out", str(out)]) == 0
    with open(out / "summary.csv", newline="") as fh:
        summary = {r["algo"]: r for r in csv.DictReader(fh)}
    fle_mean = float(rows(short_runs["fle"])[-1]["eval_mean/return_mean"])
    assert float(summary["fle"]["second_mode mean"]) == fle_mean and summary["fle"]["second_mode name"] == "mean"
    assert summary["fle"]["prior_mode mean"] != ""
    noisy = float(rows(short_runs["maddpg"])[-1]["eval_noisy/return_mean"])
    assert float(summary["maddpg"]["second_mode mean"]) == noisy and summary["maddpg"]["prior_mode mean"] == ""
    assert summary["ps_ddpg"]["second_mode mean"] == "" and summary["ps_ddpg"]["mean"] != ""
    table = (out / "summary.md").read_text()
    assert "| z_g = mu / with training noise | z_g ~ N(0, I) |" in table
    ps_row = next(line for line in table.splitlines() if line.startswith("| 2 | ps_ddpg |"))
    assert ps_row.endswith("| – | – |")
