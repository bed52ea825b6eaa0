"""Chapter 2's exercises: the Linear and Tanh backward passes, the categorical log-probability gradient, per-component GAE, the clipped surrogate, a Q-decomposition.

Each ``check_*`` runs the student's function and the library's on the same seeded inputs
(``checking.py`` says how); ``REFERENCES`` maps each to the library code it compares with."""
import copy

import numpy as np

from ... import theory
from .checking import SURROGATE_MIN_MAX, REFERENCES, call_checked, compare_outputs, run_cases
from ...core.buffers import gae as _lib_gae
from ...core.distributions import Categorical
from ...core.nn import Linear, Tanh
from ...core.ppo import clipped_surrogate as _lib_surrogate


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
REFERENCES.update({
    "check_linear_backward": _ref_linear_backward,
    "check_tanh_backward": _ref_tanh_backward,
    "check_categorical_log_prob_grad": _ref_categorical,
    "check_gae": _ref_gae,
    "check_clipped_surrogate": lambda new, old, rhat, c: _lib_surrogate(new, old, rhat, c)[:2],
    "check_q_decomposition": _ref_q_values,
})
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
    return run_cases("check_linear_backward", fn, cases, REFERENCES["check_linear_backward"], ("dx", "dW", "db"))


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
    return run_cases("check_tanh_backward", fn, cases, REFERENCES["check_tanh_backward"], ("grad_in",))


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
    return run_cases("check_categorical_log_prob_grad", fn, cases, REFERENCES["check_categorical_log_prob_grad"], ("log_prob", "grad"))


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
    return run_cases("check_gae", fn, cases, REFERENCES["check_gae"], ("advantages",),
                     slips=_gae_slips)


def _gae_variant(rewards, values, terminated, truncated, gamma, gae_lambda, bootstrap=None,
                 stop=None, lam=None):
    """GAE with one of its parts changed: the bootstrap mask, the mask that stops the
    recursion, or the recursion's ``gamma gae_lambda``."""
    T = rewards.shape[0]
    boot = (1.0 - (terminated if bootstrap is None else bootstrap).astype(float))[..., None]
    ends = (terminated | truncated) if stop is None else stop
    goes_on = (1.0 - ends.astype(float))[..., None]
    decay = gamma * (gae_lambda if lam is None else lam)
    out, last = np.zeros_like(rewards), np.zeros_like(rewards[0])
    for t in reversed(range(T)):
        last = rewards[t] + gamma * values[t + 1] * boot[t] - values[t] + decay * goes_on[t] * last
        out[t] = last
    return out


def _gae_slips(rewards, values, terminated, truncated, gamma, gae_lambda):
    """GAE's classic slips, as ``[(advantages, what)]``."""
    never = np.zeros_like(terminated)
    both = terminated | truncated
    args = (rewards, values, terminated, truncated, gamma, gae_lambda)
    return [
        (_gae_variant(*args, bootstrap=never), "GAE bootstraps through a terminal: at a "
         "terminated step delta_t = r_t - V(s_t), with no gamma V(s_{t+1}) (ch2, \"The advantage estimate: GAE\")"),
        (_gae_variant(*args, bootstrap=both), "a truncated step treated as terminal: an episode "
         "cut by the time limit still has a future, so delta_t keeps gamma V(s_{t+1}); only the "
         "recursion stops there"),
        (_gae_variant(*args, stop=terminated), "you let only terminated stop the recursion; a "
         "truncated step ends it too: there the next row is another episode's, so A_t = "
         "delta_t at a truncated step as well (its delta_t still bootstraps)"),
        (_gae_variant(*args, stop=never), "the recursion runs across episode ends: A_t = delta_t "
         "where the episode ended at t (terminated or truncated)"),
        (_gae_variant(*args, lam=1.0), "gae_lambda left out of the recursion: A_t = delta_t + "
         "gamma gae_lambda A_{t+1}"),
    ]


_CLIP = "(Eq. 2.14; Eq. 4.13 with the weighted advantage)"


def _surrogate_slips(new_log_prob, old_log_prob, rhat, clip_coef):
    """The clipped surrogate's known slips: each ``((loss, grad), what)``."""
    B, c = len(rhat), clip_coef
    ratio = np.exp(new_log_prob - old_log_prob)
    a, b = -rhat * ratio, -rhat * np.clip(ratio, 1.0 - c, 1.0 + c)  # unclipped, clipped
    inside = (ratio > 1.0 - c) & (ratio < 1.0 + c)
    loss, grad = np.maximum(a, b).mean(), np.where(a >= b, a, 0.0) / B
    wins = ("where the unclipped term is the larger (r < 1 - c with rhat > 0, r > 1 + c "
            "with rhat < 0) its gradient flows")
    return [((b.mean(), np.where(inside, a, 0.0) / B),
             "the clip without the max: you clip the ratio and drop the unclipped term; the "
             f"loss is mean(max(-rhat r, -rhat clip(r, 1 - c, 1 + c))) {_CLIP}, and {wins}"),
            ((np.minimum(a, b).mean(), np.where(a <= b, a, 0.0) / B), f"{SURROGATE_MIN_MAX} {_CLIP}"),
            ((loss, np.where(inside, a, 0.0) / B),
             "the clip mask from the ratio alone: the gradient is 0 only where the clipped term "
             f"is the larger (r > 1 + c with rhat > 0, r < 1 - c with rhat < 0); {wins}"),
            ((loss, np.where(a >= b, a * inside, a) / B),
             "the clip mask on the wrong side: the gradient is 0 where the clip binds, r > 1 + "
             f"c with rhat > 0 and r < 1 - c with rhat < 0 {_CLIP}; {wins}"),
            ((loss, a / B), "the clip mask is missing: the gradient is 0 where the clipped term "
                            f"is the larger, the clip binds {_CLIP}"),
            ((loss, grad * B), "the loss is a mean over the batch, so each entry of the "
                               "gradient carries 1/B"),
            ((loss, np.where(a >= b, -rhat, 0.0) / B),
             "that is d loss / d r; d r / d new_log_prob = r, so the gradient with respect to "
             "new_log_prob carries a factor r"),
            ((-loss, -grad),
             "a sign flip of the loss: you return the objective L^CLIP and its gradient, the "
             "quantity PPO climbs; return the loss -L^CLIP, minus the objective, and its "
             "gradient, which gradient descent minimises"),
            ((-loss, grad),
             "a sign flip of the loss alone: your gradient is the loss's, but the value you "
             "return is the objective L^CLIP; the loss is -L^CLIP, minus the objective"),
            ((loss, -grad),
             "a sign flip of the gradient: your loss is -L^CLIP, but your gradient is the "
             "objective's, d L^CLIP / d new_log_prob; return the loss's, its negative")]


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
    return run_cases("check_clipped_surrogate", fn, cases, REFERENCES["check_clipped_surrogate"],
                     ("loss", "grad"), slips=_surrogate_slips)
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
