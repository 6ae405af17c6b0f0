"""Environment throughput, our Waterworld against PettingZoo 1.25's ``waterworld_v4``, in the
same run.

    python benchmarks/waterworld_pz125.py --env waterworld --agents N [N ...] [--n-envs B] [--seconds S]
                                          [--json PATH]

For each N, it times random-action steps of our batched environment (``B`` copies, the
``paper`` preset; ``fle bench env`` measures that side alone) and of the reference
implementation, and prints agent-steps per second of both and their ratio. An agent-step is one
agent acting once: a batched step of ours counts ``B * N``, a PettingZoo ``ParallelEnv`` step
counts ``N``. Both sides draw uniform actions in [-1, 1]^2 every step, inside the timed loop, and
reset when an episode ends.

The reference is PettingZoo 1.25.0's ``waterworld_v4`` (the last release that ships it;
``n_pursuers=N, n_sensors=10``, its other arguments at their defaults). It needs packages the
project does not use (``pymunk<7``, ``pygame``, ``scipy``), so it runs in its own virtual
environment, ``pz125-venv`` (``refenv.ensure_venv``); a script run with that environment's
python prints one JSON line with its rate.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import refenv
from refenv import BenchError, ensure_venv, isolated_env

from fle.bench.common import machine_info
from fle.bench.env_bench import WARMUP_STEPS, ours_agent_steps_per_s
from fle.fields import ArgParser, ConfigError, bounded

REFERENCE_REQUIREMENTS = ("pettingzoo==1.25.0", "pymunk<7", "numpy", "pygame", "scipy")
"""pettingzoo 1.25.0 with what its ``waterworld_v4`` imports (pymunk 7 broke it)."""
REFERENCE_KWARGS = {"n_sensors": 10}
"""Arguments of ``waterworld_v4.parallel_env`` besides ``n_pursuers``; 10 sensors as the paper."""

# Runs in the reference's environment: it must not import fle. argv[1] is a JSON job.
_REFERENCE_SCRIPT = r"""
import json, sys, time
import numpy as np
import pettingzoo, pymunk
from pettingzoo.sisl import waterworld_v4

job = json.loads(sys.argv[1])
env = waterworld_v4.parallel_env(n_pursuers=job["n_agents"], **job["kwargs"])
rng = np.random.default_rng(0)
env.reset(seed=0)

def act():
    return {a: rng.uniform(-1.0, 1.0, 2).astype(np.float32) for a in env.agents}

for _ in range(job["warmup"]):
    env.step(act())
    if not env.agents:
        env.reset()
agent_steps, start = 0, time.perf_counter()
while time.perf_counter() - start < job["seconds"]:
    actions = act()
    env.step(actions)
    agent_steps += len(actions)
    if not env.agents:
        env.reset()
elapsed = time.perf_counter() - start
print(json.dumps({"agent_steps_per_s": agent_steps / elapsed, "pettingzoo": pettingzoo.__version__,
                  "pymunk": pymunk.version, "numpy": np.__version__}))
"""


def build_parser() -> ArgParser:
    p = ArgParser(prog="waterworld_pz125.py", description="Agent-steps per second: our env vs the reference.")
    p.add_argument("--env", required=True, help="environment to benchmark: waterworld")
    p.add_argument("--agents", type=bounded(int, min=1), nargs="+", required=True, metavar="N", help="agent counts")
    p.add_argument("--n-envs", type=bounded(int, min=1), default=256, metavar="B",
                   help="copies in our batch (default 256)")
    p.add_argument("--seconds", type=bounded(float, min=0.0, min_exclusive=True), default=5.0, metavar="S",
                   help="timed seconds per measurement (default 5)")
    p.add_argument("--json", metavar="PATH", help="also write the results to this JSON file")
    return p


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    if args.env != "waterworld":
        raise ConfigError(f"--env: no reference for '{args.env}'; the benchmarked env is waterworld")
    python = ensure_venv("pz125-venv", REFERENCE_REQUIREMENTS)
    results = []
    for n in args.agents:
        ours = ours_agent_steps_per_s(n, args.n_envs, args.seconds)
        ref = reference_agent_steps_per_s(python, n, args.seconds)
        row = {"n_agents": n, "ours_agent_steps_per_s": ours,
               "reference_agent_steps_per_s": ref["agent_steps_per_s"],
               "ratio": ours / ref["agent_steps_per_s"]}
        results.append(row)
        versions = {k: ref[k] for k in ("pettingzoo", "pymunk", "numpy")}
        print(f"waterworld N={n:<3d} ours (B={args.n_envs}) {ours:>12,.0f} agent-steps/s   "
              f"reference (PettingZoo {ref['pettingzoo']} waterworld_v4) "
              f"{ref['agent_steps_per_s']:>9,.0f} agent-steps/s   ratio {row['ratio']:7.1f}x")
    if args.json:
        report = {
            "env": args.env, "n_envs": args.n_envs, "seconds": args.seconds, "machine": machine_info(),
            "reference": {"env": "pettingzoo.sisl.waterworld_v4", "kwargs": REFERENCE_KWARGS,
                          "versions": versions},
            "results": results,
        }
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return 0


def reference_agent_steps_per_s(python: Path, n_agents: int, seconds: float) -> dict:
    job = {"n_agents": n_agents, "kwargs": REFERENCE_KWARGS, "warmup": WARMUP_STEPS, "seconds": seconds}
    env = {**isolated_env(), "PYGAME_HIDE_SUPPORT_PROMPT": "1"}
    r = subprocess.run([str(python), "-c", _REFERENCE_SCRIPT, json.dumps(job)], capture_output=True,
                       text=True, env=env, cwd=python.parent, timeout=seconds + 300)
    lines = [line for line in r.stdout.splitlines() if line.startswith("{")]
    if r.returncode != 0 or not lines:
        last = (r.stderr.strip().splitlines() or ["no output"])[-1]
        raise BenchError(f"the reference waterworld_v4 run failed (exit {r.returncode}): {last}")
    return json.loads(lines[-1])


if __name__ == "__main__":
    sys.exit(refenv.run(main, sys.argv[1:]))
