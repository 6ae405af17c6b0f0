"""Item 2 of the trainer benchmark: BenchMARL's MADDPG on PettingZoo Multi-Walker (2 walkers).

BenchMARL needs its own pins of torch, torchrl and tensordict, so it never runs in the project's
environment: ``refenv.ensure_venv`` creates (once, then reuses) an isolated virtual
environment, ``benchmarl-venv``, and :func:`benchmarl_rates`
runs ``benchmarl_worker.py`` with that environment's python as a subprocess, which prints one
JSON line. The worker builds the run with BenchMARL's Experiment API (``ExperimentConfig``,
``MaddpgConfig``, ``MlpConfig``, ``PettingZooTask.MULTIWALKER``) on CPU, with evaluation,
rendering, loggers, json output and checkpoints off, and stops after ``n_iters`` timed
iterations following one warm-up iteration (``max_n_iters = n_iters + 1``).

Settings (the fields of :class:`BenchmarlSettings`, checked as every config field is):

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

import dataclasses
import json
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from refenv import BenchError, ensure_venv, isolated_env, last_error_line

from fle.fields import ConfigError, F, coerce_fields

WORKER = Path(__file__).resolve().with_name("benchmarl_worker.py")

# torch is pinned to the version of the project's environment so that pip takes the CPU wheel
# already on this machine instead of resolving a multi-GB CUDA build; the other pins are the
# set known to install and run together with it.
BENCHMARL_REQUIREMENTS: tuple[str, ...] = (
    "torch==2.13.0",
    "benchmarl==1.5.2",
    "torchrl==0.11.1",
    "tensordict==0.11.0",
    "pettingzoo[sisl]==1.27.*",
    "vmas==1.5.2",  # the VMAS tasks of learn_benchmarl.py
)

N_WALKERS = 2
"""Our benchmark's Multi-Walker has 2 walkers; BenchMARL's task yaml defaults to 3."""

@dataclass
class BenchmarlSettings:
    # From BenchMARL 1.5.2's installed yaml: conf/model/layers/mlp.yaml (used for the policy and,
    # through conf/config.yaml's ``model@critic_model: layers/mlp``, for the critic too) ...
    actor_hidden: tuple[int, ...] = F((256, 256), "policy hidden sizes")
    critic_hidden: tuple[int, ...] = F((256, 256), "critic hidden sizes")
    activation: str = F("tanh", "hidden activation of both", choices=("relu", "tanh"))
    # ... and conf/experiment/base_experiment.yaml's off-policy block.
    batch_size: int = F(128, "transitions per optimiser step", min=1)
    frames_per_batch: int = F(6000, "frames collected per iteration", min=1)
    n_optimizer_steps: int = F(1000, "optimiser steps per iteration", min=1)
    n_envs: int = F(10, "environment copies", min=1)
    # BenchMARL shares policy and critic parameters by default; the benchmark does not.
    share_params: bool = F(False, "one policy and one critic for all agents")
    buffer_size: int = F(1_000_000, "replay capacity in frames", min=1)
    # Not a BenchMARL setting: one of its default iterations (6000 frames, 1000 steps) takes
    # half a minute or more on a 2-core CPU, so 2 timed iterations after the warm-up fit in a few
    # minutes.
    n_iters: int = F(2, "iterations timed after the warm-up", min=1)


BENCHMARL_DEFAULTS: dict[str, Any] = dataclasses.asdict(BenchmarlSettings())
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


def _check_settings(settings: dict[str, Any]) -> dict[str, Any]:
    """Defaults for missing keys, every value checked by its field; returns a clean copy."""
    s = dataclasses.asdict(coerce_fields(BenchmarlSettings, settings))
    s["actor_hidden"], s["critic_hidden"] = list(s["actor_hidden"]), list(s["critic_hidden"])
    if s["frames_per_batch"] % s["n_envs"]:
        # The collector steps all n_envs together, so a batch is a whole number of such steps.
        raise ConfigError(f"frames_per_batch ({s['frames_per_batch']}) must be a multiple of n_envs ({s['n_envs']})")
    if s["buffer_size"] < s["frames_per_batch"]:
        raise ConfigError(f"buffer_size ({s['buffer_size']}) is smaller than frames_per_batch")
    return s


def _last_json(text: str) -> dict | None:
    for line in reversed(text.splitlines()):
        try:
            obj = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(obj, dict):
            return obj
    return None


def ensure_benchmarl_venv() -> Path:
    return ensure_venv("benchmarl-venv", BENCHMARL_REQUIREMENTS)


def _run_worker(args: list[str], timeout: float) -> dict:
    py = ensure_benchmarl_venv()
    env = isolated_env()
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
            raise BenchError(
                f"BenchMARL's run did not finish a timed iteration within {timeout:.0f} s"
            ) from None
    result = _last_json(r.stdout)
    if result is not None and "error" in result:
        raise BenchError(f"BenchMARL's run failed: {result['error']}")
    if r.returncode != 0 or result is None:
        raise BenchError(f"BenchMARL's worker exited {r.returncode}: {last_error_line(r.stderr)}")
    return result


def benchmarl_rates(
    settings: dict[str, Any],
    seconds_budget: float,
    *,
    threads: int | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Frames and optimiser steps per second of BenchMARL's MADDPG on 2-walker Multi-Walker.

    ``settings`` takes the keys of :data:`BENCHMARL_DEFAULTS` (missing ones default to it).
    ``seconds_budget`` is the wall time for the worker process, start-up and warm-up included:
    the run stops before ``n_iters`` timed iterations when the next one would not fit (at least
    one is always timed; ``settings['n_iters']`` in the result says how many were), and the
    process is killed at ``1.5 * seconds_budget + 120`` s, keeping the iterations it finished
    (``killed_at_limit``); with none finished, :class:`BenchError` is raised. The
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
    ensure_benchmarl_venv()  # before the clock: installing is not part of the budget
    job = {**s, "n_walkers": N_WALKERS, "seed": int(seed), "threads": threads,
           "seconds_budget": float(seconds_budget)}
    t0 = time.perf_counter()
    out = _run_worker(["run", json.dumps(job)], 1.5 * seconds_budget + 120)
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
