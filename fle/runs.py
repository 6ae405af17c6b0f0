"""A run is a folder of data: the resolved ``config.yaml``, ``metrics.csv``, ``run.json`` (its
status), TensorBoard events under ``tb/`` and ``checkpoints/``. Reports and plots read these
files only."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import torch
import yaml

from fle.config import LEGACY_KEY


class RunError(ValueError):
    """A run folder that cannot be used as asked (one line for the user)."""


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write to a temporary file in the same folder, flush, fsync, rename: a reader (or a
    crash) sees either the old file or the new one, never half of one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)  # mkstemp creates 0600; a run folder is for its readers too
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def save_checkpoint(path: Path, state: dict) -> None:
    buf = io.BytesIO()
    torch.save(state, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: Path) -> dict:
    """Load without executing code (``weights_only=True``); any damage is one clear error."""
    path = Path(path)
    if not path.is_file():
        raise RunError(f"no checkpoint at '{path}'")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated, corrupted or foreign: all unreadable for us
        raise RunError(f"checkpoint '{path}' is damaged or not an fle checkpoint ({type(exc).__name__})") from None
    found = state.get("format") if isinstance(state, dict) else None
    if isinstance(found, str) and found.startswith("fle-checkpoint-") and found != CHECKPOINT_FORMAT:
        # an older (or newer) fle wrote it: say which, rather than "not an fle checkpoint"
        raise RunError(f"checkpoint '{path}' has format {found}; this version of fle reads "
                       f"{CHECKPOINT_FORMAT} (use the fle version that wrote the run)")
    if found != CHECKPOINT_FORMAT:
        raise RunError(f"checkpoint '{path}' is not an fle checkpoint (format {CHECKPOINT_FORMAT})")
    return state


CHECKPOINT_FORMAT = "fle-checkpoint-v2"  # v2: the commander inside the actor, the noise in the learner


class RunFolder:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.config = self.path / "config.yaml"
        self.metrics = self.path / "metrics.csv"
        self.status_file = self.path / "run.json"
        self.tb = self.path / "tb"
        self.checkpoints = self.path / "checkpoints"
        self.latest = self.checkpoints / "latest.pt"
        self.best = self.checkpoints / "best.pt"

    def exists(self) -> bool:
        return self.status_file.exists() or self.config.exists()

    def status(self) -> dict[str, Any]:
        try:
            return json.loads(self.status_file.read_text())
        except (OSError, ValueError):
            return {}

    def set_status(self, **fields) -> None:
        atomic_write_text(self.status_file, json.dumps({**self.status(), **fields}, indent=2) + "\n")

    def read_config(self) -> dict[str, Any]:
        try:
            data = yaml.safe_load(self.config.read_text())
        except (OSError, yaml.YAMLError):
            raise RunError(f"'{self.path}' has no readable config.yaml: not an fle run folder") from None
        if not isinstance(data, dict):
            raise RunError(f"'{self.config}' is not a mapping: not an fle run folder")
        try:
            return run_settings(data)[0]
        except RunError as exc:
            raise RunError(f"'{self.config}': {exc}") from None


# What ``fle train`` writes into a run's config.yaml beside its settings: the library releases
# the run started on (``fle.versions.versions``), a record, not a setting.
RECORD_KEY = "versions"


def run_settings(data: dict[str, Any]) -> tuple[dict[str, Any], dict[str, str]]:
    """A run's config.yaml -> its settings and the releases it recorded (``{}`` where none).
    A file that holds the record is read as a run's resolved config, whether by ``--resume`` or
    by ``fle train --config RUN/config.yaml``: one reading of a run's settings."""
    settings = dict(data)
    record = settings.pop(RECORD_KEY, None) or {}
    if not isinstance(record, dict):
        raise RunError(f"{RECORD_KEY}: expected a mapping of library: release (what a run records), "
                       f"got {type(record).__name__}")
    settings.setdefault("recipe", legacy_recipe(settings))  # a run records its recipe since there were any
    settings.pop(LEGACY_KEY, None)
    return settings, {str(k): str(v) for k, v in record.items()}


def legacy_recipe(settings: dict[str, Any]) -> str:
    """The recipe of a file written before recipes: the one that fills the settings it lacks as
    they were filled then (the paper preset held the authors' details; ``algo_defaults: true``
    added fle's extensions; otherwise, and in runs made before either, the fields' own), so that
    a resume or a rerun never gets a recipe the run did not have."""
    if settings.get("preset") == "paper":
        return "paper"
    return "fle" if settings.get(LEGACY_KEY) in (True, "true") else "text"


class MetricsWriter:
    """``metrics.csv`` with a fixed header; each row is written and flushed whole. A resumed run
    whose file has another header (written before a column was added) is rewritten first with
    ``columns`` (and any old column not among them, last): its rows keep their values, empty in
    the new columns."""

    def __init__(self, path: Path, columns: list[str]):
        self.path = Path(path)
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:
            with open(self.path, newline="", encoding="utf-8") as fh:
                reader = csv.DictReader(fh)
                header, rows = reader.fieldnames or [], list(reader)
            if header != columns:
                columns = [*columns, *(c for c in header if c not in columns)]
                out = io.StringIO()
                w = csv.DictWriter(out, fieldnames=columns, lineterminator="\r\n")
                w.writeheader()
                w.writerows(rows)
                atomic_write_text(self.path, out.getvalue())
        self.columns = columns
        self.fh = open(self.path, "a", newline="", encoding="utf-8")
        self.writer = csv.DictWriter(self.fh, fieldnames=columns, extrasaction="ignore")
        if new:
            self.writer.writeheader()
            self.fh.flush()

    def write(self, row: dict[str, Any]) -> None:
        clean = {k: ("" if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        self.writer.writerow(clean)
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self) -> None:
        self.fh.close()


def read_metrics(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def last_metrics_row(path: Path) -> dict[str, float]:
    """The last row of ``metrics.csv``, numbers as floats (empty cells: NaN); {} without rows."""
    rows = read_metrics(path) if path.exists() else []
    if not rows:
        return {}
    def number(v):
        try:
            return float(v) if v not in ("", None) else math.nan
        except ValueError:
            return v

    return {k: number(v) for k, v in rows[-1].items()}


def truncate_metrics(path: Path, max_env_steps: int) -> None:
    """Drop rows logged after ``max_env_steps`` (they belong to steps a resume will redo), so
    that a resumed run has no duplicated rows."""
    if not path.exists():
        return
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        header = reader.fieldnames or []
        rows = [r for r in reader if r.get("env_steps") and int(r["env_steps"]) <= max_env_steps]
    out = io.StringIO()
    w = csv.DictWriter(out, fieldnames=header, lineterminator="\r\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, out.getvalue())
