"""The Multi-Walker adapter and the PettingZoo batch: API, time limit as truncation, one-hot id,
exact state restore, and worker processes that change nothing but speed."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from fle.config import build_config
from fle.envs.registry import EnvError, make_env, make_vec_env
from fle.training import make_env as make_train_env


def test_parallel_api_and_one_hot_id():
    env = make_env("multiwalker", 3, preset="paper")
    parallel_api_test(env, num_cycles=200)
    obs, _ = env.reset(seed=0)
    assert env.observation_space("walker_1").shape == (34,)
    assert np.array_equal(obs["walker_1"][-3:], [0, 1, 0])


def test_time_limit_is_a_truncation_not_a_termination():
    env = make_env("multiwalker", 2, preset="paper", max_cycles=5)
    env.reset(seed=0)
    for t in range(5):
        _, _, term, trunc, _ = env.step({a: np.zeros(4, np.float32) for a in env.agents})
    assert t == 4 and all(trunc.values()) and not any(term.values())


def test_fall_is_a_termination_with_the_paper_penalties():
    vec = make_vec_env("multiwalker", 2, n_envs=1, seed=0, preset="paper")
    vec.reset(seed=0)
    for _ in range(300):  # full random flailing topples a walker well before the time limit
        res = vec.step(np.ones((1, 2, 4), np.float32) * np.array([1, -1, 1, -1], np.float32))
        if res.terminated[0] or res.truncated[0]:
            break
    assert res.terminated[0] and not res.truncated[0]
    assert res.reward.min() <= -100.0  # terminate_reward -100 (and fall_reward -100 for the faller)


def test_paper_preset_follows_the_spec():
    from fle.envs.multiwalker import paper_preset

    p = paper_preset(2)
    assert p["shared_reward"] is False and p["fall_reward"] == -100.0 and p["terminate_reward"] == -100.0
    assert p["agent_id"] is True and p["terrain_length"] == int(700 * 2 / 8)
    # the first author's reward (config_walker.yaml, envs/multi_walker.py)
    assert p["forward_reward"] == 10.0 and p["progress_reward"] == 1.0 and p["fall_penalty"] == "faller"
    assert p["remove_on_fall"] is False


def _bodies(sim):
    """Each walker's hull x and angle and the package's x, read from the Box2D bodies."""
    return (np.array([w.hull.position.x for w in sim.walkers]), np.array([w.hull.angle for w in sim.walkers]),
            sim.package.position.x)


@pytest.mark.parametrize("seed,ends_in", [(0, "fall"), (24, "drop")])
def test_paper_preset_reward_is_the_authors_computed_by_hand(seed, ends_in):
    # The first author's envs/multi_walker.py, step(): each walker's own 130 * x / SCALE minus
    # 5 * |hull angle|, as a difference per step; plus forward_reward * 130 * package x / SCALE,
    # as a difference, to every walker; fall_reward to the walker that fell only; drop_reward
    # (our terminate_reward) to every walker when the package drops. SCALE = 30.
    env = make_env("multiwalker", 2, preset="paper")
    env.reset(seed=seed)
    sim = env.unwrapped.env
    rng = np.random.default_rng(seed)
    for _ in range(300):
        x0, angle0, package0 = _bodies(sim)
        _, rew, term, trunc, _ = env.step({a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents})
        x1, angle1, package1 = _bodies(sim)
        fell = np.asarray(sim.fallen_walkers, bool)
        dropped = sim.game_over or package1 < 0
        by_hand = (130 * (x1 - x0) / 30 - 5 * (np.abs(angle1) - np.abs(angle0))
                   + 10.0 * 130 * (package1 - package0) / 30 - 100.0 * fell - 100.0 * dropped)
        got = np.array([rew["walker_0"], rew["walker_1"]])
        np.testing.assert_allclose(got, by_hand, rtol=0, atol=1e-9)
        if any(term.values()) or any(trunc.values()):
            break
    assert any(term.values())
    if ends_in == "fall":  # one walker fell: it alone pays, the other's reward is its progress
        assert fell.sum() == 1 and not dropped and got[~fell][0] > -10 and got[fell][0] < -90
    else:  # the package dropped, nobody fell: every walker pays
        assert dropped and not fell.any() and (got < -90).all()


def test_default_settings_give_pettingzoos_reward_unchanged():
    import warnings

    from fle.envs.multiwalker import MultiWalkerVec, _multiwalker_module
    from fle.envs.registry import get_env_spec, resolve_settings

    s = resolve_settings(get_env_spec("multiwalker"), 2, "default", {})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        raw = _multiwalker_module().parallel_env(n_walkers=2)  # PettingZoo's own defaults
    ours = make_env("multiwalker", 2)
    assert ours.reward_terms is None
    vec = MultiWalkerVec(s, 2, 1, 0)
    vec.reset(seed=0)
    episode_seed = int(vec._episode_seed[0])  # the batch draws its copy's episode seed
    raw.reset(seed=episode_seed)
    ours.reset(seed=episode_seed)
    rng = np.random.default_rng(5)
    for t in range(300):
        act = {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in raw.agents}
        _, r_raw, te, tr, _ = raw.step(act)
        _, r_ours, _, _, _ = ours.step(act)
        r_vec = vec.step(np.stack([act[a] for a in vec.possible_agents])[None]).reward[0]
        assert r_ours == {a: float(r) for a, r in r_raw.items()}
        assert np.array_equal(r_vec, np.array([r_raw[a] for a in vec.possible_agents], np.float32))
        if any(te.values()) or any(tr.values()):
            break
    assert any(te.values()) and min(r_raw.values()) <= -100  # a fall, PettingZoo's team penalty


def test_reward_settings_are_checked():
    from fle.fields import ConfigError

    with pytest.raises(EnvError, match="remove_on_fall=false"):
        make_env("multiwalker", 2, progress_reward=1.0)
    with pytest.raises(ConfigError, match="env.fall_penalty"):
        make_env("multiwalker", 2, fall_penalty="walker")
    with pytest.raises(ConfigError, match="env.progress_reward"):
        make_env("multiwalker", 2, progress_reward=-1.0, remove_on_fall=False)


def test_degenerate_terrain_is_refused():
    with pytest.raises(EnvError, match="degenerate"):
        make_env("multiwalker", 2, terrain_length=20)


def rollout(vec, steps, seed=0, stats=False):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        r = vec.step(rng.uniform(-1, 1, (vec.n_envs, vec.n_agents, vec.act_dim)).astype(np.float32))
        out.append((r.obs.copy(), r.reward.copy(), r.terminated.copy(), r.truncated.copy())
                   + ((np.stack([r.episode_stats[k] for k in ("course", "fell", "dropped")]),) if stats else ()))
    return out


@pytest.mark.parametrize("max_cycles", [300, 25])
def test_episode_stats_say_how_far_the_package_went_and_how_the_episode_ended(max_cycles):
    """``course`` by hand: the package's x at the episode's last step, from PettingZoo's start
    (the mean of the walkers' start x: 20 / 2 terrain steps of 14 / 30 plus each walker's
    separation) to its finish line ((terrain_length - 10) terrain steps); ``fell`` and ``dropped``
    from the simulation at that step."""
    vec = make_vec_env("multiwalker", 2, n_envs=1, seed=2, preset="paper", max_cycles=max_cycles)
    vec.reset(seed=2)
    sim, seen = vec._sims[0], []
    step_one = vec._step_one

    def spy(k, action):
        out = step_one(k, action)
        seen.append((sim.package.position.x, any(sim.fallen_walkers), sim.game_over or sim.package.position.x < 0))
        return out

    vec._step_one = spy
    step, sep = 14 / 30, 10  # TERRAIN_STEP, WALKER_SEPERATION (in terrain steps)
    start = np.mean([step * 20 / 2 + sep * i * step for i in range(2)])
    finish = (sim.terrain_length - 10) * step
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(400):
        r = vec.step(rng.uniform(-1, 1, (1, 2, vec.act_dim)).astype(np.float32))
        if r.terminated[0] or r.truncated[0]:
            x, fell, dropped = seen[-1]
            assert r.episode_stats["course"][0] == pytest.approx((x - start) / (finish - start), rel=1e-5)
            assert (r.episode_stats["fell"][0], r.episode_stats["dropped"][0]) == (float(fell), float(dropped))
            # a truncation is the time limit: nobody fell and the package is up
            assert not r.truncated[0] or (not fell and not dropped)
            assert r.terminated[0] or max_cycles == 25
            ends += 1
    assert ends >= 2


def test_state_dict_rebuilds_the_batch_exactly():
    a = make_vec_env("multiwalker", 2, n_envs=2, seed=4, preset="paper", max_cycles=40)
    a.reset(seed=4)
    rollout(a, 55)
    state = a.state_dict()
    b = make_vec_env("multiwalker", 2, n_envs=2, seed=99, preset="paper", max_cycles=40)
    b.reset(seed=99)
    b.load_state_dict(state)
    for (oa, ra, ta, ua), (ob, rb, tb, ub) in zip(rollout(a, 30, 1), rollout(b, 30, 1)):
        assert np.array_equal(oa, ob) and np.array_equal(ra, rb) and np.array_equal(ua, ub)


def test_worker_processes_give_the_same_batch():
    cfg = build_config({"env": "multiwalker", "agents": 2, "env.max_cycles": 30})
    local, workers = make_train_env(cfg, 3, 7, workers=0), make_train_env(cfg, 3, 7, workers=2)
    try:
        assert np.array_equal(local.reset(seed=7), workers.reset(seed=7))
        for x, y in zip(rollout(local, 45, stats=True), rollout(workers, 45, stats=True)):
            for u, v in zip(x, y):
                assert np.array_equal(u, v)
        state = workers.state_dict()
        local.load_state_dict(state)
        assert np.array_equal(rollout(local, 5, 2)[-1][0], rollout(workers, 5, 2)[-1][0])
    finally:
        local.close()
        workers.close()


@pytest.mark.parametrize("preset,over", [
    ("paper", {"max_cycles": 40}),                      # local rewards, agent id, time limits
    ("paper", {}),                                      # the author's reward through falls
    ("default", {"progress_reward": 1.0, "fall_penalty": "faller", "remove_on_fall": False}),  # shared
    ("default", {"max_cycles": 60}),                    # shared reward, falls with -10 extra
    ("default", {"terminate_on_fall": False, "max_cycles": 50}),  # a fallen walker is removed
])
def test_direct_simulation_path_equals_the_parallel_env_path(preset, over):
    # MultiWalkerVec steps PettingZoo's simulation object directly; PettingZooVec goes through
    # the ParallelEnv. Same seeds and actions must give the same episodes, bit for bit.
    from fle.envs.multiwalker import MultiWalkerVec, make_multiwalker
    from fle.envs.pettingzoo_adapter import PettingZooVec
    from fle.envs.registry import get_env_spec, resolve_settings

    spec = get_env_spec("multiwalker")
    s = resolve_settings(spec, 3, preset, over)
    fast = MultiWalkerVec(s, 3, 3, 7)
    slow = PettingZooVec(lambda: make_multiwalker(s, 3), 3, 7)
    assert np.array_equal(fast.reset(seed=7), slow.reset(seed=7))
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(400):
        act = np.clip(rng.normal(0, 1.2, (3, 3, 4)), -1, 1).astype(np.float32)
        a, b = fast.step(act), slow.step(act)
        for field in ("obs", "reward", "terminated", "truncated", "final_obs"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
        ends += int(a.terminated.sum() + a.truncated.sum())
    assert ends > 5  # episode ends (falls and time limits) were crossed


# -- PettingZoo releases: v10 (1.28) reports the time limit as a truncation, v9 as a termination --
def test_release_decides_whether_the_time_limit_is_rewritten():
    from fle.envs.multiwalker import multiwalker_release

    assert multiwalker_release("multiwalker_v9").reports_time_limit_as_truncation is False
    assert multiwalker_release("multiwalker_v10").reports_time_limit_as_truncation is True
    installed = multiwalker_release()
    assert installed.name in ("multiwalker_v9", "multiwalker_v10")


class _FakeMultiWalker:
    """What each release's ParallelEnv returns on its last step, for the release not installed:
    ``release`` 9 reports the time limit as a termination of every walker, 10 as a truncation;
    ``fall`` ends the first walker's own episode on that step."""

    possible_agents = agents = ["walker_0", "walker_1"]

    def __init__(self, release: int, fall: bool, at_limit: bool = True):
        class Sim:
            max_cycles, frames = 5, 5 if at_limit else 3
            last_dones = [fall, False]

        self.sim = Sim()
        self.release, self.fall, self.at_limit = release, fall, at_limit
        self.unwrapped = self
        self.env = self.sim
        self.agent_name_mapping = {"walker_0": 0, "walker_1": 1}

    def observation_space(self, agent):
        from gymnasium import spaces

        return spaces.Box(-1, 1, (3,), np.float32)

    def action_space(self, agent):
        from gymnasium import spaces

        return spaces.Box(-1, 1, (4,), np.float32)

    def step(self, actions):
        natural = {"walker_0": self.fall, "walker_1": False}
        if self.at_limit and self.release == 9:
            term, trunc = {a: True for a in natural}, {a: False for a in natural}
        else:
            term, trunc = natural, {a: self.at_limit for a in natural}
        obs = {a: np.zeros(3, np.float32) for a in natural}
        return obs, {a: 0.0 for a in natural}, term, trunc, {a: {} for a in natural}


@pytest.mark.parametrize("release", [9, 10])
@pytest.mark.parametrize("fall,at_limit,ends_as", [
    (False, True, "truncation"),    # the time limit alone
    (True, True, "termination"),    # a fall on the time limit's step
    (True, False, "termination"),   # a fall before it
    (False, False, "running"),
])
def test_each_release_gives_time_limit_truncation_and_fall_termination(release, fall, at_limit, ends_as):
    from fle.envs.multiwalker import MultiWalkerAdapter, multiwalker_release

    fix = not multiwalker_release(f"multiwalker_v{release}").reports_time_limit_as_truncation
    env = MultiWalkerAdapter(_FakeMultiWalker(release, fall, at_limit), agent_id=False, fix_time_limit=fix)
    _, _, term, trunc, _ = env.step({a: np.zeros(4, np.float32) for a in env.possible_agents})
    got = "termination" if any(term.values()) else "truncation" if any(trunc.values()) else "running"
    assert got == ends_as
    if ends_as == "truncation":
        assert all(trunc.values())


def test_release_is_recorded_in_the_run_config(tmp_path):
    import yaml

    from fle.cli import main
    from fle.envs.multiwalker import multiwalker_release
    from conftest import TINY

    out = tmp_path / "run"
    assert main(["train", "--env", "multiwalker", "--agents", "2", "--algo", "maddpg", "--steps", "40",
                 "--out", str(out), *TINY, "--set", "env.max_cycles=20"]) == 0
    versions = yaml.safe_load((out / "config.yaml").read_text())["versions"]
    assert versions["env_release"].endswith(multiwalker_release().name)
    assert versions["pettingzoo"] in versions["env_release"]
