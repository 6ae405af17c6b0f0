"""``update()`` against Algorithm 1 written out independently: Eq. 7 for the critics, Eq. 8 for
the actors, Eq. 9 for the commander, Eq. 10 for every target network, with Adam, gradient
clipping, reward normalisation and the commander's own learning rate. Two updates on fixed
batches, because a target network equals its online network until the first soft update: a
TD target computed from the wrong one only shows in the second update."""

import copy

import numpy as np
import pytest
import torch

from fle.algos import ALGOS
from fle.buffer import Batch
from fle.config import build_config

N, OBS, ACT, B, LATENT = 3, 5, 2, 16, 3
GAMMA, TAU, BETA = 0.9, 0.2, 0.3
ALGO_NAMES = list(ALGOS)


def make(algo, **over):
    settings = {"recipe": "text", "env": "multiwalker", "agents": N, "algo": algo, "actor_hidden": [8],
                "critic_hidden": [8], "commander_hidden": [8], "local_latent_hidden": [4], "latent_dim": LATENT,
                "local_latent_dim": 3, "batch_size": B, "gamma": GAMMA, "tau": TAU, "beta": BETA,
                "actor_lr": 3e-3, "critic_lr": 5e-3, "commander_lr": 1e-2, "grad_clip": None,
                "reward_norm": False, **over}
    cfg = build_config(settings)
    torch.manual_seed(0)
    return ALGOS[algo].cls(cfg, N, OBS, ACT, torch.device("cpu"))


def make_batch(seed, terminated_rows=(2, 7)):
    g = torch.Generator().manual_seed(seed)
    done = torch.zeros(B)
    done[list(terminated_rows)] = 1.0
    return Batch(torch.randn(B, N, OBS, generator=g), torch.rand(B, N, ACT, generator=g) * 2 - 1,
                 torch.randn(B, N, generator=g) * 3, torch.randn(B, N, OBS, generator=g), done)


class Reference:
    """Algorithm 1 with its own optimisers, reading the learner's networks only as functions."""

    def __init__(self, learner, algo):
        self.cfg, self.algo = learner.cfg, algo
        self.fle = algo in ("fle", "fle_indep", "ps_fle")
        self.shared = algo in ("fle", "ps_fle")
        m = copy.deepcopy(learner)
        self.q = m.q  # the critic's forward (its own tests check it against a plain MLP)
        self.critic, self.critic_t = m.critic, m.critic_target
        # FLE's actor holds the commander and the decoders; the reference steps them apart
        self.actor, self.actor_t = (m.actor.decoder, m.actor_target.decoder) if self.fle else (m.actor, m.actor_target)
        self.commander = m.actor.commander if self.fle else None
        self.commander_t = m.actor_target.commander if self.fle else None
        cfg = self.cfg
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr, foreach=False)
        groups = [{"params": list(self.actor.parameters()), "lr": cfg.actor_lr}]
        if self.fle:
            lr = cfg.commander_lr if cfg.commander_lr is not None else cfg.actor_lr  # null: actor_lr
            groups.append({"params": list(self.commander.parameters()), "lr": lr})
        self.actor_opt = torch.optim.Adam(groups, foreach=False)
        self.eye = torch.eye(N)

    def act(self, obs, actor, commander, eps):
        """Actions of every agent; FLE with the given noise eps (Eq. 4-6)."""
        if not self.fle:
            x = obs
            if self.algo in ("ps_ddpg", "ps_maddpg"):  # a shared actor reads the agent's one-hot index
                x = torch.cat([obs, self.eye.expand(obs.shape[0], -1, -1)], -1)
            return actor(x), None
        mu, log_var = commander(obs.reshape(obs.shape[0], -1))
        z_g = mu.unsqueeze(1) + torch.exp(0.5 * log_var).unsqueeze(1) * eps  # Eq. 5
        return actor(obs, z_g.expand(-1, N, -1)), (mu, log_var)

    def draw_eps(self):
        # Eq. 5: one eps per sampled state, shared by all agents (FLE) or one per agent.
        return torch.randn(B, 1 if self.shared else N, LATENT)

    def q_own(self, critic, obs, batch_act, new_act):
        """Q_i(s, a_1, .., a_i = new, .., a_N): only agent i's action replaced, by hand."""
        cols = []
        for i in range(N):
            acts = batch_act.clone()
            acts[:, i] = new_act[:, i]
            cols.append(self.q(critic, obs, acts)[:, i])
        return torch.stack(cols, 1)

    def update(self, batch, reward_std):
        cfg = self.cfg
        eps_next = self.draw_eps() if self.fle else None
        eps = self.draw_eps() if self.fle else None
        rew = batch.rew / (reward_std + 1e-8) if cfg.reward_norm else batch.rew
        # Eq. 7: y = r + gamma * (1 - done) * Q'(s', pi'(o')), from the target networks only.
        with torch.no_grad():
            next_act, _ = self.act(batch.next_obs, self.actor_t, self.commander_t, eps_next)
            y = rew + cfg.gamma * (1 - batch.done).unsqueeze(1) * self.q(self.critic_t, batch.next_obs, next_act)
        q = self.q(self.critic, batch.obs, batch.act)
        critic_loss = sum(((q[:, i] - y[:, i]) ** 2).mean() for i in range(N))
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.clip(list(self.critic.parameters()))
        self.critic_opt.step()

        # Eq. 8 for each actor (only its own Q_i), Eq. 9 for the commander (mean over agents).
        new_act, latent = self.act(batch.obs, self.actor, self.commander, eps)
        q_pi = self.q_own(self.critic, batch.obs, batch.act, new_act)
        actor_params = list(self.actor.parameters())
        actor_loss = -sum(q_pi[:, i].mean() for i in range(N))
        grads = torch.autograd.grad(actor_loss, actor_params, retain_graph=self.fle, allow_unused=True)
        params = actor_params
        if self.fle:
            mu, log_var = latent
            kl = (0.5 * (mu ** 2 + log_var.exp() - 1 - log_var).sum(1)).mean()
            commander_loss = -sum(q_pi[:, i].mean() for i in range(N)) / N + cfg.beta * kl
            cmd_params = list(self.commander.parameters())
            grads = grads + torch.autograd.grad(commander_loss, cmd_params)
            params = actor_params + cmd_params
        for p, g in zip(params, grads):
            p.grad = torch.zeros_like(p) if g is None else g
        self.clip(params)
        self.actor_opt.step()

        # Eq. 10 for every target network.
        pairs = [(self.critic_t, self.critic), (self.actor_t, self.actor)]
        if self.fle:
            pairs.append((self.commander_t, self.commander))
        with torch.no_grad():
            for target, online in pairs:
                for t, o in zip(target.parameters(), online.parameters()):
                    t.mul_(1 - cfg.tau).add_(cfg.tau * o)

    def clip(self, params):
        if self.cfg.grad_clip is not None:
            torch.nn.utils.clip_grad_norm_(params, self.cfg.grad_clip)


def modules(learner, fle):
    names = {"critic": learner.critic, "critic_target": learner.critic_target}
    if not fle:
        return {**names, "actor": learner.actor, "actor_target": learner.actor_target}
    return {**names, "actor": learner.actor.decoder, "actor_target": learner.actor_target.decoder,
            "commander": learner.actor.commander, "commander_target": learner.actor_target.commander}


def assert_same_parameters(learner, ref, step):
    fle = ref.fle
    want = {"critic": ref.critic, "critic_target": ref.critic_t, "actor": ref.actor, "actor_target": ref.actor_t}
    if fle:
        want.update(commander=ref.commander, commander_target=ref.commander_t)
    for name, module in modules(learner, fle).items():
        for got, exp in zip(module.parameters(), want[name].parameters()):
            assert torch.allclose(got, exp, rtol=1e-4, atol=1e-6), \
                f"{name} after update {step}: max diff {(got - exp).abs().max().item():.3g}"


def run_both(algo, updates=2, reward_norm_data=None, **over):
    learner = make(algo, **over)
    if reward_norm_data is not None:
        learner.reward_std.update(reward_norm_data)
    ref = Reference(learner, algo)
    std = float(np.std(reward_norm_data)) if reward_norm_data is not None else 1.0
    for step in range(updates):
        batch = make_batch(10 + step)
        torch.manual_seed(100 + step)
        learner.update(batch)
        torch.manual_seed(100 + step)
        ref.update(batch, std)
        assert_same_parameters(learner, ref, step + 1)
    return learner, ref


@pytest.mark.parametrize("algo", ALGO_NAMES)
def test_two_updates_equal_algorithm_1(algo):
    run_both(algo)


@pytest.mark.parametrize("algo", ["maddpg", "fle"])
def test_gradient_clipping_is_applied(algo):
    # A bound far below the gradients' norm: the clipped run must match the clipped reference
    # and differ from the unclipped one.
    learner, _ = run_both(algo, updates=3, grad_clip=1e-3)
    free, _ = run_both(algo, updates=3)
    assert not all(torch.allclose(a, b) for a, b in zip(learner.actor.parameters(), free.actor.parameters()))
    assert not all(torch.allclose(a, b) for a, b in zip(learner.critic.parameters(), free.critic.parameters()))


@pytest.mark.parametrize("algo", ["maddpg", "fle"])
def test_reward_normalisation_divides_by_the_running_std(algo):
    data = np.random.default_rng(4).normal(2.0, 7.0, size=(300, N)).astype(np.float32)
    run_both(algo, updates=2, reward_norm=True, reward_norm_data=data)


def test_commander_has_its_own_learning_rate():
    # The same start and batches with two commander rates: the commander must move differently,
    # and each run must match the reference that uses its rate.
    slow, _ = run_both("fle", commander_lr=1e-4)
    fast, _ = run_both("fle", commander_lr=1e-1)
    assert not torch.allclose(next(slow.actor.commander.parameters()), next(fast.actor.commander.parameters()))


def test_commander_lr_null_means_actor_lr():
    a, _ = run_both("fle", commander_lr=None)
    b, _ = run_both("fle", commander_lr=3e-3)  # = actor_lr in make()
    for x, y in zip(a.actor.commander.parameters(), b.actor.commander.parameters()):
        assert torch.equal(x, y)


def test_one_latent_sample_per_state_even_for_identical_states():
    # Every row holds the same joint observation: the commander's mu is then the same in every
    # row, and only one eps per row can make the samples differ between rows.
    learner = make("fle")
    obs = torch.randn(1, N, OBS).expand(64, -1, -1).contiguous()
    z, mu, _ = learner.sample_z(obs, target=False)
    assert torch.allclose(mu, mu[:1].expand_as(mu))
    assert torch.allclose(z[:, 0], z[:, N - 1])  # shared by the agents of one row
    z0 = z[:, 0]
    assert (z0[1:] - z0[:1]).abs().max(1).values.min() > 0  # no two rows share one sample
    assert z0.std(0).mean() > 0.3  # and they spread as a unit Gaussian would (sigma ~ 1 at init)


# -- gradient clipping scopes, on gradients set by hand -------------------------------------------
CLIP = 0.5


def actor_params(learner):
    return [p for g in learner.actor_opt.param_groups for p in g["params"]]


def big_gradients(params, seed=0):
    g = torch.Generator().manual_seed(seed)
    for p in params:  # each agent's and each network's norm far above CLIP, and all different
        p.grad = torch.randn(p.shape, generator=g) * (3.0 + 2.0 * torch.rand(1, generator=g))
    return [p.grad.clone() for p in params]


def nets_by_role(learner, algo):
    """Written from the paper, not read from the learner: each agent's own networks (one group of
    weights per agent), and the networks all agents share (FLE's commander, Sec. 3; PS-DDPG's
    single actor; a shared pi_theta1; the latent regressor), each a whole module."""
    from fle.nets import GroupedMLP

    commander = learner.actor.commander.net if algo in ("fle", "fle_indep", "ps_fle") else None
    grouped = [m for m in learner.actor.modules() if isinstance(m, GroupedMLP)]
    own = [m for m in grouped if m.n_groups == N and m is not commander]
    shared = [m for m in grouped if m not in own]
    if getattr(learner, "latent_regressor", None) is not None:
        shared.append(learner.latent_regressor)
    return own, shared


def norm_of(tensors):
    return torch.cat([t.flatten() for t in tensors]).norm()


def clip_factor(norm):
    """torch.nn.utils.clip_grad_norm_'s scale for a gradient of this norm."""
    return min(1.0, CLIP / (float(norm) + 1e-6))


def agent_norms(nets):
    """``[N]``: agent i's gradient norm over all its own networks."""
    sq = torch.zeros(N)
    for net in nets:
        for part in net.split(net.flat.grad):
            for v in part:
                sq += v.pow(2).sum(tuple(range(1, v.dim())))
    return sq.sqrt()


@pytest.mark.parametrize("algo", ALGO_NAMES)
def test_per_agent_clip_bounds_each_agent_and_each_shared_network_alone(algo):
    over = {"mi_coef": 1.0} if algo in ("fle", "fle_indep", "ps_fle") else {}
    learner = make(algo, grad_clip=CLIP, grad_clip_scope="per_agent", **over)
    own, shared = nets_by_role(learner, algo)
    params = actor_params(learner)
    # the learner's own split agrees, and every parameter of the actor optimiser is in one place
    assert {id(m) for m in learner.per_agent_nets()} == {id(m) for m in own}
    assert {id(m) for m in learner.shared_modules()} == {id(m) for m in shared}
    placed = [id(m.flat) for m in own] + [id(p) for m in shared for p in m.parameters()]
    assert sorted(placed) == sorted(id(p) for p in params)
    before = big_gradients(params)
    norms = agent_norms(own) if own else None
    shared_norms = [norm_of(p.grad for p in m.parameters()) for m in shared]
    scale = {id(p): g for p, g in zip(params, before)}
    learner.clip_actor()
    if own:
        want = (CLIP / (norms + 1e-6)).clamp(max=1.0)
        assert torch.allclose(agent_norms(own), norms * want, rtol=1e-5)
        assert (agent_norms(own) <= CLIP * (1 + 1e-5)).all() and (norms > CLIP).all()
        for net in own:  # agent i's gradient only rescaled, by agent i's own factor
            for got, orig in zip(net.split(net.flat.grad), net.split(scale[id(net.flat)])):
                for g, o in zip(got, orig):
                    assert torch.allclose(g, o * want.view(-1, *([1] * (o.dim() - 1))), rtol=1e-5, atol=1e-7)
    for m, n0 in zip(shared, shared_norms):
        factor = clip_factor(n0)
        for p in m.parameters():
            assert torch.allclose(p.grad, scale[id(p)] * factor, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("algo", ALGO_NAMES)
def test_global_clip_scales_every_actor_gradient_by_one_factor(algo):
    learner = make(algo, grad_clip=CLIP, grad_clip_scope="global")
    params = actor_params(learner)
    before = big_gradients(params)
    total = norm_of(before)
    learner.clip_actor()
    for p, g in zip(params, before):
        assert torch.allclose(p.grad, g * CLIP / (total + 1e-6), rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("scope", ["global", "per_agent", None])
def test_a_sequential_step_clips_the_agents_own_networks_by_scope(scope):
    """``clip_actor_nets`` on the per-agent networks, as each agent's step in a round calls it:
    all of them by one norm (global), each agent's by its own (per agent), untouched without
    clipping."""
    over = {"grad_clip": CLIP, "grad_clip_scope": scope} if scope else {"grad_clip": None}
    learner = make("fle", **over)
    own = learner.per_agent_nets()
    assert len(own) == 2  # pi_theta1 and pi_theta2 of Eq. 6
    before = big_gradients([net.flat for net in own])
    norms = agent_norms(own)
    learner.clip_actor_nets(own)
    if scope == "per_agent":
        assert torch.allclose(agent_norms(own), norms * (CLIP / (norms + 1e-6)).clamp(max=1.0), rtol=1e-5)
        return
    factor = CLIP / (norm_of(before) + 1e-6) if scope == "global" else 1.0
    for net, g in zip(own, before):
        assert torch.allclose(net.flat.grad, g * factor, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("scope", ["global", "per_agent"])
def test_shared_networks_after_a_sequential_round_are_clipped_by_scope(scope):
    """Agents in turn: the shared networks (commander, latent regressor) step once after the
    round, clipped together (global) or each alone (per agent)."""
    learner = make("fle", grad_clip=CLIP, grad_clip_scope=scope, mi_coef=1.0)
    _, shared = nets_by_role(learner, "fle")
    assert len(shared) >= 2  # the commander and the regressor: together and alone differ
    params = [p for m in shared for p in m.parameters()]
    before = dict(zip(map(id, params), big_gradients(params, seed=1)))
    if scope == "global":
        factors = [CLIP / (norm_of(before.values()) + 1e-6)] * len(shared)
    else:
        factors = [clip_factor(norm_of(before[id(p)] for p in m.parameters())) for m in shared]
    learner.clip_shared()
    for m, f in zip(shared, factors):
        for p in m.parameters():
            assert torch.allclose(p.grad, before[id(p)] * f, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("scope", ["global", "per_agent"])
def test_critic_clip_by_scope(scope):
    learner = make("maddpg", grad_clip=CLIP, grad_clip_scope=scope)
    (before,) = big_gradients([learner.critic.flat])
    norms = agent_norms([learner.critic])  # critic i's norm
    learner.clip_critic()
    if scope == "global":
        assert torch.allclose(learner.critic.flat.grad, before * CLIP / (before.norm() + 1e-6), rtol=1e-5)
    else:  # critic i alone
        assert torch.allclose(agent_norms([learner.critic]), norms * (CLIP / (norms + 1e-6)).clamp(max=1.0), rtol=1e-5)


def test_algorithm_registry_refuses_a_second_entry_under_one_name():
    from fle.algos import AlgoSpec, register_algo

    with pytest.raises(ValueError, match="'maddpg' is already registered"):
        register_algo(AlgoSpec("maddpg", ALGOS["fle"].cls, "a second MADDPG"))
    assert ALGOS["maddpg"].description.startswith("MADDPG")  # the first one kept
    spec = AlgoSpec("test_only_algo", ALGOS["maddpg"].cls, "registered by a test")
    try:
        assert register_algo(spec) is spec and ALGOS["test_only_algo"] is spec
    finally:
        ALGOS.pop("test_only_algo", None)


@pytest.mark.parametrize("agent_updates", ["joint", "sequential"])
def test_buffer_reward_normalisation_equals_pre_normalised_rewards(agent_updates):
    """``reward_norm_mode: buffer``: the critic sees (r - mean) / std per agent, with the replay
    buffer's moments as passed to update()."""
    mean, std = torch.tensor([0.5, -1.0, 2.0]), torch.tensor([2.0, 0.5, 4.0])
    turn = {"agent_updates": agent_updates, "agent_batch": "shared"}
    a = make("maddpg", reward_norm=True, reward_norm_mode="buffer", **turn)
    b = make("maddpg", **turn)  # no normalisation
    batch = make_batch(3)
    a.update(batch, reward_moments=(mean, std))
    b.update(Batch(batch.obs, batch.act, (batch.rew - mean) / std, batch.next_obs, batch.done))
    for p, q in zip(a.parameters(), b.parameters()):
        assert torch.allclose(p, q, atol=1e-6)


@pytest.mark.parametrize("agent_updates", ["joint", "sequential"])
def test_pre_activation_penalty_enters_the_update(agent_updates):
    turn = {"agent_updates": agent_updates, "agent_batch": "shared"}
    plain, penalised = make("maddpg", **turn), make("maddpg", preact_l2=10.0, **turn)
    for learner in (plain, penalised):
        learner.update(make_batch(4))
        learner.update(make_batch(5))  # Adam's first step has the sign of the gradient only
    assert not torch.allclose(plain.actor.flat, penalised.actor.flat)


def test_two_updates_equal_algorithm_1_with_one_shared_decoder():
    # share_decoder: one decoder for the team, the agent index in its input; the update is still Eq. 7-10
    learner, _ = run_both("fle", share_decoder=True, mi_coef=0.0)
    assert learner.actor.decoder.head.n_groups == 1 and learner.actor.decoder.local.n_groups == 1
