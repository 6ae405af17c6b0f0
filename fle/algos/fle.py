"""FLE: MADDPG plus a feudal commander (Sec. 3).

The commander q_phi(z|s) maps the joint observation to a diagonal Gaussian (Eq. 4); one sample
z_g = mu + sigma * eps (Eq. 5) is broadcast to every agent, whose policy decoder computes
pi_theta2(a_i | o_i, pi_theta1(o_i, z_g)) (Eq. 6). Exploration comes from sampling z_g: no action
noise. Everything else (critics, targets, the update order) is MADDPG's.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from fle.algos.maddpg import MADDPG, make_mlp
from fle.losses import commander_loss, scale_grad
from fle.nets import soft_update


class Commander(nn.Module):
    """q_phi(z|s): an MLP phi(s) with two linear heads, mu and log sigma^2 (Eq. 4)."""

    def __init__(self, cfg, state_dim: int):
        super().__init__()
        # Both heads in one output layer of size 2n: [mu | log_var].
        self.net = make_mlp(cfg, 1, state_dim, cfg.commander_hidden, 2 * cfg.latent_dim)
        self.latent_dim = cfg.latent_dim

    def forward(self, s: torch.Tensor):
        """``s``: ``[B, state_dim]`` -> ``mu``, ``log_var``: ``[B, latent_dim]``."""
        mu, log_var = self.net(s.unsqueeze(1)).squeeze(1).chunk(2, -1)
        return mu, log_var


class PolicyDecoder(nn.Module):
    """pi_theta2(a_i | o_i, pi_theta1(o_i, z_g)) for every agent (Eq. 6), per-agent weights."""

    def __init__(self, n_agents: int, obs_dim: int, act_dim: int, cfg):
        super().__init__()
        self.local = make_mlp(cfg, n_agents, obs_dim + cfg.latent_dim, cfg.local_latent_hidden, cfg.local_latent_dim)
        self.head = make_mlp(cfg, n_agents, obs_dim + cfg.local_latent_dim, cfg.actor_hidden, act_dim, out_act="tanh")

    def forward(self, obs: torch.Tensor, z_g: torch.Tensor) -> torch.Tensor:
        """``obs`` ``[B, N, obs_dim]``, ``z_g`` ``[B, N, latent_dim]`` -> ``[B, N, act_dim]``."""
        z_i = self.local(torch.cat([obs, z_g], -1))
        return self.head(torch.cat([obs, z_i], -1))


class FLE(MADDPG):
    action_noise = False  # Sec. 3.3: "we disable the exploration strategy (Gaussian or OU)"
    shared_latent = True  # one eps per step for all agents; False is "FLE w/o sharing latent"

    def build_actor(self, groups: int) -> nn.Module:
        cfg = self.cfg
        self.commander = Commander(cfg, self.n_agents * self.obs_dim)
        self.commander_target = copy.deepcopy(self.commander).requires_grad_(False)
        return PolicyDecoder(self.n_agents, self.obs_dim, self.act_dim, cfg)

    def actor_param_groups(self) -> list[dict]:
        lr = self.cfg.commander_lr if self.cfg.commander_lr is not None else self.cfg.actor_lr
        return [*super().actor_param_groups(), {"params": list(self.commander.parameters()), "lr": lr}]

    def sample_z(self, obs: torch.Tensor, target: bool, mean: bool = False):
        """z_g for every agent, ``[B, N, latent_dim]``, with the commander's mu and log_var."""
        commander = self.commander_target if target else self.commander
        b, n = obs.shape[:2]
        mu, log_var = commander(obs.reshape(b, -1))  # s = (o_1, ..., o_N), Sec. 3.1
        if mean:
            return mu.unsqueeze(1).expand(-1, n, -1), mu, log_var
        # Eq. 5, the reparameterisation trick. Shared: one eps per state for all agents.
        eps_shape = (b, 1 if self.shared_latent else n, self.cfg.latent_dim)
        eps = torch.randn(eps_shape, device=obs.device, dtype=obs.dtype)
        z_g = mu.unsqueeze(1) + torch.exp(0.5 * log_var).unsqueeze(1) * eps
        return z_g.expand(-1, n, -1), mu, log_var

    def policy(self, obs, mode: str = "train", target: bool = False):
        # In updates z_g is drawn afresh from the current commander for each sampled state
        # (Eq. 8, 9: "z_g = q_phi(s)"); z' ~ q'_phi(z|s') for the critic target (Eq. 7).
        z_g, mu, log_var = self.sample_z(obs, target=target, mean=(mode == "eval_mean"))
        actor = self.actor_target if target else self.actor
        if mode == "train" and not target:
            # Eq. 9 averages the path derivative over agents: the sum of N actor losses would
            # hand phi N times that, so z_g's gradient is scaled by 1/N on its way back. Each
            # actor's own gradient (Eq. 8) is untouched. One backward pass serves both.
            z_g = scale_grad(z_g, 1.0 / self.n_agents)
        return actor(obs, z_g), {"mu": mu, "log_var": log_var}

    def extra_actor_loss(self, extras: dict):
        # The path term of Eq. 9 reaches phi through the actor loss (see ``policy``); what the
        # commander adds on its own is the KL regulariser.
        cmd = commander_loss(extras["q_pi"], extras["mu"], extras["log_var"], self.cfg.beta)
        latent_std = torch.exp(0.5 * extras["log_var"]).mean()
        return self.cfg.beta * cmd.kl, {"loss/commander": cmd.loss.item(), "fle/kl": cmd.kl.item(),
                                        "fle/latent_std": latent_std.item()}

    def extra_soft_update(self) -> None:
        soft_update(self.commander_target, self.commander, self.cfg.tau)


class FLEIndependent(FLE):
    """FLE without a shared latent (Sec. 4.4): every agent draws its own eps."""

    shared_latent = False
