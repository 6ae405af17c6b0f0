"""Update speed of this checkout against an earlier git revision, in one process.

This machine's speed drifts by tens of per cent within minutes, so two separate benchmark runs
cannot show a 10% change. This script exports ``REV``'s ``fle`` package into a temporary folder
under another name (``fle_rev``), builds the same learner from both versions with the same seed,
and times their updates in alternating short slices (``fle.bench.train_bench.interleaved_rates``),
so that both see the same machine.

    python scripts/compare_revisions.py REV [--seconds S] [--waterworld]

Prints, per case, both update rates and the ratio of this checkout over ``REV`` (best slices,
and the median of slice-by-slice ratios). ``--waterworld`` times Waterworld's vectorised step
instead (the paper env preset, N = 2, 5 and 10, in 8 copies, training's default, and in 256;
the same seeded random actions for both sides), each slice in the process's CPU time, so that a change to the env (its episode
statistics, say) is measured against the revision before it.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from fle.algos import ALGOS
from fle.bench.train_bench import ACT_DIM, CPU_SIZES, OBS_DIM, PAPER_SIZES, interleaved_rates, random_batch, slice_ratio
from fle.config import build_config
from fle.system import tune_allocator

CASES = [("maddpg", 2, "cpu"), ("maddpg", 5, "cpu"), ("fle", 2, "cpu"), ("maddpg", 2, "paper")]


def export_revision(rev: str, dest: Path) -> None:
    """``rev``'s ``fle/`` as the package ``fle_rev`` under ``dest``, its imports renamed."""
    root = Path(subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True,
                               check=True).stdout.strip())
    files = subprocess.run(["git", "ls-tree", "-r", "--name-only", rev, "fle"], cwd=root, capture_output=True,
                           text=True, check=True).stdout.split()
    # module paths only ("fle.x", "import fle", "from fle import"): "fle" alone is also an algorithm name
    pattern = re.compile(r"\bfle(?=\.[a-z_])|(?<=import )fle\b|(?<=from )fle\b")
    for name in files:
        if not name.endswith(".py"):
            continue
        text = subprocess.run(["git", "show", f"{rev}:{name}"], cwd=root, capture_output=True, text=True,
                              check=True).stdout
        out = dest / ("fle_rev" + name[len("fle"):])
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(pattern.sub("fle_rev", text))


def learner(algos, build, algo: str, n: int, sizes: dict):
    cfg = build({"env": "turnplate", "agents": n, "algo": algo, "commander_hidden": sizes["critic_hidden"],
                 "grad_clip": None, **sizes})
    torch.manual_seed(0)
    return algos[algo].cls(cfg, n, OBS_DIM, ACT_DIM, torch.device("cpu"))


def env_rates(ours_mod, rev_mod, n: int, seconds: float, n_envs: int = 256) -> dict:
    """Env steps per second of two versions of Waterworld, one copy each, the same actions."""
    actions = np.random.default_rng(0).uniform(-1, 1, (64, n_envs, n, 2)).astype(np.float32)

    def stepper(mod):
        env = mod.WaterworldVec(mod.WaterworldSettings(**{**mod.PAPER, "n_coop": n}), n, n_envs, seed=0)
        env.reset(seed=0)
        k = iter(range(10**12))
        return lambda: env.step(actions[next(k) % len(actions)])

    return interleaved_rates({"this": (stepper(ours_mod), n_envs), "rev": (stepper(rev_mod), n_envs)},
                             seconds, slices=20, clock=time.process_time)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("rev", help="the git revision to compare against")
    p.add_argument("--seconds", type=float, default=6.0, help="timing per case at cpu sizes (4x at paper sizes)")
    p.add_argument("--waterworld", action="store_true", help="time Waterworld's env step, not updates")
    args = p.parse_args()
    torch.set_num_threads(1)
    tune_allocator()
    with tempfile.TemporaryDirectory() as tmp:
        try:
            export_revision(args.rev, Path(tmp))
        except subprocess.CalledProcessError as exc:
            print(f"compare_revisions: cannot export {args.rev!r}: {exc.stderr.strip()}", file=sys.stderr)
            return 2
        sys.path.insert(0, tmp)
        if args.waterworld:
            import fle.envs.waterworld as ours_ww
            import fle_rev.envs.waterworld as rev_ww

            for n, copies in ((2, 8), (5, 8), (10, 8), (2, 256), (5, 256), (10, 256)):
                rates = env_rates(ours_ww, rev_ww, n, args.seconds, copies)
                r = slice_ratio(rates, "this", "rev")
                print(f"waterworld, {n} agents, {copies} copies: this {rates['this']['best']:,.0f} env-steps/s (CPU time), "
                      f"{args.rev} {rates['rev']['best']:,.0f}: {r['ratio']:.2f}x (slice median {r['ratio_median']:.2f}x)")
            return 0
        from fle_rev.algos import ALGOS as REV_ALGOS
        from fle_rev.config import build_config as rev_build

        for algo, n, size_name in CASES:
            sizes = CPU_SIZES if size_name == "cpu" else PAPER_SIZES
            batch = random_batch(n, sizes["batch_size"])
            ours = learner(ALGOS, build_config, algo, n, sizes)
            theirs = learner(REV_ALGOS, rev_build, algo, n, sizes)
            seconds = args.seconds * (4 if size_name == "paper" else 1)
            rates = interleaved_rates({"this": (lambda: ours.update(batch), 1),
                                       "rev": (lambda: theirs.update(batch), 1)}, seconds)
            r = slice_ratio(rates, "this", "rev")
            print(f"{algo}, {n} agents, {size_name} sizes: this {rates['this']['best']:.1f} updates/s, "
                  f"{args.rev} {rates['rev']['best']:.1f}: {r['ratio']:.2f}x (slice median {r['ratio_median']:.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
