"""MADDPG (Lowe et al. 2017; the paper's Sec. 2.3) with all agents batched.

Actors ``pi_i(o_i)`` and centralised critics ``Q_i(s, a_1..a_N)`` are :class:`GroupedMLP`s: one
batched pass serves every agent. ``s`` is the concatenation of all observations (Sec. 3.1).
:class:`MADDPG` is the algorithm and the base of the others: FLE (``fle.algos.fle``) is MADDPG
plus a commander and overrides the hooks listed in the class's docstring; PS-DDPG is this class
with a shared actor and one shared local critic, independent DDPG with a local critic per agent
(``share_actor``, ``local_critic``), as openai/maddpg's DDPG baseline is its MADDPG with
``local_q_func``. There is one update, :meth:`MADDPG.update`, joint by default; with
``agent_updates: sequential`` it runs the authors' agent-by-agent order, ``fle.algos.sequential``.
"""

from __future__ import annotations

import copy
from typing import Callable, NamedTuple

import numpy as np
import torch
from torch import nn

from fle.algos.exploration import ExploreStats, OUNoise, with_noise
from fle.algos.sequential import update_sequential
from fle.config import Config
from fle.evalmodes import EVAL_MODES, EvalMode
from fle.losses import actor_loss, critic_loss, preactivation_penalty
from fle.nets import GroupedMLP, JointInputMLP, mlp_numel, clip_grad_norm_per_group, soft_update


class RunningStd:
    """Running standard deviation of the rewards (Chan et al.'s parallel update), for the
    paper's reward normalisation (Sec. 4.2): rewards are divided by it, never shifted, so the
    sign of a reward and the meaning of a termination stay as they are."""

    def __init__(self):
        self.count, self.mean, self.m2 = 0.0, 0.0, 0.0

    def update(self, x: np.ndarray) -> None:
        n = float(x.size)
        if n == 0:
            return
        mean, var = float(x.mean()), float(x.var())
        delta, total = mean - self.mean, self.count + n
        self.m2 += var * n + delta * delta * self.count * n / total
        self.mean += delta * n / total
        self.count = total

    @property
    def std(self) -> float:
        return float(np.sqrt(self.m2 / self.count)) if self.count > 1 else 1.0

    def state_dict(self) -> dict:
        return {"count": self.count, "mean": self.mean, "m2": self.m2}

    def load_state_dict(self, s: dict) -> None:
        self.count, self.mean, self.m2 = s["count"], s["mean"], s["m2"]


class PolicyOut(NamedTuple):
    """What a policy returns to the update: the action and what the actor loss's terms need
    (None where the algorithm or the pass has none). Shapes for the joint pass (``policy``); an
    agent's own pass in a sequential step (``own_policy``) gives ``action`` ``[B, act_dim]`` and
    ``preact`` ``[B, 1, act_dim]``, agent i's slice."""

    action: torch.Tensor                   # [B, N, act_dim], in [-1, 1]
    preact: torch.Tensor | None = None     # [B, N, act_dim], the pre-tanh output (with preact_l2, update pass)
    mu: torch.Tensor | None = None         # [B, latent_dim], FLE's commander mean (Eq. 4)
    log_var: torch.Tensor | None = None    # [B, latent_dim], its log sigma^2
    z_g: torch.Tensor | None = None        # [B, N, latent_dim], detached: the latent-usage term's target


def make_mlp(cfg: Config, groups: int, in_dim: int, hidden, out_dim: int, out_act: str | None = None) -> GroupedMLP:
    """A :class:`GroupedMLP` with the config's initialisation and hidden activation."""
    return GroupedMLP(groups, in_dim, hidden, out_dim, out_act=out_act, init=cfg.init,
                      init_gain=cfg.init_gain, activation=cfg.activation, out_init=cfg.out_init)


class MADDPG(nn.Module):
    """MADDPG's learner, and the base of the other algorithms (FLE, PS-DDPG, independent DDPG).

    Class flags: ``share_actor``, ``local_critic``, ``has_latent``, ``eval_modes``. The hooks a
    subclass overrides are ``HOOKS`` (docs/design.md lists the same, and a test keeps them so);
    FLE overrides each of them, and the rest of the update is this class's:

    - the actor: ``build_actor`` (the module, its target copied from it), ``actor_param_groups``
      (its optimiser's groups and learning rates), ``per_agent_nets`` (which of its networks hold
      one group of weights per agent);
    - the policy: ``policy`` (a :class:`PolicyOut`, for acting, the target and the update) and
      ``own_policy`` (one agent's, for a sequential step);
    - the actor loss beyond Eq. 8: ``commander_term`` (FLE: Eq. 9's beta * KL) and ``aux_loss``
      (auxiliary components: FLE's latent-usage term), both 0 here;
    - exploring: ``start_exploring``, ``explore``;
    - reporting: ``log_columns``, ``primary_eval_mode``.

    Networks an auxiliary loss trains beside the actor register with ``add_aux_module``: they
    join the actor's optimiser and count as shared by all agents."""

    HOOKS = ("build_actor", "actor_param_groups", "per_agent_nets", "policy", "own_policy", "commander_term",
             "aux_loss", "start_exploring", "explore", "log_columns", "primary_eval_mode")
    share_actor = False   # one actor for all agents (PS-DDPG), and one local critic if local_critic
    local_critic = False  # Q_i(o_i, a_i) instead of Q_i(s, a_1..a_N) (PS-DDPG, independent DDPG)
    has_latent = False    # FLE: a commander and its latent z_g (diagnosed at every evaluation)
    # How it is evaluated (fle.evalmodes), the primary mode first: the actor alone, and with the
    # OU noise it trains with, so that it is compared with FLE's exploring evaluation too
    eval_modes: tuple[EvalMode, ...] = (EVAL_MODES["plain"], EVAL_MODES["noisy"])

    def __init__(self, cfg: Config, n_agents: int, obs_dim: int, act_dim: int, device: torch.device):
        super().__init__()
        self.cfg, self.n_agents, self.obs_dim, self.act_dim = cfg, n_agents, obs_dim, act_dim
        self.device = device
        groups = 1 if self.share_actor else n_agents
        self.actor = self.build_actor(groups)
        if self.local_critic:  # input (o_i, a_i); parameter sharing shares the critic with the actor
            self.critic = make_mlp(cfg, groups, obs_dim + act_dim, cfg.critic_hidden, 1)
        else:  # input (s, a_1..a_N): the observations, then the actions
            self.critic = JointInputMLP(n_agents, n_agents * (obs_dim + act_dim), cfg.critic_hidden, 1,
                                        own_offset=n_agents * obs_dim, act_dim=act_dim, init=cfg.init,
                                        init_gain=cfg.init_gain, activation=cfg.activation)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.to(device)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr, fused=True)
        self.actor_opt = torch.optim.Adam(self.actor_param_groups(), fused=True)
        self.reward_std = RunningStd()
        self.eye = torch.eye(n_agents, device=device)
        self.noise = None  # the collecting exploration process, from start_exploring
        self.explore_stats = ExploreStats()
        self.aux_modules: list[nn.Module] = []  # add_aux_module's

    @classmethod
    def critic_numel(cls, cfg: Config, n_agents: int, obs_dim: int, act_dim: int) -> int:
        """The critics' parameters, computed before anything is allocated: N centralised critics
        on the joint input grow as N^2 and, at large N, are what exhausts memory first."""
        if cls.local_critic:
            return mlp_numel(1 if cls.share_actor else n_agents, obs_dim + act_dim, cfg.critic_hidden, 1)
        return mlp_numel(n_agents, n_agents * (obs_dim + act_dim), cfg.critic_hidden, 1)

    def add_aux_module(self, module: nn.Module, lr: float) -> None:
        """A network that an auxiliary loss (``aux_loss``) trains jointly with the actor, shared
        by all agents: one more group of the actor's optimiser, at ``lr``."""
        self.aux_modules.append(module)
        self.actor_opt.add_param_group({"params": list(module.parameters()), "lr": lr})

    # -- hooks --------------------------------------------------------------------------------
    def build_actor(self, groups: int) -> nn.Module:
        extra = self.n_agents if self.share_actor else 0  # a shared actor needs the agent index
        return make_mlp(self.cfg, groups, self.obs_dim + extra, self.cfg.actor_hidden, self.act_dim, out_act="tanh")

    def actor_param_groups(self) -> list[dict]:
        return [{"params": list(self.actor.parameters()), "lr": self.cfg.actor_lr}]

    def actor_input(self, obs: torch.Tensor) -> torch.Tensor:
        if not self.share_actor:
            return obs
        ids = self.eye.to(obs.dtype).expand(obs.shape[0], -1, -1)  # one-hot agent index
        return torch.cat([obs, ids], -1)

    def wants_preact(self, update: bool) -> bool:
        """The actor update with ``preact_l2`` needs the pre-tanh outputs."""
        return update and self.cfg.preact_l2 > 0

    def policy(self, obs: torch.Tensor, target: bool = False, update: bool = False,
               latent: str = "sample") -> PolicyOut:
        """The online or ``target`` actors at ``obs``: actions ``[B, N, act_dim]`` and, in the
        actor update's pass (``update``) with ``preact_l2``, their pre-tanh outputs. ``latent``
        ('sample' z_g, its 'mean' or the 'prior') is FLE's, ignored here."""
        actor = self.actor_target if target else self.actor
        if self.wants_preact(update):
            return PolicyOut(*actor(self.actor_input(obs), preact=True))
        return PolicyOut(actor(self.actor_input(obs)))

    def own_policy(self, obs: torch.Tensor, agent: int) -> tuple[PolicyOut, torch.Tensor | None]:
        """Agent ``agent``'s step of a sequential actor update: its :class:`PolicyOut` from its own
        network alone, with the gradient (``action`` ``[B, act_dim]``, ``preact`` ``[B, 1, act_dim]``),
        and the joint action ``[B, N, act_dim]`` of the current actors without gradient (None when
        the partners' actions come from the batch). The same values as ``policy(obs,
        update=True)``, but no pass of the other N - 1 networks is differentiated."""
        x = self.actor_input(obs)
        joint = None
        if self.cfg.others_actions == "policy":
            with torch.no_grad():
                joint = self.actor(x)
        return agent_out(self.actor.group_forward(agent, x[:, agent], preact=self.wants_preact(True))), joint

    def commander_term(self, out: PolicyOut, q_pi: torch.Tensor) -> tuple[torch.Tensor | float, dict]:
        """What a commander adds to the actor update's backward pass, and its logs (FLE: Eq. 9's
        beta * KL). None here."""
        return 0.0, {}

    def aux_loss(self, out: PolicyOut, obs: torch.Tensor, agent: int | None,
                 current: torch.Tensor | None) -> tuple[torch.Tensor | float, dict]:
        """Auxiliary loss components of the actor update beyond the paper's Eq. 8-9, and their
        logs (FLE: the latent-usage term, ``mi_coef``). ``agent``: the agent stepped in a
        sequential update, else None; ``current``: ``own_policy``'s joint action there."""
        return 0.0, {}

    def log_columns(self) -> list[str]:
        """The metrics.csv columns of what this learner's ``update`` logs (``EXPLORE_COLUMNS``, the
        same for every learner, are the loop's)."""
        return ["loss/critic", "loss/actor", "q/pred", "q/target"]

    @property
    def primary_eval_mode(self) -> EvalMode:
        """The mode logged under ``eval/``: the first of ``eval_modes``."""
        return self.eval_modes[0]

    # -- critics: Q_i(s, a_1..a_N) (centralised) or Q_i(o_i, a_i) (local) --------------------
    def q(self, critic, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """``[B, N]``: every agent's critic at the joint action ``act``."""
        if self.local_critic:
            return critic(torch.cat([obs, act], -1)).squeeze(-1)
        b = obs.shape[0]
        return critic(torch.cat([obs.reshape(b, -1), act.reshape(b, -1)], -1)).squeeze(-1)

    def q_own(self, obs, batch_act, new_act) -> torch.Tensor:
        """``[B, N]``: Q_i with only agent i's action recomputed (MADDPG's Eq. 3): the others'
        actions come from the batch, so Q_i's gradient reaches the policy through a_i alone."""
        if self.local_critic:
            return self.critic(torch.cat([obs, new_act], -1)).squeeze(-1)
        b = obs.shape[0]
        joint = torch.cat([obs.reshape(b, -1), batch_act.reshape(b, -1)], -1)
        return self.critic(joint, own_delta=new_act - batch_act).squeeze(-1)

    def q_one(self, agent: int, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """``[B, 1]``: Q_i alone (``i = agent``) at the joint action ``act``, through its own
        network only (a sequential actor update's step)."""
        if self.local_critic:
            return self.critic.group_forward(agent, torch.cat([obs[:, agent], act[:, agent]], -1))
        b = obs.shape[0]
        return self.critic.group_forward(agent, torch.cat([obs.reshape(b, -1), act.reshape(b, -1)], -1))

    def q_per_batch(self, critic, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """``[B, N]``: Q_i on batch i, for ``obs``, ``act`` ``[N * B, N, dim]`` holding N batches one
        after the other (``agent_batch: own``); critic i reads only its own batch."""
        n = self.n_agents
        rows = obs.shape[0] // n
        if self.local_critic:  # agent i's own observation and action from batch i: [N, B, dim]
            def own(t):
                return torch.diagonal(t.view(n, rows, n, -1), dim1=0, dim2=2).permute(2, 0, 1)

            x = torch.cat([own(obs), own(act)], -1)
        else:  # the joint input of batch i: [N, B, N * (obs_dim + act_dim)]
            x = torch.cat([obs.reshape(n, rows, -1), act.reshape(n, rows, -1)], -1)
        return critic.forward_groups(x).squeeze(-1).T

    # -- acting and exploring ------------------------------------------------------------------
    def start_exploring(self, n_envs: int, rng: np.random.Generator) -> None:
        """The exploration process of ``n_envs`` env copies collecting together: OU noise per
        agent and action dimension (Sec. 4.2's baselines), drawn from ``rng``, shared across agents by
        ``ou_corr``."""
        self.noise = self.make_noise(n_envs, rng)

    def make_noise(self, n_envs: int, rng: np.random.Generator, sigma: float | None = None) -> OUNoise:
        """The config's OU process for ``n_envs`` copies; ``sigma`` given: constant at that scale."""
        c = self.cfg
        if sigma is not None:
            return OUNoise((n_envs, self.n_agents, self.act_dim), c.ou_theta, sigma, rng, corr=c.ou_corr)
        return OUNoise((n_envs, self.n_agents, self.act_dim), c.ou_theta, c.ou_sigma, rng, corr=c.ou_corr,
                       sigma_end=c.ou_sigma_end, anneal_steps=c.ou_anneal_steps or c.steps // 3)

    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool = False, latent: str | None = "sample") -> np.ndarray:
        """Actions ``[n_envs, N, act_dim]`` at ``obs``. ``explore``: collecting, with this learner's
        exploration (what it adds goes into ``explore_stats``); else the policy alone (FLE: z_g
        sampled, z_g = mu with ``latent='mean'``, z_g ~ N(0, I) with ``'prior'``)."""
        o = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        if not explore:
            return self.policy(o, latent=latent).action.cpu().numpy()
        act, policy_act = self.explore(o)
        self.explore_stats.add(act - policy_act)
        return act

    def explore(self, obs: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        """The action collected and the policy's own: OU noise added, clipped to the action box."""
        act = self.policy(obs).action.cpu().numpy()
        return with_noise(act, self.noise), act

    def eval_actor(self, mode: EvalMode, n_envs: int, rng: np.random.Generator) -> Callable[[np.ndarray], np.ndarray]:
        """How ``n_envs`` env copies act in an evaluation in ``mode``, each playing one episode:
        the policy (with ``mode.latent``), and with ``mode.noise`` a fresh exploration process of
        its own, drawn from ``rng`` (the evaluation's generator, never the training's)."""
        if not mode.noise:
            return lambda obs: self.act(obs, latent=mode.latent)
        # an annealed noise plays at the scale training has reached
        noise = self.make_noise(n_envs, rng, sigma=None if self.noise is None else self.noise.sigma)
        return lambda obs: with_noise(self.act(obs, latent=mode.latent), noise)

    def observe(self, reward: np.ndarray, done: np.ndarray) -> None:
        """After each env step: the reward normaliser sees the rewards (Sec. 4.2), and the
        exploration of the copies whose episode ended (``done``) restarts."""
        self.reward_std.update(reward)
        if done.any() and self.noise is not None:
            self.noise.reset(done)

    # -- one update (Algorithm 1, inner loop) -------------------------------------------------
    @property
    def batch_rows(self) -> int:
        """Transitions one update reads: a batch per agent when agents are updated in turn, each
        with its own (rows ``i * batch_size ...`` are agent i's), else one batch."""
        own = self.cfg.agent_updates == "sequential" and self.cfg.agent_batch == "own"
        return self.cfg.batch_size * (self.n_agents if own else 1)

    def normalised_reward(self, rew: torch.Tensor, moments=None) -> torch.Tensor:
        """The reward the critic sees (Sec. 4.2's "reward normalization"): divided by the running
        std (``running_std``), or per agent shifted and scaled by the replay buffer's mean and std
        (``buffer``, the authors' code; ``moments`` from ``ReplayBuffer.reward_moments``)."""
        cfg = self.cfg
        if not cfg.reward_norm:
            return rew
        if cfg.reward_norm_mode == "running_std":
            return rew / (self.reward_std.std + 1e-8)
        if moments is None:
            raise ValueError("reward_norm_mode 'buffer' needs the replay buffer's reward moments")
        mean, std = moments
        return (rew - mean) / (std + 1e-8)

    def update(self, batch, reward_moments=None) -> dict[str, float]:
        """One gradient update from ``batch`` (``batch_rows`` transitions): all agents at once, or
        with ``agent_updates: sequential`` one agent after the other (``fle.algos.sequential``)."""
        if self.cfg.agent_updates == "sequential":
            return update_sequential(self, batch, reward_moments)
        cfg = self.cfg
        reward = self.normalised_reward(batch.rew, reward_moments)

        # Critic, Eq. 7. The target is computed without gradient from the target networks.
        with torch.no_grad():
            next_act = self.policy(batch.next_obs, target=cfg.target_action == "target").action
            q_next = self.q(self.critic_target, batch.next_obs, next_act)
        q = self.q(self.critic, batch.obs, batch.act)
        c = self.critic_step(q, q_next, reward, batch.done)

        # Actor, Eq. 8 (FLE adds its commander's Eq. 9 through commander_term). The critic is
        # frozen so that this backward pass computes no critic weight gradients.
        self.critic.requires_grad_(False)
        out = self.policy(batch.obs, update=True)
        if cfg.actor_q == "all":  # every Q_j at the fresh joint action: its gradient reaches every actor
            q_pi = self.q(self.critic, batch.obs, out.action)
        else:
            # The others' actions: the batch's, or their current policies' (detached: Q_i's gradient
            # reaches the policy through a_i only, either way)
            partners = batch.act if cfg.others_actions == "batch" else out.action.detach()
            q_pi = self.q_own(batch.obs, partners, out.action)
        loss, actor_value, extra_logs = self.actor_objective(out, q_pi, batch.obs, None, None)
        self.actor_opt.zero_grad(set_to_none=True)
        loss.backward()
        self.critic.requires_grad_(True)
        self.clip_actor()
        self.actor_opt.step()

        self.soft_updates()
        return {"loss/critic": c.loss.item(), "loss/actor": actor_value.item(), "q/pred": c.q.mean().item(),
                "q/target": c.q_target.mean().item(), **{k: float(v) for k, v in extra_logs.items()}}

    def actor_objective(self, out: PolicyOut, q_pi: torch.Tensor, obs: torch.Tensor, agent: int | None,
                        current: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor, dict]:
        """The actor update's loss: Eq. 8 (``actor_loss``) plus the hooks' terms (``commander_term``,
        ``aux_loss``) and the pre-tanh penalty; with Eq. 8's value and the hooks' logs. ``agent``
        and ``current`` as for ``aux_loss``."""
        a = actor_loss(q_pi)
        commander, logs = self.commander_term(out, q_pi)
        aux, aux_logs = self.aux_loss(out, obs, agent, current)
        return a.loss + (commander + aux) + self.preact_loss(out), a.loss, {**logs, **aux_logs}

    def critic_step(self, q, q_next, reward, done):
        c = critic_loss(q, q_next, reward, done, self.cfg.gamma)
        self.critic_opt.zero_grad(set_to_none=True)
        c.loss.backward()
        self.clip_critic()
        self.critic_opt.step()
        return c

    def preact_loss(self, out: PolicyOut) -> torch.Tensor | float:
        return preactivation_penalty(out.preact, self.cfg.preact_l2) if out.preact is not None else 0.0

    def soft_updates(self) -> None:
        """Eq. 10: soft target updates, after every optimiser step of the update."""
        soft_update(self.critic_target, self.critic, self.cfg.tau)
        soft_update(self.actor_target, self.actor, self.cfg.tau)

    def per_agent_nets(self) -> list[GroupedMLP]:
        """The actor's networks with one group of weights per agent (the rest of the actor
        optimiser's parameters are shared by all agents)."""
        return [m for m in self.actor.modules() if isinstance(m, GroupedMLP) and m.n_groups == self.n_agents]

    # -- gradient clipping (grad_clip, grad_clip_scope) -----------------------------------------
    def clip(self, own: list[GroupedMLP], shared: list[nn.Module]) -> None:
        """``grad_clip`` by ``grad_clip_scope`` over networks with one group of weights per agent
        (``own``) and networks all agents share: 'global', all of them by one norm; 'per_agent'
        (the authors' code: an optimiser per agent), agent i's groups of ``own`` together by their
        own norm, and each shared network alone."""
        if self.cfg.grad_clip is None:
            return
        if self.cfg.grad_clip_scope == "global":
            nn.utils.clip_grad_norm_([p for m in (*own, *shared) for p in m.parameters()], self.cfg.grad_clip)
            return
        if own:
            clip_grad_norm_per_group(own, self.cfg.grad_clip)
        for m in shared:
            nn.utils.clip_grad_norm_(list(m.parameters()), self.cfg.grad_clip)

    def clip_critic(self) -> None:
        """The critics: one per agent (MADDPG, independent DDPG), or one shared (PS-DDPG's)."""
        per_agent = self.critic.n_groups == self.n_agents
        self.clip([self.critic] if per_agent else [], [] if per_agent else [self.critic])

    def clip_actor(self) -> None:
        """Every network of the actor optimiser (``per_agent_nets`` and ``shared_modules``)."""
        self.clip(self.per_agent_nets(), self.shared_modules())

    def clip_actor_nets(self, nets: list[GroupedMLP]) -> None:
        """One agent's step in a sequential round: the per-agent networks."""
        self.clip(nets, [])

    def clip_shared(self) -> None:
        """After a sequential round: the shared networks, stepped once."""
        self.clip([], self.shared_modules())

    def shared_modules(self) -> list[nn.Module]:
        """Networks of the actor optimiser that all agents share (none in MADDPG; a shared actor
        is one group, and with one group clipping it alone is its global norm), the auxiliary
        losses' last."""
        mine = {id(m) for m in self.per_agent_nets()}
        return [*(m for m in self.actor.modules() if isinstance(m, GroupedMLP) and id(m) not in mine),
                *self.aux_modules]

    # -- state --------------------------------------------------------------------------------
    def full_state(self) -> dict:
        return {"modules": self.state_dict(), "critic_opt": self.critic_opt.state_dict(),
                "actor_opt": self.actor_opt.state_dict(), "reward_std": self.reward_std.state_dict()}

    def load_full_state(self, s: dict) -> None:
        self.load_state_dict(s["modules"])
        self.critic_opt.load_state_dict(s["critic_opt"])
        self.actor_opt.load_state_dict(s["actor_opt"])
        self.reward_std.load_state_dict(s["reward_std"])

    def load_fork_state(self, s: dict) -> dict[str, list[str]]:
        """A checkpoint of this learner's networks, written under settings that differ in
        ``fle.config.FORKABLE`` ones (``fle train --fork``). Two things a plain load would get
        wrong: an auxiliary network (``add_aux_module``) that one side has and the other lacks,
        which is dropped from the checkpoint or starts fresh here, and each optimiser group's
        learning rate, which is this config's, not the checkpoint's. Every other network must match
        by name and shape. Returns the auxiliary networks ``dropped`` and ``fresh``."""
        aux = {name for name, m in self.named_children() if any(m is a for a in self.aux_modules)}
        own, saved = self.state_dict(), s["modules"]
        # an auxiliary network starts fresh where the checkpoint lacks it or holds it in another
        # shape (``mi_reads`` changes what the regressor reads)
        fresh = sorted({k.split(".")[0] for k in own if k not in saved or saved[k].shape != own[k].shape})
        dropped = sorted({k.split(".")[0] for k in saved if k not in own})
        if not set(fresh) <= aux or set(dropped) & {name for name, _ in self.named_children()}:
            raise ValueError(f"networks differ beyond the auxiliary ones (missing: {fresh}, extra: {dropped})")
        self.load_state_dict({k: v for k, v in saved.items() if k in own and k.split(".")[0] not in fresh},
                             strict=False)
        self.critic_opt.load_state_dict(with_lrs(s["critic_opt"], self.critic_opt))
        # the auxiliary groups come after the actor's own (add_aux_module): keep the saved state of
        # the actor's groups, and of the auxiliary ones where both sides hold the same networks
        # (where one changes, every auxiliary group's Adam state starts afresh)
        base = len(self.actor_opt.param_groups) - len(self.aux_modules)
        mine, theirs = self.actor_opt.state_dict(), s["actor_opt"]
        if dropped or fresh:
            n_base = sum(len(g["params"]) for g in theirs["param_groups"][:base])
            theirs = {"state": {i: v for i, v in theirs["state"].items() if int(i) < n_base},
                      "param_groups": [*theirs["param_groups"][:base], *mine["param_groups"][base:]]}
        self.actor_opt.load_state_dict(with_lrs(theirs, self.actor_opt))
        self.reward_std.load_state_dict(s["reward_std"])
        return {"dropped": dropped, "fresh": fresh}


def with_lrs(saved: dict, opt: torch.optim.Optimizer) -> dict:
    """``saved``, an optimiser's state dict, with the learning rate of each group set to ``opt``'s
    (a fork's config), so that a changed rate is not overwritten by the checkpoint's."""
    if len(saved["param_groups"]) != len(opt.param_groups):
        raise ValueError(f"the optimiser has {len(opt.param_groups)} groups, the checkpoint "
                         f"{len(saved['param_groups'])}")
    groups = [{**g, "lr": mine["lr"]} for g, mine in zip(saved["param_groups"], opt.param_groups)]
    return {**saved, "param_groups": groups}


def agent_out(out) -> PolicyOut:
    """One agent's ``group_forward`` result (with ``preact``, a pair) -> its :class:`PolicyOut`:
    action ``[B, act_dim]``, and ``preact`` as ``[B, 1, act_dim]``, agent i's slice of the joint
    pass's."""
    if isinstance(out, tuple):
        return PolicyOut(out[0], out[1].unsqueeze(1))
    return PolicyOut(out)


class PSDDPG(MADDPG):
    """Parameter-sharing DDPG (Sec. 4.2, Gupta et al. 2017): one actor for all agents, its input
    including the agent's index, and one critic Q(o_i, a_i) on the agent's own observation and
    action, shared by all agents (fully decentralised learning; docs/design.md says how this
    reads the paper's text)."""

    share_actor = True
    local_critic = True


class PSMADDPG(MADDPG):
    """MADDPG with one actor for all agents (its input including the agent's index), the
    centralised critics Q_i(s, a_1..a_N) kept per agent: the shared actor of PS-DDPG without its
    shared local critic, so that a comparison with MADDPG isolates the sharing of the policy
    (our baseline, not the paper's; issue 28: a team whose separately updated actors drift apart)."""

    share_actor = True


class IDDPG(MADDPG):
    """Independent DDPG: every agent its own actor pi_i(o_i) and its own local critic
    Q_i(o_i, a_i), learning as if the other agents were part of the environment (the first
    author's code's decentralised option; docs/design.md)."""

    local_critic = True
