"""``fle probe``: can an exploration scheme find the reward at all, before any training?

A zero policy or an untrained learner acts under one exploration scheme for E episodes (the
first episode of each of E env copies, as an evaluation runs them), and the probe reports, per
episode, the env's own task statistics (Waterworld's joint captures, Turnplate's turns, Two Cars'
passes, ...), the team's return, and what the exploration looks like in action space:

- ``action_std``: the std over the episode's steps of what exploration adds to the policy's
  action (``d = a - a_policy``: the clipped OU noise; for FLE the action at the sampled z_g minus
  the action at z_g = mu), per agent and action dimension, then averaged;
- ``corr``: the Pearson correlation over the episode's steps of ``d_i`` and ``d_j`` for the same
  action dimension, averaged over agent pairs i < j and dimensions: 1 when the team moves as one,
  0 when each agent explores alone;
- ``act_std`` and ``act_corr``: the same of the whole action taken (policy plus exploration,
  clipped to the action box): whether the team moves together once the policy's own actions are
  counted (a shared push can be drowned by agent-specific actions);
- ``act_gap``: the agents' mean distance of their episode-mean action from the team's mean
  action. A correlation subtracts each agent's mean, so agents that fluctuate together while
  each holds its own course show a high ``act_corr`` and a large ``act_gap``;
- ``act_sat``: the share of the policy's own action components (before exploration) at the edge
  of the box, ``|a_policy| > 0.99``: a trained deterministic policy pinned to its bounds drives
  each agent to a wall or a corner whatever the exploration adds.

Schemes: ``ou``, a zero policy plus the OU noise of the DDPG baselines (``ou_theta``, ``ou_sigma``,
``ou_corr``; ``--rho`` sets ``ou_corr``: 0 independent, 1 broadcast); ``algo``, an untrained
learner of ``--algo`` with its own exploration at initialisation (any ``--set``); ``none``, a zero
policy without exploration (the floor). ``--offset G`` gives the zero policy of ``ou`` and ``none``
a constant action per agent instead, drawn once per episode from N(0, G^2) per component: how
much agent-specific bias, the kind a learning policy acquires, a shared push tolerates (in
Waterworld an action is an acceleration, so a constant difference between two agents' actions
parts them quadratically in time).

``--run RUN_DIR`` probes a trained learner instead: the run's env, team and algorithm, its
checkpoint's weights (``--checkpoint latest|best``), and its own exploration as training left it
(an annealed OU sigma at the run's clock; a fresh process per copy, as an evaluation draws one):
what a design explores *after* training, beside what it explored at step 0. With ``--explore
none`` the trained policy acts alone (FLE at z_g = mu), on the same episodes: what the policy
does to the team without its exploration."""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass

import numpy as np
import torch

from fle.algos import latent_algos
from fle.algos.exploration import OUNoise
from fle.config import Config
from fle.fields import ArgParser, ConfigError, bounded, parse_sets
from fle.training import Trained, make_config, make_env, make_learner, read_trained, resolve_device, seed_everything

SCHEMES = ("ou", "algo", "none")
SATURATED = 0.99  # |a_policy| beyond which a tanh output counts as at the box's edge (tanh' < 0.02)


class PerturbationStats:
    """Running sums, per env copy, of the exploration's additions ``d`` ``[n_envs, N, A]``: the
    ``action_std`` and cross-agent ``corr`` of each copy's episode (module docstring)."""

    def __init__(self, n_envs: int, n_agents: int, act_dim: int):
        self.count = np.zeros(n_envs)
        self.s1 = np.zeros((n_envs, n_agents, act_dim))
        self.s2 = np.zeros((n_envs, n_agents, act_dim))
        self.cross = np.zeros((n_envs, n_agents, n_agents, act_dim))  # sum over steps of d_i * d_j

    def add(self, d: np.ndarray, live: np.ndarray) -> None:
        d = np.where(live[:, None, None], d, 0.0).astype(np.float64)
        self.count += live
        self.s1 += d
        self.s2 += d * d
        self.cross += d[:, :, None, :] * d[:, None, :, :]

    def _n(self) -> np.ndarray:
        """``[n_envs, 1, 1]``: the steps summed, at least 1 (a copy that never ran divides by 1)."""
        return np.maximum(self.count, 1)[:, None, None]

    def mean(self) -> np.ndarray:
        """``[n_envs, N, A]``: each copy's mean addition per agent and action component."""
        return self.s1 / self._n()

    def action_std(self) -> np.ndarray:
        """``[n_envs]``"""
        var = self.s2 / self._n() - self.mean() ** 2
        return np.sqrt(np.maximum(var, 0.0)).mean((1, 2))

    def mean_gap(self) -> np.ndarray:
        """``[n_envs]``: the Euclidean distance of each agent's episode-mean addition from the
        team's mean, averaged over agents: what a correlation, blind to constant offsets, does not see."""
        m = self.mean()
        return np.linalg.norm(m - m.mean(1, keepdims=True), axis=2).mean(1)

    def cov(self) -> np.ndarray:
        """``[n_envs, N, N, A]``: each copy's covariance of the agents' additions, per action component."""
        m = self.mean()
        return self.cross / self._n()[..., None] - m[:, :, None, :] * m[:, None, :, :]

    def corr(self) -> np.ndarray:
        """``[n_envs]``, NaN for one agent or where no two agents' additions vary."""
        n_agents = self.s1.shape[1]
        cov = self.cov()                                                                 # [n_envs, N, N, A]
        var = np.diagonal(cov, axis1=1, axis2=2).transpose(0, 2, 1)                    # [n_envs, N, A]
        denom = np.sqrt(np.maximum(var[:, :, None, :] * var[:, None, :, :], 0.0))
        iu = np.triu_indices(n_agents, 1)
        pairs_cov, pairs_denom = cov[:, iu[0], iu[1]], denom[:, iu[0], iu[1]]  # [n_envs, pairs, A]
        valid = pairs_denom > 1e-12  # a component that does not vary has no correlation
        r = np.where(valid, pairs_cov / np.where(valid, pairs_denom, 1.0), 0.0)
        k = valid.sum((1, 2))
        return np.where(k > 0, r.sum((1, 2)) / np.maximum(k, 1), math.nan)


@dataclass
class ZeroPolicy:
    """A policy that always outputs 0, explored by OU noise (``ou``) or not at all (``none``):
    what exploration alone finds. ``base``: a constant action per copy and agent instead of 0
    (``--offset``)."""

    noise: OUNoise | None
    base: np.ndarray  # [n_envs, N, A]

    def explore(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.noise is None:
            return self.base, self.base
        return np.clip(self.base + self.noise.sample(), -1.0, 1.0), self.base


def probe(cfg: Config, scheme: str, episodes: int, seed: int, trained: Trained | None = None,
          offset: float = 0.0) -> dict:
    """Run the probe; returns ``{"episodes": [per-episode rows], "summary": {name: [mean, se]}}``.
    ``trained``: a run's checkpoint (``fle.training.read_trained``) whose learner scheme ``algo``
    probes under its exploration and scheme ``none`` without (FLE at z_g = mu), built for ``cfg``
    (the run's own config, or one that differs in its exploration only). ``offset``: the zero
    policy's per-agent constant action, N(0, offset^2) per component (schemes ``ou`` and ``none``)."""
    if scheme not in SCHEMES:
        raise ConfigError(f"--explore: got {scheme!r}, expected one of {', '.join(SCHEMES)}")
    rng = seed_everything(seed)
    env = make_env(cfg, episodes, seed)
    try:
        if scheme == "algo":
            # built after the seeding, trained or not, so that the draws follow in one order
            learner = (make_learner(cfg, env, resolve_device(cfg.device)) if trained is None
                       else trained.replace(cfg=cfg).learner(env))
            learner.start_exploring(episodes, rng)
            if trained is not None and hasattr(learner.noise, "steps"):
                learner.noise.steps = int(trained.state.get("noise", {}).get("steps", 0))  # the annealing's clock

            @torch.no_grad()
            def explore(obs):
                return learner.explore(torch.as_tensor(obs, dtype=torch.float32, device=learner.device))
        elif trained is not None:  # "none" on a trained run: its policy alone (FLE: z_g = mu)
            learner = trained.replace(cfg=cfg).learner(env)

            @torch.no_grad()
            def explore(obs):
                act = learner.act(obs, latent="mean")
                return act, act
        else:
            noise = OUNoise((episodes, env.n_agents, env.act_dim), cfg.ou_theta, cfg.ou_sigma, rng,
                            corr=cfg.ou_corr) if scheme == "ou" else None
            shape = (episodes, env.n_agents, env.act_dim)
            # drawn after the noise's own state, from the same stream: offset 0 leaves the draws as before
            base = (np.clip(offset * rng.standard_normal(shape), -1.0, 1.0).astype(np.float32) if offset
                    else np.zeros(shape, np.float32))
            explore = ZeroPolicy(noise, base).explore
        rows = rollout(env, explore, episodes, seed)
    finally:
        env.close()
    return {"episodes": rows, "summary": summarise(rows)}


def rollout(env, explore, episodes: int, seed: int) -> list[dict]:
    """The first episode of every copy under ``explore(obs) -> (action, policy's action)``."""
    stats = PerturbationStats(episodes, env.n_agents, env.act_dim)
    taken = PerturbationStats(episodes, env.n_agents, env.act_dim)  # the whole action, as the env clips it
    ep_return = np.zeros(episodes)
    saturated = np.zeros(episodes)  # summed over steps: the share of the policy's components at the box
    task = {k: np.zeros(episodes) for k in env.episode_stat_names}
    finished = np.zeros(episodes, bool)
    obs = env.reset(seed=seed)
    while not finished.all():
        act, base = explore(obs)
        live = ~finished
        stats.add(np.asarray(act) - np.asarray(base), live)
        taken.add(np.clip(act, -1.0, 1.0), live)
        saturated += np.where(live, (np.abs(np.asarray(base)) > SATURATED).mean((1, 2)), 0.0)
        res = env.step(np.ascontiguousarray(act, np.float32))
        ep_return += np.where(live, res.reward.sum(1), 0.0)
        done = (res.terminated | res.truncated) & live
        for k in task:
            task[k][done] = np.asarray(res.episode_stats[k])[done]
        finished |= done
        obs = res.obs
    std, corr = stats.action_std(), stats.corr()
    act_std, act_corr = taken.action_std(), taken.corr()
    act_gap = taken.mean_gap()
    return [{"episode": e, "steps": int(stats.count[e]), "return": float(ep_return[e]),
             **{k: float(v[e]) for k, v in task.items()},
             "action_std": float(std[e]), "corr": float(corr[e]),
             "act_std": float(act_std[e]), "act_corr": float(act_corr[e]), "act_gap": float(act_gap[e]),
             "act_sat": float(saturated[e] / max(stats.count[e], 1))}
            for e in range(episodes)]


def summarise(rows: list[dict]) -> dict[str, list[float]]:
    """Mean and standard error over episodes of every number in ``rows`` (NaNs left out)."""
    out = {}
    for key in rows[0]:
        if key == "episode":
            continue
        v = np.array([r[key] for r in rows], float)
        v = v[~np.isnan(v)]
        mean = float(v.mean()) if len(v) else math.nan
        se = float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
        out[key] = [mean, se]
    return out


def fmt(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.4g}"


def build_parser() -> ArgParser:
    p = ArgParser(prog="fle probe", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("env", nargs="?", help="environment (see `fle list`) or pettingzoo:<module path>")
    p.add_argument("--run", metavar="RUN_DIR", help="probe this run's trained learner (its env, team, algorithm "
                   "and config) under its own exploration, or with --explore none its policy alone")
    p.add_argument("--checkpoint", choices=["latest", "best"], default="latest", help="with --run (default latest)")
    p.add_argument("--agents", type=bounded(int, min=1), help="number of agents (default 2)")
    p.add_argument("--explore", help=f"scheme: {', '.join(SCHEMES)} (default ou; with --run algo, the default, "
                   "or none)")
    p.add_argument("--rho", type=str, help="ou: the noise's correlation across agents in [0, 1] (ou_corr; "
                   "0 independent, 1 broadcast; default the config's, 0)")
    p.add_argument("--offset", type=bounded(float, min=0.0), default=0.0, metavar="G",
                   help="ou, none: the zero policy's constant action per agent, N(0, G^2) per component, drawn "
                        "once per episode (default 0)")
    p.add_argument("--algo", help="algo: the learner whose exploration at initialisation is probed (default maddpg)")
    p.add_argument("--episodes", type=bounded(int, min=1), default=16, help="episodes, one per env copy (default 16)")
    p.add_argument("--seed", type=bounded(int, min=0), default=0, help="seed of the envs, noise and networks (default 0)")
    p.add_argument("--preset", help="hyperparameter preset (default cpu)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a setting, as in fle train (env.<key> for the env's)")
    p.add_argument("--summary-only", action="store_true", help="print the summary line alone")
    p.add_argument("--json", metavar="PATH", help="also write every episode's row and the summary as JSON")
    return p


def trained(args) -> Trained:
    """``--run``: the run's config and checkpoint."""
    given = [flag for flag, v in (("ENV", args.env), ("--agents", args.agents), ("--algo", args.algo),
                                  ("--preset", args.preset), ("--rho", args.rho), ("--set", args.set),
                                  ("--offset", args.offset)) if v]
    if given or args.explore not in (None, "algo", "none"):
        raise ConfigError(f"--run probes the run's own learner with its own config and exploration "
                          f"(--explore algo, the default) or none (--explore none): leave out "
                          f"{', '.join(given) or '--explore ' + args.explore}")
    return read_trained(args.run, args.checkpoint, flag="--run")


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    if args.run is not None:
        run = trained(args)
        cfg = run.cfg
        args.explore = args.explore or "algo"
    elif args.env is None:
        raise ConfigError("probe: name an environment (see `fle list`), or a trained run with --run RUN_DIR")
    else:
        cfg, run = None, None
    args.explore = args.explore or "ou"
    if args.explore not in SCHEMES:
        raise ConfigError(f"--explore: got {args.explore!r}, expected one of {', '.join(SCHEMES)}")
    if args.rho is not None and args.explore != "ou":
        raise ConfigError(f"--rho sets the OU noise of --explore ou; with --explore {args.explore} use "
                          "--set ou_corr=R (algo) or nothing (none)")
    if args.offset and args.explore == "algo":
        raise ConfigError("--offset biases the zero policy of --explore ou or none; --explore algo probes a learner")
    if args.algo is not None and args.explore != "algo":
        raise ConfigError(f"--algo chooses the learner of --explore algo; --explore {args.explore} probes a zero policy")
    if cfg is None:
        layer = {"env": args.env, "agents": args.agents or 2, "algo": args.algo or "maddpg", "seed": args.seed}
        if args.preset:
            layer["preset"] = args.preset
        sets = parse_sets(args.set)
        if args.rho is not None:
            sets["ou_corr"] = args.rho
        cfg = make_config(layer, sets)
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    result = probe(cfg, args.explore, args.episodes, args.seed, run, offset=args.offset)
    rows = result["episodes"]
    keys = [k for k in rows[0] if k != "episode"]
    zero = f"zero policy (offset {args.offset:g})" if args.offset else "zero policy"
    what = {"ou": f"{zero} + OU (rho {cfg.ou_corr:g})", "none": f"{zero}, no exploration",
            "algo": f"untrained {cfg.algo}, its own exploration"}[args.explore]
    if run is not None:
        how = "its own exploration" if args.explore == "algo" else (
            "no exploration" + (" (z_g = mu)" if cfg.algo in latent_algos() else ""))
        what = f"{cfg.algo} trained {run.env_steps:,} env steps ({args.run}), {how}"
    print(f"probe: {cfg.env} N={cfg.agents}, {what}, {args.episodes} episodes, seed {args.seed}")
    if not args.summary_only:
        print("episode " + " ".join(f"{k:>12s}" for k in keys))
        for r in rows:
            print(f"{r['episode']:7d} " + " ".join(f"{fmt(r[k]):>12s}" for k in keys))
    print("mean ± se: " + ", ".join(f"{k} {fmt(m)} ± {fmt(s)}" for k, (m, s) in result["summary"].items()))
    if args.json:
        try:
            with open(args.json, "w", encoding="utf-8") as fh:
                trained_at = {"run": str(args.run), "env_steps": run.env_steps} if run else {}
                json.dump({"env": cfg.env, "agents": cfg.agents, "explore": args.explore, "algo": cfg.algo,
                           "ou_corr": cfg.ou_corr, "offset": args.offset, "seed": args.seed, **trained_at, **result},
                          fh, indent=1)
                fh.write("\n")
        except OSError as exc:
            raise ConfigError(f"--json: cannot write '{args.json}': {exc.strerror}") from None
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
