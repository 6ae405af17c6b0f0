"""The project's Waterworld against its spec (shared/specs/waterworld.md), on hand-built scenes.

Numbers in the asserts are worked out by hand from the spec's rules; positions are chosen away
from every threshold (contact at 2 * radius = 0.12, the ray cone of half-width radius = 0.06,
sensor_range = 0.6) so float32 rounding cannot flip a rule, except in the tests that probe a
threshold itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from fle.config import ConfigError
from fle.envs.registry import EnvError, get_env_spec, make_env, make_vec_env
from fle.envs.waterworld import DIDACTIC_FOOD, DIDACTIC_PURSUERS, WaterworldSettings, WaterworldVec

K = 10  # the paper's n_sensors
FAR = (0.9, 0.9)  # a spot where a pursuer touches nothing in the scenes below


def make(n_agents=1, n_food=0, n_poison=0, n_envs=1, seed=0, **overrides) -> WaterworldVec:
    settings = WaterworldSettings(n_evaders=n_food, n_poison=n_poison, **overrides)
    return WaterworldVec(settings, n_agents, n_envs=n_envs, seed=seed)


def scene(env, pursuers, food=(), poison=(), pursuer_vel=None, food_vel=None, poison_vel=None):
    """Lay out one env by hand (velocities default to rest) and return its observation."""
    def arr(xs, n):
        return np.asarray(xs, np.float32).reshape(n, 2)
    n, m, q = env.n_agents, env.n_food, env.n_poison
    return env.set_state(
        arr(pursuers, n), arr(pursuer_vel if pursuer_vel is not None else [0.0, 0.0] * n, n),
        arr(food, m), arr(food_vel if food_vel is not None else [0.0, 0.0] * m, m),
        arr(poison, q), arr(poison_vel if poison_vel is not None else [0.0, 0.0] * q, q),
    )


def still(env):
    return np.zeros((env.n_envs, env.n_agents, 2), np.float32)


def ray(k):
    a = 2 * math.pi * k / K
    return math.cos(a), math.sin(a)


# -- rewards: steps 2 and 4-6 ----------------------------------------------------------------------

def test_food_is_caught_only_when_exactly_n_coop_pursuers_touch_it():
    env = make(n_agents=3, n_food=1, n_coop=2)
    # two pursuers 0.1 from the food (< 2 * radius), the third far away
    scene(env, [(0.4, 0.5), (0.6, 0.5), FAR], food=[(0.5, 0.5)])
    res = env.step(still(env))
    np.testing.assert_array_equal(res.reward, [[10.0, 10.0, 0.0]])
    assert res.episode_stats["captures"][0] == 1
    # all three touching is more than n_coop: under 'exact' nobody is rewarded
    scene(env, [(0.4, 0.5), (0.6, 0.5), (0.5, 0.6)], food=[(0.5, 0.5)])
    res = env.step(still(env))
    np.testing.assert_array_equal(res.reward, [[0.0, 0.0, 0.0]])
    assert res.episode_stats["captures"][0] == 0


def test_contact_is_within_twice_the_radius():
    env = make(n_agents=2, n_food=2)
    # pursuer 0 is 0.118 from food 0, pursuer 1 is 0.122 from food 1 (2 * radius = 0.12)
    scene(env, [(0.2, 0.2), (0.7, 0.7)], food=[(0.318, 0.2), (0.7, 0.822)])
    np.testing.assert_array_equal(env.step(still(env)).reward, [[np.float32(0.01), 0.0]])


def test_at_least_rule_rewards_every_toucher():
    env = make(n_agents=3, n_food=1, n_coop=2, capture_rule="at_least")
    scene(env, [(0.4, 0.5), (0.6, 0.5), (0.5, 0.6)], food=[(0.5, 0.5)])
    res = env.step(still(env))
    np.testing.assert_array_equal(res.reward, [[10.0, 10.0, 10.0]])
    assert res.episode_stats["captures"][0] == 1


def test_default_n_coop_is_every_agent():
    env = make(n_agents=2, n_food=1)
    scene(env, [(0.4, 0.5), (0.6, 0.5)], food=[(0.5, 0.5)])
    np.testing.assert_array_equal(env.step(still(env)).reward, [[10.0, 10.0]])
    with pytest.raises(EnvError, match="n_coop"):
        make(n_agents=2, n_food=1, n_coop=3)


def test_encounter_reward_for_a_food_touched_by_exactly_one_pursuer():
    env = make(n_agents=2, n_food=2)
    # pursuer 0 alone on food 0 (0.05 away), pursuer 1 far
    scene(env, [(0.2, 0.2), FAR], food=[(0.25, 0.2), (0.7, 0.7)])
    np.testing.assert_array_equal(env.step(still(env)).reward, [[np.float32(0.01), 0.0]])
    # each alone on its own food
    scene(env, [(0.2, 0.2), (0.7, 0.75)], food=[(0.25, 0.2), (0.7, 0.7)])
    np.testing.assert_array_equal(env.step(still(env)).reward, [[np.float32(0.01), np.float32(0.01)]])
    # both on food 0 (caught, no encounter); pursuer 1 also alone on food 1: 10 + 0.01
    scene(env, [(0.42, 0.5), (0.58, 0.5)], food=[(0.5, 0.5), (0.62, 0.56)])
    np.testing.assert_array_equal(env.step(still(env)).reward, [[10.0, np.float32(10.01)]])


def test_poison_hits_only_a_lone_pursuer():
    env = make(n_agents=2, n_poison=1)
    scene(env, [(0.4, 0.5), FAR], poison=[(0.5, 0.5)])
    res = env.step(still(env))
    np.testing.assert_array_equal(res.reward, [[-1.0, 0.0]])
    assert res.episode_stats["poison_hits"][0] == 1
    # two pursuers on one poison: no hit, and the poison stays where it was
    scene(env, [(0.4, 0.5), (0.6, 0.5)], poison=[(0.5, 0.5)])
    res = env.step(still(env))
    np.testing.assert_array_equal(res.reward, [[0.0, 0.0]])
    assert res.episode_stats["poison_hits"][0] == 0
    np.testing.assert_array_equal(env.state[0:2, env.n_food, 0], [0.5, 0.5])


def test_control_penalty_and_global_reward():
    env = make(n_agents=2)
    scene(env, [(0.3, 0.3), (0.7, 0.7)])
    act = np.array([[[1.0, -0.5], [0.0, 0.2]]], np.float32)
    res = env.step(act)
    # -0.5 * |0.01 * a|^2 = -0.5 * 1e-4 * (1 + 0.25) and -0.5 * 1e-4 * 0.04
    np.testing.assert_allclose(res.reward, [[-6.25e-5, -2e-6]], rtol=1e-5)
    glob = make(n_agents=2, reward="global")
    scene(glob, [(0.3, 0.3), (0.7, 0.7)])
    np.testing.assert_allclose(glob.step(act).reward, [[-6.45e-5, -6.45e-5]], rtol=1e-5)


def test_actions_are_clipped_to_the_unit_box():
    env = make()
    scene(env, [(0.5, 0.5)])
    res = env.step(np.array([[[3.0, -2.0]]], np.float32))
    np.testing.assert_allclose(env.state[2:4, 0, 0], [0.01, -0.01])
    np.testing.assert_allclose(res.reward, [[-0.5 * 2e-4]], rtol=1e-5)


# -- respawn: step 7 --------------------------------------------------------------------------------

def test_caught_food_and_hit_poison_respawn_with_a_fresh_velocity():
    env = make(n_agents=2, n_food=1, n_poison=1, ev_speed=0.02, poison_speed=0.04)
    scene(env, [(0.4, 0.5), (0.6, 0.5)], food=[(0.5, 0.5)], poison=[(0.3, 0.5)])
    res = env.step(still(env))
    assert res.episode_stats["captures"][0] == 1  # food caught by both pursuers
    assert res.episode_stats["poison_hits"][0] == 1  # the poison touched by pursuer 0 alone
    x, v = env.state[0:2, :2, 0], env.state[2:4, :2, 0]
    # respawned, then moved once by its new velocity (step 8): anywhere in the square give or
    # take one step, and no longer at rest
    assert not np.allclose(x[:, 0], [0.5, 0.5]) and not np.allclose(x[:, 1], [0.3, 0.5])
    assert np.all(np.abs(v[:, 0]) <= 0.01) and np.all(np.abs(v[:, 1]) <= 0.02)
    assert np.all(v != 0.0)
    assert np.all(x > -0.02) and np.all(x < 1.02)


def test_each_respawn_draws_fresh_numbers():
    env = make(n_agents=1, n_poison=1, poison_speed=0.0)
    spots = []
    for _ in range(3):
        scene(env, [(0.5, 0.5)], poison=[(0.55, 0.5)])
        env.step(still(env))
        spots.append(env.state[0:2, 0, 0].copy())
    assert len({tuple(x) for x in spots}) == 3


def test_respawn_positions_are_uniform_over_the_square():
    n = 2000  # envs, each with a poison hit in its first step; poison at speed 0 stays put
    env = make(n_agents=1, n_poison=1, n_envs=n, seed=3, poison_speed=0.0)
    at = np.broadcast_to(np.float32([0.5, 0.5]), (n, 1, 2))
    none, rest = np.zeros((n, 0, 2)), np.zeros((n, 1, 2))
    env.set_state(at, rest, none, none, at + np.float32([0.05, 0.0]), rest)
    assert env.step(np.zeros((n, 1, 2), np.float32)).episode_stats["poison_hits"].sum() == n
    x = env.state[0:2, 0]
    assert x.min() >= 0.0 and x.max() < 1.0
    np.testing.assert_allclose(x.mean(axis=1), [0.5, 0.5], atol=0.03)
    np.testing.assert_allclose(x.var(axis=1), [1 / 12, 1 / 12], atol=0.01)


# -- motion: steps 1 and 8 --------------------------------------------------------------------------

def test_pursuer_is_clipped_at_the_wall_and_loses_that_velocity_component():
    env = make(n_agents=2)
    scene(env, [(0.995, 0.5), (0.002, 0.001)], pursuer_vel=[(0.01, 0.003), (-0.005, -0.005)])
    env.step(np.array([[[1.0, 0.0], [0.0, 0.0]]], np.float32))
    # v = (0.01 + 0.01, 0.003), x = (1.015, 0.503) -> clipped to x = 1 with vx = 0
    np.testing.assert_allclose(env.state[0:2, 0, 0], [1.0, 0.503], rtol=1e-6)
    np.testing.assert_allclose(env.state[2:4, 0, 0], [0.0, 0.003], rtol=1e-6)
    # the corner: both components crossed
    np.testing.assert_array_equal(env.state[0:2, 1, 0], [0.0, 0.0])
    np.testing.assert_array_equal(env.state[2:4, 1, 0], [0.0, 0.0])


def test_food_and_poison_bounce_without_clipping():
    env = make(n_agents=1, n_food=1, n_poison=1)
    scene(env, [FAR], food=[(0.995, 0.5)], food_vel=[(0.01, 0.002)],
          poison=[(0.5, 0.003)], poison_vel=[(0.001, -0.005)])
    env.step(still(env))
    np.testing.assert_allclose(env.state[0:2, 0, 0], [1.005, 0.502], rtol=1e-6)  # not clipped
    np.testing.assert_allclose(env.state[2:4, 0, 0], [-0.01, 0.002], rtol=1e-6)  # vx flipped
    np.testing.assert_allclose(env.state[0:2, 1, 0], [0.501, -0.002], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(env.state[2:4, 1, 0], [0.001, 0.005], rtol=1e-6)  # vy flipped
    env.step(still(env))
    np.testing.assert_allclose(env.state[0:2, 0, 0], [0.995, 0.504], rtol=1e-6)
    np.testing.assert_allclose(env.state[0:2, 1, 0], [0.502, 0.003], rtol=1e-5)


def test_contacts_use_the_objects_positions_before_they_move():
    env = make(n_agents=2, n_food=1)
    # the food is 0.1 from both pursuers now and would be 0.13 from pursuer 1 after moving
    scene(env, [(0.4, 0.5), (0.6, 0.5)], food=[(0.5, 0.5)], food_vel=[(-0.03, 0.0)])
    np.testing.assert_array_equal(env.step(still(env)).reward, [[10.0, 10.0]])


# -- time limit: step 9 -----------------------------------------------------------------------------

def test_the_time_limit_is_a_truncation_with_auto_reset():
    kw = dict(n_agents=2, n_food=2, n_poison=2, n_envs=2)
    env, longer = make(max_steps=3, **kw), make(max_steps=10, **kw)
    act = np.full((2, 2, 2), 0.5, np.float32)
    for _ in range(2):
        res = env.step(act)
        assert not res.truncated.any() and not res.terminated.any()
        longer.step(act)
    res, same = env.step(act), longer.step(act)
    np.testing.assert_array_equal(res.truncated, [True, True])
    np.testing.assert_array_equal(res.terminated, [False, False])
    np.testing.assert_array_equal(res.final_obs, same.obs)  # the last observation of the episode
    assert not np.array_equal(res.obs, same.obs)  # ... and obs is the next episode's first
    np.testing.assert_array_equal(env.t, [0, 0])


def test_episode_stats_count_the_finished_episode():
    env = make(n_agents=2, n_food=1, n_poison=1, max_steps=1)
    scene(env, [(0.4, 0.5), (0.6, 0.5)], food=[(0.5, 0.5)], poison=[(0.3, 0.5)])
    res = env.step(still(env))
    assert res.truncated[0]
    assert (res.episode_stats["captures"][0], res.episode_stats["poison_hits"][0]) == (1, 1)
    assert env.captures[0] == 0 and env.poison_hits[0] == 0  # the next episode counts afresh


# -- sensors and observation ------------------------------------------------------------------------

def block(obs, name, k=K, speed=True):
    """One named block of an observation row (spec: food dist, food speed, poison dist, ...)."""
    names = ["food", "food_v", "poison", "poison_v", "ally", "ally_v"] if speed else ["food", "poison", "ally"]
    i = names.index(name)
    return obs[i * k:(i + 1) * k]


def test_observation_layout_and_size():
    env = make(n_agents=3, n_food=2, n_poison=2)
    obs = env.reset(seed=0)
    assert obs.shape == (1, 3, 6 * K + 2 + 3) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs[0, :, 6 * K + 2:], np.eye(3))
    assert make(n_agents=3, speed_features=False).obs_dim == 3 * K + 2 + 3
    assert make(n_agents=2, n_sensors=7).obs_dim == 6 * 7 + 2 + 2


def test_distance_readings_on_a_constructed_layout():
    env = make(n_agents=1, n_food=4)
    p = (0.2, 0.5)
    c2, s2 = ray(2)
    food = [
        (0.4, 0.5),  # on ray 0 at d = 0.2
        (0.2 + 0.3 * c2 - 0.05 * s2, 0.5 + 0.3 * s2 + 0.05 * c2),  # d = 0.3 along ray 2, 0.05 off its line
        (0.2 + 0.61 * ray(9)[0], 0.5 + 0.61 * ray(9)[1]),  # on ray 9 but beyond sensor_range
        (0.05, 0.5),  # on ray 5 at d = 0.15
    ]
    obs = scene(env, [p], food=food)[0, 0]
    expected = np.zeros(K)
    expected[[0, 2, 5]] = [0.2, 0.3, 0.15]
    np.testing.assert_allclose(block(obs, "food"), expected, atol=1e-6)
    assert not block(obs, "poison").any() and not block(obs, "ally").any()


def test_the_reading_is_the_nearest_sensed_object_and_its_closing_speed():
    env = make(n_agents=1, n_food=2, n_poison=1)
    obs = scene(env, [(0.2, 0.5)], pursuer_vel=[(0.01, 0.0)],
                food=[(0.55, 0.5), (0.4, 0.52)], food_vel=[(0.0, 0.0), (0.003, 0.002)],
                poison=[(0.2, 0.75)], poison_vel=[(0.0, -0.004)])[0, 0]
    # ray 0 senses both food; the nearer one (d = 0.2, 0.02 off the line) gives the reading and
    # its closing speed ray_0 . (v_j - v_i) = 0.003 - 0.01
    assert block(obs, "food")[0] == pytest.approx(0.2, abs=1e-6)
    assert block(obs, "food_v")[0] == pytest.approx(-0.007, abs=1e-7)
    assert np.count_nonzero(block(obs, "food")) == 1
    # poison straight up: ray 0 misses it, ray 2 (72 deg) and 3 (108 deg) see it at
    # d = 0.25 sin 72 with the pursuer 0.25 cos 72 = 0.077 off their line: more than radius
    assert not block(obs, "poison").any()


def test_poison_and_ally_readings_with_speeds():
    env = make(n_agents=2, n_poison=1)
    c2, s2 = ray(2)
    obs = scene(env, [(0.3, 0.3), (0.3 + 0.25 * c2, 0.3 + 0.25 * s2)], pursuer_vel=[(0.002, 0.0), (0.0, 0.005)],
                poison=[(0.5, 0.3)], poison_vel=[(-0.004, 0.001)])
    a0, a1 = obs[0]
    # pursuer 0: poison on ray 0 at 0.2 closing at -0.004 - 0.002; its ally on ray 2 at 0.25
    assert block(a0, "poison")[0] == pytest.approx(0.2, abs=1e-6)
    assert block(a0, "poison_v")[0] == pytest.approx(-0.006, abs=1e-7)
    assert block(a0, "ally")[2] == pytest.approx(0.25, abs=1e-6)
    assert block(a0, "ally_v")[2] == pytest.approx(c2 * -0.002 + s2 * 0.005, abs=1e-7)
    assert np.count_nonzero(block(a0, "ally")) == 1
    # pursuer 1 sees pursuer 0 on the opposite ray 7 (252 deg), never itself
    c7, s7 = ray(7)
    assert block(a1, "ally")[7] == pytest.approx(0.25, abs=1e-6)
    assert block(a1, "ally_v")[7] == pytest.approx(c7 * 0.002 + s7 * -0.005, abs=1e-7)
    assert np.count_nonzero(block(a1, "ally")) == 1


def test_a_pursuer_never_senses_itself():
    env = make(n_agents=1)
    obs = scene(env, [(0.5, 0.5)], pursuer_vel=[(0.01, 0.01)])[0, 0]
    assert not obs[:6 * K + 2].any()


def test_an_exact_tie_reports_the_mean_closing_speed():
    env = make(n_agents=1, n_food=2)
    obs = scene(env, [(0.5, 0.5)], food=[(0.7, 0.53), (0.7, 0.47)], food_vel=[(0.01, 0.0), (0.03, 0.0)])[0, 0]
    assert block(obs, "food")[0] == pytest.approx(0.2, abs=1e-6)
    assert block(obs, "food_v")[0] == pytest.approx(0.02, abs=1e-7)


def test_touching_flags():
    env = make(n_agents=2, n_food=1, n_poison=1)
    obs = scene(env, [(0.3, 0.3), (0.7, 0.7)], food=[(0.3, 0.4)], poison=[(0.75, 0.65)])[0]
    np.testing.assert_array_equal(obs[:, 6 * K:6 * K + 2], [[1.0, 0.0], [0.0, 1.0]])


def test_without_speed_features():
    env = make(n_agents=1, n_food=1, speed_features=False)
    obs = scene(env, [(0.2, 0.5)], food=[(0.4, 0.5)], food_vel=[(0.01, 0.0)])[0, 0]
    assert obs.shape == (3 * K + 2 + 1,)
    assert block(obs, "food", speed=False)[0] == pytest.approx(0.2, abs=1e-6)
    assert np.count_nonzero(obs) == 2  # the reading and the one-hot id


def brute_force_readings(x, v, i, rays, radius, sensor_range, groups):
    """The spec's sensor rule, written as loops: per group, per ray, the smallest d of a sensed disc."""
    out = []
    for group in groups:
        dist, speed = np.zeros(len(rays)), np.zeros(len(rays))
        for k, r in enumerate(rays):
            best = np.inf
            for j in group:
                if j == i:
                    continue
                rel = x[j] - x[i]
                d = float(r @ rel)
                if 0.0 <= d <= sensor_range and rel @ rel - d * d <= radius ** 2 and d < best:
                    best, speed[k] = d, float(r @ (v[j] - v[i]))
            dist[k] = best if np.isfinite(best) else 0.0
        out += [dist, speed]
    return np.concatenate(out)


def test_batched_sensing_matches_the_rule_written_as_loops():
    env = make(n_agents=4, n_food=5, n_poison=3, n_envs=6, seed=5)
    rng = np.random.default_rng(0)
    for _ in range(7):  # a few random moves so that pursuers have velocities too
        obs = env.step(rng.uniform(-1, 1, (6, 4, 2)).astype(np.float32)).obs
    x = env.state[0:2].transpose(2, 1, 0).astype(np.float64)
    v = env.state[2:4].transpose(2, 1, 0).astype(np.float64)
    groups = [range(0, 5), range(5, 8), range(8, 12)]
    sensed = 0
    for b in range(6):
        for i in range(4):
            ref = brute_force_readings(x[b], v[b], 8 + i, env.rays.astype(np.float64), 0.06, 0.6, groups)
            np.testing.assert_allclose(obs[b, i, :6 * K], ref, atol=1e-5)
            sensed += np.count_nonzero(ref)
    assert sensed > 20  # the check saw real readings


# -- seeding, batching, the PettingZoo view ---------------------------------------------------------

def rollout(env, steps, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        act = rng.uniform(-1, 1, (env.n_envs, env.n_agents, 2)).astype(np.float32)
        res = env.step(act)
        out.append((res.obs, res.reward, res.final_obs, res.truncated))
    return out


def test_batched_step_equals_independent_single_env_steps():
    # big discs and many poison so respawns happen; max_steps 15 so auto-resets happen too
    kw = dict(n_agents=3, n_food=4, n_poison=8, radius=0.1, max_steps=15)
    seeds = [11, 12, 13]
    batch = make(n_envs=3, **kw)
    batch.reset(seed=seeds)
    singles = [make(**kw) for _ in seeds]
    for s, single in zip(seeds, singles):
        single.reset(seed=[s])
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(40):
        act = rng.uniform(-1, 1, (3, 3, 2)).astype(np.float32)
        res = batch.step(act)
        hits += res.episode_stats["poison_hits"].sum()
        for b, single in enumerate(singles):
            one = single.step(act[b:b + 1])
            np.testing.assert_array_equal(res.obs[b], one.obs[0])
            np.testing.assert_array_equal(res.reward[b], one.reward[0])
            np.testing.assert_array_equal(res.final_obs[b], one.final_obs[0])
            assert res.truncated[b] == one.truncated[0]
    assert hits > 0


def test_env_zero_of_a_batch_is_the_single_env_of_the_same_seed():
    batch, single = make(n_agents=2, n_food=3, n_poison=3, n_envs=4), make(n_agents=2, n_food=3, n_poison=3)
    np.testing.assert_array_equal(batch.reset(seed=7)[0], single.reset(seed=7)[0])


def test_seeding_is_deterministic():
    a, b = make(n_agents=2, n_food=3, n_poison=3, n_envs=2), make(n_agents=2, n_food=3, n_poison=3, n_envs=2)
    a.reset(seed=1)
    b.reset(seed=1)
    for (oa, ra, _, _), (ob, rb, _, _) in zip(rollout(a, 30, 0), rollout(b, 30, 0)):
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
    assert not np.array_equal(a.reset(seed=1), a.reset(seed=2))
    first = a.reset(seed=1)
    assert not np.array_equal(first, a.reset())  # no seed: the stream goes on


def test_checkpoint_round_trip_continues_exactly():
    kw = dict(n_agents=3, n_food=4, n_poison=8, radius=0.1, max_steps=12, n_envs=2)
    env = make(**kw)
    rollout(env, 9, seed=0)
    saved = env.state_dict()
    assert "_scratch" not in saved and {"state", "_key", "_draws", "t"} <= set(saved)
    expected = rollout(env, 8, seed=1)  # crosses a time limit and has respawns
    other = make(seed=123, **kw)
    other.load_state_dict(saved)
    for (oa, ra, fa, ta), (ob, rb, fb, tb) in zip(expected, rollout(other, 8, seed=1)):
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(fa, fb)


@pytest.mark.parametrize("n_agents", [1, 2, 5])
def test_pettingzoo_parallel_api(n_agents):
    env = make_env("waterworld", n_agents=n_agents, preset="paper")
    parallel_api_test(env, num_cycles=60)
    first, _ = env.reset(seed=4)
    again, _ = env.reset(seed=4)
    for agent in first:
        np.testing.assert_array_equal(first[agent], again[agent])
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8


def test_render_draws_the_discs():
    env = make(n_agents=1, n_food=1, n_poison=1, render_size=100, render_sensors=False)
    scene(env, [(0.2, 0.2)], food=[(0.5, 0.5)], poison=[(0.8, 0.8)])
    frame = env.render(0)
    assert frame.shape == (100, 100, 3) and frame.dtype == np.uint8
    # image rows run downwards: world (x, y) is pixel (row (1 - y) * 100, column x * 100)
    np.testing.assert_array_equal(frame[80, 20], (40, 80, 220))
    np.testing.assert_array_equal(frame[50, 50], (40, 170, 60))
    np.testing.assert_array_equal(frame[20, 80], (210, 50, 50))
    np.testing.assert_array_equal(frame[50, 90], (255, 255, 255))
    assert make(n_agents=2, n_food=1).render(0).shape == (400, 400, 3)


# -- presets, the didactic scene, settings ----------------------------------------------------------

def test_paper_preset_is_the_spec_table():
    spec = get_env_spec("waterworld")
    assert spec.vectorised and "paper" in spec.presets
    env = make_vec_env("waterworld", n_agents=5, preset="paper", n_envs=2, seed=0)
    s = env.settings
    assert (s.n_evaders, s.n_poison, s.n_coop, s.n_sensors) == (5, 5, 5, 10)
    assert (s.radius, s.sensor_range, s.food_reward, s.poison_reward, s.encounter_reward) == (0.06, 0.6, 10, -1, 0.01)
    assert (s.control_penalty, s.action_scale, s.ev_speed, s.poison_speed) == (-0.5, 0.01, 0.01, 0.01)
    assert s.max_steps == 1000
    assert (s.reward, s.capture_rule, s.obstacle) == ("local", "exact", False)
    assert env.reset().shape == (2, 5, 6 * 10 + 2 + 5)


def test_didactic_scene_is_fixed_by_the_scene_not_the_seed():
    a = make_vec_env("waterworld", n_agents=2, preset="didactic", seed=0)
    b = make_vec_env("waterworld", n_agents=2, preset="didactic", seed=99)
    np.testing.assert_array_equal(a.reset(seed=0), b.reset(seed=99))
    np.testing.assert_array_equal(a.state[0:2, :, 0].T, np.float32(DIDACTIC_FOOD + DIDACTIC_PURSUERS))
    assert not a.state[2:4].any()  # targets (and pursuers) at rest
    obs = a.reset()[0]
    # both pursuers sense both food (rays 1 and 4) and each other; the scene is a mirror image
    for i in range(2):
        assert np.count_nonzero(block(obs[i], "food")) == 2
        assert np.count_nonzero(block(obs[i], "ally")) == 1
    mirror = [(5 - k) % K for k in range(K)]  # the ray at 180 deg - angle
    np.testing.assert_allclose(block(obs[1], "food")[mirror], block(obs[0], "food"), atol=1e-6)


def test_didactic_needs_two_agents():
    with pytest.raises(EnvError, match="needs 2 agents, got 3"):
        make_vec_env("waterworld", n_agents=3, preset="didactic")
    with pytest.raises(EnvError, match="n_evaders=2"):
        make_vec_env("waterworld", n_agents=2, scene="didactic")


def test_settings_are_validated():
    with pytest.raises(ConfigError, match="capture_rule"):
        make_vec_env("waterworld", n_agents=2, capture_rule="most")
    with pytest.raises(ConfigError, match="radius"):
        make_vec_env("waterworld", n_agents=2, radius=0)
    env = make_vec_env("waterworld", n_agents=2, n_coop="null", n_evaders="3")
    assert env.n_coop == 2 and env.n_food == 3


# -- the optional obstacle --------------------------------------------------------------------------

def test_obstacle_blocks_pursuers_and_reflects_targets():
    env = make(n_agents=1, n_food=1, obstacle=True)
    rim = 0.2 + 0.06  # obstacle radius + disc radius
    scene(env, [(0.5 - rim - 0.005, 0.5)], pursuer_vel=[(0.01, 0.002)],
          food=[(0.5, 0.5 + rim + 0.004)], food_vel=[(0.0, -0.006)])
    env.step(still(env))
    # the pursuer went 0.005 into the rim: back on it, with its inward (x) velocity removed
    np.testing.assert_allclose(env.state[0:2, 1, 0], [0.5 - rim, 0.502], atol=2e-3)
    assert abs(env.state[2, 1, 0]) < 2e-4 and env.state[3, 1, 0] == pytest.approx(0.002, abs=2e-4)
    # the food crossed into the rim moving down: its velocity is reflected, it is not moved
    np.testing.assert_allclose(env.state[0:2, 0, 0], [0.5, 0.5 + rim - 0.002], atol=1e-6)
    np.testing.assert_allclose(env.state[2:4, 0, 0], [0.0, 0.006], atol=1e-6)


def test_nothing_starts_inside_the_obstacle():
    env = make(n_agents=3, n_food=5, n_poison=5, n_envs=64, obstacle=True)
    env.reset(seed=0)
    x = env.state[0:2]
    dist = np.hypot(x[0] - 0.5, x[1] - 0.5)
    assert dist.min() >= 0.26 - 1e-6


# -- the benchmark's command line -------------------------------------------------------------------

@pytest.mark.parametrize("argv, message", [
    (["--env", "multiwalker", "--agents", "2"], "'multiwalker' is not benchmarked"),
    (["--env", "waterworld", "--agents", "0"], "--agents: got 0, must be >= 1"),
    (["--env", "waterworld", "--agents", "two"], "--agents: got 'two', expected an integer"),
    (["--env", "waterworld", "--agents", "2", "--n-envs", "0"], "--n-envs: got 0"),
    (["--env", "waterworld", "--agents", "2", "--seconds", "0"], "--seconds: got 0.0"),
    (["--agents", "2"], "required: --env"),
])
def test_bench_env_bad_arguments_are_one_line_and_exit_2(argv, message, capsys):
    from fle.cli import main

    assert main(["bench", "env", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_team_statistics_are_step_means_of_the_spread_and_the_crowd_and_a_count_of_solo_touches():
    # three pursuers, n_coop 3: two on food 0 (no capture), the third alone on food 1, then all apart
    env = make(n_agents=3, n_food=2, n_coop=3)
    pursuers = np.array([(0.4, 0.5), (0.6, 0.5), (0.2, 0.25)], np.float32)
    scene(env, pursuers, food=[(0.5, 0.5), (0.2, 0.2)])
    first = env.step(still(env)).episode_stats
    centroid = pursuers.mean(0)
    spread1 = np.linalg.norm(pursuers - centroid, axis=1).mean()
    assert first["captures"][0] == 0 and first["solo_touches"][0] == 1
    assert first["food_crowd"][0] == 2 and first["spread"][0] == pytest.approx(spread1, rel=1e-6)
    # the food moved nowhere (at rest), pursuers far from both: crowd 0 and no touch this step
    env.state[0:2, env.n_food + env.n_poison:, 0] = np.array([(0.9, 0.9), (0.9, 0.7), (0.7, 0.9)], np.float32).T
    second = env.step(still(env)).episode_stats
    spread2 = np.linalg.norm(np.array([(0.9, 0.9), (0.9, 0.7), (0.7, 0.9)]) - [2.5 / 3, 2.5 / 3], axis=1).mean()
    assert second["food_crowd"][0] == pytest.approx(1.0)  # (2 + 0) / 2 steps
    assert second["spread"][0] == pytest.approx((spread1 + spread2) / 2, rel=1e-5)
    assert second["solo_touches"][0] == 1
    # a new episode (set_state, as a reset) counts afresh: every statistic is the first step's again
    scene(env, pursuers, food=[(0.5, 0.5), (0.2, 0.2)])
    again = env.step(still(env)).episode_stats
    assert {k: float(v[0]) for k, v in again.items()} == {k: float(v[0]) for k, v in first.items()}


def test_team_statistics_restart_with_the_episode_at_the_time_limit():
    # two pursuers 0.2 apart on one side, food far: spread 0.1 at every step, crowd 0, no touch
    env = make(n_agents=2, n_food=1, max_steps=2)
    scene(env, [(0.1, 0.1), (0.3, 0.1)], food=[(0.8, 0.8)])
    env.step(still(env))
    res = env.step(still(env))
    assert res.truncated[0] and res.episode_stats["spread"][0] == pytest.approx(0.1, rel=1e-5)
    assert res.episode_stats["food_crowd"][0] == 0 and res.episode_stats["solo_touches"][0] == 0
    # the next episode starts from a random layout: its first step's statistics are its own alone
    start = env.state[0:2, env.n_food:, 0].T.copy()  # pursuers where the reset put them (at rest)
    nxt = env.step(still(env)).episode_stats
    assert nxt["spread"][0] == pytest.approx(np.linalg.norm(start - start.mean(0), axis=1).mean(), rel=1e-5)
    assert env.t[0] == 1
