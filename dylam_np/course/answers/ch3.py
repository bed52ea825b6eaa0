"""Worked answers to Chapter 3's exercises (``notebooks/ch3_related_work.ipynb``).

Each ``exercise_k()`` rebuilds what it needs on the grid world of Fig. 5
(``theory.examples.grid_world_fig5``, gamma = 0.95, and the tasks of ``dylam_np.course.ch3``), prints
the numbers its answer quotes, asserts the claims the answer makes and returns the numbers as
a dict; ``figure=False`` skips the figure an answer shows (for the tests).
"""
from types import SimpleNamespace

import numpy as np

from ... import theory as T
from ...course import ch3

NAMES = [name for name, _ in T.GRID_ACTIONS]


def _grid():
    """The chapter's grid, its sparse task and the optimal values the answers start from."""
    mdp = T.grid_world_fig5(gamma=0.95)
    cells, start, goal = T.grid_cells()
    _, Q_base = T.value_iteration(ch3.sparse_task(mdp))
    Q_X, Q_Y, Q_sum = (T.value_iteration(mdp, lam=lam)[1] for lam in ([1.0, 0.0], [0.0, 1.0],
                                                                       [1.0, 1.0]))
    return SimpleNamespace(mdp=mdp, cells=cells, start=start, goal=goal, live=~mdp.terminal,
                           R_goal=ch3.goal_reward(mdp), Q_base=Q_base, Q_X=Q_X, Q_Y=Q_Y,
                           Q_sum=Q_sum, gap=Q_X + Q_Y - Q_sum, door=cells.index(ch3.DOOR))


def _show(draw, **kwargs):
    from ...figures.notebook import show
    show(draw, **kwargs)


def exercise_1(figure=True):
    """Repair the door: the door bonus as a potential difference, Phi_D = 0.5 at the door.
    What a loop in and out earns, Ng et al.'s Q* = Q*_R - Phi_D(s), and the greedy path."""
    g = _grid()
    mdp, cells, door = g.mdp, g.cells, g.door
    door_potential = ch3.DOOR_BONUS * (np.arange(mdp.n_states) == door)
    F_door = T.potential_shaping(mdp, door_potential)
    repaired = T.FiniteMDP(mdp.P, np.stack([g.R_goal, F_door]), mdp.mu0, mdp.gamma, mdp.terminal,
                           ("goal", "door"))
    _, Q_repaired = T.value_iteration(repaired, lam=[1.0, 1.0])
    path = T.greedy_path(mdp, Q_repaired, max_len=10)
    next_to_door = cells.index((1, 0))
    enter, leave = F_door[next_to_door, 1, door], F_door[door, 3, next_to_door]
    loop = enter + mdp.gamma * leave
    print(f"F entering the door {enter:.3f}, leaving it {leave:.3f}; a loop in and back out, "
          f"discounted: {loop:.3f}")
    print("greedy path of the repaired task:", [cells[s] for s in path])
    assert loop == 0.0
    assert np.allclose(Q_repaired, g.Q_base - door_potential[:, None], atol=1e-9)
    same = T.optimal_actions(Q_repaired) == T.optimal_actions(g.Q_base)
    assert np.all(same[g.live])
    assert path[-1] == g.goal and len(path) - 1 == 8 and path.count(door) == 1
    if figure:
        _show(ch3.plot_paths, paths=[("goal + potential-based door bonus", path)],
              marks={door: "D"}, width=340)
    return dict(enter=enter, leave=leave, loop=loop, path=path)


#: Exercise 2's layout: the goal right above the start, behind a wall the route must go round.
U_LAYOUT = ("G....",
            "####.",
            "S....")


def sparse_and_plain(layout, gamma):
    """The grid of ``layout`` with ``gamma``; Q* of its sparse goal reward; Q* of the same
    reward plus the project's plain potential differences ``phi(s') - phi(s)``, no gamma."""
    m = T.grid_world_fig5(gamma=gamma, layout=layout)
    R = ch3.goal_reward(m, layout)
    _, Q_sparse = T.value_iteration(T.FiniteMDP(m.P, R, m.mu0, gamma, m.terminal))
    _, Q_plain = T.value_iteration(T.FiniteMDP(m.P, np.stack([R, *m.R]), m.mu0, gamma, m.terminal))
    return m, Q_sparse, Q_plain


def exercise_2(figure=True):
    """Break the project's potentials: on ``U_LAYOUT`` with gamma = 0.5 the plain-shaped
    agent never leaves S; with gamma = 0.9 the same layout keeps the sparse task's actions."""
    cells, start, goal = T.grid_cells(U_LAYOUT)
    out = {}
    for gamma in (0.5, 0.9):
        m, Q_sparse, Q_plain = sparse_and_plain(U_LAYOUT, gamma)
        sparse_path = T.greedy_path(m, Q_sparse, max_len=20)
        plain_path = T.greedy_path(m, Q_plain, max_len=20)
        ok_sparse, ok_plain = T.optimal_actions(Q_sparse), T.optimal_actions(Q_plain)
        broken = [s for s in np.flatnonzero(~m.terminal) if np.any(ok_plain[s] & ~ok_sparse[s])]
        at_s = [[NAMES[a] for a in np.flatnonzero(ok[start])] for ok in (ok_sparse, ok_plain)]
        print(f"gamma={gamma}: sparse path {len(sparse_path) - 1} moves to "
              f"{cells[sparse_path[-1]]}; plain-shaped path ends at {cells[plain_path[-1]]} after "
              f"{len(plain_path) - 1} moves; optimal at S: sparse {at_s[0]}, shaped {at_s[1]}; "
              f"{len(broken)} states with a shaped-optimal action the sparse task rejects")
        out[gamma] = dict(sparse_path=sparse_path, plain_path=plain_path, broken=broken)
        if gamma == 0.5:
            assert sparse_path[-1] == goal and len(sparse_path) - 1 == 10
            assert set(plain_path) == {start} and not ok_plain[start, 1]
            assert ok_sparse[start].tolist() == [False, True, False, False]
            first = m.R[0, start, 1, cells.index((1, 0))]
            print(f"first move right: r_X = {first:.2f}; the goal 9 moves later is worth "
                  f"gamma^9 = {gamma ** 9:.3f}")
        else:
            assert not broken and np.array_equal(ok_plain[~m.terminal], ok_sparse[~m.terminal])
    if figure:
        _show(ch3.plot_paths, paths=[("the sparse task's route; with $\\phi(s') - \\phi(s)$\n"
                                      "and $\\gamma = 0.5$ the agent stays at S",
                                      out[0.5]["sparse_path"])],
              layout=U_LAYOUT, size=(4.6, 3), width=340)
    return out


def exercise_3():
    """Where decomposition of optimal values fails: the three tables at the cell of the
    largest gap, what walking the two routes one after the other costs from S, and the same
    grid without walls."""
    g = _grid()
    s, a = np.unravel_index(g.gap.argmax(), g.gap.shape)
    for label, Q in (("Q*_X", g.Q_X), ("Q*_Y", g.Q_Y), ("Q*_X+Y", g.Q_sum)):
        print(f"{label} at {g.cells[s]}: " + ", ".join(f"{n} {q:.3f}" for n, q in zip(NAMES, Q[s]))
              + f"; optimal: {[NAMES[b] for b in np.flatnonzero(T.optimal_actions(Q)[s])]}")
    V_X, V_Y, V_sum = g.Q_X.max(axis=1), g.Q_Y.max(axis=1), g.Q_sum.max(axis=1)
    apart = V_X[g.start] + V_Y[g.start] - V_sum[g.start]
    print(f"at S: V*_X + V*_Y = {V_X[g.start] + V_Y[g.start]:.3f}, V*_X+Y = {V_sum[g.start]:.3f}, "
          f"difference {apart:.3f}; times gamma: {g.mdp.gamma * apart:.3f}")
    assert (g.cells[s], NAMES[a]) == ((0, 1), "down")
    assert np.isclose(g.gap[s, a], g.mdp.gamma * apart)

    open_layout = ("....G",) + (".....",) * 3 + ("S....",)   # the same 5 x 5 grid, without walls
    open_grid = T.grid_world_fig5(gamma=0.95, layout=open_layout)
    open_sum = T.value_iteration(open_grid, lam=[1.0, 1.0])[1]
    open_X, open_Y = (T.value_iteration(open_grid, lam=lam)[1] for lam in ([1.0, 0.0], [0.0, 1.0]))
    open_gap = open_X + open_Y - open_sum
    s_open, a_open = np.unravel_index(open_gap.argmax(), open_gap.shape)
    strict, strict_open = int((g.gap > 1e-9).sum()), int((open_gap > 1e-9).sum())
    print(f"without walls: largest gap {open_gap.max():.3f} at "
          f"{T.grid_cells(open_layout)[0][s_open]}, action {NAMES[a_open]}; strict in "
          f"{strict_open} of {open_gap.size} pairs (with the walls: {strict} of {g.gap.size})")
    assert NAMES[a_open] == "down" and np.isclose(open_gap.max(), g.gap.max())
    return dict(gap=float(g.gap.max()), apart=float(apart), strict=strict, strict_open=strict_open)


def exercise_4(figure=True):
    """Weights change behaviour even between shortest paths: the states where r_X + 3 r_Y has
    fewer optimal actions than r_X + r_Y, and the greedy paths of (1, 1), (1, 3) and (3, 1)."""
    g = _grid()
    mdp, cells = g.mdp, g.cells
    Q_13, Q_31 = (T.value_iteration(mdp, lam=lam)[1] for lam in ([1.0, 3.0], [3.0, 1.0]))
    ok_sum, ok_13 = T.optimal_actions(g.Q_sum), T.optimal_actions(Q_13)
    differ = [s for s in np.flatnonzero(g.live) if not np.array_equal(ok_sum[s], ok_13[s])]
    for s in differ:
        print(f"{cells[s]}: r_X + r_Y {[NAMES[b] for b in np.flatnonzero(ok_sum[s])]}, "
              f"r_X + 3 r_Y {[NAMES[b] for b in np.flatnonzero(ok_13[s])]}")
    up, right = mdp.R[:, g.start, 0, cells.index((0, 1))], mdp.R[:, g.start, 1, cells.index((1, 0))]
    print(f"from S, r (X, Y) of a move up {up}, of a move right {right}; weighted (1, 3): up "
          f"{up @ [1, 3]:.2f}, right {right @ [1, 3]:.2f}")
    paths = {lam: T.greedy_path(mdp, Q) for lam, Q in (("(1, 1)", g.Q_sum), ("(1, 3)", Q_13),
                                                        ("(3, 1)", Q_31))}
    for lam, path in paths.items():
        ret = ch3.path_return(mdp, path)
        print(f"weights {lam}: {len(path) - 1} moves, return (X, Y) = {ret}, first move to "
              f"{cells[path[1]]}")
        assert path[-1] == g.goal and len(path) - 1 == 8 and np.allclose(ret, [1, 1])
    assert len(differ) == 5
    assert all(ok_sum[s].tolist() == [True, True, False, False] for s in differ)
    assert all(ok_13[s].tolist() == [True, False, False, False] for s in differ)
    assert paths["(1, 1)"] == paths["(1, 3)"] != paths["(3, 1)"]
    if figure:
        _show(ch3.plot_paths, paths=[(r"greedy path of $r_X + 3 r_Y$ (and of $r_X + r_Y$)",
                                      paths["(1, 3)"]),
                                     (r"greedy path of $3 r_X + r_Y$", paths["(3, 1)"])],
              width=680)
    return dict(differ=[cells[s] for s in differ], paths=paths)
