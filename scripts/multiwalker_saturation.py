"""Why does Multi-Walker get worse as it trains at the ``cpu`` preset? (docs/environments.md
quotes the output.)

Trains ``fle train --env multiwalker --agents 2 --algo fle`` (or ``--algo``) with the trainer's
own loop and, every ``--every`` env steps, measures on the newest ``--probe`` replay states:

- ``sat``: share of policy action components with |a| > 0.99 (tanh saturated), ``|a|``: mean |a|;
- ``Q``: mean critic estimate Q_i(s, pi(s)) over agents and states (normalised-reward units);
- ``ep_len``: env steps of the window (all copies) per training episode that ended in it, about
  the mean episode length (``> k`` where none ended: every copy's episode is longer than the
  window); ``fell``: share of those episodes that ended by a termination (a fall, the package
  dropped; the end of the terrain is never reached here) rather than the time limit;
- ``eval``: the trainer's own evaluation where one is due (every ``eval_every`` steps).

    .venv/bin/python scripts/multiwalker_saturation.py [--algo fle] [--seed 0] [--every 2000]
        [--set KEY=VALUE ...]

Prints a Markdown table, one row per window.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import torch

from fle.config import build_config, parse_sets
from fle.training import make_loop


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", default="fle")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--every", type=int, default=2000)
    p.add_argument("--probe", type=int, default=2000)
    p.add_argument("--set", action="append", default=[])
    args = p.parse_args()
    cfg = build_config({"env": "multiwalker", "agents": 2, "algo": args.algo, "seed": args.seed,
                        "progress": False}, parse_sets(args.set))
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    loop = make_loop(cfg, torch.device("cpu"))
    obs = loop.env.reset(seed=cfg.seed)
    recent: list[np.ndarray] = []
    ends = {"steps": 0, "episodes": 0, "terminated": 0}
    step = loop.env.step

    def counting_step(act):  # the loop's env step, counting the episodes that end by a termination
        res = step(act)
        ends["terminated"] += int(res.terminated.sum())
        return res

    loop.env.step = counting_step
    print("| env steps | sat | mean abs a | Q | ep_len | fell | eval |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    while loop.c.env_steps < cfg.steps:
        before = loop.c.episodes
        obs = loop.iterate(obs)
        recent.append(obs.copy())
        recent = recent[-math.ceil(args.probe / cfg.n_envs):]
        ends["steps"] += cfg.n_envs
        ends["episodes"] += loop.c.episodes - before
        if loop.c.env_steps % args.every == 0:
            states = torch.as_tensor(np.concatenate(recent), dtype=torch.float32)
            with torch.no_grad():
                act = loop.learner.policy(states, latent="mean").action
                q = loop.learner.q(loop.learner.critic, states, act)
            evaluate = loop.eval_due()
            row = loop.log_row(evaluate_now=evaluate)
            ev = f"{row['eval/return_mean']:.1f}" if evaluate else ""
            # no episode ended in the window: every copy's current one is longer than the window
            ep_len = (f"{ends['steps'] / ends['episodes']:.0f}" if ends["episodes"]
                      else f"> {ends['steps'] // cfg.n_envs}")
            print(f"| {loop.c.env_steps} | {(act.abs() > 0.99).float().mean():.3f} | {act.abs().mean():.3f} | "
                  f"{q.mean():.2f} | {ep_len} | {ends['terminated'] / max(ends['episodes'], 1):.2f} | {ev} |",
                  flush=True)
            ends.update(steps=0, episodes=0, terminated=0)
    loop.env.close()


if __name__ == "__main__":
    main()
