"""Times BenchMARL's MADDPG on PettingZoo Multi-Walker; runs inside BenchMARL's own virtual env.

This file is executed as a script by ``benchmarl_ref.py`` with the python of the isolated
environment ``benchmarl-venv``. It must not import ``fle`` (that package is not
installed there, and the reference must not share code with the side it is compared against).

Usage::

    python benchmarl_worker.py run '<settings JSON>'

The last line on stdout is one JSON object (it also prints one, marked
``"partial": true``, after every timed iteration, so that a run killed at the parent's hard time
limit still reports what it finished); everything else BenchMARL prints is sent to stderr.

Settings (all required, the parent fills them in): actor_hidden, critic_hidden, activation
('relu'|'tanh'), batch_size, frames_per_batch, n_optimizer_steps, n_envs, share_params,
buffer_size, n_iters, n_walkers, seed, threads (int or null), seconds_budget (wall seconds for
this process; timing stops early, after at least one timed iteration, when the next iteration
would not fit).
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import shutil
import sys
import tempfile
import time

_START = time.perf_counter()

# The script only ever runs inside BenchMARL's environment, so benchmarl is importable here.
from benchmarl.experiment.callback import Callback  # noqa: E402


class _StopTiming(Exception):
    """Raised from the callback to end the experiment once the time budget is spent."""


def _versions() -> dict:
    out = {}
    for dist in ("benchmarl", "torchrl", "tensordict", "torch", "pettingzoo"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = None
    return out


class _Timer(Callback):
    """Timestamps the end of every iteration's training and counts frames and optimiser steps.

    Intervals between consecutive ends cover one whole iteration (weight sync, logging,
    collection, training), so their sum over the timed iterations is the wall time. It lives at
    module level because BenchMARL pickles its callbacks into the run folder.
    """

    def __init__(self, max_timed: int, budget: float):
        super().__init__()
        self.max_timed = max_timed
        self.budget = budget
        self.on_timed = None  # called after every timed iteration (the worker reports progress)
        self.ends: dict[int, float] = {}
        self.collected: dict[int, float] = {}
        self.frames: dict[int, int] = {}
        self.steps: dict[int, int] = {}

    def __getstate__(self):
        # Only the settings: the half-built experiment it points to is not ours to pickle.
        return {"max_timed": self.max_timed, "budget": self.budget}

    def on_batch_collected(self, batch):
        it = self.experiment.n_iters_performed
        self.collected[it] = time.perf_counter()
        self.frames[it] = int(batch.numel())

    def on_train_step(self, batch, group):
        it = self.experiment.n_iters_performed
        self.steps[it] = self.steps.get(it, 0) + 1
        return None

    def on_train_end(self, training_td, group):
        it = self.experiment.n_iters_performed
        self.ends[it] = time.perf_counter()  # the last group's end closes the iteration
        if group != list(self.experiment.train_group_map)[-1] or it == 0:
            return
        if self.on_timed is not None:
            self.on_timed()
        last = self.ends[it] - self.ends[it - 1]
        if it < self.max_timed and time.perf_counter() - _START + last > self.budget:
            raise _StopTiming  # the next iteration would not fit in the budget


def _sisl_only_env_table() -> None:
    """Let torchrl find Multi-Walker although PettingZoo's table of all environments fails.

    torchrl 0.11.1 looks tasks up in ``pettingzoo.utils.all_modules``, which in PettingZoo 1.27
    imports the Atari family and so fails without ``multi_agent_ale_py``; torchrl's fallback
    then imports ``pettingzoo.mpe``, which 1.27 replaced by a module raising ImportError (MPE
    moved to the separate ``mpe2`` package), and that error is not caught. Multi-Walker needs
    neither, so when the real table cannot be imported a stand-in holding the SISL family
    (which includes multiwalker_v9) is registered under the same name. Nothing else changes.
    """
    import types

    try:
        import pettingzoo.utils.all_modules  # noqa: F401
        return
    except ImportError:
        pass
    from pettingzoo.sisl.all_modules import sisl_environments

    stand_in = types.ModuleType("pettingzoo.utils.all_modules")
    stand_in.all_environments = dict(sisl_environments)
    sys.modules["pettingzoo.utils.all_modules"] = stand_in


def _run(s: dict) -> dict:
    import torch
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.environments import PettingZooTask
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    _sisl_only_env_table()
    if s["threads"] is not None:
        torch.set_num_threads(int(s["threads"]))
    activation = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh}[s["activation"]]
    budget = float(s["seconds_budget"])
    max_timed = int(s["n_iters"])

    # Start from BenchMARL's yaml defaults and change only what the benchmark fixes, so that any
    # default we do not set (lr, gamma, tau, clipping, exploration...) stays BenchMARL's own.
    exp = ExperimentConfig.get_from_yaml()
    exp.sampling_device = exp.train_device = exp.buffer_device = "cpu"
    exp.share_policy_params = bool(s["share_params"])
    exp.off_policy_collected_frames_per_batch = int(s["frames_per_batch"])
    exp.off_policy_n_envs_per_worker = int(s["n_envs"])
    exp.off_policy_n_optimizer_steps = int(s["n_optimizer_steps"])
    exp.off_policy_train_batch_size = int(s["batch_size"])
    exp.off_policy_memory_size = int(s["buffer_size"])
    # One warm-up iteration plus the timed ones; max_n_frames must be unset or it would win.
    exp.max_n_iters = max_timed + 1
    exp.max_n_frames = None
    # Nothing but collection and training: no evaluation, rendering, loggers, json or checkpoints.
    exp.evaluation = False
    exp.render = False
    exp.loggers = []
    exp.create_json = False
    exp.checkpoint_interval = 0
    exp.checkpoint_at_end = False
    # BenchMARL always writes a run folder (config.pkl). It goes under the working directory,
    # which the parent makes a temporary one, so it is removed even if this process is killed.
    save_dir = tempfile.mkdtemp(prefix="benchmarl-run-", dir=os.getcwd())
    exp.save_folder = save_dir

    algo = MaddpgConfig.get_from_yaml()
    algo.share_param_critic = bool(s["share_params"])
    actor = MlpConfig(num_cells=list(s["actor_hidden"]), layer_class=torch.nn.Linear,
                      activation_class=activation)
    critic = MlpConfig(num_cells=list(s["critic_hidden"]), layer_class=torch.nn.Linear,
                       activation_class=activation)
    task = PettingZooTask.MULTIWALKER.get_from_yaml()
    default_walkers = task.config.get("n_walkers")
    task.config["n_walkers"] = int(s["n_walkers"])

    timer = _Timer(max_timed, budget)
    t_setup = time.perf_counter()
    experiment = Experiment(task=task, algorithm_config=algo, model_config=actor,
                            critic_model_config=critic, seed=int(s["seed"]), config=exp,
                            callbacks=[timer])
    setup_s = time.perf_counter() - t_setup

    def summary(stopped_early: bool, partial: bool) -> dict:
        timed = sorted(i for i in timer.ends if i >= 1 and i - 1 in timer.ends)
        if not timed:
            raise RuntimeError("no timed iteration completed")
        wall = timer.ends[timed[-1]] - timer.ends[0]
        frames = sum(timer.frames[i] for i in timed)
        steps = sum(timer.steps.get(i, 0) for i in timed)
        collect = sum(timer.collected[i] - timer.ends[i - 1] for i in timed)
        used = dict(s)
        used["n_iters"] = len(timed)
        return {
            "frames_per_s": frames / wall,
            "updates_per_s": steps / wall,
            "frames": frames,
            "optimizer_steps": steps,
            "wall_s": wall,
            "collect_s": collect,
            "train_s": wall - collect,
            "setup_s": setup_s,
            "warmup_s": timer.ends[0] - (t_setup + setup_s),
            "n_iters_timed": len(timed),
            # Per timed iteration, to show how steady the machine was: [wall, collection] s.
            "iterations_s": [[timer.ends[i] - timer.ends[i - 1], timer.collected[i] - timer.ends[i - 1]]
                             for i in timed],
            "stopped_early": stopped_early,
            "partial": partial,
            "group_map": {g: list(a) for g, a in experiment.group_map.items()},
            "default_n_walkers": default_walkers,
            "settings": used,
            "versions": _versions(),
        }

    # A line after every timed iteration: if the parent has to kill this process at its hard
    # time limit, the iterations finished so far still count.
    timer.on_timed = lambda: _emit(summary(stopped_early=False, partial=True))
    stopped_early = False
    try:
        experiment.run()
    except _StopTiming:
        stopped_early = True  # run() has closed the experiment before re-raising
    finally:
        shutil.rmtree(save_dir, ignore_errors=True)
    return summary(stopped_early, partial=False)


_RESULT_STREAM = None


def _emit(obj: dict) -> None:
    """One JSON line on the result stream (the real stdout)."""
    print(json.dumps(obj, default=str), file=_RESULT_STREAM or sys.stdout, flush=True)


def main(argv: list[str]) -> int:
    # Keep file descriptor 1 for the result alone: torchrl's logger writes INFO lines straight to
    # the stdout stream it captured at import, so redirecting sys.stdout would not be enough.
    sys.stdout.flush()
    result_fd = os.dup(1)
    os.dup2(2, 1)
    global _RESULT_STREAM
    _RESULT_STREAM = os.fdopen(result_fd, "w")
    try:
        if argv[:1] == ["run"] and len(argv) == 2:
            result = _run(json.loads(argv[1]))
        else:
            print("usage: benchmarl_worker.py run '<settings JSON>'", file=sys.stderr)
            return 2
    except BaseException as err:  # also as JSON, so the parent can show one line
        _emit({"error": f"{type(err).__name__}: {err}"})
        raise
    _emit(result)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
