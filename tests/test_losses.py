"""The paper's losses against hand-computed values on tiny batches."""

import math

import numpy as np
import pytest

import torch

from fle.losses import (actor_loss, commander_loss, critic_loss, kl_to_standard_normal, scale_grad,
                        td_target)


def test_td_target_bootstraps_unless_terminated():
    reward = torch.tensor([[1.0, 2.0], [0.5, -1.0]])
    q_next = torch.tensor([[10.0, 20.0], [4.0, 8.0]])
    done = torch.tensor([0.0, 1.0])  # row 1 terminated; a truncation is done = 0 (bootstraps)
    y = td_target(reward, q_next, done, gamma=0.9)
    assert torch.allclose(y, torch.tensor([[1.0 + 9.0, 2.0 + 18.0], [0.5, -1.0]]))


def test_critic_loss_is_per_agent_mse_summed():
    q = torch.tensor([[1.0, 0.0], [3.0, 1.0]])
    q_next = torch.zeros(2, 2)
    reward = torch.tensor([[0.0, 1.0], [1.0, 1.0]])
    out = critic_loss(q, q_next, reward, torch.zeros(2), gamma=0.95)
    # agent 0: ((1-0)^2 + (3-1)^2)/2 = 2.5; agent 1: ((0-1)^2 + 0)/2 = 0.5
    assert math.isclose(out.loss.item(), 3.0)
    assert not out.q_target.requires_grad


def test_critic_loss_treats_the_target_as_a_constant():
    # Eq. 7 regresses Q on y: even when q_next carries a graph, no gradient may flow into it.
    q = torch.tensor([[1.0, 0.0], [3.0, 1.0]], requires_grad=True)
    q_next = torch.tensor([[0.5, 2.0], [1.0, -1.0]], requires_grad=True)
    out = critic_loss(q, q_next, torch.zeros(2, 2), torch.zeros(2), gamma=0.9)
    out.loss.backward()
    assert q_next.grad is None and q.grad.abs().sum() > 0


def test_kl_matches_closed_form():
    mu = torch.tensor([[0.0, 1.0], [2.0, -1.0]])
    log_var = torch.tensor([[0.0, math.log(4.0)], [math.log(0.25), 0.0]])
    expected = [0.5 * (0 + 1 - 1 - 0 + 1 + 4 - 1 - math.log(4.0)),
                0.5 * (4 + 0.25 - 1 - math.log(0.25) + 1 + 1 - 1 - 0)]
    assert torch.allclose(kl_to_standard_normal(mu, log_var), torch.tensor(expected))
    assert kl_to_standard_normal(torch.zeros(1, 3), torch.zeros(1, 3)).item() == 0.0


def test_actor_and_commander_losses():
    q_pi = torch.tensor([[1.0, 3.0], [2.0, 6.0]])
    assert actor_loss(q_pi).loss.item() == -(1.5 + 4.5)
    mu, log_var = torch.zeros(2, 1), torch.zeros(2, 1)
    out = commander_loss(q_pi, mu, log_var, beta=0.5)
    assert out.loss.item() == -3.0 and out.kl.item() == 0.0


def test_scale_grad_scales_only_the_gradient():
    x = torch.tensor([2.0], requires_grad=True)
    y = scale_grad(x, 0.25) * 3.0
    y.backward()
    assert y.item() == 6.0 and x.grad.item() == 0.75


def test_running_std_equals_the_std_of_everything_seen():
    from fle.algos.maddpg import RunningStd

    rng = np.random.default_rng(0)
    chunks = [rng.normal(3.0, s, size=(n, 2)) for s, n in ((1.0, 5), (10.0, 40), (0.1, 1), (4.0, 300))]
    chunks += [rng.normal(-20.0, 1.0, size=(1, 1)), np.zeros((0, 2))]  # one env copy of one agent; none
    rs = RunningStd()
    assert rs.std == 1.0  # nothing seen yet: rewards pass unscaled
    for c in chunks:
        rs.update(c)
    everything = np.concatenate([c.ravel() for c in chunks])
    assert rs.std == pytest.approx(everything.std(), rel=1e-9)
    other = RunningStd()
    other.load_state_dict(rs.state_dict())
    assert other.std == rs.std
