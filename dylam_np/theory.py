"""Exact tabular tools for Chapters 2 and 4: finite MDPs, value functions, policy gradients.

Read this module next to Chapter 4. Everything here is *exact*: value functions come from a
linear solve, policy gradients from the Policy Gradient theorem summed over every state and
action, so the theorem checks in ``tests/`` compare numbers that are equal up to round-off,
not up to sampling noise. The exceptions sample on purpose: the Theorem 4.2 study, because
Theorem 4.2 is a statement about sampled returns, and the last section's sampled counterparts
of Chapter 2's exact quantities (tabular Q-learning, the score-function estimate of Eq. 2.8),
whose point is to converge to them.

Shapes (S states, A actions, N reward components)::

    P[s, a, s']        transition probabilities                     (S, A, S)
    R[i, s, a, s']     reward of component i for the transition     (N, S, A, S)
    mu0[s]             start distribution                           (S,)
    pi[s, a]           tabular policy pi(a|s)                       (S, A)
    theta[s, a]        softmax policy parameters                    (S, A)
    V[i, s], Q[i, s, a] per-component value functions               (N, S), (N, S, A)
    lam[i]             reward weights lambda                        (N,)

Two assumptions appear throughout; every docstring says which one it needs:

* **gamma < 1** (discounted): the Bellman linear system ``(I - gamma P_pi) V = r_pi`` is
  always solvable, with or without terminal states.
* **episodic with a terminal state** (gamma = 1): undiscounted returns are finite only if the
  policy reaches a terminal state with probability 1 (a "proper" policy). Terminal states are
  absorbing with zero reward, as ``S_F`` in Fig. 3.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_ATOL = 1e-10  # how far a probability row may be from summing to 1


# ---------------------------------------------------------------------------------------------
# The finite MDP (Section 2.1)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FiniteMDP:
    """A finite MDP (S, A, P, R) of Section 2.1 with N reward components; needs gamma < 1.

    Terminal states (``terminal[s]`` True) must be absorbing with zero reward: every action
    leads back to ``s`` and earns nothing, like ``S_F`` in Fig. 3. ``gamma`` is the discount of
    the value functions and policy gradients; the undiscounted episode return that DyLam
    weighs (gamma = 1) has its own solver, ``expected_episode_return``.
    """

    P: np.ndarray  # (S, A, S)   P[s, a, s'] = Pr(s' | s, a)
    R: np.ndarray  # (N, S, A, S) R[i, s, a, s'] = reward of component i
    mu0: np.ndarray  # (S,)      start distribution
    gamma: float  # discount factor, in [0, 1)
    terminal: np.ndarray | None = None  # (S,) bool, absorbing zero-reward states
    reward_names: tuple[str, ...] | None = None  # one name per component
    state_names: tuple[str, ...] | None = None  # one name per state

    def __post_init__(self):
        P = np.asarray(self.P, dtype=np.float64)
        R = np.asarray(self.R, dtype=np.float64)
        mu0 = np.asarray(self.mu0, dtype=np.float64)
        if P.ndim != 3 or P.shape[0] != P.shape[2]:
            raise ValueError(f"P must have shape (S, A, S), got {P.shape}")
        S, A, _ = P.shape
        if R.ndim == 3:  # a single component given as R[s, a, s']
            R = R[None]
        if R.ndim != 4 or R.shape[1:] != (S, A, S):
            raise ValueError(f"R must have shape (N, {S}, {A}, {S}), got {R.shape}")
        if not np.all(np.isfinite(P)) or P.min() < 0:
            s, a, s2 = np.argwhere(~(P >= 0))[0]
            raise ValueError(f"P[{s}, {a}, {s2}] = {P[s, a, s2]} is not a probability")
        row_sums = P.sum(axis=2)
        bad = np.argwhere(np.abs(row_sums - 1) > _ATOL)
        if len(bad):
            s, a = bad[0]
            raise ValueError(f"P[{s}, {a}, :] sums to {row_sums[s, a]:.12g}, not 1")
        if not np.all(np.isfinite(R)):
            i, s, a, s2 = np.argwhere(~np.isfinite(R))[0]
            raise ValueError(f"R[{i}, {s}, {a}, {s2}] = {R[i, s, a, s2]} is not finite")
        if mu0.shape != (S,):
            raise ValueError(f"mu0 must have shape ({S},), got {mu0.shape}")
        if not np.all(np.isfinite(mu0)) or mu0.min() < 0 or abs(mu0.sum() - 1) > _ATOL:
            raise ValueError(f"mu0 must be a probability vector, got {mu0} (sum {mu0.sum():.12g})")
        gamma = float(self.gamma)
        if not 0 <= gamma < 1:
            raise ValueError(f"gamma must be in [0, 1), got gamma={self.gamma!r}")
        terminal = self.terminal
        if terminal is not None:
            terminal = np.asarray(terminal, dtype=bool)
            if terminal.shape != (S,):
                raise ValueError(f"terminal must have shape ({S},), got {terminal.shape}")
            for s in np.flatnonzero(terminal):
                if not np.allclose(P[s, :, s], 1, rtol=0, atol=_ATOL):
                    raise ValueError(f"terminal state {s} is not absorbing: "
                                     f"P[{s}, :, {s}] = {P[s, :, s]}")
                if np.any(R[:, s] != 0):
                    raise ValueError(f"terminal state {s} has non-zero reward R[:, {s}]")
        if self.reward_names is not None and len(self.reward_names) != R.shape[0]:
            raise ValueError(f"reward_names {self.reward_names!r} must name {R.shape[0]} components")
        for name, value in dict(P=P, R=R, mu0=mu0, gamma=gamma, terminal=terminal).items():
            object.__setattr__(self, name, value)  # store the validated, converted arrays

    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def n_actions(self) -> int:
        return self.P.shape[1]

    @property
    def n_components(self) -> int:
        return self.R.shape[0]

    def expected_reward(self) -> np.ndarray:
        """Expected one-step reward r[i, s, a] = sum_s' P[s, a, s'] R[i, s, a, s'], Eq. (2.3)."""
        return np.einsum("xaz,ixaz->ixa", self.P, self.R)


def check_policy(mdp: FiniteMDP, pi) -> np.ndarray:
    """Validate a tabular policy pi[s, a] = pi(a|s) for ``mdp`` (Section 2.1); any MDP."""
    pi = np.asarray(pi, dtype=np.float64)
    if pi.shape != (mdp.n_states, mdp.n_actions):
        raise ValueError(f"pi must have shape ({mdp.n_states}, {mdp.n_actions}), got {pi.shape}")
    sums = pi.sum(axis=1)
    if not np.all(np.isfinite(pi)) or pi.min() < 0 or np.any(np.abs(sums - 1) > _ATOL):
        s = int(np.argmax(np.abs(sums - 1)))
        raise ValueError(f"pi[{s}, :] = {pi[s]} (sum {sums[s]:.12g}) is not a probability vector")
    return pi


def compose_rewards(mdp: FiniteMDP, lam) -> FiniteMDP:
    """The composed-reward MDP with r = sum_i lam_i r_i (Section 4.1); any MDP.

    With it, the Russell-Zimdars decomposition reads
    ``Q_pi(compose_rewards(mdp, lam), pi)[0] == sum_i lam_i Q_pi(mdp, pi)[i]``.
    """
    lam = _check_lam(mdp, lam)
    R = np.tensordot(lam, mdp.R, axes=1)[None]  # (1, S, A, S)
    return FiniteMDP(mdp.P, R, mdp.mu0, mdp.gamma, mdp.terminal, ("composed",), mdp.state_names)


def _check_lam(mdp: FiniteMDP, lam) -> np.ndarray:
    lam = np.asarray(lam, dtype=np.float64)
    if lam.shape != (mdp.n_components,) or not np.all(np.isfinite(lam)):
        raise ValueError(f"lam must be {mdp.n_components} finite numbers, got {lam!r}")
    return lam


# ---------------------------------------------------------------------------------------------
# Value functions (Section 2.2)
# ---------------------------------------------------------------------------------------------


def policy_matrices(mdp: FiniteMDP, pi) -> tuple[np.ndarray, np.ndarray]:
    """P_pi[s, s'] and r_pi[i, s] of the Bellman equation (2.3) under policy pi; any MDP.

    P_pi[s, s'] = sum_a pi(a|s) P[s, a, s'],   r_pi[i, s] = sum_a pi(a|s) sum_s' P R_i.
    """
    pi = check_policy(mdp, pi)
    P_pi = np.einsum("xa,xaz->xz", pi, mdp.P)
    r_pi = np.einsum("xa,ixa->ix", pi, mdp.expected_reward())
    return P_pi, r_pi


def V_pi(mdp: FiniteMDP, pi) -> np.ndarray:
    """State values V_i(s) per component, Eqs. (2.1) and (2.3) solved exactly; needs gamma < 1.

    The Bellman equation V = r_pi + gamma P_pi V is linear, so V = (I - gamma P_pi)^-1 r_pi.
    Returns shape (N, S).
    """
    P_pi, r_pi = policy_matrices(mdp, pi)
    return np.linalg.solve(np.eye(mdp.n_states) - mdp.gamma * P_pi, r_pi.T).T


def Q_pi(mdp: FiniteMDP, pi, V=None) -> np.ndarray:
    """Action values Q_i(s, a) per component, Eq. (2.2) from V by one Bellman step; needs gamma < 1.

    Q_i(s, a) = sum_s' P[s, a, s'] (R_i[s, a, s'] + gamma V_i(s')). Returns shape (N, S, A).
    """
    V = V_pi(mdp, pi) if V is None else np.asarray(V, dtype=np.float64)
    return mdp.expected_reward() + mdp.gamma * np.einsum("xaz,iz->ixa", mdp.P, V)


def value_iteration(mdp: FiniteMDP, lam=None, tol=1e-12, max_iter=100_000):
    """Optimal V*(s) and Q*(s, a) of the reward sum_i lam_i r_i, Eqs. (2.4)-(2.6); needs gamma < 1.

    Iterates Q <- r + gamma P max_a' Q (Eq. 2.6 with V*(s) = max_a Q*(s, a)) until the update is
    below ``tol``; ``lam`` defaults to all ones (the plain sum of the components).
    Returns (V_star (S,), Q_star (S, A)).
    """
    lam = np.ones(mdp.n_components) if lam is None else _check_lam(mdp, lam)
    r = np.tensordot(lam, mdp.expected_reward(), axes=1)  # (S, A)
    V = np.zeros(mdp.n_states)
    for _ in range(max_iter):
        Q = r + mdp.gamma * mdp.P @ V  # Eq. (2.6)
        V_new = Q.max(axis=1)  # Eq. (2.4)
        if np.max(np.abs(V_new - V)) < tol:
            return V_new, r + mdp.gamma * mdp.P @ V_new
        V = V_new
    raise RuntimeError(f"value iteration did not converge in {max_iter} iterations")


def discounted_state_distribution(mdp: FiniteMDP, pi) -> np.ndarray:
    """The state weighting p_pi(s) of the Policy Gradient theorem, Eq. (2.8); needs gamma < 1.

    p_pi(s) = sum_t gamma^t Pr(S_t = s | S_0 ~ mu0, pi), i.e. p_pi = mu0^T (I - gamma P_pi)^-1.
    It is **unnormalised**: it sums to 1 / (1 - gamma). With this normalisation Eq. (2.8) holds
    with equality, grad J = sum_s p_pi(s) sum_a grad pi(a|s) Q(s, a), no constant in front
    (Sutton & Barto's "proportional to" hides the factor 1 / (1 - gamma) of the normalised one).
    """
    P_pi, _ = policy_matrices(mdp, pi)
    return np.linalg.solve((np.eye(mdp.n_states) - mdp.gamma * P_pi).T, mdp.mu0)


# ---------------------------------------------------------------------------------------------
# Softmax policy and the Policy Gradient theorem (Section 2.4, Theorem 2.4.1)
# ---------------------------------------------------------------------------------------------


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
    return J_i if lam is None else float(_check_lam(mdp, lam) @ J_i)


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
    lam = _check_lam(mdp, lam)
    pi = softmax_policy(theta)
    q_weighted = np.tensordot(lam, Q_pi(mdp, pi), axes=1)  # sum_i lam_i Q_i, (S, A)
    return policy_gradient_from_q(discounted_state_distribution(mdp, pi), pi, q_weighted, form)


# ---------------------------------------------------------------------------------------------
# Episodes and undiscounted returns (the quantities DyLam weighs, Section 4.2)
# ---------------------------------------------------------------------------------------------


def _inverse_cdf(rng, cum):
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

    s = _inverse_cdf(rng, np.broadcast_to(np.cumsum(mdp.mu0), (n_episodes, mdp.n_states)))
    returns = np.zeros((n_episodes, mdp.n_components))
    weight = np.ones(n_episodes)
    alive = ~terminal[s]
    for _ in range(max_steps):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        a = _inverse_cdf(rng, cum_pi[s[idx]])
        s_next = _inverse_cdf(rng, cum_P[s[idx], a])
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


# ---------------------------------------------------------------------------------------------
# Constructors: Fig. 3, Fig. 5 and random MDPs
# ---------------------------------------------------------------------------------------------


def fig3_mdp(gamma=0.9, p_move=0.8, p_finish=0.6) -> FiniteMDP:
    """The four-state, two-action MDP of Fig. 3 with terminal state S_F; gamma < 1, episodic.

    The figure is missing from the text; its caption fixes four states, two actions, and that
    any action in S_F leads to S_F (terminal). This reconstruction (states S0, S1, S2, S_F;
    actions a0, a1; start S0) gives it two reward components so the theorems have something
    to weigh: ``R1`` pays 1 for finishing from S1, ``R2`` pays 1 for finishing from S2::

        S0 --a0--> S1 (p_move)  | S2 (1 - p_move)
        S0 --a1--> S2 (p_move)  | S1 (1 - p_move)
        S1 --a0--> S_F (p_finish, r = (1, 0)) | S0 (1 - p_finish)
        S1 --a1--> S2
        S2 --a0--> S_F (p_finish, r = (0, 1)) | S0 (1 - p_finish)
        S2 --a1--> S1
        S_F --a0, a1--> S_F   (reward 0)

    Every episode that ends earns exactly one of (1, 0) or (0, 1), so the undiscounted episode
    returns of each component lie in [0, 1] and are as noisy as a coin flip: the natural DyLam
    ranges are [R_min, R_max] = [0, 1] for both (used by the Theorem 4.2 study).
    """
    S0, S1, S2, SF = range(4)
    P = np.zeros((4, 2, 4))
    R = np.zeros((2, 4, 2, 4))
    P[S0, 0, S1], P[S0, 0, S2] = p_move, 1 - p_move
    P[S0, 1, S2], P[S0, 1, S1] = p_move, 1 - p_move
    for s, i in ((S1, 0), (S2, 1)):  # finishing from S1 pays R1, from S2 pays R2
        P[s, 0, SF], P[s, 0, S0] = p_finish, 1 - p_finish
        R[i, s, 0, SF] = 1.0
    P[S1, 1, S2] = P[S2, 1, S1] = 1.0
    P[SF, :, SF] = 1.0
    return FiniteMDP(P, R, np.eye(4)[S0], gamma, np.eye(4, dtype=bool)[SF], ("R1", "R2"),
                     ("S0", "S1", "S2", "S_F"))


#: The grid world of Fig. 5 (our reconstruction; the figure is missing from the text).
#: Rows are printed top to bottom; x is the column, y counts rows from the bottom.
#: "S" start, "G" goal (terminal), "#" wall, "." free. The start is the free cell farthest
#: from the goal in both x and y, so both potentials start at their minimum -1.
GRID_WORLD_FIG5 = (
    "....G",
    ".#.#.",
    ".#...",
    "...#.",
    "S....",
)

#: Actions of the grid world: name and (dx, dy) move. Bumping into a wall or the border stays put.
GRID_ACTIONS = (("up", (0, 1)), ("right", (1, 0)), ("down", (0, -1)), ("left", (-1, 0)))


def grid_cells(layout=GRID_WORLD_FIG5):
    """The states of a grid-world layout (Fig. 5): free cells in reading order; any layout.

    Returns (cells, start, goal): ``cells[s] = (x, y)`` of state s, and the start and goal
    state indices. The environment ``envs.grid_world`` uses the same numbering.
    """
    height = len(layout)
    cells, start, goal = [], None, None
    for row, line in enumerate(layout):
        if len(line) != len(layout[0]):
            raise ValueError(f"layout row {row} has length {len(line)}, expected {len(layout[0])}")
        for x, ch in enumerate(line):
            if ch not in ".SG#":
                raise ValueError(f"layout cell {ch!r} at row {row}, column {x} is not one of '.SG#'")
            if ch == "#":
                continue
            if ch == "S":
                start = len(cells)
            if ch == "G":
                goal = len(cells)
            cells.append((x, height - 1 - row))
    if start is None or goal is None:
        raise ValueError("layout needs one 'S' (start) and one 'G' (goal)")
    return cells, start, goal


def grid_potentials(layout=GRID_WORLD_FIG5) -> np.ndarray:
    """Potentials phi_X, phi_Y of the Fig. 5 reward split (Section 2.7, potential-based); any layout.

    phi_X(s) = -|x - x_goal| / max_s |x - x_goal|, likewise phi_Y, so each lies in [-1, 0]
    and is 0 at the goal. Returns shape (S, 2): columns X and Y.
    """
    cells, _, goal = grid_cells(layout)
    d = np.abs(np.array(cells, dtype=np.float64) - np.array(cells[goal], dtype=np.float64))
    return -d / np.maximum(d.max(axis=0), 1.0)


def grid_return_ranges(layout=GRID_WORLD_FIG5) -> np.ndarray:
    """DyLam ranges [R_min, R_max] of the undiscounted X and Y returns (Eq. 4.6); episodic.

    A potential-difference reward telescopes: an episode's undiscounted return is
    phi(s_T) - phi(s_0). With phi in [min phi, 0] the return lies in
    [min phi - phi(start), -phi(start)], which is [0, 1] for both components of Fig. 5
    (start at phi = -1; a component's return is 1 when its coordinate ends at the goal's, and 0
    when it ends as far away as it started). Returns shape (2, 2): row i is [R_min, R_max] of component i.
    """
    phi = grid_potentials(layout)
    _, start, _ = grid_cells(layout)
    return np.stack([phi.min(axis=0) - phi[start], -phi[start]], axis=1)


def grid_world_fig5(gamma=0.95, slip=0.0, layout=GRID_WORLD_FIG5) -> FiniteMDP:
    """The grid world of Fig. 5 with reward split into X and Y potential components; gamma < 1, episodic.

    Four actions (``GRID_ACTIONS``); a move into a wall or off the grid stays put. With
    probability ``slip`` the action is replaced by a uniformly random one (0 = deterministic).
    Component rewards are potential differences (Section 2.7):
        r_X = phi_X(s') - phi_X(s),   r_Y = phi_Y(s') - phi_Y(s)       (see ``grid_potentials``)
    not Ng et al.'s gamma * phi(s') - phi(s), so undiscounted returns telescope into
    ``grid_return_ranges``. The goal is terminal (absorbing, zero reward); start is "S".
    """
    if not 0 <= slip <= 1:
        raise ValueError(f"slip must be in [0, 1], got slip={slip!r}")
    cells, start, goal = grid_cells(layout)
    index = {xy: s for s, xy in enumerate(cells)}
    S, A = len(cells), len(GRID_ACTIONS)
    move = np.zeros((S, A, S))  # deterministic effect of each action
    for s, (x, y) in enumerate(cells):
        for a, (_, (dx, dy)) in enumerate(GRID_ACTIONS):
            move[s, a, index.get((x + dx, y + dy), s)] = 1.0
    P = (1 - slip) * move + slip * move.mean(axis=1, keepdims=True)
    P[goal] = 0.0
    P[goal, :, goal] = 1.0
    phi = grid_potentials(layout)  # (S, 2)
    R = (phi[None, :, :] - phi[:, None, :]).transpose(2, 0, 1)  # R[i, s, s'] = phi_i(s') - phi_i(s)
    R = np.broadcast_to(R[:, :, None, :], (2, S, A, S)).copy()
    R[:, goal] = 0.0
    terminal = np.zeros(S, bool)
    terminal[goal] = True
    names = tuple(f"({x},{y})" for x, y in cells)
    return FiniteMDP(P, R, np.eye(S)[start], gamma, terminal, ("X", "Y"), names)


def random_mdp(rng, n_states=6, n_actions=3, n_components=3, gamma=0.9, n_terminal=0) -> FiniteMDP:
    """A random finite MDP for tests (Section 2.1); gamma < 1, episodic if n_terminal > 0.

    Transition rows and mu0 are Dirichlet(1) draws, rewards standard normal. The last
    ``n_terminal`` states are terminal (absorbing, zero reward); every other transition row
    puts positive probability on them, so every policy is proper.
    """
    S, A, N = n_states, n_actions, n_components
    P = rng.dirichlet(np.ones(S), size=(S, A))
    R = rng.standard_normal((N, S, A, S))
    mu0 = rng.dirichlet(np.ones(S))
    terminal = np.arange(S) >= S - n_terminal
    P[terminal] = 0.0
    P[terminal, :, terminal] = 1.0
    R[:, terminal] = 0.0
    if n_terminal:  # start in a non-terminal state
        mu0[terminal] = 0.0
        mu0 /= mu0.sum()
    return FiniteMDP(P, R, mu0, gamma, terminal if n_terminal else None)


# ---------------------------------------------------------------------------------------------
# A numerical study of Theorem 4.2.1 (Eq. 4.8): when is the dynamic gradient the static one?
# ---------------------------------------------------------------------------------------------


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
    from dylam_np.weighting import DyLam  # the real update, not a re-typed copy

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


# ---------------------------------------------------------------------------------------------
# Sampled counterparts of the exact tools, for Chapter 2's notebook: tabular Q-learning
# (Section 2.3), the score-function estimate of Eq. (2.8) and the KL of Eq. (2.13)
# ---------------------------------------------------------------------------------------------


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
    lam = np.ones(mdp.n_components) if lam is None else _check_lam(mdp, lam)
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
    s = _inverse_cdf(rng, np.broadcast_to(np.cumsum(mdp.mu0), (n_episodes, S)))
    e = np.zeros((n_episodes, S, A))  # running sum of grad log pi over the episode so far
    g = np.zeros((n_episodes, N, S, A))
    discount = np.ones(n_episodes)
    alive = ~terminal[s]
    for _ in range(max_steps):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        s_idx = s[idx]
        a = _inverse_cdf(rng, cum_pi[s_idx])
        s_next = _inverse_cdf(rng, cum_P[s_idx, a])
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
    ``distributions.Categorical.probs``) of the same shape (..., A); terms with p(a) = 0 count
    0. Returns shape (...,); ``inf`` where q(a) = 0 < p(a). Eq. (2.13) takes p = pi_old and
    q = pi_theta, averaged over the visited states.
    """
    p, q = np.asarray(p, dtype=np.float64), np.asarray(q, dtype=np.float64)
    if p.shape != q.shape:
        raise ValueError(f"p and q must have the same shape, got {p.shape} and {q.shape}")
    with np.errstate(divide="ignore"):
        terms = np.where(p > 0, p * (np.log(np.where(p > 0, p, 1.0)) - np.log(q)), 0.0)
    return terms.sum(axis=-1)


# ---------------------------------------------------------------------------------------------
# DyLam in the loop: exact policy-gradient ascent whose weights come from sampled returns
# ---------------------------------------------------------------------------------------------


def skills_mdp(lengths=(1, 3, 6), n_actions=3, gamma=0.99) -> FiniteMDP:
    """N skills of graded difficulty for DyLam's curriculum (Section 4.2); gamma < 1, episodic.

    Skill i is a chain of ``lengths[i]`` decisions; the skills are played one after the
    other, skill 0 first. In each decision of skill i action 0 is right and every other action
    wrong; the skill pays 1 on component i at its last decision if every decision was right.
    A wrong action does not end the episode: the agent plays out the rest of the chain on a
    "failed" track (where actions do nothing) and moves on to the next skill. So every episode
    lasts exactly ``sum(lengths)`` steps, skill i's reward can only arrive at step
    ``t_i = lengths[0] + ... + lengths[i] - 1``, and

        E[G_i] = prod_j pi(0 | (i, j, on)),    J_i = gamma^t_i E[G_i],

    the product over the chain's "on" states. The undiscounted return of each component is 0 or
    1, so DyLam's ranges are [R_min, R_max] = [0, 1]. A uniform policy masters skill i with
    probability ``n_actions ** -lengths[i]``: a long chain is a hard skill, with a gradient
    about that small. The skills share no state, so in Theorem 4.1.1's gradient
    sum_i lam_i grad J_i the weight lam_i is the step size of skill i alone.

    States, in order: for each skill i, (i, 0, on), then (i, j, on), (i, j, off) for
    j = 1..lengths[i]-1; the terminal state "end" last. ``state_names`` spells them.
    """
    lengths = tuple(int(n) for n in lengths)
    if not lengths or min(lengths) < 1:
        raise ValueError(f"lengths must be positive integers, got {lengths!r}")
    if int(n_actions) < 2:
        raise ValueError(f"n_actions must be >= 2 (one right, at least one wrong), got {n_actions!r}")
    states = [(i, j, on) for i, L in enumerate(lengths) for j in range(L)
              for on in ((True,) if j == 0 else (True, False))]
    index = {s: k for k, s in enumerate(states)}
    end = len(states)
    S, A, N = end + 1, int(n_actions), len(lengths)
    P = np.zeros((S, A, S))
    R = np.zeros((N, S, A, S))
    for k, (i, j, on) in enumerate(states):
        for a in range(A):
            right = on and a == 0
            if j + 1 < lengths[i]:  # the chain goes on, on the "on" track only if right so far
                P[k, a, index[(i, j + 1, right)]] = 1.0
            else:  # the skill's last decision: pay if right, then start the next skill
                nxt = index[(i + 1, 0, True)] if i + 1 < N else end
                P[k, a, nxt] = 1.0
                R[i, k, a, nxt] = float(right)
    P[end, :, end] = 1.0
    terminal = np.arange(S) == end
    names = tuple(f"skill{i}[{j}]{'' if on else ' off'}" for i, j, on in states) + ("end",)
    return FiniteMDP(P, R, np.eye(S)[0], gamma, terminal,
                     tuple(f"L={L}" for L in lengths), names)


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


# ---------------------------------------------------------------------------------------------
# Potential-based shaping and greedy paths, for Chapter 3's notebook (Section 2.7)
# ---------------------------------------------------------------------------------------------


def potential_shaping(mdp: FiniteMDP, potential) -> np.ndarray:
    """Ng et al.'s shaping term F(s, a, s') = gamma Phi(s') - Phi(s), Section 2.7; any MDP.

    ``potential`` is Phi, one number per state (S,). ``gamma`` is ``mdp.gamma``, and F is 0
    out of a terminal state (terminal states are absorbing with zero reward, ``FiniteMDP``),
    so ``np.stack([R, potential_shaping(mdp, Phi)])`` is a valid reward of the same MDP. Ng et
    al.'s theorem: Q* of R + F is Q* of R minus Phi(s), so the optimal actions are the same.
    Returns shape (S, A, S).
    """
    potential = np.asarray(potential, dtype=np.float64)
    if potential.shape != (mdp.n_states,):
        raise ValueError(f"potential must have shape ({mdp.n_states},), got {potential.shape}")
    F = mdp.gamma * potential[None, None, :] - potential[:, None, None]  # [s, 1, s']
    F = np.broadcast_to(F, mdp.P.shape).copy()
    if mdp.terminal is not None:
        F[mdp.terminal] = 0.0
    return F


def optimal_actions(Q, tol=1e-9) -> np.ndarray:
    """The actions that attain max_a Q(s, a), ties within ``tol`` included (Eq. 2.5); any Q.

    ``Q`` is (S, A); returns a boolean (S, A) table, True where the action is optimal.
    """
    Q = np.asarray(Q, dtype=np.float64)
    return Q >= Q.max(axis=1, keepdims=True) - tol


def greedy_path(mdp: FiniteMDP, Q, start=None, max_len=100) -> list[int]:
    """The states visited by the greedy policy argmax_a Q(s, a) from ``start``; a deterministic MDP.

    From ``start`` (default: the most likely start state of ``mu0``) take ``argmax_a Q(s, a)``
    (the first action among ties, as ``np.argmax``), move to its most likely next state
    ``argmax_s' P[s, a, s']`` (the only one on a deterministic MDP such as the grid world), and
    stop on entering a terminal state or after ``max_len`` moves. A move that bumps into a wall
    stays put and still counts. Returns the list of states, ``start`` first: at most
    ``max_len + 1`` of them.
    """
    Q = np.asarray(Q, dtype=np.float64)
    s = int(np.argmax(mdp.mu0)) if start is None else int(start)
    terminal = np.zeros(mdp.n_states, bool) if mdp.terminal is None else mdp.terminal
    path = [s]
    while not terminal[s] and len(path) <= max_len:
        s = int(np.argmax(mdp.P[s, int(np.argmax(Q[s]))]))
        path.append(s)
    return path
