"""``fle render``: the video read back with imageio has the frames and the frame size the
rollout implies, FLE's latent samples sit side by side, and every bad input is one line, exit 2."""

import sys

import numpy as np
import pytest
import torch

from conftest import TINY
from fle.cli import main
from fle.envs.registry import env_names, get_env_spec, make_vec_env, resolve_settings
from fle.inspection import load_run
from fle.render import frame_of
from fle.training import make_env

imageio = pytest.importorskip("imageio", reason="fle render needs the render extra (imageio)")
iio = pytest.importorskip("imageio.v3")

EPISODE = 30  # steps per episode of the runs below (a time limit)
SIDE = 64  # Waterworld's frame side


def train(root, env, algo, extra):
    out = root / f"{env}-{algo}"
    assert main(["train", "--env", env, "--agents", "2", "--algo", algo, "--steps", "100", "--out", str(out),
                 *TINY, *extra]) == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("render")
    waterworld = ["--set", f"env.max_steps={EPISODE}", "--set", f"env.render_size={SIDE}"]
    return {"waterworld": train(root, "waterworld", "fle", waterworld),
            "waterworld_maddpg": train(root, "waterworld", "maddpg", waterworld),
            "multiwalker": train(root, "multiwalker", "fle", ["--set", f"env.max_cycles={EPISODE}"])}


def read_gif(path) -> np.ndarray:
    return iio.imread(path, index=None)  # [frames, H, W, 3]


def read_mp4(path) -> tuple[int, tuple[int, int]]:
    """Frame count (decoded, not the header's) and (width, height)."""
    reader = imageio.get_reader(path)
    try:
        return reader.count_frames(), tuple(reader.get_meta_data()["size"])
    finally:
        reader.close()


def episode_lengths(run, episodes: int, seed: int, latent: str = "sample") -> list[int]:
    """Each episode's steps, counted by stepping the run's policy without rendering anything."""
    loaded = load_run(str(run))
    env = make_env(loaded.cfg, 1, seed)
    lengths = []
    with torch.random.fork_rng(devices=[]), torch.no_grad():
        torch.manual_seed(seed)
        for e in range(episodes):
            obs, steps, done = env.reset(seed=seed + e), 0, False
            while not done:
                res = env.step(loaded.learner.act(obs, latent=latent))
                obs, steps, done = res.obs, steps + 1, bool(res.terminated[0] or res.truncated[0])
            lengths.append(steps)
    env.close()
    return lengths


@pytest.mark.smoke
def test_waterworld_gif_has_a_frame_per_step(runs, tmp_path, capsys):
    out = tmp_path / "ww.gif"
    assert main(["render", str(runs["waterworld"]), "--out", str(out), "--episodes", "2", "--no-progress"]) == 0
    frames = read_gif(out)
    assert frames.shape == (2 * EPISODE, SIDE, SIDE, 3)  # a time limit only: every episode EPISODE steps
    assert f"{2 * EPISODE} frames of {SIDE}x{SIDE}" in capsys.readouterr().out
    assert iio.immeta(out)["duration"] == 40  # 25 fps by default


@pytest.mark.smoke
def test_multiwalker_mp4_has_a_frame_per_step(runs, tmp_path):
    out = tmp_path / "mw.mp4"
    assert main(["render", str(runs["multiwalker"]), "--out", str(out), "--episodes", "2", "--seed", "3",
                 "--latent", "mean", "--fps", "20", "--no-progress"]) == 0
    expected = sum(episode_lengths(runs["multiwalker"], 2, 3, "mean"))
    env = make_vec_env("multiwalker", 2, 1, 0)
    env.reset(seed=0)
    height, width = env.render().shape[:2]
    env.close()
    count, size = read_mp4(out)
    assert count == expected and size == (width, height)
    assert 0 < expected <= 2 * EPISODE


def test_fle_samples_side_by_side_start_alike_and_differ(runs, tmp_path):
    out = tmp_path / "samples.gif"
    assert main(["render", str(runs["waterworld"]), "--out", str(out), "--samples", "3", "--no-progress"]) == 0
    frames = read_gif(out)
    assert frames.shape == (EPISODE, SIDE, 3 * SIDE, 3)  # S times as wide
    panels = [frames[:, :, k * SIDE:(k + 1) * SIDE] for k in range(3)]
    assert all(np.array_equal(panels[0][0], p[0]) for p in panels[1:])  # one start
    assert any(not np.array_equal(panels[0][-1], p[-1]) for p in panels[1:])  # different z_g samples


def test_mean_latent_samples_would_coincide(runs, tmp_path):
    """With z_g = mu the S copies are one rollout: the panels are identical in every frame."""
    out = tmp_path / "mean.gif"
    assert main(["render", str(runs["waterworld"]), "--out", str(out), "--samples", "2", "--latent", "mean",
                 "--no-progress"]) == 0
    frames = read_gif(out)
    assert np.array_equal(frames[:, :, :SIDE], frames[:, :, SIDE:])


@pytest.mark.parametrize("env", env_names())
def test_every_registered_env_draws_a_frame(env):
    spec = get_env_spec(env)
    vec = spec.make_vec(resolve_settings(spec, max(2, spec.min_agents), "paper" if "paper" in spec.presets
                                         else "default", {}), max(2, spec.min_agents), 1, 0)
    vec.reset(seed=0)
    frame = frame_of(vec, env)
    vec.close()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0


def bad_input(capsys, argv, message):
    rc = main(["render", *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and err.startswith("error: ") and message in err, err


def test_bad_inputs_are_one_line(runs, tmp_path, capsys):
    run = str(runs["waterworld"])
    bad_input(capsys, [run, "--out", str(tmp_path / "v.avi")], "must end in .gif or .mp4")
    bad_input(capsys, [str(tmp_path / "nothing"), "--out", str(tmp_path / "v.gif")], "is not a folder")
    bad_input(capsys, [run, "--out", str(tmp_path / "no" / "v.gif")], "does not exist")
    bad_input(capsys, [run, "--out", str(tmp_path / "v.gif"), "--episodes", "0"], "--episodes")
    bad_input(capsys, [run, "--out", str(tmp_path / "v.gif"), "--samples", "two"], "--samples")
    bad_input(capsys, [str(runs["waterworld_maddpg"]), "--out", str(tmp_path / "v.gif"), "--samples", "2"],
              "acts deterministically")
    bad_input(capsys, [str(runs["waterworld_maddpg"]), "--out", str(tmp_path / "v.gif"), "--latent", "mean"],
              "error: --latent: this run's algorithm, maddpg, has no latent z_g; --latent applies only to fle")
    assert not (tmp_path / "v.gif").exists()


def test_env_that_cannot_render_is_one_line(runs, tmp_path, capsys, monkeypatch):
    from fle.envs.waterworld import WaterworldVec

    monkeypatch.setattr(WaterworldVec, "render", lambda self, index=0: None)
    bad_input(capsys, [str(runs["waterworld"]), "--out", str(tmp_path / "v.gif")], "cannot render")
    assert not (tmp_path / "v.gif").exists()


@pytest.mark.parametrize("module,package", [("imageio", "imageio"), ("imageio_ffmpeg", "imageio-ffmpeg")])
def test_missing_encoder_names_the_extra(runs, tmp_path, capsys, monkeypatch, module, package):
    monkeypatch.setitem(sys.modules, module, None)  # import fails
    bad_input(capsys, [str(runs["waterworld"]), "--out", str(tmp_path / "v.mp4")],
              f"needs {package}, which is not installed: pip install -e '.[render]'")  # the README's command


def test_ctrl_c_leaves_no_half_video(runs, tmp_path, capsys, monkeypatch):
    import fle.render

    def interrupted(*args):
        args[-1](np.zeros((SIDE, SIDE, 3), np.uint8))  # one frame written, then Ctrl-C
        raise KeyboardInterrupt

    monkeypatch.setattr(fle.render, "play_episode", interrupted)
    out = tmp_path / "v.mp4"
    assert main(["render", str(runs["waterworld"]), "--out", str(out), "--no-progress"]) == 130
    assert not out.exists() and "no video written" in capsys.readouterr().err


def test_third_party_env_renders_through_its_render_mode(tmp_path):
    """A `pettingzoo:` env draws only when built with render_mode='rgb_array'; the run's config
    does not ask for it, fle render does."""
    pytest.importorskip("mpe2", reason="MPE2 (Python 3.11+) is the third-party task of the test extra")
    env = "pettingzoo:mpe2.simple_spread_v4"
    run = tmp_path / "mpe"
    assert main(["train", "--env", env, "--agents", "3", "--algo", "fle", "--steps", "100", "--out", str(run),
                 *TINY, "--set", "env.continuous_actions=true", "--set", f"env.max_cycles={EPISODE}"]) == 0
    out = tmp_path / "mpe.mp4"
    assert main(["render", str(run), "--out", str(out), "--samples", "2", "--no-progress"]) == 0
    vec = make_vec_env(env, 3, 1, 0, continuous_actions=True, render_mode="rgb_array")
    vec.reset(seed=0)
    height, width = vec.render().shape[:2]
    vec.close()
    assert read_mp4(out) == (EPISODE, (2 * width, height))  # MPE2 episodes end at max_cycles only
