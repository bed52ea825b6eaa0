"""Tests of dylam_np/weighting/dylam.py: static weights and DyLam, Eqs. (4.5)-(4.7) with the
readings of docs/errata.md items 1-5 (EMA of the previous smoothed value, zeta clipped to [0, 1],
denominator ``sum_j (e^zeta_j - 1) + eps``, uniform weights until the queue is full).

The expected numbers are worked out by hand in the tests with ``math.exp``; the library's
own ``smooth_returns``, ``inverse_score`` and ``dynamic_weights`` are never used to
produce an expected value.
"""
import math
import re

import numpy as np
import pytest

from dylam_np.core.nn import load_state, save_state
from dylam_np.weighting import (AutoRangeDyLam, DyLam, StaticWeights, dynamic_weights, inverse_score,
                                smooth_returns)

EPS = 1e-4


def lam(zetas, eps=EPS):
    """Eq. (4.7) by hand: (e^zeta_i - 1) / (sum_j (e^zeta_j - 1) + eps)."""
    g = [math.exp(z) - 1.0 for z in zetas]
    s = sum(g) + eps
    return [gi / s for gi in g]


def clip01(z):
    return min(1.0, max(0.0, z))


def close(a, b, tol=1e-12):
    np.testing.assert_allclose(np.asarray(a, dtype=float), b, rtol=tol, atol=tol)


# ---- a worked example ---------------------------------------------------------------------


def test_dylam_worked_example_three_components():
    """r_min = [0, -1, 0], r_max = [1, 1, 10], E = 3, tau = 0.5."""
    d = DyLam([0.0, -1.0, 0.0], [1.0, 1.0, 10.0], queue_len=3, tau=0.5, eps=EPS)
    e1, e2, e3 = [0.2, 0.0, 2.0], [0.4, -0.5, 4.0], [0.6, 0.5, 6.0]
    e4, e5 = [1.6, 2.0, -3.0], [5.0, -12.0, 6.0]

    # 1-2: the queue holds fewer than E = 3 episodes: uniform 1/3, no r_bar yet
    assert d.weights.tolist() == [1 / 3] * 3
    d.add_episode(e1)
    close(d.update(), [1 / 3, 1 / 3, 1 / 3], 0)
    d.add_episode(e2)
    close(d.update(), [1 / 3, 1 / 3, 1 / 3], 0)
    assert d.r_bar is None

    # 3: first full queue: r_bar is the queue mean
    d.add_episode(e3)
    w3 = d.update()
    rbar3 = [(0.2 + 0.4 + 0.6) / 3, (0.0 - 0.5 + 0.5) / 3, (2.0 + 4.0 + 6.0) / 3]  # [0.4, 0, 4]
    close(d.r_bar, rbar3)
    zeta3 = [(1.0 - 0.4) / (1.0 - 0.0), (1.0 - 0.0) / (1.0 + 1.0), (10.0 - 4.0) / 10.0]
    assert zeta3 == pytest.approx([0.6, 0.5, 0.6], abs=1e-15)
    g = [math.exp(0.6) - 1, math.exp(0.5) - 1, math.exp(0.6) - 1]
    close(w3, [g[0] / (sum(g) + 1e-4), g[1] / (sum(g) + 1e-4), g[2] / (sum(g) + 1e-4)])
    assert sum(w3) < 1.0

    # 4: e1 drops out (queue [e2, e3, e4]); Eq. 4.5 on the previous *smoothed* value
    d.add_episode(e4)
    w4 = d.update()
    R4 = [(0.4 + 0.6 + 1.6) / 3, (-0.5 + 0.5 + 2.0) / 3, (4.0 + 6.0 - 3.0) / 3]
    rbar4 = [R4[0] + 0.5 * (0.4 - R4[0]), R4[1] + 0.5 * (0.0 - R4[1]),
             R4[2] + 0.5 * (4.0 - R4[2])]  # [0.63333, 0.33333, 3.16667]
    close(d.r_bar, rbar4)
    close(rbar4, [19 / 30, 1 / 3, 19 / 6])
    zeta4 = [(1.0 - rbar4[0]) / 1.0, (1.0 - rbar4[1]) / 2.0, (10.0 - rbar4[2]) / 10.0]
    close(w4, lam(zeta4))
    # had e1 stayed in the queue, R_0 would be (0.2 + 0.4 + 0.6 + 1.6) / 4 = 0.7, not 0.8667
    assert abs(d.r_bar[0] - (0.7 + 0.5 * (0.4 - 0.7))) > 0.05

    # 5: component 0 goes above R_max (zeta clipped to 0, weight 0) and component 1
    # below R_min (zeta clipped to 1)
    d.add_episode(e5)
    w5 = d.update()
    R5 = [(0.6 + 1.6 + 5.0) / 3, (0.5 + 2.0 - 12.0) / 3, (6.0 - 3.0 + 6.0) / 3]  # [2.4, -3.1667, 3]
    rbar5 = [R5[i] + 0.5 * (rbar4[i] - R5[i]) for i in range(3)]  # [1.5167, -1.4167, 3.0833]
    close(d.r_bar, rbar5)
    close(rbar5, [91 / 60, -17 / 12, 37 / 12])
    raw5 = [(1.0 - rbar5[0]) / 1.0, (1.0 - rbar5[1]) / 2.0, (10.0 - rbar5[2]) / 10.0]
    assert raw5[0] < 0.0 and raw5[1] > 1.0  # -0.517 and 1.208 before clipping
    zeta5 = [0.0, 1.0, raw5[2]]
    g5 = [0.0, math.e - 1.0, math.exp(raw5[2]) - 1.0]
    close(w5, [0.0, g5[1] / (g5[1] + g5[2] + 1e-4), g5[2] / (g5[1] + g5[2] + 1e-4)])
    close(w5, lam(zeta5))
    assert w5[0] == 0.0

    # 6: update without a new episode (DDPG updates once per gradient step): R is unchanged,
    # r_bar keeps moving towards it
    w6 = d.update()
    rbar6 = [R5[i] + 0.5 * (rbar5[i] - R5[i]) for i in range(3)]
    close(d.r_bar, rbar6)
    close(w6, lam([clip01((1.0 - rbar6[0]) / 1.0), clip01((1.0 - rbar6[1]) / 2.0),
                   clip01((10.0 - rbar6[2]) / 10.0)]))

    # history: one entry per update, each the weights of that call (copies)
    assert len(d.history) == 6
    close(d.history[0], [1 / 3] * 3, 0)
    close(d.history[1], [1 / 3] * 3, 0)
    for h, w in zip(d.history[2:], (lam(zeta3), lam(zeta4), lam(zeta5))):
        close(h, w)
    close(d.history[5], w6, 0)


def test_dylam_all_mastered_gives_zero_weights_and_queue_len_2_drops_the_oldest():
    d = DyLam([0.0, 0.0, 0.0], [1.0, 2.0, 3.0], queue_len=2, tau=0.9, eps=EPS)
    d.add_episode([1.5, 2.0, 4.0])
    close(d.update(), [1 / 3] * 3, 0)
    d.add_episode([2.5, 2.0, 3.0])
    w = d.update()
    # R = [2.0, 2.0, 3.5] >= R_max everywhere (component 1 exactly at it): every zeta is
    # 0, every e^zeta - 1 is 0, and the weights are 0 / (0 + eps) = 0
    close(d.r_bar, [2.0, 2.0, 3.5])
    assert w.tolist() == [0.0, 0.0, 0.0]

    d.add_episode([0.5, 0.0, 1.0])  # the queue is now [e2, e3]
    w = d.update()
    R = [(2.5 + 0.5) / 2, (2.0 + 0.0) / 2, (3.0 + 1.0) / 2]  # [1.5, 1.0, 2.0]
    rbar = [1.5 + 0.9 * (2.0 - 1.5), 1.0 + 0.9 * (2.0 - 1.0), 2.0 + 0.9 * (3.5 - 2.0)]
    close(R, [1.5, 1.0, 2.0])
    close(d.r_bar, rbar)  # [1.95, 1.9, 3.35]
    zeta1 = (2.0 - 1.9) / 2.0  # 0.05; components 0 and 2 are still above R_max
    g1 = math.exp(zeta1) - 1.0
    close(w, [0.0, g1 / (g1 + 1e-4), 0.0])
    assert 0.99 < w.sum() < 1.0  # the + eps makes the sum fall short of 1
    # with e1 still in the queue R_1 would have been 4/3, giving r_bar_1 = 1.9333
    assert abs(d.r_bar[1] - (4 / 3 + 0.9 * (2.0 - 4 / 3))) > 0.03


def test_dylam_tau_0_is_no_smoothing():
    d = DyLam([0.0, 0.0], [1.0, 1.0], queue_len=1, tau=0.0)
    for r in ([0.2, 0.9], [0.7, 0.1], [0.4, 0.4]):
        d.add_episode(r)
        w = d.update()
        close(d.r_bar, r, 0)
        close(w, lam([1.0 - r[0], 1.0 - r[1]]))


def test_dylam_weights_property_over_random_return_sequences():
    """Seeded random configurations and return sequences (far outside the ranges too),
    checked after every update against a reference written here and for the invariants:
    finite, in [0, 1], sum <= 1, and sum > 0 unless every zeta is 0."""
    rng = np.random.default_rng(0)
    n_updates = n_all_zero = n_some_clipped = 0
    for _ in range(300):
        n = int(rng.integers(1, 7))
        queue_len = int(rng.integers(1, 6))
        tau = 0.0 if rng.random() < 0.2 else float(rng.uniform(0.0, 0.999))
        r_min = rng.uniform(-5.0, 5.0, n)
        r_max = r_min + rng.uniform(0.05, 5.0, n)
        d = DyLam(r_min, r_max, queue_len=queue_len, tau=tau)
        queue, r_bar = [], None
        for _ in range(int(rng.integers(1, 40))):
            if rng.random() < 0.7:
                u = rng.uniform(-1.0, 2.0, n) if rng.random() < 0.8 else rng.uniform(1.0, 3.0, n)
                ret = r_min + (r_max - r_min) * u
                d.add_episode(ret)
                queue = (queue + [ret.tolist()])[-queue_len:]
            w = d.update()
            n_updates += 1
            assert w.shape == (n,) and np.all(np.isfinite(w))
            assert np.all(w >= 0.0) and np.all(w <= 1.0) and w.sum() <= 1.0
            if len(queue) < queue_len:
                assert w.tolist() == [1.0 / n] * n
                continue
            R = [sum(q[i] for q in queue) / queue_len for i in range(n)]
            r_bar = R if r_bar is None else [R[i] + tau * (r_bar[i] - R[i]) for i in range(n)]
            raw = [(r_max[i] - r_bar[i]) / (r_max[i] - r_min[i]) for i in range(n)]
            zeta = [clip01(z) for z in raw]
            close(w, lam(zeta), 1e-9)
            n_some_clipped += any(z < 0.0 or z > 1.0 for z in raw)
            if all(z == 0.0 for z in zeta):
                n_all_zero += 1
                assert w.sum() == 0.0
            else:
                assert w.sum() > 0.0
    assert n_updates > 3000 and n_all_zero > 10 and n_some_clipped > 100  # all regimes seen


# ---- the three equations as functions -----------------------------------------------------


def test_equation_functions_against_hand_values():
    close(smooth_returns(np.array([2.0, -1.0]), np.array([1.0, 3.0]), 0.25),
          [1.0 + 0.25 * (2.0 - 1.0), 3.0 + 0.25 * (-1.0 - 3.0)], 0)
    close(inverse_score(np.array([0.25, -2.0, 5.0]), np.array([0.0, -1.0, 0.0]),
                        np.array([1.0, 1.0, 4.0])), [0.75, 1.0, 0.0], 0)
    close(dynamic_weights(np.array([0.3, 0.9])), lam([0.3, 0.9]))
    assert dynamic_weights(np.zeros(4)).tolist() == [0.0] * 4


# ---- state, history, static weights ------------------------------------------------------


def _dylam():
    return DyLam([0.0, -1.0, 0.0], [1.0, 1.0, 10.0], queue_len=3, tau=0.7)


EPISODES = [[0.1, 0.2, 3.0], [0.5, -0.6, 9.0], [0.9, 0.0, 1.0], [0.3, 0.7, 12.0],
            [1.4, -0.2, 5.0], [0.2, 0.1, 0.5], [0.6, 0.9, 7.0], [0.8, -1.5, 2.0]]


@pytest.mark.parametrize("n_before", [2, 5])  # before and after the first full queue
def test_dylam_state_dict_round_trip_continues_identically(tmp_path, n_before):
    a = _dylam()
    for r in EPISODES[:n_before]:
        a.add_episode(r)
        a.update()
    save_state(tmp_path / "dylam.npz", {"weighting": a.state_dict()})
    b = _dylam()
    b.load_state_dict(load_state(tmp_path / "dylam.npz")["weighting"])
    assert (b.r_bar is None) == (n_before < 3)
    np.testing.assert_array_equal(b.weights, a.weights)
    for r in EPISODES[n_before:]:
        a.add_episode(r)
        b.add_episode(r)
        np.testing.assert_array_equal(b.update(), a.update())
        np.testing.assert_array_equal(b.r_bar, a.r_bar)


def test_dylam_history_records_every_update_and_can_be_off():
    d = _dylam()
    returned = []
    for r in EPISODES:
        d.add_episode(r)
        returned.append(d.update().copy())
    assert len(d.history) == len(EPISODES)
    for h, w in zip(d.history, returned):
        np.testing.assert_array_equal(h, w)
    assert d.history[-1] is not d.weights  # a copy, not a view of the live weights
    assert d.history[0].tolist() == [1 / 3] * 3  # not overwritten by later updates
    quiet = DyLam([0.0], [1.0], queue_len=1, keep_history=False)
    quiet.add_episode([0.5])
    quiet.update()
    assert quiet.history == []


def test_dylam_add_episode_copies_the_returns():
    d = DyLam([0.0, 0.0], [1.0, 1.0], queue_len=2, tau=0.0)
    ep_returns = np.zeros((2, 2))  # one accumulator per env, as a training loop keeps them
    ep_returns[0] = [0.9, 0.1]
    d.add_episode(ep_returns[0])
    ep_returns[0] = 0.0  # the env resets: its accumulator starts again from 0
    ep_returns[1] = [0.7, 0.3]
    d.add_episode(ep_returns[1])
    ep_returns[1] = 0.0
    d.update()
    close(d.r_bar, [0.8, 0.2])


def test_static_weights_are_returned_unchanged():
    lam0 = [0.5, 0.3, 0.2]
    s = StaticWeights(lam0)
    for r in EPISODES:
        s.add_episode(r)
        assert s.update().tolist() == lam0
    t = StaticWeights([1.0, 1.0, 1.0])
    t.load_state_dict(s.state_dict())
    assert t.update().tolist() == lam0
    with pytest.raises(ValueError, match=re.escape("[1.0, 2.0]")):
        s.add_episode([1.0, 2.0])


# ---- errors name the offending value -------------------------------------------------------


def test_ranges_of_different_lengths_raise():
    with pytest.raises(ValueError, match=re.escape(
            "r_min has 3 components ([0.0, 0.0, 0.0]) but r_max has 2 ([1.0, 1.0])")):
        DyLam([0.0, 0.0, 0.0], [1.0, 1.0])


@pytest.mark.parametrize("r_min,r_max,message", [
    ([0.0, 1.0, 0.0], [1.0, 1.0, 1.0],
     "component 1: r_max (1.0) must be greater than r_min (1.0)"),
    ([0.0, 0.0, 2.5], [1.0, 1.0, -0.5],
     "component 2: r_max (-0.5) must be greater than r_min (2.5)"),
])
def test_r_max_not_above_r_min_raises_naming_component_and_values(r_min, r_max, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        DyLam(r_min, r_max)


@pytest.mark.parametrize("returns", [[1.0, 2.0], [1.0, 2.0, 3.0, 4.0], [[1.0, 2.0, 3.0]]])
def test_returns_of_the_wrong_length_raise(returns):
    d = DyLam([0.0] * 3, [1.0] * 3)
    with pytest.raises(ValueError, match=re.escape(repr(returns))):
        d.add_episode(returns)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_returns_raise(bad):
    d = DyLam([0.0] * 3, [1.0] * 3)
    returns = [0.5, bad, 0.1]
    with pytest.raises(ValueError, match=re.escape(repr(returns))):
        d.add_episode(returns)
    assert len(d.queue) == 0


@pytest.mark.parametrize("tau", [1.0, -0.1, float("nan"), 1.5])
def test_tau_outside_0_1_raises(tau):
    with pytest.raises(ValueError, match=re.escape(f"got {tau!r}")):
        DyLam([0.0], [1.0], tau=tau)


@pytest.mark.parametrize("queue_len", [0, 2.5, -3])
def test_bad_queue_len_raises(queue_len):
    with pytest.raises(ValueError, match=re.escape(f"got {queue_len!r}")):
        DyLam([0.0], [1.0], queue_len=queue_len)


@pytest.mark.parametrize("name,kwargs", [
    ("r_min", {"r_min": [0.0, float("nan")], "r_max": [1.0, 1.0]}),
    ("r_max", {"r_min": [0.0, 0.0], "r_max": [1.0, float("inf")]}),
])
def test_non_finite_ranges_raise(name, kwargs):
    with pytest.raises(ValueError, match=f"{name} must be finite"):
        DyLam(**kwargs)


def test_static_weights_with_nan_raise():
    with pytest.raises(ValueError, match=re.escape("[0.5, nan]")):
        StaticWeights([0.5, float("nan")])


# ---- AutoRangeDyLam: ranges estimated from the run's own episodes ------------------------

def _hand_weights(r_bar, r_min, r_max, eps=1e-4):
    """Eqs. 4.6-4.7 by hand: zeta clipped to [0, 1], then (e^zeta - 1) / (sum + eps)."""
    zeta = [min(1.0, max(0.0, (hi - rb) / (hi - lo))) for rb, lo, hi in zip(r_bar, r_min, r_max)]
    g = [math.exp(z) - 1.0 for z in zeta]
    return np.array([x / (sum(g) + eps) for x in g])


def test_auto_ranges_probe_mean_high_quantile_ratchet_and_weights():
    rng = np.random.default_rng(5)
    probe, window, E = 20, 10, 4
    auto = AutoRangeDyLam(2, queue_len=E, tau=0.0, probe=probe, window=window, quantile=0.9)
    episodes = [rng.normal([0.0, 5.0], [1.0, 0.1]) + [0.05 * k, 0.0] for k in range(60)]
    revised = []
    for k, ep in enumerate(episodes):
        auto.add_episode(ep)
        lam = auto.update()
        revised += auto.pop_range_updates()
        if k + 1 < probe:  # uniform until the probe is over, though the queue is full
            np.testing.assert_array_equal(lam, [0.5, 0.5])
            assert revised == []
            continue
        seen = np.array(episodes[:k + 1])
        r_min = seen[:probe].mean(axis=0)
        # the ratchet: the highest 90% quantile of any window of the last 10 episodes so far
        highs = [np.quantile(seen[max(0, j - window + 1):j + 1], 0.9, axis=0)
                 for j in range(probe - 1, k + 1)]
        r_max = np.maximum(np.max(highs, axis=0), r_min + 1e-3)
        np.testing.assert_allclose(auto.r_min, r_min, rtol=1e-12)
        np.testing.assert_allclose(auto.r_max, r_max, rtol=1e-12)
        r_bar = seen[-E:].mean(axis=0)  # tau = 0: the queue mean
        np.testing.assert_allclose(lam, _hand_weights(r_bar, r_min, r_max), rtol=1e-12)
    # a record for the first estimate and for every rise of R_max, none otherwise
    assert 1 < len(revised) <= 60 - probe + 1
    np.testing.assert_allclose(revised[-1][1], auto.r_max, rtol=0)
    # component 1 hardly varies (sd 0.1): its width is the spread of its better episodes
    assert auto.r_max[1] - auto.r_min[1] < 0.5 < auto.r_max[0] - auto.r_min[0]


def test_auto_ranges_state_dict_round_trip_continues_identically(tmp_path):
    rng = np.random.default_rng(6)
    episodes = rng.normal(size=(50, 3))
    a = AutoRangeDyLam(3, queue_len=5, tau=0.9, probe=10, window=8)
    for ep in episodes[:25]:
        a.add_episode(ep)
        a.update()
    save_state(tmp_path / "w.npz", {"w": a.state_dict()})
    b = AutoRangeDyLam(3, queue_len=5, tau=0.9, probe=10, window=8)
    b.load_state_dict(load_state(tmp_path / "w.npz")["w"])
    for ep in episodes[25:]:
        for w in (a, b):
            w.add_episode(ep)
        np.testing.assert_array_equal(a.update(), b.update())
    np.testing.assert_array_equal(a.r_max, b.r_max)


@pytest.mark.parametrize("kwargs, message", [({"n": 0}, "n must be"), ({"probe": 0}, "probe"),
                                             ({"quantile": 1.5}, "quantile"),
                                             ({"min_width": 0.0}, "min_width")])
def test_auto_ranges_bad_arguments_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        AutoRangeDyLam(**dict({"n": 2}, **kwargs))


# ---- the weight floor (not in the thesis; docs/errata.md entry 37) -----------------------

def _floored(floor, returns):
    d = DyLam([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], queue_len=1, tau=0.0, floor=floor)
    d.add_episode(returns)
    return d.update()


def test_floor_mixes_eq_4_7_with_uniform_and_keeps_the_order():
    returns = [0.2, 0.5, 1.0]
    base = _hand_weights(returns, [0, 0, 0], [1, 1, 1])  # Eq. 4.7 by hand; the last is 0
    assert base[2] == 0.0
    np.testing.assert_allclose(_floored(0.0, returns), base, rtol=1e-12)  # floor 0: Eq. 4.7
    lam = _floored(0.1, returns)
    np.testing.assert_allclose(lam, 0.7 * base + 0.1, rtol=1e-12)
    assert lam.min() >= 0.1 and list(np.argsort(lam)) == list(np.argsort(base))
    np.testing.assert_allclose(_floored(0.1, [1.0, 1.0, 1.0]), [0.1, 0.1, 0.1])  # all mastered


@pytest.mark.parametrize("floor", [0.5, -0.1, float("nan")])
def test_floor_outside_0_to_1_over_n_raises(floor):
    with pytest.raises(ValueError, match="floor must be in"):
        DyLam([0.0, 0.0], [1.0, 1.0], floor=floor)
