"""``fle bench env``: the throughput of our batched environment.

``fle bench env --env waterworld --agents N [N ...] [--n-envs B] [--seconds S] [--json PATH]``

(``--env vmas:<scenario>`` times the VMAS adapter against VMAS itself instead:
``fle/bench/vmas_bench.py``.)

For each N, it times random-action steps of our batched environment (``B`` copies, the
``paper`` preset) and prints agent-steps per second. An agent-step is one agent acting once: a
batched step counts ``B * N``. Actions are uniform in [-1, 1]^2, drawn every step inside the
timed loop; the environment resets itself at the time limit.

The same measurement beside PettingZoo 1.25's ``waterworld_v4``, in the same run, is
``benchmarks/waterworld_pz125.py`` (the reference needs packages of its own; benchmarks/README.md).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from fle.bench.common import machine_info
from fle.fields import ArgParser, ConfigError, bounded

WARMUP_STEPS = 20


def _parser() -> ArgParser:
    p = ArgParser(prog="fle bench env", description="Agent-steps per second of our batched env "
                                                    "(beside a reference: benchmarks/waterworld_pz125.py), "
                                                    "or the VMAS adapter against VMAS stepped directly.")
    p.add_argument("--env", required=True, help="environment to benchmark: waterworld or vmas:<scenario> "
                   "(the adapter against VMAS stepped directly)")
    p.add_argument("--agents", type=bounded(int, min=1), nargs="+", required=True, metavar="N", help="agent counts")
    p.add_argument("--n-envs", type=bounded(int, min=1), default=256, metavar="B",
                   help="copies in our batch (default 256)")
    p.add_argument("--seconds", type=bounded(float, min=0.0, min_exclusive=True), default=5.0, metavar="S",
                   help="timed seconds per measurement (default 5)")
    p.add_argument("--json", metavar="PATH", help="also write the results to this JSON file")
    return p


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    if args.env.startswith("vmas:"):
        return vmas_main(args)
    if args.env != "waterworld":
        raise ConfigError(f"--env: '{args.env}' is not benchmarked; the benchmarked envs are waterworld and "
                          "vmas:<scenario>")
    results = []
    for n in args.agents:
        ours = ours_agent_steps_per_s(n, args.n_envs, args.seconds)
        results.append({"n_agents": n, "ours_agent_steps_per_s": ours})
        print(f"waterworld N={n:<3d} ours (B={args.n_envs}) {ours:>12,.0f} agent-steps/s")
    write_report(args, results)
    return 0


def vmas_main(args) -> int:
    """The adapter against VMAS stepped directly (``fle/bench/vmas_bench.py``)."""
    from fle.bench.vmas_bench import SLICES, agent_steps_per_s
    from fle.envs.registry import get_env_spec

    get_env_spec(args.env)  # an unknown scenario, or VMAS not installed: one line, before any timing
    results = []
    for n in args.agents:
        row = agent_steps_per_s(args.env, n, args.n_envs, args.seconds)
        results.append(row)
        print(f"{args.env} N={n:<3d} B={args.n_envs} on {row['device']}: adapter "
              f"{row['adapter_agent_steps_per_s']:>12,.0f} agent-steps/s   direct (vmas {row['vmas']}) "
              f"{row['direct_agent_steps_per_s']:>12,.0f} agent-steps/s   adapter/direct "
              f"{row['adapter_over_direct']:.3f} (median of {SLICES} interleaved slice pairs)")
    write_report(args, results)
    return 0


def write_report(args, results: list[dict]) -> None:
    """With ``--json``: the results with the machine they were measured on."""
    if args.json:
        report = {"env": args.env, "n_envs": args.n_envs, "seconds": args.seconds, "machine": machine_info(),
                  "results": results}
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")


def ours_agent_steps_per_s(n_agents: int, n_envs: int, seconds: float) -> float:
    from fle.envs.registry import make_vec_env

    env = make_vec_env("waterworld", n_agents=n_agents, n_envs=n_envs, seed=0, preset="paper")
    rng = np.random.default_rng(0)
    shape = (n_envs, n_agents, env.act_dim)
    for _ in range(WARMUP_STEPS):
        env.step(rng.uniform(-1.0, 1.0, shape).astype(np.float32))
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        env.step(rng.uniform(-1.0, 1.0, shape).astype(np.float32))  # auto-resets at the time limit
        steps += 1
    return steps * n_envs * n_agents / (time.perf_counter() - start)
