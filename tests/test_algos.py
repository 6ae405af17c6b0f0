"""Gradient flow, shared latents, batched networks."""

import numpy as np
import pytest
import torch

from fle.algos import ALGOS
from fle.algos.maddpg import PolicyOut
from fle.buffer import Batch
from fle.config import build_config
from fle.losses import commander_loss
from fle.nets import GroupedMLP

N, OBS, ACT, B = 3, 5, 2, 8


def make(algo, **over):
    # recipe text: the fields' own defaults, which the tests' expectations are written against
    cfg = build_config({"recipe": "text", "env": "multiwalker", "agents": N, "algo": algo, "actor_hidden": [8],
                        "critic_hidden": [8], "commander_hidden": [8], "local_latent_hidden": [4], "latent_dim": 3,
                        "local_latent_dim": 3, "batch_size": B, **over})
    torch.manual_seed(0)
    return ALGOS[algo].cls(cfg, N, OBS, ACT, torch.device("cpu"))


def batch():
    g = torch.Generator().manual_seed(1)
    return Batch(torch.randn(B, N, OBS, generator=g), torch.rand(B, N, ACT, generator=g) * 2 - 1,
                 torch.randn(B, N, generator=g), torch.randn(B, N, OBS, generator=g), torch.zeros(B))


def snapshot(module):
    return [p.detach().clone() for p in module.parameters()]


def changed(before, module):
    return any(not torch.equal(a, b) for a, b in zip(before, module.parameters()))


@pytest.mark.parametrize("algo", list(ALGOS))
def test_critic_step_leaves_actor_and_commander(algo):
    learner = make(algo)
    b = batch()
    actor, critic = snapshot(learner.actor), snapshot(learner.critic)
    cmd = snapshot(learner.actor.commander) if learner.has_latent else None
    with torch.no_grad():
        next_act = learner.policy(b.next_obs, target=True).action
        q_next = learner.q(learner.critic_target, b.next_obs, next_act)
    q = learner.q(learner.critic, b.obs, b.act)
    from fle.losses import critic_loss

    critic_loss(q, q_next, b.rew, b.done, 0.95).loss.backward()
    assert all(p.grad is None for p in learner.actor.parameters())
    if cmd is not None:
        assert all(p.grad is None for p in learner.actor.commander.parameters())
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in learner.critic.parameters())
    assert not changed(actor, learner.actor) and not changed(critic, learner.critic)


@pytest.mark.parametrize("algo", list(ALGOS))
def test_update_moves_actor_commander_and_targets_softly(algo):
    learner = make(algo, tau=0.1)
    actor, actor_t = snapshot(learner.actor), snapshot(learner.actor_target)
    critic_t = snapshot(learner.critic_target)
    learner.update(batch())
    assert changed(actor, learner.actor)
    # Eq. 10: target' = tau * online + (1 - tau) * target, exactly.
    for old_t, new_t, online in zip(critic_t, learner.critic_target.parameters(), learner.critic.parameters()):
        assert torch.allclose(new_t, 0.1 * online + 0.9 * old_t, atol=1e-6)
    for old_t, new_t, online in zip(actor_t, learner.actor_target.parameters(), learner.actor.parameters()):
        assert torch.allclose(new_t, 0.1 * online + 0.9 * old_t, atol=1e-6)
    if learner.has_latent:  # the target commander is part of the target actor, checked above
        assert changed(snapshot(make(algo).actor.commander), learner.actor.commander)


def test_actor_loss_reaches_commander_with_eq9_gradient():
    """One backward pass gives the commander exactly the gradient of Eq. 9, and each actor
    exactly the gradient of its own -Q_i (Eq. 8)."""
    learner = make("fle", beta=0.3)
    b = batch()
    learner.critic.requires_grad_(False)

    def forward(scale):
        torch.manual_seed(5)
        if scale:
            out = learner.policy(b.obs, update=True)
        else:  # the same sample without the 1/N gradient scaling
            z, mu, lv = learner.sample_z(b.obs, target=False)
            out = PolicyOut(learner.actor.decoder(b.obs, z), None, mu, lv)
        q_pi = learner.q_own(b.obs, b.act, out.action)
        return q_pi, out

    q_pi, ex = forward(scale=True)
    extra, _ = learner.commander_term(ex, q_pi)
    commander, decoder = learner.actor.commander, learner.actor.decoder
    params = list(commander.parameters()) + list(decoder.parameters())
    got = torch.autograd.grad(-q_pi.mean(0).sum() + extra, params)
    q_pi2, ex2 = forward(scale=False)
    want_cmd = torch.autograd.grad(commander_loss(q_pi2, ex2.mu, ex2.log_var, 0.3).loss,
                                   list(commander.parameters()), retain_graph=True)
    want_act = torch.autograd.grad(-q_pi2.mean(0).sum(), list(decoder.parameters()), allow_unused=True)
    n_cmd = len(want_cmd)
    for g, w in zip(got[:n_cmd], want_cmd):
        assert torch.allclose(g, w, atol=1e-6)
    for g, w in zip(got[n_cmd:], want_act):
        assert torch.allclose(g, w, atol=1e-6)


def test_actor_i_gradient_flows_through_its_own_action_only():
    learner = make("maddpg")
    b = batch()
    q_pi = learner.q_own(b.obs, b.act, learner.actor(b.obs))
    # Q_0 sees agent 1's stored action, so its gradient reaches actor 0 and never actor 1.
    flat = torch.autograd.grad(q_pi[:, 0].sum(), learner.actor.flat)[0]
    g = learner.actor.split(flat)[0][0]  # first-layer weights, [agent, in, out]
    assert g[1].abs().sum() == 0 and g[0].abs().sum() > 0


@pytest.mark.parametrize("actor_q", ["own", "all"])
def test_actor_q_all_trains_every_actor_on_every_critic(actor_q):
    """``actor_q: all`` (BenchMARL's MADDPG): actor 0's first Adam step, -lr * g / (|g| + eps),
    has the sign of -d/dtheta_0 of sum_j Q_j(s, pi(o)) written by hand, so changing critics j != 0
    changes it; with 'own' (Eq. 8) actor 0 reads Q_0 alone and critics j != 0 leave it as it was."""
    common = {"critic_lr": 1e-12, "grad_clip": None, "actor_q": actor_q}
    plain, changed_critics = make("maddpg", **common), make("maddpg", **common)
    with torch.no_grad():
        for part in changed_critics.critic.split(changed_critics.critic.flat):
            for v in part:
                v[1:] += 0.5 * torch.randn_like(v[1:])
    b = batch()
    before = plain.actor.flat.detach().clone()
    q_all = plain.q(plain.critic, b.obs, plain.actor(b.obs))
    want = torch.autograd.grad(-q_all.mean(0).sum(), plain.actor.flat)[0] if actor_q == "all" else None
    plain.update(b)
    changed_critics.update(batch())
    step0 = plain.actor.split(plain.actor.flat - before)[0][0]  # first layer's weights, [agent, in, out]
    other0 = changed_critics.actor.split(changed_critics.actor.flat - before)[0][0]
    if actor_q == "own":
        assert torch.equal(step0[0], other0[0])
        return
    g0 = plain.actor.split(want)[0][0]
    big = g0.abs() > 1e-6
    assert big.any() and torch.equal(torch.sign(step0[big]), -torch.sign(g0[big]))
    assert not torch.allclose(step0[0], other0[0])


def test_actor_q_all_refuses_sequential_updates():
    from fle.fields import ConfigError
    with pytest.raises(ConfigError, match="actor_q"):
        make("maddpg", actor_q="all", agent_updates="sequential")


@pytest.mark.parametrize("agent_updates", ["joint", "sequential"])
@pytest.mark.parametrize("target_action", ["target", "online"])
def test_critic_target_reads_the_actors_target_action_names(target_action, agent_updates):
    """Perturbing the target actors moves the critic target with 'target' (MADDPG) and leaves it
    exactly as it was with 'online' (BenchMARL's: the current actors act at s')."""
    common = {"target_action": target_action, "agent_updates": agent_updates, "agent_batch": "shared"}
    plain, moved = make("maddpg", **common), make("maddpg", **common)
    with torch.no_grad():
        for p in moved.actor_target.parameters():
            p.add_(0.5 * torch.randn_like(p))
    same = plain.update(batch())["q/target"] == moved.update(batch())["q/target"]
    assert same == (target_action == "online")


def reference_q(critic, x):
    """Critic i on its own [B, in] input, written as a plain MLP from the same weights."""
    outs = []
    for i in range(x.shape[1]):
        h = x[:, i]
        for k, (w, bias) in enumerate(zip(critic.weights, critic.biases)):
            h = (torch.relu(h) if k else h) @ w[i] + bias[i, 0]
        outs.append(h)
    return torch.stack(outs, 1).squeeze(-1)


def test_centralised_critic_equals_explicit_substituted_inputs():
    learner = make("maddpg")
    b = batch()
    new_act = torch.rand(B, N, ACT) * 2 - 1
    s = b.obs.reshape(B, -1)
    # critic i on (s, a_1..a_N) with a_i recomputed and the others from the batch, built by hand
    rows = []
    for i in range(N):
        acts = b.act.clone()
        acts[:, i] = new_act[:, i]
        rows.append(torch.cat([s, acts.reshape(B, -1)], -1))
    x_own = torch.stack(rows, 1)
    assert torch.allclose(learner.q_own(b.obs, b.act, new_act), reference_q(learner.critic, x_own), atol=1e-5)
    x = torch.cat([s, b.act.reshape(B, -1)], -1).unsqueeze(1).expand(-1, N, -1)
    assert torch.allclose(learner.q(learner.critic, b.obs, b.act), reference_q(learner.critic, x), atol=1e-5)


@pytest.mark.parametrize("algo,shared", [("fle", True), ("fle_indep", False)])
def test_latent_shared_within_a_step(algo, shared):
    learner = make(algo)
    z, _, _ = learner.sample_z(torch.randn(4, N, OBS), target=False)
    same = torch.allclose(z[:, 0], z[:, 1]) and torch.allclose(z[:, 1], z[:, 2])
    assert same == shared
    assert not torch.allclose(z[0, 0], z[1, 0])  # different states/steps get different samples


@pytest.mark.parametrize("algo", list(ALGOS))
def test_fle_explores_without_action_noise_and_maddpg_with(algo):
    # Collecting, FLE's action is its policy's at a sampled z_g, nothing added; the baselines add noise.
    learner = make(algo)
    learner.start_exploring(4, np.random.default_rng(0))
    obs = np.random.default_rng(1).normal(size=(4, N, OBS)).astype(np.float32)
    torch.manual_seed(2)
    explored = learner.act(obs, explore=True)
    torch.manual_seed(2)
    policy = learner.act(obs)
    assert np.allclose(explored, policy, atol=1e-6) == ALGOS[algo].cls.has_latent


def test_eval_mean_latent_is_deterministic_and_sample_is_not():
    learner = make("fle")
    obs = torch.randn(2, N, OBS).numpy()
    assert (learner.act(obs, latent="mean") == learner.act(obs, latent="mean")).all()
    assert not (learner.act(obs) == learner.act(obs)).all()


@pytest.mark.parametrize("algo", list(ALGOS))
def test_every_network_takes_the_configs_activation_and_initialisation(algo):
    # actors, critics (the centralised JointInputMLP too), their targets, the commander, the
    # latent regressor: init, init_gain and activation are the config's in each
    extra = {"mi_coef": 1.0} if ALGOS[algo].cls.has_latent else {}
    base, wide, uniform = (make(algo, **extra, **over) for over in
                           ({}, {"init_gain": 2.5, "activation": "tanh"}, {"init": "torch"}))

    def nets(learner):
        return [m for m in learner.modules() if isinstance(m, GroupedMLP)]

    assert len(nets(base)) == len(nets(wide)) == len(nets(uniform)) >= 4
    for a, w, u in zip(nets(base), nets(wide), nets(uniform)):
        assert a.activation == "relu" and w.activation == "tanh"
        for wa, ww in zip(a.weights, w.weights):  # the same draws (one seed), scaled by the gain
            torch.testing.assert_close(ww, 2.5 * wa)
        assert not any(b.any() for b in a.biases)  # the normal init leaves biases at 0
        assert all(b.any() for b in u.biases)      # PyTorch's default draws them


@pytest.mark.parametrize("algo", ["maddpg", "fle", "ps_ddpg", "ps_maddpg", "iddpg"])
def test_critic_numel_is_the_built_critics(algo):
    # the memory check counts the critics before anything is allocated (fle.training.check_memory)
    cfg = build_config({"algo": algo, "critic_hidden": [7, 5]})
    cls = ALGOS[algo].cls
    learner = cls(cfg, 3, 11, 2, torch.device("cpu"))
    assert cls.critic_numel(cfg, 3, 11, 2) == sum(p.numel() for p in learner.critic.parameters())


@pytest.mark.parametrize("scope", ["global", "per_agent"])
@pytest.mark.parametrize("algo", ["maddpg", "ps_ddpg", "ps_maddpg", "iddpg"])
def test_the_critic_step_clips_the_critics_gradient_in_either_scope(algo, scope):
    # N critics (MADDPG, independent DDPG) or PS-DDPG's one shared critic
    def critic_grad(learner):
        b = batch()
        with torch.no_grad():
            q_next = learner.q(learner.critic_target, b.next_obs, learner.policy(b.next_obs, target=True).action)
        learner.critic_step(learner.q(learner.critic, b.obs, b.act), q_next, b.rew, b.done)
        views = learner.critic.split(learner.critic.flat.grad)
        return torch.stack([sum(v[g].pow(2).sum() for part in views for v in part)
                            for g in range(learner.critic.n_groups)]).sqrt()  # each group's norm

    assert critic_grad(make(algo, grad_clip=None)).min() > 0.01  # far above the clip below
    norms = critic_grad(make(algo, grad_clip=1e-3, grad_clip_scope=scope))
    total = norms.pow(2).sum().sqrt()
    if scope == "global":
        assert total == pytest.approx(1e-3, rel=1e-4)
    else:
        assert torch.allclose(norms, torch.full_like(norms, 1e-3), rtol=1e-4)


def test_buffer_reward_normalisation_without_the_buffers_moments_says_what_it_needs():
    learner = make("maddpg", reward_norm=True, reward_norm_mode="buffer")
    with pytest.raises(ValueError, match="^reward_norm_mode 'buffer' needs the replay buffer's reward moments$"):
        learner.normalised_reward(torch.zeros(B, N))


@pytest.mark.parametrize("activation", ["relu", "tanh"])
@pytest.mark.parametrize("shared", [False, True])
def test_grouped_mlp_equals_separate_networks(shared, activation):
    torch.manual_seed(0)
    groups = 1 if shared else N
    net = GroupedMLP(groups, OBS, (7, 6), ACT, out_act="tanh", activation=activation)
    hidden_act = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh}[activation]
    x = torch.randn(B, N, OBS, requires_grad=True)
    y = net(x)
    y.square().sum().backward()
    for i in range(N):
        g = 0 if shared else i
        layers = []
        for k, (w, b) in enumerate(zip(net.weights, net.biases)):
            lin = torch.nn.Linear(w.shape[1], w.shape[2])
            lin.weight.data = w.data[g].T.clone()
            lin.bias.data = b.data[g, 0].clone()
            layers += [lin, hidden_act()] if k < len(net.weights) - 1 else [lin, torch.nn.Tanh()]
        seq = torch.nn.Sequential(*layers)
        xi = x.detach()[:, i].clone().requires_grad_(True)
        yi = seq(xi)
        assert torch.allclose(yi, y[:, i], atol=1e-6)
        yi.square().sum().backward()
        assert torch.allclose(xi.grad, x.grad[:, i], atol=1e-5)
        if not shared:
            grad_w, grad_b = net.split(net.flat.grad)
            for k, lin in enumerate(seq[0::2]):
                assert torch.allclose(lin.weight.grad.T, grad_w[k][i], atol=1e-5)
                assert torch.allclose(lin.bias.grad, grad_b[k][i, 0], atol=1e-5)


def test_centralised_critic_gradients_equal_autograd_on_substituted_inputs():
    # The hand-written backward of the joint-input critic (fle/nets.py) against autograd through
    # plain per-critic matmuls on explicitly substituted inputs: gradients for the critic's
    # weights (the own-action rows included), the recomputed actions and the joint input.
    learner = make("maddpg", critic_hidden=[8, 6])
    critic, b = learner.critic, batch()
    new_act = (torch.rand(B, N, ACT) * 2 - 1).requires_grad_(True)
    joint = torch.cat([b.obs.reshape(B, -1), b.act.reshape(B, -1)], -1).requires_grad_(True)
    weight = torch.randn(B, N)
    got = torch.autograd.grad((critic(joint, own_delta=new_act - b.act).squeeze(-1) * weight).sum(),
                              [critic.flat, new_act, joint])
    rows = []
    for i in range(N):  # critic i's input: the joint input with agent i's action replaced
        cols = slice(N * OBS + i * ACT, N * OBS + (i + 1) * ACT)
        # joint + (new - stored) in agent i's columns: the value is new_act[:, i], and the joint
        # input keeps its gradient there, as in the critic's own formulation
        own = joint[:, cols] + new_act[:, i] - b.act[:, i]
        rows.append(torch.cat([joint[:, :cols.start], own, joint[:, cols.stop:]], -1))
    want = torch.autograd.grad((reference_q(critic, torch.stack(rows, 1)) * weight).sum(),
                               [critic.flat, new_act, joint])
    for g, w in zip(got, want):
        assert torch.allclose(g, w, atol=1e-5)


def test_ps_ddpg_shares_one_actor_and_a_local_critic():
    learner = make("ps_ddpg")
    assert learner.actor.n_groups == 1 and learner.critic.n_groups == 1
    assert learner.actor.weights[0].shape[1] == OBS + N  # own observation + agent index
    assert learner.critic.weights[0].shape[1] == OBS + ACT


def test_ps_maddpg_shares_one_actor_and_keeps_a_centralised_critic_per_agent():
    # PS-DDPG's shared actor without its shared local critic: every critic i reads (s, a_1..a_N)
    learner = make("ps_maddpg")
    assert learner.actor.n_groups == 1 and learner.actor.weights[0].shape[1] == OBS + N
    assert learner.critic.n_groups == N and learner.per_agent_nets() == []
    assert learner.shared_modules() == [learner.actor]
    b = batch()
    obs, act = b.obs.clone().requires_grad_(True), b.act.clone().requires_grad_(True)
    d_obs, d_act = torch.autograd.grad(learner.q(learner.critic, obs, act)[:, 0].sum(), [obs, act])
    assert all(d_obs[:, j].abs().sum() > 0 and d_act[:, j].abs().sum() > 0 for j in range(N))  # centralised
    same = b.obs[:, :1].expand(-1, N, -1)  # one observation for every agent: only the index tells them apart
    with torch.no_grad():
        out = learner.policy(same).action
    assert not torch.allclose(out[:, 0], out[:, 1])
    # every agent's critic reaches the one actor: the actor loss of each agent alone moves it
    for i in range(N):
        loss = -learner.q_own(b.obs, b.act, learner.policy(b.obs).action)[:, i].mean()
        grad = torch.autograd.grad(loss, list(learner.actor.parameters()), allow_unused=True)
        assert sum(g.abs().sum() for g in grad if g is not None) > 0


def test_ps_fle_is_one_decoder_and_one_local_critic_for_the_team():
    learner = make("ps_fle")
    dec = learner.actor.decoder
    assert dec.shared and dec.head.n_groups == dec.local.n_groups == 1  # whatever share_decoder says
    assert learner.critic.n_groups == 1 and learner.critic.weights[0].shape[1] == OBS + ACT  # Q(o_i, a_i)
    assert learner.per_agent_nets() == []
    b = batch()
    obs = b.obs.clone().requires_grad_(True)
    q = learner.q(learner.critic, obs, b.act)
    d_obs = torch.autograd.grad(q[:, 0].sum(), obs)[0]
    assert d_obs[:, 0].abs().sum() > 0 and d_obs[:, 1:].abs().sum() == 0  # agent 0's own observation alone


# -- independent DDPG: per-agent actors and per-agent local critics Q_i(o_i, a_i) -----------------
def group_norms(net, grad):
    """``[n_groups]``: the norm of each group's part of a gradient of ``net.flat``."""
    sq = sum(v.pow(2).sum(tuple(range(1, v.dim()))) for part in net.split(grad) for v in part)
    return sq.sqrt()


def test_iddpg_has_an_actor_and_a_local_critic_per_agent():
    learner = make("iddpg")
    assert learner.actor.n_groups == N and learner.critic.n_groups == N
    assert learner.actor.weights[0].shape[1] == OBS  # no agent index: the actors are not shared
    assert learner.critic.weights[0].shape[1] == OBS + ACT  # (o_i, a_i) alone
    assert learner.per_agent_nets() == [learner.actor] and learner.shared_modules() == []


@pytest.mark.parametrize("which", ["q", "q_own", "q_one"])
def test_iddpg_critic_i_reads_only_agent_is_observation_and_action(which):
    learner = make("iddpg")
    b = batch()
    obs, act = b.obs.clone().requires_grad_(True), b.act.clone().requires_grad_(True)
    for i in range(N):
        if which == "q":
            q_i = learner.q(learner.critic, obs, act)[:, i]
        elif which == "q_own":  # the actor update's: agent i's recomputed action, the others' stored
            q_i = learner.q_own(obs, b.act, act)[:, i]
        else:  # the sequential update's: critic i alone
            q_i = learner.q_one(i, obs, act)[:, 0]
        d_obs, d_act, d_critic = torch.autograd.grad(q_i.sum(), [obs, act, learner.critic.flat])
        others = [j for j in range(N) if j != i]
        assert d_obs[:, others].abs().sum() == 0 and d_act[:, others].abs().sum() == 0
        assert d_obs[:, i].abs().sum() > 0 and d_act[:, i].abs().sum() > 0
        # and through critic i's own weights alone
        norms = group_norms(learner.critic, d_critic)
        assert norms[i] > 0 and norms[others].sum() == 0


def test_iddpg_actor_i_gradient_comes_from_q_i_alone():
    """Eq. 8 with local critics: -Q_i(o_i, pi_i(o_i)) reaches actor i and only actor i, and no
    other critic's value reaches actor i."""
    learner = make("iddpg")
    b = batch()
    new_act = learner.policy(b.obs, update=True).action
    q_pi = learner.q_own(b.obs, b.act, new_act)
    for i in range(N):
        d_actor = torch.autograd.grad(q_pi[:, i].sum(), learner.actor.flat, retain_graph=True)[0]
        norms = group_norms(learner.actor, d_actor)
        assert norms[i] > 0 and sum(norms[j] for j in range(N) if j != i) == 0


@pytest.mark.parametrize("agent_updates", ["joint", "sequential"])
def test_iddpg_update_of_actor_i_ignores_the_other_critics(agent_updates):
    """Through ``update()``: changing critics j != 0 (before an update whose critic step is all
    but zero) leaves actor 0's step exactly as it was, and changes every other actor's."""
    common = {"critic_lr": 1e-12, "grad_clip": None, "agent_updates": agent_updates, "agent_batch": "shared"}
    plain, changed_critics = make("iddpg", **common), make("iddpg", **common)
    with torch.no_grad():
        for part in changed_critics.critic.split(changed_critics.critic.flat):
            for v in part:
                v[1:] += 0.5 * torch.randn_like(v[1:])
    plain.update(batch())
    changed_critics.update(batch())
    a, b = plain.actor.split(plain.actor.flat), changed_critics.actor.split(changed_critics.actor.flat)
    for x, y in zip((v for part in a for v in part), (v for part in b for v in part)):
        assert torch.equal(x[0], y[0])
    assert any(not torch.allclose(x[1:], y[1:]) for x, y in zip(a[0], b[0]))


def test_iddpg_explores_with_ou_noise_shared_by_ou_corr():
    """The baselines' OU noise, ou_corr included: with ou_corr = 1 every agent draws the same."""
    learner = make("iddpg", ou_corr=1.0)
    learner.start_exploring(4, np.random.default_rng(0))
    noise = learner.noise.sample()  # [n_envs, N, act_dim]
    assert np.abs(noise).sum() > 0
    assert np.allclose(noise[:, 0], noise[:, 1]) and np.allclose(noise[:, 1], noise[:, 2])
    learner = make("iddpg")
    learner.start_exploring(4, np.random.default_rng(0))
    noise = learner.noise.sample()
    assert not np.allclose(noise[:, 0], noise[:, 1])  # ou_corr = 0: each agent its own


def test_the_algorithms_differ_from_maddpg_by_its_listed_hooks_as_the_docs_list_them():
    """What a variant overrides of MADDPG is one of ``MADDPG.HOOKS`` (issue 26: a handful of typed
    hooks, not a re-implementation), FLE overrides each of them, and docs/design.md lists the
    same hooks in the same order."""
    from pathlib import Path

    from fle.algos.maddpg import MADDPG

    inherited = {name for name in vars(MADDPG) if not name.startswith("__")}
    for spec in ALGOS.values():
        below = spec.cls.__mro__[:spec.cls.__mro__.index(MADDPG)]
        overridden = {name for cls in below for name in vars(cls) if name in inherited}
        flags = {"share_actor", "local_critic", "has_latent", "eval_modes"}
        assert overridden <= set(MADDPG.HOOKS) | flags, spec.name
    fle = ALGOS["fle"].cls
    assert {name for name in MADDPG.HOOKS if vars(fle).get(name) is not None} == set(MADDPG.HOOKS)
    design = (Path(__file__).parents[1] / "docs" / "design.md").read_text()
    assert ", ".join(f"`{h}`" for h in MADDPG.HOOKS) in design
