"""Issue 28: `fle probe`, the shared OU noise (ou_corr), FLE's latent_skip and explore/corr."""

import csv
import json
import math
import shutil
import sys

import numpy as np
import pytest
import torch

import fle.probe as probe_mod
from fle.algos.exploration import ExploreStats, OUNoise
from fle.cli import main
from fle.config import build_config
from fle.fields import ConfigError
from fle.runs import RunError
from fle.envs.base import StepResult, VecEnv
from fle.training import make_config

from test_algos import ACT, N, OBS, make  # the tiny learners of the gradient-flow tests

E, NA, A = 6, 3, 2
LENGTHS = np.array([40, 55, 70, 85, 100, 115])  # copy e's episodes last LENGTHS[e] steps


class ScriptedEnv(VecEnv):
    """Every agent is rewarded 1 per step; each copy's episodes have their own length; the one
    episode statistic is the env's own tally of sum_t mean|a_t|, for the probe to pass through."""

    n_envs, n_agents, obs_dim, act_dim = E, NA, 4, A
    episode_stat_names = ("moved",)

    def __init__(self):
        self.k = np.zeros(E, int)
        self.moved = np.zeros(E)
        self.actions = []

    def obs(self):
        return np.tile(self.k[:, None, None] / 100.0, (1, NA, 4)).astype(np.float32)

    def reset(self, seed=None):
        self.k[:], self.moved[:] = 0, 0.0
        return self.obs()

    def step(self, actions):
        self.actions.append(np.array(actions, copy=True))
        self.k += 1
        self.moved += np.abs(actions).mean((1, 2))
        done = self.k == LENGTHS
        stats = {"moved": self.moved.copy()}
        self.k[done], self.moved[done] = 0, 0.0
        return StepResult(self.obs(), np.ones((E, NA), np.float32), np.zeros(E, bool), done, self.obs(), stats)


def run_probe(monkeypatch, scheme, algo="maddpg", **sets):
    env = ScriptedEnv()
    monkeypatch.setattr(probe_mod, "make_env", lambda *a, **k: env)
    cfg = make_config({"env": "turnplate", "agents": NA, "algo": algo, "actor_hidden": [8], "critic_hidden": [8],
                       "commander_hidden": [8], "local_latent_hidden": [4], "latent_dim": 3,
                       "local_latent_dim": 3, **sets})
    return probe_mod.probe(cfg, scheme, E, seed=5), np.stack(env.actions)


def first_episodes(actions):
    """Per copy, the actions of its first episode ``[T_e, N, A]``."""
    return [actions[:LENGTHS[e], e] for e in range(E)]


@pytest.mark.parametrize("rho", [0.0, 0.5, 1.0])
def test_probe_statistics_are_those_of_the_actions_the_env_received(monkeypatch, rho):
    """A zero policy: what the env receives is all exploration. Every per-episode number is
    recomputed here from the recorded actions of each copy's first episode alone."""
    result, actions = run_probe(monkeypatch, "ou", ou_corr=rho)
    for e, (row, a) in enumerate(zip(result["episodes"], first_episodes(actions))):
        assert row["steps"] == LENGTHS[e]
        assert row["return"] == NA * LENGTHS[e]
        assert row["moved"] == pytest.approx(np.abs(a).mean((1, 2)).sum())
        assert row["action_std"] == pytest.approx(a.std(0).mean())
        pairs = [np.corrcoef(a[:, i, k], a[:, j, k])[0, 1] for i in range(NA) for j in range(i + 1, NA)
                 for k in range(A)]
        assert row["corr"] == pytest.approx(np.mean(pairs), abs=1e-9)
        # a zero policy: the whole action taken is the exploration's, so its statistics are the same
        assert (row["act_std"], row["act_corr"]) == pytest.approx((row["action_std"], row["corr"]), abs=1e-9)
        means = a.astype(np.float64).mean(0)  # [N, A]: each agent's mean action over the episode
        assert row["act_gap"] == pytest.approx(np.linalg.norm(means - means.mean(0), axis=1).mean(), rel=1e-6)
        if rho == 1.0:
            assert row["act_gap"] == pytest.approx(0.0, abs=1e-9)  # one process: one course
        assert row["act_sat"] == 0  # a zero policy is never at the box, whatever the noise
    corr = result["summary"]["corr"][0]
    if rho == 1.0:
        assert corr == pytest.approx(1.0)
    assert abs(corr - rho) < 0.25  # short episodes: the sample correlation wanders


def test_probe_counts_the_policys_own_saturated_components(monkeypatch):
    # act_sat reads the policy's action, not the action taken: a policy at +1 on the first action
    # component of every agent and 0.5 on the others is saturated on 1/A of its components
    env = ScriptedEnv()
    base = np.full((E, NA, A), 0.5, np.float32)
    base[:, :, 0] = 1.0
    noise = np.random.default_rng(0)

    def explore(obs):
        return np.clip(base + 0.3 * noise.standard_normal(base.shape), -1, 1).astype(np.float32), base

    for row in probe_mod.rollout(env, explore, E, seed=0):
        assert row["act_sat"] == pytest.approx(1 / A)


def test_probe_without_exploration_adds_nothing(monkeypatch):
    result, actions = run_probe(monkeypatch, "none")
    assert not actions.any()
    assert all(r["action_std"] == 0 and math.isnan(r["corr"]) for r in result["episodes"])


def test_probe_of_a_learner_measures_what_its_exploration_adds(monkeypatch):
    """An untrained MADDPG actor acts; the probe's std is that of the OU noise alone (the
    action minus the actor's), not of the action."""
    result, actions = run_probe(monkeypatch, "algo", algo="maddpg")
    assert np.abs(actions).mean() > 0
    assert 0.2 < result["summary"]["action_std"][0] < 0.45  # OU(0.15, 0.2) tends to a std of 0.38


def test_paper_fle_explores_little_and_alone_the_latent_skip_widely_and_together(monkeypatch):
    """The wall of issue 28 at initialisation: z_g through N independent decoders moves the
    actions a little and independently; with latent_skip every agent's action moves with z_g."""
    paper, _ = run_probe(monkeypatch, "algo", algo="fle")
    skip, _ = run_probe(monkeypatch, "algo", algo="fle", latent_skip=0.5, out_init=0.003)
    assert abs(paper["summary"]["corr"][0]) < 0.3 and paper["summary"]["action_std"][0] < 0.15
    assert skip["summary"]["corr"][0] > 0.95 and skip["summary"]["action_std"][0] > 0.3


def test_fle_probe_on_built_in_and_pettingzoo_envs(capsys, tmp_path):
    out = tmp_path / "p.json"
    assert main(["probe", "two_cars", "--agents", "2", "--explore", "ou", "--rho", "1", "--episodes", "3",
                 "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "passed" in text and "corr" in text and text.count("\n") == 1 + 1 + 3 + 1  # title, header, 3 rows, summary
    data = json.loads(out.read_text())
    assert len(data["episodes"]) == 3 and data["summary"]["corr"][0] == pytest.approx(1.0)
    for env, n in (("waterworld", 2), ("turnplate", 3), ("multiwalker", 2)):
        extra = ["--set", "env.max_cycles=30"] if env == "multiwalker" else []
        assert main(["probe", env, "--agents", str(n), "--explore", "algo", "--algo", "fle", "--episodes", "2",
                     "--summary-only", *extra]) == 0
        assert "action_std" in capsys.readouterr().out
    pytest.importorskip("mpe2")
    assert main(["probe", "pettingzoo:mpe2.simple_spread_v4", "--agents", "3", "--episodes", "2", "--summary-only",
                 "--set", "env.continuous_actions=true", "--set", "env.max_cycles=20"]) == 0
    assert "return" in capsys.readouterr().out


@pytest.mark.parametrize("argv,message", [
    (["probe", "waterworld", "--explore", "bogus"], "--explore"),
    (["probe", "waterworld", "--rho", "2"], "ou_corr"),
    (["probe", "waterworld", "--explore", "algo", "--rho", "1"], "--rho"),
    (["probe", "waterworld", "--algo", "fle"], "--algo"),
    (["probe", "watrworld"], "unknown env"),
    (["probe", "waterworld", "--episodes", "0"], "--episodes"),
    (["probe", "waterworld", "--episodes", "1", "--json", "/nonexistent/dir/p.json"], "--json"),
])
def test_probe_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


# -- shared OU noise ----------------------------------------------------------------------------
def test_shared_ou_has_the_stated_correlation_and_each_agents_marginal():
    theta, sigma = 0.15, 0.2
    noise = OUNoise((4000, 4, 2), theta, sigma, np.random.default_rng(0), corr=0.6)
    for _ in range(60):  # past the start: std within 1e-3 of the stationary one
        x = noise.sample()
    stationary = sigma / math.sqrt(1 - (1 - theta) ** 2)
    assert x.std() == pytest.approx(stationary, rel=0.03)
    r = np.mean([np.corrcoef(x[:, i, k], x[:, j, k])[0, 1] for i in range(4) for j in range(i + 1, 4)
                 for k in range(2)])
    assert r == pytest.approx(0.6, abs=0.03)


def test_independent_ou_draws_exactly_as_before_and_broadcast_is_one_process():
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    noise, x = OUNoise((2, 3, 2), 0.15, 0.2, rng_a), np.zeros((2, 3, 2), np.float32)
    for _ in range(5):
        x += -0.15 * x + 0.2 * rng_b.standard_normal(x.shape, np.float32)
        assert np.array_equal(noise.sample(), x)
    team = OUNoise((2, 3, 2), 0.15, 0.2, np.random.default_rng(3), corr=1.0)
    for _ in range(5):
        s = team.sample()
        assert np.array_equal(s, np.broadcast_to(s[:, :1], s.shape)) and s.any()
    restarted = OUNoise((2, 3, 2), 0.15, 0.2, np.random.default_rng(9), corr=1.0)
    restarted.sample()
    restarted.reset(np.array([True, False]))
    assert not restarted.shared[0].any() and restarted.shared[1].any()
    assert not restarted.x[0].any() and restarted.x[1].any()


def test_shared_ou_state_round_trips():
    a = OUNoise((2, 3, 2), 0.15, 0.2, np.random.default_rng(1), corr=0.5)
    a.sample()
    b = OUNoise((2, 3, 2), 0.15, 0.2, np.random.default_rng(1), corr=0.5)
    b.load_state_dict(a.state_dict())
    assert np.array_equal(a.x, b.x) and np.array_equal(a.shared, b.shared)


def test_ou_corr_is_a_setting_off_in_the_paper_preset_and_reaches_the_learners_noise():
    assert build_config({}).ou_corr == 0.0 and build_config({"preset": "paper"}).ou_corr == 0.0
    for algo in ("maddpg", "ps_ddpg"):
        learner = make(algo, ou_corr=0.5)
        learner.start_exploring(2, np.random.default_rng(0))
        assert learner.noise.corr == 0.5 and learner.noise.shared is not None


# -- latent_skip --------------------------------------------------------------------------------
def test_latent_skip_starts_every_agent_on_one_map_of_the_stated_norm():
    learner = make("fle", latent_skip=0.5)
    w = learner.actor.decoder.skip.weights[0]  # [N, latent_dim, act_dim]
    assert torch.equal(w, w[:1].expand_as(w))
    assert torch.allclose(w[0].norm(dim=0), torch.full((ACT,), 0.5))
    assert not learner.actor.decoder.skip.biases[0].any()
    assert make("fle").actor.decoder.skip is None and build_config({"preset": "paper"}).latent_skip == 0.0


def test_latent_skip_adds_its_map_of_z_g_before_the_tanh_in_both_passes():
    learner = make("fle", latent_skip=0.5)
    dec = learner.actor.decoder
    obs, z_g = torch.randn(4, N, OBS), torch.randn(4, 1, 3).expand(-1, N, -1)
    z_i = dec.local(torch.cat([obs, z_g], -1))
    _, pre = dec.head(torch.cat([obs, z_i], -1), preact=True)
    w = dec.skip.weights[0]
    expected = torch.tanh(pre + torch.einsum("bnl,nla->bna", z_g, w))
    act, pre_out = dec(obs, z_g, preact=True)
    assert torch.allclose(act, expected, atol=1e-6) and torch.allclose(torch.tanh(pre_out), act)
    for i in range(N):
        assert torch.allclose(dec.agent_forward(i, obs[:, i], z_g[:, i]), act[:, i], atol=1e-6)


@pytest.mark.parametrize("agent_updates", ["joint", "sequential"])
def test_latent_skip_is_trained_with_the_decoders(agent_updates):
    from test_latent import batch

    learner = make("fle", latent_skip=0.5, agent_updates=agent_updates)
    before = learner.actor.decoder.skip.flat.detach().clone()
    rows = N * 8 if agent_updates == "sequential" else 8
    learner.update(batch(rows=rows))
    after = learner.actor.decoder.skip.flat.detach()
    assert not torch.equal(before, after)
    w = learner.actor.decoder.skip.split(after)[0][0]
    assert not torch.equal(w[0], w[1])  # each agent's own gradient: the maps part


# -- explore/corr -------------------------------------------------------------------------------
def test_explore_corr_is_the_mean_pairwise_correlation_per_dimension():
    rng = np.random.default_rng(0)
    d = rng.standard_normal((50, 3, 2))
    d[:, 1] = 0.5 * d[:, 0] + d[:, 1]
    stats = ExploreStats()
    stats.add(d[:20])
    stats.add(d[20:])
    pairs = [np.corrcoef(d[:, i, k], d[:, j, k])[0, 1] for i in range(3) for j in range(i + 1, 3) for k in range(2)]
    assert stats.corr() == pytest.approx(np.mean(pairs))
    same = ExploreStats()
    same.add(np.repeat(d[:, :1], 3, axis=1))
    assert same.corr() == pytest.approx(1.0)
    one = ExploreStats()
    one.add(d[:, :1])
    assert math.isnan(one.corr()) and math.isnan(ExploreStats().corr())


def test_a_checkpoint_from_before_a_new_setting_resumes(tmp_path):
    """A run whose checkpoint predates ou_corr and latent_skip (and explore/corr's sums) resumes:
    the missing settings ran at their defaults."""
    from conftest import TINY
    from fle.runs import load_checkpoint, save_checkpoint

    out = tmp_path / "run"
    assert main(["train", "--env", "turnplate", "--agents", "2", "--algo", "maddpg", "--steps", "100",
                 "--out", str(out), *TINY]) == 0
    path = out / "checkpoints" / "latest.pt"
    state = load_checkpoint(path)
    for key in ("ou_corr", "latent_skip"):
        del state["config"][key]
    del state["loop"]["explore"]["cross"]
    save_checkpoint(path, state)
    assert main(["train", "--resume", str(out), "--steps", "200", "--no-progress"]) == 0


# -- fle probe --run: a trained learner's exploration -------------------------------------------
@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    from conftest import TINY

    run = tmp_path_factory.mktemp("probe") / "run"
    assert main(["train", "--env", "turnplate", "--agents", "3", "--algo", "maddpg", "--steps", "100", "--out",
                 str(run), *TINY, "--set", "ou_sigma_end=0.05", "--set", "ou_anneal_steps=50"]) == 0
    return run


def test_probe_of_a_run_plays_its_weights_at_its_annealed_noise(trained_run):
    import argparse
    import dataclasses

    run = probe_mod.trained(argparse.Namespace(
        run=str(trained_run), checkpoint="latest", env=None, agents=None, algo=None, preset=None, rho=None, set=[], offset=0.0,
        explore=None))
    cfg, state = run.cfg, run.state
    assert state["noise"]["steps"] >= 50  # past the annealing: sigma 0.05, a quarter of ou_sigma's 0.2
    learner = run.learner(device=torch.device("cpu"))

    def with_output(bias):  # the run's checkpoint with its actor's last layer set: tanh(bias) everywhere
        with torch.no_grad():
            learner.actor.weights[-1].zero_()
            learner.actor.biases[-1].fill_(bias)
        return run.replace(state={**state, "learner": learner.full_state()})

    def std(r, steps=None):
        if steps is not None:
            r = r.replace(state={**r.state, "noise": {**r.state["noise"], "steps": steps}})
        return probe_mod.probe(cfg, "algo", 4, seed=3, trained=r)["summary"]["action_std"][0]

    zero = with_output(0.0)
    # the run's clock: past the annealing, the noise of a zero policy is the constant-sigma process
    # at ou_sigma_end (the same draws); from a clock at 0 it would still be annealing from 0.2
    constant = dataclasses.replace(cfg, ou_sigma=0.05, ou_sigma_end=None)
    annealed = std(zero)
    assert annealed == pytest.approx(probe_mod.probe(constant, "algo", 4, seed=3, trained=zero)["summary"]["action_std"][0],
                                     rel=1e-6)
    assert std(zero, steps=0) > 1.3 * annealed
    # the probe's config, not the run's, sets the exploration: constant at ou_sigma 0.2, four times as wide
    wide = dataclasses.replace(cfg, ou_sigma=0.2, ou_sigma_end=None)
    assert probe_mod.probe(wide, "algo", 4, seed=3, trained=zero)["summary"]["action_std"][0] > 3 * annealed
    # the run's weights: an actor saturated at +1 leaves the noise only its negative half, min(n, 0),
    # whose std is sqrt(1/2 - 1/(2 pi)) = 0.58 of n's
    assert 0.45 < std(with_output(50.0)) / annealed < 0.7


def test_probe_of_a_run_without_exploration_plays_its_policy_alone(trained_run, capsys):
    import dataclasses

    run = probe_mod.read_trained(trained_run)
    alone = probe_mod.probe(run.cfg, "none", 4, seed=3, trained=run)
    assert all(r["action_std"] == 0 and math.isnan(r["corr"]) for r in alone["episodes"])
    # the same episodes as its own exploration at sigma 0: the policy's actions, step for step
    silent = dataclasses.replace(run.cfg, ou_sigma=0.0, ou_sigma_end=None)
    quiet = probe_mod.probe(silent, "algo", 4, seed=3, trained=run)
    for a, b in zip(alone["episodes"], quiet["episodes"]):
        assert (a["return"], a["act_std"], a["turned"]) == (b["return"], b["act_std"], b["turned"])
    assert alone["summary"]["act_std"][0] > 0  # the trained actor's actions vary with the observation
    noisy = probe_mod.probe(run.cfg, "algo", 4, seed=3, trained=run)
    assert noisy["summary"]["act_std"][0] != alone["summary"]["act_std"][0]
    assert main(["probe", "--run", str(trained_run), "--explore", "none", "--episodes", "1", "--summary-only"]) == 0
    assert "maddpg trained 100 env steps" in (out := capsys.readouterr().out) and "no exploration" in out


def test_probe_of_an_fle_run_without_exploration_acts_at_z_g_equal_mu(tmp_path):
    from conftest import TINY

    run_dir = tmp_path / "fle"
    assert main(["train", "--env", "turnplate", "--agents", "3", "--algo", "fle", "--steps", "100", "--out",
                 str(run_dir), *TINY, "--set", "latent_skip=0.5", "--set", "latent_corr=0.85"]) == 0
    run = probe_mod.read_trained(run_dir)
    alone = probe_mod.probe(run.cfg, "none", 4, seed=3, trained=run)["episodes"]

    def played(latent):  # the same episodes, the run's learner acting at z_g = mu or a sampled z_g
        probe_mod.seed_everything(3)
        env = probe_mod.make_env(run.cfg, 4, 3)
        learner = run.learner(env)

        def act(obs):
            with torch.no_grad():
                a = learner.act(obs, latent=latent)
            return a, a
        try:
            return probe_mod.rollout(env, act, 4, 3)
        finally:
            env.close()

    assert [r["return"] for r in alone] == [r["return"] for r in played("mean")]
    assert [r["act_std"] for r in alone] == [r["act_std"] for r in played("mean")]
    assert [r["act_std"] for r in alone] != [r["act_std"] for r in played("sample")]


def test_fle_probe_run_prints_the_run_and_refuses_settings_of_its_own(trained_run, capsys, tmp_path):
    out = tmp_path / "p.json"
    assert main(["probe", "--run", str(trained_run), "--episodes", "2", "--summary-only", "--json", str(out)]) == 0
    assert "maddpg trained 100 env steps" in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert (data["env"], data["agents"], data["algo"], data["env_steps"]) == ("turnplate", 3, "maddpg", 100)
    for argv, message in ((["turnplate"], "leave out ENV"), (["--agents", "3"], "--agents"),
                          (["--set", "ou_sigma=1"], "--set"), (["--explore", "ou"], "--explore")):
        assert main(["probe", "--run", str(trained_run), *argv]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert main(["probe", "--run", str(trained_run), "--checkpoint", "best", "--episodes", "1", "--summary-only"]) == 0
    assert main(["probe", "--run", str(tmp_path / "none")]) == 2
    assert "--run: " in (err := capsys.readouterr().err) and "is not a folder" in err
    bare = tmp_path / "bare"  # a run folder without checkpoints
    bare.mkdir()
    (bare / "config.yaml").write_text((trained_run / "config.yaml").read_text())
    assert main(["probe", "--run", str(bare)]) == 2
    assert "--run: " in (err := capsys.readouterr().err) and "has no latest checkpoint" in err
    (bare / "checkpoints").mkdir()
    (bare / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    assert main(["probe", "--run", str(bare)]) == 2
    assert "--run: checkpoint" in (err := capsys.readouterr().err) and "is damaged" in err


def test_latent_decorrelation_splits_the_perturbation_and_tied_maps_change_nothing_when_equal(tmp_path):
    # scripts/latent_decorrelation.py (docs/exploration.md, "Why the shared push fades")
    from conftest import TINY
    from test_report import script

    from fle.runs import save_checkpoint
    from fle.training import read_trained

    run = tmp_path / "fle"
    assert main(["train", "--env", "turnplate", "--agents", "3", "--algo", "fle", "--steps", "100", "--out", str(run),
                 *TINY, "--set", "latent_skip=0.5", "--set", "latent_corr=0.85", "--set", "mi_coef=1"]) == 0
    split = script("latent_decorrelation").decompose
    trained = split(str(run), episodes=2, seed=0)
    assert trained["env_steps"] == 100 and 0 < trained["skip_cos"] < 1  # 100 steps: the maps began to part
    assert trained["full_std"] > 0 and trained["skip_linear_std"] > 0 and trained["decoder_std"] > 0
    # the same run with its maps made equal again: "tied" is then the run itself
    saved = read_trained(run)
    learner = saved.learner()
    with torch.no_grad():
        w = learner.actor.decoder.skip.weights[0]
        w.copy_(w[:1].expand_as(w))
    save_checkpoint(saved.path, {**saved.state, "learner": learner.full_state()})
    tied = split(str(run), episodes=2, seed=0)
    assert tied["skip_cos"] == pytest.approx(1.0)
    assert tied["tied_std"] == pytest.approx(tied["full_std"], rel=1e-5)
    assert tied["tied_corr"] == pytest.approx(tied["full_corr"], rel=1e-5)
    assert tied["skip_linear_corr"] == pytest.approx(1.0, abs=1e-6)  # one map, one z_g: one push


def test_latent_decorrelation_splits_ps_fle_through_its_one_decoder(tmp_path):
    # ps_fle: one decoder for the team, which reads each agent's index, and one W. The split must be
    # that decoder's own forward pass (decompose asserts it on the first step) and its linear path
    # one push for the team, exactly: every agent's W is the one W.
    from conftest import TINY
    from test_report import script

    run = tmp_path / "ps_fle"
    assert main(["train", "--env", "turnplate", "--agents", "3", "--algo", "ps_fle", "--steps", "100", "--out",
                 str(run), *TINY, "--set", "latent_skip=0.5", "--set", "latent_corr=0.85", "--set", "mi_coef=1"]) == 0
    split = script("latent_decorrelation").decompose(str(run), episodes=2, seed=0)
    assert split["skip_cos"] == pytest.approx(1.0) and split["skip_linear_corr"] == pytest.approx(1.0, abs=1e-6)
    assert split["tied_std"] == pytest.approx(split["full_std"], rel=1e-5)  # tying one map changes nothing
    assert split["full_std"] > 0 and split["decoder_std"] > 0


def test_latent_decorrelation_reads_what_each_path_costs_in_the_critic(tmp_path, monkeypatch):
    # q_cost_*: Q_i(a(mu)) - Q_i(a(mu) + d_i). A ps_fle run with its decoder's output layer, the
    # commander's heads and the linear path's bias set to zero acts a = tanh(W z_g), z_g = eps ~
    # N(0, I), about a(mu) = 0; under Q(o, a) = -|a|^2 the full and linear paths then cost E|tanh(W
    # eps)|^2 and the decoder path, which no longer moves the action, costs nothing.
    from conftest import TINY
    from test_report import script

    from fle.algos.maddpg import MADDPG
    from fle.runs import save_checkpoint
    from fle.training import read_trained

    run = tmp_path / "ps_fle"
    assert main(["train", "--env", "turnplate", "--agents", "3", "--algo", "ps_fle", "--steps", "100", "--out",
                 str(run), *TINY, "--set", "latent_skip=0.5"]) == 0
    split = script("latent_decorrelation").decompose
    trained = split(str(run), episodes=2, seed=0)  # the run's own critic: finite costs, a spread of Q
    assert all(math.isfinite(trained[f"q_cost_{k}"]) for k in ("full", "skip", "decoder")) and trained["q_std"] > 0
    saved = read_trained(run)
    learner = saved.learner()
    dec, commander = learner.actor.decoder, learner.actor.commander.net
    with torch.no_grad():
        for t in (dec.head.weights[-1], dec.head.biases[-1], commander.weights[-1], commander.biases[-1],
                  dec.skip.biases[0]):
            t.zero_()
        w = dec.skip.weights[0][0].clone()  # [latent_dim, act_dim], the team's one map
    save_checkpoint(saved.path, {**saved.state, "learner": learner.full_state()})
    monkeypatch.setattr(MADDPG, "q_own", lambda self, obs, batch_act, new_act: -(new_act ** 2).sum(-1))
    got = split(str(run), episodes=2, seed=0)
    eps = torch.randn(200_000, w.shape[0], generator=torch.Generator().manual_seed(1))
    expected = float((torch.tanh(eps @ w) ** 2).sum(-1).mean())
    assert got["q_cost_decoder"] == 0.0 and got["q_cost_skip"] == pytest.approx(got["q_cost_full"], rel=1e-6)
    assert got["q_cost_full"] == pytest.approx(expected, rel=0.15)
    assert got["q_std"] == pytest.approx(0.0, abs=1e-6)  # Q(a(mu)) = Q(0) = 0 at every state


def test_push_drivers_first_order_change_is_what_a_small_step_does(tmp_path):
    # scripts/push_drivers.py: dR for a term is -g_term . P grad R, the change of the team's paths'
    # alignment R under a step -lr P g_term (P: a positive diagonal, Adam's preconditioner) on the
    # decoder networks, divided by lr, for small lr; checked in float64 against the step itself, for
    # both terms.
    from conftest import TINY
    from test_report import script

    from fle.training import make_env, read_trained

    run = tmp_path / "ps_fle"
    assert main(["train", "--env", "turnplate", "--agents", "3", "--algo", "ps_fle", "--steps", "100", "--out",
                 str(run), *TINY, "--set", "latent_skip=0.5", "--set", "mi_coef=1"]) == 0
    drv = script("push_drivers")
    trained = read_trained(run)
    env = make_env(trained.cfg, 2, 0)
    learner = trained.learner(env)
    learner.start_exploring(2, np.random.default_rng(0))
    states, acted = drv.visited_states(learner, env, 2, 0)
    env.close()
    assert len(states) == len(acted) > 0 and states.shape[1:] == (3, env.obs_dim)
    learner = learner.double()
    learner.critic.requires_grad_(False)
    params = drv.decoder_networks(learner)
    assert not any(p is q for p in params for q in learner.actor.decoder.skip.parameters())
    gen = torch.Generator().manual_seed(0)
    precond = [0.5 + torch.rand(p.shape, generator=gen, dtype=p.dtype) for p in params]
    o, a = states[:256].double(), acted[:256].double()
    torch.manual_seed(3)
    r0, moves = drv.first_order(learner, params, precond, o, a)
    assert -1 <= r0 <= 1
    assert set(moves) == {"q", "usage"}  # preact_l2 is 0: no such term
    lr = 1e-6
    for term in ("q", "usage"):
        torch.manual_seed(3)
        drv.push_alignment(learner, o)  # the same draws as first_order's, in its order
        loss = drv.update_terms(learner, o, a)[term]
        grads = torch.autograd.grad(loss, params, allow_unused=True)
        saved = [p.detach().clone() for p in params]
        with torch.no_grad():
            for p, g, d in zip(params, grads, precond):
                if g is not None:
                    p -= lr * d * g
        torch.manual_seed(3)
        r1 = float(drv.push_alignment(learner, o).detach())
        with torch.no_grad():
            for p, s in zip(params, saved):
                p.copy_(s)
        assert moves[term]["dR_adam"] != 0
        assert (r1 - r0) / lr == pytest.approx(moves[term]["dR_adam"], rel=1e-3)


def test_push_drivers_bad_input_is_one_line_and_exit_2(trained_run, capsys):
    from test_report import script

    drv = script("push_drivers")
    assert drv.main([str(trained_run)]) == 2
    assert "needs to be an FLE or PS-FLE run with latent_skip > 0 (got maddpg" in (err := capsys.readouterr().err)
    assert err.count("\n") == 1
    assert drv.main([str(trained_run), "--batches", "0"]) == 2
    assert capsys.readouterr().err == "push_drivers: --batches must be at least 1 (got 0)\n"


def test_latent_decorrelation_tells_paths_that_cancel_from_paths_that_add():
    # paths_corr / common_corr: corr(skip_i, decoder_i) and corr of the team means, from the sums
    from test_report import script
    from fle.probe import PerturbationStats

    split = script("latent_decorrelation")
    rng = np.random.default_rng(0)
    n, a, steps = 4, 2, 4000
    shared = rng.standard_normal((steps, 3, 1, a))
    skip = shared + 0.5 * rng.standard_normal((steps, 3, n, a))  # a common push plus each agent's own
    other = rng.standard_normal((steps, 3, n, a))
    skip = skip + np.array([3.0, -2.0])  # a mean the covariances must remove
    # exact values: the last case undoes the common part only, so corr(skip_i, -shared) = -1 / sqrt(1.25)
    # and corr(mean skip, -shared) = -1 / mean_std
    mean_std = math.sqrt(1 + 0.25 / n)  # the team mean of skip: shared plus the agents' own parts averaged
    for decoder, own, common, spread in ((-0.3 * skip, -1.0, -1.0, 0.3 * mean_std), (skip, 1.0, 1.0, mean_std),
                                         (other, 0.0, 0.0, 1 / math.sqrt(n)),
                                         (-shared + 0 * skip, -1 / math.sqrt(1.25), -1 / mean_std, 1.0)):
        paths = PerturbationStats(3, 2 * n, a)
        for t in range(steps):
            paths.add(np.concatenate([skip[t], np.broadcast_to(decoder[t], skip[t].shape)], 1), np.ones(3, bool))
        got = split.path_correlations(paths, n)
        assert got["common_corr"] == pytest.approx(common, abs=0.02)
        assert got["paths_corr"] == pytest.approx(own, abs=0.02)
        assert got["common_skip_std"] == pytest.approx(mean_std, rel=0.03)
        assert got["common_decoder_std"] == pytest.approx(spread, rel=0.03)
    full = PerturbationStats(3, n, a)  # the team-mean spread of one path alone: skip's
    for t in range(steps):
        full.add(skip[t], np.ones(3, bool))
    assert split.team_mean_std(full) == pytest.approx(mean_std, rel=0.03)


def test_a_checkpoint_of_another_config_is_one_line_for_every_reader(trained_run, tmp_path, capsys):
    # fle.training.read_trained serves fle eval, fle probe --run and the scripts alike
    other = tmp_path / "other"
    shutil.copytree(trained_run, other)
    cfg = (other / "config.yaml").read_text()
    assert "actor_hidden:\n- 16\n" in cfg  # TINY's
    (other / "config.yaml").write_text(cfg.replace("actor_hidden:\n- 16\n", "actor_hidden:\n- 17\n"))
    for argv in (["eval", str(other), "--episodes", "1"], ["probe", "--run", str(other), "--episodes", "1"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "does not match this run's config" in err and err.count("\n") == 1 and "Traceback" not in err
        assert ("--run: checkpoint" in err) == (argv[0] == "probe")  # the option that named the folder
    assert not (other / "eval.json").exists()


def test_latent_decorrelation_refuses_a_run_without_the_skip_path(trained_run, capsys):
    from test_report import script

    assert script("latent_decorrelation").main([str(trained_run)]) == 2
    err = capsys.readouterr().err
    assert "needs to be an FLE or PS-FLE run with latent_skip > 0 (got maddpg" in err and err.count("\n") == 1


def test_coordinated_summary_tells_every_arm_apart():
    # each spec arm's resolved config belongs to its arm alone, and a setting an arm does not name
    # (mi_reads, preact_l2, latent_corr) keeps a run out of the arms that leave it at its default
    from test_report import script

    from fle.config import to_dict
    from fle.training import make_config

    summary = script("coordinated_summary")
    coordinated = {"latent_skip": 0.5, "latent_corr": 0.85, "out_init": 0.003, "mi_coef": 1.0}
    arms = {"MADDPG (independent OU)": ("maddpg", {}),
            "MADDPG, broadcast OU": ("maddpg", {"ou_corr": 1.0}),
            "MADDPG, broadcast OU + out_init": ("maddpg", {"ou_corr": 1.0, "out_init": 0.003}),
            "PS-DDPG": ("ps_ddpg", {}),
            "FLE (paper's text)": ("fle", {}),
            "FLE, fle's defaults (mi_coef 1)": ("fle", {"mi_coef": 1.0}),
            "FLE coordinated": ("fle", coordinated),
            "FLE coordinated-2": ("fle", {**coordinated, "mi_coef": 0.0, "preact_l2": 0.001}),
            "FLE coordinated-3": ("fle", {**coordinated, "mi_reads": "team_mean", "preact_l2": 0.001}),
            # an env setting tells an arm apart: configs/coordinated_poison.yaml's
            "MADDPG, broadcast OU + out_init, no poison penalty": ("maddpg", {"ou_corr": 1.0, "out_init": 0.003,
                                                                              "env.poison_reward": 0.0}),
            "FLE coordinated, no poison penalty": ("fle", {**coordinated, "env.poison_reward": 0.0}),
            # configs/coordinated_saturation.yaml's: a MADDPG arm told apart by the pre-tanh penalty
            "MADDPG, broadcast OU + out_init, pre-tanh penalty": ("maddpg", {"ou_corr": 1.0, "out_init": 0.003,
                                                                            "preact_l2": 0.001}),
            "PS-DDPG, broadcast OU + out_init": ("ps_ddpg", {"ou_corr": 1.0, "out_init": 0.003}),
            "PS-MADDPG, broadcast OU + out_init": ("ps_maddpg", {"ou_corr": 1.0, "out_init": 0.003}),
            "FLE coordinated, one decoder": ("fle", {**coordinated, "share_decoder": True}),
            "PS-FLE coordinated": ("ps_fle", coordinated)}
    assert set(arms) == set(summary.ARMS)
    for label, (algo, sets) in arms.items():
        cfg = to_dict(make_config({"algo": algo, "recipe": "text", "env": "waterworld", "agents": 5}, sets))
        assert summary.arm_of(cfg) == label
    cfg = to_dict(make_config({"algo": "fle", "recipe": "text", "env": "waterworld", "agents": 5},
                              arms["FLE coordinated-3"][1]))
    del cfg["mi_reads"]  # a config written before the setting existed: joint
    assert summary.arm_of(cfg) is None
    for sets in ({"mi_coef": 1.0, "mi_reads": "team_mean"}, {"mi_coef": 1.0, "latent_corr": 0.85},
                 {"preact_l2": 0.001}, {"env.poison_reward": -2.0}):
        assert summary.arm_of(to_dict(make_config({"algo": "fle", "recipe": "text", "env": "waterworld"}, sets))) is None
    for algo, sets in (("maddpg", {"preact_l2": 0.001}), ("ps_ddpg", {"preact_l2": 0.001}),
                       ("maddpg", {"ou_corr": 1.0, "preact_l2": 0.001})):
        assert summary.arm_of(to_dict(make_config({"algo": algo, "recipe": "text", "env": "waterworld"}, sets))) is None
    # an env setting no arm names does not move a run out of its arm
    shorter = make_config({"algo": "fle", "recipe": "text", "env": "waterworld"}, {**coordinated, "env.max_steps": 30})
    assert summary.arm_of(to_dict(shorter)) == "FLE coordinated"


def test_coordinated_summary_evaluates_again_a_run_extended_by_a_stage(tmp_path):
    # scripts/coordinated_summary.py --evaluate on a staged sweep: a run's kept evaluation of its
    # 200,000-step checkpoint must not stand for the 500,000-step one
    from conftest import TINY
    from test_report import script

    from fle.analysis.runs import find_runs

    summary = script("coordinated_summary")
    out = tmp_path / "run"
    assert main(["train", "--env", "turnplate", "--agents", "2", "--algo", "maddpg", "--steps", "40", "--out",
                 str(out), "--no-progress", *TINY]) == 0

    def read():
        return find_runs([str(tmp_path)])[0][0]

    summary.evaluate_final(read(), seed=1, episodes=1)
    assert summary.probe_final(read(), episodes=2)["env_steps"] == 40
    evaluation = json.loads((out / "eval_policy.json").read_text())
    assert evaluation["env_steps"] == 40 and summary.eval_file(read(), "eval_policy.json") == evaluation["return_mean"]
    assert main(["train", "--resume", str(out), "--steps", "80", "--no-progress"]) == 0
    assert math.isnan(summary.eval_file(read(), "eval_policy.json"))  # kept, but of the earlier checkpoint
    summary.evaluate_final(read(), seed=1, episodes=1)
    assert json.loads((out / "eval_policy.json").read_text())["env_steps"] == 80
    assert summary.probe_final(read(), episodes=2)["env_steps"] == 80  # the probe of the earlier one redone


def test_coordinated_summary_shows_the_team_spread_only_where_it_was_logged(tmp_path):
    # configs/coordinated_poison.yaml's descriptive train/spread: Waterworld logs it, Turnplate (and
    # runs older than the statistic) do not, and their tables keep the columns they had
    from conftest import TINY
    from test_report import script

    from fle.analysis.runs import find_runs

    summary = script("coordinated_summary")
    for env in ("waterworld", "turnplate"):
        assert main(["train", "--env", env, "--agents", "2", "--algo", "maddpg", "--steps", "60", "--out",
                     str(tmp_path / env), "--no-progress", *TINY, "--set", "env.max_steps=20"]) == 0
    ww, tp = (find_runs([str(tmp_path / env)])[0][0] for env in ("waterworld", "turnplate"))
    assert summary.logged({"a": [ww]}, "train/spread", 60) and not summary.logged({"a": [tp]}, "train/spread", 60)
    assert summary.logged({"a": [tp], "b": [ww]}, "train/spread", 60)
    header = [line for line in summary.by_window({"a": [ww]}, 60, 30, "captures") if line.startswith("| arm")]
    assert header[0].endswith("| corr | spread |")
    header = [line for line in summary.by_window({"a": [tp]}, 60, 30, "turned") if line.startswith("| arm")]
    assert header[0].endswith("| corr |")


def test_coordinated_summary_reads_several_folders_but_not_one_run_twice(tmp_path, monkeypatch, capsys):
    # a new arm's sweep beside its reference's committed runs: one table; a folder given twice (or
    # a copy of the same run) would count its seeds twice, and is one line and exit 2 instead
    from conftest import TINY
    from test_report import script

    summary = script("coordinated_summary")
    for name, sets in (("ref", ["--set", "ou_corr=1", "--set", "out_init=0.003"]),
                       ("new", ["--set", "ou_corr=1", "--set", "out_init=0.003", "--set", "preact_l2=0.001"])):
        assert main(["train", "--env", "waterworld", "--agents", "2", "--algo", "maddpg", "--steps", "60", "--out",
                     str(tmp_path / name / "p" / "s0"), "--no-progress", *TINY, *sets, "--set", "env.max_steps=20",
                     "--set", "eval_every=60", "--set", "eval_episodes=1"]) == 0
    argv = ["coordinated_summary.py", str(tmp_path / "new"), str(tmp_path / "ref"), "--out", str(tmp_path / "out"),
            "--spec", "configs/coordinated_saturation.yaml"]
    monkeypatch.setattr(sys, "argv", argv)
    assert summary.main() == 0
    data = json.loads((tmp_path / "out" / "comparisons.json").read_text())
    assert {r["arm"] for r in data["arms"]} == {"MADDPG, broadcast OU + out_init",
                                               "MADDPG, broadcast OU + out_init, pre-tanh penalty"}
    assert [c["name"] for c in data["saturation_family"]] == ["S1"]
    capsys.readouterr()
    shutil.copytree(tmp_path / "ref", tmp_path / "copy")  # the reference's runs, copied beside the sweep
    monkeypatch.setattr(sys, "argv", argv[:3] + [str(tmp_path / "copy")] + argv[3:])
    with pytest.raises(SystemExit) as stop:
        summary.main()
    err = capsys.readouterr().err.strip()
    assert stop.value.code == 2 and err.count("\n") == 0
    assert "two runs of 'MADDPG, broadcast OU + out_init' seed 0" in err
    # a folder that is not there: one line, exit 2, and no output folder made
    monkeypatch.setattr(sys, "argv", ["coordinated_summary.py", str(tmp_path / "missing"), "--out",
                                      str(tmp_path / "out_missing")])
    with pytest.raises(SystemExit) as stop:
        summary.main()
    err = capsys.readouterr().err.strip()
    assert stop.value.code == 2 and err.count("\n") == 0 and "is not a folder" in err
    assert not (tmp_path / "out_missing").exists()


def test_an_option_wrong_for_the_run_is_reported_before_its_checkpoint_is_read(trained_run, tmp_path, capsys):
    # read_trained checks the config and the checkpoint's presence; the checkpoint is read when first
    # needed, so that the readers' own checks of their options come first (here the file is garbage:
    # reading it first would report the damage instead)
    from test_report import script

    other = tmp_path / "other"
    shutil.copytree(trained_run, other)
    (other / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    assert main(["eval", str(other), "--latent", "mean", "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "--latent" in err and "damaged" not in err and err.count("\n") == 1
    with pytest.raises(RunError, match="needs to be an FLE or PS-FLE run"):
        script("latent_decorrelation").decompose(str(other), episodes=1, seed=0)
    assert main(["eval", str(other), "--episodes", "1"]) == 2  # and the damage, once it is read
    assert "is damaged" in capsys.readouterr().err


def test_team_spread_probes_each_arm_at_step_0_and_each_run_with_and_without_its_exploration(tmp_path, capsys):
    # scripts/team_spread.py (issue 28: what keeps a Waterworld team apart)
    from conftest import TINY
    from test_report import script

    sweep = tmp_path / "sweep"
    coordinated = ["--set", "latent_skip=0.5", "--set", "latent_corr=0.85", "--set", "out_init=0.003",
                   "--set", "mi_coef=1"]
    for seed in (0, 1):
        assert main(["train", "--env", "waterworld", "--agents", "2", "--algo", "fle", "--steps", "60", "--seed",
                     str(seed), "--out", str(sweep / "p" / f"s{seed}"), *TINY, *coordinated,
                     "--set", "env.max_steps=30"]) == 0
    spread = script("team_spread")
    assert spread.main([str(sweep), "--out", str(tmp_path / "out"), "--episodes", "2"]) == 0
    data = json.loads((tmp_path / "out" / "team_spread.json").read_text())
    ref = data["references"]
    assert ref["zero policy, broadcast OU"]["corr"][0] == pytest.approx(1.0)
    assert ref["zero policy, independent OU"]["corr"][0] < 0.99
    assert ref["zero policy, no exploration"]["action_std"][0] == 0
    arm = data["arms"]["FLE coordinated"]
    assert arm["step0"]["corr"][0] > 0.95  # the coordinated latent moves the team as one at step 0
    assert sorted(arm["runs"]) == ["p/s0", "p/s1"]
    for name, r in arm["runs"].items():
        assert r["env_steps"] == 60 and r["policy"]["action_std"][0] == 0 and r["after"]["action_std"][0] > 0
        # the script's probes are fle probe's on the same episodes: its policy row is the policy alone
        run = probe_mod.read_trained(sweep / name)
        again = probe_mod.probe(run.cfg, "none", 2, 0, run)["summary"]
        assert {k: v for k, v in r["policy"].items() if k != "corr"} == {k: v for k, v in again.items() if k != "corr"}
    table = (tmp_path / "out" / "team_spread.md").read_text()
    assert table.count("| FLE coordinated |") == 3 and "trained 60, no exploration" in table
    capsys.readouterr()
    assert spread.main([str(sweep), "--out", str(tmp_path / "x"), "--agents", "5"]) == 2
    assert "no run of any arm" in (err := capsys.readouterr().err) and err.count("\n") == 1


def test_team_over_training_retrains_in_stages_and_probes_each_stop(tmp_path, capsys):
    # scripts/team_over_training.py: a run's config trained again to each stop, its checkpoint probed
    # with and without its exploration at every stop; bad stops and a used --out are one line, exit 2
    from conftest import TINY
    from test_report import script

    src = tmp_path / "src"
    assert main(["train", "--env", "waterworld", "--agents", "2", "--algo", "maddpg", "--steps", "60", "--out",
                 str(src), "--no-progress", *TINY, "--set", "env.max_steps=20", "--set", "ou_corr=1"]) == 0
    over = script("team_over_training")
    out = tmp_path / "out"
    assert over.main([str(src), "--out", str(out), "--stops", "20,40", "--episodes", "2"]) == 0
    data = json.loads((out / "over_training.json").read_text())
    assert [(p["env_steps"], p["probe"]) for p in data["probes"]] == [
        (20, "own exploration"), (20, "policy alone"), (40, "own exploration"), (40, "policy alone")]
    alone = [p for p in data["probes"] if p["probe"] == "policy alone"]
    assert all(p["action_std"][0] == 0 for p in alone)  # nothing added to the policy's action
    assert all(p["action_std"][0] > 0 for p in data["probes"] if p["probe"] == "own exploration")
    assert json.loads((out / "run" / "run.json").read_text())["env_steps"] == 40
    assert over.main([str(src), "--out", str(tmp_path / "o2"), "--work", str(tmp_path / "w"), "--stops", "20",
                      "--episodes", "1"]) == 0
    assert (tmp_path / "w" / "checkpoints").is_dir() and not (tmp_path / "o2" / "run").exists()
    assert over.main([str(src), "--out", str(tmp_path / "o3"), "--set", "algo=ps_ddpg", "--stops", "20",
                      "--episodes", "1"]) == 0  # a variant: the same config with another learner
    assert "ps_ddpg on waterworld" in (tmp_path / "o3" / "over_training.md").read_text()
    assert "algo: ps_ddpg" in (tmp_path / "o3" / "run" / "config.yaml").read_text()
    assert "ou_corr: 1.0" in (out / "config.yaml").read_text()
    capsys.readouterr()
    for bad in (["--stops", "40,20"], ["--stops", "x"], []):  # [] : --out exists with its run
        assert over.main([str(src), "--out", str(out), *bad]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and err.startswith("team_over_training:")


def test_probe_offset_gives_each_agent_its_own_constant_action(monkeypatch, capsys):
    # --offset: the zero policy's action is a constant per copy and agent, N(0, G^2); the shared
    # noise rides on it, so the perturbations stay those of the noise alone and act_gap measures it
    env = ScriptedEnv()
    monkeypatch.setattr(probe_mod, "make_env", lambda *a, **k: env)
    cfg = make_config({"env": "turnplate", "agents": NA, "algo": "maddpg"}, {"ou_corr": 1.0})
    result = probe_mod.probe(cfg, "ou", E, seed=5, offset=0.05)
    actions = np.stack(env.actions)
    plain = probe_mod.probe(cfg, "ou", E, seed=5)
    for e, (row, a) in enumerate(zip(result["episodes"], first_episodes(actions))):
        means = a.astype(np.float64).mean(0)
        assert row["act_gap"] == pytest.approx(np.linalg.norm(means - means.mean(0), axis=1).mean(), rel=1e-6)
        assert 0.01 < row["act_gap"] < 0.2  # the offsets' spread, not the broadcast noise's (0)
        assert row["corr"] == pytest.approx(1.0, abs=0.01)  # one process (the box clips it a little apart)
        assert plain["episodes"][e]["act_gap"] == pytest.approx(0.0, abs=1e-9)
    offsets = [probe_mod.probe(cfg, "none", E, seed=5, offset=0.05)["episodes"][e]["act_gap"] for e in range(E)]
    assert min(offsets) > 0  # without noise the constant actions alone
    with pytest.raises(ConfigError, match="--offset"):
        probe_mod.main(["turnplate", "--explore", "algo", "--offset", "0.1"])
    assert main(["probe", "turnplate", "--offset", "-1"]) == 2
    assert "--offset" in capsys.readouterr().err


def test_coordinated_summary_compares_each_member_on_its_own_metric(tmp_path, monkeypatch):
    # configs/coordinated_ps_long.yaml's family: Q1 on joint captures over the last window, Q2 on the
    # final evaluation, one Holm family. The runs' tables are rewritten with known values, so that
    # the two metrics point opposite ways and a member read on the other's metric shows it.
    from conftest import TINY
    from test_report import script

    summary = script("coordinated_summary")
    arms = {"fle": (["--algo", "ps_fle", "--set", "mi_coef=1", "--set", "latent_skip=0.5", "--set", "latent_corr=0.85",
                     "--set", "out_init=0.003"], [(3.0, 10.0), (4.0, 12.0)]),
            "ddpg": (["--algo", "ps_ddpg", "--set", "ou_corr=1", "--set", "out_init=0.003"], [(1.0, 20.0), (2.0, 22.0)])}
    for name, (sets, values) in arms.items():
        for seed, (captures, final) in enumerate(values):
            run = tmp_path / "runs" / name / f"s{seed}"
            assert main(["train", "--env", "waterworld", "--agents", "2", "--steps", "60", "--seed", str(seed),
                         "--out", str(run), *TINY, *sets, "--set", "env.max_steps=20", "--set", "eval_every=60",
                         "--set", "eval_episodes=1"]) == 0
            with open(run / "metrics.csv", newline="") as f:
                rows = list(csv.DictReader(f))
            for row in rows:
                if row.get("train/captures", "") != "":
                    row["train/captures"] = str(captures)
                if row.get("eval/return_mean", "") != "":
                    row["eval/return_mean"] = str(final)
            with open(run / "metrics.csv", "w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=list(rows[0]))
                writer.writeheader()
                writer.writerows(rows)
    monkeypatch.setattr(sys, "argv", ["coordinated_summary.py", str(tmp_path / "runs"), "--out", str(tmp_path / "out"),
                                      "--spec", "configs/coordinated_ps_long.yaml", "--window", "60"])
    assert summary.main() == 0
    data = json.loads((tmp_path / "out" / "comparisons.json").read_text())
    q1, q2 = data["ps_long_family"]
    assert (q1["name"], q1["metric"], q2["name"], q2["metric"]) == ("Q1", "captures_last", "Q2", "final")
    assert q1["t"] > 0 > q2["t"]  # more captures, a lower final evaluation
    from scipy import stats
    assert q2["p"] == pytest.approx(stats.ttest_ind([10.0, 12.0], [20.0, 22.0], equal_var=False).pvalue)
    low = min(q1, q2, key=lambda c: c["p"])  # Holm over the two: the smaller p times two
    assert low["p_holm"] == pytest.approx(min(1.0, 2 * low["p"]))
    table = (tmp_path / "out" / "comparisons.md").read_text()
    assert "| Q1 | PS-FLE coordinated | PS-DDPG, broadcast OU + out_init | 2.00 |" in table
    assert "| Q2 | PS-FLE coordinated | PS-DDPG, broadcast OU + out_init | -10.00 |" in table
