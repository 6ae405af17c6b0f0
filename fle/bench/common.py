"""What both benchmarks share: the reference implementations' virtual environments and the
description of the machine the figures were measured on, and the interleaved timing of two
sides in one run."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import sys
import time
from pathlib import Path


class BenchError(RuntimeError):
    """A reference environment that cannot be installed or run; printed as one line."""


def bench_dir() -> Path:
    """Where the reference environments live: ``$FLE_BENCH_DIR``, else ``.bench`` here."""
    return Path(os.environ.get("FLE_BENCH_DIR", ".bench")).resolve()


def isolated_env() -> dict[str, str]:
    """This process's environment minus what would let this project's packages leak into a
    reference environment's python."""
    env = dict(os.environ)
    for var in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP"):
        env.pop(var, None)
    return env


def ensure_venv(name: str, requirements: tuple[str, ...]) -> Path:
    """The python of the reference environment ``bench_dir() / name``, created with ``python -m
    venv`` and ``pip install`` of ``requirements`` if needed. A marker holding the requirements
    is written only after a successful install, so an environment is reused when its marker
    matches and repaired (pip install again) otherwise, e.g. after an interrupted install or a
    change of pins. pip's output goes to ``<name>-install.log`` beside it."""
    venv = bench_dir() / name
    python = venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
    marker = venv / ".fle-requirements"
    wanted = "\n".join(requirements) + "\n"
    if python.exists() and marker.exists() and marker.read_text(encoding="utf-8") == wanted:
        return python
    venv.parent.mkdir(parents=True, exist_ok=True)
    log = venv.parent / f"{name}-install.log"
    print(f"fle bench: installing {', '.join(requirements)} into {venv} (once; log: {log}) ...", file=sys.stderr)
    steps = [] if python.exists() else [[sys.executable, "-m", "venv", str(venv)]]
    steps.append([str(python), "-m", "pip", "install", "--disable-pip-version-check", *requirements])
    with open(log, "w", encoding="utf-8") as out:
        for cmd in steps:
            r = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, env=isolated_env(), cwd=venv.parent)
            if r.returncode != 0:
                raise BenchError(f"'{' '.join(cmd[:4])} ...' failed (exit {r.returncode}): "
                                 f"{last_error_line(log.read_text(errors='replace'))} (full log: {log})")
    marker.write_text(wanted, encoding="utf-8")
    return python


def last_error_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return next((ln for ln in reversed(lines) if "error" in ln.lower()), lines[-1] if lines else "(no output)")


def cpu_model() -> str:
    """The CPU's model name as Linux reports it (``/proc/cpuinfo``); the architecture elsewhere."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.machine()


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
