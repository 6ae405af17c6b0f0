"""fle/algos/exploration.py step by step against its formulas written out by hand: the OU process
shared across agents (``ou_corr``), its annealing clock, resets and checkpoints, ExploreStats'
restore, the AR(1) latent's update and age, and the registry's messages about latents. The
statistical checks of the same processes are in tests/test_loop.py and tests/test_latent.py."""

import math
import warnings

import numpy as np
import pytest
import torch

from fle.algos import latent_algos, register_algo, require_latent, unread
from fle.algos.exploration import ExploreStats, LatentNoise, OUNoise
from fle.config import ConfigError
from fle.evalmodes import EVAL_MODES
from test_algos import ACT, N, OBS, make  # the tiny learners of the gradient-flow tests

SHAPE = (3, 2, 2)  # [n_envs, N, act_dim]: n_envs != N, so that the two axes cannot be confused


def shared_noise(**over):
    kw = dict(theta=0.15, sigma=0.2, rng=np.random.default_rng(7), corr=0.36)
    return OUNoise(SHAPE, **{**kw, **over})


def test_shared_ou_noise_is_the_two_processes_mixed_by_hand():
    noise, rng = shared_noise(), np.random.default_rng(7)
    x, c = np.zeros(SHAPE, np.float32), np.zeros((3, 1, 2), np.float32)
    for _ in range(3):  # several steps: the processes carry their state (x <- x - theta x + sigma n)
        out = noise.sample()
        x = x - 0.15 * x + 0.2 * rng.standard_normal(SHAPE, np.float32)
        c = c - 0.15 * c + 0.2 * rng.standard_normal((3, 1, 2), np.float32)
        np.testing.assert_allclose(out, 0.8 * x + 0.6 * c, rtol=1e-6, atol=1e-7)  # sqrt(1 - 0.36), sqrt(0.36)
    assert out.shape == SHAPE and out.dtype == np.float32


def test_the_annealing_clock_counts_env_copies_per_sample():
    noise = shared_noise(sigma_end=0.0, anneal_steps=12)
    noise.sample()
    assert noise.steps == 3  # one step of each of the 3 copies
    assert noise.sigma == pytest.approx(0.2 * (1 - 3 / 12))


def test_reset_zeroes_the_ended_copies_of_both_processes_only():
    noise = shared_noise()
    for _ in range(2):
        noise.sample()
    x, c = noise.x.copy(), noise.shared.copy()
    ended = np.array([True, False, True])
    noise.reset(ended)
    assert not noise.x[ended].any() and not noise.shared[ended].any()
    np.testing.assert_array_equal(noise.x[~ended], x[~ended])
    np.testing.assert_array_equal(noise.shared[~ended], c[~ended])


def test_ou_checkpoint_restores_both_processes_and_the_clock():
    noise = shared_noise(sigma_end=0.0, anneal_steps=100)
    for _ in range(2):
        noise.sample()
    back = shared_noise(sigma_end=0.0, anneal_steps=100)
    back.load_state_dict(noise.state_dict())
    np.testing.assert_array_equal(back.x, noise.x)
    np.testing.assert_array_equal(back.shared, noise.shared)
    assert back.steps == 6 and back.sigma == noise.sigma
    old = shared_noise()  # a checkpoint from before annealing has no clock: it starts at 0
    old.load_state_dict({"x": torch.ones(SHAPE), "shared": torch.full((3, 1, 2), 2.0)})
    assert old.steps == 0 and (old.x == 1).all() and (old.shared == 2).all()


def test_explore_stats_restore_keeps_the_correlation_and_an_old_checkpoint_starts_it_afresh():
    rng = np.random.default_rng(0)
    first, more = rng.normal(size=(4, 3, 2)), rng.normal(size=(5, 3, 2))
    stats = ExploreStats()
    stats.add(first)
    back = ExploreStats()
    back.load_state_dict(stats.state_dict())
    assert back.corr() == stats.corr() and back.std() == stats.std()
    old = {k: v for k, v in stats.state_dict().items() if k != "cross"}  # before explore/corr
    back = ExploreStats()
    back.load_state_dict(old)
    assert isinstance(back.cross, float) and back.cross == 0.0
    back.add(more)
    np.testing.assert_array_equal(back.cross, np.einsum("eia,eja->ija", more, more))


def test_ar1_latent_is_the_written_update_of_torchs_draws():
    shape, corr = (2, 1, 3), 0.6
    torch.manual_seed(3)
    noise = LatentNoise(shape, corr=corr, hold=0, device="cpu")
    got = [noise.sample().clone() for _ in range(3)]
    torch.manual_seed(3)
    xi = [torch.randn(shape) for _ in range(3)]
    want = [xi[0]]  # a fresh start: eps_0 = xi_0
    for t in (1, 2):
        want.append(corr * want[-1] + math.sqrt(1 - corr ** 2) * xi[t])
    for g, w in zip(got, want):
        torch.testing.assert_close(g, w)


def test_latent_age_counts_the_steps_since_each_copys_episode_start():
    noise = LatentNoise((2, 1, 1), corr=0.0, hold=2, device="cpu")
    for _ in range(3):
        noise.sample()
    assert noise.age.tolist() == [3, 3] and noise.age.dtype == torch.long
    noise.reset(np.array([False, True]))
    assert noise.age.tolist() == [3, 0] and noise.start.tolist() == [False, True]
    back = LatentNoise((2, 1, 1), corr=0.0, hold=2, device="cpu")
    back.load_state_dict(noise.state_dict())
    assert torch.equal(back.eps, noise.eps) and torch.equal(back.age, noise.age)
    assert torch.equal(back.start, noise.start)


def test_require_latent_names_the_flag_the_algorithm_and_the_latent_algorithms():
    assert require_latent("fle", "--latent") is None
    with pytest.raises(ConfigError) as err:
        require_latent("maddpg", "--latent")
    assert str(err.value) == ("--latent: this run's algorithm, maddpg, has no latent z_g; --latent applies "
                              "only to fle, fle_indep and ps_fle runs")
    assert latent_algos() == ["fle", "fle_indep", "ps_fle"]


def test_registry_lists_every_unknown_unread_name_and_an_unknown_algorithm_reads_all():
    from dataclasses import replace

    from fle.algos import ALGOS

    with pytest.raises(ValueError) as err:
        register_algo(replace(ALGOS["fle"], name="fle_typos", unread=frozenset({"zz_b", "zz_a"})))
    assert str(err.value).endswith("unread names no config field: zz_a, zz_b")
    assert unread("no_such_algorithm") == frozenset()
    assert unread("fle") == ALGOS["fle"].unread


def test_ou_defaults_are_independent_noise_and_no_annealing_clock():
    noise, rng = OUNoise(SHAPE, 0.15, 0.2, np.random.default_rng(1)), np.random.default_rng(1)
    assert noise.shared is None
    np.testing.assert_allclose(noise.sample(), 0.2 * rng.standard_normal(SHAPE, np.float32), rtol=1e-6)
    # sigma_end without a schedule's length: the end value from the start (no clock to run down)
    assert OUNoise(SHAPE, 0.15, 0.2, np.random.default_rng(1), sigma_end=0.05).sigma == pytest.approx(0.05)


def test_explore_corr_is_one_for_a_team_moving_as_one_and_nan_without_pairs_or_data():
    rng = np.random.default_rng(2)
    together = np.repeat(rng.normal(size=(6, 1, 2)), 3, axis=1)  # every agent adds the same
    stats = ExploreStats()
    stats.add(together)
    assert stats.corr() == pytest.approx(1.0)
    alone = ExploreStats()
    alone.add(rng.normal(size=(6, 1, 2)))
    assert math.isnan(alone.corr())  # one agent: no pair
    assert math.isnan(ExploreStats().corr())  # nothing collected
    old = ExploreStats()  # restored from before explore/corr, nothing added since
    old.load_state_dict({k: v for k, v in stats.state_dict().items() if k != "cross"})
    assert math.isnan(old.corr())


def test_maddpg_builds_its_noise_from_the_config_shared_and_annealed_over_a_third_by_default():
    learner = make("maddpg", ou_corr=0.5, ou_sigma_end=0.01, steps=3001)
    noise = learner.make_noise(4, np.random.default_rng(0))
    assert noise.corr == 0.5 and noise.shared.shape == (4, 1, ACT) and noise.x.shape == (4, N, ACT)
    assert noise.anneal_steps == 1000 and noise.sigma_end == 0.01  # steps // 3, an integer
    fixed = learner.make_noise(4, np.random.default_rng(0), sigma=0.3)  # the evaluation's: constant
    assert fixed.corr == 0.5 and fixed.sigma == 0.3 and fixed.sigma_end is None


def test_explore_corr_is_numpys_pairwise_correlation_averaged_over_pairs_and_dimensions():
    rng = np.random.default_rng(4)
    common = rng.normal(size=(40, 1, 2))
    added = 0.3 + common + rng.normal(scale=[[0.5], [1.0], [2.0]], size=(40, 3, 2))  # offset, partly shared
    stats = ExploreStats()
    for part in (added[:15], added[15:]):  # two log steps' adds, one row
        stats.add(part)
    want = np.mean([np.corrcoef(added[:, i, k], added[:, j, k])[0, 1]
                    for i, j in ((0, 1), (0, 2), (1, 2)) for k in range(2)])
    assert stats.corr() == pytest.approx(want, rel=1e-9)
    assert stats.std() == pytest.approx(added.std(0).mean(), rel=1e-9)


def test_explore_corr_of_two_agents_is_their_one_pair_summed_in_float64():
    # float32 perturbations, as collected: the sums run in float64 (a float32 sum of these 30 rows
    # is off by ~1e-7, far above the tolerance)
    rng = np.random.default_rng(6)
    added = (rng.normal(size=(30, 1, 2)) + rng.normal(size=(30, 2, 2))).astype(np.float32)
    stats = ExploreStats()
    stats.add(added)
    d = added.astype(np.float64)
    want = np.mean([np.corrcoef(d[:, 0, k], d[:, 1, k])[0, 1] for k in range(2)])
    assert stats.corr() == pytest.approx(want, rel=1e-9)
    assert stats.std() == pytest.approx(d.std(0).mean(), rel=1e-9)


def test_explore_corr_without_any_spread_is_nan_and_warns_nothing():
    stats = ExploreStats()
    stats.add(np.zeros((5, 3, 2), np.float32))  # exploration off: every perturbation 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no mean of an empty selection
        assert math.isnan(stats.corr())


def test_a_noisy_evaluation_plays_at_the_scale_the_annealing_has_reached():
    learner = make("maddpg", ou_sigma=0.2, ou_sigma_end=0.05, ou_anneal_steps=8)
    obs = np.random.default_rng(1).standard_normal((4, N, OBS)).astype(np.float32)

    def noisy(seed, sigma):  # the first OU step from 0 is sigma * N(0, 1)
        return np.clip(learner.act(obs) + sigma * np.random.default_rng(seed).standard_normal((4, N, ACT), np.float32),
                       -1.0, 1.0)

    # before training has explored: the process's own start, sigma = ou_sigma
    play = learner.eval_actor(EVAL_MODES["noisy"], 4, np.random.default_rng(5))
    np.testing.assert_allclose(play(obs), noisy(5, 0.2), rtol=1e-5, atol=1e-6)
    learner.start_exploring(4, np.random.default_rng(0))
    for _ in range(2):  # 2 samples of 4 copies: the 8 steps of the annealing
        learner.noise.sample()
    assert learner.noise.sigma == pytest.approx(0.05)
    play = learner.eval_actor(EVAL_MODES["noisy"], 4, np.random.default_rng(5))
    np.testing.assert_allclose(play(obs), noisy(5, 0.05), rtol=1e-5, atol=1e-6)
