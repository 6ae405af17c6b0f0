"""One typed, validated configuration that is also the command line.

Every field carries a docstring (``doc``) and its allowed values; values arriving from YAML or
from ``--set key=value`` strings are coerced and checked here, before any training starts, and a
bad one raises :class:`ConfigError` naming the field and what it accepts. Derived values (the
run folder name, the resolved device) are computed by the trainer, never written back here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import yaml

from fle.evalmodes import EVAL_MODE_CHOICES, LATENT_MODES
from fle.fields import ConfigError, F, coerce_fields


@dataclass
class Config:
    """Everything a training run depends on. ``fle train --help`` lists these fields."""

    # -- what to run -------------------------------------------------------------------------
    # The built-in default is the README's main job: the smallest setting that visibly learns in
    # a few minutes on a laptop CPU (MADDPG on Two Cars; the measurement is in the README, and
    # why FLE is not the default in docs/latent.md).
    env: str = F("two_cars", "Environment name (see `fle list`), 'pettingzoo:<module path>' or 'vmas:<scenario>'.")
    agents: int = F(2, "Number of agents.", min=1)
    algo: str = F("maddpg", "Algorithm, a name `fle list` shows.")
    preset: str = F("cpu", "Size preset (`fle list`): 'cpu' (small and fast) or 'paper' (Sec. 4.2's sizes and "
                    "budget). Sets sizes and cadence only; what is trained is the recipe's.")
    recipe: str = F("", "Training recipe (`fle list`): 'text' (the paper's text: the fields' own defaults), 'paper' "
                    "(the paper as run: the first author's code where the text is silent) or 'fle' (the "
                    "library's extensions); empty: the preset's own (cpu: fle, paper: paper).")
    env_preset: str = F("paper", "Environment preset (see `fle list`); 'default' for the env's own defaults.")
    steps: int = F(20_000, "Environment steps to train for (summed over the n_envs copies).", min=1)
    seed: int = F(0, "Seed of every random generator (Python, NumPy, torch, environments).", min=0)
    out: str = F("", "Run folder; empty means runs/<env>-<algo>-n<agents>-s<seed>.")
    device: str = F("auto", "Torch device: auto (CUDA when present, else CPU), cpu, cuda, cuda:N.")
    env_settings: dict = F({}, "Environment settings, given as env.<key>=<value>.")
    torch_threads: int = F(0, "Torch intra-op threads; 0 keeps torch's default (all cores). Small networks run "
                           "faster on 1 thread, which also leaves a core to the environments.", min=0)

    # -- networks (Sec. 4.2) -------------------------------------------------------------------
    actor_hidden: tuple[int, ...] = F((64, 64), "Actor hidden layer sizes (paper: [512, 128]).")
    critic_hidden: tuple[int, ...] = F((128, 128), "Critic hidden layer sizes (paper: [1024, 512, 256]).")
    commander_hidden: tuple[int, ...] = F((128, 128), "Feudal commander hidden sizes (paper: as the critic).")
    latent_dim: int = F(15, "Dimension n of the shared latent z_g (Eq. 4; paper: 15).", min=1)
    local_latent_dim: int = F(15, "Dimension of each agent's local latent z_i = pi_theta1(o_i, z_g) (Eq. 6).", min=1)
    local_latent_hidden: tuple[int, ...] = F((64,), "Hidden sizes of pi_theta1, the per-agent latent encoder.")
    activation: str = F("relu", "Hidden-layer activation (paper: relu).", choices=("relu", "tanh"))
    init: str = F("normal", "Weight init: 'normal' (paper: random normal, std = init_gain/sqrt(fan_in)) or 'torch'.",
                  choices=("normal", "torch"))
    init_gain: float = F(1.0, "Gain of the normal init: std = init_gain / sqrt(fan_in).", min=0.0, min_exclusive=True)

    # -- optimisation (Eq. 7-10) -------------------------------------------------------------
    actor_lr: float = F(1e-4, "Adam learning rate of the actors (paper: 1e-4).", min=0.0, min_exclusive=True)
    critic_lr: float = F(1e-3, "Adam learning rate of the critics (paper: 1e-3).", min=0.0, min_exclusive=True)
    commander_lr: float | None = F(None, "Adam learning rate of the commander; null means actor_lr.",
                                   min=0.0, min_exclusive=True)
    gamma: float = F(0.95, "Discount factor (paper: 0.95).", min=0.0, max=1.0)
    tau: float = F(0.01, "Soft target update rate of Eq. 10 (paper: 0.01).", min=0.0, max=1.0, min_exclusive=True)
    beta: float = F(0.01, "Weight of KL(q_phi(z|s) || N(0, I)) in the commander loss (Eq. 9).", min=0.0)
    grad_clip: float | None = F(0.5, "Max gradient norm per optimiser step (authors' code: 1.0); null disables.",
                                min=0.0, min_exclusive=True)
    grad_clip_scope: str = F("global", "What grad_clip bounds: 'global' (all agents' networks of one optimiser "
                             "together) or 'per_agent' (each agent's critic and actor alone, as the authors' "
                             "code; the commander and other shared networks alone).",
                             choices=("global", "per_agent"))
    batch_size: int = F(256, "Minibatch size (paper: 1000).", min=1)
    buffer_size: int = F(200_000, "Replay capacity in transitions (paper: 9e5).", min=1)
    learning_starts: int = F(1_000, "Env steps collected before the first update.", min=0)
    update_every: int = F(8, "Env iterations between update rounds (paper: 1).", min=1)
    updates_per_round: int = F(4, "Gradient updates per round; UTD = updates_per_round * "
                               "update_every^-1 / n_envs (paper: 1).", min=1)
    n_envs: int = F(8, "Environment copies stepped together per iteration (paper: 1).", min=1)
    env_workers: int = F(0, "Worker processes stepping a PettingZoo env's n_envs copies; 0 steps them in "
                         "this process (the own vectorised envs never need workers).", min=0)
    reward_norm: bool = F(True, "Normalise rewards before the critic sees them (Sec. 4.2); see reward_norm_mode.")
    reward_norm_mode: str = F("running_std", "'running_std': divide by the running std of every reward seen "
                              "(all agents); 'buffer': per agent, subtract the replay buffer's mean and divide "
                              "by its std (the authors' code).", choices=("running_std", "buffer"))
    others_actions: str = F("batch", "Other agents' actions in agent i's actor update: 'batch' (the replay "
                            "batch's) or 'policy' (recomputed from their current policies, detached, as the "
                            "authors' code; for FLE all N from the same fresh z_g).", choices=("batch", "policy"))
    actor_q: str = F("own", "Which critics train actor i (Eq. 8): 'own', Q_i through a_i alone, the others' actions "
                     "held (MADDPG, paper); 'all', every Q_j through every agent's fresh action, the loss "
                     "-sum_j Q_j(s, pi_1(o_1)..pi_N(o_N)) (BenchMARL's MADDPG; others_actions is then not read). "
                     "Joint updates only.", choices=("own", "all"))
    target_action: str = F("target", "Actions at s' in the critic target (Eq. 7): 'target', the target actors' "
                           "(MADDPG, paper), or 'online', the current actors' (BenchMARL's MADDPG: torchrl's "
                           "DDPGLoss with delay_actor off).", choices=("target", "online"))
    time_limit: str = F("truncate", "The critic target at an episode's time limit: 'truncate' bootstraps from the "
                        "final observation (the horizon is no part of the state), 'terminate' stores the step as "
                        "terminal, no bootstrap (BenchMARL on VMAS).", choices=("truncate", "terminate"))
    agent_updates: str = F("joint", "'joint': all agents stepped at once from one batch; 'sequential': agent 1, "
                           "then agent 2 with agent 1's updated actor, ..., each with its own batch (the "
                           "authors' loop; Algorithm 1).", choices=("joint", "sequential"))
    agent_batch: str = F("own", "With agent_updates 'sequential': 'own', a batch per agent (the authors' code), "
                         "or 'shared', one batch for the whole round (Algorithm 1).", choices=("own", "shared"))
    preact_l2: float = F(0.0, "Actor loss += preact_l2 * mean(pre-tanh output^2), every actor and FLE decoder "
                         "(authors' code: 1e-3).", min=0.0)
    out_init: float | None = F(None, "Weights of the tanh output layer of actors and decoders ~ "
                               "uniform(-out_init, out_init) (authors' code: 3e-3); null keeps `init`.",
                               min=0.0, min_exclusive=True)
    mi_coef: float = F(0.0, "FLE: weight of the latent-usage term, a variational lower bound on I(z_g; a_1..a_N | "
                       "s) with a regressor q_psi(z_g | s, a) (InfoGAN's continuous code); 0 disables.", min=0.0)
    mi_reads: str = F("joint", "FLE with mi_coef > 0: what the latent-usage regressor reads of the actions, the "
                      "joint action a_1..a_N (joint) or the team's mean action (team_mean: only what the "
                      "agents do in common counts as reading z_g; docs/exploration.md).",
                      choices=("joint", "team_mean"))
    latent_corr: float = F(0.0, "FLE when collecting: eps of z_g as an AR(1) process per env copy, eps_t = rho "
                           "eps_{t-1} + sqrt(1 - rho^2) xi_t (still N(0, I) at every step), restarted at episode "
                           "starts; 0 draws it afresh at every step (Algorithm 1).", min=0.0, max=1.0)
    latent_hold: int = F(1, "FLE when collecting: draw eps of z_g every latent_hold steps and hold it in "
                         "between (restarted at episode starts); 0 holds one eps for the whole episode.", min=0)
    share_local_latent: bool = F(False, "FLE: one pi_theta1(o_i, z_g) for all agents (Eq. 6 writes theta_1 "
                                 "without an agent index) instead of one per agent.")
    share_decoder: bool = F(False, "FLE: one policy decoder (pi_theta1, pi_theta2 and latent_skip's W) for all "
                            "agents, reading the agent's one-hot index beside o_i, as PS-DDPG's actor; "
                            "false: one per agent (paper).")
    latent_skip: float = F(0.0, "FLE: a linear path W_i z_g from the shared latent to each agent's pre-tanh "
                           "action, every W_i starting as one matrix with columns of norm latent_skip, so that "
                           "z_g moves the team's actions together from the first step (docs/exploration.md); "
                           "0: off (paper).", min=0.0)
    ou_theta: float = F(0.15, "Ornstein-Uhlenbeck mean reversion of the baselines' noise (paper: 0.15); 1 makes "
                        "it white noise (dt = 1: x <- (1 - theta) x + sigma N(0, 1)), and above 1 the process "
                        "flips sign each step (diverging from 2 on).", min=0.0, max=1.0)
    ou_sigma: float = F(0.2, "Ornstein-Uhlenbeck scale of the baselines' action noise (paper: 0.2).", min=0.0)
    ou_corr: float = F(0.0, "Correlation of the baselines' OU noise across agents: each agent's noise is "
                       "sqrt(1 - ou_corr) of its own process plus sqrt(ou_corr) of one the team shares; 0 independent "
                       "(paper), 1 one process broadcast to every agent.", min=0.0, max=1.0)
    ou_sigma_end: float | None = F(None, "The baselines' noise scale anneals linearly from ou_sigma to this over "
                                   "ou_anneal_steps env steps, then stays (BenchMARL's MADDPG: 0.8 to 0.01, with "
                                   "ou_theta 1, which makes the OU process white Gaussian noise); null: constant "
                                   "(paper).", min=0.0)
    ou_anneal_steps: int = F(0, "Env steps over which ou_sigma anneals to ou_sigma_end; 0: a third of `steps` "
                             "(BenchMARL's default).", min=0)
    replay_float16: bool = F(False, "Store observations as float16 in the replay buffer (halves its memory).")

    # -- evaluation, logging, checkpoints ------------------------------------------------------
    eval_every: int = F(5_000, "Env steps between evaluations; 0 evaluates only at the end.", min=0)
    eval_episodes: int = F(5, "Episodes per evaluation.", min=1)
    eval_latent: str = F("sample", "FLE's primary evaluation mode, logged under eval/: 'sample' z_g ~ q(z|s) "
                         "(default: its coordinated, multi-modal behaviour), 'mean' (z_g = mu) or 'prior' "
                         "(z_g ~ N(0, I)).", choices=LATENT_MODES)
    eval_modes: str = F("all", "'all': each evaluation also plays the learner's other modes, eval_episodes each, "
                        "logged under eval_<mode>/ (FLE: z_g = mu and z_g ~ N(0, I) beside sampled z_g, so three "
                        "times the evaluation time; the baselines: with their training noise beside without it, "
                        "twice); 'primary': the primary mode alone (eval/).", choices=EVAL_MODE_CHOICES)
    mode_samples: int = F(200, "Games with coordinated modes: policy samples from one fixed start "
                          "for the mode shares logged at each evaluation.", min=1)
    log_every: int = F(1_000, "Env steps between rows of metrics.csv.", min=1)
    checkpoint_every: int = F(10_000, "Env steps between checkpoints (always one at the end).", min=1)
    checkpoint_replay: bool = F(True, "Save the replay buffer in checkpoints while it fits replay_max_mb.")
    replay_max_mb: float = F(512.0, "Largest replay buffer (MiB) stored in a checkpoint.", min=0.0)
    progress: bool = F(True, "Show a progress bar.")


# Two independent groups of settings (docs/design.md, "Presets and recipes"): a preset says how big
# and how long, a recipe how to train. Neither sets a field of the other (a test checks it).
PRESETS: dict[str, dict[str, Any]] = {
    # Sized so that a run learns something visible in minutes on 2 CPU cores.
    "cpu": {"recipe": "fle", "torch_threads": 1},
    # Section 4.2 of the paper, one update per environment step as in Algorithm 1.
    "paper": {
        "recipe": "paper",
        "actor_hidden": (512, 128), "critic_hidden": (1024, 512, 256),
        "commander_hidden": (1024, 512, 256), "local_latent_hidden": (128,),
        "actor_lr": 1e-4, "critic_lr": 1e-3, "gamma": 0.95, "tau": 0.01,
        "batch_size": 1000, "buffer_size": 900_000, "learning_starts": 10_000,
        "update_every": 1, "updates_per_round": 1, "n_envs": 1,
        "steps": 1_000_000, "eval_every": 50_000, "log_every": 10_000, "checkpoint_every": 50_000,
    },
}

RECIPES: dict[str, dict[str, Any]] = {
    # The paper's text: what it states is already the fields' own default.
    "text": {},
    # The paper as run: where the text is silent, the first author's MADDPG code (docs/design.md,
    # "The authors' training details")...
    "paper": {
        "grad_clip": 1.0, "grad_clip_scope": "per_agent", "reward_norm_mode": "buffer",
        "others_actions": "policy", "preact_l2": 1e-3,
        # ... and where the text speaks, the text: Algorithm 1 loops over the agents with one batch and
        # steps the commander after the loop; Sec. 4.2 initialises "all of the model parameters by
        # random normal" (so not the authors' uniform output layer, out_init).
        "agent_updates": "sequential", "agent_batch": "shared",
    },
    # The library's extensions, our own measurement (docs/latent.md, "The `fle` defaults": the rule
    # fixed before the latent study, applied to its five settings, picks the latent-usage term
    # alone). The DDPG family does not read it (LATENT_FIELDS).
    "fle": {"mi_coef": 1.0},
}

# What one family of learners reads and the other never does (fle.algos' `unread`): FLE's latent
# and commander, and the OU noise of the DDPG family (FLE explores through z_g alone).
LATENT_FIELDS = frozenset({"commander_hidden", "commander_lr", "latent_dim", "local_latent_dim",
                           "local_latent_hidden", "beta", "mi_coef", "mi_reads", "latent_corr", "latent_hold",
                           "share_local_latent", "share_decoder", "latent_skip", "eval_latent"})
NOISE_FIELDS = frozenset({"ou_theta", "ou_sigma", "ou_corr", "ou_sigma_end", "ou_anneal_steps"})

# Settings a fork may change (``fle train --fork``): what the updates and the exploration do from the
# checkpoint on, the evaluation and the logging. Everything else fixes the networks' shapes, the
# env, the replay buffer or the noise's state, which a checkpoint holds as they were, or (seed,
# the initialisation) has already acted by the checkpoint; ``eval_latent`` would change what the
# ``eval/`` columns mean in the middle of the file. ``mi_coef`` may start or stop the
# latent-usage term, and ``mi_reads`` change what it reads: its regressor is dropped, or starts
# fresh (``MADDPG.load_fork_state``).
FORKABLE = frozenset({
    "steps", "actor_lr", "critic_lr", "commander_lr", "gamma", "tau", "beta", "grad_clip", "grad_clip_scope",
    "batch_size", "learning_starts", "update_every", "updates_per_round", "preact_l2", "mi_coef", "mi_reads",
    "others_actions", "actor_q", "target_action", "agent_updates", "agent_batch",
    "latent_corr", "latent_hold", "ou_theta", "ou_sigma", "ou_sigma_end", "ou_anneal_steps",
    "eval_every", "eval_episodes", "eval_modes", "mode_samples", "log_every", "checkpoint_every",
    "checkpoint_replay", "replay_max_mb", "torch_threads",
})

# A setting of files written before recipes: true gave fle's extensions to the fields no layer
# set, false the fields' own; read as the recipe that does the same (fle.runs.run_settings).
LEGACY_KEY = "algo_defaults"
# Settings that never make two runs different runs: where a run goes and what it shows while it
# runs, which recipe (or, before recipes, LEGACY_KEY) named its values (the values are compared
# themselves), and what a checkpoint keeps rather than what is learned (so that a sweep can raise
# the limit beside complete runs).
NOT_IDENTITY = ("out", "progress", "device", "recipe", LEGACY_KEY, "checkpoint_replay", "replay_max_mb")


def identity(cfg_dict: dict[str, Any], unread: frozenset[str] = frozenset()) -> dict[str, Any]:
    """What makes a run the run it is: its settings less ``NOT_IDENTITY`` and less ``unread``, the
    fields its algorithm does not read (``fle.algos.unread``), which cannot change what it learns.
    A resume (``steps`` may grow), a sweep's existing folders and a report's groups (``seed`` may
    differ) all compare this."""
    return {k: v for k, v in cfg_dict.items() if k not in NOT_IDENTITY and k not in unread}


def load_yaml(path: str) -> dict[str, Any]:
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except FileNotFoundError:
        raise ConfigError(f"config file '{path}' does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"config file '{path}' is a folder, expected a YAML file") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ConfigError(f"config file '{path}' is not valid YAML{where}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file '{path}' cannot be read: {exc}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file '{path}' must hold a mapping of setting: value")
    return data


def check_file_layer(values: dict[str, Any], path: str) -> dict[str, Any]:
    """The settings of one YAML file on their own (names, types, bounds), so that a bad one is
    reported with the file it came from; the env's own settings are checked with the env."""
    try:
        flat = flatten_env(values)
        flat.pop("env_settings", None)
        coerce_fields(Config, flat)
    except ConfigError as exc:
        raise ConfigError(f"config file '{path}': {exc}") from None
    return values


def flatten_env(values: dict[str, Any]) -> dict[str, Any]:
    """Accept ``env.<key>`` entries and an ``env_settings`` mapping alike."""
    out: dict[str, Any] = {}
    env_settings: dict[str, Any] = {}
    for key, value in values.items():
        if key.startswith("env."):
            env_settings[key[4:]] = value
        elif key == "env_settings":
            if not isinstance(value, dict):
                raise ConfigError("env_settings: expected a mapping of env setting: value")
            env_settings.update(value)
        else:
            out[key] = value
    if env_settings:
        out["env_settings"] = env_settings
    return out


def build_config(*layers: dict[str, Any]) -> Config:
    """Merge layers (later wins) over the fields' defaults < the preset < the recipe; the recipe
    is the one a layer names, else the preset's own (``fle.training.make_config`` then checks the
    result against the registries)."""
    merged: dict[str, Any] = {}
    env_settings: dict[str, Any] = {}
    for layer in layers:
        layer = flatten_env(layer)
        env_settings.update(layer.pop("env_settings", {}))
        merged.update(layer)
    preset = merged.get("preset", Config.preset)
    if preset not in PRESETS:
        raise ConfigError(f"preset: got {preset!r}, expected one of {', '.join(PRESETS)}")
    recipe = merged.get("recipe") or PRESETS[preset]["recipe"]  # empty: the preset's own
    if not isinstance(recipe, str) or recipe not in RECIPES:
        raise ConfigError(f"recipe: got {recipe!r}, expected one of {', '.join(RECIPES)} (or empty: the "
                          f"preset's own)")
    values = {**PRESETS[preset], **RECIPES[recipe], **merged, "recipe": recipe, "env_settings": env_settings}
    return validate(coerce_fields(Config, values))


def validate(cfg: Config) -> Config:
    """Checks that involve several fields (those that need a registry: ``fle.training.make_config``)."""
    if cfg.batch_size > cfg.buffer_size:
        raise ConfigError(f"batch_size: {cfg.batch_size} is larger than buffer_size ({cfg.buffer_size})")
    if cfg.latent_corr > 0 and cfg.latent_hold != 1:
        raise ConfigError(f"latent_corr: {cfg.latent_corr} and latent_hold: {cfg.latent_hold} both set; choose "
                          "a correlated latent (latent_corr) or a held one (latent_hold), not both")
    if cfg.latent_corr >= 1.0:
        raise ConfigError("latent_corr: got 1.0, must be < 1 (a latent that never changes is latent_hold: 0)")
    if cfg.agent_updates == "sequential" and cfg.share_decoder and cfg.algo.startswith("fle"):
        raise ConfigError("agent_updates: 'sequential' steps each agent's own decoder in turn; share_decoder "
                          "gives all agents one: use 'joint'")
    if cfg.agent_updates == "sequential" and cfg.algo in ("ps_ddpg", "ps_maddpg", "ps_fle"):
        raise ConfigError(f"agent_updates: 'sequential' steps each agent's own actor in turn; {cfg.algo} has one "
                          "actor shared by all agents: use 'joint'")
    if cfg.actor_q == "all" and cfg.agent_updates == "sequential":
        raise ConfigError("actor_q: 'all' differentiates every critic through every actor in one pass; "
                          "agent_updates 'sequential' steps one actor at a time: use 'joint' or actor_q 'own'")
    if not (cfg.device in ("auto", "cpu", "cuda") or cfg.device.startswith("cuda:")):
        raise ConfigError(f"device: got {cfg.device!r}, expected auto, cpu, cuda or cuda:N")
    return cfg


def to_dict(cfg: Config) -> dict[str, Any]:
    d = dataclasses.asdict(cfg)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
