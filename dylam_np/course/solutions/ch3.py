"""Chapter 3's exercises, solved as a student would write them: plain NumPy, a few
lines each, without the library's speed-ups, so that a notebook can show one in a folded
block (``source``). ``SOLUTIONS`` maps each checker's name to its solution."""
import numpy as np


SOLUTIONS = {}


# ---- ch3 exercises

def potential_shaping(mdp, potential):
    """``F[s, a, s'] = gamma Phi(s') - Phi(s)`` for every action; 0 out of a terminal state."""
    S, A = mdp.n_states, mdp.n_actions
    F = np.zeros((S, A, S))
    for s in range(S):
        for a in range(A):
            F[s, a] = mdp.gamma * potential - potential[s]
    if mdp.terminal is not None:
        F[mdp.terminal] = 0.0
    return F


def greedy_path(mdp, Q, start, max_len):
    """Follow argmax_a Q(s, a) to its one successor; stop at a terminal state or after max_len."""
    path = [start]
    s = start
    for _ in range(max_len):
        if mdp.terminal is not None and mdp.terminal[s]:
            break
        a = np.argmax(Q[s])
        s = int(np.argmax(mdp.P[s, a]))  # the successor: P[s, a] is 1 there, 0 elsewhere
        path.append(s)
    return path


SOLUTIONS.update({
    "check_potential_shaping": potential_shaping,
    "check_greedy_path": greedy_path,
})


