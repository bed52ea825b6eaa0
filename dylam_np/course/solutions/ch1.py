"""Chapter 1's exercises, solved as a student would write them: plain NumPy, a few
lines each, without the library's speed-ups, so that a notebook can show one in a folded
block (``source``). ``SOLUTIONS`` maps each checker's name to its solution."""
import numpy as np


SOLUTIONS = {}


# ---- ch1 exercises

def skill_gradient_norms(lengths, n_actions, gamma):
    """``|grad J_i|`` at the uniform policy: ``J_i = gamma^t_i prod_j pi(0|s_ij)``, so at each of
    skill i's L_i "on" states ``dJ_i / d theta[s, b] = J_i (1[b = 0] - 1/A)``, whose squares sum
    to ``J_i^2 (A - 1) / A``; no other state moves J_i."""
    lengths = np.array(lengths)
    A = n_actions
    t = np.cumsum(lengths) - 1  # the step at which skill i pays
    J = gamma ** t * (1.0 / A) ** lengths  # every decision right, with probability 1/A each
    return J * np.sqrt(lengths * (A - 1) / A)


def simplex_grid(n, n_components):
    """Every ``(k_1, ..., k_N) / n`` with integers ``k_i >= 0`` summing to ``n``: choose the
    first count k, then share the ``n - k`` left among the other ``N - 1``, recursively."""
    def counts(total, N):
        if N == 1:
            return [[total]]
        return [[k] + rest for k in range(total + 1) for rest in counts(total - k, N - 1)]
    return np.array(counts(n, n_components), dtype=float) / n


SOLUTIONS.update({
    "check_skill_gradient_norms": skill_gradient_norms,
    "check_simplex_grid": simplex_grid,
})


# ---- ch1 exercises (round 2)
# Chapter 1's exercises 3 and 4: the chapter's score, and the inverse scores behind DyLam's
# weights rebuilt from the episodes it was fed (Eqs. 4.5 and 4.6, in a loop).

def first_both_mastered(successes, level=0.9):
    """The first row in which every skill's success is at ``level`` or above; None if none."""
    for k, row in enumerate(successes):
        if np.all(row >= level):
            return k
    return None


def zeta_history(sampled_returns, r_min, r_max, tau):
    """Per iteration: the queue's mean, Eq. 4.5's smoothing (from the first mean on), Eq.
    4.6's inverse score clipped to [0, 1]."""
    zeta = []
    r_bar = None
    for episodes in sampled_returns:  # [E, N]: the queue holds this iteration's episodes
        r_t = episodes.mean(axis=0)
        if r_bar is None:
            r_bar = r_t  # the first smoothed return is the first mean
        else:
            r_bar = r_t + tau * (r_bar - r_t)  # Eq. 4.5
        zeta.append(np.clip((r_max - r_bar) / (r_max - r_min), 0.0, 1.0))  # Eq. 4.6
    return np.array(zeta)


SOLUTIONS.update({
    "check_first_both_mastered": first_both_mastered,
    "check_zeta_history": zeta_history,
})


