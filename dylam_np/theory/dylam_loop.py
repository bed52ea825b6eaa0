"""DyLam on exact policy gradients: the numerical study of Theorem 4.2.1 (Eq. 4.8), when the
dynamic gradient is the static one (``dylam_gap_study``), and DyLam in the loop, exact
policy-gradient ascent whose weights come from sampled returns (``weighted_policy_ascent``). Both
sample on purpose: Theorem 4.2 is a statement about sampled returns."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .examples import fig3_mdp
from .gradients import J, policy_gradient, softmax_policy, weighted_policy_gradient
from .mdp import FiniteMDP
from .sampling import expected_episode_return, sample_episode_returns


def smoothed_return_noise(queue_len, tau) -> float:
    """Steady-state std(Rbar_t) / std(one episode return), Eq. (4.5); i.i.d. episodes.

    With one update per episode, R_t is the mean of the last E returns G and Rbar_t the moving
    average of Eq. (4.5) over R_t, so Rbar_t = sum_k w_k G_{t-k} with w = [(1 - tau) tau^k]
    convolved with the box [1/E] * E, and std(Rbar) / std(G) = sqrt(sum_k w_k^2).
    tau = 0 gives 1 / sqrt(E); E = 1 gives sqrt((1 - tau) / (1 + tau)). This is the noise that
    Theorem 4.2.1's conditions (E >> 1, tau (R_t - R_{t-1}) ~ 0) ask to be small.
    """
    horizon = 1 if tau == 0 else int(np.ceil(np.log(1e-12) / np.log(tau)))
    ema = (1 - tau) * tau ** np.arange(horizon)
    w = np.convolve(ema, np.full(int(queue_len), 1 / queue_len))
    return float(np.sqrt(np.sum(w**2)))


@dataclass
class GapStudy:
    """Measured numbers of ``dylam_gap_study`` (Theorem 4.2.1); arrays are indexed [E, tau]."""

    queue_lens: tuple  # the reward-queue lengths E studied
    taus: tuple  # the smoothing factors tau studied
    expected_returns: np.ndarray  # (N,) true expected undiscounted returns of the fixed policy
    lam_star: np.ndarray  # (N,) Eqs. 4.6-4.7 applied to expected_returns: the static weights
    grad_norms: np.ndarray  # (N,) ||grad J_i||_2 of the exact per-component gradients
    mean_change: np.ndarray  # mean ||lam_t - lam_{t-1}||_1 between consecutive updates
    mean_distance: np.ndarray  # mean ||lam_t - lam*||_1
    mean_gap: np.ndarray  # mean ||sum_i (lam_t,i - lam*_i) grad J_i||_2
    mean_bound: np.ndarray  # mean of the bound ||lam_t - lam*||_1 * max_i ||grad J_i||_2
    max_bound_ratio: float  # max over every update of gap / bound (<= 1 by the triangle inequality)

    def slope_in_E(self, tau) -> float:
        """Least-squares slope of log(mean gap) against log(E) at smoothing ``tau`` (Eq. 4.8's E >> 1)."""
        j = self.taus.index(tau)
        return float(np.polyfit(np.log(self.queue_lens), np.log(self.mean_gap[:, j]), 1)[0])


def dylam_gap_study(mdp=None, theta=None, r_min=(0.0, 0.0), r_max=(1.0, 1.0),
                    queue_lens=(1, 5, 10, 50), taus=(0.0, 0.9, 0.99),
                    n_updates=1000, n_seeds=8, burn_in=0, seed=0) -> GapStudy:
    """Numerical study of Theorem 4.2.1 / Eq. (4.8) with the real DyLam update; needs a terminal state.

    Not a proof. A fixed policy pi_theta plays episodes of an episodic MDP (default: Fig. 3,
    with a policy that prefers a0 so that the expected returns are unequal); each episode's
    undiscounted per-component return goes into ``dylam_np.weighting.DyLam``'s reward queue,
    followed by one weight update (Eqs. 4.5-4.7), for every queue length E and smoothing tau.
    From the first full queue on (plus ``burn_in`` updates skipped, to look at the steady
    state only), for ``n_updates`` updates and ``n_seeds`` episode streams (stream k is shared
    by every (E, tau), so the comparisons use common random numbers), it measures
      (i)   ||lam_t - lam_{t-1}||_1, how much the weights jump per update;
      (ii)  ||lam_t - lam*||_1, where lam* is Eqs. 4.6-4.7 at the true expected returns;
      (iii) ||sum_i (lam_t,i - lam*_i) grad J_i||_2, the gap between the dynamic and the static
            policy gradient, from the exact per-component gradients of Eq. (2.8).
    The bound (iii) <= (ii) * max_i ||grad J_i||_2 is the triangle inequality
    ||sum_i d_i g_i||_2 <= sum_i |d_i| ||g_i||_2 <= ||d||_1 max_i ||g_i||_2.
    The policy is fixed, so lam* is fixed: the study isolates the sampling noise of the queue,
    which is what E >> 1 and tau -> 1 are meant to remove (in training the policy moves too).
    """
    from ..weighting import DyLam  # the real update, not a re-typed copy

    mdp = fig3_mdp() if mdp is None else mdp
    if theta is None:  # prefer a0 everywhere: mostly S0 -> S1 -> S_F, so R1 is earned more often
        theta = np.zeros((mdp.n_states, mdp.n_actions))
        theta[:, 0] = 1.0
    pi = softmax_policy(theta)
    r_min, r_max = np.asarray(r_min, float), np.asarray(r_max, float)

    expected = expected_episode_return(mdp, pi)
    oracle = DyLam(r_min, r_max, queue_len=1, tau=0.0)  # one "episode" = the true mean
    oracle.add_episode(expected)
    lam_star = np.array(oracle.update(), dtype=np.float64)
    grads = policy_gradient(mdp, theta).reshape(mdp.n_components, -1)  # rows: grad J_i
    grad_norms = np.linalg.norm(grads, axis=1)

    shape = (len(queue_lens), len(taus))
    change, distance, gap, bound = (np.zeros(shape) for _ in range(4))
    max_ratio = 0.0
    streams = [sample_episode_returns(mdp, pi, np.random.default_rng([seed, k]),
                                      max(queue_lens) + burn_in + n_updates)
               for k in range(n_seeds)]
    for e, E in enumerate(queue_lens):
        for j, tau in enumerate(taus):
            for returns in streams:
                dylam = DyLam(r_min, r_max, queue_len=E, tau=tau)
                lams = []
                for k in range(E + burn_in + n_updates):
                    dylam.add_episode(returns[k])
                    lam = np.array(dylam.update(), dtype=np.float64)
                    if k >= E - 1 + burn_in:  # the queue is full: DyLam's weights are live
                        lams.append(lam)
                lams = np.array(lams)  # (n_updates + 1, N)
                d = lams - lam_star
                g = np.linalg.norm(d @ grads, axis=1)
                b = np.abs(d).sum(axis=1) * grad_norms.max()
                change[e, j] += np.abs(np.diff(lams, axis=0)).sum(axis=1).mean() / n_seeds
                distance[e, j] += np.abs(d).sum(axis=1).mean() / n_seeds
                gap[e, j] += g.mean() / n_seeds
                bound[e, j] += b.mean() / n_seeds
                max_ratio = max(max_ratio, float(np.max(g / np.maximum(b, 1e-300))))
    return GapStudy(tuple(queue_lens), tuple(taus), expected, lam_star, grad_norms,
                    change, distance, gap, bound, max_ratio)


@dataclass
class AscentHistory:
    """What ``weighted_policy_ascent`` measured; row k is iteration k (arrays are float64)."""

    theta: np.ndarray  # (K + 1, S, A) softmax parameters before iteration k (last: after all)
    lam: np.ndarray  # (K, N) the weights used by iteration k's step
    sampled_returns: np.ndarray  # (K, n_episodes, N) the episodes of iteration k, fed to RQ
    J: np.ndarray  # (K + 1, N) exact discounted J_i(theta_k), what the ascent climbs
    expected_returns: np.ndarray  # (K + 1, N) exact undiscounted E[G_i], what RQ estimates


def weighted_policy_ascent(mdp: FiniteMDP, weighting, n_iterations, step_size, n_episodes,
                           seed, theta=None) -> AscentHistory:
    """Eq. (2.7) ascent on Theorem 4.1.1's exact gradient, lambda from sampled episodes (Algorithm 4's order); episodic.

    Each iteration k, in the order of Algorithm 4 (run the policy, fill the reward queue, move
    lambda, update the actor), with an exact gradient in place of PPO's minibatch estimate:

    1. play ``n_episodes`` episodes of pi_theta_k and push each one's undiscounted
       per-component return into the weighting (``weighting.add_episode``: the queue RQ);
    2. ``lam_k = weighting.update()`` (Eqs. 4.5-4.7 for ``weighting.DyLam``; fixed for
       ``weighting.StaticWeights``);
    3. ``theta_k+1 = theta_k + step_size * weighted_policy_gradient(mdp, theta_k, lam_k)``,
       i.e. Eq. 2.7 with sum_i lam_k,i grad J_i (Eq. 4.1).

    Only step 1 is random (the generator ``np.random.default_rng(seed)``); with static weights
    the path of theta does not depend on the seed. ``theta`` defaults to zeros (the uniform
    policy). The weighting object is updated in place (its ``history`` grows).
    """
    rng = np.random.default_rng(seed)
    theta = np.zeros((mdp.n_states, mdp.n_actions)) if theta is None else np.array(theta, float)
    thetas, lams, sampled = [theta.copy()], [], []
    for _ in range(int(n_iterations)):
        returns = sample_episode_returns(mdp, softmax_policy(theta), rng, int(n_episodes))
        for g in returns:
            weighting.add_episode(g)
        lam = np.array(weighting.update(), dtype=np.float64)
        theta = theta + step_size * weighted_policy_gradient(mdp, theta, lam)
        thetas.append(theta.copy())
        lams.append(lam)
        sampled.append(returns)
    thetas = np.array(thetas)
    J_i = np.array([J(mdp, th) for th in thetas])
    expected = np.array([expected_episode_return(mdp, softmax_policy(th)) for th in thetas])
    return AscentHistory(thetas, np.array(lams).reshape(-1, mdp.n_components),
                         np.array(sampled).reshape(len(lams), int(n_episodes), -1), J_i, expected)
