"""The collection loop on a scripted environment: what the replay buffer receives, what
exploration each algorithm acts with, when updates happen, what is logged."""

import numpy as np
import pytest
import torch

import fle.training as training
from fle.config import build_config
from fle.envs.base import StepResult, VecEnv

E, N, OBS, ACT = 2, 2, 4, 2
TERM_EVERY, TRUNC_EVERY = 4, 3  # env 0 terminates every 4th step, env 1 is truncated every 3rd
BOTH_AT = 9                      # env 1 is also terminated at its 9th step: a termination wins


class ScriptedEnv(VecEnv):
    """Observations encode (global step, env, step in episode, agent); rewards are a known
    function of them; episode ends follow the script above, whatever the actions."""

    n_envs, n_agents, obs_dim, act_dim = E, N, OBS, ACT

    def __init__(self):
        self.t = 0
        self.k = np.zeros(E, int)  # steps taken in the current episode
        self.actions: list[np.ndarray] = []

    def observe(self):
        return np.array([[[self.t / 1000, e / 10, self.k[e] / 100, i / 10] for i in range(N)]
                         for e in range(E)], np.float32)

    def reset(self, seed=None):
        self.t, self.k[:] = 0, 0
        return self.observe()

    def step(self, actions):
        self.actions.append(np.array(actions, copy=True))
        self.t += 1
        self.k += 1
        reward = np.array([[0.1 * self.t + e + 0.01 * i for i in range(N)] for e in range(E)], np.float32)
        terminated = np.array([self.k[0] % TERM_EVERY == 0, self.k[1] == BOTH_AT])
        truncated = np.array([False, self.k[1] % TRUNC_EVERY == 0])
        final = -self.observe() - 1.0  # distinguishable from any reset observation
        self.k[terminated | truncated] = 0
        return StepResult(self.observe(), reward, terminated, truncated, final)


def make_loop(monkeypatch, algo, **over):
    settings = {"recipe": "text", "env": "turnplate", "agents": N, "algo": algo, "n_envs": E, "actor_hidden": [8],
                "critic_hidden": [8], "commander_hidden": [8], "local_latent_hidden": [4], "latent_dim": 3,
                "local_latent_dim": 3, "batch_size": 8, "buffer_size": 10_000, "learning_starts": 10**9,
                "seed": 3, **over}
    cfg = build_config(settings)
    env = ScriptedEnv()
    monkeypatch.setattr(training, "make_env", lambda *a, **k: env)
    loop = training.make_loop(cfg, torch.device("cpu"))
    return loop, env


def run(loop, env, iterations):
    """Iterate, recording the policy's own actions (without exploration; FLE at the z_g it
    samples, from the same torch RNG state) next to what the env received."""
    policy_actions = []
    learner = loop.learner
    real_act = learner.act

    def recording_act(obs, explore=False, **kwargs):
        if explore:
            state = torch.get_rng_state()
            policy_actions.append(np.array(real_act(obs), copy=True))
            torch.set_rng_state(state)
        return real_act(obs, explore=explore, **kwargs)

    learner.act = recording_act
    obs = env.reset()
    for _ in range(iterations):
        obs = loop.iterate(obs)
    del learner.act
    assert len(policy_actions) == iterations  # one collecting policy call per iteration, recorded
    return np.stack(policy_actions), np.stack(env.actions)


def script(steps):
    """Per env, per step: (terminated, truncated) as the env reports them."""
    k = np.zeros(E, int)
    flags = []
    for _ in range(steps):
        k += 1
        term = np.array([k[0] % TERM_EVERY == 0, k[1] == BOTH_AT])
        trunc = np.array([False, k[1] % TRUNC_EVERY == 0])
        flags.append((term, trunc))
        k[term | trunc] = 0
    return flags


@pytest.mark.parametrize("algo,time_limit", [("maddpg", "truncate"), ("fle", "truncate"), ("maddpg", "terminate")])
def test_buffer_receives_each_transition_with_its_own_flags(monkeypatch, algo, time_limit):
    loop, env = make_loop(monkeypatch, algo, time_limit=time_limit)
    steps = 60
    run(loop, env, steps)
    flags = script(steps)
    b = loop.buffer.sample(4000, np.random.default_rng(0))
    seen_term = seen_trunc = 0
    for obs, act, rew, next_obs, done in zip(b.obs.numpy(), b.act.numpy(), b.rew.numpy(), b.next_obs.numpy(),
                                             b.done.numpy()):
        t, e = int(round(obs[0, 0] * 1000)), int(round(obs[0, 1] * 10))
        term, trunc = flags[t][0][e], flags[t][1][e]
        # only a termination stops the bootstrap (Eq. 7), and a time limit with time_limit 'terminate'
        assert done == float(term or (trunc and time_limit == "terminate")), (t, e)
        assert np.array_equal(act, env.actions[t][e])  # the action the env actually received
        assert np.allclose(rew, [0.1 * (t + 1) + e + 0.01 * i for i in range(N)])
        if trunc and not done:  # bootstrap from the final observation, not the next episode's first
            assert np.allclose(next_obs, -obs_at(t + 1, e, flags) - 1.0)
            seen_trunc += 1
        elif not done:
            assert np.allclose(next_obs, obs_at(t + 1, e, flags))
        seen_term += int(term)
    assert seen_term > 0 and (seen_trunc > 0) == (time_limit == "truncate")


def obs_at(t, e, flags):
    """The observation of env e after t steps, before any reset at step t."""
    k = 0
    for s in range(t):
        k += 1
        if s < t - 1 and (flags[s][0][e] or flags[s][1][e]):
            k = 0
    return np.array([[t / 1000, e / 10, k / 100, i / 10] for i in range(N)], np.float32)


@pytest.mark.parametrize("algo", ["maddpg", "ps_ddpg"])
def test_baselines_act_with_ou_noise_reset_at_each_episode_end(monkeypatch, algo):
    loop, env = make_loop(monkeypatch, algo)
    steps = 400
    policy, sent = run(loop, env, steps)
    noise = sent - policy
    assert np.abs(sent).max() <= 1.0  # the noisy action is clipped to the action box, both ends
    assert (sent == -1.0).any() and (sent == 1.0).any()
    free = np.abs(sent) < 1.0  # unclipped entries, where the noise is exactly what was added
    assert np.abs(noise[free]).mean() > 0.05
    # one process per agent and action dimension: at one step they are independent
    flat = noise.reshape(noise.shape[0] * noise.shape[1], -1)
    both = free.reshape(flat.shape)[:, 0] & free.reshape(flat.shape)[:, -1]
    assert flat.shape[1] > 1 and abs(np.corrcoef(flat[both, 0], flat[both, -1])[0, 1]) < 0.2
    # OU noise: x_{t+1} = (1 - theta) x_t + sigma * eps. Within an episode consecutive noise is
    # correlated; across an episode end (the process reset) it is not.
    flags = script(steps)
    within, across = [], []
    for t in range(steps - 1):
        for e in range(E):
            ok = free[t, e] & free[t + 1, e]
            pairs = np.stack([noise[t, e][ok], noise[t + 1, e][ok]], 1)
            (across if flags[t][0][e] or flags[t][1][e] else within).append(pairs)
    within, across = np.concatenate(within), np.concatenate(across)
    assert np.corrcoef(within.T)[0, 1] > 0.6
    # ... with mean reversion 1 - theta: the least-squares slope of x_{t+1} on x_t
    slope = (within[:, 0] * within[:, 1]).sum() / (within[:, 0] ** 2).sum()
    assert abs(slope - (1 - loop.cfg.ou_theta)) < 0.06, slope
    assert abs(np.corrcoef(across.T)[0, 1]) < 0.2, "the noise was not reset at an episode end"
    # after a reset the first sample is sigma * N(0, 1): std sigma
    assert abs(across[:, 1].std() - loop.cfg.ou_sigma) < 0.04
    assert abs(across[:, 1].mean()) < 0.1  # from x = 0: the reset process starts at the origin


def test_annealed_ou_noise_is_white_at_theta_one_and_shrinks_linearly(monkeypatch):
    # BenchMARL's MADDPG exploration: sigma * N(0, 1), sigma from sigma_0 to 0.01 over a third of the
    # run (BenchMARL starts at 0.8; 0.3 here keeps clipping at the action box rare)
    steps = 600
    loop, env = make_loop(monkeypatch, "maddpg", steps=steps, ou_theta=1.0, ou_sigma=0.3, ou_sigma_end=0.01,
                          ou_anneal_steps=0)
    policy, sent = run(loop, env, steps // E)
    noise, free = sent - policy, np.abs(sent) < 1.0
    # no memory: consecutive draws are uncorrelated (OU at theta 1)
    ok = free[:-1] & free[1:]
    assert abs(np.corrcoef(noise[:-1][ok], noise[1:][ok])[0, 1]) < 0.1
    # sigma before iteration t: 0.3 + (0.01 - 0.3) * min(E t / (steps / 3), 1); each iteration is E env steps
    t = np.arange(steps // E)
    sigma = 0.3 + (0.01 - 0.3) * np.minimum(E * t / (steps // 3), 1.0)
    early, late = t < 20, t >= steps // (3 * E)
    scaled = noise / sigma[:, None, None, None]
    assert free[early].mean() > 0.98
    assert abs(scaled[early].std() - 1.0) < 0.12
    mid = np.abs(E * t - steps / 6) <= 30  # half way down the ramp: sigma about 0.155
    assert abs(scaled[mid].std() - 1.0) < 0.15
    assert abs(scaled[late].std() - 1.0) < 0.1  # sigma 0.01: nothing clipped
    assert np.abs(noise[late]).max() < 0.06
    # a checkpoint keeps the annealing's clock
    restored = loop.learner.make_noise(E, np.random.default_rng(0))
    restored.load_state_dict(loop.learner.noise.state_dict())
    assert restored.sigma == pytest.approx(0.01) and restored.steps == steps


def test_constant_ou_noise_without_sigma_end(monkeypatch):
    loop, env = make_loop(monkeypatch, "maddpg", steps=100)
    run(loop, env, 50)
    assert loop.learner.noise.sigma == loop.cfg.ou_sigma  # the paper's noise does not anneal


@pytest.mark.parametrize("algo", ["fle", "fle_indep"])
def test_fle_acts_without_action_noise(monkeypatch, algo):
    loop, env = make_loop(monkeypatch, algo)
    policy, sent = run(loop, env, 50)
    assert np.allclose(policy, sent, atol=1e-6)  # the decoders at the sampled z_g, nothing added
    assert policy.std(0).mean() > 0  # and yet it explores (through z_g)


def test_updates_follow_the_schedule(monkeypatch):
    loop, env = make_loop(monkeypatch, "maddpg", learning_starts=40, update_every=3, updates_per_round=2)
    iterations = 50
    run(loop, env, iterations)
    rounds = sum(1 for i in range(1, iterations + 1) if i * E >= 40 and i % 3 == 0)
    assert loop.c.updates == 2 * rounds and loop.c.env_steps == iterations * E


def test_logged_returns_episodes_and_reward_scale(monkeypatch):
    loop, env = make_loop(monkeypatch, "maddpg")
    steps = 40
    run(loop, env, steps)
    flags = script(steps)
    returns, acc, rewards = [], np.zeros(E), []
    for t in range(steps):
        r = np.array([[0.1 * (t + 1) + e + 0.01 * i for i in range(N)] for e in range(E)])
        rewards.append(r)
        acc += r.sum(1)  # the team's sum per episode
        for e in range(E):
            if flags[t][0][e] or flags[t][1][e]:
                returns.append(acc[e])
                acc[e] = 0.0
    row = loop.log_row(evaluate_now=False)
    assert row["episodes"] == len(returns)
    assert row["train/episode_return"] == pytest.approx(np.mean(returns), rel=1e-6)
    # the reward normaliser has seen every reward once (Sec. 4.2)
    assert loop.learner.reward_std.std == pytest.approx(np.std(np.stack(rewards)), rel=1e-4)


def test_progress_bar_says_why_it_shows_no_return():
    nan = float("nan")
    row = {"episodes": 0, "train/episode_return": nan, "eval/return_mean": nan}
    assert training.format_postfix(row) == "return: no episode finished yet"
    row = {"episodes": 3, "train/episode_return": nan, "eval/return_mean": -1.34}
    assert training.format_postfix(row) == "return: no episode finished since the last row, eval -1.3"
    row = {"episodes": 4, "train/episode_return": 2.04, "eval/return_mean": nan}
    assert training.format_postfix(row) == "return 2.0"
