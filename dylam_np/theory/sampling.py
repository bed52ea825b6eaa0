"""Episodes of a finite MDP and their undiscounted returns, the quantities DyLam weighs (Section
4.2): sampled (``sample_episode_returns``) and exact (``expected_episode_return``); and tabular
Q-learning (Section 2.3), the sampled counterpart of ``Q_pi``."""
from __future__ import annotations

import numpy as np

from .mdp import FiniteMDP, check_lam, check_policy, policy_matrices


def inverse_cdf(rng, cum):
    """One draw per row of cumulative probabilities ``cum[m, K]`` (rows may sum to < 1 by round-off)."""
    u = rng.random(len(cum)) * cum[:, -1]
    return np.minimum((u[:, None] >= cum).sum(axis=1), cum.shape[1] - 1)


def sample_episode_returns(mdp: FiniteMDP, pi, rng, n_episodes, discount=1.0, max_steps=10_000):
    """Sampled per-component returns sum_t discount^t r_i of Eq. (2.1); discount=1 needs a terminal state.

    Runs ``n_episodes`` independent episodes from mu0 under ``pi`` (all at once, vectorised) and
    returns their per-component returns, shape (n_episodes, N). With ``discount=1`` (the
    undiscounted episode return DyLam puts in its reward queue) the MDP must have terminal
    states; an episode that has not terminated after ``max_steps`` is cut there (with
    discount < 1 pick ``max_steps`` so that discount^max_steps is negligible).
    """
    pi = check_policy(mdp, pi)
    if discount == 1 and (mdp.terminal is None or not mdp.terminal.any()):
        raise ValueError("undiscounted returns (discount=1) need an MDP with a terminal state")
    terminal = np.zeros(mdp.n_states, bool) if mdp.terminal is None else mdp.terminal
    cum_pi = np.cumsum(pi, axis=1)
    cum_P = np.cumsum(mdp.P, axis=2)

    s = inverse_cdf(rng, np.broadcast_to(np.cumsum(mdp.mu0), (n_episodes, mdp.n_states)))
    returns = np.zeros((n_episodes, mdp.n_components))
    weight = np.ones(n_episodes)
    alive = ~terminal[s]
    for _ in range(max_steps):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        a = inverse_cdf(rng, cum_pi[s[idx]])
        s_next = inverse_cdf(rng, cum_P[s[idx], a])
        returns[idx] += weight[idx, None] * mdp.R[:, s[idx], a, s_next].T
        weight[idx] *= discount
        s[idx] = s_next
        alive[idx] = ~terminal[s_next]
    return returns


def expected_episode_return(mdp: FiniteMDP, pi) -> np.ndarray:
    """Expected undiscounted return E[sum_t r_i] per component, Eq. (2.1) at gamma = 1; episodic.

    Assumes an episodic MDP whose policy reaches a terminal state with probability 1. Then the
    Bellman equation (2.3) with gamma = 1 restricted to the non-terminal states T,
    (I - P_pi[T, T]) v = r_pi[T], has a unique solution (terminal values are 0), and the
    expected return is mu0 @ v. Raises ValueError when the policy is not proper.
    Returns shape (N,): the "true" R_t of Eq. (4.5) that a full reward queue estimates.
    """
    if mdp.terminal is None or not mdp.terminal.any():
        raise ValueError("the undiscounted return needs an episodic MDP with a terminal state")
    P_pi, r_pi = policy_matrices(mdp, pi)
    live = ~mdp.terminal  # the non-terminal states T
    P_live = P_pi[np.ix_(live, live)]
    # The policy is proper iff the chain restricted to T leaks out: spectral radius < 1.
    if np.max(np.abs(np.linalg.eigvals(P_live))) > 1 - 1e-12:
        raise ValueError("the policy does not reach a terminal state with probability 1")
    v = np.linalg.solve(np.eye(live.sum()) - P_live, r_pi[:, live].T).T  # (N, |T|)
    return v @ mdp.mu0[live]


def q_learning(mdp: FiniteMDP, rng, n_steps, epsilon=0.2, step_exponent=0.8, lam=None,
               target_every=1, record_every=0):
    """Tabular Q-learning, the sampled form of Eq. (2.6) with epsilon-greedy exploration; needs gamma < 1.

    One agent walks the MDP from mu0 for ``n_steps`` steps, restarting from mu0 whenever it
    enters a terminal state. In state s it takes a uniformly random action with probability
    ``epsilon``, otherwise the greedy one (ties go to the lowest index), observes r and s' and
    moves one entry of the Q-table towards the sampled Bellman target of Eq. (2.6):

        Q(s, a) <- Q(s, a) + alpha_n (r + gamma max_a' Qbar(s', a') - Q(s, a)),

    with max_a' Qbar(s', .) = 0 for a terminal s'. The step is alpha_n = n^-step_exponent on
    the n-th visit of (s, a); an exponent in (0.5, 1] meets the Robbins-Monro conditions under
    which Q converges to Q* when every pair keeps being visited. ``Qbar`` is a *target
    table*, a copy of Q refreshed every ``target_every`` updates: 1 is plain Q-learning
    (Qbar = Q), larger values are the tabular form of DQN's target network. The reward is
    sum_i lam_i r_i (default: the plain sum), as in ``value_iteration``.

    Returns ``(Q, history)``: the final table (S, A), and the table after every
    ``record_every`` steps, shape (n_steps // record_every, S, A) (empty if 0).
    """
    lam = np.ones(mdp.n_components) if lam is None else check_lam(mdp, lam)
    S, A = mdp.n_states, mdp.n_actions
    terminal = np.zeros(S, bool) if mdp.terminal is None else mdp.terminal
    R = np.tensordot(lam, mdp.R, axes=1)  # (S, A, S), the composed reward
    cum_P = np.cumsum(mdp.P, axis=2)
    cum_mu0 = np.cumsum(mdp.mu0)
    explore, random_action, u_next = rng.random(n_steps), rng.integers(A, size=n_steps), rng.random(n_steps)
    Q, Q_bar, visits = np.zeros((S, A)), np.zeros((S, A)), np.zeros((S, A))
    history = []
    s = int(np.searchsorted(cum_mu0, rng.random() * cum_mu0[-1], side="right"))
    for t in range(n_steps):
        a = int(random_action[t]) if explore[t] < epsilon else int(np.argmax(Q[s]))
        row = cum_P[s, a]
        s_next = min(int(np.searchsorted(row, u_next[t] * row[-1], side="right")), S - 1)
        bootstrap = 0.0 if terminal[s_next] else Q_bar[s_next].max()
        visits[s, a] += 1
        Q[s, a] += visits[s, a] ** -step_exponent * (R[s, a, s_next] + mdp.gamma * bootstrap - Q[s, a])
        if target_every == 1:
            Q_bar = Q
        elif (t + 1) % target_every == 0:
            Q_bar = Q.copy()
        s = s_next
        if terminal[s]:  # the episode is over: start the next one
            s = int(np.searchsorted(cum_mu0, rng.random() * cum_mu0[-1], side="right"))
        if record_every and (t + 1) % record_every == 0:
            history.append(Q.copy())
    return Q, np.array(history).reshape(-1, S, A)
