"""Tests of dylam_np/course/ch3.py: Chapter 3's tasks on the grid world, the independent
shortest-path search, and what its figures draw (not their pixels)."""
import numpy as np

from dylam_np import theory as T
from dylam_np.course import ch3
from dylam_np.runs.run_plots import check_drawn

MDP = T.grid_world_fig5(gamma=0.95)
CELLS, START, GOAL = T.grid_cells()
DOOR = CELLS.index(ch3.DOOR)


def test_the_goal_reward_pays_only_on_entering_the_goal():
    R = ch3.goal_reward(MDP)
    assert R.shape == (21, 4, 21) and R.sum() == 1.0 * (R[:, :, GOAL] == 1).sum()
    assert np.all(R[GOAL] == 0)
    below = CELLS.index((4, 3))
    assert R[below, 0, GOAL] == 1.0 and R[below, 2, CELLS.index((4, 2))] == 0
    sparse = ch3.sparse_task(MDP)            # a valid MDP: the goal stays absorbing and unpaid
    assert np.array_equal(sparse.P, MDP.P) and sparse.gamma == MDP.gamma


def test_the_door_bonus_pays_each_entry_and_not_a_bump():
    H = ch3.door_bonus(MDP, DOOR)
    next_to_door = CELLS.index((1, 0))
    assert H[next_to_door, 1, DOOR] == 0.5 and H[DOOR, 0, DOOR] == 0.0 and np.all(H[GOAL] == 0)
    # paid into D from every state but D itself and the (absorbing) goal
    assert H[:, :, DOOR].sum() == 0.5 * (MDP.n_states - 2) * MDP.n_actions
    # walking out and back in pays again: not a potential difference (which would pay 0 round trips)
    up = CELLS.index((2, 1))
    assert H[DOOR, 0, up] + H[up, 2, DOOR] == 0.5


def test_breadth_first_search_agrees_with_value_iteration():
    dist = ch3.shortest_moves()
    assert dist[START] == 0 and dist[GOAL] == 8 and len(dist) == 21
    to_goal = ch3.shortest_moves(source=GOAL)
    assert to_goal[START] == 8
    _, Q = T.value_iteration(ch3.sparse_task(MDP))
    V = Q.max(axis=1)
    for s, d in to_goal.items():  # the sparse task pays 1 on the d-th move: worth gamma^(d - 1)
        if s != GOAL:
            assert np.isclose(V[s], 0.95 ** (d - 1)), (CELLS[s], d, V[s])


def test_a_path_s_return_is_its_potential_difference():
    _, Q = T.value_iteration(MDP, lam=[1.0, 1.0])
    path = T.greedy_path(MDP, Q)
    phi = T.grid_potentials()
    assert np.allclose(ch3.path_return(MDP, path), phi[path[-1]] - phi[path[0]])
    assert np.allclose(ch3.path_return(MDP, path), [1.0, 1.0])
    assert np.allclose(ch3.path_return(MDP, [START]), [0.0, 0.0])


def test_the_figures_draw_the_grid_and_the_given_path():
    _, Q = T.value_iteration(MDP, lam=[1.0, 1.0])
    path = T.greedy_path(MDP, Q)
    phi = T.grid_potentials()
    fig = check_drawn(ch3.plot_fig5(path=path, phi=phi))
    arrows = [p for p in fig.axes[0].patches if type(p).__name__ == "FancyArrowPatch"]
    assert len(arrows) == len(path) - 1 == 8
    image = fig.axes[1].images[0].get_array()
    x, y = CELLS[START]
    assert image[y, x] == phi[START, 0] == -1.0
    gap = np.zeros((21, 4))
    gap[5, 2] = 0.3
    fig = check_drawn(ch3.plot_gap(gap))
    x, y = CELLS[5]
    assert fig.axes[0].images[0].get_array()[y, x] == 0.3
    hacked = [START, CELLS.index((1, 0)), DOOR, CELLS.index((2, 1)), DOOR]
    fig = check_drawn(ch3.plot_hacked(path, hacked, DOOR))
    assert "enters D 2 times in 4 moves" in fig.axes[1].texts[-1].get_text()
    assert len(ch3.plot_paths([("a", path), ("b", hacked), ("c", path)]).axes) == 3
