"""The paper's losses as pure functions (Eq. 7, 8, 9), returning what is worth logging.

Shapes: ``q``, ``q_next``, ``q_pi``, ``reward`` are ``[batch, n_agents]``; ``done`` is
``[batch]`` (or ``[batch, n_agents]`` when each agent's critic read its own batch); ``mu``,
``log_var`` are ``[batch, latent_dim]``; ``preact`` is ``[batch, n_agents, act_dim]``.

Beyond the paper's equations: :func:`preactivation_penalty` (the first author's MADDPG code) and
:func:`latent_usage_loss` (our latent-usage term, docs/design.md).
"""

from __future__ import annotations

from typing import NamedTuple

import torch


class CriticLoss(NamedTuple):
    loss: torch.Tensor
    q: torch.Tensor         # Q_i(s, a_1..a_N), predicted
    q_target: torch.Tensor  # y, the TD target


class ActorLoss(NamedTuple):
    loss: torch.Tensor
    q_pi: torch.Tensor      # Q_i at agent i's recomputed action


class LatentUsageLoss(NamedTuple):
    loss: torch.Tensor
    mse: torch.Tensor       # mean squared error of q_psi's prediction of z_g


class CommanderLoss(NamedTuple):
    loss: torch.Tensor      # Eq. 9's value, logged; its gradient is never taken
    kl: torch.Tensor        # mean KL(q_phi(z|s) || N(0, I)) over the batch
    kl_term: torch.Tensor   # beta * kl: the part of Eq. 9 backpropagated from here


def td_target(reward, q_next, done, gamma: float) -> torch.Tensor:
    """y = r_i + gamma * Q'_i(s', a'), no bootstrap after a termination (Eq. 7).

    A truncation (time limit) is not a termination: ``done`` is 0 there and the target
    bootstraps from the final observation."""
    not_done = 1.0 - (done if done.dim() == reward.dim() else done.unsqueeze(-1))
    return reward + gamma * not_done * q_next


def critic_loss(q, q_next, reward, done, gamma: float) -> CriticLoss:
    """Eq. 7: E[(Q_i(s, a) - y)^2]; summed over agents so each critic gets its own mean."""
    y = td_target(reward, q_next, done, gamma).detach()  # the target is a constant
    return CriticLoss(((q - y) ** 2).mean(0).sum(), q, y)


def actor_loss(q_pi) -> ActorLoss:
    """Eq. 8 (and Eq. 3): maximise Q_i at a_i = pi_i(o_i); each actor sees only its own term."""
    return ActorLoss(-q_pi.mean(0).sum(), q_pi)


def kl_to_standard_normal(mu, log_var) -> torch.Tensor:
    """KL(N(mu, diag(exp(log_var))) || N(0, I)) in closed form, one value per row."""
    return 0.5 * (mu.pow(2) + log_var.exp() - 1.0 - log_var).sum(-1)


def commander_loss(q_pi, mu, log_var, beta: float) -> CommanderLoss:
    """Eq. 9: -(1/N) sum_i E[Q_i] + beta * KL(q_phi(z|s) || p(z)), the path derivative reaching
    phi through every a_i and z_g.

    Eq. 9 is backpropagated in two parts, in the actor update's one backward pass:

    - the KL term, ``kl_term`` (beta * KL), from here;
    - the path term, -(1/N) sum_i dE[Q_i]/dphi, from the actor loss (Eq. 8, -sum_i E[Q_i]):
      z_g enters the decoders through :func:`commander_path_term`, which scales z_g's gradient
      by 1/N on its way to phi (``FLE.policy``; a sequential update averages its N agent steps
      instead), so phi receives exactly Eq. 9's average while each actor keeps its own Eq. 8.

    ``loss`` is Eq. 9's value, for the logs only: backpropagating it too would give phi its path
    term twice and the actors a second, 1/N-weighted one. tests/test_algos.py compares the
    one-pass gradient with Eq. 9's, differentiated on its own."""
    kl = kl_to_standard_normal(mu, log_var).mean()
    return CommanderLoss(-q_pi.mean(1).mean() + beta * kl, kl, beta * kl)


def commander_path_term(z_g: torch.Tensor, scale: float) -> torch.Tensor:
    """z_g as the decoders read it in the actor update: the same values, and on the way back the
    actors' gradient with respect to z_g (from Eq. 8's -sum_i E[Q_i]) times ``scale`` (1/N in a
    joint update): what reaches phi from here is Eq. 9's path term (see :func:`commander_loss`)."""
    return scale_grad(z_g, scale)


def preactivation_penalty(preact, coef: float) -> torch.Tensor:
    """coef * E[u^2] of each actor's pre-tanh output u, summed over agents so that every actor
    gets its own term (the authors' code adds 1e-3 * mean(u^2) to each actor's loss): it keeps
    the outputs off tanh's flat ends, where the policy gradient vanishes."""
    return coef * preact.pow(2).mean((0, 2)).sum()


def latent_usage_loss(z_pred, z_g, coef: float) -> LatentUsageLoss:
    """coef * E[(q_psi(s, a_1..a_N) - z_g)^2], the regressor's error at recovering z_g from the joint
    action. For a unit-variance Gaussian q_psi, -E[log q_psi(z_g | s, a)] is this error up to
    constants, so minimising it maximises the variational lower bound I(z_g; a | s) >= H(z_g | s)
    + E[log q_psi(z_g | s, a)] (Barber and Agakov 2003; InfoGAN's continuous-code term, Chen et al.
    2016; MAVEN, Mahajan et al. 2019). ``z_pred``, ``z_g``: ``[batch, latent]``; ``z_g`` is the
    target and must come detached."""
    mse = (z_pred - z_g).pow(2).mean()
    return LatentUsageLoss(coef * mse, mse)


class _ScaleGrad(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, scale):
        ctx.scale = scale
        return x.view_as(x)

    @staticmethod
    def backward(ctx, grad):
        return grad * ctx.scale, None


def scale_grad(x: torch.Tensor, scale: float) -> torch.Tensor:
    """Identity forward; multiplies the gradient by ``scale`` on the way back."""
    return _ScaleGrad.apply(x, scale)
