"""The replay buffer returns exactly what was stored, across episode ends and wrap-around."""

import numpy as np
import pytest
import torch

from fle.buffer import ReplayBuffer

E, N, D, A = 2, 2, 3, 1


def stream(steps, ends):
    """Env e's observation at step t encodes (t, e); episodes end at steps in ``ends``
    (terminated if t is even, truncated if odd); final observations are -(t, e)."""
    for t in range(steps):
        obs = np.array([[[t, e, 0]] * N for e in range(E)], np.float32)
        act = np.full((E, N, A), t + 0.5, np.float32)
        rew = np.full((E, N), -t, np.float32)
        end = t in ends
        term = np.array([end and t % 2 == 0] * E)
        trunc = np.array([end and t % 2 == 1] * E)
        final = -(obs + 1)
        yield obs, act, rew, term, trunc, final


def expected(t, e, ends):
    """The next observation a correct buffer must return for slot (t, e)."""
    if t in ends and t % 2 == 1:
        return -(np.array([[t, e, 0]] * N, np.float32) + 1)
    return np.array([[t + 1, e, 0]] * N, np.float32)


@pytest.mark.parametrize("capacity", [40, 13])  # 13: wraps around several times
def test_sample_returns_stored_transitions(capacity):
    ends = {4, 7, 11, 15, 16}
    buf = ReplayBuffer(capacity, E, N, D, A)
    for item in stream(30, ends):
        buf.add(*item)
    rng = np.random.default_rng(0)
    b = buf.sample(500, rng)
    t = b.obs[:, 0, 0].numpy().astype(int)
    e = b.obs[:, 0, 1].numpy().astype(int)
    rows = buf.rows
    assert t.min() >= 30 - rows and t.max() <= 28  # only live rows, never the newest
    for k in range(500):
        assert np.allclose(b.act[k].numpy(), t[k] + 0.5) and np.allclose(b.rew[k].numpy(), -t[k])
        assert b.done[k].item() == float(t[k] in ends and t[k] % 2 == 0)
        if b.done[k] == 0:
            assert np.array_equal(b.next_obs[k].numpy(), expected(t[k], e[k], ends)), (t[k], e[k])
    assert set(np.unique(e)) == {0, 1}


def test_len_and_empty():
    buf = ReplayBuffer(10, E, N, D, A)
    with pytest.raises(ValueError):
        buf.sample(1, np.random.default_rng(0))
    items = list(stream(3, set()))
    buf.add(*items[0])
    assert len(buf) == 0  # the only row has no successor yet
    buf.add(*items[1])
    assert len(buf) == E


def test_state_dict_round_trip():
    buf = ReplayBuffer(20, E, N, D, A)
    for item in stream(25, {3, 9}):
        buf.add(*item)
    other = ReplayBuffer(20, E, N, D, A)
    other.load_state_dict(buf.state_dict())
    a = buf.sample(64, np.random.default_rng(3))
    b = other.sample(64, np.random.default_rng(3))
    for x, y in zip(a, b):
        assert np.array_equal(x.numpy(), y.numpy())


def test_memory_is_one_copy_plus_little():
    buf = ReplayBuffer(10_000, 4, 2, 33, 4)
    one_copy = 10_000 * (2 * 33 * 4 + 2 * 4 * 4 + 2 * 4 + 1)  # obs, act, reward, done
    assert buf.nbytes() / one_copy <= 1.05


def test_float16_storage_halves_observations():
    full = ReplayBuffer(1000, 1, 2, 10, 2)
    half = ReplayBuffer(1000, 1, 2, 10, 2, float16_obs=True)
    assert half.obs.nbytes * 2 == full.obs.nbytes


def test_many_short_truncated_episodes_across_wrap_around():
    # Episodes of 1-4 steps, most cut by a time limit, in a ring that wraps ~30 times: the side
    # table of final observations must keep growing until it holds every live truncation.
    envs, capacity, steps = 3, 150, 2000
    rng = np.random.default_rng(7)
    buf = ReplayBuffer(capacity, envs, N, D, A)
    left = rng.integers(1, 5, envs)
    ends = {}  # (t, e) -> "term" | "trunc"
    for t in range(steps):
        obs = np.array([[[t, e, 0]] * N for e in range(envs)], np.float32)
        left -= 1
        end = left == 0
        kind = rng.random(envs) < 0.8
        term, trunc = end & ~kind, end & kind
        for e in np.flatnonzero(end):
            ends[(t, e)] = "trunc" if trunc[e] else "term"
        left[end] = rng.integers(1, 5, end.sum())
        buf.add(obs, np.full((envs, N, A), t, np.float32), np.full((envs, N), t, np.float32), term, trunc,
                -(obs + 1))
    b = buf.sample(5000, np.random.default_rng(1))
    wrong = 0
    for obs, next_obs, done in zip(b.obs.numpy(), b.next_obs.numpy(), b.done.numpy()):
        t, e = int(obs[0, 0]), int(obs[0, 1])
        kind = ends.get((t, e))
        assert done == float(kind == "term")
        if kind == "term":
            continue
        want = -(obs + 1) if kind == "trunc" else np.array([[t + 1, e, 0]] * N, np.float32)
        wrong += not np.array_equal(next_obs, want)
    assert wrong == 0, f"{wrong} of 5000 sampled next observations are wrong"
    assert sum(k == "trunc" for (t, _), k in ends.items() if t >= steps - buf.rows) > 16


def test_a_restored_buffer_continues_like_the_original():
    # After a resume new truncations must not overwrite the restored side table's live entries.
    # (A ring large enough that every truncation stored before the restore is still live.)
    items = list(stream(60, {3, 5, 9, 13, 21, 27, 31, 35, 41, 45, 51, 55}))
    buf = ReplayBuffer(200, E, N, D, A)
    for item in items[:30]:
        buf.add(*item)
    other = ReplayBuffer(200, E, N, D, A)
    other.load_state_dict(buf.state_dict())
    for item in items[30:]:
        buf.add(*item)
        other.add(*item)
    a = buf.sample(256, np.random.default_rng(3))
    b = other.sample(256, np.random.default_rng(3))
    for x, y in zip(a, b):
        assert np.array_equal(x.numpy(), y.numpy())


def test_state_dict_holds_the_filled_rows_only_and_continues_exactly():
    buf = ReplayBuffer(200, E, N, D, A)  # 100 rows, 7 written
    items = list(stream(12, {2, 8}))
    for item in items[:7]:
        buf.add(*item)
    state = buf.state_dict()
    assert state["obs"].shape[0] == 7 and buf.filled_nbytes() < buf.nbytes() / 10
    other = ReplayBuffer(200, E, N, D, A)
    for item in stream(9, {4}):  # stale rows past the saved ones must not survive the load
        other.add(*item)
    other.load_state_dict(state)
    for k in ("obs", "act", "rew", "term", "trunc", "side_ref"):
        assert np.array_equal(getattr(buf, k), getattr(other, k)), k
    for item in items[7:]:  # both go on writing the same rows
        buf.add(*item)
        other.add(*item)
    for k in ("obs", "act", "rew", "term", "trunc", "side_ref"):
        assert np.array_equal(getattr(buf, k), getattr(other, k)), k
    a, b = buf.sample(64, np.random.default_rng(3)), other.sample(64, np.random.default_rng(3))
    for x, y in zip(a, b):
        assert np.array_equal(x.numpy(), y.numpy())
    with pytest.raises(ValueError, match="shape"):
        ReplayBuffer(200, E, N, D + 1, A).load_state_dict(state)


def test_restored_buffer_keeps_reward_moments_and_its_byte_count():
    # reward_norm_mode 'buffer' reads these per-agent moments; a resume rebuilds them from the rows.
    rng = np.random.default_rng(5)
    buf = ReplayBuffer(40, E, N, D, A)
    for item in stream(15, {3, 9}):
        obs, act, rew, term, trunc, final = item
        buf.add(obs, act, rng.normal(2.0, 3.0, rew.shape).astype(np.float32) * [1.0, 10.0], term, trunc, final)
    state = buf.state_dict()
    assert buf.filled_nbytes() == sum(v.numel() * v.element_size() for v in state.values() if hasattr(v, "numel"))
    other = ReplayBuffer(40, E, N, D, A)
    other.load_state_dict(state)
    for got, want in zip(other.reward_moments(), buf.reward_moments()):
        assert torch.allclose(got, want, rtol=1e-6)
    mean, std = buf.reward_moments()
    stored = buf.rew[:buf.size].reshape(-1, N).astype(np.float64)
    assert np.allclose(mean.numpy(), stored.mean(0), rtol=1e-5) and np.allclose(std.numpy(), stored.std(0), rtol=1e-4)


@pytest.mark.parametrize("bad", ["rows", "size"])
def test_load_refuses_a_state_whose_rows_do_not_match(bad):
    buf = ReplayBuffer(40, E, N, D, A)
    for item in stream(10, {3}):
        buf.add(*item)
    state = buf.state_dict()
    if bad == "rows":  # one ring shorter than the size it claims
        state["act"] = state["act"][:-1]
    else:  # more rows than the receiving buffer holds
        state = {k: (torch.cat([v] * 5) if hasattr(v, "numel") and k != "side_obs" else v) for k, v in state.items()}
        state["size"] = 50
    with pytest.raises(ValueError, match="replay buffer '.*' has shape"):  # our message, not numpy's
        ReplayBuffer(40, E, N, D, A).load_state_dict(state)


@pytest.mark.parametrize("capacity", [40, 13])  # 13: full before the end
def test_nbytes_at_foretells_what_a_checkpoint_will_hold(capacity):
    # `fle train` warns from nbytes_at(steps) that a run's buffer will not fit its checkpoints.
    buf = ReplayBuffer(capacity, E, N, D, A)
    for t, item in enumerate(stream(30, set()), start=1):
        buf.add(*item)
        for steps in (t * E - 1, t * E):  # a last iteration that is partly past the budget still runs
            assert buf.nbytes_at(steps) == buf.filled_nbytes() - buf.side_obs.nbytes
