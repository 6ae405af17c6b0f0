"""Trains BenchMARL's MADDPG on one VMAS task and records its evaluation returns; runs inside
BenchMARL's own virtual environment (``learn_benchmarl.py`` starts it there).

Like ``benchmarl_worker.py`` it must not import ``fle``: the reference shares no code with the
side it is compared against.

Usage::

    python benchmarl_learn_worker.py task-config TASK          # BenchMARL's yaml for vmas/TASK, as JSON
    python benchmarl_learn_worker.py learn '<settings JSON>'    # one run; writes settings['out']

Settings of ``learn`` (all required): task, n_agents, frames, eval_interval, eval_episodes, seed,
threads (int or null), share_params, out (a JSON file); optional: task_overrides (scenario settings
that replace the task yaml's). Everything else is BenchMARL 1.5.2's yaml
default (experiment, MADDPG, MLP of 256-256 tanh for both networks, the task's yaml), and the
file written records all of it as BenchMARL resolved it, so the side-by-side table is read from
BenchMARL, not assumed.

The evaluation return is the team's: each evaluation episode's rewards summed over its steps and
over the agents (what ``fle`` logs as ``eval/return_mean``), cut at the episode's first done as
BenchMARL's own logger cuts it. ``out`` is rewritten after every evaluation, so a run that is
stopped keeps the curve it made; ``"complete": true`` marks a finished one.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import sys
import tempfile
import time

from benchmarl.experiment.callback import Callback

from benchmarl_worker import _versions


def _plain(value):
    """A yaml/dataclass value as JSON can hold it (classes by name)."""
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return getattr(value, "__name__", repr(value))


class _Curve(Callback):
    """After every evaluation: the team return of each episode, the frames and the wall time."""

    def __init__(self, out: str, record: dict):
        super().__init__()
        self.out, self.record = out, record
        self.t0 = None

    def __getstate__(self):  # BenchMARL pickles its callbacks into the run folder
        return {"out": self.out}

    def on_setup(self):
        self.t0 = time.perf_counter()

    def on_evaluation_end(self, rollouts):
        exp = self.experiment
        returns = []
        for r in rollouts:
            done = r.get(("next", "done")).reshape(r.batch_size[0], -1).any(-1)
            first = done.nonzero()
            if first.numel():
                r = r[: int(first[0]) + 1]
            returns.append(sum(float(r.get(("next", g, "reward")).sum()) for g in exp.group_map))
        n = len(returns)
        mean = sum(returns) / n
        se = math.sqrt(sum((x - mean) ** 2 for x in returns) / (n - 1) / n) if n > 1 else 0.0
        self.record["evals"].append({"frames": int(exp.total_frames), "iteration": int(exp.n_iters_performed),
                                     "return_mean": mean, "return_se": se, "returns": returns,
                                     "wall_s": time.perf_counter() - self.t0})
        _write(self.out, self.record)


def _write(path: str, obj: dict) -> None:
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1, default=str)
    os.replace(tmp, path)


def _task(name: str):
    from benchmarl.environments import VmasTask

    try:
        return VmasTask[name.upper()].get_from_yaml()
    except KeyError:
        raise SystemExit(f"BenchMARL has no VMAS task {name!r}") from None


def _learn(s: dict) -> dict:
    import torch
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    if s["threads"] is not None:
        torch.set_num_threads(int(s["threads"]))
    exp = ExperimentConfig.get_from_yaml()
    exp.sampling_device = exp.train_device = exp.buffer_device = "cpu"
    exp.share_policy_params = bool(s["share_params"])
    exp.max_n_frames = int(s["frames"])
    exp.max_n_iters = None
    exp.evaluation_interval = int(s["eval_interval"])
    exp.evaluation_episodes = int(s["eval_episodes"])
    # BenchMARL evaluates only with a logger or its json on; the json goes to a temporary folder
    exp.loggers, exp.create_json, exp.render = [], True, False
    exp.checkpoint_interval, exp.checkpoint_at_end = 0, False
    save_dir = tempfile.mkdtemp(prefix="benchmarl-learn-", dir=os.getcwd())
    exp.save_folder = save_dir
    algo = MaddpgConfig.get_from_yaml()
    algo.share_param_critic = bool(s["share_params"])
    model = MlpConfig.get_from_yaml()  # 256-256 tanh, for the policy and (the same config) the critic
    task = _task(s["task"])
    task.config["n_agents"] = int(s["n_agents"])
    task.config.update(s.get("task_overrides") or {})

    record = {"complete": False, "settings": s, "versions": _versions(), "evals": [],
              "experiment": _plain(dataclasses.asdict(exp)), "algorithm": _plain(dataclasses.asdict(algo)),
              "model": _plain(dataclasses.asdict(model)), "task_config": _plain(dict(task.config)),
              "exploration_anneal_frames": exp.get_exploration_anneal_frames(on_policy=False)}
    curve = _Curve(s["out"], record)
    t0 = time.perf_counter()
    experiment = Experiment(task=task, algorithm_config=algo, model_config=model, critic_model_config=model,
                            seed=int(s["seed"]), config=exp, callbacks=[curve])
    record["setup_s"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        experiment.run()
    finally:
        shutil.rmtree(save_dir, ignore_errors=True)
    record.update(complete=True, wall_s=time.perf_counter() - t1, frames=int(experiment.total_frames),
                  optimizer_steps=int(experiment.n_iters_performed * exp.off_policy_n_optimizer_steps))
    record["frames_per_s"] = record["frames"] / record["wall_s"]
    _write(s["out"], record)
    return {"out": s["out"], "frames_per_s": record["frames_per_s"]}


def main(argv: list[str]) -> int:
    if argv[:1] == ["task-config"] and len(argv) == 2:
        print(json.dumps(_plain(dict(_task(argv[1]).config))))
        return 0
    if argv[:1] == ["learn"] and len(argv) == 2:
        print(json.dumps(_learn(json.loads(argv[1]))))
        return 0
    print("usage: benchmarl_learn_worker.py task-config TASK | learn '<settings JSON>'", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
