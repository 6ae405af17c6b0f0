"""Issue 12: the authors' training details, the latent diagnostics and the settings that keep the
latent alive (others' actions from their policies, the pre-activation penalty, agents updated
in turn, the latent-usage term, a latent that holds over time, a shared pi_theta1)."""

import csv
import json
import math

import numpy as np
import pytest
import torch
from torch import nn

from conftest import TINY
from fle.algos import ALGOS
from fle.algos.exploration import LatentNoise
from fle.algos.maddpg import PolicyOut
from fle.buffer import Batch, ReplayBuffer
from fle.cli import main
from fle.config import PRESETS, RECIPES, ConfigError, build_config, to_dict
from fle.inspection import panel_limits
from fle.losses import latent_usage_loss, preactivation_penalty
from fle.nets import GroupedMLP, clip_grad_norm_per_group

from test_algos import ACT, B, N, OBS, make  # the tiny learners of the gradient-flow tests


def batch(rows=B, seed=1):
    """test_algos' batch, of any size and seed."""
    g = torch.Generator().manual_seed(seed)
    return Batch(torch.randn(rows, N, OBS, generator=g), torch.rand(rows, N, ACT, generator=g) * 2 - 1,
                 torch.randn(rows, N, generator=g), torch.randn(rows, N, OBS, generator=g), torch.zeros(rows))


# -- config: presets, recipes and a run's identity -----------------------------------------------
def test_recipes_text_paper_and_fle_and_each_presets_own_recipe():
    text = build_config({"recipe": "text"})  # the paper's text: the fields' own defaults
    assert (text.others_actions, text.agent_updates, text.preact_l2, text.out_init, text.grad_clip_scope,
            text.reward_norm_mode, text.mi_coef, text.latent_corr, text.latent_hold, text.share_local_latent) == \
        ("batch", "joint", 0.0, None, "global", "running_std", 0.0, 0.0, 1, False)
    # the cpu preset's own recipe is fle's: the latent-usage term, and nothing else over the text
    cpu = build_config({})
    assert cpu.recipe == "fle" and to_dict(cpu) == {**to_dict(text), "recipe": "fle", "mi_coef": 1.0}
    paper = build_config({"preset": "paper"})
    assert paper.recipe == "paper"
    assert (paper.others_actions, paper.preact_l2, paper.grad_clip, paper.grad_clip_scope,
            paper.reward_norm_mode) == ("policy", 1e-3, 1.0, "per_agent", "buffer")
    # where the text speaks it wins: Algorithm 1's loop over agents with one batch, "random normal"
    assert (paper.agent_updates, paper.agent_batch, paper.out_init, paper.init) == \
        ("sequential", "shared", None, "normal")
    # the paper as run has none of fle's extensions, whatever that recipe becomes
    assert (paper.mi_coef, paper.latent_corr, paper.latent_hold, paper.share_local_latent) == (0.0, 0.0, 1, False)
    assert not set(RECIPES["paper"]) & set(RECIPES["fle"])


def test_presets_and_recipes_set_disjoint_fields():
    """Two independent groups: a preset says how big, a recipe how to train, so that any recipe
    combines with any preset and means the same at every size."""
    sized = {k for layer in PRESETS.values() for k in layer}
    trained = {k for layer in RECIPES.values() for k in layer}
    assert not sized & trained, sized & trained
    assert all(layer["recipe"] in RECIPES for layer in PRESETS.values())  # each names its own recipe


def test_a_named_recipe_at_any_preset_under_the_file_flags_and_set():
    """``--preset cpu --recipe paper``: the paper's recipe at the CPU sizes (issue 27 part 3)."""
    from fle.training import make_config

    small = make_config({"algo": "fle", "preset": "cpu", "recipe": "paper"})
    paper = make_config({"algo": "fle", "preset": "paper"})
    assert {k: getattr(small, k) for k in RECIPES["paper"]} == {k: getattr(paper, k) for k in RECIPES["paper"]}
    assert (small.actor_hidden, small.batch_size, small.n_envs, small.mi_coef) == ((64, 64), 256, 8, 0.0)
    # an empty recipe (as --set recipe= gives it) is the preset's own, and the run records its name
    assert make_config({"preset": "paper", "recipe": ""}).recipe == "paper"
    # a file, a flag or --set wins over the recipe
    assert make_config({"algo": "fle"}, {"mi_coef": 0.25}).mi_coef == 0.25
    assert make_config({"recipe": "paper"}, {"preact_l2": "0"}).preact_l2 == 0.0
    with pytest.raises(ConfigError, match="recipe: got 'papr', expected one of text, paper, fle"):
        make_config({"recipe": "papr"})


def test_a_runs_identity_leaves_out_what_its_algorithm_does_not_read():
    """One definition of the same run (resume, a sweep's folders, a report's groups): MADDPG at
    the cpu preset's recipe (mi_coef 1, which it never reads) is MADDPG at the paper's text; for
    FLE the same difference is another run. The recipe's name is no part of it, its values are."""
    from fle.algos import unread
    from fle.config import identity
    from fle.training import make_config

    def same(a, b):
        return identity(to_dict(a), unread(a.algo)) == identity(to_dict(b), unread(b.algo))

    for algo in ("maddpg", "ps_ddpg", "iddpg"):
        assert same(make_config({"algo": algo}), make_config({"algo": algo, "recipe": "text"}))
        assert not same(make_config({"algo": algo}), make_config({"algo": algo, "ou_sigma": 0.3}))
    assert not same(make_config({"algo": "fle"}), make_config({"algo": "fle", "recipe": "text"}))
    assert same(make_config({"algo": "fle"}), make_config({"algo": "fle", "recipe": "text", "mi_coef": 1.0}))
    assert same(make_config({"algo": "fle"}), make_config({"algo": "fle", "ou_sigma": 0.3}))  # no OU noise
    assert same(make_config({"algo": "fle"}), make_config({"algo": "fle", "out": "x", "device": "cpu"}))


def test_an_algorithm_may_only_leave_out_config_fields():
    from dataclasses import replace

    from fle.algos import register_algo

    with pytest.raises(ValueError, match="unread names no config field: mi_coeff"):
        register_algo(replace(ALGOS["fle"], name="fle_typo", unread=frozenset({"mi_coeff"})))
    assert "fle_typo" not in ALGOS


@pytest.mark.parametrize("legacy,recipe", [
    ({}, "text"),  # before algorithms had defaults of their own: the fields' own filled the rest
    ({"algo_defaults": False}, "text"), ({"algo_defaults": True}, "fle"),
    ({"algo_defaults": False, "preset": "paper"}, "paper"),
])
def test_a_run_written_before_recipes_reads_with_the_recipe_that_filled_it(tmp_path, legacy, recipe):
    import yaml

    from fle.runs import RunFolder

    run = RunFolder(tmp_path / "old")
    run.path.mkdir()
    run.config.write_text(yaml.safe_dump({"env": "two_cars", "agents": 2, "algo": "fle", **legacy,
                                          "versions": {"torch": "2.4.0"}}))
    settings = run.read_config()
    assert settings["recipe"] == recipe and "algo_defaults" not in settings and "versions" not in settings


@pytest.mark.parametrize("over,message", [
    ({"others_actions": "mine"}, "others_actions"),
    ({"agent_updates": "turns"}, "agent_updates"),
    ({"preact_l2": -1}, "preact_l2"),
    ({"mi_coef": -0.5}, "mi_coef"),
    ({"latent_corr": 1.5}, "latent_corr"),
    ({"latent_corr": 1.0}, "latent_corr"),
    ({"latent_hold": -1}, "latent_hold"),
    ({"latent_corr": 0.9, "latent_hold": 5}, "not both"),
    ({"algo": "ps_ddpg", "agent_updates": "sequential"}, "ps_ddpg"),
    ({"algo": "ps_maddpg", "agent_updates": "sequential"}, "ps_maddpg has one actor"),
    ({"reward_norm_mode": "minmax"}, "reward_norm_mode"),
])
def test_bad_settings_are_one_clear_error(over, message):
    with pytest.raises(ConfigError, match=message):
        build_config(over)


# -- others' actions from their current policies ------------------------------------------------
class LatentAsAction(nn.Module):
    """A decoder whose output is z_g itself: the actions then show which latent made them."""

    def __init__(self):
        super().__init__()
        self.unused = nn.Parameter(torch.zeros(1))  # for the soft target update

    def forward(self, obs, z_g, preact=False):
        return z_g[..., :ACT]


class RecordingCritic(nn.Module):
    def __init__(self, inner):
        super().__init__()
        self.inner, self.n_groups, self.calls = inner, inner.n_groups, []

    def forward(self, x, own_delta=None):
        self.calls.append((x.detach().clone(), None if own_delta is None else own_delta.detach().clone()))
        return self.inner(x, own_delta)


@pytest.mark.parametrize("others", ["policy", "batch"])
def test_actor_update_evaluates_q_at_a_team_that_used_one_latent(others):
    learner = make("fle", latent_dim=ACT, others_actions=others)
    learner.actor.decoder = learner.actor_target.decoder = LatentAsAction()
    learner.critic = RecordingCritic(learner.critic)
    b = batch()
    learner.update(b)
    x, own_delta = [c for c in learner.critic.calls if c[1] is not None][0]  # the actor update's call
    # critic i sees the joint action `partners` with its own a_i moved by own_delta[:, i]
    partners = x[:, N * OBS:].view(B, N, ACT)
    own = partners + own_delta  # each agent's recomputed action: the fresh z_g in every case
    assert torch.allclose(own, own[:, :1].expand(-1, N, -1))
    assert not torch.allclose(own[:, 0], own[1:2, 0].expand(B, -1))  # a sample per state
    if others == "policy":
        # every partner's action is that same z_g: Q_i evaluated at a team that used one latent
        assert torch.allclose(partners, own) and torch.all(own_delta == 0)
    else:  # the partners' actions are the batch's: an unrelated latent made them
        assert torch.allclose(partners, b.act) and not torch.allclose(partners, own)


def test_partners_from_their_policies_are_detached():
    learner = make("maddpg", others_actions="policy")
    b = batch()
    learner.critic.requires_grad_(False)
    new_act = learner.policy(b.obs).action
    q_pi = learner.q_own(b.obs, new_act.detach(), new_act)
    flat = torch.autograd.grad(q_pi[:, 0].sum(), learner.actor.flat)[0]
    g = learner.actor.split(flat)[0][0]  # first-layer weights, [agent, in, out]
    assert g[0].abs().sum() > 0 and g[1].abs().sum() == 0 and g[2].abs().sum() == 0


def test_update_with_partners_from_their_policies_moves_only_the_actor_whose_q_it_is(monkeypatch):
    """In a real update: with the actor loss cut down to Q_0, agent 0's actor moves and no
    other's (their actions enter Q_0 detached; Adam from a fresh state leaves a zero gradient
    at zero)."""
    import fle.algos.maddpg as maddpg

    whole = maddpg.actor_loss
    monkeypatch.setattr(maddpg, "actor_loss", lambda q_pi: whole(q_pi[:, :1]))
    learner = make("maddpg", others_actions="policy")
    def per_agent():  # every layer's weights and biases, [agent, ...] each
        weights, biases = learner.actor.split(learner.actor.flat.detach().clone())
        return weights + biases

    first = per_agent()
    learner.update(batch())
    now = per_agent()
    moved = [any(not torch.equal(a[i], b[i]) for a, b in zip(first, now)) for i in range(N)]
    assert moved[0] and not any(moved[1:]), moved


# -- pre-activation penalty and output init -----------------------------------------------------
def test_preact_penalty_value_and_gradient_on_a_tiny_network():
    torch.manual_seed(0)
    net = GroupedMLP(2, 3, (4,), 2, out_act="tanh")
    x = torch.randn(5, 2, 3)
    act, pre = net(x, preact=True)
    # by hand, per agent: u = relu(x W0 + b0) W1 + b1
    w0, w1 = [w.detach().clone().requires_grad_(True) for w in net.weights]
    b0, b1 = [b.detach().clone().requires_grad_(True) for b in net.biases]
    u = torch.stack([torch.relu(x[:, i] @ w0[i] + b0[i, 0]) @ w1[i] + b1[i, 0] for i in range(2)], 1)
    assert torch.allclose(pre, u, atol=1e-6) and torch.allclose(act, torch.tanh(u), atol=1e-6)
    want = 0.1 * sum((u[:, i] ** 2).mean() for i in range(2))  # each actor its own mean(u^2)
    got = preactivation_penalty(pre, 0.1)
    assert torch.allclose(got, want)
    got.backward()
    want.backward()
    g_w, g_b = net.split(net.flat.grad)
    for g, ref in zip(g_w + g_b, [w0, w1, b0, b1]):
        assert torch.allclose(g, ref.grad, atol=1e-6)
    # d/du of coef * mean(u^2) is 2 coef u / (batch * act_dim): the output bias gets its sum
    assert torch.allclose(g_b[1][:, 0], (0.2 * u / 10).sum(0).detach(), atol=1e-6)


@pytest.mark.parametrize("algo, over", [("maddpg", {}), ("fle", {}), ("fle", {"latent_skip": 0.5})])
def test_policy_returns_the_pre_activations_with_preact_l2(algo, over):
    learner = make(algo, preact_l2=1e-3, **over)  # latent_skip: W_i z_g is inside the pre-activation
    out = learner.policy(batch().obs, update=True)
    assert torch.allclose(out.action, torch.tanh(out.preact), atol=1e-6)
    assert make(algo, **over).policy(batch().obs, update=True).preact is None


def test_out_init_starts_the_tanh_layer_small():
    learner = make("fle", out_init=3e-3)
    w = learner.actor.decoder.head.weights[-1]
    assert w.abs().max() <= 3e-3 and w.abs().max() > 1e-3
    assert learner.actor.commander.net.weights[-1].abs().max() > 3e-3  # only tanh layers
    assert make("maddpg", out_init=3e-3).actor.weights[-1].abs().max() <= 3e-3


# -- gradient clipping per agent ----------------------------------------------------------------
def test_per_group_clip_equals_clipping_each_agent_alone():
    torch.manual_seed(0)
    a, c = GroupedMLP(3, 4, (5,), 2), GroupedMLP(3, 2, (3,), 1)
    x = torch.randn(6, 3, 4)
    (c(a(x)).square().sum() * 10).backward()
    want = []
    for i in range(3):  # agent i's networks alone, with torch's own rule
        grads = [v[i].clone() for net in (a, c) for part in net.split(net.flat.grad) for v in part]
        norm = torch.sqrt(sum(g.pow(2).sum() for g in grads))
        want.append([g * min(1.0, 0.5 / (norm.item() + 1e-6)) for g in grads])
    clip_grad_norm_per_group([a, c], 0.5)
    for i in range(3):
        got = [v[i] for net in (a, c) for part in net.split(net.flat.grad) for v in part]
        assert all(torch.allclose(g, w, atol=1e-6) for g, w in zip(got, want[i]))
        assert abs(math.sqrt(sum(g.pow(2).sum().item() for g in got)) - 0.5) < 1e-4  # they were above 0.5


# -- reward normalisation by the buffer's moments ----------------------------------------------
def test_buffer_reward_moments_follow_what_is_stored():
    rng = np.random.default_rng(0)
    buf = ReplayBuffer(12, 2, N, OBS, ACT)
    rewards = []
    for _ in range(9):  # 6 rows fit: the first 3 leave the buffer
        r = rng.normal(3.0, 2.0, (2, N)).astype(np.float32) * np.array([1.0, 10.0, 0.1], np.float32)
        rewards.append(r)
        buf.add(np.zeros((2, N, OBS)), np.zeros((2, N, ACT)), r, np.zeros(2, bool), np.zeros(2, bool), None)
    stored = np.concatenate(rewards[-6:])
    mean, std = buf.reward_moments()
    assert np.allclose(mean.numpy(), stored.mean(0), atol=1e-4) and np.allclose(std.numpy(), stored.std(0), atol=1e-4)
    learner = make("maddpg", reward_norm_mode="buffer")
    got = learner.normalised_reward(torch.from_numpy(stored), (mean, std))
    assert torch.allclose(got.mean(0), torch.zeros(N), atol=1e-4) and torch.allclose(got.std(0, unbiased=False),
                                                                                      torch.ones(N), atol=1e-3)
    with pytest.raises(ValueError, match="moments"):
        learner.normalised_reward(torch.from_numpy(stored))
    copy = ReplayBuffer(12, 2, N, OBS, ACT)
    copy.load_state_dict(buf.state_dict())
    assert all(torch.allclose(p, q) for p, q in zip(copy.reward_moments(), buf.reward_moments()))


# -- agents updated in turn ---------------------------------------------------------------------
class RecordingGroupCritic(nn.Module):
    def __init__(self, inner):
        super().__init__()
        self.inner, self.n_groups, self.calls = inner, inner.n_groups, []

    def forward(self, *args, **kw):
        return self.inner(*args, **kw)

    def forward_groups(self, *args, **kw):
        return self.inner.forward_groups(*args, **kw)

    def group_forward(self, g, x):
        self.calls.append((g, x.detach().clone()))
        return self.inner.group_forward(g, x)


def test_sequential_agent_sees_the_partner_already_stepped():
    learner = make("maddpg", agent_updates="sequential", others_actions="policy", actor_lr=1e-2, grad_clip=None)
    learner.critic = RecordingGroupCritic(learner.critic)
    b = batch(rows=N * B)  # a batch per agent
    with torch.no_grad():
        before = learner.actor(b.obs).clone()
    learner.update(b)
    with torch.no_grad():
        after = learner.actor(b.obs)
    g, x = learner.critic.calls[1]  # agent 2's step, on its own batch (rows B..2B)
    seen = x[:, N * OBS:].view(B, N, ACT)
    assert g == 1
    assert torch.allclose(seen[:, 0], after[B:2 * B, 0], atol=1e-6)  # agent 1 as stepped this round
    assert not torch.allclose(seen[:, 0], before[B:2 * B, 0], atol=1e-4)
    assert torch.allclose(seen[:, 2], before[B:2 * B, 2], atol=1e-6)  # agent 3 not stepped yet
    g, x = learner.critic.calls[0]
    assert g == 0 and torch.allclose(x[:, :N * OBS], b.obs[:B].reshape(B, -1))  # agent 1 on its own batch


@pytest.mark.parametrize("algo", ["maddpg", "iddpg"])
@pytest.mark.parametrize("preact_l2", [0.0, 0.1])
def test_sequential_with_batch_partners_equals_joint(preact_l2, algo):
    """Where the order cannot matter (partners from the batch, one batch; for independent DDPG's
    local critics always), agents stepped in turn with their own Adam state must give the joint
    update exactly, over several updates (step counts, moments and the untouched groups
    included), with each actor's own pre-activation penalty too."""
    common = {"others_actions": "batch", "grad_clip": None, "actor_lr": 1e-2, "preact_l2": preact_l2}
    joint = make(algo, **common)
    seq = make(algo, agent_updates="sequential", agent_batch="shared", **common)
    for k in range(3):
        joint.update(batch(seed=k))
        seq.update(batch(seed=k))
    for p, q in zip(joint.parameters(), seq.parameters()):
        assert torch.allclose(p, q, atol=1e-6)


@pytest.mark.parametrize("algo", ["maddpg", "iddpg"])
def test_sequential_own_batches_train_critic_i_on_batch_i_alone(algo):
    """``agent_batch: own``: critic i's step (Eq. 7) is the joint code's step on batch i: its
    rows, its rewards and its terminations (for a local critic, agent i's observations and
    actions in batch i)."""
    seq = make(algo, agent_updates="sequential", agent_batch="own", grad_clip=None)
    g = torch.Generator().manual_seed(5)
    rows = N * B
    done = (torch.rand(rows, generator=g) < 0.3).float()
    big = Batch(torch.randn(rows, N, OBS, generator=g), torch.rand(rows, N, ACT, generator=g) * 2 - 1,
                torch.randn(rows, N, generator=g) * 3, torch.randn(rows, N, OBS, generator=g), done)
    seq.update(big)
    for i in range(N):
        joint = make(algo, grad_clip=None)
        part = slice(i * B, (i + 1) * B)
        joint.update(Batch(big.obs[part], big.act[part], big.rew[part], big.next_obs[part], big.done[part]))
        for name in ("critic", "critic_target"):
            got, want = getattr(seq, name), getattr(joint, name)
            for a, b in zip(got.split(got.flat), want.split(want.flat)):
                for x, y in zip(a, b):
                    assert torch.allclose(x[i], y[i], atol=1e-6), (name, i)


def test_sequential_fle_steps_the_commander_once_per_round_with_eq9_gradient():
    common = {"others_actions": "batch", "grad_clip": None}
    joint, seq = make("fle", **common), make("fle", agent_updates="sequential", agent_batch="shared", **common)
    torch.manual_seed(3)
    joint.update(batch())
    torch.manual_seed(3)
    seq.update(batch())
    # each agent's step draws its own z_g, so the commanders agree only in distribution; both
    # moved once by Adam (one step of at most ~lr per weight)
    for learner in (joint, seq):
        cmd = learner.actor_opt.state[learner.actor.commander.net.flat]
        assert cmd["step"].item() == 1
        assert learner.actor_opt.state[learner.actor.decoder.head.flat]["step"].item() == 1


def fix_log_var(learner, log_var: float) -> None:
    """Both commanders' log sigma^2 head set to ``log_var`` at every state (mu still depends on s);
    -40 makes z_g = mu, a deterministic latent."""
    with torch.no_grad():
        for cmd in (learner.actor.commander, learner.actor_target.commander):
            weights, biases = cmd.net.split(cmd.net.flat)
            weights[-1][..., cmd.latent_dim:] = 0.0
            biases[-1][..., cmd.latent_dim:] = log_var


def test_sequential_fle_with_a_deterministic_latent_equals_joint():
    """With sigma ~ 0 (log_var = -40) every pass sees z_g = mu, so agents in turn with batch
    partners must give the joint update exactly: the commander's gradient is the mean over the
    N passes of each one's Eq. 9 term (Algorithm 1: accumulate, then step once per round)."""
    common = {"others_actions": "batch", "grad_clip": None, "actor_lr": 1e-2, "commander_lr": 1e-2}
    joint, seq = make("fle", **common), make("fle", agent_updates="sequential", agent_batch="shared", **common)
    for learner in (joint, seq):
        fix_log_var(learner, -40.0)
    before = [p.detach().clone() for p in joint.actor.commander.parameters()]
    for k in range(2):
        joint.update(batch(seed=k))
        seq.update(batch(seed=k))
    assert any(not torch.allclose(p, q) for p, q in zip(before, joint.actor.commander.parameters()))
    for (name, p), q in zip(joint.named_parameters(), seq.parameters()):
        assert torch.allclose(p, q, atol=1e-6), name


# -- the latent-usage term ----------------------------------------------------------------------
def grads_of(module):
    return [p.grad for p in module.parameters()]


@pytest.mark.parametrize("algo", ["fle", "fle_indep"])
def test_latent_usage_term_reaches_decoders_and_regressor_never_critics_nor_commander(algo):
    learner = make(algo, mi_coef=1.0)
    b = batch()
    learner.critic.requires_grad_(False)  # as in the actor update
    z_g = learner.policy(b.obs, update=True).z_g
    learner.latent_usage(b.obs, z_g, None).loss.backward()
    for net in (learner.actor.decoder.head, learner.actor.decoder.local):
        g = net.split(net.flat.grad)[0][0]
        assert all(g[i].abs().sum() > 0 for i in range(N))  # through every a_i
    assert all(g is not None and g.abs().sum() > 0 for g in grads_of(learner.latent_regressor))
    assert all(g is None or g.abs().sum() == 0 for g in grads_of(learner.actor.commander))
    assert all(g is None for g in grads_of(learner.critic))


@pytest.mark.parametrize("reads", ["joint", "team_mean"])
def test_latent_usage_term_reads_the_joint_or_the_team_mean_action(reads, monkeypatch):
    # mi_reads team_mean: the regressor sees the team's mean action, so every agent's action gets the
    # same gradient from the term (a reading that cancels in the mean earns nothing); joint: its own
    learner = make("fle", mi_coef=1.0, mi_reads=reads)
    b = batch()
    z_g = learner.policy(b.obs, update=True).z_g.detach()
    decoder, kept = learner.actor.decoder, {}

    def forward(obs, z):  # the decoder's output, kept for its gradient
        kept["a"] = a = type(decoder).forward(decoder, obs, z)
        a.retain_grad()
        return a

    monkeypatch.setattr(decoder, "forward", forward)
    loss = learner.latent_usage(b.obs, z_g, None).loss
    loss.backward()
    a, g = kept["a"], kept["a"].grad  # [B, N, act_dim]
    read = a.mean(1) if reads == "team_mean" else a.reshape(B, -1)
    want = latent_usage_loss(learner.latent_regressor(b.obs.reshape(B, -1), read.detach()), z_g[:, 0], 1.0)
    assert loss.item() == pytest.approx(want.loss.item(), rel=1e-6)
    same = torch.allclose(g, g[:, :1].expand_as(g), atol=1e-9)
    assert same == (reads == "team_mean") and g.abs().sum() > 0


def test_mi_reads_needs_the_latent_usage_term():
    from fle.training import make_config

    with pytest.raises(ConfigError, match="mi_reads: 'team_mean' chooses what the latent-usage term reads"):
        make_config({"algo": "fle", "recipe": "text"}, {"mi_reads": "team_mean"})
    with pytest.raises(ConfigError, match="fle_indep draws a latent per agent"):
        make_config({"algo": "fle_indep"}, {"mi_reads": "team_mean"})
    assert make_config({"algo": "fle"}, {"mi_reads": "team_mean"}).mi_reads == "team_mean"  # fle's mi_coef 1
    # the DDPG family does not read it (a sweep may set it over mixed algorithms)
    assert make_config({"algo": "maddpg", "recipe": "text"}, {"mi_reads": "team_mean"}).algo == "maddpg"


@pytest.mark.parametrize("agent_updates", ["joint", "sequential"])
def test_update_descends_the_latent_usage_term_for_the_regressor(agent_updates):
    """The regressor q_psi is trained to recover z_g (its gradient at the optimiser step is that of
    +mi_coef * MSE, not its negative), checked with a deterministic latent (z_g = mu), where the
    term's inputs are known: a = pi(o, mu) at the actors before the update."""
    # actor_lr ~ 0: in turn, agent 2's pass must see the same a as agent 1's (the round averages them)
    learner = make("fle", mi_coef=0.7, grad_clip=None, agent_updates=agent_updates, agent_batch="shared",
                   actor_lr=1e-12)
    fix_log_var(learner, -40.0)
    b = batch()
    reg = learner.latent_regressor
    with torch.no_grad():
        mu = learner.actor.commander(b.obs.reshape(B, -1))[0]
        a = learner.actor.decoder(b.obs, mu.unsqueeze(1).expand(-1, N, -1))
    want = torch.autograd.grad(latent_usage_loss(reg(b.obs.reshape(B, -1), a.reshape(B, -1)), mu, 0.7).loss,
                               list(reg.parameters()))
    seen = []
    step = learner.actor_opt.step

    def spy(*args, **kw):
        if all(p.grad is not None for p in reg.parameters()):
            seen.append([p.grad.clone() for p in reg.parameters()])
        return step(*args, **kw)

    learner.actor_opt.step = spy
    learner.update(b)
    assert len(seen) == 1
    for got, w in zip(seen[0], want):
        assert torch.allclose(got, w, atol=1e-6, rtol=1e-4)


def test_logged_latent_std_is_the_commanders_sigma():
    learner = make("fle", grad_clip=None)
    fix_log_var(learner, 2 * math.log(0.3))
    assert learner.update(batch())["fle/latent_std"] == pytest.approx(0.3, rel=1e-5)


@pytest.mark.parametrize("agent_updates", ["joint", "sequential"])
def test_no_latent_regressor_without_the_latent_usage_term(agent_updates):
    learner = make("fle", agent_updates=agent_updates)
    assert not hasattr(learner, "latent_regressor")
    assert sum(len(g["params"]) for g in learner.actor_opt.param_groups) == len(list(learner.actor.parameters()))
    logs = learner.update(batch(rows=N * B if agent_updates == "sequential" else B))
    assert "fle/latent_mse" not in learner.log_columns() and "fle/latent_mse" not in logs
    assert [id(m) for m in learner.shared_modules()] == [id(learner.actor.commander.net)]  # nothing else shared


@pytest.mark.parametrize("algo,over", [("maddpg", {}), ("fle", {}), ("fle", {"share_local_latent": True}),
                                       ("fle_indep", {})])
def test_own_policy_is_the_policy_with_only_that_agent_differentiated(algo, over):
    """A sequential step's fast path (``own_policy``: agent i's networks alone with autograd) must
    give the values of the full pass and, for a loss on a_i, the same gradient on every actor
    parameter, the commander's (through z_g) and a shared pi_theta1's included."""
    learner = make(algo, agent_updates="sequential", others_actions="policy", preact_l2=0.1, **over)
    obs = batch().obs
    torch.manual_seed(4)
    out = learner.policy(obs, update=True)
    full = out.action
    torch.manual_seed(4)  # the same z_g
    own_out, current = learner.own_policy(obs, 1)
    own = own_out.action
    assert torch.allclose(own, full[:, 1], atol=1e-6) and torch.allclose(current, full, atol=1e-6)
    assert not current.requires_grad
    assert torch.allclose(own_out.preact[:, 0], out.preact[:, 1], atol=1e-6)
    params = list(learner.actor.parameters())

    def grads(loss):
        learner.actor.zero_grad(set_to_none=False)
        loss.backward()
        return [p.grad.clone() for p in params]

    weights = torch.randn_like(own)  # a loss on a_2 alone
    want = grads((full[:, 1] * weights).sum() + out.preact[:, 1].square().sum())
    got = grads((own * weights).sum() + own_out.preact[:, 0].square().sum())
    assert all(torch.allclose(g_full, g_own, atol=1e-6) for g_full, g_own in zip(want, got))
    assert all(g.abs().sum() > 0 for g in got)  # every actor network is reached (agent 2's slices)


@pytest.mark.parametrize("algo", ["maddpg", "fle"])
def test_sequential_update_equals_the_first_written_one(algo, monkeypatch):
    """The fast sequential path (agent i's networks alone differentiated, Adam on group i's
    slices) against ``fle bench train``'s reference of it (the full joint pass at every step, Adam
    stepped whole and the other groups restored): the same networks and Adam state after three
    updates, one batch per agent, with everything that touches a step turned on."""
    from fle.algos import sequential
    from fle.bench.train_bench import full_pass_reference

    common = {"agent_updates": "sequential", "others_actions": "policy", "preact_l2": 0.1, "actor_lr": 1e-2,
              **({"mi_coef": 1.0, "commander_lr": 1e-2} if algo == "fle" else {})}
    fast, ref = make(algo, **common), full_pass_reference(make(algo, **common))
    for k in range(3):
        b = batch(rows=N * B, seed=k)
        torch.manual_seed(k)
        fast.update(b)
        with monkeypatch.context() as m:
            m.setattr(sequential, "step_one_group", sequential.first_step_one_group)
            torch.manual_seed(k)
            ref.update(b)
    for p, q in zip(fast.parameters(), ref.parameters()):
        assert torch.allclose(p, q, atol=1e-5)
    fast_state = [fast.actor_opt.state[p] for p in fast.actor.parameters()]
    ref_state = [ref.actor_opt.state[p] for p in ref.actor.parameters()]
    for s, r in zip(fast_state, ref_state):
        assert s["step"].item() == r["step"].item() == 3
        assert torch.allclose(s["exp_avg_sq"], r["exp_avg_sq"], atol=1e-7)


@pytest.mark.parametrize("case", ["maddpg", "iddpg", "fle", "fle_shared_batch", "fle_indep"])
def test_sequential_update_equals_the_one_it_replaced(case):
    """The agent-by-agent update (``fle.algos.sequential``) against the one it replaced
    (``MADDPG.update_sequential`` as at 4f0ac1e, Adam on group i's slices through torch's private
    functional ``adam``): every trained network after three updates equals what that code wrote to
    tests/data/sequential_reference.json (tests/sequential_reference.py says how). Bit for bit
    on the machine that wrote it; the tolerance is for other machines' kernels, far below what a
    changed step gives (scripts/mutants.py's ``sequential.*`` mutants)."""
    from pathlib import Path

    import sequential_reference

    want = json.loads((Path(__file__).parent / "data" / "sequential_reference.json").read_text())[case]
    got = sequential_reference.run(case)
    assert got.keys() == want.keys()
    for name in want:
        np.testing.assert_allclose(got[name], want[name], rtol=0, atol=1e-6, err_msg=name)


def test_one_groups_step_is_an_optimiser_of_its_own_bit_for_bit():
    """``step_one_group`` (an Adam over group i's slices; before the first step, the whole step
    with the other groups put back) against N separate Adams, one per agent over its own copy of
    its slices, stepped in turn for three rounds: the same weights and moments, bit for bit, and
    each agent's own step count."""
    from fle.algos.sequential import group_views, step_one_group

    torch.manual_seed(0)
    net = GroupedMLP(N, 13, [37, 9], 5)
    opt = torch.optim.Adam(net.parameters(), lr=0.01, fused=True)
    own = [[v[g].detach().clone().requires_grad_(True) for v in group_views(net, net.flat)] for g in range(N)]
    opts = [torch.optim.Adam(p, lr=0.01, fused=True) for p in own]
    g = torch.Generator().manual_seed(1)
    for _ in range(3):
        for i in range(N):
            grad = torch.randn(net.flat.shape, generator=g)
            net.flat.grad = grad.clone()
            step_one_group(opt, [net], i)
            for p, v in zip(own[i], group_views(net, grad)):
                p.grad = v[i].clone()
            opts[i].step()
        opt.state[net.flat]["step"] += 1  # the round's end, as update_sequential does
    for i in range(N):
        state = opt.state[net.flat]
        for k, p in enumerate(own[i]):
            assert torch.equal(group_views(net, net.flat.detach())[k][i], p.detach())
            assert torch.equal(group_views(net, state["exp_avg"])[k][i], opts[i].state[p]["exp_avg"])
            assert torch.equal(group_views(net, state["exp_avg_sq"])[k][i], opts[i].state[p]["exp_avg_sq"])
            assert opts[i].state[p]["step"].item() == state["step"].item() == 3


def test_own_policy_skips_the_partners_pass_with_batch_partners():
    learner = make("maddpg", agent_updates="sequential", others_actions="batch")
    assert learner.own_policy(batch().obs, 0)[1] is None


def test_latent_usage_term_in_a_sequential_step_reaches_that_agent_only():
    learner = make("fle", mi_coef=1.0, agent_updates="sequential")
    b = batch()
    z_g = learner.policy(b.obs, update=True).z_g
    learner.latent_usage(b.obs, z_g, 1).loss.backward()
    head = learner.actor.decoder.head
    g = head.split(head.flat.grad)[0][0]
    assert g[1].abs().sum() > 0 and g[0].abs().sum() == 0 and g[2].abs().sum() == 0


def test_latent_usage_term_in_a_sequential_step_is_agent_is_share_of_the_joint_term():
    """Agent i's pass: the same loss value as the joint term, and agent i's decoder gradient equal
    to its slice of the joint gradient (the partners' actions held fixed, not negated or doubled)."""
    learner = make("fle", mi_coef=1.0)
    b = batch()
    z = learner.policy(b.obs, update=True).z_g.detach()
    head = learner.actor.decoder.head

    def grad_of(agent):
        head.flat.grad = None
        loss = learner.latent_usage(b.obs, z, agent).loss
        loss.backward()
        return loss.item(), head.split(head.flat.grad)[0][0].clone()

    joint_loss, joint_grad = grad_of(None)
    for i in range(N):
        loss, g = grad_of(i)
        assert loss == pytest.approx(joint_loss, rel=1e-6)
        assert torch.allclose(g[i], joint_grad[i], atol=1e-7) and g[i].abs().sum() > 0


def test_latent_regressor_predicts_one_latent_per_row():
    learner = make("fle", mi_coef=1.0)
    b = batch()
    a = torch.rand(B, N, ACT) * 2 - 1
    z = learner.latent_regressor(b.obs.reshape(B, -1), a.reshape(B, -1))
    assert z.shape == (B, learner.cfg.latent_dim)


def test_latent_mse_is_a_column_only_with_the_latent_usage_term():
    assert "fle/latent_mse" not in make("fle").log_columns()
    assert "fle/latent_mse" in make("fle", mi_coef=0.5).log_columns()


def test_update_with_the_latent_usage_term_trains_the_regressor_and_logs_it():
    learner, without = make("fle", mi_coef=1.0), make("fle")
    before = [p.detach().clone() for p in learner.latent_regressor.parameters()]
    assert torch.equal(learner.critic.flat, without.critic.flat)  # the same critics at the start
    torch.manual_seed(7)  # the same z' draws for the critic targets of both updates
    logs = learner.update(batch())
    assert "fle/latent_mse" in logs and logs["fle/latent_mse"] > 0
    assert any(not torch.equal(p, q) for p, q in zip(before, learner.latent_regressor.parameters()))
    # the term never reaches the critics: their step is the one without it, bit for bit
    torch.manual_seed(7)
    without.update(batch())
    assert torch.equal(learner.critic.flat, without.critic.flat)


# -- a shared pi_theta1 -------------------------------------------------------------------------
def test_share_local_latent_holds_one_set_of_weights():
    learner = make("fle", share_local_latent=True)
    local = learner.actor.decoder.local
    assert local.n_groups == 1 and local.weights[0].shape[0] == 1
    assert learner.actor.decoder.head.n_groups == N  # pi_theta2 stays per agent
    per_agent = make("fle").actor.decoder.local
    assert per_agent.n_groups == N and per_agent.flat.numel() == N * local.flat.numel()
    # one reading of the latent: the same (o, z_g) gives every agent the same z_i
    obs = torch.randn(4, 1, OBS).expand(-1, N, -1)
    z = torch.randn(4, 1, 3).expand(-1, N, -1)
    z_i = local(torch.cat([obs, z], -1))
    assert torch.allclose(z_i, z_i[:, :1].expand(-1, N, -1))
    before = local.flat.detach().clone()
    learner.update(batch())  # and it trains
    assert not torch.equal(before, local.flat)


# -- a latent that holds over time --------------------------------------------------------------
def test_ar1_latent_has_the_stated_correlation_a_standard_normal_marginal_and_restarts():
    torch.manual_seed(0)
    noise = LatentNoise((20_000, 1, 2), corr=0.8, hold=1, device="cpu")
    samples = torch.stack([noise.sample().clone() for _ in range(6)])  # [T, E, 1, 2]
    for t in range(6):
        assert abs(samples[t].mean()) < 0.02 and abs(samples[t].std() - 1.0) < 0.02
    lag1 = [torch.corrcoef(torch.stack([samples[t].flatten(), samples[t + 1].flatten()]))[0, 1] for t in range(5)]
    assert all(abs(c - 0.8) < 0.02 for c in lag1)
    lag2 = torch.corrcoef(torch.stack([samples[1].flatten(), samples[3].flatten()]))[0, 1]
    assert abs(lag2 - 0.64) < 0.02
    last = samples[-1]
    ended = np.zeros(20_000, bool)
    ended[:10_000] = True
    noise.reset(ended)
    nxt = noise.sample()
    corr = lambda m: torch.corrcoef(torch.stack([last[m].flatten(), nxt[m].flatten()]))[0, 1]  # noqa: E731
    assert abs(corr(torch.from_numpy(ended))) < 0.03  # a fresh start
    assert abs(corr(torch.from_numpy(~ended)) - 0.8) < 0.03
    assert abs(nxt[:10_000].std() - 1.0) < 0.03


@pytest.mark.parametrize("hold", [1, 2, 3, 4, 0])
def test_held_latent_keeps_its_schedule_from_each_episode_start(hold):
    """A redraw every ``hold`` steps counted from the episode start (every step at the default
    hold of 1, never within an episode at 0), restarted by an episode end in that copy only;
    N(0, 1) at every step."""
    torch.manual_seed(0)
    noise = LatentNoise((2, 1, 4), corr=0.0, hold=hold, device="cpu")

    def changes(env, steps):
        seq = [noise.sample().clone() for _ in range(steps)]
        return seq, [not torch.equal(a[env], b[env]) for a, b in zip(seq, seq[1:])]

    def expected(steps, offset=0):
        return [hold > 0 and (t + 1 + offset) % hold == 0 for t in range(steps - 1)]

    seq, got = changes(0, 9)
    assert got == expected(9)
    last = seq[-1].clone()
    noise.reset(np.array([True, False]))
    seq, _ = changes(0, 1)
    assert not torch.equal(seq[0][0], last[0])  # a new episode, a new draw
    after, got = changes(0, 9)
    assert [not torch.equal(seq[0][0], after[0][0])] + got == expected(10)  # counted from the reset
    chain = [last, seq[0], *after]  # copy 1 was not reset: its schedule runs on across copy 0's reset
    assert [not torch.equal(a[1], b[1]) for a, b in zip(chain, chain[1:])] == expected(11, offset=8)
    assert abs(torch.stack([LatentNoise((5000, 1, 1), 0.0, hold, "cpu").sample() for _ in range(2)]).std() - 1) < 0.05


def test_fle_collects_with_the_latent_process_and_maddpg_has_none():
    def exploring(algo, **over):
        learner = make(algo, **over)
        learner.start_exploring(4, np.random.default_rng(0))
        return learner

    assert not isinstance(exploring("maddpg").noise, LatentNoise)
    assert exploring("fle").noise is None  # Algorithm 1: fresh eps at every step
    noise = exploring("fle_indep", latent_corr=0.5).noise
    assert noise.eps.shape == (4, N, 3) and noise.corr == 0.5
    assert exploring("fle", latent_corr=0.5).noise.eps.shape == (4, 1, 3)  # one z_g for the team
    learner = exploring("fle", latent_hold=0)
    obs = np.random.default_rng(0).normal(size=(4, N, OBS)).astype(np.float32)
    first = learner.act(obs, explore=True)
    assert np.array_equal(first, learner.act(obs, explore=True))  # the held eps decides the sample
    assert not np.array_equal(first, learner.act(obs))  # a fresh one would not


# -- diagnostics in every run, fle inspect latent -----------------------------------------------
def tiny_run(root, algo, extra=()):
    out = root / algo
    rc = main(["train", "--env", "two_cars", "--agents", "2", "--algo", algo, "--steps", "200", "--out", str(out),
               *TINY, "--set", "eval_every=100", *extra])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("latent")
    return {algo: tiny_run(root, algo) for algo in ALGOS}


@pytest.mark.parametrize("algo", list(ALGOS))
def test_diagnostics_columns_in_metrics(runs, algo):
    with open(runs[algo] / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    latent = ["fle/z_spread", "fle/state_spread", "fle/saturation", "fle/mu_state_std"]
    assert all(r["explore/action_std"] != "" and float(r["explore/action_std"]) > 0 for r in rows)
    evals = [r for r in rows if r["eval/return_mean"] != ""]
    assert evals
    if ALGOS[algo].cls.has_latent:
        for r in evals:
            values = {k: float(r[k]) for k in latent}
            assert values["fle/z_spread"] > 0 and 0 <= values["fle/saturation"] <= 1
            assert all(math.isfinite(v) and v >= 0 for v in values.values())
    else:
        assert not any(k in rows[0] for k in latent)


class StubFLE:
    """A policy with known parts: a = alpha * z + beta * o[..., :A] (+ a fixed ``offset`` per
    agent), z ~ N(0, 1) one per sample, mu = o[:, 0, :2]; what `latent_diagnostics` must recover."""

    device = torch.device("cpu")

    def __init__(self, alpha=0.0, beta=0.0, offset=None, act_dim=2):
        self.alpha, self.beta, self.offset, self.act_dim = alpha, beta, offset, act_dim

    def policy(self, o, latent="sample"):
        z = torch.zeros(o.shape[0], 1, 1) if latent == "mean" else torch.randn(o.shape[0], 1, 1)
        a = self.alpha * z + self.beta * o[..., :self.act_dim]
        if self.offset is not None:
            a = a + torch.as_tensor(self.offset, dtype=torch.float32).view(1, -1, 1)
        return PolicyOut(a, mu=o[:, 0, :2])


def test_latent_diagnostics_recover_known_spreads():
    from fle.diagnostics import latent_diagnostics

    states = np.random.default_rng(3).normal(size=(16, 2, 4)).astype(np.float32)
    by_hand = {"state": 3.0 * states[..., :2].std(0, ddof=1).mean(), "mu": states[:, 0, :2].std(0, ddof=1).mean()}
    ignores_z = latent_diagnostics(StubFLE(alpha=0.0, beta=3.0), states)
    assert ignores_z["fle/z_spread"] == 0.0  # a decoder that ignores z_g has no spread over it
    assert ignores_z["fle/state_spread"] == pytest.approx(by_hand["state"], rel=1e-5)
    assert ignores_z["fle/mu_state_std"] == pytest.approx(by_hand["mu"], rel=1e-5)
    # z spread: alpha times the std of the same 64 draws per state, whatever the state part adds
    one = latent_diagnostics(StubFLE(alpha=1.0), states)["fle/z_spread"]
    assert 0.8 < one < 1.2  # the std of N(0, 1) over 64 draws, averaged over 16 states
    assert latent_diagnostics(StubFLE(alpha=0.5, beta=3.0), states)["fle/z_spread"] == pytest.approx(0.5 * one, rel=1e-5)
    assert latent_diagnostics(StubFLE(alpha=0.0, beta=0.0), states)["fle/state_spread"] == 0.0
    # saturation: the share of components beyond 0.99 (agent 0 at 0.995, agent 1 at 0.98)
    sat = latent_diagnostics(StubFLE(offset=[0.995, 0.98]), states)["fle/saturation"]
    assert sat == pytest.approx(0.5)
    # its own RNG stream: computing them leaves training's draws alone
    torch.manual_seed(0)
    expected = torch.rand(3)
    torch.manual_seed(0)
    latent_diagnostics(StubFLE(alpha=1.0), states)
    assert torch.equal(torch.rand(3), expected)


@pytest.mark.parametrize("algo", ["fle", "fle_indep"])
def test_fle_explores_by_what_the_sampled_latent_adds_to_the_action_at_its_mean(algo):
    """explore/action_std for FLE: the action collected is the policy at a sampled z_g, and the
    policy's own action (what exploration is measured against) is the policy at z_g = mu."""
    learner = make(algo)
    learner.start_exploring(4, np.random.default_rng(0))
    obs = np.random.default_rng(1).normal(size=(4, N, OBS)).astype(np.float32)
    o = torch.as_tensor(obs)
    with torch.no_grad():  # as `act` calls them
        torch.manual_seed(5)
        collected, own = learner.explore(o)
        at_mean = learner.policy(o, latent="mean").action
        torch.manual_seed(5)
        sampled = learner.policy(o).action  # the same eps draw: the action at that z_g
    np.testing.assert_allclose(own, at_mean.numpy(), atol=1e-6)
    np.testing.assert_allclose(collected, sampled.numpy(), atol=1e-6)
    assert np.abs(collected - own).max() > 1e-4  # the latent moves an untrained policy


def test_explore_std_of_maddpg_is_the_ou_noise_scale(runs):
    # OU with theta 0.15, sigma 0.2 from 0: its std grows toward 0.2 / sqrt(1 - 0.85^2) = 0.38
    with open(runs["maddpg"] / "metrics.csv") as fh:
        first = float(next(csv.DictReader(fh))["explore/action_std"])
    assert 0.15 < first < 0.4


def test_inspect_latent_prints_and_plots(runs, tmp_path, capsys):
    out = tmp_path / "lat"
    assert main(["inspect", "latent", str(runs["fle"]), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "z_spread" in text and "saturation" in text
    data = json.loads((out / "latent.json").read_text())
    assert data["env_steps"] == 200 and data["fle/z_spread"] > 0
    assert len(data["curves"]["fle/z_spread"]) == 2 and len(data["curves"]["explore/action_std"]) >= 2
    assert (out / "latent.png").stat().st_size > 0
    # the checkpoint's diagnostics are the last evaluation's: same probe states, same draws
    with open(runs["fle"] / "metrics.csv") as fh:
        last = list(csv.DictReader(fh))[-1]
    assert data["fle/z_spread"] == pytest.approx(float(last["fle/z_spread"]), rel=1e-5)


def bad_input(capsys, argv, message):
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and message in err, err


def test_inspect_latent_fails_cleanly(runs, tmp_path, capsys):
    bad_input(capsys, ["inspect", "latent", str(runs["maddpg"])], "is a maddpg run; latent needs an fle")
    bad_input(capsys, ["inspect", "latent", str(tmp_path / "nowhere")], "is not a folder")
    bad_input(capsys, ["inspect", "latent", str(tmp_path)], "not an fle run folder")


def test_new_settings_train_and_resume(tmp_path):
    extra = ["--set", "agent_updates=sequential", "--set", "others_actions=policy", "--set", "mi_coef=1",
             "--set", "latent_corr=0.9", "--set", "preact_l2=1e-3", "--set", "reward_norm_mode=buffer",
             "--set", "grad_clip_scope=per_agent", "--set", "share_local_latent=true"]
    whole = tiny_run(tmp_path / "whole", "fle", extra)
    part = tmp_path / "part" / "fle"
    assert main(["train", "--env", "two_cars", "--agents", "2", "--algo", "fle", "--steps", "100", "--out", str(part),
                 *TINY, "--set", "eval_every=100", *extra]) == 0
    assert main(["train", "--resume", str(part), "--steps", "200", "--no-progress"]) == 0
    rows = [list(csv.DictReader(open(p / "metrics.csv")))[-1] for p in (whole, part)]
    for k in ("loss/critic", "fle/latent_mse", "fle/z_spread", "explore/action_std"):
        assert rows[0][k] == rows[1][k], k


# -- the heatmap --------------------------------------------------------------------------------
def test_heatmap_panel_holds_every_sample():
    start = np.array([0.5, 0.5])
    nxt = np.array([[0.49, 0.5], [0.53, 0.47], [0.5, 0.515]])  # farther than the one-step reach
    lo, hi = panel_limits(start, nxt, 0.01)
    assert (nxt > lo).all() and (nxt < hi).all()
    lo, hi = panel_limits(start, np.array([[0.5, 0.5]]), 0.01)
    assert np.allclose(hi - lo, 0.02 * 1.04)


def test_heatmap_of_a_run_not_trained_on_the_didactic_scene(tmp_path, capsys):
    out = tmp_path / "ww"
    assert main(["train", "--env", "waterworld", "--agents", "2", "--algo", "fle", "--steps", "100", "--out",
                 str(out), *TINY, "--set", "env.max_steps=50"]) == 0
    capsys.readouterr()
    bad_input(capsys, ["inspect", "heatmap", str(out), "--samples", "20"], "not trained on the didactic scene")
    assert main(["inspect", "heatmap", str(out), "--samples", "20", "--any-scene"]) == 0
    text = capsys.readouterr().out
    assert "warning" in text and "never saw" in text
    assert "both agents head for the same target" in text and "the agents head for different targets" in text
    assert "split" not in text


def test_explore_action_std_is_the_std_over_steps_per_dimension_then_averaged():
    from fle.algos.exploration import ExploreStats

    stats = ExploreStats()
    assert math.isnan(stats.std())  # nothing collected yet
    rng = np.random.default_rng(0)
    added = [rng.normal(0.5, [[0.1], [0.3]], size=(3, 2, 1)) for _ in range(4)]  # [n_envs, N, act]
    for a in added:
        stats.add(a)
    every = np.concatenate(added)  # 12 rows
    assert stats.std() == pytest.approx(every.std(0).mean(), rel=1e-9)  # population std, per agent
    stats = ExploreStats()
    stats.add(np.full((2, 2, 1), 0.7))
    assert stats.std() == pytest.approx(0.0, abs=1e-7)  # a constant offset is no exploration


@pytest.mark.parametrize("algo,agent_updates", [(a, "joint") for a in ALGOS] +
                         [(a, "sequential") for a in ALGOS if a not in ("ps_ddpg", "ps_maddpg", "ps_fle")])
def test_log_columns_name_what_update_returns(algo, agent_updates):
    """metrics.csv's columns are the learner's log_columns(): every key update() returns is one,
    and every one is either such a key, the exploration size or a latent diagnostic."""
    from fle.algos.fle import LATENT_COLUMNS

    over = {"mi_coef": 1.0} if ALGOS[algo].cls.has_latent else {}
    learner = make(algo, agent_updates=agent_updates, **over)
    rows = N * B if agent_updates == "sequential" else B
    logs = learner.update(batch(rows=rows))
    columns = learner.log_columns()
    assert set(logs) <= set(columns)
    assert set(columns) - set(logs) <= {"explore/action_std", "explore/corr", *LATENT_COLUMNS}


def test_fle_collects_with_the_online_commander():
    learner = make("fle")
    learner.start_exploring(4, np.random.default_rng(0))
    obs = np.random.default_rng(1).normal(size=(4, N, OBS)).astype(np.float32)
    torch.manual_seed(7)
    first = learner.act(obs, explore=True)
    with torch.no_grad():
        learner.actor_target.commander.net.flat.add_(1.0)  # the target moves, the online does not
    torch.manual_seed(7)
    assert np.array_equal(first, learner.act(obs, explore=True))
    with torch.no_grad():
        learner.actor.commander.net.flat.add_(1.0)
    torch.manual_seed(7)
    assert not np.array_equal(first, learner.act(obs, explore=True))


def test_share_decoder_gives_the_team_one_decoder_told_apart_by_the_agent_index():
    from test_algos import ACT, N, OBS, batch, make

    learner = make("fle", share_decoder=True, latent_skip=0.5)
    dec = learner.actor.decoder
    assert dec.head.n_groups == dec.local.n_groups == dec.skip.n_groups == 1
    assert dec.local.weights[0].shape[1] == OBS + N + learner.cfg.latent_dim  # o_i, one-hot i, z_g
    b = batch()
    same = b.obs[:, :1].expand(-1, N, -1)
    z = torch.randn(b.obs.shape[0], 1, learner.cfg.latent_dim).expand(-1, N, -1)
    with torch.no_grad():
        out = dec(same, z)
    assert out.shape == (b.obs.shape[0], N, ACT) and not torch.allclose(out[:, 0], out[:, 1])
    for i in range(N):  # agent i's decoder alone is the shared one at index i
        torch.testing.assert_close(dec.agent_forward(i, same[:, i], z[:, i]), out[:, i])
    assert not build_config({"preset": "paper", "algo": "fle"}).share_decoder
    with pytest.raises(ConfigError, match="share_decoder"):
        build_config({"algo": "fle", "share_decoder": True, "agent_updates": "sequential"})
