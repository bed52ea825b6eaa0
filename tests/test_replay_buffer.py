"""Tests of DDPG's ReplayBuffer in dylam_np/core/buffers.py."""
import numpy as np
import pytest

from dylam_np.core.buffers import ReplayBuffer


def rows(ids, obs_dim=2, action_dim=1, n=3):
    """Transitions whose every field encodes the row id, so positions can be read back."""
    ids = np.asarray(ids, dtype=np.float64)
    return (np.repeat(ids[:, None], obs_dim, 1), np.repeat(-ids[:, None], action_dim, 1),
            np.repeat(ids[:, None] * 10, n, 1), np.repeat(ids[:, None] + 0.5, obs_dim, 1),
            ids.astype(int) % 2 == 1)


def test_float32_storage():
    buf = ReplayBuffer(10, 2, 1, 3)
    assert all(getattr(buf, f).dtype == np.float32 for f in ("obs", "action", "reward", "next_obs"))
    assert buf.terminated.dtype == bool
    assert buf.reward.shape == (10, 3)


def test_circular_overwrite_order():
    buf = ReplayBuffer(5, 2, 1, 3)
    for i in range(1, 8):  # ids 1..7, one at a time
        buf.add(*rows([i]))
    assert len(buf) == 5 and buf.ptr == 2
    # rows 6 and 7 overwrote the two oldest (1, 2); 3, 4, 5 stay where they were
    np.testing.assert_array_equal(buf.obs[:, 0], [6, 7, 3, 4, 5])
    np.testing.assert_array_equal(buf.action[:, 0], [-6, -7, -3, -4, -5])
    np.testing.assert_array_equal(buf.reward[:, 2], [60, 70, 30, 40, 50])
    np.testing.assert_array_equal(buf.next_obs[:, 1], [6.5, 7.5, 3.5, 4.5, 5.5])
    np.testing.assert_array_equal(buf.terminated, [False, True, True, False, True])


@pytest.mark.parametrize("chunks", [[3, 4], [7], [2, 9], [12]])
def test_batched_adds_equal_one_at_a_time(chunks):
    one = ReplayBuffer(5, 2, 1, 3)
    many = ReplayBuffer(5, 2, 1, 3)
    start = 1
    for size in chunks:
        ids = list(range(start, start + size))
        many.add(*rows(ids))
        for i in ids:
            one.add(*rows([i]))
        start += size
    for field in ReplayBuffer.FIELDS:
        np.testing.assert_array_equal(getattr(many, field), getattr(one, field))
    assert (many.ptr, many.size) == (one.ptr, one.size)


def test_sampling_sees_only_filled_rows():
    buf = ReplayBuffer(100, 2, 1, 3)
    buf.add(*rows(range(1, 11)))
    batch = buf.sample(5000, np.random.default_rng(0))
    ids = batch["obs"][:, 0]
    assert set(np.unique(ids)) == set(range(1, 11))  # never an empty (all-zero) row
    # the fields of one sampled row belong together
    np.testing.assert_array_equal(batch["action"][:, 0], -ids)
    np.testing.assert_array_equal(batch["reward"][:, 1], 10 * ids)
    np.testing.assert_array_equal(batch["next_obs"][:, 0], ids + 0.5)
    np.testing.assert_array_equal(batch["terminated"], ids % 2 == 1)
    counts = np.bincount(ids.astype(int))[1:]
    assert counts.min() > 400 and counts.max() < 600  # uniform: 500 each expected


def test_sample_dtypes_and_reproducibility():
    buf = ReplayBuffer(50, 2, 1, 3)
    buf.add(*rows(range(20)))
    a = buf.sample(8, np.random.default_rng(3))
    b = buf.sample(8, np.random.default_rng(3), dtype=np.float32)
    assert all(v.dtype == np.float64 for v in a.values())
    assert all(v.dtype == np.float32 for v in b.values())
    assert set(np.unique(a["terminated"])) <= {0.0, 1.0}
    for k in a:
        np.testing.assert_array_equal(a[k], b[k].astype(np.float64))


@pytest.mark.parametrize("n_added", [7, 23])  # partly filled, and wrapped around
def test_state_dict_round_trip(n_added):
    buf = ReplayBuffer(10, 2, 1, 3)
    buf.add(*rows(range(n_added)))
    fresh = ReplayBuffer(10, 2, 1, 3)
    fresh.load_state_dict(buf.state_dict())
    assert (fresh.ptr, fresh.size) == (buf.ptr, buf.size)
    a, b = buf.sample(64, np.random.default_rng(5)), fresh.sample(64, np.random.default_rng(5))
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    buf.add(*rows([100]))
    fresh.add(*rows([100]))
    np.testing.assert_array_equal(buf.obs, fresh.obs)


def test_rejects_bad_shapes_and_empty_sampling():
    buf = ReplayBuffer(10, 2, 1, 3)
    with pytest.raises(ValueError, match="empty"):
        buf.sample(4, np.random.default_rng(0))
    obs, action, reward, next_obs, term = rows([1, 2])
    with pytest.raises(ValueError, match="reward"):
        buf.add(obs, action, reward[:, :2], next_obs, term)
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(0, 2, 1, 3)
