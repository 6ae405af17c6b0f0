"""How heavy must Transport's package be for the whole team to be needed (issue 29, item 4)?

VMAS ships a scripted policy for its Transport scenario (``vmas.scenarios.transport.HeuristicPolicy``:
go behind the package and push it towards the goal). This script lets k of the N agents follow
it and the other N - k stand still, and reports for each package mass the share of episodes in
which the package reaches the goal within the horizon (the scenario's own ``done``: every
package on its goal) and the mean distance left to the goal, measured from the package's
start. A mass where N pushers deliver and N - 1 do not is one where the whole team is needed.

    python scripts/vmas_transport_mass.py --agents 2 4 8 --masses 2 5 15 50 --episodes 64 --max-steps 300 --out results/vmas

Writes ``transport_mass.md`` and ``transport_mass.json``. VMAS is simulated directly, one batch
of ``--episodes`` copies per row; ``--max-steps`` is the horizon (default 100, the adapter's and
BenchMARL's).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch


def deliveries(n_agents: int, pushers: int, mass: float, episodes: int, max_steps: int, seed: int) -> dict:
    import vmas
    from vmas.scenarios.transport import HeuristicPolicy

    env = vmas.make_env("transport", num_envs=episodes, device="cpu", continuous_actions=True, seed=seed,
                        n_agents=n_agents, package_mass=mass)
    obs = env.reset()
    policy = HeuristicPolicy(continuous_action=True)
    package = env.scenario.packages[0]
    start = torch.linalg.vector_norm(package.state.pos - package.goal.state.pos, dim=1)
    delivered = torch.zeros(episodes, dtype=torch.bool)
    for _ in range(max_steps):
        actions = [policy.compute_action(obs[i], u_range=agent.u_range) if i < pushers
                   else torch.zeros(episodes, 2) for i, agent in enumerate(env.agents)]
        obs, _, done, _ = env.step(actions)
        delivered |= done  # the scenario's done: the package is on its goal
    left = torch.linalg.vector_norm(package.state.pos - package.goal.state.pos, dim=1)
    return {"agents": n_agents, "pushers": pushers, "mass": mass, "delivered": float(delivered.float().mean()),
            "distance_start": float(start.mean()), "distance_left": float(left.mean()),
            "distance_left_share": float((left / start).mean())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agents", type=int, nargs="+", default=[2, 4, 8])
    ap.add_argument("--masses", type=float, nargs="+", default=[5, 10, 25, 50, 100, 200])
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--max-steps", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    from fle.system import cpu_model

    t0, rows = time.time(), []
    for n in args.agents:
        for mass in args.masses:
            for k in sorted({1, n // 2, n - 1, n} - {0}):
                r = deliveries(n, k, mass, args.episodes, args.max_steps, args.seed)
                rows.append(r)
                print(f"N={n} mass={mass:g} pushers={k}: delivered {r['delivered']:.2f}, "
                      f"distance left {r['distance_left_share']:.2f} of the start", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {"machine": cpu_model(), "episodes": args.episodes, "max_steps": args.max_steps, "seed": args.seed,
            "seconds": round(time.time() - t0)}
    (out / "transport_mass.json").write_text(json.dumps({**meta, "rows": rows}, indent=1) + "\n")
    lines = ["# Transport: the package mass at which the whole team is needed", "",
             f"`python scripts/vmas_transport_mass.py --agents {' '.join(map(str, args.agents))} --masses "
             f"{' '.join(f'{m:g}' for m in args.masses)} --episodes {args.episodes} --max-steps {args.max_steps} "
             f"--seed {args.seed} --out {args.out}`: k of N agents follow VMAS's scripted "
             "Transport policy, the others stand still; share of episodes delivered within "
             f"{args.max_steps} steps and the mean share of the start distance left ({args.episodes} episodes, "
             f"seed {args.seed}, {meta['machine']}).", ""]
    for n in args.agents:
        ks = sorted({r["pushers"] for r in rows if r["agents"] == n})
        lines += [f"## N = {n}", "", "| mass | " + " | ".join(f"{k} pushing" for k in ks) + " |",
                  "| --- |" + " --- |" * len(ks)]
        for mass in args.masses:
            cells = [next(r for r in rows if (r["agents"], r["mass"], r["pushers"]) == (n, mass, k)) for k in ks]
            lines.append(f"| {mass:g} | " + " | ".join(f"{c['delivered']:.2f} ({c['distance_left_share']:.2f} left)"
                                                       for c in cells) + " |")
        lines.append("")
    (out / "transport_mass.md").write_text("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
