"""The two figures a run draws at its end, from its own CSVs, and the drawing pieces every
figure of the project shares.

``plot_run(dir)`` writes ``return.png`` (the return and the success rate against steps, like
Fig. 15) and ``weights.png`` (the weights against steps, like Figs. 14 and 16). The pieces:
``new_figure`` (a figure off pyplot's global state), ``finish`` (lay out, save or return),
``check_drawn`` (refuse an axes that shows nothing, or a curve of fewer than two finite points,
``EmptyFigure``), and the running mean and rolling standard deviation that every learning
curve smooths with. A NaN in a CSV column is a missing value: they leave it out.
"""
import os

import numpy as np

from .errors import UsageError
from .run_dir import METRICS, WEIGHTS, load_csv, success_column
from .smoothing import episode_return, running_mean


def check_backend():
    """``UsageError`` unless matplotlib loads under this process's ``MPLBACKEND``: a name it
    does not know makes ``import matplotlib`` itself fail, which a command would otherwise
    meet only when it draws, after its work (a run's PNGs, a GIF after its episodes). Every
    command that draws calls this before it starts; the figures themselves are drawn
    off-screen, so any backend matplotlib knows will do."""
    try:
        import matplotlib  # noqa: F401  (it reads and checks MPLBACKEND as it is imported)
    except ValueError:
        name = os.environ.pop("MPLBACKEND")  # matplotlib's own list, read without it
        try:
            from matplotlib.backends import backend_registry
            valid = ", ".join(backend_registry.list_builtin())
        finally:
            os.environ["MPLBACKEND"] = name
        raise UsageError(f"MPLBACKEND={name!r} is not a matplotlib backend; valid: {valid} "
                         "(or unset MPLBACKEND: the figures are drawn off-screen)") from None


def new_figure(figsize, ncols=1, nrows=1):
    """A figure and its axes (``[nrows, ncols]``), drawn off-screen without touching
    pyplot's global state (so calling this from a notebook does not change the notebook's
    backend)."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def finish(fig, out_path):
    """Lay ``fig`` out; save it to ``out_path`` and return the path, or return the figure
    itself if ``out_path`` is None (for a notebook or a test to look at what is drawn)."""
    fig.tight_layout()
    if out_path is None:
        return fig
    fig.savefig(out_path, dpi=110)
    return out_path


class EmptyFigure(ValueError):
    """A figure with an axes that shows no data, or a curve of fewer than two points."""


def _finite_points(xy):
    xy = np.ma.filled(np.ma.asarray(xy, dtype=np.float64), np.nan).reshape(-1, 2)
    return int(np.sum(np.all(np.isfinite(xy), axis=1)))


def check_drawn(fig):
    """``EmptyFigure`` (naming each axes and line) unless every visible axes of ``fig`` holds
    at least one finite data point (of a line, a shaded band, a bar or an image in data
    coordinates; a reference line such as ``axhline`` or a band such as ``axvspan`` is not
    data) and every line drawn as a curve (with a line style, not markers alone) has at
    least two finite points."""
    problems = []
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        where = ax.get_title() or ax.get_ylabel() or f"axes {k}"
        points = len(ax.images)
        for line in ax.get_lines():
            n = _finite_points(np.column_stack(line.get_data()))
            if line.get_transform() == ax.transData:
                points += n
            if line.get_linestyle() not in ("None", "", " ") and n < 2:
                problems.append(f"{where!r}: curve {line.get_label()!r} has {n} finite "
                                "point(s)")
        for collection in ax.collections:
            if collection.get_transform() == ax.transData:
                points += sum(_finite_points(p.vertices) for p in collection.get_paths())
            else:  # a scatter: its points are its offsets, in data coordinates
                points += _finite_points(collection.get_offsets())
        for patch in ax.patches:  # bars: rectangles placed in data coordinates
            if patch.get_data_transform() == ax.transData:
                points += _finite_points(
                    patch.get_patch_transform().transform(patch.get_path().vertices))
        if points == 0:
            problems.append(f"{where!r}: no finite data point")
    if problems:
        raise EmptyFigure("; ".join(problems))
    return fig


def run_figures(run_dir, window=100):
    """``{"return.png": Figure, "weights.png": Figure}`` of one run (those it has rows for):
    return and success rate against steps, and the weights against steps."""
    figures = {}
    metrics = load_csv(os.path.join(run_dir, METRICS))
    succ = success_column(metrics)
    if metrics["step"].size:
        n_panels = 2 if succ else 1
        fig, axes = new_figure((5.5 * n_panels, 3.8), n_panels)
        ax = axes[0, 0]
        ax.plot(metrics["step"], running_mean(episode_return(metrics), window))
        ax.set_xlabel("environment steps")
        ax.set_ylabel(f"episode return (mean of last {window})")
        if "original_return" in metrics and not np.all(np.isnan(metrics["original_return"])):
            ax.axhline(200, color="grey", ls="--", lw=0.8)
        ax.grid(alpha=0.3)
        if succ:
            ax = axes[0, 1]
            ax.plot(metrics["step"], running_mean(metrics[succ], window))
            ax.set_xlabel("environment steps")
            ax.set_ylabel({"landed": "landing rate", "goal": "goal score"}[succ]
                          + f" (mean of last {window})")
            ax.grid(alpha=0.3)
        fig.suptitle(os.path.basename(os.path.normpath(run_dir)), fontsize=9)
        figures["return.png"] = fig
    weights = load_csv(os.path.join(run_dir, WEIGHTS))
    if weights["step"].size:
        fig, ax = new_figure((6.5, 3.8))
        ax = ax[0, 0]
        for name, col in weights.items():
            if name.startswith("lambda_"):
                ax.plot(weights["step"], col, label=name[len("lambda_"):])
        ax.set_xlabel("environment steps")
        ax.set_ylabel("lambda")
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        figures["weights.png"] = fig
    return figures


def plot_run(run_dir, window=100):
    """Draw ``run_figures`` into ``return.png`` and ``weights.png`` in ``run_dir``; returns
    the paths written."""
    return [finish(fig, os.path.join(run_dir, name))
            for name, fig in run_figures(run_dir, window).items()]
