"""Tests of dylam_np/core/agent.py's episode bookkeeping: ``EpisodeTracker`` against a plain
step-by-step summation written here, and the non-finite reward check of ``record_steps``."""
import numpy as np
import pytest

from dylam_np.core.agent import Agent, EpisodeTracker, NonFiniteError


def _episodes_by_hand(rewards, original, done):
    """Each env's episodes, summed one step at a time in Python floats (the reset step
    after a done adds nothing): (end step, env, train sums, original sum, length)."""
    T, K, N = rewards.shape
    out, sums, orig, length, skip = [], [[0.0] * N for _ in range(K)], [0.0] * K, [0] * K, [False] * K
    for t in range(T):
        for k in range(K):
            if skip[k]:  # Gymnasium's next-step autoreset: no transition
                skip[k] = False
                continue
            sums[k] = [s + float(r) for s, r in zip(sums[k], rewards[t, k])]
            orig[k] += float(original[t, k])
            length[k] += 1
            if done[t, k]:
                out.append((t, k, sums[k], orig[k], length[k]))
                sums[k], orig[k], length[k], skip[k] = [0.0] * N, 0.0, 0, True
    return out


def _valid(done):
    """The valid mask of next-step autoreset; clears ``done`` on reset steps (in place)."""
    valid = np.ones_like(done)
    for t in range(1, len(done)):
        valid[t] = ~done[t - 1]
        done[t] &= valid[t]
    return valid


@pytest.mark.parametrize("block", [1, 7, 60])
def test_tracker_sums_like_one_step_at_a_time_whatever_the_block(block):
    rng = np.random.default_rng(3)
    T, K, N = 60, 3, 4
    rewards = rng.normal(size=(T, K, N)) * 10.0 ** rng.integers(-3, 3, size=(T, K, N))
    original = rng.normal(size=(T, K))
    done = rng.random((T, K)) < 0.12
    done[5, :] = True  # every env at once, and again two steps later for env 0
    done[6, 0], done[7, 0] = False, True
    valid = _valid(done)
    rewards[~valid] = 0.0  # what Gymnasium returns on a reset step
    infos = [{"landed": np.arange(K) + t} for t in range(T)]
    tracker, got = EpisodeTracker(K, success_key="landed"), []
    for lo in range(0, T, block):
        hi = min(lo + block, T)
        got += tracker.add(rewards[lo:hi], valid[lo:hi], done[lo:hi] & valid[lo:hi],
                           np.arange(lo, hi) * 10, infos[lo:hi], original=original[lo:hi])
    want = _episodes_by_hand(rewards, original, done)
    assert len(got) == len(want) > 10
    for ep, (t, k, sums, orig, length) in zip(got, want):
        assert ep["step"] == 10 * t and ep["length"] == length
        assert ep["success"] == k + t  # the flag of its own env at its own final step
        np.testing.assert_array_equal(ep["train_returns"], sums)  # the same bits
        np.testing.assert_array_equal(ep["returns"], sums)
        assert ep["original_return"] == orig


def test_a_block_without_the_info_entries_of_the_first_adds_nothing_to_them():
    # a step where every env resets carries no step info (no original or vector reward)
    tracker = EpisodeTracker(2)
    ones = np.ones((1, 2, 3))
    tracker.add(ones, np.ones((1, 2), bool), np.array([[True, True]]), [2], [{}, {}],
                comps=ones[..., :2] * 2, original=np.full((1, 2), 5.0))
    tracker.add(np.zeros((1, 2, 3)), np.zeros((1, 2), bool), np.zeros((1, 2), bool), [2], [{}])
    (ep, _) = tracker.add(ones, np.ones((1, 2), bool), np.array([[True, True]]), [4], [{}],
                          comps=ones[..., :2] * 3, original=np.full((1, 2), 7.0))
    assert ep["length"] == 1 and ep["original_return"] == 7.0
    np.testing.assert_array_equal(ep["returns"], [3.0, 3.0])
    np.testing.assert_array_equal(ep["train_returns"], [1.0, 1.0, 1.0])


class _Weights:
    n = 2

    def __init__(self):
        self.queue = []

    def add_episode(self, returns):
        self.queue.append(returns)


class _Envs:
    num_envs = 2


def test_a_nan_reward_books_the_steps_before_it_and_names_env_and_component():
    agent = Agent(_Envs(), _Weights(), None, 0, None, None)
    T = 6
    rewards = np.ones((T, 2, 2))
    term = np.zeros((T, 2), bool)
    term[1, 1] = True  # env 1 ends at step 1, before the NaN
    rewards[4, 0, 1] = np.nan
    valid = _valid(term)
    with pytest.raises(NonFiniteError, match=r"component 1 is nan in sub-environment 0") as err:
        agent.record_steps(rewards, term, np.zeros_like(term), valid, [{}] * T)
    # steps 0-3 are booked: 2 + 2 + 1 (env 1's reset step) + 2 transitions
    assert agent.global_step == 7 == err.value.step
    assert [e["length"] for e in agent.pop_episodes()] == [2]
    assert len(agent.weighting.queue) == 1
