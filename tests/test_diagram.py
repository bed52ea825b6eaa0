"""The data-flow figure (dylam_np/figures/diagram.py, issue 20 item 3): each label in its box, the
arrows from box to box in the data flow's order and around the other boxes, no text over
another or out of the figure, no two boxes overlapping, every equation it cites a row of
docs/equations.md, and the committed PNG what the code draws now."""
import os
import re

import matplotlib
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.image import imread
from matplotlib.text import Annotation, Text
from PIL import Image

from dylam_np.figures import diagram

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PNG = os.path.join(ROOT, "docs", "figures", "dylam_dataflow.png")

#: what each box must say (a substring of one of its texts), written here, not read from
#: the module, so a label dropped or moved there fails here
LABELS = {
    "env": ["Environment", r"\mathbf{r}_t = (r_t^{1}, \ldots, r_t^{N})", "no weights"],
    "critic": ["N heads", "Q_{1}, \\ldots, Q_{N}", "Eq. 4.10", "V_{1}", "GAE", "A_{1}"],
    "queue": ["queue", "RQ", "last E episodes"],
    "eq45": ["Eq. 4.5", r"\bar R_t = R_t + \tau\,(\bar R_{t-1} - R_t)"],
    "eq46": ["Eq. 4.6", r"\zeta_i = \mathrm{clip}", r"{R_{\max} - \bar R_i}{R_{\max} - R_{\min}}",
             "0,\\ 1"],
    "eq47": ["Eq. 4.7",
             r"\lambda_i = \dfrac{e^{\zeta_i} - 1}{{\sum}_j (e^{\zeta_j} - 1) + \epsilon}"],
    "actor": ["objective", r"{\sum}_i \lambda_i Q_i", "Eq. 4.11",
              r"\hat R = {\sum}_i \lambda_i A_i", "Eq. 4.12", "clipped surrogate", "Eq. 4.13"],
}
NOTES = ["Theorem 4.1.1", "fixed $\\lambda$", "Theorem 4.2.1", "E \\gg 1"]
#: the data flow, in the order it is drawn: reward to the critic and to the queue, Eqs.
#: 4.5-4.7, lambda and the critic's heads to the actor, the action back to the environment
FLOW = [("env", "critic"), ("env", "queue"), ("queue", "eq45"), ("eq45", "eq46"),
        ("eq46", "eq47"), ("eq47", "actor"), ("critic", "actor"), ("actor", "env")]


def drawn(n_components=None):
    fig = diagram.draw_dataflow(n_components=n_components)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return fig, canvas.get_renderer()


@pytest.fixture(scope="module")
def figure():
    return drawn()


def texts(fig):
    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


def boxes(fig, renderer):
    """gid -> the box's extent in pixels."""
    ax = fig.axes[0]
    return {p.get_gid(): p.get_window_extent(renderer) for p in ax.patches if p.get_gid()}


def inside(bbox, x, y, margin=0.0):
    return bbox.x0 - margin <= x <= bbox.x1 + margin and bbox.y0 - margin <= y <= bbox.y1 + margin


def test_each_label_is_in_its_box(figure):
    fig, _ = figure
    by_box = {}
    for t in texts(fig):
        by_box.setdefault(t.get_gid(), []).append(t.get_text())
    for box, labels in LABELS.items():
        for label in labels:
            assert any(label in s for s in by_box.get(box, [])), (box, label, by_box.get(box))
    free = by_box.get(None, [])
    for note in NOTES:
        assert any(note in s for s in free), (note, free)
    eq47 = " ".join(by_box["eq47"])
    assert "+ \\epsilon" in eq47 and "- \\epsilon" not in eq47  # docs/errata.md, entry 3


def test_every_equation_cited_is_a_row_of_equations_md(figure):
    fig, _ = figure
    with open(os.path.join(ROOT, "docs", "equations.md")) as f:
        cells = [line.split("|")[1] for line in f if line.startswith("| ")]
    cited = set()
    for t in texts(fig):
        for kind, a, b in re.findall(r"(Eqs?\.|Theorem) (\d+\.\d+(?:\.\d+)?)(?:-(\d+\.\d+))?",
                                     t.get_text()):
            cited |= {("Theorem" if kind == "Theorem" else "Eq.", x) for x in (a, b) if x}
    assert {x for k, x in cited if k == "Eq."} >= {"4.5", "4.6", "4.7", "4.10", "4.11",
                                                   "4.12", "4.13"}
    for kind, number in sorted(cited):
        row = re.compile(rf"{re.escape(kind)} {re.escape(number)}(?![\d.])")
        assert any(row.search(c) for c in cells), f"{kind} {number} is no row of equations.md"


def test_arrows_go_from_box_to_box_in_the_data_flows_order(figure):
    fig, renderer = figure
    ax = fig.axes[0]
    extents = boxes(fig, renderer)
    arrows = [t for t in ax.texts if isinstance(t, Annotation)]
    assert len(arrows) == len(FLOW)
    for arrow, (start, end) in zip(arrows, FLOW):
        points = {"start": ax.transData.transform(arrow.xyann),
                  "end": ax.transData.transform(arrow.xy)}
        for which, box in (("start", start), ("end", end)):
            holders = [b for b, e in extents.items() if inside(e, *points[which], margin=2)]
            assert holders == [box], f"arrow {start}->{end}: its {which} lies in {holders}"


def test_arrows_pass_around_the_other_boxes(figure):
    fig, renderer = figure
    extents = boxes(fig, renderer)
    arrows = [t for t in fig.axes[0].texts if isinstance(t, Annotation)]
    for arrow, (start, end) in zip(arrows, FLOW):
        patch = arrow.arrow_patch
        for poly in patch.get_transform().transform_path(patch.get_path()).to_polygons(
                closed_only=False):
            for p, q in zip(poly[:-1], poly[1:]):
                for s in np.linspace(0, 1, 25):
                    x, y = p + s * (q - p)
                    hit = [b for b, e in extents.items()
                           if b not in (start, end) and inside(e, x, y, margin=-1)]
                    assert not hit, f"arrow {start}->{end} crosses box {hit}"


def test_no_text_leaves_the_figure_or_covers_another(figure):
    fig, renderer = figure
    frame = fig.bbox
    found = texts(fig)
    extents = [t.get_window_extent(renderer) for t in found]
    for t, e in zip(found, extents):
        assert (e.x0 >= frame.x0 and e.y0 >= frame.y0 and e.x1 <= frame.x1
                and e.y1 <= frame.y1), f"{t.get_text()!r} leaves the figure: {e}"
    for i in range(len(found)):
        for j in range(i + 1, len(found)):
            assert not extents[i].overlaps(extents[j]), (found[i].get_text(),
                                                         found[j].get_text())


def test_texts_stay_in_their_boxes_and_out_of_the_others(figure):
    fig, renderer = figure
    extents = boxes(fig, renderer)
    for t in texts(fig):
        e = t.get_window_extent(renderer)
        for box, b in extents.items():
            if t.get_gid() == box:
                assert (e.x0 >= b.x0 + 2 and e.x1 <= b.x1 - 2 and e.y0 >= b.y0 + 2
                        and e.y1 <= b.y1 - 2), f"{t.get_text()!r} overflows box {box}"
            else:
                assert not e.overlaps(b), f"{t.get_text()!r} lies on box {box}"


def test_boxes_do_not_overlap(figure):
    fig, renderer = figure
    extents = boxes(fig, renderer)
    assert set(extents) == set(LABELS)
    names = sorted(extents)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not extents[a].overlaps(extents[b]), f"boxes {a} and {b} overlap"


def test_n_components_is_written_in_place_of_n():
    fig, _ = drawn(10)
    joined = " ".join(t.get_text() for t in texts(fig))
    assert "10 heads" in joined and "Q_{10}" in joined and "r_t^{10}" in joined
    assert "Q_{N}" not in joined
    assert diagram._seq("Q", 1) == "Q_{1}"
    assert diagram._seq("Q", 2) == "Q_{1}, Q_{2}"
    assert "Q_{4}" in " ".join(t.get_text() for t in texts(drawn(np.int64(4))[0]))
    for bad in (0, -1, True, 2.5, "3"):
        with pytest.raises(ValueError):
            diagram.draw_dataflow(n_components=bad)


def test_committed_png_is_what_the_code_draws(tmp_path):
    """Exact, pixel for pixel, under the matplotlib that drew the committed PNG (its
    version is in the PNG); under another one, text may be rendered a little differently,
    so then the same shape and at most 2% of the pixels visibly different."""
    out = str(tmp_path / "dataflow.png")
    assert diagram.main(["--out", out]) == 0
    committed, now = imread(PNG), imread(out)
    assert committed.shape == now.shape == (616, 1001, 4)
    with Image.open(PNG) as im:
        software = im.info.get("Software", "")
    hint = "redraw it: python -m dylam_np.diagram --out docs/figures/dylam_dataflow.png"
    if f"version{matplotlib.__version__}," in software:
        assert np.array_equal(committed, now), hint
    else:
        changed = np.mean(np.max(np.abs(committed - now), axis=2) > 0.25)
        assert changed <= 0.02, f"{changed:.1%} of the pixels differ; {hint}"
    assert os.path.getsize(PNG) < 150 * 1024


@pytest.mark.parametrize("args, message", [
    (["--out", "/no/such/directory/x.png"], "cannot write"),
    (["--out", "figure.jpeg2"], "must end in .png"),
    (["--out", "x.png", "--components", "0"], "positive integer"),
    ([], "required"),
])
def test_cli_refuses_in_one_line(args, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert diagram.main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "python -m dylam_np.diagram" in err
    assert os.listdir(tmp_path) == []


# --- the skills MDP of Chapter 1 (diagram.draw_skills_mdp) -----------------------------------

@pytest.mark.parametrize("lengths", [(1, 5), (1, 3, 6), (2,)])
def test_skills_mdp_drawing_has_a_circle_per_state_and_an_arrow_per_transition(lengths):
    """Checked against the MDP's own arrays, not against diagram.skills_transitions: one
    circle per state, one arrow per (s, s') with P[s, a, s'] > 0 for some a (but the terminal
    state's loop onto itself), and a reward label on exactly the arrows where R pays."""
    from matplotlib.patches import Circle

    from dylam_np.theory import skills_mdp
    mdp = skills_mdp(lengths=lengths, n_actions=3)
    fig = diagram.draw_skills_mdp(mdp)
    ax = fig.axes[0]
    circles = [p.get_gid() for p in ax.patches
               if isinstance(p, Circle) and "inner ring" not in p.get_gid()]
    assert sorted(circles) == sorted(mdp.state_names) and len(circles) == mdp.n_states
    names = mdp.state_names
    expected = {f"{names[s]}->{names[t]}" for s, t in np.argwhere(mdp.P.max(axis=1) > 0)
                if not (s == t and mdp.terminal[s])}
    arrows = [t for t in ax.texts if isinstance(t, Annotation)]
    assert sorted(a.get_gid() for a in arrows) == sorted(expected)
    paying = {(int(s), int(t)) for _, s, _, t in np.argwhere(mdp.R != 0)}
    assert len(paying) == len(lengths)  # each skill pays once, at its last decision
    for i in range(len(lengths)):
        assert sum(f"on $r^{{{i + 1}}}$" in t.get_text() for t in ax.texts) == 1
        assert any(f"component $r^{{{i + 1}}}$ ({mdp.reward_names[i]})" in t.get_text()
                   for t in ax.texts)
    assert sum("pays" in t.get_text() for t in ax.texts) == len(paying)


def test_draw_skills_mdp_refuses_another_mdp():
    from dylam_np.theory import FiniteMDP
    mdp = FiniteMDP(np.ones((1, 1, 1)), np.zeros((1, 1, 1)), [1.0], 0.9, state_names=("x",))
    with pytest.raises(ValueError, match="not a state of theory.skills_mdp"):
        diagram.draw_skills_mdp(mdp)
