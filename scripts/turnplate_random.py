"""How often do random independent actions turn the Turnplate? (docs/games.md quotes the output.)

Every agent draws its action uniformly from [-1, 1]^2 at every step, independently of the others
and of the past; an episode counts as turned when the plate moved at any step. Printed for each
agent count of the scaling study, as a Markdown table:

- the Monte Carlo share of turned episodes over ``--episodes`` episodes (run as one batch), with
  a 95% upper bound of 3 / episodes where none turned (the "rule of three");
- a normal approximation for counts where Monte Carlo sees nothing: the summed torque of N
  random pushes is close to normal with variance N sigma^2 (sigma^2 the variance of one push's
  tangential component, measured here), so one step turns the plate with probability
  erfc(kappa N / (sigma sqrt(2 N))), and an episode of T steps with 1 - (1 - p)^T.

    .venv/bin/python scripts/turnplate_random.py [--episodes 20000] [--preset paper] [--seed 0]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from fle.envs.registry import make_vec_env
from fle.envs.turnplate import SCALING_AGENTS, push_force, tangential_force


def turned_share(n_agents: int, episodes: int, preset: str, seed: int) -> tuple[float, float, int]:
    """(share of random episodes that turned the plate, kappa, episode length)."""
    env = make_vec_env("turnplate", n_agents, n_envs=episodes, seed=seed, preset=preset)
    rng = np.random.default_rng(seed)
    for _ in range(env.settings.max_steps):  # exactly one episode per copy
        res = env.step(rng.uniform(-1.0, 1.0, (episodes, n_agents, 2)).astype(np.float32))
    return float(res.episode_stats["turned"].mean()), env.settings.kappa, env.settings.max_steps


def push_variance(samples: int, seed: int) -> float:
    """Variance of the tangential component of one uniform random push, over rim angles."""
    rng = np.random.default_rng(seed)
    force = push_force(rng.uniform(-1.0, 1.0, (samples, 2)))
    return float(np.var(tangential_force(force, rng.uniform(0.0, 2.0 * np.pi, samples))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20_000, help="random episodes per agent count")
    parser.add_argument("--preset", default="paper", help="Turnplate preset (paper, constant_odds)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    sigma = math.sqrt(push_variance(1_000_000, args.seed))
    print(f"one push's tangential std sigma = {sigma:.4f}; {args.episodes} episodes per row\n")
    print("| N | kappa | turned (Monte Carlo) | turned (normal approx.) |")
    print("| --- | --- | --- | --- |")
    for n in SCALING_AGENTS:
        share, kappa, steps = turned_share(n, args.episodes, args.preset, args.seed)
        mc = f"{share:.4f}" if share > 0 else f"0 (< {3 / args.episodes:.1e})"
        p_step = math.erfc(kappa * n / (sigma * math.sqrt(2.0 * n)))
        approx = -math.expm1(steps * math.log1p(-p_step))  # 1 - (1 - p)^T without round-off
        print(f"| {n} | {kappa:.3f} | {mc} | {approx:.1e} |")


if __name__ == "__main__":
    main()
