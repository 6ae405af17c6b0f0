"""MADDPG (Lowe et al. 2017; the paper's Sec. 2.3) with all agents batched.

Actors ``pi_i(o_i)`` and centralised critics ``Q_i(s, a_1..a_N)`` are :class:`GroupedMLP`s: one
batched pass serves every agent. ``s`` is the concatenation of all observations (Sec. 3.1).
The class exposes the hooks that FLE (``fle.algos.fle``) overrides: how actions are computed for
acting, for the target and for the actor update, and what the actor loss adds.
PS-DDPG is this class with a shared actor and one shared local critic, independent DDPG with a
local critic per agent (``share_actor``, ``local_critic``).
"""

from __future__ import annotations

import copy
from typing import Callable

import numpy as np
import torch
from torch import nn
from torch.optim.adam import adam

from fle.algos.exploration import ExploreStats, OUNoise, with_noise
from fle.config import Config
from fle.evalmodes import EVAL_MODES, EvalMode
from fle.losses import actor_loss, critic_loss, preactivation_penalty
from fle.nets import GroupedMLP, JointInputMLP, clip_grad_norm_per_group, soft_update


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


def make_mlp(cfg: Config, groups: int, in_dim: int, hidden, out_dim: int, out_act: str | None = None) -> GroupedMLP:
    """A :class:`GroupedMLP` with the config's initialisation and hidden activation."""
    return GroupedMLP(groups, in_dim, hidden, out_dim, out_act=out_act, init=cfg.init,
                      init_gain=cfg.init_gain, activation=cfg.activation, out_init=cfg.out_init)


class MADDPG(nn.Module):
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

    def policy(self, obs: torch.Tensor, target: bool = False, update: bool = False, latent: str = "sample"):
        """Actions ``[B, N, act_dim]`` of the online or ``target`` actors, and the extras the actor
        loss needs (``preact``, the pre-tanh outputs, with ``preact_l2``). ``update``: the actor
        update's pass. ``latent`` ('sample' z_g or its 'mean') is FLE's, ignored here."""
        actor = self.actor_target if target else self.actor
        if self.wants_preact(update):
            act, preact = actor(self.actor_input(obs), preact=True)
            return act, {"preact": preact}
        return actor(self.actor_input(obs)), {}

    def own_policy(self, obs: torch.Tensor, agent: int):
        """Agent ``agent``'s step of a sequential actor update: its action ``[B, act_dim]`` from
        its own network alone, with the gradient; the joint action ``[B, N, act_dim]`` of the
        current actors without it (None when the partners' actions come from the batch); the
        extras (``preact`` of the agent's action, ``[B, 1, act_dim]``). The same values as
        ``policy(obs, update=True)``, but no pass of the other N - 1 networks is differentiated."""
        x = self.actor_input(obs)
        joint = None
        if self.cfg.others_actions == "policy":
            with torch.no_grad():
                joint = self.actor(x)
        own, extras = split_preact(self.actor.group_forward(agent, x[:, agent], preact=self.wants_preact(True)))
        return own, joint, extras

    def extra_actor_loss(self, extras: dict) -> tuple[torch.Tensor | float, dict]:
        """What the actor loss adds to Eq. 8, and its logs. ``extras``: the policy's, plus ``q_pi``,
        ``obs`` and ``agent`` (the agent stepped in a sequential update, else None)."""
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

    def make_noise(self, n_envs: int, rng: np.random.Generator) -> OUNoise:
        return OUNoise((n_envs, self.n_agents, self.act_dim), self.cfg.ou_theta, self.cfg.ou_sigma, rng,
                       corr=self.cfg.ou_corr)

    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool = False, latent: str | None = "sample") -> np.ndarray:
        """Actions ``[n_envs, N, act_dim]`` at ``obs``. ``explore``: collecting, with this learner's
        exploration (what it adds goes into ``explore_stats``); else the policy alone (FLE: z_g
        sampled, z_g = mu with ``latent='mean'``, z_g ~ N(0, I) with ``'prior'``)."""
        o = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        if not explore:
            return self.policy(o, latent=latent)[0].cpu().numpy()
        act, policy_act = self.explore(o)
        self.explore_stats.add(act - policy_act)
        return act

    def explore(self, obs: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        """The action collected and the policy's own: OU noise added, clipped to the action box."""
        act = self.policy(obs)[0].cpu().numpy()
        return with_noise(act, self.noise), act

    def eval_actor(self, mode: EvalMode, n_envs: int, rng: np.random.Generator) -> Callable[[np.ndarray], np.ndarray]:
        """How ``n_envs`` env copies act in an evaluation in ``mode``, each playing one episode:
        the policy (with ``mode.latent``), and with ``mode.noise`` a fresh exploration process of
        its own, drawn from ``rng`` (the evaluation's generator, never the training's)."""
        if not mode.noise:
            return lambda obs: self.act(obs, latent=mode.latent)
        noise = self.make_noise(n_envs, rng)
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
        """One gradient update from ``batch`` (``batch_rows`` transitions)."""
        if self.cfg.agent_updates == "sequential":
            return self.update_sequential(batch, reward_moments)
        cfg = self.cfg
        reward = self.normalised_reward(batch.rew, reward_moments)

        # Critic, Eq. 7. The target is computed without gradient from the target networks.
        with torch.no_grad():
            next_act, _ = self.policy(batch.next_obs, target=True)
            q_next = self.q(self.critic_target, batch.next_obs, next_act)
        q = self.q(self.critic, batch.obs, batch.act)
        c = self.critic_step(q, q_next, reward, batch.done)

        # Actor, Eq. 8 (FLE adds the commander's Eq. 9 through extra_actor_loss). The critic is
        # frozen so that this backward pass computes no critic weight gradients.
        self.critic.requires_grad_(False)
        new_act, extras = self.policy(batch.obs, update=True)
        # The others' actions: the batch's, or their current policies' (detached: Q_i's gradient
        # reaches the policy through a_i only, either way)
        partners = batch.act if cfg.others_actions == "batch" else new_act.detach()
        q_pi = self.q_own(batch.obs, partners, new_act)
        a = actor_loss(q_pi)
        extra_loss, extra_logs = self.extra_actor_loss({**extras, "q_pi": q_pi, "obs": batch.obs, "agent": None})
        self.actor_opt.zero_grad(set_to_none=True)
        (a.loss + extra_loss + self.preact_loss(extras)).backward()
        self.critic.requires_grad_(True)
        self.clip_actor()
        self.actor_opt.step()

        self.soft_updates()
        return {"loss/critic": c.loss.item(), "loss/actor": a.loss.item(), "q/pred": c.q.mean().item(),
                "q/target": c.q_target.mean().item(), **{k: float(v) for k, v in extra_logs.items()}}

    def critic_step(self, q, q_next, reward, done):
        c = critic_loss(q, q_next, reward, done, self.cfg.gamma)
        self.critic_opt.zero_grad(set_to_none=True)
        c.loss.backward()
        self.clip_critic()
        self.critic_opt.step()
        return c

    def preact_loss(self, extras: dict) -> torch.Tensor | float:
        return preactivation_penalty(extras["preact"], self.cfg.preact_l2) if "preact" in extras else 0.0

    def soft_updates(self) -> None:
        """Eq. 10: soft target updates, after every optimiser step of the update."""
        soft_update(self.critic_target, self.critic, self.cfg.tau)
        soft_update(self.actor_target, self.actor, self.cfg.tau)

    def update_sequential(self, batch, reward_moments=None) -> dict[str, float]:
        """Agents stepped in turn (the authors' loop; Algorithm 1's "for agent i to N"): agent i's
        actor update sees the actors 1..i-1 already stepped in this round. Each critic learns
        from its own batch alone against fixed targets, so the N critic steps are one batched
        step. Networks shared by the agents (FLE's commander, a shared pi_theta1, the latent
        regressor) accumulate their gradient over the round and step once after it (Algorithm 1:
        "Accumulate the gradient on z_g ... Update commander model with Eq. (9)")."""
        cfg, n = self.cfg, self.n_agents
        own = cfg.agent_batch == "own"
        rows = batch.obs.shape[0] // n if own else batch.obs.shape[0]
        reward = self.normalised_reward(batch.rew, reward_moments)
        with torch.no_grad():
            next_act, _ = self.policy(batch.next_obs, target=True)
        if own:  # critic i on batch i: group-major inputs, one per critic
            with torch.no_grad():
                q_next = self.q_per_batch(self.critic_target, batch.next_obs, next_act)
            q = self.q_per_batch(self.critic, batch.obs, batch.act)  # [B, N]
            reward = torch.diagonal(reward.view(n, rows, n), dim1=0, dim2=2)  # agent i's reward in batch i
            done = batch.done.view(n, rows).T
        else:
            with torch.no_grad():
                q_next = self.q(self.critic_target, batch.next_obs, next_act)
            q = self.q(self.critic, batch.obs, batch.act)
            done = batch.done
        c = self.critic_step(q, q_next, reward, done)

        self.critic.requires_grad_(False)
        per_agent = self.per_agent_nets()
        mine = {id(net.flat) for net in per_agent}
        shared = [p for g in self.actor_opt.param_groups for p in g["params"] if id(p) not in mine]
        shared_grad = [torch.zeros_like(p) for p in shared]
        eye = self.eye.view(n, 1, n, 1)
        actor_losses, logs = [], {}
        for i in range(n):
            part = slice(i * rows, (i + 1) * rows) if own else slice(None)
            obs = batch.obs[part]
            own_act, current, extras = self.own_policy(obs, i)
            partners = batch.act[part] if cfg.others_actions == "batch" else current
            joint_act = partners + eye[i] * (own_act.unsqueeze(1) - partners)  # a_i from actor i, with its gradient
            q_pi = self.q_one(i, obs, joint_act)  # [B, 1]: Q_i only
            a = actor_loss(q_pi)
            extra_loss, extra_logs = self.extra_actor_loss({**extras, "q_pi": q_pi, "obs": obs, "agent": i})
            self.actor_opt.zero_grad(set_to_none=True)
            (a.loss + extra_loss + self.preact_loss(extras)).backward()
            for p, acc in zip(shared, shared_grad):
                if p.grad is not None:
                    acc += p.grad
                    p.grad = None  # stepped after the round
            self.clip_actor_nets(per_agent)
            step_one_group(self.actor_opt, per_agent, i)
            actor_losses.append(a.loss.item())
            for k, v in extra_logs.items():
                logs.setdefault(k, []).append(float(v))
        for net in per_agent:  # each agent's own Adam step count: one per round
            if "step" in self.actor_opt.state[net.flat]:
                self.actor_opt.state[net.flat]["step"] += 1
            net.flat.grad = None
        if shared:
            for p, acc in zip(shared, shared_grad):
                p.grad = acc / n  # Eq. 9's average over the agents' evaluations
            self.clip_shared()
            self.actor_opt.step()  # only the shared networks hold a gradient now
        self.critic.requires_grad_(True)

        self.soft_updates()
        return {"loss/critic": c.loss.item(), "loss/actor": float(np.sum(actor_losses)),
                "q/pred": c.q.mean().item(), "q/target": c.q_target.mean().item(),
                **{k: float(np.mean(v)) for k, v in logs.items()}}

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
        is one group, and with one group clipping it alone is its global norm)."""
        mine = {id(m) for m in self.per_agent_nets()}
        return [m for m in self.actor.modules() if isinstance(m, GroupedMLP) and id(m) not in mine]

    # -- state --------------------------------------------------------------------------------
    def full_state(self) -> dict:
        return {"modules": self.state_dict(), "critic_opt": self.critic_opt.state_dict(),
                "actor_opt": self.actor_opt.state_dict(), "reward_std": self.reward_std.state_dict()}

    def load_full_state(self, s: dict) -> None:
        self.load_state_dict(s["modules"])
        self.critic_opt.load_state_dict(s["critic_opt"])
        self.actor_opt.load_state_dict(s["actor_opt"])
        self.reward_std.load_state_dict(s["reward_std"])


def split_preact(out) -> tuple[torch.Tensor, dict]:
    """One agent's ``group_forward`` result (with ``preact``, a pair) -> its action ``[B, act_dim]``
    and the extras of the actor loss (``preact`` as ``[B, 1, act_dim]``, agent i's slice of the
    joint pass's)."""
    if isinstance(out, tuple):
        return out[0], {"preact": out[1].unsqueeze(1)}
    return out, {}


def step_one_group(opt: torch.optim.Optimizer, nets: list[GroupedMLP], g: int) -> None:
    """``opt.step()`` that changes group ``g`` of ``nets`` only: the other groups keep their
    weights, their Adam moments and the step count, as if every agent had an optimiser of its
    own (the authors' code); the caller adds one to the step count after its round of N steps.
    Adam is elementwise, so its own kernel run on group g's slices (each a contiguous view of a
    network's flat tensors) is exactly the full step restricted to them. The first step, before
    Adam has made its state, steps everything and restores all but group g."""
    if any("step" not in opt.state[net.flat] for net in nets):
        first_step_one_group(opt, nets, g)
        return
    for net in nets:
        if net.flat.grad is None:
            continue
        hp = next(group for group in opt.param_groups if any(p is net.flat for p in group["params"]))
        state = opt.state[net.flat]
        slices = lambda t: [v[g] for part in net.split(t) for v in part]  # noqa: E731
        params = slices(net.flat.data)
        adam(params, slices(net.flat.grad), slices(state["exp_avg"]), slices(state["exp_avg_sq"]), [],
             [state["step"].clone() for _ in params], fused=hp["fused"], foreach=hp["foreach"],
             amsgrad=hp["amsgrad"], beta1=hp["betas"][0], beta2=hp["betas"][1], lr=hp["lr"],
             weight_decay=hp["weight_decay"], eps=hp["eps"], maximize=hp["maximize"],
             decoupled_weight_decay=hp.get("decoupled_weight_decay", False))


def first_step_one_group(opt: torch.optim.Optimizer, nets: list[GroupedMLP], g: int) -> None:
    saved = []
    for net in nets:
        state = opt.state[net.flat]
        saved.append({"flat": net.flat.detach().clone(), **{k: v.clone() for k, v in state.items()}})
    opt.step()
    for net, old in zip(nets, saved):
        state = opt.state[net.flat]
        for key, now in (("flat", net.flat.data), ("exp_avg", state.get("exp_avg")),
                         ("exp_avg_sq", state.get("exp_avg_sq"))):
            if now is None:
                continue
            before = old.get(key, torch.zeros_like(now))  # Adam starts its moments at 0
            views = lambda t: [v for part in net.split(t) for v in part]  # noqa: E731
            for src, dst in zip(views(now), views(before)):
                dst[g] = src[g]  # group g takes the step's result
            now.copy_(before)
        if "step" in state:
            state["step"].copy_(old.get("step", torch.zeros_like(state["step"])))


class PSDDPG(MADDPG):
    """Parameter-sharing DDPG (Sec. 4.2, Gupta et al. 2017): one actor for all agents, its input
    including the agent's index, and one critic Q(o_i, a_i) on the agent's own observation and
    action, shared by all agents (fully decentralised learning; docs/design.md says how this
    reads the paper's text)."""

    share_actor = True
    local_critic = True


class IDDPG(MADDPG):
    """Independent DDPG: every agent its own actor pi_i(o_i) and its own local critic
    Q_i(o_i, a_i), learning as if the other agents were part of the environment (the first
    author's code's decentralised option; docs/design.md)."""

    local_critic = True
