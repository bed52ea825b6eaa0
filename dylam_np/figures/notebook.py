"""How the chapter notebooks show a figure of ``dylam_np.plots`` and read results off it.

``show(draw, **kwargs)`` draws a figure with one of ``dylam_np.plots``' functions (called with
``out_path=None``, so it returns the figure), refuses it if an axes shows nothing
(``runs.run_plots.check_drawn``), and displays it as a PNG of at most 256 colours: the same picture as
matplotlib's PNG in about a quarter of the bytes, so that the committed notebooks stay small.
It returns the figure, and ``drawn(fig)`` reads back the curves it drew, so that a cell can
state its verdict from what the reader sees. ``display_png`` is the one way a figure is displayed:
it records with the PNG the figure's width and its smallest tick label, so
``tests/test_figure_text.py`` can check that the labels are readable at the width shown.
``with folded(...):`` shows what its block prints and displays inside a ``<details>`` block, so a
worked answer's numbers stay hidden until the student opens them. ``report_arms`` prints, per run and per arm of an
experiment, the numbers Chapter 5 reads off the shipped run summaries.

IPython is imported only when ``show`` displays, so importing this module needs no Jupyter.
"""
import base64
import io
import os

import numpy as np

from ..runs.run_plots import check_drawn
from ..runs.run_dir import METRICS, load_csv

#: The resolution of a displayed figure (dots per inch) and its width on the page (pixels).
DPI, WIDTH = 100, 560


def png_bytes(fig, dpi=DPI, colors=256):
    """``fig`` as a PNG of at most ``colors`` colours (Pillow's fast octree quantiser): the
    figures' flat colours survive, and the file is a fraction of matplotlib's."""
    from PIL import Image  # Pillow, which matplotlib itself requires

    drawn_png, small_png = io.BytesIO(), io.BytesIO()
    fig.savefig(drawn_png, format="png", dpi=dpi)
    drawn_png.seek(0)
    picture = Image.open(drawn_png).convert("RGB")
    picture.quantize(colors, method=Image.Quantize.FASTOCTREE).save(small_png, "PNG")
    return small_png.getvalue()


#: The widest a notebook shows a figure, in pixels: JupyterLab's and a repository browser's
#: column on an ordinary screen; a wider ``width`` is shrunk to it.
MAX_SHOWN = 860
#: The smallest tick label a reader can read on screen, in pixels (a font's em height).
MIN_TEXT_PX = 9


def smallest_tick_label_pt(fig):
    """The size in points of the smallest visible, non-empty tick label of ``fig`` (None if it
    has none: a diagram). The figure is drawn first, so the labels are the ones shown."""
    fig.draw_without_rendering()
    sizes = [label.get_fontsize() for ax in fig.axes if ax.get_visible()
             for axis in (ax.xaxis, ax.yaxis) if axis.get_visible()
             for label in axis.get_ticklabels() if label.get_visible() and label.get_text()]
    return min(sizes) if sizes else None


def text_record(fig):
    """What ``tests/test_figure_text.py`` needs to know of a figure shown as a PNG: its width in
    inches and its smallest tick label in points. Shown ``w`` pixels wide, that label is
    ``pt / 72 * w / inches`` pixels high, whatever the PNG's dpi."""
    return {"figure_inches": round(float(fig.get_figwidth()), 4),
            "tick_label_pt": smallest_tick_label_pt(fig)}


def display_png(fig, width=WIDTH, dpi=DPI, png=None):
    """Display ``fig`` (or its already rendered ``png``) ``width`` pixels wide, with
    ``text_record(fig)`` in the output's metadata, so a test can tell how big its text is on
    screen."""
    from IPython.display import Image, display

    png = png_bytes(fig, dpi) if png is None else png
    display(Image(data=png, width=width, metadata={"dylam_np": text_record(fig)}))


def show(draw, dpi=DPI, width=WIDTH, **kwargs):
    """Draw ``draw(out_path=None, **kwargs)`` (a ``dylam_np.plots`` function), check that it
    shows data (``check_drawn`` raises ``EmptyFigure`` otherwise), display it as a small PNG
    ``width`` pixels wide (``display_png``), and return the figure."""
    fig = check_drawn(draw(out_path=None, **kwargs))
    display_png(fig, width, dpi)
    return fig


def drawn(fig, k=0):
    """The curves of ``fig``'s ``k``-th axes as drawn: ``{label: (steps, values)}``."""
    return {line.get_label(): (np.asarray(line.get_xdata()), np.asarray(line.get_ydata()))
            for line in fig.axes[k].get_lines()}


def run_numbers(run_dir, success="landed", target=200.0):
    """One run's numbers from its ``metrics.csv`` (a summary's rows are 100-episode means):
    ``first``, the first step whose return reaches ``target`` (None if none does); ``peak`` and
    ``final``, the largest and the last return; ``success``, the last value of the column
    ``success`` (NaN if the run has none)."""
    m = load_csv(os.path.join(run_dir, METRICS))
    returns = m["original_return"]
    hit = np.flatnonzero(returns >= target)
    return {"first": int(m["step"][hit[0]]) if hit.size else None,
            "peak": float(np.nanmax(returns)), "final": float(returns[-1]),
            "success": float(m[success][-1]) if success in m else np.nan}


def report_arms(arms, success="landed", target=200.0):
    """Print, per run and then per arm (``arms``: label -> run directories, ``<arm>__<seed>``),
    the first step at ``target`` or above, the peak and final return and the success rate, with
    the arm's mean +- standard error of the final return; return ``{label: [run_numbers]}``."""
    out = {}
    print(f"{'arm':22} {'seed':>4} {'first >= ' + f'{target:g}':>13} {'peak':>7} {'final':>7} "
          f"{success:>7}")
    for label, dirs in arms.items():
        rows = [run_numbers(d, success, target) for d in dirs]
        for d, row in zip(dirs, rows):
            first = "never" if row["first"] is None else f"~{row['first']:,}"
            print(f"{label:22} {str(d).rsplit('__', 1)[1]:>4} {first:>13} {row['peak']:7.1f} "
                  f"{row['final']:7.1f} {row['success']:7.2f}")
        finals = np.array([r["final"] for r in rows])
        reached = sum(r["first"] is not None for r in rows)
        se = finals.std(ddof=1) / np.sqrt(len(finals)) if len(finals) > 1 else np.nan
        print(f"{label:22} {'all':>4}   reached {target:g} in {reached}/{len(rows)} seeds; final "
              f"{finals.mean():.1f} +- {se:.1f} (mean +- s.e.)")
        out[label] = rows
    return out


class folded:
    """``with folded("..."):`` runs its block with what it prints and displays held back, then
    displays all of it folded, under a ``<details>`` title a reader clicks to open: the printed
    lines and any Markdown table in one Markdown display, each figure in an HTML one. So a
    worked answer's numbers stay hidden until the student asks for them, in every renderer that
    honours HTML's ``<details>`` (JupyterLab, the classic Notebook, VS Code, a repository
    browser), and the printed numbers are still a ``text/markdown`` output that
    ``tests/test_notebooks.py`` compares and the prose may quote. If the block raises, what it
    printed is printed unfolded first, so the failure can be read."""

    def __init__(self, summary="The numbers behind this answer"):
        self.summary = summary

    def __enter__(self):
        from IPython.utils.capture import capture_output

        self._capture = capture_output(stdout=True, stderr=False, display=True)
        self._captured = self._capture.__enter__()
        return self

    def __exit__(self, kind, error, traceback):
        self._capture.__exit__(kind, error, traceback)
        captured = self._captured
        if kind is not None:
            print(captured.stdout, end="")
            return False
        from IPython.display import HTML, Markdown, display

        tables, figures = [], []
        for out in captured.outputs:
            if "image/png" in out.data:
                figures.append((out.data["image/png"], (out.metadata or {}).get("image/png", {})))
            elif "text/markdown" in out.data:
                tables.append(out.data["text/markdown"])
            else:
                tables.append("```text\n" + out.data.get("text/plain", "") + "\n```")
        parts = [f"<details><summary>{self.summary}</summary>\n"]
        if captured.stdout:
            parts.append("```text\n" + captured.stdout.rstrip("\n") + "\n```\n")
        parts += [table.rstrip("\n") + "\n" for table in tables]
        if len(parts) > 1:
            display(Markdown("\n".join(parts) + "\n</details>"))
        for png, meta in figures:
            if isinstance(png, bytes):
                png = base64.b64encode(png).decode("ascii")
            width = f' width="{meta["width"]}"' if "width" in meta else ""
            record = "".join(f' data-{key.replace("_", "-")}="{value}"'
                             for key, value in meta.get("dylam_np", {}).items())
            display(HTML(f"<details><summary>{self.summary}: the figure</summary>"
                         f'<img src="data:image/png;base64,{png}"{width}{record}/></details>'))
        return False
