"""The rival weighting methods (``weighting/dwa.py``, ``weighting/lagrangian.py``) against hand computations, and what
every registered method must do (``weighting/registry.py``): a new method is one class, and
the tests at the bottom already run it."""
import math

import numpy as np
import pytest

from dylam_np.weighting import (METHODS, DynamicWeightAverage, LagrangianWeights,
                                UniformWeights, method, param_values)

R_MIN, R_MAX = [0.0, -1.0, 10.0], [1.0, 0.0, 20.0]


def _zeta(r):
    """Eq. 4.6 by hand, clipped to [0, 1], one component at a time."""
    return [min(1.0, max(0.0, (hi - x) / (hi - lo))) for x, lo, hi in zip(r, R_MIN, R_MAX)]


def _mean(rows):
    return [sum(col) / len(col) for col in zip(*rows)]


def test_uniform_is_one_over_n_whatever_happens():
    u = UniformWeights(4)
    u.add_episode([5.0, -3.0, 0.0, 1.0])
    assert u.update().tolist() == [0.25] * 4


def test_dwa_is_the_softmax_of_the_loss_ratios_of_its_two_last_windows():
    rng = np.random.default_rng(3)
    E, T = 3, 2.0
    dwa = DynamicWeightAverage(R_MIN, R_MAX, queue_len=E, temperature=T)
    episodes = [[rng.uniform(-0.5, 1.5), rng.uniform(-1.5, 0.5), rng.uniform(5, 25)]
                for _ in range(9)]
    for k, ep in enumerate(episodes):
        dwa.add_episode(ep)
        got = dwa.update()
        if k + 1 < 2 * E:
            assert got.tolist() == [1 / 3] * 3  # uniform until two windows are in
            continue
        earlier = _zeta(_mean(episodes[k + 1 - 2 * E:k + 1 - E]))
        recent = _zeta(_mean(episodes[k + 1 - E:k + 1]))
        w = [max(b, 1e-3) / max(a, 1e-3) / T for a, b in zip(earlier, recent)]
        expect = [math.exp(x) / sum(math.exp(y) for y in w) for x in w]
        np.testing.assert_allclose(got, expect, rtol=1e-13)


def test_dwa_gives_the_stalled_component_more_weight():
    """Component 0 improves (its inverse score halves), component 1 stalls: 1 gains."""
    dwa = DynamicWeightAverage([0.0, 0.0], [1.0, 1.0], queue_len=1, temperature=0.5)
    for ep in ([0.0, 0.5], [0.5, 0.5]):
        dwa.add_episode(ep)
    lam = dwa.update()
    expect1 = math.exp(2.0) / (math.exp(1.0) + math.exp(2.0))  # ratios 0.5 and 1, over T
    assert lam[1] == pytest.approx(expect1, rel=1e-14) and lam[1] > lam[0]


def test_lagrangian_multipliers_follow_projected_gradient_ascent():
    rng = np.random.default_rng(4)
    E, lr = 2, 0.3
    lag = LagrangianWeights(R_MIN, R_MAX, queue_len=E, lr=lr)
    mu = [1.0, 1.0, 1.0]
    episodes = [[rng.uniform(-0.5, 2.0), rng.uniform(-1.5, 1.0), rng.uniform(5, 30)]
                for _ in range(12)]
    for k, ep in enumerate(episodes):
        lag.add_episode(ep)
        got = lag.update()
        if k + 1 < E:
            assert got.tolist() == [1 / 3] * 3
            continue
        r = _mean(episodes[k + 1 - E:k + 1])
        mu = [max(0.0, m + lr * (hi - x) / (hi - lo)) for m, x, lo, hi in zip(mu, r, R_MIN, R_MAX)]
        total = sum(mu)
        expect = [m / total for m in mu] if total > 0 else [1 / 3] * 3
        np.testing.assert_allclose(got, expect, rtol=1e-13)
        np.testing.assert_allclose(lag.mu, mu, rtol=1e-13)


def test_lagrangian_drops_a_component_past_its_target_and_is_uniform_when_all_are():
    lag = LagrangianWeights([0.0, 0.0], [1.0, 1.0], queue_len=1, lr=1.0)
    lag.add_episode([3.0, 0.0])  # component 0 is 2 ranges past R_max: mu_0 = max(0, 1 - 2) = 0
    assert lag.update().tolist() == [0.0, 1.0]  # mu_1 = 1 + 1 = 2
    lag.add_episode([2.0, 3.0])  # both past (mu_1 = max(0, 2 - 2)): the weights uniform
    assert lag.update().tolist() == [0.5, 0.5]


@pytest.mark.parametrize("bad, message", [
    (dict(temperature=0.0), "temperature must be positive, got 0.0"),
    (dict(queue_len=0), "queue_len must be an integer >= 1, got 0"),
])
def test_dwa_refuses_bad_values(bad, message):
    with pytest.raises(ValueError, match=message):
        DynamicWeightAverage(R_MIN, R_MAX, **bad)


def test_a_method_s_parameters_are_checked_by_name_and_range():
    assert param_values("dwa") == {"temperature": 2.0}
    assert param_values("lagrangian", {"lr": 0.5}) == {"lr": 0.5}
    with pytest.raises(ValueError, match=r"dwa has no parameter 'lr' \(its parameters: "
                                         r"temperature\)"):
        param_values("dwa", {"lr": 1.0})
    with pytest.raises(ValueError, match=r"lagrangian's lr must be in \(0, 1e\+06\], got -1"):
        param_values("lagrangian", {"lr": -1.0})
    with pytest.raises(ValueError, match="unknown weighting 'nope'; choose one of"):
        method("nope")


# ------------------------------------------------------------- every registered method

def _config(name):
    return {"weighting": name, "ranges": [R_MIN, R_MAX], "weights": [0.2, 0.3, 0.5],
            "tau": 0.5, "queue_len": 2, "floor": 0.0, "reward_names": ["a", "b", "c"],
            "params": param_values(name)}


def _episodes(seed, k=15):
    rng = np.random.default_rng(seed)
    return rng.uniform([-0.5, -1.5, 5.0], [1.5, 0.5, 25.0], size=(k, 3))


@pytest.mark.parametrize("name", sorted(METHODS))
def test_every_method_declares_what_the_command_line_needs(name):
    cls = METHODS[name]
    assert cls.name == name and cls.about and cls.about == cls.about.strip()
    assert set(cls.options) <= {"ranges", "tau", "queue_len", "floor", "weights"}
    for key, (default, low, high) in cls.params.items():
        assert low < default <= high, (name, key)


@pytest.mark.parametrize("name", sorted(n for n in METHODS if METHODS[n].vector))
def test_every_method_s_weights_are_a_sub_distribution_and_resume_exactly(name):
    """Weights finite, in [0, 1], summing to at most 1; and a weighter restored from its
    ``state_dict`` halfway gives the same weights as the one that never stopped."""
    a = METHODS[name].from_config(_config(name))
    eps = _episodes(5)
    for ep in eps[:7]:
        a.add_episode(ep)
        a.update()
    b = METHODS[name].from_config(_config(name))
    b.load_state_dict(a.state_dict())
    for ep in eps[7:]:
        for w in (a, b):
            w.add_episode(ep)
        lam_a, lam_b = a.update(), b.update()
        assert lam_a.tolist() == lam_b.tolist()
        assert np.all(np.isfinite(lam_a)) and np.all(lam_a >= 0) and lam_a.sum() <= 1 + 1e-12


@pytest.mark.parametrize("name", sorted(n for n in METHODS if METHODS[n].vector))
def test_every_method_refuses_another_size_s_state(name):
    a = METHODS[name].from_config(_config(name))
    state = {k: np.append(v, 1.0) if np.ndim(v) == 1 else v for k, v in a.state_dict().items()}
    with pytest.raises(ValueError):
        a.load_state_dict(state)


@pytest.mark.parametrize("make", [
    lambda floor: DynamicWeightAverage(R_MIN, R_MAX, queue_len=2, temperature=0.7, floor=floor),
    lambda floor: LagrangianWeights(R_MIN, R_MAX, queue_len=2, lr=0.4, floor=floor)],
    ids=["dwa", "lagrangian"])
def test_a_rival_s_floor_lifts_its_weights_as_dylam_s_does(make):
    """With a floor f the rival's weights are ``(1 - N f) lam + f`` of its floorless weights
    (computed here by hand), every one at least f; the rule underneath is unchanged."""
    f = 0.05
    bare, floored = make(0.0), make(f)
    for ep in _episodes(11, 12):
        bare.add_episode(ep)
        floored.add_episode(ep)
        lam, got = bare.update(), floored.update()
        expect = [(1 - 3 * f) * x + f for x in lam.tolist()] if not np.allclose(lam, 1 / 3) \
            else [1 / 3] * 3
        np.testing.assert_allclose(got, expect, rtol=0, atol=1e-15)
        assert got.min() >= f - 1e-15
    with pytest.raises(ValueError, match=r"floor must be in \[0, 1/N\) = \[0, 0.3333\), got 0.4"):
        make(0.4)


# ---------------------------------------------------------------- what the library refuses

FULL = {"ranges": ([-1.0, 0.0], [0.0, 1.0]), "queue_len": 10, "tau": 0.9, "floor": 0.0,
        "weights": [0.5, 0.5], "reward_names": ["a", "b"], "params": {}}


@pytest.mark.parametrize("name", sorted(METHODS))
@pytest.mark.parametrize("key", ["ranges", "queue_len", "tau", "weights", "reward_names",
                                 "params", "floor"])
def test_from_config_names_a_missing_setting_instead_of_a_key_error(name, key):
    config = {k: v for k, v in FULL.items() if k != key}
    try:
        METHODS[name].from_config(config)
    except KeyError as e:  # pragma: no cover - what this test is against
        pytest.fail(f"{name}.from_config without {key!r}: KeyError {e}")
    except ValueError as e:
        assert f"--weighting {name}: the configuration has no {key!r}" in str(e)


def test_static_from_config_refuses_the_weights_the_command_line_refuses():
    import subprocess
    import sys
    for weights in ([0.0] * 10, [-0.1] + [0.2] * 9):
        proc = subprocess.run([sys.executable, "-m", "dylam_np.train", "lunar", "--dry-run",
                               "--weighting=static", "--weights=" + ",".join(map(str, weights))],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2
        cli = proc.stderr.strip().split("error: --weights: ", 1)[1]
        with pytest.raises(ValueError) as e:
            METHODS["static"].from_config(dict(FULL, weights=weights))
        assert str(e.value) == cli
    METHODS["static"].from_config(dict(FULL, weights=[0.0, 1.0]))  # one > 0 is enough
    assert METHODS["static"]([-1.0, 2.0]).weights.tolist() == [-1.0, 2.0]  # the class: any


@pytest.mark.parametrize("value", [True, False])
def test_param_values_takes_no_bool_for_a_number(value):
    with pytest.raises(ValueError, match=rf"^dwa's temperature must be in \(0, 1e\+06\], got "
                                         rf"{value}$"):
        param_values("dwa", {"temperature": value})
    assert param_values("dwa", {"temperature": 1}) == {"temperature": 1.0}
