"""Item 2 of the trainer benchmark: our trainer against BenchMARL's MADDPG on 2-walker
Multi-Walker (env frames and updates per second, identical settings on both sides), at
BenchMARL's defaults and at the paper's sizes. BenchMARL runs in its own virtual environment
(``benchmarl_ref.py``); our side is ``fle.bench.train_bench.trainer_rates``, in this process.

    python benchmarks/train_benchmarl.py [--threads 1] [--benchmarl-budget 180] [--benchmarl-repeats 2]
                                         [--json PATH]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch

import benchmarl_ref
import refenv

from fle.bench.common import machine_info
from fle.bench.train_bench import trainer_rates
from fle.fields import ArgParser, bounded
from fle.system import tune_allocator


def vs_benchmarl(budget_s: float, threads: int | None, repeats: int) -> dict:
    """Both sides in turn, ``repeats`` times (BenchMARL, ours, BenchMARL, ours, ...), keeping
    each side's best run: a slow phase of the machine then does not decide the ratio."""
    out = {}
    for name, settings in (("default", dict(benchmarl_ref.BENCHMARL_DEFAULTS)), ("paper", benchmarl_ref.paper_settings())):
        pairs = []
        for _ in range(repeats):
            ref = benchmarl_ref.benchmarl_rates(settings, budget_s, threads=threads)
            used = ref["settings"]
            ours = trainer_rates({**used, "torch_threads": threads or 0}, used["n_iters"])
            pairs.append({"ours": ours, "benchmarl": ref, "ratio": ours["frames_per_s"] / ref["frames_per_s"]})
        ours = max((p["ours"] for p in pairs), key=lambda r: r["frames_per_s"])
        ref = max((p["benchmarl"] for p in pairs), key=lambda r: r["frames_per_s"])
        ratio = ours["frames_per_s"] / ref["frames_per_s"]
        out[name] = {"ours": ours, "benchmarl": ref, "ratio": ratio, "updates_ratio": ours["updates_per_s"] / ref["updates_per_s"],
                     "pair_ratios": [p["ratio"] for p in pairs]}
        print(f"[2] BenchMARL {name}: ours {ours['frames_per_s']:.0f} frames/s, {ours['updates_per_s']:.1f} updates/s; "
              f"BenchMARL {ref['frames_per_s']:.0f} frames/s, {ref['updates_per_s']:.1f} updates/s: {ratio:.2f}x frames "
              f"(best of {repeats} alternating runs each; run by run: "
              f"{', '.join(f'{p:.2f}x' for p in out[name]['pair_ratios'])})")
    return out


def build_parser() -> ArgParser:
    p = ArgParser(prog="train_benchmarl.py", description="Our trainer against BenchMARL's MADDPG (item 2).")
    p.add_argument("--json", help="write the results here")
    positive = bounded(float, min=0.0, min_exclusive=True)
    p.add_argument("--threads", type=bounded(int, min=1), default=1, help="torch threads on both sides (default 1)")
    p.add_argument("--benchmarl-budget", type=positive, default=180.0, help="seconds per BenchMARL run")
    p.add_argument("--benchmarl-repeats", type=bounded(int, min=1), default=2,
                   help="alternating runs of each side; the best of each counts (default 2)")
    return p


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    torch.set_num_threads(args.threads)
    tune_allocator()  # for both sides alike: ours runs in this process, BenchMARL with the same threads
    result = {"machine": machine_info(), "settings": {"threads": args.threads}}
    bm = vs_benchmarl(args.benchmarl_budget, args.threads, args.benchmarl_repeats)
    result["vs_benchmarl"] = bm
    result["vs_benchmarl_ratio_default"] = bm["default"]["ratio"]
    result["vs_benchmarl_ratio_paper"] = bm["paper"]["ratio"]
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(refenv.run(main, sys.argv[1:]))
