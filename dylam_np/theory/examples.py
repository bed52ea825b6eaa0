"""The MDPs the notebooks study: Fig. 3's two-state chain, the grid world of Fig. 5 (our
reconstruction; the figure is missing from the text) with its potentials and return ranges,
Chapter 1's closed loop of three skills, and random MDPs for the theorem checks."""
from __future__ import annotations

import numpy as np

from .mdp import FiniteMDP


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
