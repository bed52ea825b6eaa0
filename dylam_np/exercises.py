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
        add, update = method_of(where, obj, "add_episode"), method_of(where, obj, "update")
        start, speed, reuse = rng.uniform(-0.3, 0.5, n), rng.uniform(0.5, 2.0, n), np.zeros(n)
        updates = 0
        for episode in range(n_episodes + 1):
            if episode:  # each component drifts from near R_min to past R_max, noisily
                level = start + (1.3 - start) * (episode / n_episodes) ** speed
                level = level + 0.2 * rng.standard_normal(n)
                returns = r_min + (r_max - r_min) * level
                if "reuses" in label:
                    reuse[...] = returns
                    returns = reuse
                ref.add_episode(returns.copy())
                call_checked(where + f", episode {episode}", add, {"returns": returns})
            for _ in range(1 if episode == 0 else rng.choice(3, p=[0.3, 0.55, 0.15])):
                updates += 1
                step = f"{where}, update {updates} after {episode} episode" + "s" * (episode != 1)
                compare_outputs(step, ("weights",), ref.update(), call_checked(step, update, {}))
    return f"check_dylam_update: passed on {len(cases)} random cases"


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
