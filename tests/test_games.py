"""The Figure 1 games: each rule on a hand-built case, batching, seeding, the PettingZoo view."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from fle.envs.registry import EnvError, get_env_spec, make_env, make_vec_env
from fle.envs.turnplate import SCALING_AGENTS, Turnplate, TurnplateSettings, push_force
from fle.envs.turnplate import mode_shares as turnplate_mode_shares
from fle.envs.two_cars import TwoCars, TwoCarsSettings
from fle.envs.two_cars import mode_shares as two_cars_mode_shares
from fle.envs.two_cars import pair_mode_shares

# -- Turnplate ---------------------------------------------------------------------------------
# N=2 at plate angle 0: agent 0 sits at (1, 0), anticlockwise tangent (0, 1); agent 1 sits at
# (-1, 0), tangent (0, -1). kappa=0.5 puts the threshold at a summed torque of 1.

PLATE = TurnplateSettings(kappa=0.5, damping=0.1, max_speed=0.2, random_start=False, one_hot_id=False)


def plate_push(f0, f1):
    return np.array([[f0, f1]], np.float32)


def tangential(obs, sign=1.0):
    """Every agent pushes along its rim's tangent with full force: the optimal policy."""
    return sign * np.stack([-obs[..., 1], obs[..., 0]], axis=-1)


def test_plate_stays_still_below_threshold():
    env = Turnplate(PLATE, 2)
    before = env.set_state(angle=0.0)
    res = env.step(plate_push((0, 0.45), (0, -0.45)))  # torque 0.9 < 1
    assert env.omega[0] == 0.0 and env.angle[0] == 0.0
    np.testing.assert_array_equal(res.reward, [[0.0, 0.0]])
    np.testing.assert_array_equal(res.obs[..., :3], before[..., :3])


def test_plate_turns_above_threshold_by_the_excess():
    env = Turnplate(PLATE, 2)
    env.set_state(angle=0.0)
    res = env.step(plate_push((0, 0.75), (0, -0.75)))  # torque 1.5: drive (1.5 - 1) / 1 = 0.5
    assert env.omega[0] == pytest.approx(0.1 * 0.2 * 0.5)
    assert env.angle[0] == pytest.approx(0.01)
    np.testing.assert_allclose(res.reward, [[0.05, 0.05]], rtol=1e-6)
    np.testing.assert_allclose(res.obs[0, :, 2], [0.05, 0.05], rtol=1e-6)


def test_push_is_clipped_to_the_unit_disc():
    np.testing.assert_allclose(push_force(np.array([1.0, 1.0])), [2 ** -0.5, 2 ** -0.5])
    np.testing.assert_array_equal(push_force(np.array([0.5, -0.5])), [0.5, -0.5])
    env = Turnplate(PLATE, 2)
    env.set_state(angle=0.0)
    env.step(plate_push((1, 1), (-1, -1)))  # each tangential 1/sqrt(2): drive sqrt(2) - 1
    assert env.omega[0] == pytest.approx(0.02 * (2 ** 0.5 - 1))


def test_both_directions_earn_the_same_reward():
    runs = {}
    for sign in (1.0, -1.0):
        env = Turnplate(PLATE, 2)
        obs = env.set_state(angle=0.3)
        rewards = []
        for _ in range(5):
            res = env.step(tangential(obs, sign))
            obs = res.obs
            rewards.append(res.reward[0, 0])
        runs[sign] = (np.array(rewards), env.angle[0] - 0.3)
    # Full tangential push: omega_k = max_speed * (1 - 0.9^k), reward_k = 1 - 0.9^k.
    expected = 1.0 - 0.9 ** np.arange(1, 6)
    np.testing.assert_allclose(runs[1.0][0], expected, rtol=1e-5)
    np.testing.assert_allclose(runs[-1.0][0], expected, rtol=1e-5)
    assert runs[1.0][1] == pytest.approx(-runs[-1.0][1]) and runs[1.0][1] > 0


def test_damping_slows_a_coasting_plate_and_friction_holds_below_threshold():
    env = Turnplate(PLATE, 2)
    env.set_state(angle=0.0, angular_velocity=0.1)
    r1 = env.step(plate_push((0, 0), (0, 0)))
    assert env.omega[0] == pytest.approx(0.09) and env.angle[0] == pytest.approx(0.09)
    # A push below the threshold changes nothing while moving either: friction absorbs it.
    r2 = env.step(plate_push((0, 0.4), (0, -0.4)))
    assert env.omega[0] == pytest.approx(0.081) and env.angle[0] == pytest.approx(0.171)
    np.testing.assert_allclose([r1.reward[0, 0], r2.reward[0, 0]], [0.45, 0.405], rtol=1e-6)


def test_plate_observation_layout():
    env = Turnplate(TurnplateSettings(random_start=False), 3)
    obs = env.set_state(angle=0.0, angular_velocity=0.1, t=10)
    assert obs.shape == (1, 3, 7) and obs.dtype == np.float32
    c, s = np.cos(2 * np.pi / 3), np.sin(2 * np.pi / 3)
    np.testing.assert_allclose(obs[0, 1], [c, s, 0.5, 0.2, 0, 1, 0], atol=1e-6)


def test_plate_time_limit_is_a_truncation_and_stats_are_logged():
    env = Turnplate(TurnplateSettings(kappa=0.5, max_steps=3, random_start=False), 2)
    obs = env.set_state(angle=0.0)
    for step in range(1, 4):
        res = env.step(tangential(obs, -1.0))
        obs = res.obs
        assert not res.terminated[0] and res.truncated[0] == (step == 3)
    assert res.final_obs[0, 0, 3] == 1.0 and res.obs[0, 0, 3] == 0.0  # auto-reset happened
    assert res.episode_stats["turned"][0] == 1.0 and res.episode_stats["direction"][0] == -1.0
    env.set_state(angle=0.0)
    for _ in range(3):
        res = env.step(np.zeros((1, 2, 2), np.float32))
    assert res.episode_stats["turned"][0] == 0.0 and res.episode_stats["direction"][0] == 0.0


def test_default_kappa_random_turn_odds():
    """The default's purpose: random actions turn the plate at N=2, (almost) never at N=20."""
    for n, lo, hi in ((2, 0.9, 1.0), (20, 0.0, 0.0)):
        env = make_vec_env("turnplate", n, n_envs=400, seed=0)
        rng = np.random.default_rng(1)
        for _ in range(env.settings.max_steps):
            res = env.step(rng.uniform(-1, 1, (400, n, 2)).astype(np.float32))
        assert res.truncated.all()
        assert lo <= res.episode_stats["turned"].mean() <= hi


def test_plate_mode_shares():
    def split(obs):  # first half of the copies anticlockwise, second half clockwise
        sign = np.where(np.arange(len(obs)) < len(obs) // 2, 1.0, -1.0)[:, None, None]
        return tangential(obs, sign)

    assert turnplate_mode_shares(split, PLATE, 3, 10, seed=0) == {
        "anticlockwise": 0.5, "clockwise": 0.5, "not_turned": 0.0}
    assert turnplate_mode_shares(lambda obs: np.zeros((*obs.shape[:2], 2)), PLATE, 3, 4, seed=0) == {
        "anticlockwise": 0.0, "clockwise": 0.0, "not_turned": 1.0}


def test_constant_odds_preset_scales_kappa():
    env = make_vec_env("turnplate", 50, preset="constant_odds")
    assert env.settings.kappa == pytest.approx(TurnplateSettings().kappa * 0.2)
    assert SCALING_AGENTS == (2, 5, 10, 20, 50)


# -- Two Cars ----------------------------------------------------------------------------------
# Defaults: at full steering the heading reaches 0.5 rad at step 4 and the car the road edge
# (0.3) at step 8; the cars meet at step 12.

CARS = TwoCarsSettings(start_jitter=0.0, one_hot_id=False)


def drive_pair(steer, settings=CARS, n_steps=30):
    """Constant steering per car from the centre line; the rewards until the episode ends."""
    env = TwoCars(settings, len(steer))
    env.set_state()
    action = np.array(steer, np.float32).reshape(1, -1, 1)
    rewards = []
    for _ in range(n_steps):
        res = env.step(action)
        rewards.append(res.reward[0])
        if res.terminated[0] or res.truncated[0]:
            return np.array(rewards), res
    raise AssertionError("episode did not end")


@pytest.mark.parametrize("steer, mode", [((-1, -1), 1.0), ((1, 1), -1.0)])
def test_cars_pass_when_both_swerve_to_their_own_same_side(steer, mode):
    rewards, res = drive_pair(steer)
    assert len(rewards) == 12 and res.terminated[0] and not res.truncated[0]
    np.testing.assert_allclose(rewards[:-1], -0.01, rtol=1e-6)  # steering cost only
    np.testing.assert_allclose(rewards[-1], [0.99, 0.99], rtol=1e-6)
    assert res.episode_stats["passed"][0] == 1.0 and res.episode_stats["mode"][0] == mode
    np.testing.assert_allclose(res.final_obs[0, :, 1], [mode, mode])  # both at the road edge


@pytest.mark.parametrize("steer", [(-1, 1), (1, -1), (-1, 0), (0, 0)])
def test_cars_collide_on_the_same_side_of_the_road_or_when_one_swerves_alone(steer):
    rewards, res = drive_pair(steer)
    cost = 0.01 * np.square(steer)
    np.testing.assert_allclose(rewards[-1], -1.0 - cost, rtol=1e-6)
    assert res.terminated[0] and res.episode_stats["passed"][0] == 0.0
    assert res.episode_stats["mode"][0] == 0.0


def test_cars_collide_when_they_do_not_swerve_enough():
    # Steering 0.1 right moves each car about 0.1 aside by the meeting: 0.2 apart < car_width.
    rewards, res = drive_pair((0.1, 0.1))
    assert len(rewards) == 11
    np.testing.assert_allclose(rewards[-1], [-1.0001, -1.0001], rtol=1e-6)
    assert res.episode_stats["passed"][0] == 0.0


def test_steering_cost_is_quadratic_and_straight_is_free():
    env = TwoCars(CARS, 2)
    env.set_state()
    res = env.step(np.array([[[-0.5], [0.0]]], np.float32))
    np.testing.assert_allclose(res.reward, [[-0.0025, 0.0]], rtol=1e-6)


@pytest.mark.parametrize("frac, passes", [(0.25, False), (0.75, True)])
def test_outcome_is_read_at_the_instant_the_cars_meet(frac, passes):
    # Both cars turned 0.5 rad to their left, 0.35 apart sideways; one step of driving adds
    # 2 * 0.1 sin(0.5) = 0.0959. Meeting a quarter of the way through the step leaves them
    # 0.374 apart (collide), three quarters 0.422 (pass); after the whole step it would be 0.446.
    closing = 2 * 0.1 * np.cos(0.5)
    env = TwoCars(CARS, 2)
    env.set_state(progress=(2.0 - frac * closing) / 2, lateral=0.175, heading=0.5)
    res = env.step(np.zeros((1, 2, 1), np.float32))
    assert res.terminated[0] and res.episode_stats["passed"][0] == float(passes)


def test_cars_observation_layout():
    env = TwoCars(TwoCarsSettings(start_jitter=0.0), 2)
    obs = env.set_state(progress=[0.2, 0.3], lateral=[0.15, -0.06], heading=[0.25, 0.0])
    assert obs.shape == (1, 2, 7) and obs.dtype == np.float32
    np.testing.assert_allclose(obs[0, 0], [0.1, 0.5, 0.5, 0.75, -0.15, 1, 0], atol=1e-6)
    np.testing.assert_allclose(obs[0, 1], [0.15, -0.2, 0.0, 0.75, -0.15, 0, 1], atol=1e-6)


def test_pairs_are_independent_and_the_episode_ends_when_all_have_met():
    env = TwoCars(CARS, 4)
    # Pair 0 meets in the first step; pair 1 starts at the usual distance.
    env.set_state(progress=[0.96, 0.96, 0.0, 0.0])
    res = env.step(np.full((1, 4, 1), -1.0, np.float32))
    assert not res.terminated[0] and env.met[0].tolist() == [True, False]
    frozen = [x[0, 0].copy() for x in (env.progress, env.lateral, env.heading)]
    res = env.step(np.full((1, 4, 1), -1.0, np.float32))
    np.testing.assert_allclose(res.reward[0], [0.0, 0.0, -0.01, -0.01], rtol=1e-6)
    for now, before in zip((env.progress, env.lateral, env.heading), frozen):
        np.testing.assert_array_equal(now[0, 0], before)  # a pair that has met stays put

    env.set_state()
    steer = np.array([[[-1], [-1], [-1], [1]]], np.float32)  # pair 0 agrees, pair 1 does not
    for _ in range(12):
        res = env.step(steer)
    assert res.terminated[0]
    np.testing.assert_allclose(res.reward[0], [0.99, 0.99, -1.01, -1.01], rtol=1e-6)
    stats = {k: v[0] for k, v in res.episode_stats.items()}
    assert stats == {"passed": 0.5, "mode": 0.5, "left_left": 0.5, "right_right": 0.0}


def test_cars_time_limit_is_a_truncation():
    rewards, res = drive_pair((-1, -1), TwoCarsSettings(start_jitter=0.0, max_steps=5))
    assert len(rewards) == 5 and res.truncated[0] and not res.terminated[0]
    assert res.episode_stats["passed"][0] == 0.0
    np.testing.assert_allclose(res.final_obs[0, :, 0], res.final_obs[0, 0, 0])
    assert res.obs[0, 0, 0] == 0.0  # auto-reset to the start


def test_two_cars_needs_an_even_count_and_a_passable_road():
    with pytest.raises(EnvError, match="must be a multiple of 2"):
        make_vec_env("two_cars", 3)
    with pytest.raises(EnvError, match="even number of agents"):
        TwoCars(TwoCarsSettings(), 3)
    with pytest.raises(EnvError, match="must be a multiple of 2"):
        make_env("two_cars", 5)
    with pytest.raises(EnvError, match="car_width"):
        make_vec_env("two_cars", 2, car_width=0.6)


def test_cars_mode_shares():
    def split(obs):  # first copy's cars both go left, second's right, third's disagree
        steer = np.array([[-1, -1], [1, 1], [-1, 1]], np.float32)
        return steer[:len(obs), :, None]

    assert two_cars_mode_shares(split, TwoCarsSettings(), 2, 3, seed=0) == pytest.approx(
        {"left_left": 1 / 3, "right_right": 1 / 3, "collided": 1 / 3})


def test_cars_pair_mode_shares_keep_the_pairs_apart():
    """Pair 0 always left/left, pair 1 always right/right: pooled, the team looks split half and
    half; per pair, each always gives the same answer. A third copy's pair 1 disagrees."""
    def by_pair(obs):
        steer = np.array([[-1, -1, 1, 1], [-1, -1, 1, 1], [-1, -1, 1, -1]], np.float32)
        return steer[:len(obs), :, None]

    pairs = pair_mode_shares(by_pair, TwoCarsSettings(), 4, 3, seed=0)
    assert pairs == [pytest.approx({"left_left": 1.0, "right_right": 0.0, "collided": 0.0}),
                     pytest.approx({"left_left": 0.0, "right_right": 2 / 3, "collided": 1 / 3})]
    pooled = two_cars_mode_shares(by_pair, TwoCarsSettings(), 4, 3, seed=0)
    assert pooled == pytest.approx({k: (pairs[0][k] + pairs[1][k]) / 2 for k in pooled})


# -- both games ----------------------------------------------------------------------------------

GAMES = [("turnplate", 3, 2), ("two_cars", 4, 1)]


@pytest.mark.parametrize("name, n_agents, act_dim", GAMES)
def test_batched_step_equals_independent_single_steps(name, n_agents, act_dim):
    n_envs, seeds = 4, [10, 11, 12, 13]
    spec = get_env_spec(name)
    settings = spec.settings()
    batch = spec.make_vec(settings, n_agents, n_envs, seeds)
    singles = [spec.make_vec(settings, n_agents, 1, [s]) for s in seeds]
    rng = np.random.default_rng(0)
    obs = batch.reset(seeds)
    np.testing.assert_array_equal(obs, np.concatenate([e.reset([s]) for e, s in zip(singles, seeds)]))
    ended = 0
    for _ in range(60):  # several episodes, so the auto-resets are compared too
        act = rng.uniform(-1, 1, (n_envs, n_agents, act_dim)).astype(np.float32)
        res = batch.step(act)
        for i, env in enumerate(singles):
            one = env.step(act[i:i + 1])
            for field in ("obs", "reward", "terminated", "truncated", "final_obs"):
                np.testing.assert_array_equal(getattr(res, field)[i], getattr(one, field)[0])
            for key, value in one.episode_stats.items():
                assert res.episode_stats[key][i] == value[0]
        ended += int((res.terminated | res.truncated).sum())
    assert ended >= n_envs


@pytest.mark.parametrize("name, n_agents, act_dim", GAMES)
def test_an_int_seed_spawns_one_stream_per_copy_and_is_deterministic(name, n_agents, act_dim):
    a = make_vec_env(name, n_agents, n_envs=3, seed=5)
    b = make_vec_env(name, n_agents, n_envs=3, seed=5)
    children = np.random.SeedSequence(5).spawn(3)
    single = make_vec_env(name, n_agents, n_envs=1, seed=[children[2]])
    np.testing.assert_array_equal(a.reset(5), b.reset(5))
    obs = a.reset(5)
    np.testing.assert_array_equal(obs[2:], single.reset([children[2]]))
    assert not np.array_equal(obs[0], obs[1])  # each copy draws its own start


@pytest.mark.parametrize("name, n_agents, act_dim", GAMES)
def test_checkpoint_round_trip_continues_exactly(name, n_agents, act_dim):
    env, copy = make_vec_env(name, n_agents, n_envs=3, seed=1), make_vec_env(name, n_agents, n_envs=3, seed=2)
    rng = np.random.default_rng(0)
    for _ in range(15):
        env.step(rng.uniform(-1, 1, (3, n_agents, act_dim)).astype(np.float32))
    copy.load_state_dict(env.state_dict())
    for _ in range(60):  # past episode ends, so the restored random streams are used too
        act = rng.uniform(-1, 1, (3, n_agents, act_dim)).astype(np.float32)
        a, b = env.step(act), copy.step(act)
        np.testing.assert_array_equal(a.obs, b.obs)
        np.testing.assert_array_equal(a.reward, b.reward)
        assert set(a.episode_stats) == set(env.episode_stat_names)


@pytest.mark.parametrize("name, n_agents, act_dim", GAMES)
def test_pettingzoo_parallel_api(name, n_agents, act_dim):
    env = make_env(name, n_agents)
    parallel_api_test(env, num_cycles=100)
    obs, _ = env.reset(seed=0)
    for _ in range(10):
        assert all(env.observation_space(a).contains(o) for a, o in obs.items())
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})


@pytest.mark.parametrize("name, n_agents, act_dim", GAMES)
def test_render_rgb_frame(name, n_agents, act_dim):
    env = make_env(name, n_agents)
    env.reset(seed=0)
    env.step({a: env.action_space(a).sample() for a in env.agents})
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[1:] == (256, 3)
    # Two Cars: two lanes of 2 * 0.5 paved + 0.2 spacing at 256 / (2 + 2 * 0.6) pixels per unit.
    assert frame.shape[0] == (256 if name == "turnplate" else 192)
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3  # something was drawn


@pytest.mark.parametrize("name", ["turnplate", "two_cars"])
def test_registered_with_a_paper_preset(name):
    spec = get_env_spec(name)
    assert spec.vectorised and "paper" in spec.presets
    assert spec.presets["paper"](2) == {}
