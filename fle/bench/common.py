"""What the benchmarks share: a description of the machine the figures were measured on, and
the interleaved timing of two sides in one run."""

from __future__ import annotations

import datetime
import os
import platform
import sys
import time

from fle.system import cpu_model


def machine_info() -> dict:
    """What a benchmark's figures were measured on, with the releases of NumPy and (where this
    process has imported it) torch."""
    import numpy as np

    info = {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpu_model": cpu_model(),
            "cpu_count": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
            "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds")}
    torch = sys.modules.get("torch")
    if torch is not None:
        info.update(torch=torch.__version__, torch_threads=torch.get_num_threads())
    return info


def interleaved_rates(work: dict, seconds: float, slices: int = 10, clock=time.perf_counter) -> dict:
    """Rates of several kinds of work measured in turn, for ratios that the machine's noise
    does not bend: ``work`` maps a name to ``(step, units)``, a callable and the units one call
    does (rounds, FLOP). Every name gets ``slices`` short slices of ``seconds / slices`` in all,
    run round-robin, so that a slow phase of the machine (other tenants, clock changes) reaches
    every side alike. Returns, per name, the best slice's rate (units per second) and every
    slice's rate, in order. ``clock`` reads the seconds: wall time by default; the process's CPU
    time (``time.process_time``) leaves out the time other processes held the cores."""
    for step, _ in work.values():  # warm-up: allocator, BLAS and oneDNN settle
        for _ in range(3):
            step()
    per_slice = seconds / slices / len(work)
    rates = {name: [] for name in work}
    for _ in range(slices):
        for name, (step, units) in work.items():
            t, k = clock(), 0
            while k == 0 or clock() - t < per_slice:
                step()
                k += 1
            rates[name].append(k * units / (clock() - t))
    return {name: {"best": max(r), "slices": r} for name, r in rates.items()}


def slice_ratio(rates: dict, a: str, b: str) -> dict:
    """Ratio of ``a`` over ``b``: of the best slices, and the median of slice-by-slice ratios
    (the two sides' slices ran next to each other)."""
    pairs = sorted(x / y for x, y in zip(rates[a]["slices"], rates[b]["slices"]))
    return {"ratio": rates[a]["best"] / rates[b]["best"], "ratio_median": pairs[len(pairs) // 2]}
