"""Networks evaluated for all agents in one batched pass.

A :class:`GroupedMLP` holds ``n_groups`` independent MLPs as stacked weights
``[n_groups, in, out]`` and applies them with one ``baddbmm`` per layer: N per-agent actors (or
critics) cost one kernel per layer instead of N. With ``n_groups == 1`` the single set of weights
is shared by every agent (parameter sharing, PS-DDPG) and the agents are folded into the batch.
Inputs and outputs use the project's convention ``[batch, n_agents, dim]``.

All of a network's weights and biases live in one flat parameter, so an optimiser step and a
target update (Eq. 10) are one call per network; the layers are views of it, and autograd does
the rest. Checked against separate ``nn.Linear`` stacks in tests/test_algos.py; why batched:
docs/performance.md.
"""

from __future__ import annotations

import math

import torch
from torch import nn

_ACT = {"relu": torch.relu_, "tanh": torch.tanh_}  # in place on a matmul's output, which nothing else reads


def mlp_numel(n_groups: int, in_dim: int, hidden, out_dim: int) -> int:
    """Parameters of a :class:`GroupedMLP` of these sizes, without building it."""
    sizes = [in_dim, *hidden, out_dim]
    return n_groups * sum((i + 1) * o for i, o in zip(sizes[:-1], sizes[1:]))


class GroupedMLP(nn.Module):
    def __init__(self, n_groups: int, in_dim: int, hidden: tuple[int, ...], out_dim: int,
                 out_act: str | None = None, init: str = "normal", init_gain: float = 1.0,
                 activation: str = "relu", out_init: float | None = None):
        super().__init__()
        self.n_groups, self.out_act, self.activation = n_groups, out_act, activation
        self.act = _ACT[activation]
        sizes = [in_dim, *hidden, out_dim]
        # weight [G, in, out] then bias [G, 1, out], layer after layer
        self.shapes = [s for i, o in zip(sizes[:-1], sizes[1:]) for s in ((n_groups, i, o), (n_groups, 1, o))]
        self.numels = [math.prod(s) for s in self.shapes]
        self.flat = nn.Parameter(torch.zeros(sum(self.numels)))
        with torch.no_grad():
            for (w, b), (fan_in, _) in zip(zip(*self.split(self.flat)), zip(sizes[:-1], sizes[1:])):
                if init == "normal":
                    # The paper initialises "by random normal" (Sec. 4.2) without a scale; a std of
                    # gain/sqrt(fan_in) keeps activations O(1) through the [1024, 512, 256] critic.
                    nn.init.normal_(w, 0.0, init_gain / math.sqrt(fan_in))
                else:  # PyTorch's nn.Linear default, for comparison
                    bound = 1.0 / math.sqrt(fan_in)
                    nn.init.uniform_(w, -bound, bound)
                    nn.init.uniform_(b, -bound, bound)
            if out_init is not None and out_act == "tanh":
                # the authors' code starts the tanh layer's weights (not its bias) small, away
                # from saturation
                nn.init.uniform_(self.weights[-1], -out_init, out_init)

    def split(self, flat: torch.Tensor) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """Views of ``flat`` (the parameter or its gradient): weights ``[G, in, out]`` and
        biases ``[G, 1, out]`` of every layer."""
        parts = flat.split(self.numels)
        views = [p.view(s) for p, s in zip(parts, self.shapes)]
        return views[0::2], views[1::2]

    @property
    def weights(self) -> list[torch.Tensor]:
        return self.split(self.flat)[0]

    @property
    def biases(self) -> list[torch.Tensor]:
        return self.split(self.flat)[1]

    def forward(self, x: torch.Tensor, preact: bool = False):
        """``x``: ``[batch, n_agents, in]`` -> ``[batch, n_agents, out]``; with ``preact`` also the
        output before its tanh (same shape), for a penalty on it.

        ``n_agents`` must equal ``n_groups``, or ``n_groups`` is 1 (shared weights)."""
        batch, n_agents, _ = x.shape
        skip = preact and self.out_act == "tanh"  # the tanh then comes after, through autograd
        if self.n_groups == 1:  # agents join the batch
            h = self.forward_groups(x.reshape(1, batch * n_agents, -1), skip_out_act=skip)
            h = h.reshape(batch, n_agents, -1)
        else:  # [n_agents, batch, in]: one matmul per layer for all agents
            h = self.forward_groups(x.transpose(0, 1), skip_out_act=skip).transpose(0, 1)
        if not preact:
            return h
        return (torch.tanh(h) if skip else h), h

    def forward_groups(self, h: torch.Tensor, own_delta: torch.Tensor | None = None,
                       skip_out_act: bool = False) -> torch.Tensor:
        """Group-major ``[n_groups, batch, in]`` (may be an expanded view) -> ``[n_groups, batch,
        out]``; ``own_delta``: see :class:`JointInputMLP`."""
        weights, biases = self.split(self.flat)
        last = len(weights) - 1
        for k, (w, b) in enumerate(zip(weights, biases)):
            if k == last and w.shape[2] == 1:
                # a one-unit layer (the critics' Q head) as a product and a sum: its backward is
                # then an outer product, which BLAS runs several times faster than a matmul with
                # an inner dimension of 1
                h = (h * w.transpose(1, 2)).sum(-1, keepdim=True) + b
            else:
                h = torch.baddbmm(b, h, w)
            if k == 0 and own_delta is not None:
                h = h + torch.bmm(own_delta, self.own_rows(w))
            if k < last:
                h = self.act(h)
        return torch.tanh_(h) if self.out_act == "tanh" and not skip_out_act else h

    def group_forward(self, g: int, x: torch.Tensor, preact: bool = False):
        """Group ``g`` alone on ``x`` ``[batch, in]`` -> ``[batch, out]`` (and the output before its
        tanh with ``preact``), through plain autograd ops: one agent's critic or actor in a
        sequential actor update (``fle.algos.sequential``) without the other N - 1. A shared
        network (one group) serves every ``g``."""
        g = g if self.n_groups > 1 else 0
        weights, biases = self.weights, self.biases
        act = torch.relu if self.activation == "relu" else torch.tanh
        for k, (w, b) in enumerate(zip(weights, biases)):
            x = torch.addmm(b[g], x, w[g])
            if k < len(weights) - 1:
                x = act(x)
        out = torch.tanh(x) if self.out_act == "tanh" else x
        return (out, x) if preact else out


class JointInputMLP(GroupedMLP):
    """``n_groups`` MLPs that all read one joint input (MADDPG's centralised critics, each on
    ``(s, a_1..a_N)``), with per-group weights.

    The joint input is passed once, as a stride-0 view ``[G, B, in]``: no copies of it. For the
    actor update (Eq. 3, 8), where critic i sees agent i's *recomputed* action and the others'
    stored ones, ``own_delta`` ``[B, G, act]`` (recomputed minus stored action of each group's
    own agent) adds ``own_delta_i @ W1_i[rows of a_i]`` to group i's first layer: exactly the
    substituted input, without building N modified copies of it. Group i's own action occupies
    input columns ``own_offset + i * act_dim ...``.
    """

    def __init__(self, n_groups: int, in_dim: int, hidden: tuple[int, ...], out_dim: int, own_offset: int,
                 act_dim: int, init: str = "normal", init_gain: float = 1.0, activation: str = "relu"):
        super().__init__(n_groups, in_dim, hidden, out_dim, init=init, init_gain=init_gain, activation=activation)
        self.own_offset, self.act_dim = own_offset, act_dim

    def own_rows(self, w1: torch.Tensor) -> torch.Tensor:
        """``[G, act, H]``: block i of critic i's first-layer rows, the weights of agent i's own
        action (a strided view of ``w1`` ``[G, in, H]``, or of its gradient)."""
        g, a = self.n_groups, self.act_dim
        rows = w1[:, self.own_offset:self.own_offset + g * a].view(g, g, a, -1)
        return torch.diagonal(rows, dim1=0, dim2=1).permute(2, 0, 1)

    def forward(self, x: torch.Tensor, own_delta: torch.Tensor | None = None) -> torch.Tensor:
        """``x`` ``[B, in]`` -> ``[B, n_groups, out]``."""
        delta = own_delta.transpose(0, 1) if own_delta is not None else None
        return self.forward_groups(x.expand(self.n_groups, *x.shape), delta).transpose(0, 1)


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Eq. (10): theta' <- tau * theta + (1 - tau) * theta', for every parameter at once."""
    with torch.no_grad():
        t = list(target.parameters())
        s = list(source.parameters())
        torch._foreach_lerp_(t, s, tau)


def clip_grad_norm_per_group(nets: list[GroupedMLP], max_norm: float) -> None:
    """Scale the gradient of each group (agent) to a norm of at most ``max_norm``, group ``g`` of
    every net in ``nets`` counted together (one agent's actor may be several networks), with
    ``torch.nn.utils.clip_grad_norm_``'s rule; the nets must have the same number of groups."""
    views = [v for net in nets if net.flat.grad is not None for part in net.split(net.flat.grad) for v in part]
    if not views:
        return
    sq = sum(v.pow(2).sum(tuple(range(1, v.dim()))) for v in views)  # [G]
    scale = (max_norm / (sq.sqrt() + 1e-6)).clamp_(max=1.0)
    for v in views:
        v.mul_(scale.view(-1, *([1] * (v.dim() - 1))))
