"""Networks evaluated for all agents in one batched pass.

A :class:`GroupedMLP` holds ``n_groups`` independent MLPs as stacked weights
``[n_groups, in, out]`` and applies them with one ``baddbmm`` per layer: N per-agent actors (or
critics) cost one kernel per layer instead of N. With ``n_groups == 1`` the single set of weights
is shared by every agent (parameter sharing, PS-DDPG) and the agents are folded into the batch.
Inputs and outputs use the project's convention ``[batch, n_agents, dim]``.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class GroupedMLP(nn.Module):
    def __init__(self, n_groups: int, in_dim: int, hidden: tuple[int, ...], out_dim: int,
                 out_act: str | None = None, init: str = "normal", init_gain: float = 1.0,
                 activation: str = "relu"):
        super().__init__()
        self.n_groups = n_groups
        sizes = [in_dim, *hidden, out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
            w = torch.empty(n_groups, fan_in, fan_out)
            b = torch.zeros(n_groups, 1, fan_out)
            if init == "normal":
                # The paper initialises "by random normal" (Sec. 4.2) without a scale; a std of
                # gain/sqrt(fan_in) keeps activations O(1) through the [1024, 512, 256] critic.
                nn.init.normal_(w, 0.0, init_gain / math.sqrt(fan_in))
            else:  # PyTorch's nn.Linear default, for comparison
                bound = 1.0 / math.sqrt(fan_in)
                nn.init.uniform_(w, -bound, bound)
                nn.init.uniform_(b, -bound, bound)
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(b))
        self.out_act = out_act
        # In place: baddbmm's backward needs its inputs, not its output, so the activation can
        # overwrite it and save one allocation and one pass over memory per layer.
        self.act = {"relu": torch.relu_, "tanh": torch.tanh_}[activation]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x``: ``[batch, n_agents, in]`` -> ``[batch, n_agents, out]``.

        ``n_agents`` must equal ``n_groups``, or ``n_groups`` is 1 (shared weights)."""
        batch, n_agents, _ = x.shape
        if self.n_groups == 1:
            h = x.reshape(1, batch * n_agents, -1)  # shared weights: agents join the batch
        else:
            h = x.transpose(0, 1)  # [n_agents, batch, in]: one matmul per layer for all agents
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            if k < last:
                h = self.act(h)
        if self.out_act == "tanh":
            h = torch.tanh(h)
        if self.n_groups == 1:
            return h.reshape(batch, n_agents, -1)
        return h.transpose(0, 1)


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Eq. (10): theta' <- tau * theta + (1 - tau) * theta', for every parameter at once."""
    with torch.no_grad():
        t = list(target.parameters())
        s = list(source.parameters())
        torch._foreach_lerp_(t, s, tau)
