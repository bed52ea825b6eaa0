"""Finite MDPs and their exact value functions (Sections 2.1-2.2), and the tools of Chapter 3's
notebook: potential-based shaping and greedy paths (Section 2.7). A value function comes from a
linear solve, so the theorem checks compare numbers equal up to round-off."""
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
    lam = check_lam(mdp, lam)
    R = np.tensordot(lam, mdp.R, axes=1)[None]  # (1, S, A, S)
    return FiniteMDP(mdp.P, R, mdp.mu0, mdp.gamma, mdp.terminal, ("composed",), mdp.state_names)


def check_lam(mdp: FiniteMDP, lam) -> np.ndarray:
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
    lam = np.ones(mdp.n_components) if lam is None else check_lam(mdp, lam)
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
