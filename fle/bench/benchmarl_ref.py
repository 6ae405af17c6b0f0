"""Reference 2 of ``fle bench train``: BenchMARL's MADDPG on PettingZoo Multi-Walker (2 walkers).

BenchMARL needs its own pins of torch, torchrl and tensordict, so it never runs in the project's
environment: :func:`ensure_benchmarl_venv` creates (once, then reuses) an isolated virtual
environment under ``.bench/benchmarl-venv`` in the project root, and :func:`benchmarl_rates`
runs ``_benchmarl_worker.py`` with that environment's python as a subprocess, which prints one
JSON line. The worker builds the run with BenchMARL's Experiment API (``ExperimentConfig``,
``MaddpgConfig``, ``MlpConfig``, ``PettingZooTask.MULTIWALKER``) on CPU, with evaluation,
rendering, loggers, json output and checkpoints off, and stops after ``n_iters`` timed
iterations following one warm-up iteration (``max_n_iters = n_iters + 1``).

Settings (the keys of :data:`BENCHMARL_DEFAULTS`):

``actor_hidden``, ``critic_hidden``
    hidden layer sizes of BenchMARL's ``Mlp`` for the policy and the centralised critic;
``activation``
    ``'relu'`` or ``'tanh'``, for both networks;
``batch_size``
    ``off_policy_train_batch_size``: transitions per optimiser step;
``frames_per_batch``
    ``off_policy_collected_frames_per_batch``: environment steps collected per iteration,
    summed over the ``n_envs`` environments (must be a multiple of ``n_envs``);
``n_optimizer_steps``
    ``off_policy_n_optimizer_steps``: optimiser steps per iteration (each updates every
    agent's actor and critic once and then the targets);
``n_envs``
    ``off_policy_n_envs_per_worker``: Multi-Walker is not vectorised, so BenchMARL steps this
    many copies one after the other (torchrl ``SerialEnv``);
``share_params``
    both ``share_policy_params`` and MADDPG's ``share_param_critic`` (False: one actor and one
    critic per agent, as in our trainer);
``buffer_size``
    ``off_policy_memory_size``, replay capacity in frames;
``n_iters``
    iterations to time after the warm-up one.

Rates: ``frames_per_s`` = collected frames / wall time and ``updates_per_s`` = optimiser steps
/ wall time, both over the timed iterations, wall time covering collection and training alike
(measured between the ends of consecutive iterations' training, with a BenchMARL callback).
Everything not in the settings (lr, gamma, Polyak tau, gradient clipping, exploration noise,
the Multi-Walker task options other than ``n_walkers``) stays at BenchMARL's yaml defaults.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = [
    "BENCHMARL_DEFAULTS",
    "BENCHMARL_REQUIREMENTS",
    "BenchmarlError",
    "benchmarl_defaults_from_source",
    "benchmarl_rates",
    "ensure_benchmarl_venv",
    "paper_settings",
]

PROJECT_ROOT = Path(__file__).resolve().parents[2]
VENV_DIR = PROJECT_ROOT / ".bench" / "benchmarl-venv"
WORKER = Path(__file__).resolve().with_name("_benchmarl_worker.py")

# torch is pinned to the version of the project's environment so that pip takes the CPU wheel
# already on this machine instead of resolving a multi-GB CUDA build; the other pins are the
# set known to install and run together with it.
BENCHMARL_REQUIREMENTS: tuple[str, ...] = (
    "torch==2.13.0",
    "benchmarl==1.5.2",
    "torchrl==0.11.1",
    "tensordict==0.11.0",
    "pettingzoo[sisl]==1.27.*",
)

N_WALKERS = 2
"""Our benchmark's Multi-Walker has 2 walkers; BenchMARL's task yaml defaults to 3."""

BENCHMARL_DEFAULTS: dict[str, Any] = {
    # From BenchMARL 1.5.2's installed yaml: conf/model/layers/mlp.yaml (used for the policy and,
    # through conf/config.yaml's ``model@critic_model: layers/mlp``, for the critic too) ...
    "actor_hidden": [256, 256],
    "critic_hidden": [256, 256],
    "activation": "tanh",
    # ... and conf/experiment/base_experiment.yaml's off-policy block.
    "batch_size": 128,
    "frames_per_batch": 6000,
    "n_optimizer_steps": 1000,
    "n_envs": 10,
    # BenchMARL shares policy and critic parameters by default; the benchmark does not.
    "share_params": False,
    "buffer_size": 1_000_000,
    # Not a BenchMARL setting: one of its default iterations (6000 frames, 1000 steps) took
    # 32-52 s on this 2-core CPU (far longer while other jobs crowded it), so 2 timed
    # iterations after the warm-up fit in ~2-3 minutes.
    "n_iters": 2,
}

_KEYS = tuple(BENCHMARL_DEFAULTS)


def paper_settings() -> dict[str, Any]:
    """The paper's network and batch sizes in BenchMARL, one optimiser step per collected frame.

    Actor [512, 128], critic [1024, 512, 256], ReLU, batches of 1000 and a replay of 900 000
    frames, as the ``paper`` preset of our config. The paper updates once per environment step,
    so ``n_optimizer_steps == frames_per_batch``. At these sizes one BenchMARL optimiser step
    does over 20 GFLOP of matmuls for 2 agents and took ~0.5 s on this 2-core CPU (1 thread,
    machine shared with other jobs), so an iteration is kept to 100 frames (10 steps of each of
    10 environments) and 100 steps, ~30-55 s; the warm-up and 3 timed iterations took 199 s.
    """
    return {
        "actor_hidden": [512, 128],
        "critic_hidden": [1024, 512, 256],
        "activation": "relu",
        "batch_size": 1000,
        "frames_per_batch": 100,
        "n_optimizer_steps": 100,
        "n_envs": 10,
        "share_params": False,
        "buffer_size": 900_000,
        "n_iters": 3,
    }


class BenchmarlError(RuntimeError):
    """BenchMARL's environment could not be set up, or its run failed; the message says why."""


def _check_settings(settings: dict[str, Any]) -> dict[str, Any]:
    """Defaults for missing keys, then types and ranges; returns a clean copy."""
    unknown = set(settings) - set(_KEYS)
    if unknown:
        raise ValueError(f"unknown BenchMARL settings {sorted(unknown)}; valid: {', '.join(_KEYS)}")
    s = {**BENCHMARL_DEFAULTS, **settings}

    def positive_int(name):
        v = s[name]
        if not isinstance(v, int) or isinstance(v, bool) or v < 1:
            raise ValueError(f"{name}: expected a positive integer, got {v!r}")

    for name in ("batch_size", "frames_per_batch", "n_optimizer_steps", "n_envs", "buffer_size", "n_iters"):
        positive_int(name)
    for name in ("actor_hidden", "critic_hidden"):
        v = s[name]
        if not isinstance(v, (list, tuple)) or not v or not all(
            isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in v
        ):
            raise ValueError(f"{name}: expected a non-empty list of positive integers, got {v!r}")
        s[name] = list(v)
    if s["activation"] not in ("relu", "tanh"):
        raise ValueError(f"activation: expected 'relu' or 'tanh', got {s['activation']!r}")
    if not isinstance(s["share_params"], bool):
        raise ValueError(f"share_params: expected true or false, got {s['share_params']!r}")
    if s["frames_per_batch"] % s["n_envs"]:
        # The collector steps all n_envs together, so a batch is a whole number of such steps.
        raise ValueError(
            f"frames_per_batch ({s['frames_per_batch']}) must be a multiple of n_envs ({s['n_envs']})"
        )
    if s["buffer_size"] < s["frames_per_batch"]:
        raise ValueError(f"buffer_size ({s['buffer_size']}) is smaller than frames_per_batch")
    return s


def _venv_python(venv_dir: Path) -> Path:
    return venv_dir / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def _isolated_env() -> dict[str, str]:
    """This process's environment minus what would let the project's packages leak into BenchMARL's."""
    env = dict(os.environ)
    for var in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP"):
        env.pop(var, None)
    return env


def _last_error_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in reversed(lines):
        if "error" in ln.lower():
            return ln
    return lines[-1] if lines else "(no output)"


def ensure_benchmarl_venv(venv_dir: Path | str | None = None, quiet: bool = True) -> Path:
    """The python of BenchMARL's isolated environment, creating the environment if needed.

    Created with ``python -m venv`` and ``pip install`` of :data:`BENCHMARL_REQUIREMENTS`; a
    marker file holding those requirements is written only after a successful install, so an
    environment is reused when its marker matches and repaired (pip install again) otherwise,
    e.g. after an interrupted install or a change of pins. pip's output goes to
    ``install.log`` next to the environment. Raises :class:`BenchmarlError` with pip's error
    line when the install fails.
    """
    venv_dir = Path(venv_dir) if venv_dir is not None else VENV_DIR
    py = _venv_python(venv_dir)
    marker = venv_dir / ".fle-requirements"
    wanted = "\n".join(BENCHMARL_REQUIREMENTS) + "\n"
    if py.exists() and marker.exists() and marker.read_text() == wanted:
        return py
    venv_dir.parent.mkdir(parents=True, exist_ok=True)
    log_path = venv_dir.parent / (venv_dir.name + "-install.log")
    with open(log_path, "w") as log:
        if not py.exists():
            if not quiet:
                print(f"creating BenchMARL's environment in {venv_dir} ...", file=sys.stderr)
            r = subprocess.run([sys.executable, "-m", "venv", str(venv_dir)], stdout=log,
                               stderr=subprocess.STDOUT, env=_isolated_env())
            if r.returncode != 0:
                raise BenchmarlError(
                    f"python -m venv {venv_dir} failed (exit {r.returncode}); see {log_path}"
                )
        if not quiet:
            print(f"installing {' '.join(BENCHMARL_REQUIREMENTS)} (log: {log_path}) ...", file=sys.stderr)
        r = subprocess.run(
            [str(py), "-m", "pip", "install", "--disable-pip-version-check", *BENCHMARL_REQUIREMENTS],
            stdout=log, stderr=subprocess.STDOUT, env=_isolated_env(), cwd=venv_dir,
        )
    if r.returncode != 0:
        raise BenchmarlError(
            f"pip install into {venv_dir} failed (exit {r.returncode}): "
            f"{_last_error_line(log_path.read_text(errors='replace'))} (full log: {log_path})"
        )
    marker.write_text(wanted)
    return py


def _last_json(text: str) -> dict | None:
    for line in reversed(text.splitlines()):
        try:
            obj = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(obj, dict):
            return obj
    return None


def _run_worker(args: list[str], timeout: float, venv_dir: Path | str | None) -> dict:
    py = ensure_benchmarl_venv(venv_dir)
    env = _isolated_env()
    env["TQDM_DISABLE"] = "1"  # BenchMARL's progress bar would only fill the captured stderr
    with tempfile.TemporaryDirectory(prefix="benchmarl-ref-") as cwd:
        try:
            r = subprocess.run([str(py), str(WORKER), *args], capture_output=True, text=True,
                               timeout=timeout, cwd=cwd, env=env)
        except subprocess.TimeoutExpired as exc:
            # The worker prints a partial result after every timed iteration: use the last one.
            out = exc.stdout.decode(errors="replace") if isinstance(exc.stdout, bytes) else (exc.stdout or "")
            partial = _last_json(out)
            if partial is not None and "error" not in partial:
                partial["stopped_early"] = True
                return partial
            raise BenchmarlError(
                f"BenchMARL's run did not finish a timed iteration within {timeout:.0f} s"
            ) from None
    result = _last_json(r.stdout)
    if result is not None and "error" in result:
        raise BenchmarlError(f"BenchMARL's run failed: {result['error']}")
    if r.returncode != 0 or result is None:
        raise BenchmarlError(f"BenchMARL's worker exited {r.returncode}: {_last_error_line(r.stderr)}")
    return result


def benchmarl_rates(
    settings: dict[str, Any],
    seconds_budget: float,
    *,
    threads: int | None = None,
    seed: int = 0,
    venv_dir: Path | str | None = None,
) -> dict[str, Any]:
    """Frames and optimiser steps per second of BenchMARL's MADDPG on 2-walker Multi-Walker.

    ``settings`` takes the keys of :data:`BENCHMARL_DEFAULTS` (missing ones default to it).
    ``seconds_budget`` is the wall time for the worker process, start-up and warm-up included:
    the run stops before ``n_iters`` timed iterations when the next one would not fit (at least
    one is always timed; ``settings['n_iters']`` in the result says how many were), and the
    process is killed at ``1.5 * seconds_budget + 120`` s, keeping the iterations it finished
    (``killed_at_limit``); with none finished, :class:`BenchmarlError` is raised. The
    environment is created first if needed (minutes, not counted in the budget). ``threads``
    sets torch's thread count in the worker (None: torch's default).

    Frames are environment steps (one step of one Multi-Walker copy, all walkers acting);
    one optimiser step updates every agent's actor and critic once, then the targets.

    Returns ``frames_per_s``, ``updates_per_s``, ``settings`` (as used), ``versions``
    (benchmarl, torchrl, tensordict, torch, pettingzoo) and details: ``frames``,
    ``optimizer_steps``, ``wall_s``, ``collect_s``, ``train_s``, ``setup_s``, ``warmup_s``,
    ``iterations_s`` ([wall, collection] seconds of each timed iteration),
    ``process_s``, ``stopped_early``, ``killed_at_limit``, ``group_map``, ``n_walkers``,
    ``default_n_walkers`` (BenchMARL's) and ``threads``.
    """
    s = _check_settings(dict(settings))
    if not seconds_budget > 0:
        raise ValueError(f"seconds_budget: expected a positive number, got {seconds_budget!r}")
    if threads is not None and (not isinstance(threads, int) or isinstance(threads, bool) or threads < 1):
        raise ValueError(f"threads: expected a positive integer or None, got {threads!r}")
    ensure_benchmarl_venv(venv_dir)  # before the clock: installing is not part of the budget
    job = {**s, "n_walkers": N_WALKERS, "seed": int(seed), "threads": threads,
           "seconds_budget": float(seconds_budget)}
    t0 = time.perf_counter()
    out = _run_worker(["run", json.dumps(job)], 1.5 * seconds_budget + 120, venv_dir)
    used = {k: out["settings"][k] for k in _KEYS}
    return {
        "frames_per_s": out["frames_per_s"],
        "updates_per_s": out["updates_per_s"],
        "settings": used,
        "versions": out["versions"],
        "frames": out["frames"],
        "optimizer_steps": out["optimizer_steps"],
        "wall_s": out["wall_s"],
        "collect_s": out["collect_s"],
        "train_s": out["train_s"],
        "setup_s": out["setup_s"],
        "warmup_s": out["warmup_s"],
        "iterations_s": out["iterations_s"],
        "process_s": time.perf_counter() - t0,
        "stopped_early": out["stopped_early"],
        "killed_at_limit": bool(out.get("partial", False)),
        "group_map": out["group_map"],
        "n_walkers": out["settings"]["n_walkers"],
        "default_n_walkers": out["default_n_walkers"],
        "threads": threads,
    }


def benchmarl_defaults_from_source(venv_dir: Path | str | None = None) -> dict[str, Any]:
    """BenchMARL's defaults read from its installed yaml by the worker (to check the table above).

    Returns the ``experiment``, ``maddpg``, ``mlp`` and ``multiwalker`` defaults and versions.
    """
    return _run_worker(["defaults"], 300, venv_dir)
