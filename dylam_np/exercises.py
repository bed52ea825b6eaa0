"""Checkers for the notebooks' build-it-yourself exercises: yours against the project's code.

Each ``check_*`` takes the function (or, for DyLam, the class) a student wrote, runs it and
the reference implementation on the same seeded random inputs, a few shapes among them the
edge cases (one row, one component, a saturated tanh, logits of 1000, an episode that ends
mid-rollout), and returns ``"check_gae: passed on 7 random cases"``. On the first problem it
raises ``ExerciseError`` (an ``AssertionError``) whose one line names the case and what is
wrong: the type or shape (got vs expected), the first entry that differs (its index,
expected, got, abs and rel error, and how many entries differ), an input the function
changed, or the exception it raised (how: ``exercise_compare.py``). In a notebook::

    from dylam_np.exercises import check_gae
    check_gae(my_gae)

Each docstring says what the student writes. Plainly written solutions are in
``exercise_solutions.py``; ``REFERENCES`` maps each checker to the library code, wrapped to
the student's signature, that it compares with.
"""
import copy

import numpy as np

from . import theory
from .exercise_compare import (ExerciseError, call_checked, compare_outputs,  # noqa: F401
                               method_of, run_cases)
from .buffers import gae as _lib_gae
from .distributions import Categorical
from .nn import Linear, Tanh
from .ppo import clipped_surrogate as _lib_surrogate, weighted_advantage as _lib_weighted
from .weighting import DyLam, dynamic_weights, inverse_score, smooth_returns


# ---- references in the students' signatures --------------------------------------------

def _ref_linear_backward(x, W, grad_out):
    layer = Linear(*W.shape)
    layer.W, layer.dW = W, np.zeros_like(W)
    layer.forward(x)
    return layer.backward(grad_out), layer.dW, layer.db


def _ref_tanh_backward(x, grad_out):
    layer = Tanh()
    layer.forward(x)
    return layer.backward(grad_out)


def _ref_categorical(logits, actions):
    dist = Categorical(logits)
    return dist.log_prob(actions), dist.grad_log_prob(actions)


def _ref_gae(rewards, values, terminated, truncated, gamma, gae_lambda):
    return _lib_gae(rewards, values, terminated, truncated, np.ones_like(terminated), gamma,
                    gae_lambda)[0]


def _ref_q_values(P, R, gamma, pi):
    return theory.Q_pi(theory.FiniteMDP(P, R, np.full(len(P), 1.0 / len(P)), gamma), pi)


REFERENCES = {
    "check_linear_backward": _ref_linear_backward,
    "check_tanh_backward": _ref_tanh_backward,
    "check_categorical_log_prob_grad": _ref_categorical,
    "check_gae": _ref_gae,
    "check_clipped_surrogate": lambda new, old, rhat, c: _lib_surrogate(new, old, rhat, c)[:2],
    "check_smooth_returns": smooth_returns,
    "check_inverse_score": inverse_score,
    "check_dynamic_weights": dynamic_weights,
    "check_weighted_advantage": lambda adv, lam: _lib_weighted(adv, lam, "weighted"),
    "check_q_decomposition": _ref_q_values,
    "check_dylam_update": lambda *args: DyLam(*args, keep_history=False),
}


# ---- the checkers ------------------------------------------------------------------------

def _run(check, fn, cases, names):
    return run_cases(check, fn, cases, REFERENCES[check], names)


def check_linear_backward(fn, seed=0):
    """``fn(x, W, grad_out) -> (dx, dW, db)``: the backward pass of ``y = x W + b``.

    ``x[B, n_in]``, ``W[n_in, n_out]``, ``grad_out = dL/dy [B, n_out]``; returns
    ``dx = dL/dx [B, n_in]``, ``dW [n_in, n_out]``, ``db [n_out]`` (summed over the batch).
    """
    rng = np.random.default_rng(seed)
    shapes = [(4, 3, 2), (1, 1, 1), (5, 1, 3), (1, 4, 1), (3, 3, 3), (6, 5, 4)]
    cases = [(f"B={b}, n_in={i}, n_out={o}", {"x": rng.standard_normal((b, i)),
              "W": rng.standard_normal((i, o)), "grad_out": rng.standard_normal((b, o))})
             for b, i, o in shapes]
    return _run("check_linear_backward", fn, cases, ("dx", "dW", "db"))


def check_tanh_backward(fn, seed=0):
    """``fn(x, grad_out) -> grad_in``: ``dL/dx`` of ``y = tanh(x)``, element-wise.

    ``x`` and ``grad_out = dL/dy`` have any one shape; ``grad_in`` has it too.
    """
    rng = np.random.default_rng(seed)
    cases = [(f"shape {shape}{note}", {"x": scale * rng.standard_normal(shape),
                                       "grad_out": rng.standard_normal(shape)})
             for shape, scale, note in [((4, 3), 1.0, ""), ((1, 1), 1.0, ""), ((7,), 2.0, ""),
                                        ((2, 3, 4), 1.0, ""), ((2, 5), 20.0, ", saturated")]]
    cases.append(("x = 0", {"x": np.zeros((2, 3)), "grad_out": rng.standard_normal((2, 3))}))
    return _run("check_tanh_backward", fn, cases, ("grad_in",))


def check_categorical_log_prob_grad(fn, seed=0):
    """``fn(logits, actions) -> (log_prob, grad)`` for ``p = softmax(logits)`` row by row.

    ``logits[B, K]``, ``actions[B]`` integers in ``[0, K)``; returns ``log_prob[B] = log
    p[b, actions[b]]`` and ``grad[B, K] = d log_prob[b] / d logits[b, k] = 1[k = a] - p_k``.
    Must stay finite for logits of 1000 (subtract each row's max before ``exp``).
    """
    rng = np.random.default_rng(seed)
    cases = []
    for label, B, K, scale in [("B=5, K=4", 5, 4, 1.0), ("B=1, K=1: one action", 1, 1, 1.0),
                               ("B=3, K=2", 3, 2, 3.0), ("large logits, ~1000", 4, 3, 1000.0),
                               ("B=6, K=5", 6, 5, 0.5)]:
        cases.append((label, {"logits": scale * rng.standard_normal((B, K)),
                              "actions": rng.integers(0, K, B)}))
    cases.append(("equal logits", {"logits": np.full((3, 4), 2.0), "actions": np.array([0, 3, 1])}))
    return _run("check_categorical_log_prob_grad", fn, cases, ("log_prob", "grad"))


def check_gae(fn, seed=0):
    """``fn(rewards, values, terminated, truncated, gamma, gae_lambda) -> advantages``.

    Per-component GAE: ``rewards[T, K, N]``, ``values[T + 1, K, N]`` (the last row is
    ``V`` of the observation after the rollout), ``terminated``, ``truncated``: bool
    ``[T, K]``, shared by the N components. ``delta_t = r_t + gamma V_{t+1} (1 -
    terminated_t) - V_t``; ``A_t = delta_t + gamma gae_lambda A_{t+1}``, without the second
    term if the episode ended at ``t`` (terminated or truncated). Returns ``[T, K, N]``.
    """
    rng = np.random.default_rng(seed)
    cases = []
    for label, T, K, N, gamma, lam, p_end in [
            ("T=5, K=3, N=2, episodes end mid-rollout", 5, 3, 2, 0.99, 0.95, 0.0),
            ("T=1, K=1, N=1: one step", 1, 1, 1, 0.9, 0.95, 0.0),
            ("T=4, K=1, N=3, gae_lambda=1", 4, 1, 3, 0.9, 1.0, 0.0),
            ("T=3, K=2, N=1, gae_lambda=0", 3, 2, 1, 0.9, 0.0, 0.3),
            ("T=3, K=2, N=2, gamma=0", 3, 2, 2, 0.0, 0.95, 0.3),
            ("T=3, K=2, N=1, every step terminated", 3, 2, 1, 0.99, 0.95, 1.0),
            ("T=8, K=4, N=3", 8, 4, 3, 0.99, 0.95, 0.25)]:
        terminated, truncated = rng.random((T, K)) < p_end, rng.random((T, K)) < p_end / 2
        if label.startswith("T=5"):  # one of each way to end, and both at once
            terminated[1, 0] = truncated[2, 1] = terminated[3, 2] = truncated[3, 2] = True
        cases.append((label, {"rewards": rng.standard_normal((T, K, N)),
                              "values": rng.standard_normal((T + 1, K, N)),
                              "terminated": terminated, "truncated": truncated,
                              "gamma": gamma, "gae_lambda": lam}))
    return _run("check_gae", fn, cases, ("advantages",))


def check_clipped_surrogate(fn, seed=0):
    """``fn(new_log_prob, old_log_prob, rhat, clip_coef) -> (loss, grad)``, Eq. (4.13).

    All arrays ``[B]``. With ``r = exp(new_log_prob - old_log_prob)``, ``loss = mean(max(
    -rhat r, -rhat clip(r, 1 - clip_coef, 1 + clip_coef)))`` (a float: ``-L^CLIP``) and
    ``grad[B] = d loss / d new_log_prob`` (0 where the clip binds).
    """
    rng = np.random.default_rng(seed)
    cases = []
    for label, B, c in [("B=12, clip 0.2", 12, 0.2), ("B=1, clip 0.2", 1, 0.2),
                        ("B=6, clip 0.1", 6, 0.1), ("B=20, clip 0.3", 20, 0.3)]:
        # ratios below, inside and above [1 - c, 1 + c] (never within 0.01 of a bound),
        # each with positive and with negative advantages when B >= 6
        ratio = np.choose(np.arange(B) % 3, [rng.uniform(0.5, 0.99 - c, B),
                                             rng.uniform(1.01 - c, 0.99 + c, B),
                                             rng.uniform(1.01 + c, 1.6, B)])
        sign = np.where(np.arange(B) // 3 % 2, -1.0, 1.0)
        old = rng.normal(-1.0, 0.5, B)
        cases.append((label, {"new_log_prob": old + np.log(ratio), "old_log_prob": old,
                              "rhat": sign * rng.uniform(0.1, 2.0, B),
                              "clip_coef": c}))
    return _run("check_clipped_surrogate", fn, cases, ("loss", "grad"))


def check_smooth_returns(fn, seed=0):
    """``fn(r_bar_prev, r_t, tau) -> r_bar``, Eq. (4.5): ``Rbar_t = R_t + tau (Rbar_{t-1} - R_t)``.

    ``r_bar_prev`` and ``r_t`` are ``(N,)``, ``tau`` a float in [0, 1); returns ``(N,)``.
    """
    rng = np.random.default_rng(seed)
    cases = [(f"N={n}, tau={tau}", {"r_bar_prev": rng.normal(0, 10, n),
                                     "r_t": rng.normal(0, 10, n), "tau": tau})
             for n, tau in [(3, 0.995), (1, 0.0), (2, 0.9), (4, 0.3)]]
    same = rng.normal(0, 10, 3)
    cases.append(("N=3, r_bar_prev == r_t", {"r_bar_prev": same, "r_t": same.copy(), "tau": 0.8}))
    return _run("check_smooth_returns", fn, cases, ("r_bar",))


def check_inverse_score(fn, seed=0):
    """``fn(r_bar, r_min, r_max) -> zeta``, Eq. (4.6): ``(R_max - Rbar) / (R_max - R_min)``
    clipped to [0, 1]. All ``(N,)``, ``r_max > r_min``."""
    rng = np.random.default_rng(seed)
    cases = []
    for label, n, where in [("N=3, inside the ranges", 3, (0.05, 0.95)), ("N=1", 1, (0.0, 1.0)),
                            ("N=4, some below R_min, some above R_max", 4, (-0.5, 1.5)),
                            ("N=2, negative ranges", 2, (0.0, 1.0))]:
        r_min = rng.uniform(-300, -200, n) if "negative" in label else rng.uniform(-5, 5, n)
        r_max = r_min + rng.uniform(1, 100, n)
        r_bar = r_min + (r_max - r_min) * rng.uniform(*where, n)
        if n == 4:
            r_bar[0], r_bar[1] = r_min[0] - 3.0, r_max[1] + 3.0
        cases.append((label, {"r_bar": r_bar, "r_min": r_min, "r_max": r_max}))
    lo, hi = np.array([0.0, -1.0]), np.array([1.0, 2.0])
    cases.append(("N=2, exactly at R_min and at R_max", {"r_bar": np.array([0.0, 2.0]),
                                                          "r_min": lo, "r_max": hi}))
    return _run("check_inverse_score", fn, cases, ("zeta",))


def check_dynamic_weights(fn, seed=0):
    """``fn(zeta, eps) -> lam``, Eq. (4.7): ``(e^zeta_i - 1) / (sum_j (e^zeta_j - 1) + eps)``.

    ``zeta`` is ``(N,)`` in [0, 1] and ``eps`` a small positive float (the project's
    ``+ eps``, docs/errata.md); returns ``(N,)``.
    """
    rng = np.random.default_rng(seed)
    cases = [("N=3", rng.uniform(0, 1, 3), 1e-4), ("N=1", np.array([0.7]), 1e-4),
             ("N=3, every component mastered (zeta = 0)", np.zeros(3), 1e-4),
             ("N=4, one mastered", np.r_[0.0, rng.uniform(0, 1, 3)], 1e-4),
             ("N=2, nothing learned (zeta = 1)", np.ones(2), 1e-4),
             ("N=4, eps=0.1", rng.uniform(0, 1, 4), 0.1)]
    cases = [(label, {"zeta": z, "eps": eps}) for label, z, eps in cases]
    return _run("check_dynamic_weights", fn, cases, ("lam",))


def check_weighted_advantage(fn, seed=0):
    """``fn(advantages, lam) -> rhat``, Eq. (4.12) as PPO trains on it.

    ``advantages[B, N]``, ``lam[N]``; ``rhat = sum_i lam_i A_i`` (``[B]``), then normalised
    over the batch: ``(rhat - mean) / (std + 1e-8)``, with NumPy's ``std`` (ddof = 0).
    """
    rng = np.random.default_rng(seed)
    cases = [(f"B={b}, N={n}{note}", {"advantages": scale * rng.standard_normal((b, n)),
                                       "lam": rng.dirichlet(np.ones(n))})
             for b, n, scale, note in [(8, 3, 1.0, ""), (1, 1, 1.0, ": one row"),
                                       (5, 1, 2.0, ""), (16, 4, 100.0, ", large advantages")]]
    cases.append(("B=6, N=2, a zero weight", {"advantages": rng.standard_normal((6, 2)),
                                               "lam": np.array([0.0, 1.0])}))
    cases.append(("B=4, N=2, every row the same (std 0)",
                  {"advantages": np.tile([1.0, 2.0], (4, 1)), "lam": np.array([0.25, 0.75])}))
    return _run("check_weighted_advantage", fn, cases, ("rhat",))


def check_q_decomposition(fn, seed=0):
    """``fn(P, R, gamma, pi) -> Q``: policy evaluation per component (Eqs. 2.2, 2.3), and
    the decomposition it gives (Section 4.1): ``Q`` of ``sum_i lam_i r_i`` = ``sum_i lam_i Q_i``.

    ``P[S, A, S]`` transition probabilities, ``R[N, S, A, S]`` rewards, ``gamma < 1``,
    ``pi[S, A]``; returns ``Q[N, S, A]`` to 1e-7 relative (iterate to convergence, or solve
    the linear system). Each case also calls ``fn`` on the composed reward ``R'[1, S, A, S]``.
    """
    rng = np.random.default_rng(seed)
    cases = []
    for label, S, A, N, gamma, n_term in [("S=6, A=3, N=3, the summed reward", 6, 3, 3, 0.9, 0),
                                          ("S=1, A=1, N=1", 1, 1, 1, 0.9, 0),
                                          ("S=7, A=2, N=2, two terminal states", 7, 2, 2, 0.95, 2),
                                          ("S=4, A=3, N=2, gamma=0", 4, 3, 2, 0.0, 0),
                                          ("S=5, A=4, N=2, deterministic policy", 5, 4, 2, 0.8, 0)]:
        mdp = theory.random_mdp(rng, S, A, N, gamma, n_term)
        pi = rng.dirichlet(np.ones(A), size=S)
        if "deterministic" in label:
            pi = np.eye(A)[rng.integers(0, A, S)]
        lam = np.ones(N) if "summed" in label else rng.uniform(-1, 2, N)
        cases.append((f"{label}, lam={np.round(lam, 3).tolist()}", mdp, pi, lam))
    for k, (label, mdp, pi, lam) in enumerate(cases, 1):
        where = f"check_q_decomposition failed on case {k} of {len(cases)} ({label})"
        args = {"P": mdp.P.copy(), "R": mdp.R.copy(), "gamma": mdp.gamma, "pi": pi}
        Q = REFERENCES["check_q_decomposition"](*copy.deepcopy(list(args.values())))
        compare_outputs(where, ("Q",), Q, call_checked(where, fn, args), 1e-7, 1e-9)
        # the decomposition: Q of sum_i lam_i r_i is sum_i lam_i Q_i
        args["R"] = theory.compose_rewards(mdp, lam).R.copy()
        where += ", the composed reward sum_i lam_i r_i"
        compare_outputs(where, ("Q",), np.tensordot(lam, Q, axes=1)[None],
                        call_checked(where, fn, args), 1e-7, 1e-9)
    return f"check_q_decomposition: passed on {len(cases)} random cases"


def check_dylam_update(cls, seed=0):
    """``cls(r_min, r_max, queue_len, tau, eps)``: a DyLam of your own, Eqs. (4.5)-(4.7).

    ``obj.add_episode(returns)`` takes one episode's return ``(N,)`` into a queue of the last
    ``queue_len``; ``obj.update()`` returns the weights ``(N,)``: uniform, 1/N, until the
    queue is full, then from its mean ``R_t``: ``Rbar`` (Eq. 4.5; the first one is ``R_t``
    itself), ``zeta`` (4.6), ``lam`` (4.7). Compared after every ``update()`` with
    ``weighting.DyLam`` on streams of episodes, with 0 to 2 updates after each.
    """
    if not callable(cls):
        raise ExerciseError(f"check_dylam_update needs your class, got a {type(cls).__name__}")
    rng = np.random.default_rng(seed)
    cases = [("N=3, E=10, tau=0.995 as for Lunar Lander", 3, 10, 0.995, 1e-4, 60),
             ("N=1, E=1, tau=0: no smoothing", 1, 1, 0.0, 1e-4, 15),
             ("N=2, E=3, tau=0.5, eps=0.01", 2, 3, 0.5, 1e-2, 30),
             ("N=4, E=5, tau=0.9", 4, 5, 0.9, 1e-4, 40),
             ("N=3, E=4, tau=0.8, the caller reuses its returns array", 3, 4, 0.8, 1e-4, 25)]
    for k, (label, n, E, tau, eps, n_episodes) in enumerate(cases, 1):
        where = f"check_dylam_update failed on case {k} of {len(cases)} ({label})"
        r_min = rng.uniform(-5, 0, n)
        r_max = r_min + rng.uniform(1, 10, n)
        args = {"r_min": r_min, "r_max": r_max, "queue_len": E, "tau": tau, "eps": eps}
        ref = REFERENCES["check_dylam_update"](*copy.deepcopy(list(args.values())))
        obj = call_checked(where, cls, args)
        _drive_dylam(where, ref, obj, rng, r_min, r_max, n_episodes, 1.3, "reuses" in label)
    return f"check_dylam_update: passed on {len(cases)} random cases"


def _drive_dylam(where, ref, obj, rng, r_min, r_max, n_episodes, top, reuse=False):
    """Feed the library's DyLam ``ref`` and the student's ``obj`` the same stream of episodes,
    each component drifting noisily from near ``R_min`` to ``top`` of its range, with 0 to 2
    ``update()`` calls after each, and compare the weights after every update. With
    ``reuse`` every episode's returns come in the same array, overwritten (as a caller that
    reuses its buffer does)."""
    n = len(r_min)
    add, update = method_of(where, obj, "add_episode"), method_of(where, obj, "update")
    start, speed = rng.uniform(-0.3, 0.5, n), rng.uniform(0.5, 2.0, n)
    buffer, updates = np.zeros(n), 0
    for episode in range(n_episodes + 1):
        if episode:
            level = start + (top - start) * (episode / n_episodes) ** speed
            returns = r_min + (r_max - r_min) * (level + 0.2 * rng.standard_normal(n))
            if reuse:
                buffer[...] = returns
                returns = buffer
            ref.add_episode(returns.copy())
            call_checked(where + f", episode {episode}", add, {"returns": returns})
        for _ in range(1 if episode == 0 else rng.choice(3, p=[0.3, 0.55, 0.15])):
            updates += 1
            step = f"{where}, update {updates} after {episode} episode" + "s" * (episode != 1)
            compare_outputs(step, ("weights",), ref.update(), call_checked(step, update, {}))


# ---- ch1 exercises
# Chapter 1's exercises 1 and 2: the gradient of each skill at the uniform policy (why the
# hard skill learns slowly), and the grid of weight vectors a hand search must try.


def _ref_skill_gradient_norms(lengths, n_actions, gamma):
    mdp = theory.skills_mdp(lengths, n_actions, gamma)
    grad = theory.policy_gradient(mdp, np.zeros((mdp.n_states, mdp.n_actions)))
    return np.linalg.norm(grad.reshape(len(grad), -1), axis=1)


def _ref_simplex_grid(n, n_components):
    points = np.indices((n + 1,) * n_components).reshape(n_components, -1).T  # every k in 0..n
    return points[points.sum(axis=1) == n].astype(np.float64) / n


REFERENCES.update({
    "check_skill_gradient_norms": _ref_skill_gradient_norms,
    "check_simplex_grid": _ref_simplex_grid,
})


def check_skill_gradient_norms(fn, seed=0):
    """``fn(lengths, n_actions, gamma) -> norms``: ``|grad J_i|`` of each skill of
    ``theory.skills_mdp(lengths, n_actions, gamma)`` at the uniform policy (theta = 0), in
    closed form.

    ``lengths`` is a tuple of N chain lengths; returns ``(N,)``, compared with the norm of
    ``theory.policy_gradient`` (Eq. 2.8 summed exactly) to 1e-8 relative. With ``J_i = gamma^t_i
    prod_j pi(0 | s_ij)`` (``t_i = lengths[0] + ... + lengths[i] - 1``, the step of skill i's
    reward) and ``d log pi(0|s) / d theta[s, b] = 1[b = 0] - pi(b|s)``, only the L_i states of
    skill i's "on" track carry a gradient.
    """
    rng = np.random.default_rng(seed)
    cases = [("lengths (1, 5), 3 actions, gamma=0.99: the chapter's problem", (1, 5), 3, 0.99),
             ("lengths (1, 7), 3 actions, gamma=0.99: exercise 1", (1, 7), 3, 0.99),
             ("lengths (4,): one skill, 2 actions, gamma=0.9", (4,), 2, 0.9),
             ("lengths (2, 3, 6), 2 actions, gamma=0.9", (2, 3, 6), 2, 0.9),
             ("lengths (1, 3), gamma=0: only the first step counts", (1, 3), 3, 0.0),
             ("lengths (3, 1, 12), 4 actions, gamma=0.95: a tiny gradient", (3, 1, 12), 4, 0.95)]
    lengths = tuple(int(L) for L in rng.integers(1, 8, size=rng.integers(1, 4)))
    n_actions, gamma = int(rng.integers(2, 6)), round(float(rng.uniform(0.5, 0.999)), 3)
    cases.append((f"lengths {lengths}, {n_actions} actions, gamma={gamma}", lengths, n_actions,
                  gamma))
    cases = [(label, {"lengths": L, "n_actions": A, "gamma": g}) for label, L, A, g in cases]
    return run_cases("check_skill_gradient_norms", fn, cases,
                     REFERENCES["check_skill_gradient_norms"], ("norms",), atol=1e-14)


def _grid_points(weights, n):
    """The rows of ``weights`` as tuples of integers ``k`` (the weight ``k / n``)."""
    return [tuple(int(k) for k in row) for row in np.rint(np.asarray(weights) * n)]


def _as_weights(point, n):
    return "(" + ", ".join(f"{k / n:g}" for k in point) + ")"


def check_simplex_grid(fn, seed=0):
    """``fn(n, n_components) -> weights``: every weight vector of step ``1 / n`` on the simplex.

    Returns ``weights[M, n_components]``: each row has entries in ``{0, 1/n, ..., 1}`` that sum
    to 1, and every such vector is a row, once, in any order (the checker sorts the rows).
    Exercise 2 of Chapter 1 counts them: ``M`` is the number of runs a grid search needs.
    """
    rng = np.random.default_rng(seed)
    cases = [("n=20, N=3: exercise 2's triangle", 20, 3), ("n=1, N=1", 1, 1),
             ("n=4, N=2", 4, 2), ("n=1, N=4: the corners only", 1, 4), ("n=5, N=4", 5, 4)]
    n, N = int(rng.integers(2, 8)), int(rng.integers(2, 5))
    cases.append((f"n={n}, N={N}", n, N))
    for k, (label, n, N) in enumerate(cases, 1):
        where = f"check_simplex_grid failed on case {k} of {len(cases)} ({label})"
        expected = REFERENCES["check_simplex_grid"](n, N)
        got = call_checked(where, fn, {"n": n, "n_components": N})
        expected = expected[np.lexsort(np.rint(expected * n).T[::-1])]
        if (isinstance(got, np.ndarray) and got.ndim == 2 and got.shape[1] == N
                and got.dtype.kind in "fiu" and np.all(np.isfinite(got))):
            points, wanted = _grid_points(got, n), _grid_points(expected, n)
            missing = [p for p in wanted if p not in set(points)]
            extra = [p for p in points if p not in set(wanted)]
            twice = [p for p in wanted if points.count(p) > 1]
            problems = [f"{_as_weights(missing[0], n)} is missing"] if missing else []
            problems += [f"{_as_weights(extra[0], n)} is not a weight vector of step 1/{n}"
                         ] if extra else []
            problems += [f"{_as_weights(twice[0], n)} appears {points.count(twice[0])} times"
                         ] if twice else []
            if problems:
                count = (f"your grid has {len(got)} points, expected {len(expected)}; "
                         if len(got) != len(expected) else "")
                raise ExerciseError(f"{where}: {count}{' and '.join(problems)}")
            got = got[np.lexsort(np.rint(got * n).T[::-1])]
        compare_outputs(where, ("weights",), expected, got)
    return f"check_simplex_grid: passed on {len(cases)} random cases"


# ---- ch3 exercises
# Chapter 3's: Ng et al.'s shaping term F = gamma Phi(s') - Phi(s) (Section 2.7), and the
# greedy path that the chapter draws on the grid world.

def _shaping_cases(rng):
    grid = theory.grid_world_fig5(gamma=0.95)
    phi = theory.grid_potentials()
    door = np.zeros(grid.n_states)
    door[theory.grid_cells()[0].index((2, 0))] = 0.5
    return [("the grid world of Fig. 5, Phi = phi_X", grid, phi[:, 0]),
            ("the grid world with gamma=0.5, Phi = phi_X + phi_Y",
             theory.grid_world_fig5(gamma=0.5), phi.sum(axis=1)),
            ("the grid world, Phi = 0.5 at the door (2, 0), 0 elsewhere", grid, door),
            ("a random MDP, S=6, A=3, no terminal state",
             theory.random_mdp(rng, 6, 3, 1, 0.9), rng.standard_normal(6)),
            ("a random MDP, S=7, A=2, two terminal states where Phi != 0",
             theory.random_mdp(rng, 7, 2, 1, 0.8, n_terminal=2), rng.standard_normal(7)),
            ("S=1, A=1, gamma=0", theory.random_mdp(rng, 1, 1, 1, 0.0), rng.standard_normal(1))]


def _deterministic_mdp(rng, S, A, n_terminal):
    """A random MDP whose every action has one successor; the last ``n_terminal`` states end it."""
    P = np.eye(S)[rng.integers(0, S, (S, A))]
    terminal = np.arange(S) >= S - n_terminal
    P[terminal] = np.eye(S)[terminal][:, None, :]
    return theory.FiniteMDP(P, np.zeros((1, S, A, S)), np.eye(S)[0], 0.9,
                            terminal if n_terminal else None)


def _ref_greedy_path(mdp, Q, start, max_len):
    return np.array(theory.greedy_path(mdp, Q, start, max_len))


REFERENCES.update({
    "check_potential_shaping": theory.potential_shaping,
    "check_greedy_path": _ref_greedy_path,
})


def check_potential_shaping(fn, seed=0):
    """``fn(mdp, potential) -> F``: Ng et al.'s ``F[s, a, s'] = gamma Phi(s') - Phi(s)``.

    ``mdp`` is a ``theory.FiniteMDP`` (use ``mdp.gamma``, ``mdp.n_states``, ``mdp.n_actions``
    and ``mdp.terminal``, a boolean ``(S,)`` or None), ``potential`` is Phi ``(S,)``. Returns
    ``(S, A, S)``, with ``F = 0`` out of a terminal state (it is absorbing and earns nothing);
    compared with ``theory.potential_shaping``.
    """
    cases = [(label, {"mdp": mdp, "potential": potential})
             for label, mdp, potential in _shaping_cases(np.random.default_rng(seed))]
    return _run("check_potential_shaping", fn, cases, ("F",))


def _compare_path(where, expected, got, mdp, max_len):
    """ExerciseError unless path ``got`` is ``expected``: its first wrong state, or its length."""
    if not isinstance(got, (list, tuple, np.ndarray)):
        raise ExerciseError(f"{where}: path is a {type(got).__name__}, expected a list of states")
    path = np.asarray(got)
    if path.ndim != 1 or (path.size and path.dtype.kind not in "iuf"):
        raise ExerciseError(f"{where}: path should be a flat list of state numbers, got an array "
                            f"of shape {path.shape} holding {path.dtype}")
    n = min(len(path), len(expected))
    compare_outputs(where, ("path",), expected[:n], path[:n])
    if len(path) != len(expected):
        end = ("a terminal state" if mdp.terminal is not None and mdp.terminal[int(expected[-1])]
               else f"max_len = {max_len}")
        moves = f"{len(expected) - 1} move" + "s" * (len(expected) != 2)
        if len(path) > len(expected):
            raise ExerciseError(f"{where}: your path has {len(path)} states, expected "
                                f"{len(expected)}: it should stop at state {int(expected[-1])} "
                                f"after {moves} ({end})")
        stop = (f"stops after {len(path) - 1} move" + "s" * (len(path) != 2)
                + f", at state {int(path[-1])}") if len(path) else "is empty"
        raise ExerciseError(f"{where}: your path {stop}; expected {moves}, to state "
                            f"{int(expected[-1])} ({end})")


def check_greedy_path(fn, seed=0):
    """``fn(mdp, Q, start, max_len) -> path``: the states the greedy policy visits from ``start``.

    ``Q[S, A]``; in state s take ``argmax_a Q(s, a)`` (``np.argmax``: the first among ties), go
    to its successor ``argmax_s' mdp.P[s, a, s']`` (the MDPs are deterministic), and stop on
    entering a terminal state (``mdp.terminal``, or None: no terminal state) or after
    ``max_len`` moves. Returns the states, ``start`` first (a list or an integer array); a move
    into a wall stays put and still counts. Compared with ``theory.greedy_path``.
    """
    rng = np.random.default_rng(seed)
    grid = theory.grid_world_fig5(gamma=0.95)
    _, start, goal = theory.grid_cells()
    _, Q_star = theory.value_iteration(grid, lam=[1.0, 1.0])
    S, A = grid.n_states, grid.n_actions
    other = _deterministic_mdp(rng, 9, 3, n_terminal=2)
    loop = _deterministic_mdp(rng, 6, 2, n_terminal=0)
    cases = [("the grid world, Q* of r_X + r_Y: to the goal in 8 moves", grid, Q_star, start, 12),
             ("the grid world, a random Q", grid, rng.standard_normal((S, A)), start, 12),
             ("the grid world, Q = 0: every tie goes to action 0 (up), into the top wall", grid,
              np.zeros((S, A)), start, 10),
             ("the grid world, starting in the goal", grid, Q_star, goal, 12),
             ("the grid world, max_len = 0", grid, Q_star, start, 0),
             ("a random deterministic MDP, 9 states, two terminal", other,
              rng.standard_normal((9, 3)), int(rng.integers(0, 7)), 15),
             ("a random deterministic MDP without terminal states: max_len moves", loop,
              rng.standard_normal((6, 2)), 0, 7)]
    for k, (label, mdp, Q, s0, max_len) in enumerate(cases, 1):
        where = f"check_greedy_path failed on case {k} of {len(cases)} ({label})"
        args = {"mdp": mdp, "Q": Q, "start": s0, "max_len": max_len}
        expected = REFERENCES["check_greedy_path"](*copy.deepcopy(list(args.values())))
        _compare_path(where, expected, call_checked(where, fn, args), mdp, max_len)
    return f"check_greedy_path: passed on {len(cases)} random cases"


# ---- ch7 exercises
# The statistics of Chapter 7 (Agarwal et al., NeurIPS 2021), written by the student and
# compared with dylam_np.stats: the interquartile mean, its stratified bootstrap interval and
# the probability of improvement.
from . import stats as _stats  # noqa: E402

REFERENCES.update({
    "check_iqm": lambda scores: _stats.iqm(scores),
    "check_iqm_bootstrap_ci": lambda scores, reps, confidence, seed: _stats.stratified_bootstrap_ci(
        scores, _stats.iqm, reps, confidence, seed),
    "check_probability_of_improvement": lambda x, y: _stats.probability_of_improvement(
        x[:, None], y[:, None]),
})


def check_iqm(fn, seed=0):
    """``fn(scores) -> iqm``: the interquartile mean of a 1-D array of runs' scores.

    Sort the ``n`` scores, drop ``int(0.25 n)`` of them at each end (none for ``n < 4``: no
    fractional weights at the cuts), and return the mean of the rest (``stats.iqm``).
    """
    rng = np.random.default_rng(seed)
    failed = rng.normal(225.0, 7.0, 10)
    failed[rng.integers(10)] = 60.0  # one failed seed, as in Chapter 7's made-up arm A
    cases = [("10 runs, one failed seed", failed)]
    for n in (1, 2, 3, 4, 5, 7, 8, 11):
        cases.append((f"{n} run{'s' * (n > 1)}, cut {int(0.25 * n)} at each end",
                      rng.normal(0.0, 50.0, n)))
    cases.append(("12 goal scores with ties", rng.integers(-2, 3, 12) / 2.0))
    wild = rng.normal(0.0, 1.0, 9)
    wild[[1, 6]] = -1e6, 1e6  # an outlier at each end, neither at the end of the array
    cases.append(("9 runs, an outlier at each end", wild))
    cases.append(("100 runs", rng.standard_normal(100)))
    cases = [(label, {"scores": scores}) for label, scores in cases]
    return run_cases("check_iqm", fn, cases, REFERENCES["check_iqm"], ("iqm",))


def _pooled_bootstrap_iqm(scores, reps, confidence, seed):
    """The non-stratified version of ``stratified_bootstrap_ci``'s IQM interval: resampling
    all runs of all tasks pooled (what a student without the strata computes), to name it."""
    runs = np.concatenate([np.asarray(v, dtype=np.float64) for v in scores.values()])
    idx = np.random.default_rng(seed).integers(0, runs.size, size=(reps, runs.size))
    replicates = [_stats.iqm(runs[row]) for row in idx]
    alpha = (1.0 - confidence) / 2.0
    return (_stats.iqm(runs), *np.quantile(replicates, [alpha, 1.0 - alpha]))


def _bootstrap_hint(message, args, got):
    """What a wrong interval most likely means, to add to the checker's message: the runs
    resampled pooled rather than within each task, or the replicates drawn or cut otherwise."""
    if len(args["scores"]) > 1:  # with one task, pooled and stratified are the same draws
        try:
            compare_outputs("", ("iqm", "low", "high"),
                            _pooled_bootstrap_iqm(**copy.deepcopy(args)), got)
            return (" (your replicates resample all tasks' runs pooled, so a replicate can miss "
                    "a task: resample each task's runs within the task, stratified)")
        except ExerciseError:
            pass
    if ": low " in message or ": high " in message:  # the point is right, the interval not
        return (" (take the quantiles at a = (1 - confidence) / 2 and 1 - a, and draw the "
                "replicates as the exercise says: one rng = np.random.default_rng(seed), then "
                "for each task in order one rng.integers(0, n_task, size=(reps, n_task)))")
    return ""


def check_iqm_bootstrap_ci(fn, seed=0):
    """``fn(scores, reps, confidence, seed) -> (iqm, low, high)``: the IQM of every task's
    runs pooled, and its percentile interval from ``reps`` stratified bootstrap replicates.

    ``scores``: a dict task -> 1-D array of runs' scores (run counts may differ). With
    ``rng = np.random.default_rng(seed)``, for each task in the dict's order draw
    ``idx = rng.integers(0, n_task, size=(reps, n_task))``: row ``r`` resamples that task's
    runs with replacement, within the task (stratified). Replicate ``r`` is the IQM of all
    tasks' row-``r`` resamples pooled; ``low, high = np.quantile(replicates, [a, 1 - a])``
    with ``a = (1 - confidence) / 2``. Drawn this way the interval is
    ``stats.stratified_bootstrap_ci(scores, stats.iqm, reps, confidence, seed)``'s, to the
    last digits, so the check can be exact.
    """
    check = "check_iqm_bootstrap_ci"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    arm_a = np.array([230, 225, 240, 218, 235, 228, 221, 60, 233, 226.0])  # Chapter 7's arm A
    cases = [("one task, Chapter 7's arm A", {"lunar": arm_a}, 2000, 0.95, 0),
             ("two tasks of 10 and 5 runs on different scales",
              {"lunar": rng.normal(200.0, 30.0, 10), "soccer": rng.uniform(0.3, 0.8, 5)},
              500, 0.95, 1),
             ("three tasks of 4, 7 and 3 runs",
              {f"task{k}": rng.normal(10.0 * k, 1.0 + k, n) for k, n in enumerate((4, 7, 3))},
              400, 0.9, 2),
             ("two tasks of one run each: every replicate is the data",
              {"a": rng.normal(size=1), "b": rng.normal(size=1)}, 50, 0.95, 3),
             ("one replicate", {"a": rng.normal(size=6), "b": rng.normal(size=4)}, 1, 0.95, 4),
             ("confidence 0.5", {"a": rng.normal(size=8), "b": rng.normal(size=8)}, 300, 0.5, 5),
             ("goal scores with ties", {"a": rng.integers(0, 3, 9) / 2.0,
                                        "b": rng.integers(0, 3, 6) / 2.0}, 300, 0.95, 6)]
    for k, (label, scores, reps, confidence, draw_seed) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"scores": scores, "reps": reps, "confidence": confidence, "seed": draw_seed}
        kept = copy.deepcopy(args)
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        for task, runs in scores.items():  # the arrays inside the dict, which call_checked skips
            if not np.array_equal(runs, kept["scores"][task]):
                raise ExerciseError(f"{where}: your code changed its input scores[{task!r}]; "
                                    "work on a copy (x = x.copy()) or build new arrays")
        try:
            compare_outputs(where, ("iqm", "low", "high"), expected, got)
        except ExerciseError as err:
            raise ExerciseError(str(err) + _bootstrap_hint(str(err), kept, got)) from None
    return f"{check}: passed on {len(cases)} random cases"


def check_probability_of_improvement(fn, seed=0):
    """``fn(x, y) -> p``: the probability that a run of arm X scores above a run of arm Y.

    ``x (n_x,)`` and ``y (n_y,)`` are the runs' scores (the counts may differ). Over all
    ``n_x n_y`` pairs of a run of X and a run of Y, ``p`` is the share in which X's run is
    higher, a tie counting one half (the Mann-Whitney U over ``n_x n_y``,
    ``stats.probability_of_improvement``).
    """
    rng = np.random.default_rng(seed)
    cases = [("10 runs each, no ties", rng.normal(220.0, 20.0, 10), rng.normal(210.0, 10.0, 10)),
             ("goal scores in steps of 0.25: ties", rng.integers(0, 5, 8) / 4.0,
              rng.integers(0, 5, 8) / 4.0),
             ("3 runs against 7", rng.normal(1.0, 1.0, 3), rng.normal(0.0, 1.0, 7)),
             ("one run each", rng.normal(size=1), rng.normal(size=1)),
             ("every run of X above every run of Y", rng.uniform(2.0, 3.0, 5),
              rng.uniform(0.0, 1.0, 6)),
             ("every run the same score: all ties", np.full(4, 0.98), np.full(5, 0.98)),
             ("5 runs against 5, many ties", rng.integers(0, 3, 5) * 1.0,
              rng.integers(0, 3, 5) * 1.0)]
    cases = [(label, {"x": x, "y": y}) for label, x, y in cases]
    return run_cases("check_probability_of_improvement", fn, cases,
                     REFERENCES["check_probability_of_improvement"], ("p",))


# ---- ch4 exercises ---------------------------------------------------------------------------
# Chapter 4's build-it exercises beyond Eqs. 4.5-4.7: your DyLam steering the tiny training
# loop of its section "DyLam in the loop" (theory.weighted_policy_ascent), and Eqs. 4.10-4.11,
# DDPG's critic and actor losses for an N-head critic, against dylam_np.ddpg. Also
# ``solution_source``, which prints a solution under the name of the notebook's stub (my_*).

import re as _re  # noqa: E402

from .ddpg import actor_loss_and_grad as _lib_actor_loss  # noqa: E402
from .ddpg import critic_loss_and_grad as _lib_critic_loss  # noqa: E402
from .exercise_compare import _unchanged  # noqa: E402
from .nn import MLP as _MLP  # noqa: E402

REFERENCES.update({
    "check_dylam_in_the_loop": lambda *args: DyLam(*args, keep_history=False),
    "check_critic_loss_and_grad": lambda *args: _lib_critic_loss(*args)[0],
    "check_actor_loss_and_grad": _lib_actor_loss,
})

#: The loop of ch4's "DyLam in the loop": Eq. 2.7 ascent (step 3) on Theorem 4.1.1's exact
#: gradient, 10 sampled episodes per iteration into the weighting, skills of 3 actions.
_LOOP = {"step_size": 3.0, "n_episodes": 10}


def _first_reaching(values, level=0.9):
    """The first row at which each column of ``values`` reaches ``level`` (-1: never)."""
    hit = values >= level
    return np.where(hit.any(axis=0), hit.argmax(axis=0), -1)


class _InTheLoop:
    """The student's DyLam as ``weighted_policy_ascent`` sees it: each call checked (an
    exception, a changed input), each ``update()`` compared with the reference fed the
    same episodes, so a wrong weight is reported at the iteration where it first appears."""

    def __init__(self, where, obj, shadow):
        self.where, self.shadow, self.iteration = where, shadow, 0
        self._add = method_of(where, obj, "add_episode")
        self._update = method_of(where, obj, "update")

    def add_episode(self, returns):
        self.shadow.add_episode(returns.copy())
        call_checked(f"{self.where}, iteration {self.iteration}", self._add, {"returns": returns})

    def update(self):
        step = f"{self.where}, iteration {self.iteration}"
        got = call_checked(step, self._update, {})
        compare_outputs(step, ("weights",), self.shadow.update(), got)
        self.iteration += 1
        return got


def check_dylam_in_the_loop(cls, seed=0):
    """``cls(r_min, r_max, queue_len, tau, eps)``: your DyLam (the class of
    ``check_dylam_update``) steering the training loop of Chapter 4's "DyLam in the loop".

    ``theory.weighted_policy_ascent`` on ``theory.skills_mdp`` (ranges [0, 1], 10 sampled
    episodes per iteration into ``add_episode``, then ``update()``, then one ascent step
    with your weights). Each update is compared with ``weighting.DyLam`` fed the same
    episodes; at the end, the iteration at which each skill's success probability first
    reaches 0.9 with those of the same loop run with ``weighting.DyLam``. With ``seed=0``
    case 1 is the notebook's loop, whose skills reach 0.9 at iterations 26, 71 and 135.
    """
    check = "check_dylam_in_the_loop"
    if not callable(cls):
        raise ExerciseError(f"{check} needs your class, got a {type(cls).__name__}")
    cases = [("the notebook's loop: skills (1, 3, 6), E=10, tau=0.9", (1, 3, 6), 10, 0.9, 1e-4,
              400, seed),
             ("skills (1, 3, 6), E=1, tau=0: the weights follow the last episode", (1, 3, 6),
              1, 0.0, 1e-4, 150, seed + 1),
             ("skills (1, 2), E=25, tau=0.5, eps=0.01: the queue is full from the third "
              "iteration on", (1, 2), 25, 0.5, 1e-2, 100, seed + 2)]
    for k, (label, lengths, E, tau, eps, n_iterations, loop_seed) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        mdp = theory.skills_mdp(lengths, n_actions=3, gamma=0.99)
        n = len(lengths)
        args = {"r_min": np.zeros(n), "r_max": np.ones(n), "queue_len": E, "tau": tau, "eps": eps}
        loop = dict(_LOOP, n_iterations=n_iterations, seed=loop_seed)

        def reference():
            return REFERENCES[check](*copy.deepcopy(list(args.values())))

        yours = _InTheLoop(where, call_checked(where, cls, args), reference())
        got = _first_reaching(theory.weighted_policy_ascent(mdp, yours, **loop).expected_returns)
        expected = _first_reaching(theory.weighted_policy_ascent(mdp, reference(), **loop)
                                   .expected_returns)
        if not np.array_equal(got, expected):
            raise ExerciseError(f"{where}: with your class the skills first reach a success "
                                f"probability of 0.9 at iterations {got.tolist()}, expected "
                                f"{expected.tolist()} (-1: never)")
    return f"{check}: passed on {len(cases)} random cases"


def _ch4_networks(rng, obs_dim, act_dim, n_heads, hidden, activation):
    """A DDPG actor ``mu(s)`` (tanh output) and an N-head critic ``Q(s, a)``, biases not 0."""
    actor = _MLP([obs_dim, *hidden, act_dim], activation, output_activation="tanh", rng=rng)
    critic = _MLP([obs_dim + act_dim, *hidden, n_heads], activation, rng=rng)
    for net in (actor, critic):
        for layer in net.linears:
            layer.b += rng.normal(0.0, 0.3, layer.b.shape)
    return actor, critic


def _ch4_stale(rng, *nets):
    """Fill every parameter gradient with noise: what an earlier step left behind."""
    for net in nets:
        for g in net.grads():
            g[...] = rng.standard_normal(g.shape)


def _ch4_grad_names(owner, net):
    """``actor dW1``, ``actor db1``, ``actor dW2``, ...: ``net.grads()`` by layer."""
    return [f"{owner} d{p}{k}" for k in range(1, len(net.linears) + 1) for p in ("W", "b")]


def _ch4_check_net(where, owner, net, kept, ids, expected=None, why=""):
    """The gradients of ``net`` after the student's call: the same arrays as before (an
    optimiser holds them), equal to ``expected``'s if given, else unchanged (``kept``, a
    copy from before the call); and its parameters unchanged."""
    names = _ch4_grad_names(owner, net)
    for name, g, before in zip(names, net.grads(), ids):
        if id(g) != before:
            raise ExerciseError(f"{where}: your code replaced the array of {name} with a new "
                                "one, and an optimiser holds the old one; write into it "
                                f"({owner}.zero_grad(), then {owner}.backward(...))")
    for p, (g, g0, w, w0) in enumerate(zip(net.grads(), kept.grads(), net.params(),
                                           kept.params())):
        if not np.array_equal(w, w0):
            raise ExerciseError(f"{where}: your code changed the {owner}'s parameters "
                                f"({names[p][len(owner) + 2:]}); compute the gradient only, "
                                "the optimiser takes the step")
        if expected is None and not np.array_equal(g, g0):
            raise ExerciseError(f"{where}: your code changed {names[p]}, the {owner}'s "
                                f"gradient; {why}")
    if expected is not None:
        for name, e, g in zip(names, expected.grads(), net.grads()):
            compare_outputs(where, (name,), e, g)


def check_critic_loss_and_grad(fn, seed=0):
    """``fn(critic, critic_target, actor_target, batch, gamma) -> loss``, Eq. (4.10) for an
    N-head critic, as ``ddpg.critic_loss_and_grad`` computes it (its first output).

    ``batch``: ``obs[B, obs_dim]``, ``action[B, act_dim]``, ``reward[B, N]``,
    ``next_obs[B, obs_dim]``, ``terminated[B]`` (0.0 or 1.0). Targets from the target
    networks, ``y[b, j] = r[b, j] + gamma (1 - terminated[b]) Q'_j(s'_b, mu'(s'_b))``; the
    loss ``mean over b and j of (y - Q_j(s_b, a_b))^2`` (the mean of the N losses L_j), a
    float; ``dloss/dw`` left in ``critic.grads()``, which hold an earlier step's gradients
    when ``fn`` is called (``zero_grad`` first). The targets are constants: the target
    networks get no gradient, and no network's parameters change.
    """
    check = "check_critic_loss_and_grad"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    cases = [("B=8, N=3, some transitions terminal", 8, 3, 2, 3, (16,), "tanh", 0.99, 0.4),
             ("B=1, N=1: one transition, one head", 1, 2, 1, 1, (4,), "tanh", 0.9, 0.0),
             ("B=6, N=2, every transition terminal", 6, 2, 2, 2, (8,), "tanh", 0.99, 1.0),
             ("B=5, N=4, gamma=0", 5, 3, 2, 4, (8,), "relu", 0.0, 0.4),
             ("B=12, N=2, two hidden layers, ReLU", 12, 4, 2, 2, (16, 8), "relu", 0.95, 0.25)]
    for k, (label, B, obs_dim, act_dim, n, hidden, act, gamma, p_end) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        actor, critic = _ch4_networks(rng, obs_dim, act_dim, n, hidden, act)
        actor_target, critic_target = copy.deepcopy(actor), copy.deepcopy(critic)
        for p in actor_target.params() + critic_target.params():  # targets lag the online nets
            p += rng.normal(0.0, 0.2, p.shape)
        _ch4_stale(rng, critic, critic_target, actor_target)
        terminated = (rng.random(B) < p_end).astype(float)
        if label.startswith("B=8"):
            terminated[:2] = [1.0, 0.0]
        batch = {"obs": rng.standard_normal((B, obs_dim)),
                 "action": rng.uniform(-1, 1, (B, act_dim)),
                 "reward": rng.standard_normal((B, n)),
                 "next_obs": rng.standard_normal((B, obs_dim)), "terminated": terminated}
        args = {"critic": critic, "critic_target": critic_target, "actor_target": actor_target,
                "batch": batch, "gamma": gamma}
        ref = copy.deepcopy(args)
        expected = REFERENCES[check](*ref.values())
        kept = copy.deepcopy(args)
        ids = {name: [id(g) for g in args[name].grads()]
               for name in ("critic", "critic_target", "actor_target")}
        got = call_checked(where, fn, args)
        _unchanged(where, {f'batch["{key}"]': v for key, v in batch.items()},
                   {f'batch["{key}"]': v for key, v in kept["batch"].items()})
        compare_outputs(where, ("loss",), expected, got)
        _ch4_check_net(where, "critic", critic, kept["critic"], ids["critic"], ref["critic"])
        for owner in ("critic_target", "actor_target"):
            _ch4_check_net(where, owner, args[owner], kept[owner], ids[owner],
                           why="the targets y are constants of the loss: the target networks "
                               "get no gradient (forward passes only)")
    return f"{check}: passed on {len(cases)} random cases"


def check_actor_loss_and_grad(fn, seed=0):
    """``fn(actor, critic, obs, lam) -> loss``, Eq. (4.11) for an N-head critic, as
    ``ddpg.actor_loss_and_grad`` computes it.

    ``obs[B, obs_dim]``, ``lam[N]``; the loss ``-mean over b of sum_j lam_j Q_j(s_b,
    mu(s_b))`` (a float), and ``dloss/dtheta`` left in ``actor.grads()``, which hold an
    earlier step's gradients when ``fn`` is called (``zero_grad`` first): the chain rule of
    Eq. (2.11), ``dloss/dQ_bj = -lam_j / B`` back through the critic to its action inputs,
    then through the actor. The critic's gradients are left as they are (Eq. 4.11 trains
    the actor only: ``critic.backward(..., param_grads=False)``), and no parameter changes.
    """
    check = "check_actor_loss_and_grad"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    cases = [("B=8, N=3", 8, 3, 2, 3, (16,), "tanh", None),
             ("B=1, N=1: one state, one head", 1, 1, 1, 1, (4,), "tanh", [1.0]),
             ("B=6, N=4, ReLU, a zero weight", 6, 4, 2, 4, (8,), "relu", [0.0, 0.5, 0.3, 0.2]),
             ("B=5, N=2, weights off the simplex", 5, 2, 3, 2, (8,), "tanh", [0.7, -0.4]),
             ("B=4, N=3, every weight 0: no gradient", 4, 3, 2, 3, (8,), "tanh", [0.0] * 3),
             ("B=16, N=3, two hidden layers", 16, 5, 2, 3, (16, 8), "tanh", None)]
    for k, (label, B, obs_dim, act_dim, n, hidden, act, lam) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        actor, critic = _ch4_networks(rng, obs_dim, act_dim, n, hidden, act)
        _ch4_stale(rng, actor, critic)
        lam = rng.dirichlet(np.ones(n)) if lam is None else np.array(lam, dtype=float)
        args = {"actor": actor, "critic": critic, "obs": rng.standard_normal((B, obs_dim)),
                "lam": lam}
        ref = copy.deepcopy(args)
        expected = REFERENCES[check](*ref.values())
        kept = copy.deepcopy(args)
        ids = {name: [id(g) for g in args[name].grads()] for name in ("actor", "critic")}
        got = call_checked(where, fn, args)
        compare_outputs(where, ("loss",), expected, got)
        _ch4_check_net(where, "actor", actor, kept["actor"], ids["actor"], ref["actor"])
        _ch4_check_net(where, "critic", critic, kept["critic"], ids["critic"],
                       why="Eq. 4.11 trains the actor only: go back through the critic with "
                           "critic.backward(..., param_grads=False)")
    return f"{check}: passed on {len(cases)} random cases"


def solution_source(check, renames=()):
    """The written-out solution of ``check`` (``exercise_solutions.source``) with each name of
    ``renames`` (``{"gae": "my_gae", ...}``) replaced as a whole word: the notebooks' stubs
    are named ``my_*``, so a solution pasted into its stub's cell shadows no library
    function, and a solution that calls another (``MyDyLam`` calls Eqs. 4.5-4.7) calls the
    student's."""
    from .exercise_solutions import source
    text = source(check)
    for old, new in dict(renames).items():
        text = _re.sub(rf"\b{_re.escape(old)}\b", new, text)
    return text


# ---- ch7 exercises (round 2)
# Chapter 7's two rivals of DyLam, written by the student and compared with
# dylam_np/weighting/rivals.py: Dynamic Weight Average's weights from the last two windows of
# episodes (Liu et al., CVPR 2019, Eq. 7) and one step of the Lagrange multipliers (RCPO's
# Eq. 10), each as a function of what the class reads.

from .weighting import DynamicWeightAverage as _DWA, LagrangianWeights as _Lagrangian  # noqa: E402


def _ref_dwa_weights(returns, r_min, r_max, temperature, delta):
    """``DynamicWeightAverage.update()`` after the ``2 E`` episodes ``returns`` (oldest first)."""
    dwa = _DWA(r_min, r_max, queue_len=len(returns) // 2, temperature=temperature, delta=delta)
    for row in returns:
        dwa.add_episode(row)
    return dwa.update()


def _ref_lagrangian_update(mu, mean_return, r_min, r_max, lr):
    """One ``LagrangianWeights.update()`` from the multipliers ``mu``, on a queue of one
    episode whose return is ``mean_return``: the new ``(mu, weights)``."""
    lagrangian = _Lagrangian(r_min, r_max, queue_len=1, lr=lr)
    lagrangian.mu = np.array(mu, dtype=np.float64)
    lagrangian.add_episode(mean_return)
    weights = lagrangian.update()
    return lagrangian.mu.copy(), weights


REFERENCES.update({
    "check_dwa_weights": _ref_dwa_weights,
    "check_lagrangian_update": _ref_lagrangian_update,
})


def _ch7_ranges(rng, n):
    r_min = rng.uniform(-3.0, 0.0, n)
    return r_min, r_min + rng.uniform(0.5, 4.0, n)


def check_dwa_weights(fn, seed=0):
    """``fn(returns, r_min, r_max, temperature, delta) -> weights``: Dynamic Weight Average.

    ``returns[2E, N]``: the last ``2 E`` episodes' returns, oldest first. The earlier window
    is the first ``E`` rows, the recent one the last ``E``; each window's mean return gives a
    loss ``L_i = max(zeta_i, delta)`` (``zeta``: Eq. 4.6, clipped to [0, 1]), and
    ``w_i = L_i(recent) / L_i(earlier)``, ``weights = softmax(w / temperature)``, summing to 1
    (``weighting.DynamicWeightAverage.update``).
    """
    rng = np.random.default_rng(seed)
    cases = []

    def add(label, E, n, temperature, delta, level, r_min=None, r_max=None):
        if r_min is None:
            r_min, r_max = _ch7_ranges(rng, n)
        returns = r_min + (r_max - r_min) * level(np.arange(2 * E)[:, None] / (2 * E), n)
        cases.append((label, {"returns": returns, "r_min": r_min, "r_max": r_max,
                              "temperature": temperature, "delta": delta}))

    def drifting(t, n):  # each component learned at its own speed, noisily
        return np.minimum(1.0, rng.uniform(0.2, 1.5, n) * t + rng.uniform(0.0, 0.3, n)) \
            + 0.05 * rng.standard_normal((t.size, n))

    add("N=3, E=5, T=2, three components learned at three speeds", 5, 3, 2.0, 1e-3, drifting)
    add("N=1, E=1: one component", 1, 1, 2.0, 1e-3, drifting)
    add("N=4, E=3, returns below R_min and above R_max", 3, 4, 2.0, 1e-3,
        lambda t, n: rng.uniform(-0.5, 1.5, (t.size, n)))
    add("N=3, E=2, component 1 at R_max in both windows: its losses floored at delta", 2, 3,
        2.0, 1e-3, lambda t, n: np.where(np.arange(n) == 1, 1.0, rng.uniform(0.1, 0.9, (t.size, n))))
    add("N=2, E=4, T=0.05: a sharp softmax", 4, 2, 0.05, 1e-3, drifting)
    add("N=3, E=1, T=0.5, component 0 falls from R_max to R_min: a ratio of 1 / delta", 1, 3,
        0.5, 1e-3, lambda t, n: np.where(np.arange(n) == 0, 1.0 - 2 * t, rng.uniform(0.2, 0.8, n)))
    add("N=3, E=5, delta=0.1", 5, 3, 2.0, 0.1,
        lambda t, n: np.where(np.arange(n) == 2, 0.97, drifting(t, n)))
    lunar_min, lunar_max = -np.ones(10), np.ones(10)
    add("N=10, E=10, T=2, a lander that always crashes: Land (the last) stays at R_min", 10, 10,
        2.0, 1e-3, lambda t, n: np.where(np.arange(n) == n - 1, 0.0, drifting(t, n)),
        lunar_min, lunar_max)
    return run_cases("check_dwa_weights", fn, cases, REFERENCES["check_dwa_weights"],
                     ("weights",))


def check_lagrangian_update(fn, seed=0):
    """``fn(mu, mean_return, r_min, r_max, lr) -> (mu, weights)``: one step of the multipliers.

    ``mu (N,)``: the multipliers before the step; ``mean_return (N,)``: the mean return of
    the last ``E`` episodes. Each multiplier takes a step of projected gradient ascent on its
    component's shortfall, in units of its range: ``mu_i <- max(0, mu_i + lr (R_max_i - R_i) /
    (R_max_i - R_min_i))``; ``weights = mu / sum(mu)``, or ``1/N`` each if every ``mu_i`` is 0
    (``weighting.LagrangianWeights.update``). Returns new arrays; ``mu`` is not changed.
    The last case chains 40 steps, each from the ``mu`` your previous step returned.
    """
    check = "check_lagrangian_update"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    cases = []

    def add(label, mu, level, lr):
        r_min, r_max = _ch7_ranges(rng, len(mu))
        cases.append((label, {"mu": np.asarray(mu, dtype=np.float64),
                              "mean_return": r_min + (r_max - r_min) * np.asarray(level),
                              "r_min": r_min, "r_max": r_max, "lr": lr}))

    add("N=3, mu = 1: the first step, every component short of R_max", np.ones(3),
        rng.uniform(0.0, 0.8, 3), 0.05)
    add("N=4, grown multipliers, components 1 and 3 past R_max", rng.uniform(0.5, 3.0, 4),
        [0.3, 1.4, 0.6, 1.2], 0.05)
    add("N=3, a step below 0 for component 2: projected to 0", [1.0, 0.5, 0.02],
        [0.2, 0.9, 1.5], 0.5)
    add("N=2, every mu 0 and every return past R_max: uniform weights", np.zeros(2),
        [1.3, 1.1], 0.05)
    add("N=1: one component", [2.0], [0.4], 0.05)
    add("N=10, lr=0.05, returns from below R_min to above R_max", rng.uniform(0.0, 2.0, 10),
        rng.uniform(-0.5, 1.5, 10), 0.05)
    add("N=3, lr=2: a large step", rng.uniform(0.0, 1.0, 3), rng.uniform(0.0, 1.0, 3), 2.0)
    for k, (label, args) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases) + 1} ({label})"
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        compare_outputs(where, ("mu", "weights"), expected, call_checked(where, fn, args))
    # the last case: 40 steps in a row, the shortfalls shrinking as the components are learned
    label = "N=3, lr=0.05, 40 steps in a row from mu = 1, each from the mu your last step returned"
    r_min, r_max = _ch7_ranges(rng, 3)
    mine, ref, speed = np.ones(3), np.ones(3), rng.uniform(0.5, 2.0, 3)
    for step in range(1, 41):
        where = f"{check} failed on case {len(cases) + 1} of {len(cases) + 1} ({label}), step {step}"
        level = np.minimum(1.2, (step / 30.0) ** speed) + 0.05 * rng.standard_normal(3)
        args = {"mu": mine, "mean_return": r_min + (r_max - r_min) * level, "r_min": r_min,
                "r_max": r_max, "lr": 0.05}
        expected = REFERENCES[check](ref, *copy.deepcopy(list(args.values()))[1:])
        got = call_checked(where, fn, args)
        compare_outputs(where, ("mu", "weights"), expected, got)
        ref, mine = expected[0], np.array(got[0], dtype=np.float64)
    return f"{check}: passed on {len(cases) + 1} random cases"


# ---- ch4 exercises (round 2) ----------------------------------------------------------------
# Chapter 4's two departures of the lunar preset from the thesis, as build-it exercises: Eq.
# 4.12 with each component's advantage standardised before the weighting
# (adv_norm="component"), and DyLam with a floor under every weight (docs/errata.md 37).

REFERENCES.update({
    "check_component_advantage": lambda adv, lam: _lib_weighted(adv, lam, "component"),
    "check_dylam_floor": lambda *args: DyLam(*args[:5], keep_history=False, floor=args[5]),
})


def check_component_advantage(fn, seed=0):
    """``fn(advantages, lam) -> rhat``, Eq. (4.12) as the lunar preset trains on it
    (``ppo.weighted_advantage(..., "component")``).

    ``advantages[B, N]``, ``lam[N]``. First standardise each column over the batch,
    ``z_i = (A_i - mean(A_i)) / (std(A_i) + 1e-8)``; then ``rhat = sum_i lam_i z_i``
    (``[B]``), normalised over the batch as in ``check_weighted_advantage``:
    ``(rhat - mean) / (std + 1e-8)``. NumPy's ``std`` (ddof = 0) throughout.
    """
    rng = np.random.default_rng(seed)
    cases = [("B=8, N=3", rng.standard_normal((8, 3)), rng.dirichlet(np.ones(3))),
             ("B=1, N=1: one row", rng.standard_normal((1, 1)), np.array([1.0])),
             ("B=16, N=4, columns whose spreads differ by 10^5",
              rng.standard_normal((16, 4)) * np.array([1e-3, 1.0, 10.0, 100.0]),
              rng.dirichlet(np.ones(4))),
             ("B=6, N=2, a zero weight", rng.standard_normal((6, 2)), np.array([0.0, 1.0])),
             ("B=5, N=3, a column that never varies (std 0)",
              np.column_stack([rng.standard_normal(5), np.full(5, 1.5), rng.standard_normal(5)]),
              np.array([0.5, 0.3, 0.2])),
             ("B=32, N=10, Lunar Lander's shape, a floor of 0.02 under the weights",
              rng.standard_normal((32, 10)) * rng.uniform(0.05, 0.6, 10),
              0.8 * rng.dirichlet(np.ones(10)) + 0.02)]
    cases = [(label, {"advantages": adv, "lam": lam}) for label, adv, lam in cases]
    return _run("check_component_advantage", fn, cases, ("rhat",))


def check_dylam_floor(cls, seed=0):
    """``cls(r_min, r_max, queue_len, tau, eps, floor)``: your DyLam (``check_dylam_update``'s
    class) with a floor under every weight, as ``weighting.DyLam(..., floor=...)``.

    Until the queue is full the weights are uniform, 1/N, as before; from then on each
    ``update()`` computes Eq. 4.7's ``lam`` and returns ``(1 - N floor) lam + floor``. Every
    weight is then at least ``floor``, and when every component is mastered (``lam`` all 0)
    each is exactly ``floor``. ``floor`` is in [0, 1/N); 0 is DyLam without a floor.
    Compared after every ``update()`` with the library's ``DyLam`` on streams of episodes
    that drift from near ``R_min`` to past ``R_max``, with 0 to 2 updates after each.
    """
    check = "check_dylam_floor"
    if not callable(cls):
        raise ExerciseError(f"{check} needs your class, got a {type(cls).__name__}")
    rng = np.random.default_rng(seed)
    cases = [("N=10, E=10, tau=0, floor=0.02: the lunar preset", 10, 10, 0.0, 0.02, 50),
             ("N=3, E=4, tau=0.9, floor=0: no floor", 3, 4, 0.9, 0.0, 30),
             ("N=2, E=3, tau=0.5, floor=0.25", 2, 3, 0.5, 0.25, 30),
             ("N=4, E=5, tau=0.8, floor=0.2: N floor = 0.8, every component mastered at the "
              "end", 4, 5, 0.8, 0.2, 40),
             ("N=1, E=2, tau=0, floor=0.5", 1, 2, 0.0, 0.5, 15)]
    for k, (label, n, E, tau, floor, n_episodes) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        r_min = rng.uniform(-5, 0, n)
        r_max = r_min + rng.uniform(1, 10, n)
        args = {"r_min": r_min, "r_max": r_max, "queue_len": E, "tau": tau, "eps": 1e-4,
                "floor": floor}
        ref = REFERENCES[check](*copy.deepcopy(list(args.values())))
        obj = call_checked(where, cls, args)
        _drive_dylam(where, ref, obj, rng, r_min, r_max, n_episodes, 1.6)  # well past R_max
    return f"{check}: passed on {len(cases)} random cases"


# ---- ch1 exercises (round 2)
# Chapter 1's exercises 3 and 4: the chapter's score, the first iteration at which every skill
# is mastered, and the inverse scores zeta (Eqs. 4.5-4.6) behind a DyLam run's weights,
# rebuilt from the episodes it was fed.
from .course import ch1 as _course_ch1  # noqa: E402


def _ref_zeta_history(sampled_returns, r_min, r_max, tau):
    """DyLam itself, fed each iteration's episodes (its queue holds one iteration): the
    inverse score of its smoothed return after every update."""
    dylam = DyLam(r_min, r_max, queue_len=sampled_returns.shape[1], tau=tau, keep_history=False)
    zeta = []
    for episodes in sampled_returns:
        for returns in episodes:
            dylam.add_episode(returns)
        dylam.update()
        zeta.append(inverse_score(dylam.r_bar, dylam.r_min, dylam.r_max))
    return np.array(zeta)


REFERENCES.update({
    "check_first_both_mastered": _course_ch1.first_both_mastered,
    "check_zeta_history": _ref_zeta_history,
})


def _success_curve(n, start, rate, top=0.999):
    """A rising success probability over ``n`` iterations: ``top`` times a logistic curve."""
    return top / (1.0 + np.exp(-rate * (np.arange(n) - start)))


def check_first_both_mastered(fn, seed=0):
    """``fn(successes, level) -> k``: the first iteration at which every skill is mastered.

    ``successes[K + 1, N]`` holds each skill's success probability before iteration k (a
    run's ``expected_returns``). Returns the first ``k`` with ``successes[k, i] >= level`` for
    every ``i``, as an int, or ``None`` when no iteration has them all at ``level``. A skill
    that was mastered and slipped back does not count until it is back.
    """
    check = "check_first_both_mastered"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    easy, hard = _success_curve(301, 5, 0.4), _success_curve(301, 50, 0.15)
    slips = easy.copy()
    slips[40:60] = 0.85  # mastered at about 11, below 0.9 from 40 to 59
    slow = _success_curve(301, 120, 0.05, top=0.95)
    exact = np.column_stack([easy, hard])
    k_exact = int(np.argmax(hard >= 0.9))
    exact[k_exact - 1, 1] = 0.9  # one iteration earlier, exactly at the level
    cases = [("two skills, both mastered: the hard one decides", np.column_stack([easy, hard]),
              0.9),
             ("the hard skill never reaches 0.9", np.column_stack([easy, 0.5 * hard]), 0.9),
             ("the easy skill slips back below 0.9 while the hard one is learned",
              np.column_stack([slips, _success_curve(301, 45, 0.3)]), 0.9),
             ("a success of exactly 0.9 counts", exact, 0.9),
             ("both mastered before the first step", np.full((11, 2), 0.95), 0.9),
             ("one skill", slow[:, None], 0.9),
             ("three skills, level 0.5", np.column_stack([easy, hard, slow]), 0.5),
             ("one iteration, not mastered", np.array([[0.95, 0.2]]), 0.9)]
    n, N = int(rng.integers(20, 80)), int(rng.integers(1, 5))
    noisy = np.clip(np.cumsum(rng.uniform(-0.05, 0.08, (n, N)), axis=0), 0.0, 1.0)
    cases.append((f"{n} iterations of {N} noisy skills, level 0.7", noisy, 0.7))
    for k, (label, successes, level) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"successes": successes, "level": level}
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        if expected is None or got is None:
            if got is not expected:
                said = "None" if got is None else f"{got!r}"
                wanted = ("None (no iteration has every skill at the level)" if expected is None
                          else f"iteration {expected}")
                raise ExerciseError(f"{where}: expected {wanted}, got {said}")
            continue
        if isinstance(got, (bool, np.bool_)) or not isinstance(got, (int, np.integer, float,
                                                                      np.floating)):
            raise ExerciseError(f"{where}: k is a {type(got).__name__}, expected an int "
                                "(or None)")
        try:
            compare_outputs(where, ("k",), expected, got)
        except ExerciseError as err:
            hint = ""
            if got == max(_course_ch1.first_mastered(successes, level)):
                hint = (" (that is when the last skill first reached the level; the other one "
                        "had slipped back below it then)")
            raise ExerciseError(f"{err}{hint}") from None
    return f"{check}: passed on {len(cases)} random cases"


def _episodes(rng, successes, n_episodes):
    """0-or-1 episode returns ``(K, n_episodes, N)`` drawn with the success probabilities
    ``successes[K, N]``."""
    K, N = successes.shape
    return (rng.uniform(size=(K, n_episodes, N)) < successes[:, None, :]).astype(np.float64)


def _zeta_variants(sampled_returns, r_min, r_max, tau):
    """The zeta of the slips a student plausibly makes, each with what to say about it."""
    means = sampled_returns.mean(axis=1)
    so_far = np.cumsum(means, axis=0) / np.arange(1, len(means) + 1)[:, None]

    def smoothed(r_t, first, new_weight):
        r_bar, out = first, []
        for row in r_t:
            r_bar = row if r_bar is None else new_weight * row + (1 - new_weight) * r_bar
            out.append(r_bar)
        return np.array(out)

    def unclipped(r_bar):
        return (r_max - r_bar) / (r_max - r_min)

    right = smoothed(means, None, 1 - tau)
    return [(unclipped(right), "zeta must stay in [0, 1]: Eq. 4.6 is clipped at both ends"),
            (np.clip(unclipped(smoothed(means, None, tau)), 0, 1),
             "Eq. 4.5 puts tau on the old value: Rbar_t = R_t + tau (Rbar_{t-1} - R_t)"),
            (np.clip(unclipped(smoothed(means, np.zeros_like(r_min), 1 - tau)), 0, 1),
             "the first smoothed return is the first iteration's mean itself, not a step "
             "from 0"),
            (1 - np.clip(unclipped(right), 0, 1),
             "that is the score; the inverse score is 1 at R_min and 0 at R_max"),
            (np.clip(unclipped(smoothed(so_far, None, 1 - tau)), 0, 1),
             "R_t is the mean of the queue, this iteration's episodes only, not of every "
             "episode so far")]


def _zeta_hint(args, expected, got):
    """What a wrong zeta most likely means, for the checker's message ("" if unknown)."""
    if not (isinstance(got, np.ndarray) and got.dtype.kind in "fiu"):
        return ""
    for zeta, what in _zeta_variants(**copy.deepcopy(args)):
        if np.allclose(zeta, expected, rtol=1e-8, atol=1e-10):
            continue  # not a slip on this case
        if zeta.shape == got.shape and np.allclose(zeta, got, rtol=1e-8, atol=1e-10):
            return f" ({what})"
    return ""


def check_zeta_history(fn, seed=0):
    """``fn(sampled_returns, r_min, r_max, tau) -> zeta``: the inverse scores DyLam computed
    in every iteration of a run whose queue holds exactly one iteration's episodes.

    ``sampled_returns[K, E, N]``: the E episodes' returns of each of K iterations (a run's
    ``sampled_returns``); ``r_min``, ``r_max`` ``(N,)``. Per iteration ``R_t`` is the mean
    of its E episodes; ``Rbar_t = R_t + tau (Rbar_{t-1} - R_t)`` (Eq. 4.5; the first Rbar is
    the first ``R_t``); ``zeta_t = (r_max - Rbar_t) / (r_max - r_min)`` clipped to [0, 1]
    (Eq. 4.6). Returns ``zeta[K, N]``; compared with ``weighting.DyLam`` fed the same
    episodes.
    """
    check = "check_zeta_history"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    two = np.column_stack([_success_curve(60, 5, 0.4), _success_curve(60, 40, 0.2)])
    zero, one = np.zeros(2), np.ones(2)
    cases = [("two skills, ranges [0, 1], tau=0.9: the chapter's setting",
              _episodes(rng, two, 10), zero, one, 0.9),
             ("the easy skill's range cut to [0, 0.5]: exercise 4",
              _episodes(rng, two, 10), zero, np.array([0.5, 1.0]), 0.9),
             ("tau=0: no smoothing", _episodes(rng, two, 10), zero, one, 0.0),
             ("one iteration: Rbar is its mean", _episodes(rng, two[:1], 10), zero, one, 0.9),
             ("one episode per iteration, tau=0.99", _episodes(rng, two, 1), zero, one, 0.99),
             ("three components, returns in [-100, 50] and beyond",
              rng.uniform(-120.0, 70.0, (30, 5, 3)), np.array([-100.0, -50.0, 0.0]),
              np.array([50.0, 0.0, 10.0]), 0.8)]
    K, E, N = int(rng.integers(2, 40)), int(rng.integers(1, 12)), int(rng.integers(1, 5))
    low = rng.normal(0.0, 1.0, N)
    cases.append((f"{K} iterations of {E} episodes, {N} components",
                  rng.normal(0.5, 1.0, (K, E, N)), low, low + rng.uniform(0.5, 2.0, N),
                  round(float(rng.uniform(0.0, 0.99)), 3)))
    for k, (label, returns, r_min, r_max, tau) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"sampled_returns": returns, "r_min": r_min, "r_max": r_max, "tau": tau}
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        try:
            compare_outputs(where, ("zeta",), expected, got)
        except ExerciseError as err:
            raise ExerciseError(f"{err}{_zeta_hint(args, expected, got)}") from None
    return f"{check}: passed on {len(cases)} random cases"


# ---- ch5 exercises (round 2)
# Chapter 5's checkable pieces, each against its home in the library: Lunar Lander's ten
# reward components of an episode (envs.lunar_lander_strat.LunarLanderStrat.potential and
# reward_vector, whose nine potential differences telescope), the first step at which a
# run's 100-episode mean return reaches 200 (run_summary.episode_facts, what facts.json
# records), and Fig. 18's rescaled tau (experiments.gradient_steps and tau_for_run).

from . import experiments as _experiments  # noqa: E402
from . import run_summary as _run_summary  # noqa: E402

#: Gymnasium's Lunar Lander actions that fire an engine: 1 and 3 the side engines, 2 the main.
_SIDE, _MAIN = (1, 3), 2


def _ref_lunar_rewards(obs, actions, terminated, landed):
    import warnings
    with warnings.catch_warnings():  # Box2D's SWIG types warn on import; imported when needed
        warnings.simplefilter("ignore", DeprecationWarning)
        from envs.lunar_lander_strat import LunarLanderStrat
    phi_prev = LunarLanderStrat.potential(obs[0], side_on=0.0, main_on=0.0)  # as reset() does
    rows = []
    for t, action in enumerate(actions):
        phi = LunarLanderStrat.potential(obs[t + 1], side_on=float(action in _SIDE),
                                         main_on=float(action == _MAIN))
        last = t == len(actions) - 1
        rows.append(LunarLanderStrat.reward_vector(None, phi, phi_prev, terminated and last,
                                                   landed and last))
        phi_prev = phi
    return np.array(rows)


def _ref_first_reach(steps, returns, target, window):
    metrics = {"step": np.asarray(steps), "original_return": np.asarray(returns, dtype=float)}
    facts = _run_summary.episode_facts(metrics, window=window, targets=(target,))
    return facts["first_reach"][f"{target:g}"]


def _ref_rescaled_tau(tau, thesis_run, run):
    updates = _experiments.gradient_steps(**thesis_run)
    run_updates = _experiments.gradient_steps(**run)
    return updates, run_updates, _experiments.tau_for_run(tau, updates, run_updates)


REFERENCES.update({
    "check_lunar_rewards": _ref_lunar_rewards,
    "check_first_reach": _ref_first_reach,
    "check_rescaled_tau": _ref_rescaled_tau,
})


def _lunar_episode(rng, T, actions=None):
    """Observations o_0..o_T of a made-up episode (x, y, vx, vy, angle, omega, two legs 0/1)
    and its T actions: not physics, but every entry the ten components read."""
    obs = rng.normal(0.0, 0.6, (T + 1, 8))
    obs[:, 1] = np.abs(obs[:, 1]) + np.linspace(1.4, 0.0, T + 1)  # starts high, comes down
    obs[:, 6:] = (rng.uniform(size=(T + 1, 2)) < np.linspace(0, 0.8, T + 1)[:, None]) * 1.0
    return obs, (rng.integers(0, 4, T) if actions is None else np.asarray(actions))


def check_lunar_rewards(fn, seed=0):
    """``fn(obs, actions, terminated, landed) -> rewards``: the ten components of Section 5.1.2,
    step by step, for one episode of LunarLanderStrat.

    ``obs[T + 1, 8]`` holds Gymnasium's observations ``o_0`` (after ``reset``) to ``o_T``,
    each ``(x, y, vx, vy, angle, omega, leg_left, leg_right)``; ``actions[T]`` the actions
    (0 none, 1 left engine, 2 main engine, 3 right engine; ``actions[t]`` led from ``o_t`` to
    ``o_{t+1}``); ``terminated`` whether the episode ended by termination (a crash, leaving
    the screen or coming to rest) rather than by the time limit; ``landed`` whether it came to
    rest. Returns ``rewards[T, 10]``: per step ``phi(s_t) - phi(s_{t-1})`` of the nine
    potentials ``-|x|, -|y|, -|vx|, -|vy|, -|angle|, -(side engine fired), -(main engine
    fired), leg_left, leg_right`` (the engines count as off at ``o_0``), then Land: +1 on the
    last step of a landing, -1 on the last step of any other termination, 0 otherwise.
    Compared with ``LunarLanderStrat.potential`` and ``reward_vector``, entry by entry.
    """
    rng = np.random.default_rng(seed)
    cases = []
    for label, T, actions, terminated, landed in [
            ("T=30, a crash", 30, None, True, False),
            ("T=25, a landing", 25, None, True, True),
            ("T=40, cut by the time limit: Land stays 0", 40, None, False, False),
            ("T=1, the main engine on the first step (off at reset)", 1, [2], True, False),
            ("T=6, only the side engines", 6, [1, 3, 3, 1, 0, 3], True, False),
            ("T=5, no engine", 5, [0, 0, 0, 0, 0], True, True)]:
        obs, acts = _lunar_episode(rng, T, actions)
        cases.append((label, {"obs": obs, "actions": acts, "terminated": terminated,
                              "landed": landed}))
    return run_cases("check_lunar_rewards", fn, cases, REFERENCES["check_lunar_rewards"],
                     ("rewards",), atol=1e-12)


def _learning_curve(rng, n, start, end, noise, spread=1.0):
    """``n`` episodes whose return rises from ``start`` to ``end``, and the (increasing,
    unevenly spaced) steps at which they end, as four environments' episodes do."""
    returns = np.linspace(start, end, n) + noise * rng.standard_normal(n)
    steps = np.cumsum(rng.integers(int(60 * spread), int(1000 * spread), n)) // 4
    return steps, returns


def check_first_reach(fn, seed=0):
    """``fn(steps, returns, target, window) -> step or None``: the step at which the mean
    return of the last ``window`` episodes first reaches ``target`` (``>=``).

    ``steps[n]`` are the steps at which the run's ``n`` episodes ended, in order, and
    ``returns[n]`` their returns. Only full windows count: the mean at episode ``k`` (counting
    from 0) is that of episodes ``k - window + 1`` to ``k``, defined from ``k = window - 1`` on.
    Returns ``steps[k]`` at the first such ``k`` whose mean is ``>= target``, or None if none
    is (also when the run has fewer than ``window`` episodes). Compared with
    ``run_summary.episode_facts``, the ``first_reach`` that ``facts.json`` records.
    """
    check = "check_first_reach"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    lucky = _learning_curve(rng, 600, -150.0, 280.0, 30.0)
    lucky[1][:3] = 260.0  # a lucky start: partial windows must not count
    exact = np.concatenate([np.full(150, 100.0), np.full(300, 200.0)])  # integers: exact means
    cases = [("1,000 episodes rising to about 240, window 100",
              *_learning_curve(rng, 1000, -200.0, 240.0, 40.0), 200.0, 100),
             ("never reaches the target", *_learning_curve(rng, 500, -200.0, 150.0, 20.0),
              200.0, 100),
             ("three lucky first episodes above 200: partial windows do not count", *lucky,
              200.0, 100),
             ("the mean reaches exactly 200: >= counts", np.arange(1, 451) * 400, exact,
              200.0, 100),
             ("50 episodes, fewer than the window", *_learning_curve(rng, 50, 250.0, 300.0, 5.0),
              200.0, 100),
             ("window 1: the first episode at the target",
              *_learning_curve(rng, 80, -50.0, 120.0, 30.0), 100.0, 1),
             ("a landing rate: 0/1 flags, target 0.9, window 20",
              np.arange(1, 301) * 250, (rng.uniform(size=300) < np.linspace(0.2, 1.0, 300)) * 1.0,
              0.9, 20)]
    for k, (label, steps, returns, target, window) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"steps": steps, "returns": returns, "target": target, "window": window}
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        if got is None or expected is None:
            if got is None and expected is None:
                continue
            if expected is None:
                hint = (" (return None when the mean never reaches it)"
                        if isinstance(got, (int, float, np.number)) and got < 0 else "")
                raise ExerciseError(f"{where}: first is {got!r}, expected None: no mean of "
                                    f"{window} episodes reaches {target:g}{hint}")
            raise ExerciseError(f"{where}: first is None, expected step {expected:,}")
        hint = ""
        index = int(np.searchsorted(steps, expected))
        if isinstance(got, (int, np.integer)) and got == index:
            hint = f" (that is the episode's index, {index}; return its step, steps[{index}])"
        try:
            compare_outputs(where, ("first",), expected, got, rtol=0.0, atol=0.0)
        except ExerciseError as err:
            raise ExerciseError(str(err) + hint) from None
    return f"{check}: passed on {len(cases)} random cases"


def check_rescaled_tau(fn, seed=0):
    """``fn(tau, thesis_run, run) -> (updates, run_updates, tau_run)``: Eq. 4.5's smoothing
    factor ``tau`` carried from the thesis's runs to a run of another length.

    ``thesis_run`` and ``run`` are dicts of ``total_steps``, ``learning_starts`` (the warm-up,
    without gradient steps) and ``env_steps_per_update``. DDPG updates DyLam's weights once
    per gradient step, so ``updates`` and ``run_updates`` are each run's gradient steps:
    ``(total_steps - learning_starts) // env_steps_per_update``, whole steps. ``tau_run`` gives
    the time constant ``1 / (1 - tau)`` the same share of ``run_updates`` as ``tau``'s has of
    ``updates``. Compared with ``experiments.gradient_steps`` and ``experiments.tau_for_run``
    (the updates exactly, ``tau_run`` to 1e-13).
    """
    check = "check_rescaled_tau"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)

    def run(total, warm_up, every):
        return {"total_steps": total, "learning_starts": warm_up, "env_steps_per_update": every}

    thesis = dict(_experiments.THESIS_SOCCER_RUN)
    ablation = run(_experiments.ABLATION_STEPS, 10_000, 4)
    cases = [("Table 2's tau, the thesis's ~8M-step runs to the ablation's 300k", 0.99999,
              thesis, ablation),
             ("the same run: tau unchanged", 0.99999, thesis, dict(thesis)),
             ("a run half the thesis's length: 1 - tau doubles", 0.99999, thesis,
              run(4_050_000, 100_000, 20)),
             ("a run longer than the thesis's: tau closer to 1", 0.9999, thesis,
              run(16_000_000, 100_000, 20)),
             ("300,001 steps: whole gradient steps only", 0.99999, thesis,
              run(300_001, 10_000, 4)),
             ("no warm-up, one environment step per update", 0.999, run(1_000_000, 0, 1),
              run(250_000, 0, 1))]
    total = int(rng.integers(200_000, 2_000_000))
    cases.append((f"{total:,} steps, a random warm-up and update rate",
                  round(float(rng.uniform(0.99, 0.9999)), 5), thesis,
                  run(total, int(rng.integers(0, 50_000)), int(rng.integers(1, 9)))))
    for k, (label, tau, thesis_run, this_run) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"tau": tau, "thesis_run": thesis_run, "run": this_run}
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        compare_outputs(where, ("updates", "run_updates", "tau_run"), expected, got,
                        rtol=0.0, atol=1e-13)
    return f"{check}: passed on {len(cases)} random cases"


# ---- ch6 exercises (round 2)
# Chapter 6's exercise 1, Section 6.3's limitation: DyLam with ranges that widen to take in
# the queue means it sees. The checker runs the student's class in Chapter 4's loop and on
# streams of made-up returns, and checks what the exercise asks of it: with the designer's
# range [0, 1] on returns of 0 and 1 it is DyLam (weighting.DyLam), update by update; a
# component that has not succeeded once has zeta = 1; the range holds every queue mean seen
# and is at least min_width wide; the weights are Eqs. 4.6-4.7 (weighting.inverse_score and
# dynamic_weights) of that range. Then every update against RangesFromData, the reference.


class RangesFromData(DyLam):
    """DyLam whose range ``[R_min, R_max]`` for each component widens to the smallest and the
    largest queue mean seen so far, and is never narrower than ``min_width``: the reference
    of ``check_ranges_from_data`` (Chapter 6, exercise 1). With ``r_min`` and ``r_max`` it
    starts from the designer's range; without, from the first full queue's mean."""

    def __init__(self, n, r_min=None, r_max=None, min_width=1e-3, queue_len=10, tau=0.9,
                 eps=1e-4):
        from_data = r_min is None
        super().__init__(np.zeros(n) if from_data else r_min, np.ones(n) if from_data else r_max,
                         queue_len, tau, eps, keep_history=False)
        if from_data:  # nothing seen yet: the first full queue sets the range
            self.r_min, self.r_max = np.full(self.n, np.inf), np.full(self.n, -np.inf)
        self.min_width = float(min_width)

    def update(self):
        if len(self.queue) == self.queue_len:  # the queue mean R_t that DyLam.update uses
            r_t = np.mean(self.queue, axis=0)
            self.r_min = np.minimum(self.r_min, r_t)
            self.r_max = np.maximum(np.maximum(self.r_max, r_t), self.r_min + self.min_width)
        return super().update()


REFERENCES.update({"check_ranges_from_data": RangesFromData})


def _attribute(where, obj, name, n):
    value = getattr(obj, name, None)
    if value is None:
        raise ExerciseError(f"{where}: your object has no {name} after a full queue's update "
                            "(keep DyLam's r_bar and your range in r_min and r_max)")
    value = np.asarray(value, dtype=np.float64)
    if value.shape != (n,):
        raise ExerciseError(f"{where}: your {name} has shape {value.shape}, expected ({n},)")
    return value


class _RangesWatch:
    """The student's class as the loop (or a stream of returns) sees it: each call checked,
    and after each update the exercise's properties, then the reference's weights and range."""

    def __init__(self, where, obj, ref, args, dylam=None, successes=False):
        self.where, self.ref, self.dylam, self.successes = where, ref, dylam, successes
        self.n, self.E = args["n"], args["queue_len"]
        self.min_width, self.eps = args["min_width"], args["eps"]
        self._add = method_of(where, obj, "add_episode")
        self._update = method_of(where, obj, "update")
        self.obj, self.returns, self.means, self.updates = obj, [], [], 0

    def add_episode(self, returns):
        self.ref.add_episode(returns.copy())
        if self.dylam is not None:
            self.dylam.add_episode(returns.copy())
        self.returns.append(np.array(returns, dtype=np.float64))
        call_checked(f"{self.where}, update {self.updates + 1}", self._add, {"returns": returns})

    def update(self):
        self.updates += 1
        step = f"{self.where}, update {self.updates}"
        got = call_checked(step, self._update, {})
        expected = self.ref.update()
        if self.dylam is not None:
            compare_outputs(step + " (the designer's range [0, 1] never widens on returns of 0 "
                            "and 1, so your weights must be DyLam's)", ("weights",),
                            self.dylam.update(), got)
        if len(self.returns) >= self.E:  # a full queue: the range is the data's from now on
            self.means.append(np.mean(self.returns[-self.E:], axis=0))
            self._properties(step, got)
        compare_outputs(step, ("weights",), expected, got)
        if len(self.returns) >= self.E:
            for name in ("r_min", "r_max"):
                compare_outputs(step, (name,), getattr(self.ref, name),
                                _attribute(step, self.obj, name, self.n))
        return got

    def _properties(self, step, weights):
        r_min, r_max, r_bar = (_attribute(step, self.obj, name, self.n)
                               for name in ("r_min", "r_max", "r_bar"))
        seen = np.array(self.means)
        low, high = seen.min(axis=0), seen.max(axis=0)
        for i in range(self.n):
            if r_min[i] > low[i] + 1e-12 or r_max[i] < high[i] - 1e-12:
                raise ExerciseError(
                    f"{step}: component {i}'s range [{r_min[i]:.6g}, {r_max[i]:.6g}] does not "
                    f"hold every queue mean seen so far ({low[i]:.6g} to {high[i]:.6g}): "
                    "widen it with each full queue's mean before DyLam's update uses it")
            if r_max[i] - r_min[i] < self.min_width * (1 - 1e-9):
                raise ExerciseError(
                    f"{step}: component {i}'s range [{r_min[i]:.6g}, {r_max[i]:.6g}] is "
                    f"narrower than min_width = {self.min_width:g}, and Eq. 4.6 divides by "
                    "its width: keep R_max >= R_min + min_width")
        zeta = inverse_score(r_bar, r_min, r_max)
        never = [i for i in range(self.n)
                 if self.successes and not np.any(np.array(self.returns)[:, i] > 0)]
        for i in never:
            if abs(zeta[i] - 1.0) > 1e-12:
                raise ExerciseError(
                    f"{step}: component {i} has not succeeded once, so its zeta must be 1; "
                    f"your r_bar, r_min and r_max give {zeta[i]:.6g}")
        compare_outputs(step + " (your weights must be Eqs. 4.6-4.7 of your range: "
                        "dynamic_weights(inverse_score(r_bar, r_min, r_max), eps))",
                        ("weights",), dynamic_weights(zeta, self.eps), weights)


def check_ranges_from_data(cls, seed=0):
    """``cls(n, r_min, r_max, min_width, queue_len, tau, eps)``: DyLam with ranges from the
    data (Chapter 6, exercise 1).

    ``r_min``, ``r_max`` are the designer's ranges ``(n,)``, or both None: then each range
    starts at the first full queue's mean. ``add_episode(returns)`` and ``update()`` are
    DyLam's; before each update with a full queue, the range widens to take in that queue's
    mean ``R_t`` (``R_min = min(R_min, R_t)``, ``R_max = max(R_max, R_t, R_min + min_width)``),
    and DyLam's Eqs. 4.5-4.7 then use it. After each ``update()`` the checker reads the
    weights it returns and the attributes ``r_min``, ``r_max`` (the range) and ``r_bar``
    (Eq. 4.5's smoothed return, as ``weighting.DyLam`` keeps it). Cases: Chapter 4's loop
    (``theory.weighted_policy_ascent`` on ``theory.skills_mdp((1, 3, 6))``) with the designer's
    range [0, 1], which must be DyLam's run, and from the data, where a skill that has not
    succeeded once must have ``zeta = 1``; then streams of returns outside any range.
    """
    check = "check_ranges_from_data"
    if not callable(cls):
        raise ExerciseError(f"{check} needs your class, got a {type(cls).__name__}")
    rng = np.random.default_rng(seed)
    skills = theory.skills_mdp((1, 3, 6), n_actions=3, gamma=0.99)
    ones = np.ones(3)
    loops = [("Chapter 4's loop with the designer's range [0, 1]: DyLam's run", 0 * ones, ones,
              150),
             ("Chapter 4's loop, the ranges from the data", None, None, 150)]
    streams = [("the designer's range [0, 1], returns that leave it", 2, [0.0, 0.0], [1.0, 1.0],
                1e-3, 5, 0.5, 40),
               ("from the data: one component, E = 1, tau = 0", 1, None, None, 1e-3, 1, 0.0, 20),
               ("from the data: Lunar Lander's scale, min_width 0.05", 4, None, None, 0.05, 10,
                0.995, 60)]
    total = len(loops) + len(streams)
    for k, (label, r_min, r_max, n_iterations) in enumerate(loops, 1):
        where = f"{check} failed on case {k} of {total} ({label})"
        args = {"n": 3, "r_min": r_min, "r_max": r_max, "min_width": 1e-3, "queue_len": 10,
                "tau": 0.9, "eps": 1e-4}
        ref = REFERENCES[check](*copy.deepcopy(list(args.values())))
        dylam = (None if r_min is None else
                 DyLam(r_min, r_max, 10, 0.9, 1e-4, keep_history=False))
        watch = _RangesWatch(where, call_checked(where, cls, args), ref, args, dylam,
                             successes=True)
        theory.weighted_policy_ascent(skills, watch, n_iterations=n_iterations, step_size=3.0,
                                      n_episodes=10, seed=seed)
    for k, (label, n, r_min, r_max, width, E, tau, n_episodes) in enumerate(streams,
                                                                             len(loops) + 1):
        where = f"{check} failed on case {k} of {total} ({label})"
        args = {"n": n, "r_min": r_min, "r_max": r_max, "min_width": width, "queue_len": E,
                "tau": tau, "eps": 1e-4}
        ref = REFERENCES[check](*copy.deepcopy(list(args.values())))
        watch = _RangesWatch(where, call_checked(where, cls, args), ref, args)
        drift = rng.normal(0.0, 0.3, n)
        for episode in range(n_episodes):
            watch.add_episode(rng.normal(drift * episode, 1.0 + np.arange(n)))
            for _ in range(rng.choice(3, p=[0.2, 0.6, 0.2])):
                watch.update()
    return f"{check}: passed on {total} random cases"


CHECKS = {name: globals()[name] for name in REFERENCES}


def attempt(check, fn):
    """What an exercise cell prints: ``check(fn)``'s verdict in one line, without stopping
    the notebook. A stub that still raises ``NotImplementedError`` is "not written yet"; a
    wrong answer prints the checker's diagnosis. Returns True only when ``fn`` passes."""
    name = check.__name__
    try:
        verdict = check(fn)
    except ExerciseError as e:
        if "NotImplementedError" in str(e):
            print(f"{name}: not written yet (replace `raise NotImplementedError` with your code "
                  "and run the cell again)")
        else:
            print(f"{name}: {e}")
        return False
    print(verdict)
    return True
