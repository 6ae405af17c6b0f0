"""Training: ``train()`` reads like a table of contents; the detail lives below it."""

from __future__ import annotations

import math
import random
import signal
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from fle.algos import ALGOS, unread
from fle.algos.exploration import EXPLORE_COLUMNS
from fle.buffer import ReplayBuffer
from fle.config import FORKABLE, Config, build_config, identity, to_dict
from fle.diagnostics import PROBE_COPIES, PROBE_SEED_OFFSET, latent_diagnostics, probe_states
from fle.envs.registry import get_env_spec, resolve_settings
from fle.envs.spec import EnvError
from fle.evalmodes import EvalMode, eval_prefix
from fle.envs.subproc import SubprocVec
from fle.fields import ConfigError, did_you_mean
from fle.system import available_memory, tune_allocator
from fle.runs import (CHECKPOINT_FORMAT, MetricsWriter, RunError, RunFolder, last_metrics_row, load_checkpoint,
                      run_settings, save_checkpoint, truncate_metrics)


class NumericalFault(RuntimeError):
    """A non-finite loss, action or observation: the run stops, its last checkpoint intact."""


# -- making things ----------------------------------------------------------------------------
def make_config(*layers: dict) -> Config:
    """The config of a run: ``build_config``'s layers (defaults < preset < recipe < file < flags <
    --set), then checked against the registries: the algorithm, and the environment with its
    preset, agent count and settings."""
    cfg = build_config(*layers)
    if cfg.algo not in ALGOS:
        raise ConfigError(f"algo: unknown '{cfg.algo}'{did_you_mean(cfg.algo, ALGOS)}, "
                          f"choose one of {', '.join(ALGOS)}")
    if cfg.mi_reads != "joint" and "mi_reads" not in unread(cfg.algo):
        if cfg.mi_coef == 0:
            raise ConfigError(f"mi_reads: {cfg.mi_reads!r} chooses what the latent-usage term reads, and mi_coef "
                              "is 0 (the term is off): set mi_coef > 0 or leave mi_reads out")
        if not ALGOS[cfg.algo].cls.shared_latent:
            raise ConfigError(f"mi_reads: {cfg.mi_reads!r} rewards a reading of z_g the team shares, and "
                              f"{cfg.algo} draws a latent per agent: use 'joint' (or algo fle)")
    try:
        spec = get_env_spec(cfg.env)
        if cfg.env_preset != "default" and cfg.env_preset not in spec.presets:
            raise ConfigError(f"env_preset: env '{cfg.env}' has no preset {cfg.env_preset!r}; choose one of "
                              f"{', '.join(['default', *spec.presets])}")
        resolve_settings(spec, cfg.agents, cfg.env_preset, cfg.env_settings)
    except EnvError as exc:
        raise ConfigError(str(exc)) from None
    return cfg


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise RunError(f"device: '{name}' asked for, but no CUDA device is available; use auto or cpu")
    return torch.device(name)


def seed_everything(seed: int) -> np.random.Generator:
    random.seed(seed)
    torch.manual_seed(seed)
    return np.random.default_rng(seed)


def make_env(cfg: Config, n_envs: int, seed: int | None, workers: int = 0):
    """The batched env; a foreign (PettingZoo) one in ``workers`` processes when asked."""
    spec = get_env_spec(cfg.env)
    settings = resolve_settings(spec, cfg.agents, cfg.env_preset, cfg.env_settings)
    if workers > 0 and not spec.vectorised and n_envs > 1:
        return SubprocVec(cfg.env, settings, cfg.agents, n_envs, seed, workers)
    return spec.make_vec(settings, cfg.agents, n_envs, seed)


def make_learner(cfg: Config, env, device: torch.device):
    return ALGOS[cfg.algo].cls(cfg, env.n_agents, env.obs_dim, env.act_dim, device)


class Trained:
    """A run read back for use after training (``fle eval``, ``fle probe --run``, ``fle inspect``,
    ``fle render``, scripts): its folder, config and one checkpoint's path. The checkpoint itself is
    read when first needed (``state``, ``env_steps``, ``learner``), so that a caller's cheap checks
    of its own options against the config fail before a large file is loaded."""

    def __init__(self, run: RunFolder, cfg: Config, path: Path, flag: str = ""):
        self.run, self.cfg, self.path = run, cfg, path
        self.flag = flag  # the option that named the folder, which prefixes the errors
        self._state: dict | None = None

    def _error(self, message: str) -> RunError:
        return RunError(f"{self.flag}: {message}" if self.flag else message)

    @property
    def state(self) -> dict:
        if self._state is None:
            try:
                state = load_checkpoint(self.path)
            except RunError as exc:
                raise self._error(str(exc)) from None
            try:
                int(state["counters"]["env_steps"])
            except (KeyError, TypeError, ValueError):
                raise self._error(f"checkpoint '{self.path}' has no env-step counter: not a complete fle "
                                  "checkpoint") from None
            self._state = state
        return self._state

    def replace(self, cfg: Config | None = None, state: dict | None = None) -> Trained:
        """The same run read for ``cfg`` (one that differs in its exploration only) or with
        ``state`` for its checkpoint's (a caller that edits the weights)."""
        other = Trained(self.run, self.cfg if cfg is None else cfg, self.path, self.flag)
        other._state = self._state if state is None else state
        return other

    @property
    def env_steps(self) -> int:
        return int(self.state["counters"]["env_steps"])

    def learner(self, env=None, device: torch.device | None = None) -> torch.nn.Module:
        """A learner for the run's config holding the checkpoint's weights, optimisers and
        normalisers, built for ``env`` (default: one copy of the run's env; the learner reads only
        its dimensions) on ``device`` (default: the run's). Built anew at each call, so that a
        caller that seeds first draws its learner's initial weights in its own order."""
        state = self.state
        own = env is None
        env = make_env(self.cfg, 1, self.cfg.seed) if own else env
        try:
            learner = make_learner(self.cfg, env, resolve_device(self.cfg.device) if device is None else device)
        finally:
            if own:
                env.close()
        try:
            learner.load_full_state(state["learner"])
        except (KeyError, RuntimeError, ValueError, TypeError) as exc:
            raise self._error(f"checkpoint '{self.path}' does not match this run's config "
                              f"({type(exc).__name__})") from None
        return learner


def read_trained(run_dir, checkpoint: str = "latest", flag: str = "") -> Trained:
    """The run's config and the path of its ``checkpoint`` ('latest' or 'best'), checked: each
    failure is one ``RunError`` (no folder, no config, no such checkpoint; a damaged one when it is
    first read), prefixed by ``flag``, the option that named the folder, where there is one."""
    try:
        run = RunFolder(run_dir)
        if not run.path.is_dir():
            raise RunError(f"'{run.path}' is not a folder")
        cfg = make_config(run.read_config())
        path = run.best if checkpoint == "best" else run.latest
        if not path.is_file():
            raise RunError(f"'{run.path}' has no {checkpoint} checkpoint ({path.name})")
    except RunError as exc:
        if not flag:
            raise
        raise RunError(f"{flag}: {exc}") from None
    return Trained(run, cfg, path, flag)


def make_buffer(cfg: Config, env) -> ReplayBuffer:
    return ReplayBuffer(cfg.buffer_size, cfg.n_envs, env.n_agents, env.obs_dim, env.act_dim,
                        float16_obs=cfg.replay_float16)


def metric_columns(learner, env) -> list[str]:
    """The header of metrics.csv. The exploration columns are every learner's, whatever its
    ``log_columns``; the other evaluation modes come last, so that the columns a run had before
    they were logged keep their places."""
    prefixes = [eval_prefix(m, learner.primary_eval_mode) for m in logged_modes(learner)]
    stats = [f"train/{k}" for k in env.episode_stat_names]
    evals = {p: [f"{p}/return_mean", f"{p}/return_se", *(f"{p}/{k}" for k in env.episode_stat_names),
                 *(f"{p}/mode_{k}" for k in get_env_spec(learner.cfg.env).mode_names)] for p in prefixes}
    return ["env_steps", "episodes", "updates", "wall_s", "steps_per_s", "train/episode_return",
            *stats, *evals[prefixes[0]], *learner.log_columns(), *EXPLORE_COLUMNS,
            *(c for p in prefixes[1:] for c in evals[p])]


def logged_modes(learner) -> list[EvalMode]:
    """The modes each evaluation plays (``eval_modes``): the primary one first, then with
    'all' the learner's others."""
    primary = learner.primary_eval_mode
    if learner.cfg.eval_modes == "primary":
        return [primary]
    return [primary, *(m for m in learner.eval_modes if m != primary)]


# Bytes per critic parameter: the parameter, its target copy, its gradient and Adam's two moments.
BYTES_PER_CRITIC_PARAM = 4 * 5


def _size(nbytes: int) -> str:
    return f"{nbytes / 2**30:.1f} GiB" if nbytes >= 2**30 else f"{nbytes / 2**20:.0f} MiB"


def check_memory(cfg: Config, env, device: torch.device) -> None:
    """Refuse, before anything is allocated, a run whose critics and replay buffer cannot fit:
    with many agents the N centralised critics (N^2 parameters) would otherwise fill memory
    until the system kills the process, with no error the user can read."""
    free = available_memory(device)
    if free is None:
        return
    critics = ALGOS[cfg.algo].cls.critic_numel(cfg, env.n_agents, env.obs_dim, env.act_dim) * BYTES_PER_CRITIC_PARAM
    replay = 0
    if device.type == "cpu":  # the replay buffer stays in host memory, filled up to the run's steps
        per = ReplayBuffer.bytes_per_transition(env.n_agents, env.obs_dim, env.act_dim, cfg.replay_float16)
        replay = per * min(cfg.buffer_size, cfg.steps)
    if critics + replay > free:
        raise ConfigError(
            f"this run needs at least {_size(critics + replay)} ({_size(critics)} for the {env.n_agents} agents' "
            f"critics and their optimiser state, growing as agents^2, {_size(replay)} of replay buffer) and "
            f"{device.type} has {_size(free)} available: use fewer agents, a smaller critic_hidden or buffer_size")


def make_loop(cfg: Config, device: torch.device) -> "TrainLoop":
    """Seeded env, learner (exploring), replay buffer, ready to iterate."""
    rng = seed_everything(cfg.seed)
    env = make_env(cfg, cfg.n_envs, cfg.seed, cfg.env_workers)
    try:
        check_memory(cfg, env, device)  # `fle train` checked it before the run folder; a resume may be elsewhere
    except ConfigError:
        env.close()  # its worker processes, where it has them
        raise
    learner = make_learner(cfg, env, device)
    learner.start_exploring(cfg.n_envs, rng)  # OU noise shares the replay sampling's generator
    return TrainLoop(cfg, env, learner, make_buffer(cfg, env), rng, Counters(), device)


# -- the loop ---------------------------------------------------------------------------------
@dataclass
class Counters:
    env_steps: int = 0
    episodes: int = 0
    iteration: int = 0
    updates: int = 0
    wall_s: float = 0.0
    best_eval: float = -math.inf
    last_log: int = 0
    last_eval: int = 0
    last_ckpt: int = 0


class StopRequested:
    """Ctrl-C (SIGINT) or SIGTERM: finish the current step, checkpoint, exit cleanly."""

    def __init__(self):
        self.requested = False
        self.signal = ""  # its name, recorded in run.json (the CLI exits 130 after a SIGINT)

    def __enter__(self):
        self._old = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def _handle(self, signum, frame):
        self.requested = True
        self.signal = signal.Signals(signum).name

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


def train(cfg: Config, run: RunFolder, resume: bool = False, log=print, fork: RunFolder | None = None) -> dict:
    """Train ``cfg`` into ``run``; returns the final metrics row. ``resume`` continues ``run``
    from its own checkpoint, ``fork`` starts it from another run's (``restore``)."""
    device = resolve_device(cfg.device)
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    tune_allocator()
    loop = make_loop(cfg, device)
    env, learner, counters = loop.env, loop.learner, loop.c
    obs = env.reset(seed=cfg.seed)
    if resume or fork:
        obs = restore(run, cfg, loop, log, source=fork)
    if cfg.checkpoint_replay and (reach := loop.buffer.nbytes_at(cfg.steps)) > cfg.replay_max_mb * 2**20:
        log(f"note: the replay buffer reaches {reach / 2**20:.0f} MiB in this run, above replay_max_mb "
            f"({cfg.replay_max_mb:g} MiB): once it fills past that, checkpoints leave it out and a resume "
            f"restarts it empty (a valid run, not bitwise the uninterrupted one)")
    run.checkpoints.mkdir(parents=True, exist_ok=True)
    with StopRequested() as stop:  # from the run's first file on: a Ctrl-C stops at a checkpoint
        metrics = MetricsWriter(run.metrics, metric_columns(learner, env))
        tb = make_tensorboard(run, purge_step=counters.env_steps if resume or fork else None)
        run.set_status(status="running", env_steps=counters.env_steps)
        try:
            with make_progress(cfg, counters) as bar:
                row = {}
                while counters.env_steps < cfg.steps and not stop.requested:
                    obs = loop.iterate(obs)                             # COLLECT + UPDATE
                    bar.update(cfg.n_envs)
                    if counters.env_steps - counters.last_log >= cfg.log_every or counters.env_steps >= cfg.steps:
                        row = loop.log_row(evaluate_now=loop.eval_due())  # LOG (+ EVAL)
                        metrics.write(row)
                        write_tensorboard(tb, row)
                        bar.set_postfix_str(format_postfix(row))
                        if row.get("eval/return_mean") is not None and not math.isnan(row["eval/return_mean"]) \
                                and row["eval/return_mean"] > counters.best_eval:
                            counters.best_eval = row["eval/return_mean"]
                            checkpoint(run, cfg, loop, obs, run.best)
                    if counters.env_steps - counters.last_ckpt >= cfg.checkpoint_every:
                        checkpoint(run, cfg, loop, obs, run.latest)
            checkpoint(run, cfg, loop, obs, run.latest)
            done = counters.env_steps >= cfg.steps
            if not row and done:  # resumed from the final checkpoint: the last row is already logged
                row = last_metrics_row(run.metrics)
            run.set_status(status="complete" if done else "stopped", env_steps=counters.env_steps,
                           stopped_by="" if done else stop.signal)
            if not done:
                log(f"stopped at {counters.env_steps} env steps; resume with: fle train --resume {run.path}")
            return row
        except NumericalFault as fault:
            run.set_status(status="failed", reason=str(fault), env_steps=counters.env_steps)
            raise
        finally:
            metrics.close()
            tb.close()
            env.close()


class TrainLoop:
    """One iteration = one batched env step for all n_envs copies, then the scheduled updates."""

    def __init__(self, cfg, env, learner, buffer, rng, counters, device):
        self.cfg, self.env, self.learner, self.buffer = cfg, env, learner, buffer
        self.rng, self.c, self.device = rng, counters, device
        self.probe = None  # the latent diagnostics' probe states, made at the first evaluation
        self.ep_return = np.zeros(cfg.n_envs)
        self.finished_returns: list[float] = []
        self.finished_stats: dict[str, list[float]] = {k: [] for k in env.episode_stat_names}
        self.update_logs: dict[str, list[float]] = {}
        self.t_start = time.perf_counter()
        self.t_log, self.steps_log = time.perf_counter(), 0

    def state_dict(self) -> dict:
        """The running sums between two log rows, so that a resumed row equals the original."""
        return {"ep_return": torch.from_numpy(self.ep_return.copy()), "finished_returns": list(self.finished_returns),
                "finished_stats": {k: list(v) for k, v in self.finished_stats.items()},
                "update_logs": {k: list(v) for k, v in self.update_logs.items()},
                "explore": self.learner.explore_stats.state_dict()}

    def load_state_dict(self, s: dict) -> None:
        self.ep_return[...] = s["ep_return"].numpy()
        self.finished_returns = list(s["finished_returns"])
        self.finished_stats = {k: list(v) for k, v in s["finished_stats"].items()}
        self.update_logs = {k: list(v) for k, v in s["update_logs"].items()}
        self.learner.explore_stats.load_state_dict(s["explore"])
        # wall time continues from the checkpoint's
        self.t_start = time.perf_counter() - self.c.wall_s
        self.t_log, self.steps_log = time.perf_counter(), self.c.env_steps

    def iterate(self, obs: np.ndarray) -> np.ndarray:
        cfg, c = self.cfg, self.c
        # COLLECT: one batched policy call for every env and agent, with the learner's exploration.
        act = self.learner.act(obs, explore=True)
        check_finite(act, "action", c.env_steps)
        res = self.env.step(act)
        check_finite(res.obs, "observation", c.env_steps)
        # time_limit 'terminate': the critic target stops at the horizon as at a terminal state
        terminal = res.terminated | res.truncated if cfg.time_limit == "terminate" else res.terminated
        self.buffer.add(obs, act, res.reward, terminal, res.truncated, res.final_obs)
        done = res.terminated | res.truncated
        self.learner.observe(res.reward, done)
        self.ep_return += res.reward.sum(1)  # team sum per episode
        if done.any():
            self.finished_returns.extend(self.ep_return[done].tolist())
            for k in self.finished_stats:
                self.finished_stats[k].extend(np.asarray(res.episode_stats[k])[done].tolist())
            self.ep_return[done] = 0.0
            c.episodes += int(done.sum())
        c.env_steps += cfg.n_envs
        c.iteration += 1
        # UPDATE: updates_per_round gradient steps every update_every iterations.
        if c.env_steps >= cfg.learning_starts and len(self.buffer) > 0 and c.iteration % cfg.update_every == 0:
            buffer_norm = cfg.reward_norm and cfg.reward_norm_mode == "buffer"
            for _ in range(cfg.updates_per_round):
                moments = self.buffer.reward_moments(self.device) if buffer_norm else None
                logs = self.learner.update(self.buffer.sample(self.learner.batch_rows, self.rng, self.device), moments)
                for k, v in logs.items():
                    if not math.isfinite(v):
                        raise NumericalFault(f"non-finite {k} ({v}) at env step {c.env_steps}")
                    self.update_logs.setdefault(k, []).append(v)
                c.updates += 1
        return res.obs  # obs = next_obs (reset observations where an episode ended)

    def eval_due(self) -> bool:
        cfg, c = self.cfg, self.c
        if c.env_steps >= cfg.steps:
            return True
        return cfg.eval_every > 0 and c.env_steps - c.last_eval >= cfg.eval_every

    def log_row(self, evaluate_now: bool) -> dict:
        c, now = self.c, time.perf_counter()
        c.wall_s = now - self.t_start
        row = {"env_steps": c.env_steps, "episodes": c.episodes, "updates": c.updates,
               "wall_s": round(c.wall_s, 3),
               "steps_per_s": round((c.env_steps - self.steps_log) / max(now - self.t_log, 1e-9), 1),
               "train/episode_return": mean_or_nan(self.finished_returns)}
        for k, v in self.finished_stats.items():
            row[f"train/{k}"] = mean_or_nan(v)
        for k, v in self.update_logs.items():
            row[k] = mean_or_nan(v)
        row["explore/action_std"] = self.learner.explore_stats.std()
        row["explore/corr"] = self.learner.explore_stats.corr()
        self.learner.explore_stats.clear()
        row["eval/return_mean"] = row["eval/return_se"] = math.nan
        if evaluate_now:
            # every mode on the same env seeds, each with its own generators seeded alike
            for mode in logged_modes(self.learner):
                result = evaluate(self.learner, self.cfg, self.cfg.eval_episodes,
                                  seed=self.cfg.seed + 1_000_003 + c.env_steps, mode=mode)
                prefix = eval_prefix(mode, self.learner.primary_eval_mode)
                row[f"{prefix}/return_mean"], row[f"{prefix}/return_se"] = result["return_mean"], result["return_se"]
                for k, v in result["stats"].items():
                    row[f"{prefix}/{k}"] = v
            if self.learner.has_latent:
                if self.probe is None:
                    self.probe = make_probe_states(self.cfg)
                row.update(latent_diagnostics(self.learner, self.probe))
            c.last_eval = c.env_steps
        self.finished_returns.clear()
        for v in self.finished_stats.values():
            v.clear()
        self.update_logs.clear()
        c.last_log = c.env_steps
        self.t_log, self.steps_log = time.perf_counter(), c.env_steps
        return row


def make_probe_states(cfg: Config) -> np.ndarray:
    """The fixed states of the latent diagnostics (``fle/diagnostics.py``), from their own env
    copies and seed: the same at every evaluation, on resume and in ``fle inspect latent``."""
    env = make_env(cfg, PROBE_COPIES, cfg.seed + PROBE_SEED_OFFSET)
    try:
        return probe_states(env, cfg.seed + PROBE_SEED_OFFSET)
    finally:
        env.close()


def mean_or_nan(values) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def check_finite(array: np.ndarray, what: str, step: int) -> None:
    if not np.isfinite(array).all():
        raise NumericalFault(f"non-finite {what} at env step {step}")


# -- evaluation -------------------------------------------------------------------------------
def evaluate(learner, cfg: Config, episodes: int, seed: int, mode: EvalMode | None = None,
             progress: bool = False) -> dict:
    """The first episode of each of ``episodes`` fresh env copies, acting in ``mode`` (default:
    the learner's primary one; ``fle.evalmodes``): FLE with z_g sampled, z_g = mu or z_g from the
    prior, the baselines without or with their exploration noise. Training RNG streams are left
    untouched: torch's is forked and seeded with ``seed``, and the noise is drawn from a NumPy
    generator of its own, seeded with ``seed`` too. ``progress``: a bar over the batches of 16
    episodes (on a terminal)."""
    from tqdm import tqdm

    mode = mode or learner.primary_eval_mode
    returns, stats = [], {}
    device = torch.device(learner.device)
    with torch.random.fork_rng(devices=[device] if device.type == "cuda" else []):
        torch.manual_seed(seed)
        rng = np.random.default_rng(seed)  # the evaluation's exploration noise, never the replay's generator
        bar = tqdm(total=episodes, desc="eval", unit="episode", disable=None if progress else True, leave=False)
        for start in range(0, episodes, 16):
            n = min(16, episodes - start)
            env = make_env(cfg, n, seed + start)
            obs = env.reset(seed=seed + start)
            act = learner.eval_actor(mode, n, rng)  # a fresh exploration process per batch, where it has one
            ep_return, finished = np.zeros(n), np.zeros(n, bool)
            while not finished.all():
                a = act(obs)
                if not np.isfinite(a).all():  # a simulator given NaN fails with its own assertion, unreadable
                    env.close()
                    raise NumericalFault(f"non-finite action in an evaluation ({mode.name})")
                res = env.step(a)
                ep_return += np.where(finished, 0.0, res.reward.sum(1))
                done = (res.terminated | res.truncated) & ~finished
                for k in env.episode_stat_names:
                    stats.setdefault(k, []).extend(np.asarray(res.episode_stats[k])[done].tolist())
                finished |= done
                obs = res.obs
            env.close()
            returns.extend(ep_return.tolist())
            bar.update(n)
        bar.close()
        modes = mode_shares(learner, cfg, mode, seed, rng)
    r = np.asarray(returns)
    se = float(r.std(ddof=1) / math.sqrt(len(r))) if len(r) > 1 else 0.0
    stats = {k: mean_or_nan(v) for k, v in stats.items()}
    stats.update({f"mode_{k}": v for k, v in modes.items()})
    return {"return_mean": float(r.mean()), "return_se": se, "episodes": len(r), "returns": r.tolist(),
            "stats": stats, "mode": mode.name, **({"latent": mode.latent} if mode.latent is not None else {})}


def mode_shares(learner, cfg: Config, mode: EvalMode, seed: int, rng: np.random.Generator) -> dict[str, float]:
    """Games with known coordinated modes: the share of each mode over ``mode_samples``
    episodes from one fixed start, acting in ``mode`` (the spread comes from sampling z_g, or
    from the baselines' noise)."""
    spec = get_env_spec(cfg.env)
    if spec.mode_shares is None:
        return {}
    settings = resolve_settings(spec, cfg.agents, cfg.env_preset, cfg.env_settings)
    return spec.mode_shares(learner.eval_actor(mode, cfg.mode_samples, rng), settings, cfg.agents,
                            cfg.mode_samples, seed)


# -- logging ----------------------------------------------------------------------------------
def make_progress(cfg: Config, counters: Counters):
    from tqdm import tqdm

    return tqdm(total=cfg.steps, initial=counters.env_steps, unit="step", disable=not cfg.progress,
                dynamic_ncols=True, desc=f"{cfg.algo} {cfg.env} n={cfg.agents}")


def format_postfix(row: dict) -> str:
    """The bar's text: the mean return of the episodes finished since the last metrics row (or why
    there is none: an episode longer than log_every ends in a later row) and the evaluation."""
    ret = row.get("train/episode_return", math.nan)
    ev = row.get("eval/return_mean", math.nan)
    if not math.isnan(ret):
        parts = [f"return {ret:.1f}"]
    elif row.get("episodes", 0) == 0:
        parts = ["return: no episode finished yet"]
    else:
        parts = ["return: no episode finished since the last row"]
    if not math.isnan(ev):
        parts.append(f"eval {ev:.1f}")
    return ", ".join(parts)


def make_tensorboard(run: RunFolder, purge_step: int | None = None):
    """TensorBoard events under ``tb/``; on resume, events after the checkpoint are purged."""
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(log_dir=str(run.tb), purge_step=purge_step)


def write_tensorboard(tb, row: dict) -> None:
    step = row["env_steps"]
    for k, v in row.items():
        if k != "env_steps" and isinstance(v, (int, float)) and not math.isnan(v):
            tb.add_scalar(k, v, step)
    tb.flush()


# -- checkpoints ------------------------------------------------------------------------------
def checkpoint(run, cfg, loop, obs, path) -> None:
    """Everything needed to continue bitwise: networks, targets, optimisers, commander, reward
    normaliser, counters, the loop's running sums, every RNG state, the environments and (while
    its filled rows fit ``replay_max_mb``) the replay buffer. Written atomically."""
    if path == run.latest:
        loop.c.last_ckpt = loop.c.env_steps
    loop.c.wall_s = time.perf_counter() - loop.t_start
    state = {
        "format": CHECKPOINT_FORMAT,
        "config": to_dict(cfg),
        "learner": loop.learner.full_state(),
        "counters": asdict(loop.c),
        "loop": loop.state_dict(),
        "obs": torch.from_numpy(np.ascontiguousarray(obs)),
        **({"noise": loop.learner.noise.state_dict()} if loop.learner.noise is not None else {}),
        "rng": {"numpy": loop.rng.bit_generator.state, "torch": torch.get_rng_state(),
                "python": random.getstate(),
                "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else []},
        "env": loop.env.state_dict(),
    }
    # best.pt is for evaluation only: the replay buffer (up to hundreds of MB) goes in latest.pt
    if path == run.latest and cfg.checkpoint_replay and loop.buffer.filled_nbytes() <= cfg.replay_max_mb * 2**20:
        state["buffer"] = loop.buffer.state_dict()
    save_checkpoint(path, state)


FIELD_DEFAULTS = to_dict(Config())


def differences(saved: dict, cfg: Config) -> list[str]:
    """The settings in which a run's saved config is not ``cfg``'s run (``fle.config.identity``),
    ``steps`` aside: a resumed run can be extended, and a sweep checks its budget itself."""
    mine, theirs = identity(to_dict(cfg), unread(cfg.algo)), identity(saved, unread(cfg.algo))
    return sorted(k for k in {*mine, *theirs} - {"steps"} if mine.get(k) != theirs.get(k))


def restore(run: RunFolder, cfg: Config, loop, log=print, source: RunFolder | None = None) -> np.ndarray:
    """Load ``latest.pt`` into ``loop``; record the resume in ``run.json`` (``resumes``: its
    env step and whether the replay buffer came back), since one without the buffer is a valid
    run but no longer bitwise the uninterrupted one. With ``source``, a fork (``fle train
    --fork``): the checkpoint is ``source``'s, its config may differ from ``cfg`` in
    ``FORKABLE`` settings, and ``run.json`` records ``forked_from`` instead."""
    ckpt = (source or run).latest
    state = load_checkpoint(ckpt)
    # A setting added after the checkpoint was written ran at its default, which keeps the
    # behaviour that came before it; one written before recipes is read as a run's config.yaml is
    saved = {**FIELD_DEFAULTS, **run_settings(state["config"])[0]}
    diff = differences(saved, cfg)
    fixed = [k for k in diff if k not in FORKABLE] if source else diff
    if fixed:
        raise RunError(f"checkpoint '{ckpt}' was written with another config (differs in: {', '.join(fixed)})")
    try:
        if source:
            nets = loop.learner.load_fork_state(state["learner"])
        else:
            loop.learner.load_full_state(state["learner"])
        loop.env.load_state_dict(state["env"])
        if "buffer" in state:
            loop.buffer.load_state_dict(state["buffer"])
        for k, v in state["counters"].items():
            setattr(loop.c, k, v)
        loop.load_state_dict(state["loop"])
        if loop.learner.noise is not None and not (source and "noise" not in state):
            # a fork that starts a latent process (latent_corr, latent_hold) the parent did not
            # have starts it fresh, as at an episode's start
            loop.learner.noise.load_state_dict(state["noise"])
        if source:  # the fork's best.pt is its own best from the fork on
            loop.c.best_eval = -math.inf
        loop.rng.bit_generator.state = state["rng"]["numpy"]
        torch.set_rng_state(state["rng"]["torch"])
        random.setstate(_as_python_rng_state(state["rng"]["python"]))
        if state["rng"]["cuda"] and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(state["rng"]["cuda"])
    except (KeyError, RuntimeError, ValueError, TypeError) as exc:
        raise RunError(f"checkpoint '{ckpt}' does not fit this run ({type(exc).__name__}: {exc})") from None
    truncate_metrics(run.metrics, loop.c.env_steps)  # rows after the checkpoint will be redone
    replay = "restored" if "buffer" in state else "restarted empty"
    if replay == "restarted empty":
        log(f"resuming at {loop.c.env_steps} env steps with an empty replay buffer: the checkpoint holds none "
            f"(checkpoint_replay {cfg.checkpoint_replay}, replay_max_mb {cfg.replay_max_mb:g}), so from here "
            f"the run is valid but not bitwise the uninterrupted one")
    if source:
        run.set_status(forked_from={"run": str(source.path), "env_steps": loop.c.env_steps, "replay": replay,
                                    "changed": {k: [saved.get(k), to_dict(cfg).get(k)] for k in diff}, **nets})
    else:
        run.set_status(resumes=[*run.status().get("resumes", []), {"env_steps": loop.c.env_steps, "replay": replay}])
    return state["obs"].numpy().copy()


def _as_python_rng_state(s):
    """``random.getstate()`` round-trips through the checkpoint as lists; restore its tuples."""
    return (s[0], tuple(s[1]), s[2])
