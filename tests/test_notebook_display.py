"""Tests of dylam_np/figures/notebook.py: the figure helper and the run report of the notebooks."""
import io

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from dylam_np.figures import notebook as nd
from dylam_np.runs.run_plots import EmptyFigure
from dylam_np.runs.run_writer import RunWriter


def curve_figure(n=50):
    fig = Figure(figsize=(6, 3))
    ax = fig.subplots()
    x = np.linspace(0, 1, n)
    for k in range(4):
        ax.plot(x, np.sin(6 * x + k), label=f"c{k}")
        ax.fill_between(x, np.sin(6 * x + k) - 0.1, np.sin(6 * x + k) + 0.1, alpha=0.2)
    ax.legend()
    return fig


def test_png_bytes_is_a_png_of_at_most_256_colours_and_smaller_than_matplotlibs():
    fig = curve_figure()
    small = nd.png_bytes(fig)
    assert small[:8] == b"\x89PNG\r\n\x1a\n"
    picture = Image.open(io.BytesIO(small))
    assert picture.mode == "P" and len(picture.getcolors(256)) <= 256
    assert picture.size == (600, 300)                     # 6 x 3 inches at DPI = 100
    plain = io.BytesIO()
    fig.savefig(plain, format="png", dpi=nd.DPI)
    assert len(small) < 0.6 * len(plain.getvalue())
    assert Image.open(io.BytesIO(nd.png_bytes(fig, dpi=50))).size == (300, 150)


def test_show_checks_displays_and_returns_the_figure(monkeypatch):
    display = pytest.importorskip("IPython.display")
    shown, calls = [], []
    monkeypatch.setattr(display, "display", shown.append)

    def draw(out_path, title):
        calls.append((out_path, title))
        return curve_figure()

    fig = nd.show(draw, title="x", width=300)
    assert calls == [(None, "x")]                         # the plots' out_path=None: a figure
    assert isinstance(fig, Figure) and len(shown) == 1
    assert isinstance(shown[0], display.Image) and shown[0].width == 300
    assert shown[0].data == nd.png_bytes(fig)

    def empty(out_path):
        return Figure().add_subplot().figure

    with pytest.raises(EmptyFigure, match="no finite data point"):
        nd.show(empty)
    assert len(shown) == 1                                # an empty figure is not displayed


def test_drawn_reads_the_curves_by_label():
    fig = curve_figure(5)
    curves = nd.drawn(fig)
    assert list(curves) == ["c0", "c1", "c2", "c3"]
    x, y = curves["c2"]
    np.testing.assert_array_equal(x, np.linspace(0, 1, 5))
    np.testing.assert_array_equal(y, np.sin(6 * x + 2))


def _summary(path, returns, landed):
    run = RunWriter(str(path), {"seed": 1}, ["a"], ["loss"], success_key="landed")
    for k, (r, s) in enumerate(zip(returns, landed), start=1):
        run.log_episode({"step": 1000 * k, "original_return": float(r), "returns": np.zeros(1),
                         "length": 10, "success": float(s)})
    run.close()
    return str(path)


def test_report_arms_prints_every_run_and_each_arms_mean(tmp_path, capsys):
    good = [_summary(tmp_path / f"dylam__{s}", [-50, 120, 210 + s, 190], [0, 1, 1, 1])
            for s in (1, 2)]
    bad = [_summary(tmp_path / "scalar__1", [-80, 20, 150, 100], [0, 0, 1, 0])]
    out = nd.report_arms({"DyLam": good, "PPO": bad})
    assert out["DyLam"][0] == {"first": 3000, "peak": 211.0, "final": 190.0, "success": 1.0}
    assert out["PPO"] == [{"first": None, "peak": 150.0, "final": 100.0, "success": 0.0}]
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["arm", "seed", "first", ">=", "200", "peak", "final", "landed"]
    assert lines[1].split() == ["DyLam", "1", "~3,000", "211.0", "190.0", "1.00"]
    assert lines[3].split()[:2] == ["DyLam", "all"]
    assert lines[3].endswith("reached 200 in 2/2 seeds; final 190.0 +- 0.0 (mean +- s.e.)")
    assert lines[4].split() == ["PPO", "1", "never", "150.0", "100.0", "0.00"]
    assert lines[5].endswith("reached 200 in 0/1 seeds; final 100.0 +- nan (mean +- s.e.)")
    assert np.isnan(nd.run_numbers(good[0], success="goal")["success"])   # no such column
