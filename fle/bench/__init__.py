"""``fle bench``: the throughput of the project's own environments and trainer (docs/performance.md).

    fle bench env --help      # our batched Waterworld
    fle bench train --help    # the trainer against a plain loop, the matmul peak, and itself

The benchmarks against references that need packages the project does not use (PettingZoo
1.25's waterworld_v4, BenchMARL) are in the repository's ``benchmarks/`` folder, beside the
package, each with its own environment (benchmarks/README.md).
"""

from __future__ import annotations

from fle.fields import ConfigError


def main(argv: list[str]) -> int:
    if argv and argv[0] == "env":  # each benchmark imports only what it needs (env: no torch)
        from fle.bench.env_bench import main as bench_main
    elif argv and argv[0] == "train":
        from fle.bench.train_bench import main as bench_main
    else:
        raise ConfigError("fle bench: choose 'env' or 'train' (fle bench env --help, fle bench train --help)")
    return bench_main(argv[1:])
