"""The reference environments of the benchmarks: each reference runs in a virtual environment of
its own, built on first use under ``.bench/`` in the working directory (or the folder
``FLE_BENCH_DIR`` names) and reused afterwards, so that the packages it needs never enter the
project's environment."""

from __future__ import annotations

import os
import subprocess
import sys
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
    print(f"benchmarks: installing {', '.join(requirements)} into {venv} (once; log: {log}) ...", file=sys.stderr)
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


def run(main, argv: list[str]) -> int:
    """A benchmark's exit code: a bad flag is one ``error:`` line and 2, as in ``fle``; a
    reference that cannot be installed or run is one line and 1."""
    from fle.fields import ConfigError

    try:
        return main(argv)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # `... report DIR | head`: the reader left, the files are written
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so that exit's flush finds no pipe
        return 0
