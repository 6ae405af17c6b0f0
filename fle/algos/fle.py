"""FLE: MADDPG plus a feudal commander (Sec. 3).

The commander q_phi(z|s) maps the joint observation to a diagonal Gaussian (Eq. 4); one sample
z_g = mu + sigma * eps (Eq. 5) is broadcast to every agent, whose policy decoder computes
pi_theta2(a_i | o_i, pi_theta1(o_i, z_g)) (Eq. 6). Exploration comes from sampling z_g: no action
noise. Everything else (critics, targets, the update order) is MADDPG's.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from fle.algos.exploration import LatentNoise
from fle.algos.maddpg import MADDPG, PolicyOut, agent_out, make_mlp
from fle.diagnostics import LATENT_COLUMNS
from fle.evalmodes import EVAL_MODES, EvalMode
from fle.losses import commander_loss, commander_path_term, latent_usage_loss
from fle.nets import GroupedMLP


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
    """pi_theta2(a_i | o_i, pi_theta1(o_i, z_g)) for every agent (Eq. 6), per-agent weights; with
    ``share_local_latent`` one pi_theta1 for all agents (Eq. 6 writes theta_1 without an index).

    ``latent_skip`` > 0 (our extension, not the paper's) adds a linear path from z_g to each agent's
    pre-tanh output, W_i z_g. Through pi_theta1 and pi_theta2 alone, z_g reaches the N actions
    through N independently initialised networks, so at the start the perturbations it causes are
    small and uncorrelated across agents (docs/exploration.md). Every W_i starts as the same matrix,
    its columns of norm ``latent_skip``: one sample of z_g then moves every agent's action the same
    way, by a pre-tanh std of ``latent_skip`` per unit of sigma, from the first step. The W_i are
    the agents' own weights, trained with the decoders, so each agent can learn its own reading.

    ``share_decoder`` (our extension, not the paper's) makes every network here one for all agents,
    its input the agent's observation with its one-hot index (as PS-DDPG's actor reads it): the
    agents' actions then differ only through what they observe, not through N networks updated
    apart, which at N = 10 drift the team out of a joint capture within a few hundred updates
    (results/coordinated/README.md, "When the team parts")."""

    def __init__(self, n_agents: int, obs_dim: int, act_dim: int, cfg, shared: bool | None = None):
        super().__init__()
        self.shared = cfg.share_decoder if shared is None else shared
        groups = 1 if self.shared else n_agents
        if self.shared:
            self.register_buffer("ids", torch.eye(n_agents))  # the one-hot index each agent reads
            obs_dim += n_agents
        local_groups = 1 if cfg.share_local_latent or self.shared else n_agents
        self.local = make_mlp(cfg, local_groups, obs_dim + cfg.latent_dim, cfg.local_latent_hidden,
                              cfg.local_latent_dim)
        self.head = make_mlp(cfg, groups, obs_dim + cfg.local_latent_dim, cfg.actor_hidden, act_dim, out_act="tanh")
        self.skip = None
        if cfg.latent_skip > 0:
            self.skip = make_mlp(cfg, groups, cfg.latent_dim, (), act_dim)
            with torch.no_grad():
                w, b = self.skip.weights[0], self.skip.biases[0]  # [N, latent_dim, act_dim], [N, 1, act_dim]
                shared = w[0] / w[0].norm(dim=0, keepdim=True) * cfg.latent_skip
                w.copy_(shared.expand_as(w))
                b.zero_()

    def forward(self, obs: torch.Tensor, z_g: torch.Tensor, preact: bool = False):
        """``obs`` ``[B, N, obs_dim]``, ``z_g`` ``[B, N, latent_dim]`` -> ``[B, N, act_dim]`` (and the
        pre-tanh output with ``preact``)."""
        obs = self.indexed(obs)
        z_i = self.local(torch.cat([obs, z_g], -1))
        x = torch.cat([obs, z_i], -1)
        if self.skip is None:
            return self.head(x, preact=preact)
        return self._with_skip(self.head(x, preact=True)[1] + self.skip(z_g), preact)

    def indexed(self, obs: torch.Tensor) -> torch.Tensor:
        """What the networks read of ``obs`` ``[B, N, obs_dim]``: one decoder for the team reads each
        agent's one-hot index beside its observation; N decoders read the observation alone."""
        if not self.shared:
            return obs
        return torch.cat([obs, self.ids.to(obs.dtype).expand(obs.shape[0], -1, -1)], -1)

    def agent_forward(self, agent: int, obs: torch.Tensor, z_g: torch.Tensor, preact: bool = False):
        """Agent ``agent``'s decoder alone: ``obs`` ``[B, obs_dim]``, ``z_g`` ``[B, latent_dim]`` ->
        ``[B, act_dim]`` (and the pre-tanh output with ``preact``)."""
        group = agent
        if self.shared:  # the one decoder, told which agent it acts for
            obs, group = torch.cat([obs, self.ids[agent].to(obs.dtype).expand(obs.shape[0], -1)], -1), 0
        z_i = self.local.group_forward(0 if self.local.n_groups == 1 else group, torch.cat([obs, z_g], -1))
        x = torch.cat([obs, z_i], -1)
        if self.skip is None:
            return self.head.group_forward(group, x, preact=preact)
        pre = self.head.group_forward(group, x, preact=True)[1] + self.skip.group_forward(group, z_g)
        return self._with_skip(pre, preact)

    @staticmethod
    def _with_skip(pre: torch.Tensor, preact: bool):
        act = torch.tanh(pre)
        return (act, pre) if preact else act


class LatentRegressor(nn.Module):
    """q_psi(z_g | s, a_1..a_N) of the latent-usage term (``mi_coef``): the mean of a unit-variance
    Gaussian over z_g, an MLP with the commander's hidden sizes."""

    def __init__(self, cfg, in_dim: int, out_dim: int):
        super().__init__()
        self.net = make_mlp(cfg, 1, in_dim, cfg.commander_hidden, out_dim)

    def forward(self, s: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """``s`` ``[B, N * obs_dim]``, ``a`` ``[B, N * act_dim]`` (``[B, act_dim]``, the team's mean,
        with ``mi_reads: team_mean``) -> ``[B, out_dim]``."""
        return self.net(torch.cat([s, a], -1).unsqueeze(1)).squeeze(1)


class FLEActor(nn.Module):
    """FLE's actor: the commander q_phi(z|s) and the policy decoders in one module (Sec. 3.3: the
    commander is "a part of the actor"), so that the target actor, one copy of this module,
    holds the target commander too, and one soft update (Eq. 10) moves both."""

    def __init__(self, cfg, n_agents: int, obs_dim: int, act_dim: int, shared_decoder: bool | None = None):
        super().__init__()
        self.commander = Commander(cfg, n_agents * obs_dim)
        self.decoder = PolicyDecoder(n_agents, obs_dim, act_dim, cfg, shared=shared_decoder)


class FLE(MADDPG):
    shared_latent = True  # one eps per step for all agents; False is "FLE w/o sharing latent"
    has_latent = True
    # sampled z_g (the configured primary, eval_latent), z_g = mu, and z_g from the prior N(0, I)
    eval_modes = (EVAL_MODES["sample"], EVAL_MODES["mean"], EVAL_MODES["prior"])

    def __init__(self, cfg, n_agents: int, obs_dim: int, act_dim: int, device: torch.device):
        super().__init__(cfg, n_agents, obs_dim, act_dim, device)
        if cfg.mi_coef > 0:  # trained jointly with the decoders, at the commander's rate
            z_out = cfg.latent_dim * (1 if self.shared_latent else n_agents)
            a_in = act_dim if cfg.mi_reads == "team_mean" else n_agents * act_dim
            self.latent_regressor = LatentRegressor(cfg, n_agents * obs_dim + a_in, z_out).to(device)
            self.add_aux_module(self.latent_regressor, self.commander_lr)

    def build_actor(self, groups: int) -> nn.Module:
        # a shared actor (ps_fle) is one decoder for the team, whatever share_decoder says
        return FLEActor(self.cfg, self.n_agents, self.obs_dim, self.act_dim, True if self.share_actor else None)

    @property
    def commander_lr(self) -> float:
        return self.cfg.commander_lr if self.cfg.commander_lr is not None else self.cfg.actor_lr

    def actor_param_groups(self) -> list[dict]:
        return [{"params": list(self.actor.decoder.parameters()), "lr": self.cfg.actor_lr},
                {"params": list(self.actor.commander.parameters()), "lr": self.commander_lr}]

    def per_agent_nets(self) -> list[GroupedMLP]:
        # the commander serves every agent, even when a single agent makes it one group per agent
        return [m for m in super().per_agent_nets() if m is not self.actor.commander.net]

    @property
    def primary_eval_mode(self) -> EvalMode:
        return EVAL_MODES[self.cfg.eval_latent]

    def log_columns(self) -> list[str]:
        extra = ["fle/latent_mse"] if self.cfg.mi_coef > 0 else []
        return [*super().log_columns(), "loss/commander", "fle/kl", "fle/latent_std", *LATENT_COLUMNS, *extra]

    def start_exploring(self, n_envs: int, rng: np.random.Generator) -> None:
        """No action noise (Sec. 3.3: "we disable the exploration strategy (Gaussian or OU)"): FLE
        explores through z_g, its eps drawn afresh at every step (Algorithm 1) or from a
        :class:`LatentNoise` per env copy (``latent_corr``, ``latent_hold``)."""
        cfg = self.cfg
        if cfg.latent_corr == 0 and cfg.latent_hold == 1:
            self.noise = None
            return
        shape = (n_envs, 1 if self.shared_latent else self.n_agents, cfg.latent_dim)
        self.noise = LatentNoise(shape, cfg.latent_corr, cfg.latent_hold, self.device)

    def explore(self, obs: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        """The action at the sampled z_g and, as the policy's own, the action at z_g = mu (what the
        latent adds is their difference), from one commander pass and one decoder pass."""
        eps = self.noise.sample() if self.noise is not None else None
        z_g, mu, _ = self.sample_z(obs, target=False, eps=eps)
        a = self.actor.decoder(torch.cat([obs, obs]), torch.cat([z_g, mu.unsqueeze(1).expand_as(z_g)]))
        a = a.cpu().numpy()
        return a[:len(obs)], a[len(obs):]

    @property
    def latent_grad_scale(self) -> float:
        """Eq. 9 averages the path derivative over agents. A joint update sums the N actor losses
        in one backward pass, so z_g's gradient is scaled by 1/N (``commander_path_term``); a
        sequential one averages the commander's gradient over its N agent steps itself."""
        return 1.0 if self.cfg.agent_updates == "sequential" else 1.0 / self.n_agents

    def sample_z(self, obs: torch.Tensor, target: bool, mean: bool = False, eps: torch.Tensor | None = None):
        """z_g for every agent, ``[B, N, latent_dim]``, with the (target) commander's mu and log_var;
        ``eps`` (``[B, 1 or N, latent_dim]``) from a :class:`LatentNoise`, else drawn here."""
        commander = (self.actor_target if target else self.actor).commander
        b, n = obs.shape[:2]
        mu, log_var = commander(obs.reshape(b, -1))  # s = (o_1, ..., o_N), Sec. 3.1
        if mean:
            return mu.unsqueeze(1).expand(-1, n, -1), mu, log_var
        # Eq. 5, the reparameterisation trick. Shared: one eps per state for all agents.
        if eps is None:
            eps_shape = (b, 1 if self.shared_latent else n, self.cfg.latent_dim)
            eps = torch.randn(eps_shape, device=obs.device, dtype=obs.dtype)
        z_g = mu.unsqueeze(1) + torch.exp(0.5 * log_var).unsqueeze(1) * eps
        return z_g.expand(-1, n, -1), mu, log_var

    def prior_z(self, obs: torch.Tensor) -> torch.Tensor:
        """z_g ~ N(0, I), the prior of Eq. 9's KL term, ``[B, N, latent_dim]`` (one draw per state for
        the team, or one per agent without a shared latent): the commander is not consulted, so
        acting needs no joint observation."""
        b, n = obs.shape[:2]
        eps = torch.randn((b, 1 if self.shared_latent else n, self.cfg.latent_dim), device=obs.device, dtype=obs.dtype)
        return eps.expand(-1, n, -1)

    def policy(self, obs, target: bool = False, update: bool = False, latent: str = "sample") -> PolicyOut:
        decoder = (self.actor_target if target else self.actor).decoder
        if latent == "prior":  # evaluation only: no commander pass, so no mu or log_var to return
            return PolicyOut(decoder(obs, self.prior_z(obs)))
        # In updates z_g is drawn afresh from the current commander for each sampled state
        # (Eq. 8, 9: "z_g = q_phi(s)"); z' ~ q'_phi(z|s') for the critic target (Eq. 7).
        z_g, mu, log_var = self.sample_z(obs, target=target, mean=(latent == "mean"))
        target_z = z_g.detach() if update and self.cfg.mi_coef > 0 else None
        if update:  # Eq. 9's path term: the actor loss's gradient reaches phi through z_g, scaled
            z_g = commander_path_term(z_g, self.latent_grad_scale)
        if self.wants_preact(update):
            return PolicyOut(*decoder(obs, z_g, preact=True), mu, log_var, target_z)
        return PolicyOut(decoder(obs, z_g), None, mu, log_var, target_z)

    def own_policy(self, obs, agent: int) -> tuple[PolicyOut, torch.Tensor | None]:
        # One z_g ~ q_phi(z|s) per state for the whole team; the agent's action carries its gradient
        # to theta_i and, through z_g, to phi (Eq. 8, 9), the partners' are values at the same z_g.
        z_g, mu, log_var = self.sample_z(obs, target=False)
        decoder = self.actor.decoder
        current = None
        if self.cfg.others_actions == "policy" or self.cfg.mi_coef > 0:
            with torch.no_grad():
                current = decoder(obs, z_g)
        target_z = z_g.detach() if self.cfg.mi_coef > 0 else None
        z_own = commander_path_term(z_g[:, agent], self.latent_grad_scale)
        own = agent_out(decoder.agent_forward(agent, obs[:, agent], z_own, preact=self.wants_preact(True)))
        return own._replace(mu=mu, log_var=log_var, z_g=target_z), current

    def commander_term(self, out: PolicyOut, q_pi: torch.Tensor):
        """Eq. 9 for the commander: its value logged, its beta * KL backpropagated from here; its
        path term flows through ``commander_path_term`` in the actors' loss (``commander_loss``)."""
        cmd = commander_loss(q_pi, out.mu, out.log_var, self.cfg.beta)
        latent_std = torch.exp(0.5 * out.log_var).mean()
        logs = {"loss/commander": cmd.loss.item(), "fle/kl": cmd.kl.item(), "fle/latent_std": latent_std.item()}
        return cmd.kl_term, logs

    def aux_loss(self, out: PolicyOut, obs: torch.Tensor, agent: int | None, current: torch.Tensor | None):
        """The latent-usage term (``mi_coef``), trained through ``latent_regressor``."""
        if self.cfg.mi_coef == 0:
            return 0.0, {}
        mi = self.latent_usage(obs, out.z_g, agent, current)
        return mi.loss, {"fle/latent_mse": mi.mse.item()}

    def latent_usage(self, obs: torch.Tensor, z_g: torch.Tensor, agent: int | None, current=None):
        """The latent-usage term on the joint action a = pi(o, z_g), all N from the same z_g: its
        gradient reaches every decoder through its a_i (only agent ``agent``'s in a sequential
        step) and the regressor q_psi, never the critics (frozen here) nor the commander. Why not
        the commander: the bound is H(z_g | s) + E[log q_psi], and the error term alone would
        reward the commander for shrinking sigma (a smaller z_g is easier to predict), trading
        away the exploration the term is meant to keep; as in InfoGAN (a fixed code prior) and
        MAVEN (a latent policy trained on returns), the term trains the readers of the latent,
        not its distribution, which Eq. 9 and the KL set. Hence a second decoder pass on z_g
        detached from phi. In a sequential step the partners' actions are ``current``, their values
        at this z_g (``own_policy``; computed here when not given), and only agent ``agent``'s
        decoder runs with autograd."""
        if agent is None:
            a = self.actor.decoder(obs, z_g)
        else:
            if current is None:
                with torch.no_grad():
                    current = self.actor.decoder(obs, z_g)
            own = self.actor.decoder.agent_forward(agent, obs[:, agent], z_g[:, agent])
            a = current + self.eye[agent].view(1, -1, 1) * (own.unsqueeze(1) - current)
        b = obs.shape[0]
        target = z_g[:, 0] if self.shared_latent else z_g.reshape(b, -1)
        # team_mean: agent-specific readings of z_g that cancel in the team's mean action do not count,
        # so the term rewards the decoders for a common reading (docs/exploration.md, "Why the shared
        # push fades": the decoders otherwise learn to undo the shared push)
        read = a.mean(1) if self.cfg.mi_reads == "team_mean" else a.reshape(b, -1)
        return latent_usage_loss(self.latent_regressor(obs.reshape(b, -1), read), target, self.cfg.mi_coef)


class PSFLE(FLE):
    """FLE on PS-DDPG's learner (our extension, not the paper's): one decoder for the team, its input
    the agent's observation, one-hot index and z_g, trained by one local critic Q(o_i, a_i) shared
    by all agents, the commander and z_g as in FLE (Eq. 4-6, 9 through that critic). At N = 10 on
    Waterworld PS-DDPG's one learning signal kept the team on the food where N critics did not
    (results/coordinated/README.md, the shared-actor and shared-decoder tests)."""

    share_actor = True
    local_critic = True


class FLEIndependent(FLE):
    """FLE without a shared latent (Sec. 4.4): every agent draws its own eps."""

    shared_latent = False
