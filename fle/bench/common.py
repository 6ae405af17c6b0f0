"""What the benchmarks share: a description of the machine the figures were measured on."""

from __future__ import annotations

import datetime
import os
import platform
import sys


def machine_info() -> dict:
    """What a benchmark's figures were measured on, with the releases of NumPy and (where this
    process has imported it) torch."""
    import numpy as np

    info = {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
            "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds")}
    torch = sys.modules.get("torch")
    if torch is not None:
        info.update(torch=torch.__version__, torch_threads=torch.get_num_threads())
    return info
