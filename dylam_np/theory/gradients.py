"""The softmax policy, its objective ``J`` and the Policy Gradient theorem, exactly (Section 2.4,
Theorem 2.4.1), with the weighted critics of Theorem 4.1.1; and the sampled score-function
estimate of Eq. (2.8) and the KL of Eq. (2.13), whose point is to converge to the exact ones."""
from __future__ import annotations

import numpy as np

from .mdp import FiniteMDP, Q_pi, V_pi, check_lam, discounted_state_distribution
from .sampling import inverse_cdf


def softmax_policy(theta) -> np.ndarray:
    """The tabular softmax policy pi_theta of Eq. (2.8); any theta.

    pi_theta(a|s) = exp(theta[s, a]) / sum_b exp(theta[s, b]), computed with the row maximum
    subtracted so that large logits do not overflow.
    """
    theta = np.asarray(theta, dtype=np.float64)
    z = np.exp(theta - theta.max(axis=1, keepdims=True))
    return z / z.sum(axis=1, keepdims=True)


def J(mdp: FiniteMDP, theta, lam=None):
    """Performance J(theta) = sum_s mu0(s) V(s) maximised in Eq. (2.7); needs gamma < 1.

    Returns the per-component J_i, shape (N,), or the scalar sum_i lam_i J_i if ``lam`` is given.
    """
    J_i = V_pi(mdp, softmax_policy(theta)) @ mdp.mu0
    return J_i if lam is None else float(check_lam(mdp, lam) @ J_i)


def policy_gradient_from_q(p, pi, q, form="integral") -> np.ndarray:
    """Policy Gradient theorem, Eq. (2.8), for the tabular softmax, given p_pi and Q; needs gamma < 1.

    For the softmax, only theta[s, :] moves pi(.|s), and
        d pi(a|s) / d theta[s, b]     = pi(a|s) (1[a = b] - pi(b|s))
        d log pi(a|s) / d theta[s, b] = 1[a = b] - pi(b|s).
    form="integral" (first line of Eq. 2.8):
        grad[s, b] = p(s) sum_a  d pi(a|s)/d theta[s, b]  Q(s, a)
    form="score" (second line, the expectation written as an exact sum):
        grad[s, b] = p(s) sum_a pi(a|s)  d log pi(a|s)/d theta[s, b]  Q(s, a)
    ``q`` may carry leading axes (one gradient per component): shape (..., S, A) -> (..., S, A).
    """
    p, pi, q = (np.asarray(x, dtype=np.float64) for x in (p, pi, q))
    dlogpi = np.eye(pi.shape[1])[None] - pi[:, None, :]  # [s, a, b]
    if form == "integral":
        dpi = pi[:, :, None] * dlogpi  # [s, a, b]
        return p[:, None] * np.einsum("xab,...xa->...xb", dpi, q)
    if form == "score":
        return p[:, None] * np.einsum("xa,xab,...xa->...xb", pi, dlogpi, q)
    raise ValueError(f"form must be 'integral' or 'score', got form={form!r}")


def policy_gradient(mdp: FiniteMDP, theta, form="integral") -> np.ndarray:
    """Exact per-component gradients grad J_i(theta), Eq. (2.8) applied to each Q_i; needs gamma < 1.

    Returns shape (N, S, A): row i is the gradient of J_i, the performance of reward r_i alone.
    """
    pi = softmax_policy(theta)
    return policy_gradient_from_q(discounted_state_distribution(mdp, pi), pi, Q_pi(mdp, pi), form)


def weighted_policy_gradient(mdp: FiniteMDP, theta, lam, form="integral") -> np.ndarray:
    """Extended Policy Gradient theorem, Theorem 4.1.1 / Eq. (4.1); needs gamma < 1.

    Plugs the weighted sum of per-component action values, sum_i lam_i Q_i(s, a), into the
    Policy Gradient theorem in place of Q(s, a). Theorem 4.1.1 says this is the gradient of the
    composed performance sum_i lam_i J_i (the tests check it against the composed-reward MDP and
    against finite differences). Returns shape (S, A).
    """
    lam = check_lam(mdp, lam)
    pi = softmax_policy(theta)
    q_weighted = np.tensordot(lam, Q_pi(mdp, pi), axes=1)  # sum_i lam_i Q_i, (S, A)
    return policy_gradient_from_q(discounted_state_distribution(mdp, pi), pi, q_weighted, form)


def sample_policy_gradient(mdp: FiniteMDP, theta, rng, n_episodes, max_steps=1000) -> np.ndarray:
    """Score-function estimates of Eq. (2.8), one per sampled episode of pi_theta; needs gamma < 1.

    An episode s_0, a_0, r_1, s_1, a_1, r_2, ... from mu0 gives, per reward component,

        g = sum_t gamma^t grad log pi_theta(a_t|s_t) G_t,   G_t = sum_{k>=t} gamma^(k-t) r_{k+1},

    the second line of Eq. (2.8) with the expectation over s ~ p_pi and a ~ pi_theta replaced
    by the states and actions of one episode (the gamma^t is the weighting of the
    unnormalised p_pi) and Q_pi(s_t, a_t) by its unbiased sample G_t (REINFORCE). So E[g] is
    exactly ``policy_gradient(mdp, theta)``, up to the gamma^max_steps of the episodes cut at
    ``max_steps``. For the softmax, grad log pi(a|s) is 1[a = b] - pi(b|s) in row s of theta.
    The sum is regrouped to run forward in time, g = sum_k gamma^k r_{k+1} e_k with
    e_k = sum_{t<=k} grad log pi(a_t|s_t) (the same terms, summed over k instead of t).
    Episodes run vectorised. Returns shape (n_episodes, N, S, A).
    """
    theta = np.asarray(theta, dtype=np.float64)
    pi = softmax_policy(theta)
    S, A, N = mdp.n_states, mdp.n_actions, mdp.n_components
    terminal = np.zeros(S, bool) if mdp.terminal is None else mdp.terminal
    cum_pi, cum_P = np.cumsum(pi, axis=1), np.cumsum(mdp.P, axis=2)
    s = inverse_cdf(rng, np.broadcast_to(np.cumsum(mdp.mu0), (n_episodes, S)))
    e = np.zeros((n_episodes, S, A))  # running sum of grad log pi over the episode so far
    g = np.zeros((n_episodes, N, S, A))
    discount = np.ones(n_episodes)
    alive = ~terminal[s]
    for _ in range(max_steps):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        s_idx = s[idx]
        a = inverse_cdf(rng, cum_pi[s_idx])
        s_next = inverse_cdf(rng, cum_P[s_idx, a])
        e[idx, s_idx] += np.eye(A)[a] - pi[s_idx]  # grad log pi(a_t|s_t), in row s_t of theta
        reward = discount[idx, None] * mdp.R[:, s_idx, a, s_next].T  # gamma^k r_{k+1}, (m, N)
        g[idx] += reward[:, :, None, None] * e[idx][:, None]
        discount[idx] *= mdp.gamma
        s[idx] = s_next
        alive[idx] = ~terminal[s_next]
    return g


def kl_divergence(p, q) -> np.ndarray:
    """KL[p || q] = sum_a p(a) log(p(a) / q(a)) along the last axis, the divergence bounded in Eq. (2.13).

    ``p`` and ``q`` are probability vectors (rows of a tabular policy, or
    ``core.distributions.Categorical.probs``) of the same shape (..., A); terms with p(a) = 0 count
    0. Returns shape (...,); ``inf`` where q(a) = 0 < p(a). Eq. (2.13) takes p = pi_old and
    q = pi_theta, averaged over the visited states.
    """
    p, q = np.asarray(p, dtype=np.float64), np.asarray(q, dtype=np.float64)
    if p.shape != q.shape:
        raise ValueError(f"p and q must have the same shape, got {p.shape} and {q.shape}")
    with np.errstate(divide="ignore"):
        terms = np.where(p > 0, p * (np.log(np.where(p > 0, p, 1.0)) - np.log(q)), 0.0)
    return terms.sum(axis=-1)
