"""The VMAS adapter (``vmas:<scenario>``): its contract on Transport, Wheel, Balance and Give Way
(shapes, the PettingZoo API, action scaling, horizon as truncation, VMAS's done as termination,
team statistics, seeding, the checkpoint round trip), settings and bad input, a training run
that evaluates and renders, and the overhead benchmark. Skipped where the ``vmas`` extra is not
installed; the error without it is tested in ``tests/test_cli.py``."""

import io
import json

import numpy as np
import pytest
import torch

vmas = pytest.importorskip("vmas", reason="the vmas extra is not installed (pip install -e '.[vmas]')")

from pettingzoo.test import parallel_api_test  # noqa: E402

from conftest import TINY  # noqa: E402
from fle.cli import main  # noqa: E402
from fle.envs.registry import EnvError, get_env_spec, make_env, make_vec_env  # noqa: E402

# (scenario, agents): the four; Give Way has two agents, fixed.
SCENARIOS = [("transport", 4), ("wheel", 4), ("balance", 3), ("give_way", 2)]
COPIES = 3


def random_actions(rng, env) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, (env.n_envs, env.n_agents, env.act_dim)).astype(np.float32)


def record_vmas_steps(env) -> list:
    """Wrap the VMAS environment's ``step``: each call's actions and infos are appended."""
    calls, step = [], env.env.step

    def recording(actions):
        out = step(actions)
        calls.append({"actions": [a.clone() for a in actions], "infos": out[-1]})
        return out

    env.env.step = recording
    return calls


@pytest.mark.parametrize("scenario, n", SCENARIOS)
def test_batch_shapes_and_dtypes(scenario, n):
    env = make_vec_env(f"vmas:{scenario}", n, n_envs=COPIES, seed=0)
    obs = env.reset(seed=0)
    assert obs.shape == (COPIES, n, env.obs_dim) and obs.dtype == np.float32
    res = env.step(random_actions(np.random.default_rng(0), env))
    assert res.obs.shape == res.final_obs.shape == (COPIES, n, env.obs_dim)
    assert res.reward.shape == (COPIES, n) and res.reward.dtype == np.float32
    assert res.terminated.shape == res.truncated.shape == (COPIES,) and res.terminated.dtype == bool
    assert set(res.episode_stats) == set(env.episode_stat_names)
    assert len(env.agent_ids) == n and env.device == torch.device("cpu")


@pytest.mark.parametrize("scenario, n", SCENARIOS)
def test_pettingzoo_parallel_api(scenario, n):
    env = make_env(f"vmas:{scenario}", n, max_steps=30)
    parallel_api_test(env, num_cycles=70)  # past two episode ends
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    env.close()


@pytest.mark.parametrize("scenario, n", SCENARIOS)
def test_actions_are_scaled_to_each_agents_u_range(scenario, n):
    env = make_vec_env(f"vmas:{scenario}", n, n_envs=COPIES, seed=0)
    env.reset(seed=0)
    calls = record_vmas_steps(env)
    u_range = [torch.as_tensor(a.action.u_range_tensor, dtype=torch.float32) for a in env.env.agents]
    for unit, want in ((1.0, 1.0), (-1.0, -1.0), (0.5, 0.5), (3.0, 1.0)):  # beyond [-1, 1] is clipped
        env.step(np.full((COPIES, n, env.act_dim), unit, np.float32))
        for i, sent in enumerate(calls[-1]["actions"]):
            torch.testing.assert_close(sent, (want * u_range[i]).expand(COPIES, -1))


def test_a_communication_part_is_scaled_to_zero_one():
    # Simple Reference: 2 physical action values in [-1, 1], then 10 communication values in [0, 1]
    env = make_vec_env("vmas:simple_reference", 2, n_envs=1, seed=0)
    env.reset(seed=0)
    calls = record_vmas_steps(env)
    env.step(np.full((1, 2, 12), -1.0, np.float32))
    np.testing.assert_array_equal(calls[-1]["actions"][0].numpy(), [[-1.0, -1.0, *[0.0] * 10]])
    env.step(np.full((1, 2, 12), 1.0, np.float32))
    np.testing.assert_array_equal(calls[-1]["actions"][1].numpy(), [[1.0, 1.0, *[1.0] * 10]])


@pytest.mark.parametrize("scenario, n", SCENARIOS)
def test_the_horizon_is_a_truncation_and_the_batch_restarts(scenario, n):
    env = make_vec_env(f"vmas:{scenario}", n, n_envs=COPIES, seed=0, max_steps=4)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for t in range(1, 5):
        res = env.step(random_actions(rng, env))
        if res.terminated.any():
            pytest.skip(f"{scenario} terminated by chance within 4 random steps")
        assert res.truncated.all() if t == 4 else not res.truncated.any()
    assert not np.array_equal(res.obs, res.final_obs)  # obs is the next episode's first
    assert (env.env.steps == 0).all()


def test_vmas_done_is_a_termination_and_only_that_copy_restarts():
    env = make_vec_env("vmas:transport", 4, n_envs=COPIES, seed=0, max_steps=50)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(random_actions(rng, env))
    env.env.scenario.done = lambda: torch.tensor([False, True, False])  # copy 1 reaches its goal
    res = env.step(random_actions(rng, env))
    np.testing.assert_array_equal(res.terminated, [False, True, False])
    assert not res.truncated.any()
    assert env.env.steps.tolist() == [4, 0, 4]
    assert np.array_equal(res.obs[[0, 2]], res.final_obs[[0, 2]]) and not np.array_equal(res.obs[1], res.final_obs[1])


def test_a_termination_at_the_horizon_is_a_termination():
    env = make_vec_env("vmas:transport", 4, n_envs=2, seed=0, max_steps=2)
    env.reset(seed=0)
    env.step(np.zeros((2, 4, 2), np.float32))
    env.env.scenario.done = lambda: torch.tensor([True, False])
    res = env.step(np.zeros((2, 4, 2), np.float32))
    np.testing.assert_array_equal(res.terminated, [True, False])
    np.testing.assert_array_equal(res.truncated, [False, True])


@pytest.mark.parametrize("scenario, n", [("balance", 3), ("give_way", 2)])
def test_team_statistics_sum_the_agents_mean_info_over_the_episode(scenario, n):
    env = make_vec_env(f"vmas:{scenario}", n, n_envs=COPIES, seed=0, max_steps=3)
    assert env.episode_stat_names  # Balance: pos_rew, ground_rew; Give Way: its reward terms
    env.reset(seed=0)
    calls = record_vmas_steps(env)
    rng = np.random.default_rng(0)
    for _ in range(3):
        res = env.step(random_actions(rng, env))
    assert res.truncated.all()
    for k in env.episode_stat_names:
        want = sum(torch.stack([info[k].reshape(COPIES) for info in c["infos"]]).mean(0) for c in calls)
        np.testing.assert_allclose(res.episode_stats[k], want.numpy(), rtol=1e-5, atol=1e-6)
    after = env.step(random_actions(rng, env))  # a new episode's sums start from zero
    for k in env.episode_stat_names:
        want = torch.stack([info[k].reshape(COPIES) for info in calls[-1]["infos"]]).mean(0)
        np.testing.assert_allclose(after.episode_stats[k], want.numpy(), rtol=1e-5, atol=1e-6)


def test_transport_exposes_no_statistics():
    assert make_vec_env("vmas:transport", 4, n_envs=1, seed=0).episode_stat_names == ()


@pytest.mark.parametrize("scenario, n", SCENARIOS)
def test_seeded_batches_repeat_and_do_not_share_a_stream(scenario, n):
    def rollout(interleave: bool):
        env = make_vec_env(f"vmas:{scenario}", n, n_envs=COPIES, seed=3, max_steps=5)
        other = make_vec_env(f"vmas:{scenario}", n, n_envs=COPIES, seed=9, max_steps=5)
        rng, out = np.random.default_rng(0), [env.reset(seed=3)]
        for _ in range(12):  # two restarts, which draw from the stream
            if interleave:
                other.step(random_actions(rng, other))
                other.reset()
            out.append(env.step(random_actions(np.random.default_rng(len(out)), env)).obs)
        return np.stack(out)

    np.testing.assert_array_equal(rollout(False), rollout(True))


@pytest.mark.parametrize("scenario, n", SCENARIOS)
def test_state_round_trip_continues_bitwise(scenario, n):
    env = make_vec_env(f"vmas:{scenario}", n, n_envs=COPIES, seed=0, max_steps=20)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(13):
        env.step(random_actions(rng, env))
    buf = io.BytesIO()
    torch.save(env.state_dict(), buf)
    buf.seek(0)
    copy = make_vec_env(f"vmas:{scenario}", n, n_envs=COPIES, seed=5, max_steps=20)
    copy.reset(seed=5)
    copy.load_state_dict(torch.load(buf, weights_only=True))  # as checkpoints are read
    for _ in range(30):  # past two horizons, so the restored random stream is used too
        act = random_actions(rng, env)
        a, b = env.step(act), copy.step(act)
        np.testing.assert_array_equal(a.obs, b.obs)
        np.testing.assert_array_equal(a.reward, b.reward)
        np.testing.assert_array_equal(a.truncated, b.truncated)
        for k in env.episode_stat_names:
            np.testing.assert_array_equal(a.episode_stats[k], b.episode_stats[k])


def test_scenario_settings_are_env_settings():
    spec = get_env_spec("vmas:transport")
    env = make_vec_env("vmas:transport", 4, n_envs=1, seed=0, package_mass=5, n_packages=2)
    assert env.env.scenario.package_mass == 5 and len(env.env.scenario.packages) == 2
    assert {"max_steps", "device", "package_mass", "n_packages"} <= set(spec.settings.__dataclass_fields__)
    assert "n_agents" not in spec.settings.__dataclass_fields__  # it is --agents
    assert make_vec_env("vmas:transport", 3, n_envs=1, seed=0).n_agents == 3


@pytest.mark.parametrize("kwargs, message", [
    ({"package_mass": "heavy"}, "env.package_mass: got 'heavy', expected a number"),
    ({"device": "tpu"}, "env.device: got 'tpu', expected auto, cpu, cuda or cuda:N"),
])
def test_bad_settings_name_the_setting(kwargs, message):
    with pytest.raises(EnvError, match=message):
        make_vec_env("vmas:transport", 4, n_envs=1, seed=0, **kwargs)


@pytest.mark.parametrize("argv, message", [
    (["--env", "vmas:transprt", "--agents", "4"], "unknown VMAS scenario 'transprt' (did you mean 'transport'?)"),
    (["--env", "vmas:give_way", "--agents", "3"], "'vmas:give_way' has 2 agents (fixed) but --agents is 3"),
    (["--env", "vmas:transport", "--agents", "4", "--set", "env.package_mas=5"], "unknown setting 'env.package_mas'"),
    (["--env", "vmas:transport", "--agents", "4", "--set", "env.max_steps=0"], "env.max_steps: got 0, must be >= 1"),
    (["--env", "vmas:simple_speaker_listener", "--agents", "2"], "different observation or action sizes"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    out = tmp_path / "run"
    assert main(["train", *argv, "--steps", "10", "--out", str(out), *TINY]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_fle_list_shows_the_scenario_settings(capsys):
    assert main(["list", "--env", "vmas:transport"]) == 0
    out = capsys.readouterr().out
    assert "vmas:<scenario>" in out and "transport" in out
    assert "package_mass (default 50)" in out and "max_steps (default 100)" in out


@pytest.mark.smoke
def test_fle_trains_evaluates_and_renders_transport(tmp_path):
    run = tmp_path / "transport"
    assert main(["train", "--env", "vmas:transport", "--agents", "4", "--algo", "fle", "--steps", "120",
                 "--out", str(run), *TINY, "--set", "env.max_steps=20"]) == 0
    assert main(["eval", str(run), "--episodes", "2"]) == 0
    assert json.loads((run / "run.json").read_text())["status"] == "complete"
    iio = pytest.importorskip("imageio.v3", reason="fle render needs the render extra (imageio)")
    gif = tmp_path / "transport.gif"
    assert main(["render", str(run), "--out", str(gif), "--no-progress"]) == 0
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] == 20 and frames.shape[-1] == 3  # one episode of the horizon


def test_bench_env_times_the_adapter_against_vmas(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "env", "--env", "vmas:balance", "--agents", "2", "--n-envs", "8", "--seconds", "0.2",
                 "--json", str(out)]) == 0
    assert "adapter/direct" in capsys.readouterr().out
    row = json.loads(out.read_text())["results"][0]
    assert row["adapter_over_direct"] > 0 and len(row["slices"]["adapter"]) == len(row["slices"]["direct"])
