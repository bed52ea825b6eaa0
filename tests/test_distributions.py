"""Tests of dylam_np/core/distributions.py: log_softmax and the categorical actor's distribution,
its sampling, and its gradients w.r.t. the logits (finite differences; torch where
installed)."""
import math
import re

import numpy as np
import pytest

from dylam_np.core.distributions import Categorical, log_softmax, sample_actions
from dylam_np.core.gradcheck import check_grads, numerical_grad

TORCH_TOL = 1e-10


def _softmax(logits):
    """Independent softmax, row by row, in the textbook form (moderate logits only)."""
    e = np.exp(logits)
    return e / e.sum(axis=1, keepdims=True)


# ---- values ---------------------------------------------------------------------------


def test_log_softmax_and_probs_match_the_textbook_softmax():
    logits = np.random.default_rng(0).normal(scale=2.0, size=(6, 5))
    np.testing.assert_allclose(log_softmax(logits), np.log(_softmax(logits)), rtol=0, atol=1e-14)
    dist = Categorical(logits)
    np.testing.assert_allclose(dist.probs, _softmax(logits), rtol=1e-14, atol=0)
    np.testing.assert_allclose(dist.probs.sum(axis=1), 1.0, rtol=0, atol=1e-15)


def test_log_softmax_is_stable_for_logits_near_1e4():
    logits = np.array([[1e4, 1e4 - 1.0, 1e4 - 3.0], [-1e4, 0.0, 1e4]])
    out = log_softmax(logits)
    assert np.all(np.isfinite(out))
    # row 1 is [0, -1, -3] shifted by 1e4; row 2: exp(-1e4) and exp(-2e4) underflow to 0
    z = math.log(1.0 + math.exp(-1.0) + math.exp(-3.0))
    np.testing.assert_allclose(out[0], [-z, -1.0 - z, -3.0 - z], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(out[1], [-2e4, -1e4, 0.0])
    dist = Categorical(logits)
    assert np.all(np.isfinite(dist.entropy()))
    np.testing.assert_allclose(dist.probs.sum(axis=1), 1.0, rtol=0, atol=1e-15)


def test_log_prob_is_the_log_of_the_chosen_probability():
    rng = np.random.default_rng(1)
    logits = rng.normal(size=(8, 4))
    actions = rng.integers(0, 4, size=8)
    expected = [math.log(_softmax(logits)[i, a]) for i, a in enumerate(actions)]
    np.testing.assert_allclose(Categorical(logits).log_prob(actions), expected,
                               rtol=1e-14, atol=1e-15)


def test_entropy_matches_minus_sum_p_log_p():
    logits = np.random.default_rng(2).normal(scale=3.0, size=(5, 6))
    p = _softmax(logits)
    expected = [-sum(pk * math.log(pk) for pk in row) for row in p]
    np.testing.assert_allclose(Categorical(logits).entropy(), expected, rtol=1e-13)


@pytest.mark.parametrize("offset", [0.0, 1e3, -1e3, 1e4])
@pytest.mark.parametrize("k", [1, 2, 5, 18])
def test_entropy_of_uniform_is_log_k(k, offset):
    H = Categorical(np.full((3, k), offset)).entropy()
    np.testing.assert_allclose(H, math.log(k), rtol=0, atol=1e-14)


def test_mode_is_the_most_probable_action():
    logits = np.array([[0.1, 2.0, -1.0], [5.0, 4.0, 3.0], [-1e3, -1e3 + 1e-9, -1e3 - 1.0]])
    np.testing.assert_array_equal(Categorical(logits).mode(), [1, 0, 1])


# ---- sampling -------------------------------------------------------------------------


def test_sample_frequencies_match_probs():
    """Pearson's chi-square over two interleaved distributions, 100k draws each; the bound
    18.47 is the 0.999 quantile of chi-square with 4 degrees of freedom."""
    rng = np.random.default_rng(3)
    rows = np.array([[0.3, -1.2, 2.0, 0.0, 0.7], [-2.0, 1.0, 1.0, -0.5, 0.0]])
    n = 100_000
    logits = np.tile(rows, (n, 1))  # row 2i is distribution 0, row 2i + 1 distribution 1
    actions = Categorical(logits).sample(rng)
    assert actions.shape == (2 * n,) and actions.min() >= 0 and actions.max() <= 4
    for j in range(2):
        counts = np.bincount(actions[j::2], minlength=5)
        expected = n * _softmax(rows)[j]
        chi2 = float(np.sum((counts - expected) ** 2 / expected))
        print(f"\ncategorical sampling, distribution {j}: chi-square {chi2:.2f} (df 4)")
        assert chi2 < 18.47


def test_sample_actions_draws_as_categorical_and_returns_its_log_probs():
    # the rollout's one-call sampler: the same actions from the same generator state, and
    # the same log-probabilities, bit for bit, over many draws of float32 logits
    logits = np.random.default_rng(4).normal(scale=2.0, size=(500, 4, 5)).astype(np.float32)
    rng_a, rng_b = np.random.default_rng(9), np.random.default_rng(9)
    for z in logits:
        dist = Categorical(z)
        actions, log_probs = sample_actions(z, rng_b)
        np.testing.assert_array_equal(actions, dist.sample(rng_a))
        np.testing.assert_array_equal(log_probs, dist.log_probs)
    bad = logits[0].copy()
    bad[2, 1] = np.nan  # unchecked by design: the row's log-probabilities say so
    with np.errstate(invalid="ignore"):
        _, log_probs = sample_actions(bad, rng_b)
    assert np.isfinite(log_probs[[0, 1, 3]]).all() and not np.isfinite(log_probs[2]).any()


def test_sample_of_a_near_deterministic_distribution():
    rng = np.random.default_rng(4)
    logits = np.array([[0.0, -1e3, -1e3], [-1e3, -1e3, 0.0], [-1e3, 0.0, -50.0]] * 2000)
    actions = Categorical(logits).sample(rng).reshape(-1, 3)
    assert np.all(actions == [0, 2, 1])  # p(other) <= e^-50


@pytest.mark.parametrize("bad", [[[0.0, float("nan")]], [[0.0, float("inf")]],
                                 [[float("-inf"), 0.0]]])
def test_non_finite_logits_raise(bad):
    with pytest.raises(ValueError, match="NaN or inf"):
        Categorical(np.array(bad))


@pytest.mark.parametrize("shape", [(3,), (2, 3, 4), ()])
def test_logits_of_the_wrong_ndim_raise(shape):
    with pytest.raises(ValueError, match=re.escape(str(shape))):
        Categorical(np.zeros(shape))


# ---- gradients w.r.t. the logits: finite differences --------------------------------------


LOGIT_CASES = {"moderate": (0.0, 1.0), "offset +1e3": (1e3, 1.0), "offset -1e3": (-1e3, 1.0),
               "spread 30": (0.0, 30.0)}
# Finite differences cannot resolve the "spread 30" case: probabilities of e^-60 make
# gradient entries of 1e-26 while |L| ~ 100 puts the stencil's rounding noise near 1e-10,
# far above the 1e-8 floor of the relative error. That regime is checked against torch
# and the closed forms in test_gradients_with_extreme_logits_are_finite_and_exact.
FD_CASES = ["moderate", "offset +1e3", "offset -1e3"]


def _logits(case, seed):
    offset, scale = LOGIT_CASES[case]
    return offset + scale * np.random.default_rng(seed).standard_normal((4, 5))


@pytest.mark.parametrize("case", FD_CASES)
def test_grad_log_prob_matches_finite_differences(case):
    logits = _logits(case, 10)
    rng = np.random.default_rng(11)
    actions = rng.integers(0, 5, size=4)
    G = rng.standard_normal(4)
    analytic = G[:, None] * Categorical(logits).grad_log_prob(actions)
    loss = lambda: float(np.sum(G * Categorical(logits).log_prob(actions)))
    check_grads(f"Categorical log_prob, logits {case}",
                [("logits", analytic, numerical_grad(loss, logits))])


@pytest.mark.parametrize("case", FD_CASES)
def test_grad_entropy_matches_finite_differences(case):
    logits = _logits(case, 12)
    G = np.random.default_rng(13).standard_normal(4)
    analytic = G[:, None] * Categorical(logits).grad_entropy()
    loss = lambda: float(np.sum(G * Categorical(logits).entropy()))
    check_grads(f"Categorical entropy, logits {case}",
                [("logits", analytic, numerical_grad(loss, logits))])


def test_gradients_with_extreme_logits_are_finite_and_exact():
    """Probabilities that underflow to 0 must give 0 * log p = 0, not NaN."""
    dist = Categorical(np.array([[1e3, -1e3, 0.0], [-1e4, 1e4, 1e4]]))
    g = dist.grad_log_prob(np.array([1, 0]))
    # d log p_a / d z_k = 1[k = a] - p_k, with p = [1, 0, 0] and [0, 1/2, 1/2]
    np.testing.assert_allclose(g, [[-1.0, 1.0, 0.0], [1.0, -0.5, -0.5]], rtol=0, atol=1e-15)
    h = dist.grad_entropy()
    # d H / d z_k = -p_k (log p_k + H): row 1 is 0 (H = 0); row 2 H = log 2, so 0 at the
    # halves and 0 at p = 0
    assert np.all(np.isfinite(h))
    np.testing.assert_allclose(h, np.zeros((2, 3)), rtol=0, atol=1e-15)
    np.testing.assert_allclose(dist.entropy(), [0.0, math.log(2.0)], rtol=0, atol=1e-15)


# ---- torch ---------------------------------------------------------------------------------


@pytest.mark.parametrize("case", list(LOGIT_CASES))
def test_categorical_matches_torch(case):
    torch = pytest.importorskip("torch")
    logits = _logits(case, 20)
    rng = np.random.default_rng(21)
    actions = rng.integers(0, 5, size=4)
    G = rng.standard_normal(4)
    dist = Categorical(logits)

    t_logits = torch.tensor(logits, requires_grad=True)
    t_dist = torch.distributions.Categorical(logits=t_logits)
    t_lp = t_dist.log_prob(torch.tensor(actions))
    (g_lp,) = torch.autograd.grad((torch.tensor(G) * t_lp).sum(), t_logits, retain_graph=True)
    t_h = t_dist.entropy()
    (g_h,) = torch.autograd.grad((torch.tensor(G) * t_h).sum(), t_logits)

    diffs = {
        "log_prob": np.max(np.abs(dist.log_prob(actions) - t_lp.detach().numpy())),
        "entropy": np.max(np.abs(dist.entropy() - t_h.detach().numpy())),
        "grad log_prob": np.max(np.abs(G[:, None] * dist.grad_log_prob(actions) - g_lp.numpy())),
        "grad entropy": np.max(np.abs(G[:, None] * dist.grad_entropy() - g_h.numpy())),
    }
    print(f"\ntorch Categorical, logits {case}: max abs diff {max(diffs.values()):.2e} "
          + ", ".join(f"{k} {v:.1e}" for k, v in diffs.items()))
    assert max(diffs.values()) <= TORCH_TOL, diffs
