"""The authors' agent-by-agent update (Algorithm 1's "for agent i to N"; ``agent_updates:
sequential``), over a narrow interface of the learner.

Agent i's actor step sees the actors 1..i-1 already stepped in this round. Each critic learns
from its own batch alone against targets that do not move within the round, so the N critic
steps are one batched step. Networks shared by the agents (FLE's commander, a shared
pi_theta1, the latent regressor) accumulate their gradient over the round and step once after
it (Algorithm 1: "Accumulate the gradient on z_g ... Update commander model with Eq. (9)").

What :func:`update_sequential` uses of the learner (:class:`SequentialLearner`): ``cfg``,
``n_agents``, ``critic``, ``critic_target``, ``actor_opt`` and the methods
``normalised_reward``, ``policy``, ``q``, ``q_per_batch``, ``q_one``, ``critic_step``,
``own_policy``, ``actor_objective``, ``per_agent_nets``, ``clip_actor_nets``, ``clip_shared`` and
``soft_updates``: the same pieces as the joint update in ``fle/algos/maddpg.py``, stepped in
another order.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch
from torch import nn

from fle.config import Config
from fle.losses import CriticLoss
from fle.nets import GroupedMLP


class SequentialLearner(Protocol):
    """The part of the learner (``fle.algos.maddpg.MADDPG``) that a sequential update calls."""

    cfg: Config
    n_agents: int
    critic: nn.Module
    critic_target: nn.Module
    actor_opt: torch.optim.Optimizer

    def normalised_reward(self, rew: torch.Tensor, moments=None) -> torch.Tensor: ...
    def policy(self, obs: torch.Tensor, target: bool = False, update: bool = False, latent: str = "sample"): ...
    def q(self, critic, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor: ...
    def q_per_batch(self, critic, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor: ...
    def q_one(self, agent: int, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor: ...
    def critic_step(self, q, q_next, reward, done) -> CriticLoss: ...
    def own_policy(self, obs: torch.Tensor, agent: int): ...  # (PolicyOut, the partners' actions or None)
    def actor_objective(self, out, q_pi, obs, agent, current) -> tuple[torch.Tensor, torch.Tensor, dict]: ...
    def per_agent_nets(self) -> list[GroupedMLP]: ...
    def clip_actor_nets(self, nets: list[GroupedMLP]) -> None: ...
    def clip_shared(self) -> None: ...
    def soft_updates(self) -> None: ...


def update_sequential(learner: SequentialLearner, batch, reward_moments=None) -> dict[str, float]:
    """One round: the critics' batched step, then each agent's actor step in turn, then the
    shared networks' one step and the soft target updates (Eq. 10)."""
    cfg, n = learner.cfg, learner.n_agents
    own = cfg.agent_batch == "own"
    rows = batch.obs.shape[0] // n if own else batch.obs.shape[0]
    reward = learner.normalised_reward(batch.rew, reward_moments)
    # Critic, Eq. 7. The target is computed without gradient from the target networks.
    with torch.no_grad():
        next_act = learner.policy(batch.next_obs, target=cfg.target_action == "target").action
    if own:  # critic i on batch i: group-major inputs, one per critic
        with torch.no_grad():
            q_next = learner.q_per_batch(learner.critic_target, batch.next_obs, next_act)
        q = learner.q_per_batch(learner.critic, batch.obs, batch.act)  # [B, N]
        reward = torch.diagonal(reward.view(n, rows, n), dim1=0, dim2=2)  # agent i's reward in batch i
        done = batch.done.view(n, rows).T
    else:
        with torch.no_grad():
            q_next = learner.q(learner.critic_target, batch.next_obs, next_act)
        q = learner.q(learner.critic, batch.obs, batch.act)
        done = batch.done
    c = learner.critic_step(q, q_next, reward, done)

    # Actors, Eq. 8, one agent at a time; the critic is frozen (no critic weight gradients).
    learner.critic.requires_grad_(False)
    opt = learner.actor_opt
    per_agent = learner.per_agent_nets()
    mine = {id(net.flat) for net in per_agent}
    shared = [p for g in opt.param_groups for p in g["params"] if id(p) not in mine]
    shared_grad = [torch.zeros_like(p) for p in shared]
    eye = torch.eye(n, device=batch.obs.device).view(n, 1, n, 1)
    actor_losses, logs = [], {}
    for i in range(n):
        part = slice(i * rows, (i + 1) * rows) if own else slice(None)
        obs = batch.obs[part]
        out, current = learner.own_policy(obs, i)
        partners = batch.act[part] if cfg.others_actions == "batch" else current
        joint_act = partners + eye[i] * (out.action.unsqueeze(1) - partners)  # a_i from actor i, with its gradient
        q_pi = learner.q_one(i, obs, joint_act)  # [B, 1]: Q_i only
        loss, actor_value, extra_logs = learner.actor_objective(out, q_pi, obs, i, current)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        for p, acc in zip(shared, shared_grad):
            if p.grad is not None:
                acc += p.grad
                p.grad = None  # stepped after the round
        learner.clip_actor_nets(per_agent)
        step_one_group(opt, per_agent, i)
        actor_losses.append(actor_value.item())
        for k, v in extra_logs.items():
            logs.setdefault(k, []).append(float(v))
    for net in per_agent:  # each agent's own Adam step count: one per round
        if "step" in opt.state[net.flat]:
            opt.state[net.flat]["step"] += 1
        net.flat.grad = None
    if shared:
        for p, acc in zip(shared, shared_grad):
            p.grad = acc / n  # Eq. 9's average over the agents' evaluations
        learner.clip_shared()
        opt.step()  # only the shared networks hold a gradient now
    learner.critic.requires_grad_(True)

    learner.soft_updates()
    return {"loss/critic": c.loss.item(), "loss/actor": float(np.sum(actor_losses)),
            "q/pred": c.q.mean().item(), "q/target": c.q_target.mean().item(),
            **{k: float(np.mean(v)) for k, v in logs.items()}}


def step_one_group(opt: torch.optim.Optimizer, nets: list[GroupedMLP], g: int) -> None:
    """``opt.step()`` that changes group ``g`` of ``nets`` only: the other groups keep their
    weights, their Adam moments and the step count, as if every agent had an optimiser of its
    own (the authors' code); the caller adds one to the step count after its round of N steps.

    Adam is elementwise, so group g's step is a :class:`torch.optim.Adam` of its own over group
    g's slices of each network's flat tensor (contiguous views: it writes into the network), its
    moments the slices of ``opt``'s and its step count ``opt``'s. Before ``opt``'s first step
    there are no moments to slice: :func:`first_step_one_group`."""
    if any("step" not in opt.state[net.flat] for net in nets):
        first_step_one_group(opt, nets, g)
        return
    for net in nets:
        if net.flat.grad is None:
            continue
        hp = next(group for group in opt.param_groups if any(p is net.flat for p in group["params"]))
        state = opt.state[net.flat]
        params = [v[g] for v in group_views(net, net.flat.detach())]  # leaves sharing the weights' storage
        own = torch.optim.Adam([{**hp, "params": params}])
        for p, grad, m, v in zip(params, *(group_views(net, t) for t in (net.flat.grad, state["exp_avg"],
                                                                          state["exp_avg_sq"]))):
            p.grad = grad[g]
            # every slice its own copy of the count: Adam adds one to each; opt's stays for the round
            own.state[p] = {"step": state["step"].clone(), "exp_avg": m[g], "exp_avg_sq": v[g]}
        own.step()


def first_step_one_group(opt: torch.optim.Optimizer, nets: list[GroupedMLP], g: int) -> None:
    """:func:`step_one_group` before ``opt`` has made its Adam state: step every group through
    ``opt.step()``, then put back all but group g (the others took a step at a zero gradient).
    Restored with them: the moments, which Adam starts at 0, and the step count, which starts
    at 0, so that every agent's step in the first round reads a count of one."""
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
            for src, dst in zip(group_views(net, now), group_views(net, before)):
                dst[g] = src[g]  # group g takes the step's result
            now.copy_(before)
        if "step" in state:
            state["step"].copy_(old.get("step", torch.zeros_like(state["step"])))


def group_views(net: GroupedMLP, t: torch.Tensor) -> list[torch.Tensor]:
    """The per-layer views ``[G, ...]`` of a tensor shaped as ``net.flat``."""
    return [v for part in net.split(t) for v in part]
