"""Chapter 3's exercises: the potential-based shaping term, the greedy path.

Each ``check_*`` runs the student's function and the library's on the same seeded inputs
(``checking.py`` says how); ``REFERENCES`` maps each to the library code it compares with."""
import copy

import numpy as np

from ... import theory
from .checking import REFERENCES, ExerciseError, call_checked, compare_outputs, run_cases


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

    ``mdp`` is a ``theory.mdp.FiniteMDP`` (use ``mdp.gamma``, ``mdp.n_states``, ``mdp.n_actions``
    and ``mdp.terminal``, a boolean ``(S,)`` or None), ``potential`` is Phi ``(S,)``. Returns
    ``(S, A, S)``, with ``F = 0`` out of a terminal state (it is absorbing and earns nothing);
    compared with ``theory.mdp.potential_shaping``.
    """
    cases = [(label, {"mdp": mdp, "potential": potential})
             for label, mdp, potential in _shaping_cases(np.random.default_rng(seed))]
    return run_cases("check_potential_shaping", fn, cases, REFERENCES["check_potential_shaping"], ("F",))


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
    into a wall stays put and still counts. Compared with ``theory.mdp.greedy_path``.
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
