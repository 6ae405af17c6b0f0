"""Fault injection for docs/reliability.md: train, SIGKILL at random moments (several times per
run), resume, and compare metrics.csv with an uninterrupted run of the same seed.

    python scripts/kill_resume.py --trials 10 --kills 3 --json results/reliability/kill_resume.json
"""

from __future__ import annotations

import argparse
import csv
import json
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TINY = ["--set", "actor_hidden=[32]", "--set", "critic_hidden=[32]", "--set", "commander_hidden=[32]",
        "--set", "batch_size=32", "--set", "buffer_size=5000", "--set", "learning_starts=64",
        "--set", "n_envs=2", "--set", "update_every=2", "--set", "checkpoint_every=50",
        "--set", "eval_every=200", "--set", "eval_episodes=2", "--set", "log_every=25", "--no-progress"]
CASES = [("multiwalker", "fle", 600, ["--set", "env.max_cycles=60"]), ("waterworld", "maddpg", 600, ["--set", "env.max_steps=80"]),
         ("turnplate", "fle_indep", 1500, []), ("two_cars", "ps_ddpg", 1500, [])]


def table(out: Path):
    with open(out / "metrics.csv") as fh:
        return [{k: v for k, v in r.items() if k not in ("wall_s", "steps_per_s")} for r in csv.DictReader(fh)]


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--trials", type=int, default=8)
    p.add_argument("--kills", type=int, default=3, help="SIGKILLs per trial, each followed by --resume")
    p.add_argument("--json")
    args = p.parse_args()
    rng = random.Random(12345)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for trial in range(args.trials):
            env, algo, steps, extra = CASES[trial % len(CASES)]
            seed = str(trial)
            base = [sys.executable, "-m", "fle", "train", "--env", env, "--agents", "2", "--algo", algo,
                    "--steps", str(steps), "--seed", seed, *TINY, *extra]
            ref, run = Path(tmp) / f"ref{trial}", Path(tmp) / f"run{trial}"
            subprocess.run([*base, "--out", str(ref)], check=True, capture_output=True)
            killed_at = []
            cmd = [*base, "--out", str(run)]
            for k in range(args.kills):
                ckpt = run / "checkpoints" / "latest.pt"
                before = ckpt.stat().st_mtime_ns if ckpt.exists() else None
                proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                # Kill only once this process has made progress: a new checkpoint was written.
                while proc.poll() is None and (not ckpt.exists() or ckpt.stat().st_mtime_ns == before):
                    time.sleep(0.01)
                time.sleep(rng.uniform(0.0, 2.0))
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                status = json.loads((run / "run.json").read_text()).get("status")
                if status == "complete":
                    break
                rows = table(run) if (run / "metrics.csv").exists() else []
                killed_at.append(int(rows[-1]["env_steps"]) if rows else 0)
                cmd = [sys.executable, "-m", "fle", "train", "--resume", str(run), "--no-progress"]
            finish = subprocess.run(cmd, capture_output=True, text=True)
            if finish.returncode != 0:  # a failed resume is a result, with its error
                print(f"resume failed ({env}/{algo}, seed {trial}): {finish.stderr.strip().splitlines()[-1:]}")
            a, b = table(ref), table(run)
            same = a == b
            results.append({"env": env, "algo": algo, "seed": trial, "kills": len(killed_at),
                            "last_row_before_each_kill": killed_at, "rows": len(b), "identical": same,
                            "duplicated_rows": len(b) - len({r["env_steps"] for r in b}),
                            "missing_rows": len({r["env_steps"] for r in a} - {r["env_steps"] for r in b})})
            print(json.dumps(results[-1]))
    summary = {"trials": len(results), "kills": sum(r["kills"] for r in results),
               "identical": sum(r["identical"] for r in results), "results": results}
    print(f"{summary['kills']} SIGKILLs over {summary['trials']} runs; identical to the uninterrupted run: "
          f"{summary['identical']}/{summary['trials']}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(summary, indent=2) + "\n")
    return 0 if summary["identical"] == summary["trials"] else 1


if __name__ == "__main__":
    sys.exit(main())
