"""How fast can one MADDPG update at the ``cpu`` sizes be with eager PyTorch on this machine?

A measurement for item 1 of ``fle bench train`` (docs/performance.md), not part of the trainer:
the same update as the learner's (target actors and critics, critic TD step with Adam, actor
step through critic i with agent i's action recomputed, Adam, soft updates), written as direct
kernel calls on flat buffers with no autograd, no optimiser objects and no logging, the least
framework work an eager update can do. It is timed in turn with the plain per-agent loop of
``fle.bench.plain_loop`` (interleaved slices), and the ratio is what batching agents could give at
most without a compiler.

    python scripts/update_floor.py [--agents 2 5] [--seconds 6]
"""

from __future__ import annotations

import argparse

import torch

from fle.bench.plain_loop import PlainMaddpg
from fle.bench.train_bench import ACT_DIM, CPU_SIZES, OBS_DIM, interleaved_rates, slice_ratio
from fle.nets import GroupedMLP
from fle.system import tune_allocator

relu_backward = torch.ops.aten.threshold_backward.grad_input


class FlatNet:
    """G stacked MLPs in one flat buffer (the layout and initialisation of the trainer's
    :class:`~fle.nets.GroupedMLP`), with its gradient, Adam moments and target copy."""

    def __init__(self, groups: int, sizes: list[int]):
        layout = GroupedMLP(groups, sizes[0], tuple(sizes[1:-1]), sizes[-1])
        self.flat = layout.flat.detach()
        self.grad, self.m, self.v = (torch.zeros_like(self.flat) for _ in range(3))
        self.step, self.target = torch.zeros(()), self.flat.clone()
        self.w, self.b = layout.split(self.flat)
        self.gw, self.gb = layout.split(self.grad)
        self.tw, self.tb = layout.split(self.target)

    def adam(self):
        torch._fused_adam_([self.flat], [self.grad], [self.m], [self.v], [], [self.step], lr=1e-3, beta1=0.9,
                           beta2=0.999, weight_decay=0.0, eps=1e-8, amsgrad=False, maximize=False)


def forward(x, ws, bs, saved=None, tanh=False):
    h = x
    for k, (w, b) in enumerate(zip(ws, bs)):
        if saved is not None:
            saved.append(h)
        h = torch.baddbmm(b, h, w)
        if k < len(ws) - 1:
            h.relu_()
    return h.tanh_() if tanh else h


def backward(g, saved, net, input_grad=False):
    for k in range(len(net.w) - 1, -1, -1):
        torch.bmm(saved[k].transpose(1, 2), g, out=net.gw[k])
        torch.sum(g, 1, keepdim=True, out=net.gb[k])
        if k > 0 or input_grad:
            g = torch.bmm(g, net.w[k].transpose(1, 2))
            if k > 0:
                relu_backward(g, saved[k], 0.0, grad_input=g)
    return g


class FloorUpdate:
    def __init__(self, n: int, batch: int):
        self.n, self.batch = n, batch
        self.actor = FlatNet(n, [OBS_DIM, *CPU_SIZES["actor_hidden"], ACT_DIM])
        self.critic = FlatNet(n, [n * (OBS_DIM + ACT_DIM), *CPU_SIZES["critic_hidden"], 1])
        g = torch.Generator().manual_seed(0)
        self.obs, self.next_obs = torch.randn(batch, n, OBS_DIM, generator=g), torch.randn(batch, n, OBS_DIM, generator=g)
        self.act = torch.rand(batch, n, ACT_DIM, generator=g) * 2 - 1
        self.rew, self.done = torch.randn(batch, n, generator=g), torch.zeros(batch)

    @torch.no_grad()
    def __call__(self):
        a, c, n, b = self.actor, self.critic, self.n, self.batch
        next_act = forward(self.next_obs.transpose(0, 1), a.tw, a.tb, tanh=True)
        x_next = torch.cat([self.next_obs.reshape(b, -1), next_act.transpose(0, 1).reshape(b, -1)], 1)
        q_next = forward(x_next.expand(n, b, -1), c.tw, c.tb)
        y = self.rew.t().unsqueeze(-1) + 0.95 * (1 - self.done).view(1, b, 1) * q_next
        x = torch.cat([self.obs.reshape(b, -1), self.act.reshape(b, -1)], 1).expand(n, b, -1)
        saved = []
        q = forward(x, c.w, c.b, saved)
        backward((q - y).mul_(2.0 / b), saved, c)
        c.adam()
        saved_actor = []
        new_act = forward(self.obs.transpose(0, 1), a.w, a.b, saved_actor, tanh=True)
        rows = c.w[0][:, n * OBS_DIM:].view(n, n, ACT_DIM, -1)
        w_own = torch.diagonal(rows, dim1=0, dim2=1).permute(2, 0, 1)
        h = torch.baddbmm(c.b[0], x, c.w[0]).baddbmm_(new_act - self.act.transpose(0, 1), w_own).relu_()
        hidden = [h]
        for k in range(1, len(c.w)):
            h = torch.baddbmm(c.b[k], h, c.w[k])
            if k < len(c.w) - 1:
                hidden.append(h.relu_())
        g = torch.full((n, b, 1), -1.0 / b)
        for k in range(len(c.w) - 1, 0, -1):  # through critic i to agent i's action only
            w_t = c.w[k].transpose(1, 2)
            g = g * w_t if w_t.shape[1] == 1 else torch.bmm(g, w_t)
            relu_backward(g, hidden[k - 1], 0.0, grad_input=g)
        g = torch.bmm(g, w_own.transpose(1, 2)).mul_(1 - new_act * new_act)
        backward(g, saved_actor, a)
        a.adam()
        c.target.lerp_(c.flat, 0.01)
        a.target.lerp_(a.flat, 0.01)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--agents", type=int, nargs="+", default=[2, 5])
    p.add_argument("--seconds", type=float, default=6.0)
    args = p.parse_args()
    torch.set_num_threads(1)
    tune_allocator()
    batch = CPU_SIZES["batch_size"]
    for n in args.agents:
        floor = FloorUpdate(n, batch)
        plain = PlainMaddpg(n, OBS_DIM, ACT_DIM, tuple(CPU_SIZES["actor_hidden"]), tuple(CPU_SIZES["critic_hidden"]), batch)
        rates = interleaved_rates({"floor": (floor, 1), "plain": (plain.update_round, 1)}, args.seconds)
        r = slice_ratio(rates, "floor", "plain")
        print(f"{n} agents, cpu sizes: no-autograd update {1000 / rates['floor']['best']:.2f} ms, plain loop round "
              f"{1000 / rates['plain']['best']:.2f} ms: {r['ratio']:.2f}x (slice median {r['ratio_median']:.2f}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
