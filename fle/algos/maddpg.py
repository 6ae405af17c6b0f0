"""MADDPG (Lowe et al. 2017; the paper's Sec. 2.3) with all agents batched.

Actors ``pi_i(o_i)`` and centralised critics ``Q_i(s, a_1..a_N)`` are :class:`GroupedMLP`s: one
batched pass serves every agent. ``s`` is the concatenation of all observations (Sec. 3.1).
The class exposes the hooks that FLE (``fle.algos.fle``) overrides: how actions are computed for
acting, for the target and for the actor update, and what the actor loss adds.
PS-DDPG is this class with a shared actor and a local critic (``share_actor``, ``local_critic``).
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn

from fle.config import Config
from fle.losses import actor_loss, critic_loss
from fle.nets import GroupedMLP, JointInputMLP, soft_update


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


class OUNoise:
    """Ornstein-Uhlenbeck exploration noise, one process per env, agent and action dimension
    (dt = 1): x <- x - theta * x + sigma * N(0, 1)."""

    def __init__(self, shape, theta: float, sigma: float, rng: np.random.Generator):
        self.theta, self.sigma, self.rng = theta, sigma, rng
        self.x = np.zeros(shape, np.float32)

    def sample(self) -> np.ndarray:
        self.x += -self.theta * self.x + self.sigma * self.rng.standard_normal(self.x.shape, np.float32)
        return self.x

    def reset(self, mask: np.ndarray) -> None:
        self.x[mask] = 0.0


def make_mlp(cfg: Config, groups: int, in_dim: int, hidden, out_dim: int, out_act: str | None = None) -> GroupedMLP:
    """A :class:`GroupedMLP` with the config's initialisation and hidden activation."""
    return GroupedMLP(groups, in_dim, hidden, out_dim, out_act=out_act, init=cfg.init,
                      init_gain=cfg.init_gain, activation=cfg.activation)


class MADDPG(nn.Module):
    share_actor = False   # one actor for all agents (PS-DDPG)
    local_critic = False  # Q_i(o_i, a_i) instead of Q_i(s, a_1..a_N) (PS-DDPG)
    action_noise = True   # OU noise when acting; FLE explores through z_g instead

    def __init__(self, cfg: Config, n_agents: int, obs_dim: int, act_dim: int, device: torch.device):
        super().__init__()
        self.cfg, self.n_agents, self.obs_dim, self.act_dim = cfg, n_agents, obs_dim, act_dim
        self.device = device
        groups = 1 if self.share_actor else n_agents
        self.actor = self.build_actor(groups)
        if self.local_critic:
            self.critic = make_mlp(cfg, 1, obs_dim + act_dim, cfg.critic_hidden, 1)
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

    def policy(self, obs: torch.Tensor, mode: str = "train", target: bool = False):
        """Actions ``[B, N, act_dim]`` and the extras the actor loss needs (none here).

        ``mode``: 'act' (collecting), 'eval_sample' / 'eval_mean' (evaluating), 'train'."""
        actor = self.actor_target if target else self.actor
        return actor(self.actor_input(obs)), {}

    def extra_actor_loss(self, extras: dict) -> tuple[torch.Tensor | float, dict]:
        return 0.0, {}

    def extra_soft_update(self) -> None:
        pass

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

    # -- acting -------------------------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs: np.ndarray, mode: str = "act") -> np.ndarray:
        o = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        a, _ = self.policy(o, mode=mode)
        return a.cpu().numpy()

    # -- one update (Algorithm 1, inner loop) -------------------------------------------------
    def update(self, batch) -> dict[str, float]:
        cfg = self.cfg
        reward = batch.rew / (self.reward_std.std + 1e-8) if cfg.reward_norm else batch.rew

        # Critic, Eq. 7. The target is computed without gradient from the target networks.
        with torch.no_grad():
            next_act, _ = self.policy(batch.next_obs, mode="train", target=True)
            q_next = self.q(self.critic_target, batch.next_obs, next_act)
        q = self.q(self.critic, batch.obs, batch.act)
        c = critic_loss(q, q_next, reward, batch.done, cfg.gamma)
        self.critic_opt.zero_grad(set_to_none=True)
        c.loss.backward()
        self._clip(self.critic.parameters())
        self.critic_opt.step()

        # Actor, Eq. 8 (FLE adds the commander's Eq. 9 through extra_actor_loss). The critic is
        # frozen so that this backward pass computes no critic weight gradients.
        self.critic.requires_grad_(False)
        new_act, extras = self.policy(batch.obs, mode="train")
        q_pi = self.q_own(batch.obs, batch.act, new_act)
        a = actor_loss(q_pi)
        extra_loss, extra_logs = self.extra_actor_loss({**extras, "q_pi": q_pi})
        self.actor_opt.zero_grad(set_to_none=True)
        (a.loss + extra_loss).backward()
        self.critic.requires_grad_(True)
        self._clip(p for g in self.actor_opt.param_groups for p in g["params"])
        self.actor_opt.step()

        # Eq. 10: soft target updates, after both optimiser steps.
        soft_update(self.critic_target, self.critic, cfg.tau)
        soft_update(self.actor_target, self.actor, cfg.tau)
        self.extra_soft_update()
        return {"loss/critic": c.loss.item(), "loss/actor": a.loss.item(), "q/pred": c.q.mean().item(),
                "q/target": c.q_target.mean().item(), **{k: float(v) for k, v in extra_logs.items()}}

    def _clip(self, params) -> None:
        if self.cfg.grad_clip is not None:
            nn.utils.clip_grad_norm_(list(params), self.cfg.grad_clip)

    # -- state --------------------------------------------------------------------------------
    def full_state(self) -> dict:
        return {"modules": self.state_dict(), "critic_opt": self.critic_opt.state_dict(),
                "actor_opt": self.actor_opt.state_dict(), "reward_std": self.reward_std.state_dict()}

    def load_full_state(self, s: dict) -> None:
        self.load_state_dict(s["modules"])
        self.critic_opt.load_state_dict(s["critic_opt"])
        self.actor_opt.load_state_dict(s["actor_opt"])
        self.reward_std.load_state_dict(s["reward_std"])


class PSDDPG(MADDPG):
    """Parameter-sharing DDPG (Sec. 4.2, Gupta et al. 2017): one actor for all agents, its input
    including the agent's index, and one critic on the agent's own observation and action
    (fully decentralised learning)."""

    share_actor = True
    local_critic = True
