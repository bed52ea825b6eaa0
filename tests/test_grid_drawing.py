"""Tests of dylam_np/figures/grid_world.py: the grid world is drawn from its layout, values and path."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import FancyArrowPatch, Rectangle  # noqa: E402

from dylam_np import theory as T  # noqa: E402
from dylam_np.figures.grid_world import draw_grid  # noqa: E402


def test_walls_marks_values_and_one_arrow_per_move():
    cells, start, goal = T.grid_cells()
    path = [start, cells.index((1, 0)), cells.index((2, 0)), cells.index((1, 0))]
    fig, ax = plt.subplots()
    values = np.arange(len(cells), dtype=float)
    assert draw_grid(ax, values=values, path=path, marks={path[2]: "D"}, title="t") is ax
    walls = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert len(walls) == sum(row.count("#") for row in T.GRID_WORLD_FIG5) == 4
    arrows = [p for p in ax.patches if isinstance(p, FancyArrowPatch)]
    assert len(arrows) == len(path) - 1
    assert sorted(t.get_text() for t in ax.texts) == ["D", "G", "S"]
    image = ax.images[0].get_array()
    x, y = cells[goal]
    assert image[y, x] == values[goal] and ax.get_title() == "t"
    plt.close(fig)


def test_any_layout():
    layout = ("G....", "####.", "S....")
    fig, ax = plt.subplots()
    draw_grid(ax, layout=layout)
    assert sum(isinstance(p, Rectangle) for p in ax.patches) == 4
    assert ax.images[0].get_array().shape == (3, 5)
    plt.close(fig)
