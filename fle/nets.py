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
            h = self.forward_groups(x.reshape(1, batch * n_agents, -1))  # agents join the batch
            return h.reshape(batch, n_agents, -1)
        # [n_agents, batch, in]: one matmul per layer for all agents
        return self.forward_groups(x.transpose(0, 1)).transpose(0, 1)

    def forward_groups(self, h: torch.Tensor) -> torch.Tensor:
        """Group-major ``[n_groups, batch, in]`` -> ``[n_groups, batch, out]``."""
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            if k < last:
                h = self.act(h)
        if self.out_act == "tanh":
            h = torch.tanh(h)
        return h


class JointInputMLP(nn.Module):
    """``n_groups`` MLPs that all read one joint input (MADDPG's centralised critics, each on
    ``(s, a_1..a_N)``), with per-group weights.

    The first layer of every group is one matmul ``[B, in] @ [in, G * H]`` on the shared input
    instead of G matmuls on G copies of it. For the actor update (Eq. 3, 8), where critic i sees
    agent i's *recomputed* action and the others' stored ones, ``own_delta`` ``[B, G, act]``
    (recomputed minus stored action of each group's own agent) adds
    ``own_delta_i @ W1_i[rows of a_i]`` to group i's first layer: exactly the substituted input,
    without building N modified copies of it. Group i's own action occupies input columns
    ``own_offset + i * act_dim ...``.
    """

    def __init__(self, n_groups: int, in_dim: int, hidden: tuple[int, ...], out_dim: int, own_offset: int,
                 act_dim: int, init: str = "normal", init_gain: float = 1.0, activation: str = "relu"):
        super().__init__()
        first = hidden[0] if hidden else out_dim
        w = torch.empty(in_dim, n_groups, first)
        b = torch.zeros(n_groups, 1, first)
        if init == "normal":
            nn.init.normal_(w, 0.0, init_gain / math.sqrt(in_dim))
        else:
            bound = 1.0 / math.sqrt(in_dim)
            nn.init.uniform_(w, -bound, bound)
            nn.init.uniform_(b, -bound, bound)
        self.w1, self.b1 = nn.Parameter(w), nn.Parameter(b)
        self.n_groups, self.own_offset, self.act_dim = n_groups, own_offset, act_dim
        self.act = {"relu": torch.relu_, "tanh": torch.tanh_}[activation]
        self.rest = GroupedMLP(n_groups, first, tuple(hidden[1:]), out_dim, init=init, init_gain=init_gain,
                               activation=activation) if hidden else None

    def forward(self, x: torch.Tensor, own_delta: torch.Tensor | None = None) -> torch.Tensor:
        """``x`` ``[B, in]`` -> ``[B, n_groups, out]``."""
        batch = x.shape[0]
        g, width = self.n_groups, self.w1.shape[2]
        h = (x @ self.w1.reshape(x.shape[1], g * width)).view(batch, g, width).transpose(0, 1) + self.b1
        if own_delta is not None:
            rows = self.w1[self.own_offset:self.own_offset + g * self.act_dim]  # [G * A, G, H]
            # block i of rows, column group i: agent i's own-action weights in critic i
            w_own = torch.diagonal(rows.view(g, self.act_dim, g, width), dim1=0, dim2=2).permute(2, 0, 1)
            h = torch.baddbmm(h, own_delta.transpose(0, 1), w_own)
        if self.rest is None:
            return h.transpose(0, 1)
        return self.rest.forward_groups(self.act(h)).transpose(0, 1)


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Eq. (10): theta' <- tau * theta + (1 - tau) * theta', for every parameter at once."""
    with torch.no_grad():
        t = list(target.parameters())
        s = list(source.parameters())
        torch._foreach_lerp_(t, s, tau)
