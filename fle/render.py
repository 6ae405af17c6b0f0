"""``fle render``: a video of a trained team, on any registered environment.

    fle render RUN_DIR --out FILE.gif|FILE.mp4 [--episodes E] [--seed K] [--latent sample|mean|prior]
               [--checkpoint latest|best] [--samples S] [--fps F]

The team acts as ``fle eval`` makes it act (no action noise; FLE samples ``z_g`` from q(z|s)
unless ``--latent mean`` or ``--latent prior``). Episode ``e`` starts from env seed ``K + e``. With ``--samples S`` (FLE only)
S copies of the environment start from that same seed and differ only in their latent samples;
their frames are put side by side, so a frame is S times as wide as the environment's. A copy
whose episode has ended keeps showing its last frame until the slowest copy ends.

Frame ``t`` of an episode shows the state in which the team chooses its ``t``-th action: the
batched environments reset a finished copy inside ``step`` (``fle/envs/base.py``), so the
state after the last action is not drawn. The encoders are imageio's: GIF through Pillow, MP4
(H.264) through imageio-ffmpeg, the ``render`` extra (``pip install -e '.[render]'``). An MP4
needs even frame sides; an odd side is padded with one black row or column.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch

from fle.algos import latent_algos, require_latent
from fle.fields import ConfigError
from fle.envs.registry import get_env_spec
from fle.inspection import load_run
from fle.runs import RunError
from fle.training import make_env
from fle.versions import missing_extra

FORMATS = (".gif", ".mp4")


def check_out(out: str) -> Path:
    """The output file: a known suffix and a folder that exists (checked before any rollout)."""
    path = Path(out)
    if path.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out: '{out}' must end in .gif or .mp4")
    if not path.parent.is_dir():
        raise RunError(f"--out: folder '{path.parent}' does not exist")
    return path


def require_encoder(path: Path):
    """imageio, and for an MP4 its ffmpeg binary: missing ones are one line naming the extra."""
    try:
        import imageio
    except ImportError:
        raise missing_extra("imageio", "render", "fle render") from None
    if path.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg

            imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError):
            raise missing_extra("imageio-ffmpeg", "render", "fle render to .mp4") from None
    return imageio


def rendering_config(cfg):
    """A foreign PettingZoo env draws frames only when built with ``render_mode='rgb_array'``:
    ask for it where its factory takes one (the built-in envs always draw)."""
    spec = get_env_spec(cfg.env)
    if spec.settings is not None and "render_mode" in {f.name for f in dataclasses.fields(spec.settings)}:
        return dataclasses.replace(cfg, env_settings={**cfg.env_settings, "render_mode": "rgb_array"})
    return cfg


def frame_of(env, name: str) -> np.ndarray:
    """Copy 0's ``[H, W, 3]`` uint8 frame; an env that cannot draw one is a bad input."""
    try:
        frame = env.render(0)
    except NotImplementedError:
        frame = None
    if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.shape[2] not in (3, 4):
        raise RunError(f"env '{name}' cannot render: its render() gives no RGB frame")
    return np.ascontiguousarray(frame[..., :3], dtype=np.uint8)


def even(frame: np.ndarray) -> np.ndarray:
    """Pad an odd height or width with one black row or column (H.264's 4:2:0 needs even sides)."""
    h, w = frame.shape[:2]
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)))


def play_episode(learner, cfg, envs: list, seed: int, latent: str, write) -> np.ndarray:
    """One episode of the ``len(envs)`` copies, all reset with ``seed``: ``write`` gets each
    side-by-side frame; returns each copy's team return (sum over agents)."""
    samples = len(envs)
    obs = np.concatenate([env.reset(seed=seed) for env in envs])  # [S, N, obs_dim]
    frames = [frame_of(env, cfg.env) for env in envs]
    done = np.zeros(samples, bool)
    returns = np.zeros(samples)
    while not done.all():
        write(np.concatenate(frames, axis=1))
        act = learner.act(obs, latent=latent)  # one policy call: one z_g sample per copy
        for k, env in enumerate(envs):
            if done[k]:
                continue  # a finished copy keeps its last frame
            res = env.step(act[k:k + 1])
            returns[k] += float(res.reward.sum())
            if res.terminated[0] or res.truncated[0]:
                done[k] = True  # the env has already reset this copy: keep the frame drawn before
            else:
                obs[k] = res.obs[0]
                frames[k] = frame_of(env, cfg.env)
    return returns


def render(run_dir: str, out: str, episodes: int = 1, seed: int = 0, latent: str | None = None,
           checkpoint: str = "latest", samples: int = 1, fps: int = 25, progress: bool = True) -> dict:
    """Write the video; returns what was written (frames, frame size, each episode's returns)."""
    from tqdm import tqdm

    path = check_out(out)
    imageio = require_encoder(path)
    loaded = load_run(run_dir, checkpoint)
    if samples > 1 and loaded.cfg.algo not in latent_algos():
        raise ConfigError(f"--samples: {loaded.cfg.algo} acts deterministically at evaluation, so its samples "
                          f"would be identical; side-by-side latent samples need an {' or '.join(latent_algos())} run")
    if latent:
        require_latent(loaded.cfg.algo, "--latent")
    cfg = rendering_config(loaded.cfg)
    latent = latent or cfg.eval_latent
    envs = [make_env(cfg, 1, seed) for _ in range(samples)]
    envs[0].reset(seed=seed)
    frame_of(envs[0], cfg.env)  # an env that cannot draw fails here, before a file is opened
    if path.suffix.lower() == ".gif":
        # GIF delays are in hundredths of a second; Pillow merges identical consecutive frames
        writer = imageio.get_writer(path, mode="I", duration=1000.0 / fps, loop=0)
    else:
        writer = imageio.get_writer(path, fps=fps, macro_block_size=1)  # H.264; no resizing to 16-pixel blocks
    shapes = []
    bar = tqdm(desc="render", unit="frame", disable=None if progress else True, leave=False)

    def write(frame: np.ndarray) -> None:
        frame = even(frame) if path.suffix.lower() == ".mp4" else frame
        writer.append_data(frame)
        shapes.append(frame.shape)
        bar.update(1)

    try:
        with torch.random.fork_rng(devices=[]), torch.no_grad():
            torch.manual_seed(seed)
            returns = [play_episode(loaded.learner, cfg, envs, seed + e, latent, write).tolist()
                       for e in range(episodes)]
    except KeyboardInterrupt:
        writer.close()
        path.unlink(missing_ok=True)  # half a video is no video
        raise
    finally:
        bar.close()
        writer.close()
        for env in envs:
            env.close()
    return {"path": str(path), "frames": len(shapes), "height": shapes[0][0], "width": shapes[0][1], "returns": returns,
            "env_steps": loaded.env_steps, "algo": loaded.cfg.algo, "fps": fps}


def summary(result: dict) -> str:
    r = np.asarray(result["returns"])  # [episode, sample]
    samples = f" x {r.shape[1]} latent samples" if r.shape[1] > 1 else ""
    return (f"wrote {result['path']}: {result['frames']} frames of {result['width']}x{result['height']} "
            f"({result['frames'] / result['fps']:.1f} s at {result['fps']} fps), {result['algo']} at "
            f"{result['env_steps']} env steps; team return {r.mean():.2f} (min {r.min():.2f}, max {r.max():.2f}) "
            f"over {r.shape[0]} episode{'s' if r.shape[0] != 1 else ''}{samples}")
