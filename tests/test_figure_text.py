"""Every figure a notebook shows can be read where it is shown (issue 30, item 7).

A figure is shown as a PNG, scaled to the width the notebook gives it (its output's
``width``, else the PNG's own), and never wider than ``MAX_SHOWN`` pixels, the column of
JupyterLab or a repository browser on an ordinary screen. ``dylam_np.figures.notebook.display_png``
records with each PNG the figure's width in inches and its smallest tick label in points
(``text_record``; ``folded`` carries them on its ``<img>``), so the label's height on screen is
``pt / 72 * shown width / inches`` pixels, whatever the dpi; it must be at least
``MIN_TEXT_PX`` (9). A PNG without that record was displayed some other way, and fails: show it
with ``display_png`` or ``show``. A figure without tick labels (a diagram) has nothing to check.
"""
import base64
import re
import struct
from pathlib import Path

import pytest

from dylam_np.figures.notebook import MAX_SHOWN, MIN_TEXT_PX

nbformat = pytest.importorskip("nbformat")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
_IMG = re.compile(r"<img\b[^>]*>")

#: Notebooks this test cannot hold yet, with the reason (a strict xfail: fixed, it must go).
NOT_YET = {}


def _png_width(b64):
    return struct.unpack(">I", base64.b64decode(b64[:64])[16:20])[0]


def shown_figures(nb):
    """``(cell index, PNG width, width shown, record or None)`` of every PNG ``nb`` shows."""
    found = []
    for index, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if "image/png" in data:
                meta = out.get("metadata", {}).get("image/png", {})
                png = data["image/png"]
                found.append((index, _png_width(png), meta.get("width"), meta.get("dylam_np")))
            html = data.get("text/html", "")
            html = html if isinstance(html, str) else "".join(html)
            for tag in _IMG.findall(html):
                src = re.search(r'src="data:image/png;base64,([^"]+)"', tag)
                if not src:
                    continue
                attrs = dict(re.findall(r'([\w-]+)="([^"]*)"', tag))
                record = ({"figure_inches": float(attrs["data-figure-inches"]),
                           "tick_label_pt": (None if attrs.get("data-tick-label-pt") == "None"
                                             else float(attrs["data-tick-label-pt"]))}
                          if "data-figure-inches" in attrs else None)
                found.append((index, _png_width(src[1]),
                              int(attrs["width"]) if "width" in attrs else None, record))
    return found


def tick_label_px(png_width, width, record):
    """The smallest tick label's height on screen in pixels (None: no tick labels)."""
    if record["tick_label_pt"] is None:
        return None
    shown = min(width or png_width, MAX_SHOWN)
    return record["tick_label_pt"] / 72 * shown / record["figure_inches"]


def figure_text_problems(name, nb):
    problems = []
    for index, png_width, width, record in shown_figures(nb):
        if record is None:
            problems.append(f"{name}, cell {index}: a {png_width} px PNG with no text record "
                            "(show it with dylam_np.figures.notebook.display_png or show)")
            continue
        px = tick_label_px(png_width, width, record)
        if px is not None and px < MIN_TEXT_PX:
            problems.append(
                f"{name}, cell {index}: tick labels {px:.1f} px high on screen ({record['tick_label_pt']:g} "
                f"pt on a {record['figure_inches']:g}-inch figure shown {min(width or png_width, MAX_SHOWN)} px "
                f"wide); draw it narrower, show it wider (at most {MAX_SHOWN}) or enlarge its labels")
    return problems


def test_the_arithmetic():
    record = {"figure_inches": 12.0, "tick_label_pt": 10.0}
    assert tick_label_px(1200, 560, record) == pytest.approx(10 / 72 * 560 / 12)     # 6.5 px
    assert tick_label_px(1200, None, record) == pytest.approx(10 / 72 * MAX_SHOWN / 12)
    assert tick_label_px(650, 560, {"figure_inches": 6.5, "tick_label_pt": 10.0}) > MIN_TEXT_PX
    assert tick_label_px(650, 560, {"figure_inches": 6.5, "tick_label_pt": None}) is None


def test_display_png_records_what_the_test_reads(monkeypatch):
    display = pytest.importorskip("IPython.display")
    from matplotlib.figure import Figure

    from dylam_np.figures import notebook as nd

    shown = []
    monkeypatch.setattr(display, "display", shown.append)
    fig = Figure(figsize=(6.5, 3))
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1])
    ax.tick_params(labelsize=7)
    nd.display_png(fig, width=560)
    image = shown[0]
    assert image.width == 560 and image.metadata == {
        "dylam_np": {"figure_inches": 6.5, "tick_label_pt": 7.0}}
    assert nd.smallest_tick_label_pt(Figure()) is None


@pytest.mark.parametrize("path", [
    pytest.param(p, marks=pytest.mark.xfail(strict=True, reason=NOT_YET[p.name]))
    if p.name in NOT_YET else p for p in NOTEBOOKS], ids=[p.stem for p in NOTEBOOKS])
def test_every_shown_figure_has_tick_labels_a_reader_can_read(path):
    nb = nbformat.read(path, as_version=4)
    problems = figure_text_problems(path.name, nb)
    assert shown_figures(nb), f"{path.name} shows no figure"
    assert not problems, "\n".join(problems)
