"""``fle inspect``: look inside a trained run, as the paper's Section 4.4 does.

    fle inspect heatmap RUN_DIR [--samples 1000] [--seed K] [--bins 40] [--checkpoint latest|best] [--out DIR]
    fle inspect trajectories RUN_DIR [--samples 10] [--steps 200] [--seed K] [--checkpoint latest|best] [--out DIR]
    fle inspect latent RUN_DIR [--checkpoint latest|best] [--out DIR]
    fle inspect modes RUN_DIR [--samples 200] [--seed K] [--checkpoint latest|best] [--out DIR]
    fle inspect tsne RUN_DIR [RUN_DIR ...] [--steps 20] [--episodes 10] [--seed K] [--perplexity 30] [--threads 1]
                     [--out DIR]

- ``heatmap`` (Figure 7): the didactic Waterworld scene in ``samples`` copies, one policy call
  with a fresh latent sample per copy, and a 2-D histogram of each agent's next position; writes
  ``heatmap.png`` and ``heatmap.json`` (the shares of samples in which both agents head for the
  same target, and every action and next position). ``docs/inspection.md`` has the details.
- ``trajectories`` (Figure 6): ``samples`` rollouts of one fixed-seed Waterworld game that differ
  only in their latent samples; writes ``trajectories.png`` and ``trajectories.npz``.
- ``latent``: is an FLE run's latent alive? The diagnostics of ``fle/diagnostics.py`` (z spread,
  state spread, saturation, the commander mean's spread over states) at the checkpoint, and
  their curves with ``explore/action_std`` from metrics.csv; writes ``latent.png`` and
  ``latent.json``.
- ``modes``: Two Cars with several pairs: each pair's mode shares over ``samples`` episodes from
  the fixed start that training's evaluation uses (the pooled shares in metrics.csv mix the
  pairs: pairs that pass different ways look like a split); writes ``modes.json``.
- ``tsne`` (Figure 5): the joint (o_1..o_N, a_1..a_N) tuples of the first ``steps`` steps of
  ``episodes`` episodes, for each run and checkpoint, embedded together in 2-D by t-SNE (needs
  scikit-learn, the ``inspect`` extra); writes ``tsne.png`` and ``tsne.csv``.

Every command loads a run folder's config and checkpoint with the project's own functions and
acts as ``fle eval`` does: FLE samples ``z_g`` (``latent="sample"``), the other algorithms act
deterministically (no action noise). Output goes to ``--out``, by default ``RUN_DIR/inspect/``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from fle.algos import ALGOS
from fle.config import Config
from fle.diagnostics import LATENT_COLUMNS, PROBE_LATENTS, SATURATED, latent_diagnostics
from fle.fields import ArgParser, ConfigError, bounded
from fle.runs import RunError, RunFolder, read_metrics
from fle.envs.registry import get_env_spec, resolve_settings
from fle.envs.two_cars import pair_mode_shares
from fle.training import make_config, make_env, make_probe_states, read_trained

DPI = 90
AGENT_MARKERS = ("o", "s", "^")  # the trajectory plot shows at most this many agents
CHECKPOINT_MARKERS = ("v", "s", "o", "^", "D")  # the paper's Figure 5 uses v, s, o for 0k, 5k, 10k
CHECKPOINTS = ("latest", "best")  # all the trainer keeps (``fle/training.py: train``)


def build_parser() -> ArgParser:
    p = ArgParser(prog="fle inspect", description="Model inspection of trained runs (the paper's Sec. 4.4).")
    sub = p.add_subparsers(dest="what", metavar="{heatmap,trajectories,latent,modes,tsne}", parser_class=ArgParser,
                           required=True)

    h = sub.add_parser("heatmap", help="Figure 7: next positions of both agents in the didactic scene")
    h.add_argument("run_dir")
    h.add_argument("--samples", type=bounded(int, min=1), default=1000, help="latent samples (copies of the scene)")
    h.add_argument("--bins", type=bounded(int, min=1), default=40, help="histogram bins per axis")
    h.add_argument("--any-scene", action="store_true",
                   help="go on with a run that was not trained on the didactic scene (it is asked about a "
                        "scene it never saw)")

    lat = sub.add_parser("latent", help="is the latent alive: z spread, saturation, ... and their curves")
    lat.add_argument("run_dir")

    m = sub.add_parser("modes", help="Two Cars: each pair's mode shares from one fixed start (pairs apart)")
    m.add_argument("run_dir")
    m.add_argument("--samples", type=bounded(int, min=1), default=200, help="episodes (copies of the start)")

    t = sub.add_parser("trajectories", help="Figure 6: rollouts of one fixed-seed game, differing in z_g only")
    t.add_argument("run_dir")
    t.add_argument("--samples", type=bounded(int, min=1), default=10, help="rollouts")
    t.add_argument("--steps", type=bounded(int, min=1), default=200, help="steps per rollout")

    s = sub.add_parser("tsne", help="Figure 5: t-SNE of the first steps' joint (obs, action) tuples")
    s.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    s.add_argument("--steps", type=bounded(int, min=1), default=20, help="first steps of each episode kept")
    s.add_argument("--episodes", type=bounded(int, min=1), default=10, help="episodes per checkpoint")
    s.add_argument("--perplexity", type=bounded(float, min=0.0, min_exclusive=True), default=30.0,
                   help="t-SNE perplexity (scikit-learn's default; lowered below the number of tuples)")
    s.add_argument("--threads", type=bounded(int, min=1), default=1,
                   help="t-SNE's OpenMP threads; more pay off only on an idle multi-core machine")

    for q in (h, t, s, m):
        q.add_argument("--seed", type=bounded(int, min=0), default=0,
                       help="seed of the latent samples (and of the environment, where it has one)")
    for q in (h, t, s, lat, m):
        q.add_argument("--out", help="where to write (default: RUN_DIR/inspect)")
    for q in (h, t, lat, m):
        q.add_argument("--checkpoint", choices=CHECKPOINTS, default="latest")
    return p


# -- loading a run ------------------------------------------------------------------------------
@dataclass
class Loaded:
    run: RunFolder
    cfg: Config
    learner: torch.nn.Module
    checkpoint: str
    env_steps: int

    @property
    def samples_latent(self) -> bool:
        """FLE and FLE w/o sharing draw z_g at every step; the others act deterministically."""
        return self.learner.has_latent


def load_run(run_dir: str, checkpoint: str = "latest") -> Loaded:
    """The run's config and checkpoint through the trainer's own loader. On the CPU whatever
    device the run trained on: inspection is a few small forward passes, and the latent draws
    then repeat exactly on any machine."""
    trained = read_trained(run_dir, checkpoint)
    if trained.cfg.torch_threads:  # as the run trained: small networks are fastest on few threads
        torch.set_num_threads(trained.cfg.torch_threads)
    return Loaded(trained.run, trained.cfg, trained.learner(device=torch.device("cpu")), checkpoint, trained.env_steps)


def require_waterworld(loaded: Loaded, command: str, agents: int | None = None) -> None:
    cfg = loaded.cfg
    if cfg.env != "waterworld":
        raise RunError(f"inspect {command}: '{loaded.run.path}' is a {cfg.env} run; {command} needs a waterworld run")
    if agents is not None and cfg.agents != agents:
        raise RunError(f"inspect {command}: the didactic scene has {agents} agents, "
                       f"'{loaded.run.path}' is a {cfg.agents}-agent run")


def trained_on_didactic(cfg: Config) -> bool:
    return cfg.env_preset == "didactic" or cfg.env_settings.get("scene") == "didactic"


def out_dir(args, run_dir: str) -> Path:
    out = Path(args.out) if args.out else Path(run_dir) / "inspect"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunError(f"--out: cannot create '{out}' ({exc.strerror})") from None
    return out


def positions(env) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Food, poison and pursuer positions of a WaterworldVec, each ``[n_envs, count, 2]``: its
    ``state`` rows 0-1 are x, y of the discs ordered food, poison, pursuers (its docstring)."""
    x = env.state[0:2].transpose(2, 1, 0)
    f, p = env.n_food, env.n_poison
    return x[:, :f].copy(), x[:, f:f + p].copy(), x[:, f + p:].copy()


def pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


# -- heatmap: Figure 7 --------------------------------------------------------------------------
def didactic_env(cfg: Config, n_envs: int):
    """The didactic scene (paper Fig. 7a; ``docs/waterworld.md``) under the run's own Waterworld
    settings: a run trained on random layouts is asked about it as well as one trained on it. The
    scene, not the seed, fixes the layout."""
    scene = {**cfg.env_settings, "scene": "didactic", "n_evaders": 2, "n_poison": 0}
    return make_env(dataclasses.replace(cfg, env_settings=scene), n_envs, seed=0)


def toward_target_1(move: np.ndarray, start: np.ndarray, food: np.ndarray) -> np.ndarray:
    """``[samples, agent]`` bool: which of the two targets each move heads for. ``move``
    ``[samples, agent, 2]``, ``start`` ``[agent, 2]``, ``food`` ``[2, 2]``. The line from an
    agent to the midpoint between the targets separates them; a move on target 1's side of it
    (by the sign of the 2-D cross product) heads for target 1. An agent left of the midpoint that
    moves straight up thus heads for the left target, which the bare sign of the move's
    x-component would not say."""
    to_mid = food.mean(0) - start  # [agent, 2]

    def side(v):  # > 0: v is anticlockwise of the agent-to-midpoint line
        return np.sign(to_mid[..., 0] * v[..., 1] - to_mid[..., 1] * v[..., 0])

    return side(move) == side(food[0] - start)


def heading_shares(to_1: np.ndarray) -> dict[str, float]:
    """Shares of samples in which both agents head for target 1, both for target 2, or they split
    (each way round); ``to_1`` ``[samples, 2 agents]`` from :func:`toward_target_1`."""
    a1, a2 = to_1[:, 0], to_1[:, 1]
    shares = {"both_target_1": float(np.mean(a1 & a2)), "both_target_2": float(np.mean(~a1 & ~a2)),
              "split_agent1_t1_agent2_t2": float(np.mean(a1 & ~a2)),
              "split_agent1_t2_agent2_t1": float(np.mean(~a1 & a2))}
    shares["same_target"] = shares["both_target_1"] + shares["both_target_2"]
    shares["split"] = 1.0 - shares["same_target"]
    return shares


def cos_to_chosen_target(move: np.ndarray, start: np.ndarray, food: np.ndarray, to_1: np.ndarray) -> list[float]:
    """Per agent, the mean cosine between its move and the direction of the target it heads for:
    near 1 when it moves straight there, below 0 when it moves away from it (which the side rule
    alone would still count as a choice of that target)."""
    chosen = np.where(to_1[..., None], food[0], food[1])  # [samples, agent, 2]
    to_target = chosen - start[None]
    cos = np.einsum("sic,sic->si", move, to_target) / (
        np.linalg.norm(move, axis=-1) * np.linalg.norm(to_target, axis=-1) + 1e-12)
    return cos.mean(0).tolist()


def cmd_heatmap(args) -> int:
    loaded = load_run(args.run_dir, args.checkpoint)
    require_waterworld(loaded, "heatmap", agents=2)
    if not trained_on_didactic(loaded.cfg):
        if not args.any_scene:
            raise RunError(f"inspect heatmap: '{loaded.run.path}' was not trained on the didactic scene "
                           f"(env_preset {loaded.cfg.env_preset}); pass --any-scene to ask it anyway")
        print(f"warning: '{loaded.run.path}' was not trained on the didactic scene: it is asked about a scene "
              "it never saw")
    env = didactic_env(loaded.cfg, args.samples)
    obs = env.reset()  # the same observation in every copy
    food, _, start = positions(env)
    torch.manual_seed(args.seed)
    actions = loaded.learner.act(obs)  # one fresh z_g per copy (FLE)
    env.step(actions)  # the env's own step rule: v += action_scale * a, x += v, walls
    _, _, nxt = positions(env)
    move = nxt - start
    to_1 = toward_target_1(move, start[0], food[0])
    shares = heading_shares(to_1)
    cos = cos_to_chosen_target(move, start[0], food[0], to_1)
    distinct = len(np.unique(np.round(actions.reshape(args.samples, -1), 6), axis=0))
    result = {
        "run": str(loaded.run.path), "algo": loaded.cfg.algo, "checkpoint": loaded.checkpoint,
        "env_steps": loaded.env_steps, "samples": args.samples, "seed": args.seed,
        "latent": "z_g sampled per copy" if loaded.samples_latent else "none (deterministic policy)",
        "rule": "an agent heads for the target on the same side of the line from it to the midpoint "
                "between the targets as its move",
        "shares": shares, "cos_to_chosen_target": cos, "distinct_actions": distinct,
        "action_scale": env.settings.action_scale,
        "pursuers": start[0].tolist(), "targets": food[0].tolist(),
        "actions": actions.tolist(), "next_positions": nxt.tolist(),
    }
    out = out_dir(args, args.run_dir)
    (out / "heatmap.json").write_text(json.dumps(result) + "\n", encoding="utf-8")
    plot_heatmap(out / "heatmap.png", loaded, start[0], food[0], nxt, env.settings.action_scale, args.bins, shares)
    env.close()
    print(f"{loaded.cfg.algo} at {loaded.env_steps} env steps, {args.samples} samples, {distinct} distinct: "
          f"both agents head for the same target in {shares['same_target']:.1%} (target 1 "
          f"{shares['both_target_1']:.1%}, target 2 {shares['both_target_2']:.1%}), the agents head for different "
          f"targets in {shares['split']:.1%}; mean cosine of each move to its target {cos[0]:.2f}, {cos[1]:.2f}")
    print(f"wrote {out / 'heatmap.png'} and heatmap.json")
    return 0


def panel_limits(start: np.ndarray, nxt: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper x, y of one agent's panel: the square it can reach in one step from rest
    (``start`` +- ``scale``), widened to hold every sample of ``nxt`` ``[samples, 2]`` (an agent
    already moving, or pushed off a wall, lands outside it), with a 2% margin."""
    lo = np.minimum(start - scale, nxt.min(0))
    hi = np.maximum(start + scale, nxt.max(0))
    pad = 0.02 * (hi - lo)
    return lo - pad, hi + pad


def plot_heatmap(path: Path, loaded: Loaded, start, food, nxt, scale: float, bins: int,
                 shares: dict) -> None:
    """One panel per agent (left agent 1, right agent 2), each the square the agent can reach in
    one step from rest (x +- action_scale per axis), with arrows toward the two targets, which lie
    far outside it (0.4 away against a reach of ~0.01), and the dotted line toward their midpoint
    that separates the moves counted for target 1 from those for target 2."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.4))
    for i, ax in enumerate(axes):
        lo, hi = panel_limits(start[i], nxt[:, i], scale)
        counts, xe, ye = np.histogram2d(nxt[:, i, 0], nxt[:, i, 1], bins=bins, range=[[lo[0], hi[0]], [lo[1], hi[1]]])
        # empty bins stay white so that the cliques of a multi-modal policy stand out
        mesh = ax.pcolormesh(xe, ye, np.ma.masked_equal(counts.T, 0), cmap="turbo", shading="flat")
        fig.colorbar(mesh, ax=ax, label="samples per bin")
        ax.plot(*start[i], "k+", ms=10, label="position now")
        to_mid = (food.mean(0) - start[i]) / np.linalg.norm(food.mean(0) - start[i])
        ax.plot(*np.stack([start[i], start[i] + 2 * scale * to_mid]).T, "k:", lw=1, label="toward the midpoint")
        for k, target in enumerate(food):
            direction = (target - start[i]) / np.linalg.norm(target - start[i])
            ax.annotate("", xy=start[i] + 0.9 * scale * direction, xytext=start[i],
                        arrowprops={"arrowstyle": "->", "color": "green", "lw": 1.5})
            ax.text(*(start[i] + 0.95 * scale * direction), f"target {k + 1}\n({target[0]:.2f}, {target[1]:.2f})",
                    color="green", fontsize=8, ha="center", va="bottom")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_title(f"agent {i + 1}: position at t+1")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    # one legend under both panels, where it hides no sample
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=2, fontsize=8)
    fig.suptitle(f"{loaded.cfg.algo} ({loaded.env_steps} env steps), {len(nxt)} latent samples: both agents head "
                 f"for the same target in {shares['same_target']:.0%} (1: {shares['both_target_1']:.0%}, 2: "
                 f"{shares['both_target_2']:.0%}),\nthe agents head for different targets in {shares['split']:.0%}",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


# -- latent: is it alive? -----------------------------------------------------------------------
EXPLORE_COLUMN = "explore/action_std"


def cmd_latent(args) -> int:
    run = RunFolder(args.run_dir)
    if not run.path.is_dir():
        raise RunError(f"'{run.path}' is not a folder")
    algo = make_config(run.read_config()).algo
    if not ALGOS[algo].cls.has_latent:
        raise RunError(f"inspect latent: '{run.path}' is a {algo} run; latent needs an fle or fle_indep run")
    loaded = load_run(args.run_dir, args.checkpoint)
    now = latent_diagnostics(loaded.learner, make_probe_states(loaded.cfg))
    curves = latent_curves(run)
    out = out_dir(args, args.run_dir)
    result = {"run": str(run.path), "algo": algo, "checkpoint": loaded.checkpoint, "env_steps": loaded.env_steps,
              "probe_latents": PROBE_LATENTS, **now, "curves": curves}
    (out / "latent.json").write_text(json.dumps(result) + "\n", encoding="utf-8")
    plot_latent(out / "latent.png", loaded, curves)
    print(f"{algo} at {loaded.env_steps} env steps ({loaded.checkpoint}): " +
          ", ".join(f"{k.split('/')[1]} {v:.4g}" for k, v in now.items()))
    if not any(curves.values()):
        print("metrics.csv holds no latent diagnostics (a run from before they were logged): no curves")
    print(f"wrote {out / 'latent.png'} and latent.json")
    return 0


def latent_curves(run: RunFolder) -> dict[str, list[list[float]]]:
    """``column -> [[env_steps, value], ...]`` from metrics.csv, rows where the column has a value."""
    rows = read_metrics(run.metrics) if run.metrics.exists() else []
    curves = {}
    for col in (*LATENT_COLUMNS, EXPLORE_COLUMN):
        curves[col] = [[float(r["env_steps"]), float(r[col])] for r in rows if r.get(col) not in (None, "")]
    return curves


def plot_latent(path: Path, loaded: Loaded, curves: dict) -> None:
    """Left: the spreads (action std, with explore/action_std); right: saturation share."""
    plt = pyplot()
    fig, (ax, ax_sat) = plt.subplots(1, 2, figsize=(11, 4.2))
    for col in ("fle/z_spread", "fle/state_spread", "fle/mu_state_std", EXPLORE_COLUMN):
        if curves[col]:
            x, y = np.asarray(curves[col]).T
            ax.plot(x, y, marker="o", ms=3, label=col)
    ax.set_xlabel("env steps")
    ax.set_ylabel("std (actions in [-1, 1]; mu for fle/mu_state_std)")
    ax.set_title("spreads", fontsize=10)
    if curves["fle/saturation"]:
        x, y = np.asarray(curves["fle/saturation"]).T
        ax_sat.plot(x, y, marker="o", ms=3, color="C4")
    ax_sat.set_ylim(0, 1)
    ax_sat.set_xlabel("env steps")
    ax_sat.set_ylabel(f"share of sampled actions with |a| > {SATURATED}")
    ax_sat.set_title("saturation", fontsize=10)
    if ax.lines:
        ax.legend(fontsize=8)
    fig.suptitle(f"{loaded.cfg.algo}, {loaded.cfg.env} N = {loaded.cfg.agents}: latent diagnostics at each "
                 "evaluation", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


# -- trajectories: Figure 6 ---------------------------------------------------------------------
def cmd_trajectories(args) -> int:
    loaded = load_run(args.run_dir, args.checkpoint)
    require_waterworld(loaded, "trajectories")
    n = args.samples
    # every copy gets the same seed, so the copies are one game: they differ only in z_g
    env = make_env(loaded.cfg, n, [args.seed] * n)
    max_steps = env.settings.max_steps
    if args.steps >= max_steps:
        raise ConfigError(f"--steps: got {args.steps}, must be below the run's episode length "
                          f"env.max_steps = {max_steps} (the game resets there)")
    obs = env.reset(seed=[args.seed] * n)
    torch.manual_seed(args.seed)
    food, poison, agents = ([p] for p in positions(env))
    rewards, captures = [], []
    for _ in range(args.steps):
        before = env.captures.copy()
        res = env.step(loaded.learner.act(obs))
        obs = res.obs  # no episode ends before max_steps, checked above
        for trace, now in zip((food, poison, agents), positions(env)):
            trace.append(now)
        rewards.append(res.reward)
        captures.append(env.captures - before)
    env.close()
    data = {"agents": np.stack(agents, 1), "food": np.stack(food, 1), "poison": np.stack(poison, 1),
            "rewards": np.stack(rewards, 1), "captures": np.stack(captures, 1)}  # [sample, step(+1), ...]
    distinct = len(np.unique(np.round(data["agents"].reshape(n, -1), 6), axis=0))
    out = out_dir(args, args.run_dir)
    np.savez(out / "trajectories.npz", **data, seed=args.seed, algo=loaded.cfg.algo, env_steps=loaded.env_steps)
    plot_trajectories(out / "trajectories.png", loaded, data, args.seed, distinct, env.settings.radius)
    total = data["captures"].sum(1)
    print(f"{loaded.cfg.algo} at {loaded.env_steps} env steps: {n} rollouts of {args.steps} steps from env seed "
          f"{args.seed}, {distinct} distinct; captures per rollout {total.mean():.2f} (min {total.min()}, "
          f"max {total.max()})")
    print(f"wrote {out / 'trajectories.png'} and trajectories.npz")
    return 0


def broken_at_jumps(path: np.ndarray, radius: float) -> np.ndarray:
    """``path`` ``[steps, 2]`` with NaN rows inserted where a disc respawned (moved farther than a
    disc's diameter in one step), so that the plot draws no line across the square."""
    jumps = np.flatnonzero(np.linalg.norm(np.diff(path, axis=0), axis=1) > 2 * radius) + 1
    return np.insert(path, jumps, np.nan, axis=0)


def plot_trajectories(path: Path, loaded: Loaded, data: dict, seed: int, distinct: int, radius: float) -> None:
    """Agent paths, one colour per rollout and one marker per agent (the first three agents);
    food and poison paths of the first rollout (later rollouts differ from it after a capture
    respawns a food); a star where a rollout caught a food."""
    from matplotlib.lines import Line2D

    plt = pyplot()
    agents = data["agents"]
    n, steps = agents.shape[0], agents.shape[1] - 1
    shown = min(agents.shape[2], len(AGENT_MARKERS))
    colours = plt.get_cmap("tab10" if n <= 10 else "viridis")(np.linspace(0, 1, n) if n > 10 else np.arange(n))
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    for kind, colour in (("food", "green"), ("poison", "red")):
        for j in range(data[kind].shape[2]):
            p = broken_at_jumps(data[kind][0, :, j], radius)
            ax.plot(p[:, 0], p[:, 1], color=colour, lw=0.8, ls="--", alpha=0.6)
            ax.add_patch(plt.Circle(data[kind][0, 0, j], radius, color=colour, alpha=0.35))
    every = max(1, steps // 8)
    for b in range(n):
        for i in range(shown):
            ax.plot(agents[b, :, i, 0], agents[b, :, i, 1], color=colours[b], lw=1.0, alpha=0.8,
                    marker=AGENT_MARKERS[i], markevery=every, ms=4)
        for t in np.flatnonzero(data["captures"][b]):
            ax.plot(*agents[b, t + 1, :shown].mean(0), "*", color=colours[b], ms=12, mec="k", mew=0.5)
    handles = [Line2D([], [], color="k", marker=AGENT_MARKERS[i], lw=1, ms=5, label=f"agent {i + 1}")
               for i in range(shown)]
    handles += [Line2D([], [], color="green", ls="--", label="food (rollout 1)"),
                Line2D([], [], color="red", ls="--", label="poison (rollout 1)"),
                Line2D([], [], color="grey", marker="*", ls="", ms=10, label="capture")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=len(handles), fontsize=8)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(f"{loaded.cfg.algo} ({loaded.env_steps} env steps): {n} rollouts, env seed {seed}, "
                 f"{steps} steps\n{distinct} distinct (one colour per rollout)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


# -- t-SNE: Figure 5 ----------------------------------------------------------------------------
def first_steps(loaded: Loaded, episodes: int, steps: int, seed: int) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """``[rows, N * (obs_dim + act_dim)]`` joint (o_1..o_N, a_1..a_N) tuples of the first ``steps``
    steps of ``episodes`` episodes (one per env copy), and (episode, step) of each row. An episode
    that ends sooner gives fewer rows (Multi-Walker's often end near step 25 when the package
    falls, the reason the paper looks at the first 20)."""
    env = make_env(loaded.cfg, episodes, seed)
    obs = env.reset(seed=seed)
    torch.manual_seed(seed)
    alive = np.ones(episodes, bool)
    rows, index = [], []
    for t in range(steps):
        act = loaded.learner.act(obs)
        joint = np.concatenate([obs.reshape(episodes, -1), act.reshape(episodes, -1)], 1)
        rows.append(joint[alive])
        index += [(int(e), t) for e in np.flatnonzero(alive)]
        res = env.step(act)
        alive &= ~(res.terminated | res.truncated)  # later rows would belong to the next episode
        obs = res.obs
        if not alive.any():
            break
    env.close()
    return np.concatenate(rows), index


def cmd_tsne(args) -> int:
    try:
        from sklearn.manifold import TSNE
        from threadpoolctl import threadpool_limits  # a dependency of scikit-learn
    except ImportError:
        raise ConfigError("scikit-learn is not installed: pip install 'fle[inspect]'") from None
    checkpoints: list[Loaded] = []
    for run_dir in args.run_dirs:
        latest = load_run(run_dir, "latest")
        checkpoints.append(latest)
        if RunFolder(run_dir).best.exists():
            best = load_run(run_dir, "best")
            if best.env_steps != latest.env_steps:  # else best is the final model again
                checkpoints.append(best)
    first = checkpoints[0].cfg
    for c in checkpoints[1:]:
        if (c.cfg.env, c.cfg.agents, c.cfg.env_preset, c.cfg.env_settings) != \
                (first.env, first.agents, first.env_preset, first.env_settings):
            raise RunError(f"inspect tsne: '{c.run.path}' is another game than '{checkpoints[0].run.path}' "
                           "(env, agents, env_preset or env settings differ): one embedding needs one game")
    from tqdm import tqdm

    features, meta = [], []
    for c in tqdm(checkpoints, desc="rollouts", unit="checkpoint", disable=None, leave=False):  # TTY only
        x, index = first_steps(c, args.episodes, args.steps, args.seed)
        features.append(x)
        meta += [(c, e, t) for e, t in index]
    x = np.concatenate(features)
    # Observations mix distances, speeds, flags and angles on different scales: standardise each
    # feature so that no single one decides the neighbourhoods (constant ones are left at 0).
    std = x.std(0)
    x = (x - x.mean(0)) / np.where(std > 0, std, 1.0)
    if len(x) < 2:
        raise ConfigError("inspect tsne: fewer than 2 tuples to embed: raise --steps or --episodes")
    perplexity = min(args.perplexity, len(x) - 1.0)  # scikit-learn needs perplexity < the number of rows
    # OpenMP threads that busy-wait for a core made a 60-point embedding take 7 s instead of 0.3 s
    # on a loaded 2-core machine, hence one thread unless asked
    if sys.stderr.isatty():
        print(f"embedding {len(x)} tuples with t-SNE ...", file=sys.stderr, flush=True)
    with threadpool_limits(args.threads):
        xy = TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=args.seed).fit_transform(x)
    out = out_dir(args, args.run_dirs[0])
    with open(out / "tsne.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["run", "algo", "checkpoint", "env_steps", "episode", "step", "tsne_x", "tsne_y"])
        for (c, e, t), (px, py) in zip(meta, xy):
            w.writerow([str(c.run.path), c.cfg.algo, c.checkpoint, c.env_steps, e, t, f"{px:.5g}", f"{py:.5g}"])
    plot_tsne(out / "tsne.png", checkpoints, meta, xy, args.steps, args.episodes, perplexity)
    print(f"{len(x)} tuples from {len(checkpoints)} checkpoint(s) of {len(args.run_dirs)} run(s), "
          f"perplexity {perplexity:g}")
    print(f"wrote {out / 'tsne.png'} and tsne.csv")
    return 0


def plot_tsne(path: Path, checkpoints: list[Loaded], meta, xy: np.ndarray, steps: int, episodes: int,
              perplexity: float) -> None:
    """One colour per run, one marker per checkpoint of that run in order of training steps."""
    plt = pyplot()
    runs = list(dict.fromkeys(str(c.run.path) for c in checkpoints))
    fig, ax = plt.subplots(figsize=(7, 6))
    for r, run in enumerate(runs):
        mine = sorted((c for c in checkpoints if str(c.run.path) == run), key=lambda c: c.env_steps)
        for k, c in enumerate(mine):
            rows = [i for i, (m, _, _) in enumerate(meta) if m is c]
            ax.scatter(xy[rows, 0], xy[rows, 1], s=14, color=f"C{r % 10}",
                       marker=CHECKPOINT_MARKERS[k % len(CHECKPOINT_MARKERS)], alpha=0.7,
                       label=f"{c.cfg.algo} ({Path(run).name}), {c.checkpoint} @ {c.env_steps} steps")
    ax.legend(fontsize=8)
    ax.set_xlabel("t-SNE 1")
    ax.set_ylabel("t-SNE 2")
    ax.set_title(f"{checkpoints[0].cfg.env}, N = {checkpoints[0].cfg.agents}: joint (o, a) of the first {steps} "
                 f"steps, {episodes} episodes per checkpoint\n(t-SNE, perplexity {perplexity:g})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def cmd_modes(args) -> int:
    loaded = load_run(args.run_dir, args.checkpoint)
    if loaded.cfg.env != "two_cars":
        raise RunError(f"inspect modes: '{loaded.run.path}' is a {loaded.cfg.env} run; modes needs a two_cars run")
    settings = resolve_settings(get_env_spec("two_cars"), loaded.cfg.agents, loaded.cfg.env_preset,
                                loaded.cfg.env_settings)
    torch.manual_seed(args.seed)
    latent = loaded.cfg.eval_latent
    pairs = pair_mode_shares(lambda o: loaded.learner.act(o, latent=latent), settings, loaded.cfg.agents,
                             args.samples, args.seed)
    result = {"run": str(loaded.run.path), "algo": loaded.cfg.algo, "checkpoint": loaded.checkpoint,
              "env_steps": loaded.env_steps, "samples": args.samples, "seed": args.seed,
              "latent": f"z_g {latent}" if loaded.samples_latent else "none (deterministic policy)",
              "pairs": pairs}
    out = out_dir(args, args.run_dir)
    (out / "modes.json").write_text(json.dumps(result) + "\n", encoding="utf-8")
    print(f"{loaded.cfg.algo} at {loaded.env_steps} env steps, {args.samples} episodes: " + "; ".join(
        f"pair {i} left/left {p['left_left']:.1%}, right/right {p['right_right']:.1%}, collided {p['collided']:.1%}"
        for i, p in enumerate(pairs)))
    print(f"wrote {out / 'modes.json'}")
    return 0


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    return {"heatmap": cmd_heatmap, "trajectories": cmd_trajectories, "latent": cmd_latent,
            "modes": cmd_modes, "tsne": cmd_tsne}[args.what](args)
