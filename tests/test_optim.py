"""Tests of dylam_np/core/optim.py: Adam against its closed form and torch.optim.Adam, and
clipping by global norm against an independent norm and torch.nn.utils.clip_grad_norm_."""
import re

import numpy as np
import pytest

from dylam_np.core.nn import load_state, save_state
from dylam_np.core.optim import Adam, clip_grad_norm, global_norm

TORCH_TOL = 1e-10


def _norm(arrays):
    """The global norm, computed independently of the library."""
    return float(np.linalg.norm(np.concatenate([a.ravel() for a in arrays])))


# ---- Adam: the closed form -------------------------------------------------------------


def test_adam_first_three_steps_match_the_closed_form_with_a_changing_lr():
    b1, b2, eps = 0.8, 0.95, 1e-3  # not the defaults, so a hard-coded constant would show
    lrs = [0.1, 0.05, 0.2]  # lr changed between steps, as a schedule does
    p0 = np.array([0.5, -1.0, 2.0])
    q0 = np.array([[0.1, 0.2], [0.3, -0.4]])
    gp = [np.array([1.0, -2.0, 0.5]), np.array([0.5, 1.0, -0.25]), np.array([-1.0, 0.0, 3.0])]
    gq = [np.array([[0.2, -0.1], [0.0, 4.0]]), np.array([[1.0, 1.0], [-2.0, 0.5]]),
          np.array([[0.3, -0.3], [0.7, 0.0]])]

    p, q = p0.copy(), q0.copy()
    dp, dq = np.zeros_like(p), np.zeros_like(q)
    opt = Adam([p, q], [dp, dq], lr=lrs[0], betas=(b1, b2), eps=eps)
    got = []
    for t in range(3):
        dp[...], dq[...] = gp[t], gq[t]
        opt.lr = lrs[t]
        opt.step()
        got.append((p.copy(), q.copy()))

    for x0, g, k in ((p0, gp, 0), (q0, gq, 1)):
        # m_t = (1 - b1) sum_s b1^(t-s) g_s ; v_t = (1 - b2) sum_s b2^(t-s) g_s^2
        m1 = (1 - b1) * g[0]
        m2 = b1 * (1 - b1) * g[0] + (1 - b1) * g[1]
        m3 = b1**2 * (1 - b1) * g[0] + b1 * (1 - b1) * g[1] + (1 - b1) * g[2]
        v1 = (1 - b2) * g[0] ** 2
        v2 = b2 * (1 - b2) * g[0] ** 2 + (1 - b2) * g[1] ** 2
        v3 = b2**2 * (1 - b2) * g[0] ** 2 + b2 * (1 - b2) * g[1] ** 2 + (1 - b2) * g[2] ** 2
        # x_t = x_{t-1} - lr_t * (m_t / (1 - b1^t)) / (sqrt(v_t / (1 - b2^t)) + eps)
        x1 = x0 - lrs[0] * (m1 / (1 - b1)) / (np.sqrt(v1 / (1 - b2)) + eps)
        x2 = x1 - lrs[1] * (m2 / (1 - b1**2)) / (np.sqrt(v2 / (1 - b2**2)) + eps)
        x3 = x2 - lrs[2] * (m3 / (1 - b1**3)) / (np.sqrt(v3 / (1 - b2**3)) + eps)
        for t, expected in enumerate((x1, x2, x3)):
            np.testing.assert_allclose(got[t][k], expected, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(opt.m[k], m3, rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(opt.v[k], v3, rtol=1e-14, atol=1e-16)
    # the first step moves each entry by lr |g| / (|g| + eps): about lr, whatever |g|
    np.testing.assert_allclose(np.abs(got[0][0] - p0),
                               lrs[0] * np.abs(gp[0]) / (np.abs(gp[0]) + eps), rtol=1e-14)
    assert opt.t == 3


def _adam_problem(seed):
    """A small non-quadratic problem: gradient of sum(0.5 a x^2 - c x + sin(x))."""
    rng = np.random.default_rng(seed)
    shapes = [(3,), (2, 4)]
    x0 = [rng.standard_normal(s) for s in shapes]
    a = [rng.uniform(0.5, 2.0, s) for s in shapes]
    c = [rng.standard_normal(s) for s in shapes]
    return x0, a, c


def test_adam_state_dict_round_trip_continues_identically(tmp_path):
    x0, a, c = _adam_problem(0)
    xs = [x.copy() for x in x0]
    gs = [np.zeros_like(x) for x in xs]
    opt = Adam(xs, gs, lr=0.01, eps=1e-5)

    def fill(params, grads):
        for x, g, ai, ci in zip(params, grads, a, c):
            g[...] = ai * x - ci + np.cos(x)

    for _ in range(3):
        fill(xs, gs)
        opt.step()
    opt.lr = 0.003
    state = opt.state_dict()
    save_state(tmp_path / "adam.npz", {"optim": state})

    ys = [x.copy() for x in xs]
    hs = [np.zeros_like(x) for x in ys]
    restored = Adam(ys, hs, lr=1.0, eps=1e-5)
    restored.load_state_dict(load_state(tmp_path / "adam.npz")["optim"])
    assert restored.t == 3 and restored.lr == 0.003
    for _ in range(4):
        fill(xs, gs)
        opt.step()
        fill(ys, hs)
        restored.step()
        for x, y in zip(xs, ys):
            np.testing.assert_array_equal(y, x)
    # the state dict was a copy: the four later steps did not change it
    assert state["t"] == 3 and not np.array_equal(state["m"]["0"], opt.m[0])


@pytest.mark.parametrize("lr", [0.0, -1e-3, float("nan")])
def test_adam_rejects_non_positive_lr(lr):
    with pytest.raises(ValueError, match=re.escape(str(lr))):
        Adam([np.zeros(2)], [np.zeros(2)], lr=lr)


def test_adam_rejects_mismatched_lists_and_bad_betas_or_eps():
    with pytest.raises(ValueError, match="1 parameter arrays but 2"):
        Adam([np.zeros(2)], [np.zeros(2), np.zeros(2)])
    with pytest.raises(ValueError, match=re.escape("(0.9, 1.0)")):
        Adam([np.zeros(2)], [np.zeros(2)], betas=(0.9, 1.0))
    with pytest.raises(ValueError, match="0.0"):
        Adam([np.zeros(2)], [np.zeros(2)], eps=0.0)


# ---- clipping by global norm -------------------------------------------------------------


def _grads(seed, norm):
    rng = np.random.default_rng(seed)
    grads = [rng.standard_normal((3, 4)), rng.standard_normal(4), rng.standard_normal((2, 2, 2))]
    scale = norm / _norm(grads)
    return [g * scale for g in grads]


def test_global_norm_is_the_norm_of_all_entries():
    grads = _grads(1, 3.7)
    assert abs(global_norm(grads) - _norm(grads)) <= 1e-15 * _norm(grads)
    assert global_norm([np.array([3.0]), np.array([[4.0]])]) == 5.0


@pytest.mark.parametrize("norm,max_norm", [(7.3, 0.5), (0.51, 0.5), (1e3, 1.0)])
def test_clip_above_the_bound_meets_it_and_returns_the_pre_clip_norm(norm, max_norm):
    grads = _grads(2, norm)
    before = [g.copy() for g in grads]
    pre = _norm(before)
    returned = clip_grad_norm(grads, max_norm)
    assert abs(returned - pre) <= 1e-14 * pre
    assert abs(_norm(grads) - max_norm) <= 1e-12 * max_norm
    for g, b in zip(grads, before):  # same direction: every entry scaled by max_norm / norm
        np.testing.assert_allclose(g, b * (max_norm / pre), rtol=1e-14, atol=0)


@pytest.mark.parametrize("norm", [0.3, 0.0])
def test_clip_below_the_bound_leaves_gradients_exactly_unchanged(norm):
    grads = _grads(3, norm) if norm else [np.zeros(3), np.zeros((2, 2))]
    before = [g.copy() for g in grads]
    returned = clip_grad_norm(grads, 0.5)
    assert returned == pytest.approx(norm, rel=1e-14, abs=0)
    for g, b in zip(grads, before):
        np.testing.assert_array_equal(g, b)


def test_clip_at_exactly_the_bound_leaves_gradients_unchanged():
    grads = _grads(4, 2.0)
    before = [g.copy() for g in grads]
    clip_grad_norm(grads, global_norm(grads))
    for g, b in zip(grads, before):
        np.testing.assert_array_equal(g, b)


@pytest.mark.parametrize("max_norm", [0.0, -1.0, float("nan")])
def test_clip_rejects_non_positive_max_norm(max_norm):
    with pytest.raises(ValueError, match=re.escape(str(max_norm))):
        clip_grad_norm([np.ones(3)], max_norm)


# ---- torch ---------------------------------------------------------------------------------


def test_adam_matches_torch_adam():
    torch = pytest.importorskip("torch")
    x0, a, c = _adam_problem(5)
    lr, eps, betas = 1e-2, 1e-5, (0.9, 0.999)  # PPO's eps
    xs = [x.copy() for x in x0]
    gs = [np.zeros_like(x) for x in xs]
    opt = Adam(xs, gs, lr=lr, betas=betas, eps=eps)
    tx = [torch.tensor(x, requires_grad=True) for x in x0]
    topt = torch.optim.Adam(tx, lr=lr, betas=betas, eps=eps)
    ta, tc = [torch.tensor(v) for v in a], [torch.tensor(v) for v in c]
    worst = 0.0
    for step in range(12):
        if step == 6:  # anneal, as PPO does
            opt.lr = lr / 3
            topt.param_groups[0]["lr"] = lr / 3
        for x, g, ai, ci in zip(xs, gs, a, c):
            g[...] = ai * x - ci + np.cos(x)
        opt.step()
        topt.zero_grad()
        loss = sum((0.5 * ai * x**2 - ci * x + torch.sin(x)).sum()
                   for x, ai, ci in zip(tx, ta, tc))
        loss.backward()
        topt.step()
        for k, (x, t) in enumerate(zip(xs, tx)):
            worst = max(worst, float(np.max(np.abs(x - t.detach().numpy()))))
            state = topt.state[t]
            worst = max(worst, float(np.max(np.abs(opt.m[k] - state["exp_avg"].numpy()))),
                        float(np.max(np.abs(opt.v[k] - state["exp_avg_sq"].numpy()))))
    print(f"\ntorch Adam (12 steps, lr change at 6): max abs diff {worst:.2e}")
    assert worst <= TORCH_TOL
    assert np.max(np.abs(xs[0] - x0[0])) > 1e-2  # it did move


@pytest.mark.parametrize("norm,max_norm", [(7.3, 0.5), (0.3, 0.5), (40.0, 2.0)])
def test_clip_matches_torch_clip_grad_norm(norm, max_norm):
    """torch scales by max_norm / (norm + 1e-6), we by max_norm / norm exactly, so above
    the bound the two differ by the factor (norm + 1e-6) / norm, a relative 1e-6 / norm:
    we compare with that factor divided out (to 1e-12) and, directly, with a relative
    tolerance of 1.01e-6 / norm. Below the bound neither changes anything."""
    torch = pytest.importorskip("torch")
    grads = _grads(6, norm)
    params = []
    for g in grads:
        p = torch.zeros(g.shape, dtype=torch.float64, requires_grad=True)
        p.grad = torch.tensor(g)
        params.append(p)
    ours = [g.copy() for g in grads]
    returned = clip_grad_norm(ours, max_norm)
    t_returned = float(torch.nn.utils.clip_grad_norm_(params, max_norm))
    assert abs(returned - t_returned) <= 1e-12 * t_returned
    theirs = [p.grad.numpy() for p in params]
    factor = norm / (norm + 1e-6) if norm > max_norm else 1.0
    worst_raw = max(float(np.max(np.abs(o - t))) for o, t in zip(ours, theirs))
    for o, t in zip(ours, theirs):
        np.testing.assert_allclose(o * factor, t, rtol=1e-12, atol=0)
        np.testing.assert_allclose(o, t, rtol=1.01e-6 / norm, atol=0)
    print(f"\ntorch clip_grad_norm_ norm={norm} max={max_norm}: max abs diff {worst_raw:.2e} "
          f"(the 1e-6 of torch's denominator), {abs(returned - t_returned):.1e} in the norm")
