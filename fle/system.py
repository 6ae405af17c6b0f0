"""Process-level settings that make training faster on a CPU."""

from __future__ import annotations

import ctypes
import ctypes.util
import platform
from pathlib import Path

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_tuned = False


def tune_allocator() -> bool:
    """Keep large freed blocks in glibc's heap instead of returning them to the OS.

    By default glibc serves blocks above 128 KiB-32 MiB with ``mmap`` and unmaps them when freed,
    so every activation tensor of a [1024, 512, 256] critic at batch 1000 (8 MB) is page-faulted
    afresh on each update; on the paper's sizes that page faulting costs about a fifth of the
    update (measured: docs/performance.md). Raising the mmap and trim thresholds reuses the
    memory. A no-op where glibc is absent."""
    global _tuned
    if _tuned:
        return True
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name)
        ok = libc.mallopt(_M_MMAP_THRESHOLD, 32 * 2**20) == 1 and libc.mallopt(_M_TRIM_THRESHOLD, 2**30) == 1
    except (OSError, AttributeError):
        return False
    _tuned = ok
    return ok


def cpu_model() -> str:
    """The CPU's model name, recorded with every result: CPU float results are exact on one
    vendor's CPUs, not across vendors (docs/reliability.md)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def available_memory(device) -> int | None:
    """Bytes that a run on ``device`` can still allocate (Linux's MemAvailable, or the GPU's free
    memory); None where that cannot be read, and then nothing is checked."""
    if getattr(device, "type", "cpu") == "cuda":
        import torch

        return int(torch.cuda.mem_get_info(device)[0])
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None
