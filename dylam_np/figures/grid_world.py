"""Draw a grid world of ``theory.examples.grid_world_fig5`` (Fig. 5 or any layout): plotting only.

``draw_grid(ax, ...)`` draws the layout's walls in grey and marks the start ``S`` and the goal
``G``; optionally it colours each free cell by a value (one number per state, in the states'
order of ``theory.examples.grid_cells``), draws a path of states as arrows, and writes extra labels on
cells. Every number it shows comes from the caller (``theory``'s values and paths); Chapter 3's
notebook draws all its grids with it.
"""
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import FancyArrowPatch

from ..theory import GRID_WORLD_FIG5, grid_cells


def draw_grid(ax, values=None, path=(), title="", cmap="viridis", marks=None,
              layout=GRID_WORLD_FIG5):
    """Draw ``layout`` on ``ax``: walls, S and G, ``values`` as colours, ``path`` as arrows.

    ``values``: one number per state (S,), shown with ``cmap`` (``ax.images[0]`` takes a
    colorbar); ``path``: a list of states, one arrow per move (a move that is also walked back
    is bent, so both show); ``marks``: ``{state: label}`` written on those cells. Returns ``ax``.
    """
    cells, start, goal = grid_cells(layout)
    H, W = len(layout), len(layout[0])
    img = np.full((H, W), np.nan)
    for s, (x, y) in enumerate(cells):
        img[y, x] = 0.0 if values is None else values[s]
    shown = dict(cmap=cmap) if values is not None else dict(cmap="Greys", vmin=0, vmax=4)
    ax.imshow(np.where(np.isnan(img), 0, img), origin="lower", **shown)
    for row, line in enumerate(layout):
        for x, ch in enumerate(line):
            if ch == "#":
                ax.add_patch(plt.Rectangle((x - 0.5, H - 1 - row - 0.5), 1, 1, fc="0.45", ec="0.3"))
    for s, label in {start: "S", goal: "G", **(marks or {})}.items():
        ax.text(*cells[s], label, ha="center", va="center", fontsize=12, weight="bold",
                bbox=dict(boxstyle="round,pad=0.15", fc="w", ec="none", alpha=0.8))
    moves = list(zip(path[:-1], path[1:]))
    for s1, s2 in moves:
        rad = 0.35 if (s2, s1) in moves else 0.0  # bend a move that is also walked back
        ax.add_patch(FancyArrowPatch(cells[s1], cells[s2], arrowstyle="-|>", mutation_scale=14,
                                     connectionstyle=f"arc3,rad={rad}", color="C3", lw=2,
                                     shrinkA=9, shrinkB=9))
    ax.set_xticks(range(W))
    ax.set_yticks(range(H))
    ax.set_xticks(np.arange(W + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(H + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="k", lw=0.5)
    ax.tick_params(which="minor", length=0)
    ax.set(xlabel="x", ylabel="y", title=title)
    return ax
