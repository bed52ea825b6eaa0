"""Chapter 3's grid-world tasks and figures: the sparse goal reward, the door bonus, an
independent shortest-path check, and the grids the chapter draws.

Every task here is built on the grid world of Fig. 5 (``theory.examples.grid_world_fig5``, any layout):
the same dynamics ``P`` with other rewards. ``goal_reward`` is the task's own reward R (1 on
entering the goal, nothing else), ``door_bonus`` the bonus that is not a potential difference
(the reward hacking of the thesis's Chapter 1). The shaping term of Section 2.7 is
``theory.mdp.potential_shaping``; the values are ``theory.mdp.value_iteration``'s. The figures are drawn
with ``figures.grid_world.draw_grid`` and return a figure (``out_path=None``) for
``figures.notebook.show``.
"""
from collections import deque

import numpy as np

from ..figures.grid_world import draw_grid
from ..theory import GRID_ACTIONS, GRID_WORLD_FIG5, FiniteMDP, grid_cells

#: The "door" of the reward-hacking example: a cell of the bottom row, (x, y).
DOOR = (2, 0)
#: What entering the door pays, each time.
DOOR_BONUS = 0.5


def goal_reward(mdp, layout=GRID_WORLD_FIG5):
    """The task's own sparse reward R, ``(S, A, S)``: 1 on entering the goal, 0 otherwise and
    out of the goal (it is terminal: absorbing, with no reward)."""
    goal = grid_cells(layout)[2]
    R = np.zeros((mdp.n_states, mdp.n_actions, mdp.n_states))
    R[:, :, goal] = 1.0
    R[goal] = 0.0
    return R


def door_bonus(mdp, door, bonus=DOOR_BONUS, layout=GRID_WORLD_FIG5):
    """The door bonus, ``(S, A, S)``: ``bonus`` each time the agent *enters* the state ``door``
    from another one (bumping into a wall inside it does not count), nothing out of the goal.
    It is not a potential difference: walking out and back in earns it again."""
    goal = grid_cells(layout)[2]
    H = np.zeros((mdp.n_states, mdp.n_actions, mdp.n_states))
    H[:, :, door] = bonus
    H[door, :, door] = 0.0
    H[goal] = 0.0
    return H


def sparse_task(mdp, layout=GRID_WORLD_FIG5):
    """The grid's dynamics with the goal reward alone, one component: the task shaping must
    not change."""
    return FiniteMDP(mdp.P, goal_reward(mdp, layout), mdp.mu0, mdp.gamma, mdp.terminal)


def shortest_moves(layout=GRID_WORLD_FIG5, source=None):
    """Breadth-first search over the layout's free cells from ``source`` (default: the
    start): ``{state: fewest moves}``. Independent of the MDP's arrays: it reads the layout
    and ``GRID_ACTIONS``. Moves are reversible, so from the goal it gives the moves to it."""
    cells, start, _ = grid_cells(layout)
    index = {xy: s for s, xy in enumerate(cells)}
    source = start if source is None else source
    dist, frontier = {source: 0}, deque([source])
    while frontier:
        s = frontier.popleft()
        for _, (dx, dy) in GRID_ACTIONS:
            s2 = index.get((cells[s][0] + dx, cells[s][1] + dy))
            if s2 is not None and s2 not in dist:
                dist[s2] = dist[s] + 1
                frontier.append(s2)
    return dist


def path_return(mdp, path):
    """The undiscounted return of each reward component along a path of states, ``(N,)``
    (the grid is deterministic, so the action taken does not change the reward)."""
    moves = list(zip(path[:-1], path[1:]))
    return sum((mdp.R[:, s1, 0, s2] for s1, s2 in moves), np.zeros(mdp.n_components))


# ------------------------------------------------------------------------------- figures

def _figure(figsize, ncols=1):
    """A figure with ``ncols`` axes in a row, laid out by matplotlib's constrained layout
    (which leaves room for colour bars), drawn off-screen: no pyplot state is touched."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(1, ncols, squeeze=False)[0]


def _done(fig, out_path):
    """The figure itself if ``out_path`` is None (for ``show`` or a test), else save it there
    and return the path (``runs.run_plots.finish``'s contract, without its tight layout)."""
    if out_path is None:
        return fig
    fig.savefig(out_path, dpi=110)
    return out_path


def plot_fig5(path, phi, out_path=None):
    """Fig. 5 reconstructed: the optimal path of ``r_X + r_Y``, then the two potentials
    ``phi[:, 0]`` and ``phi[:, 1]`` as colours, with one colour bar."""
    fig, axes = _figure((12, 4), 3)
    draw_grid(axes[0], path=path, title="Fig. 5 (reconstructed): an optimal path")
    draw_grid(axes[1], values=phi[:, 0], title=r"$\phi_X$: reward $r_X = \phi_X(s') - \phi_X(s)$")
    draw_grid(axes[2], values=phi[:, 1], title=r"$\phi_Y$: reward $r_Y = \phi_Y(s') - \phi_Y(s)$")
    fig.colorbar(axes[2].images[0], ax=list(axes[1:]), shrink=0.8, label="potential")
    return _done(fig, out_path)


def plot_gap(gap, out_path=None):
    """The map of ``max_a [Q*_X + Q*_Y - Q*_{X+Y}](s, a)``, one colour per cell."""
    fig, axes = _figure((4.8, 4))
    draw_grid(axes[0], values=gap.max(axis=1), cmap="magma",
              title=r"max$_a$ $[Q^*_X + Q^*_Y - Q^*_{X+Y}](s, a)$")
    fig.colorbar(axes[0].images[0], ax=axes[0], shrink=0.8, label="gap")
    return _done(fig, out_path)


def plot_paths(paths, out_path=None, marks=None, layout=GRID_WORLD_FIG5, size=(4.6, 4)):
    """One grid per ``(title, path)`` of ``paths``, side by side, the same ``marks``
    (``{state: label}``) on each; a path that walks a move back and forth shows both ways."""
    fig, axes = _figure((size[0] * len(paths), size[1]), len(paths))
    for ax, (title, path) in zip(axes, paths):
        draw_grid(ax, path=path, title=title, marks=marks, layout=layout)
    return _done(fig, out_path)


def plot_hacked(base_path, hacked_path, door, out_path=None):
    """The reward hacking example: the optimal path of the sparse task beside the path of the
    task with the door bonus, which loops at the door ``D``; the loop is annotated with how
    often it enters ``D``."""
    fig = plot_paths([("sparse goal reward: the optimal path", base_path),
                      ("goal + door bonus: the hacked path (loops at D)", hacked_path)],
                     marks={door: "D"})
    cells = grid_cells()[0]
    fig.axes[1].annotate(f"enters D {hacked_path.count(door)} times in {len(hacked_path) - 1} "
                         "moves,\nand forever after", xy=cells[door], xytext=(-0.35, 1.15),
                         fontsize=9, color="C3", bbox=dict(fc="w", ec="none", alpha=0.9),
                         arrowprops=dict(arrowstyle="->", color="C3"))
    return _done(fig, out_path)
