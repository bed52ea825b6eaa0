"""Draw DyLam's data flow, with the equation numbers of Chapter 4, as one figure in code.

``draw_dataflow(out_path=None, n_components=None)`` draws it (``python -m dylam_np.diagram
--out PNG`` writes it): the environment's vector reward goes to the critic's N heads (every
step) and, as per-component episode returns, to the episode queue RQ; the queue's mean is
smoothed (Eq. 4.5), scored (Eq. 4.6) and turned into the weights lambda (Eq. 4.7, with
``+ eps``: docs/errata.md, entry 3), which weight the critic's heads in the actor's objective
only (Eqs. 4.11-4.13); Theorems 4.1.1 and 4.2.1 are notes at the bottom. Every box is a patch
whose ``gid`` is its name in ``BOXES``, every text in a box has that ``gid`` too, and every
arrow is an annotation whose ``gid`` is ``"start->end"`` (``ARROWS``), so a test can check
what is drawn where. ``n_components`` writes that number in place of N. The docs' copy is
``docs/figures/dylam_dataflow.png``; ``tests/test_diagram.py`` checks that it is current.

``draw_skills_mdp(mdp)`` draws Chapter 1's problem, the MDP of ``theory.examples.skills_mdp``, from its
own arrays: a circle per state, an arrow per transition (``P > 0``), the rewards where ``R``
pays, each skill's reward component named over it.
"""
import numbers
import os
import re
import sys

import numpy as np

from ..runs.options import ArgumentParser, nonblank, positive_int, report
from ..runs.errors import UsageError
from ..runs.run_plots import check_backend, new_figure, finish

FIGURE = os.path.join("docs", "figures", "dylam_dataflow.png")

#: name -> (x0, y0, width, height) in the axes' data units (x 0..100, y 0..60)
BOXES = {
    "env": (1, 34, 24, 19), "critic": (31, 34, 33, 19), "actor": (70, 34, 29, 19),
    "queue": (1, 11, 20, 15), "eq45": (25, 11, 21, 15), "eq46": (50, 11, 25, 15),
    "eq47": (79, 11, 20, 15),
}
#: (start, end, label) in the order they are drawn: the data flow, then the action back
ARROWS = [
    ("env", "critic", r"$\mathbf{r}_t$"),
    ("env", "queue", "episode returns,\nper component"),
    ("queue", "eq45", "$R_t$"),
    ("eq45", "eq46", r"$\bar R_t$"),
    ("eq46", "eq47", r"$\zeta$"),
    ("eq47", "actor", r"$\lambda$"),
    ("critic", "actor", "$Q_i$ or $A_i$"),
    ("actor", "env", r"action $a_t$ of $\pi_\theta$"),
]
COLOURS = {"env": "#dde8f4", "critic": "#e3f1dc", "actor": "#f6e2d3", "queue": "#eeeeee",
           "eq45": "#f2ecd7", "eq46": "#f2ecd7", "eq47": "#f2ecd7"}


def _seq(symbol, n, sup=False):
    """``symbol_1, ..., symbol_n`` in mathtext (as superscripts with ``sup``)."""
    mark = "^" if sup else "_"
    items = [f"{symbol}{mark}{{{k}}}" for k in ([1, 2, 3][:n] if n and n <= 3 else [1])]
    if not n or n > 3:
        items += [r"\ldots", f"{symbol}{mark}{{{n or 'N'}}}"]
    return ", ".join(items)


def box_texts(n=None):
    """name -> (title, body) of every box; ``n`` components (None: the symbol N)."""
    N = str(n) if n else "N"
    return {
        "env": ("Environment", "returns, every step, a vector\n"
                f"reward $\\mathbf{{r}}_t = ({_seq('r_t', n, sup=True)})$:\n"
                "one component per objective,\nno weights inside"),
        "critic": (f"Critic: {N} heads, no weights", f"DDPG: ${_seq('Q', n)}$\n"
                   "one target and loss each (Eq. 4.10)\n"
                   f"PPO: ${_seq('V', n)}$, per-component\n"
                   f"GAE advantages ${_seq('A', n)}$"),
        "actor": ("The actor's objective", "DDPG: ${\\sum}_i \\lambda_i Q_i$ (Eq. 4.11)\n"
                  "PPO: $\\hat R = {\\sum}_i \\lambda_i A_i$ (Eq. 4.12)\n"
                  "in the clipped surrogate\n$L^{CLIP}$ (Eq. 4.13)"),
        "queue": ("Episode queue RQ", "the returns of the\nlast E episodes, per\n"
                  f"component; $R_t$ = its mean\n(until full: $\\lambda_i = 1/{N}$)"),
        "eq45": ("Eq. 4.5: smoothing", r"$\bar R_t = R_t + \tau\,(\bar R_{t-1} - R_t)$"),
        "eq46": ("Eq. 4.6: inverse score", r"$\zeta_i = \mathrm{clip}\left(\dfrac{R_{\max}"
                 r" - \bar R_i}{R_{\max} - R_{\min}},\ 0,\ 1\right)$"),
        "eq47": ("Eq. 4.7: the weights", r"$\lambda_i = \dfrac{e^{\zeta_i} - 1}"
                 r"{{\sum}_j (e^{\zeta_j} - 1) + \epsilon}$"),
    }


NOTES = [r"Theorem 4.1.1: with a fixed $\lambda$, the gradient of ${\sum}_i \lambda_i Q_i$ "
         r"is still a policy gradient (Eq. 4.1).",
         r"Theorem 4.2.1: a slowly moving $\lambda$ ($E \gg 1$, $\tau\,(R_t - R_{t-1}) \approx 0$) "
         r"still gives a policy gradient, approximately (Eqs. 4.8-4.9)."]


def _edge_points(a, b):
    """Where the arrow from box ``a`` to box ``b`` leaves ``a`` and enters ``b``: across
    the gap between them, horizontally or vertically (the action goes over the top)."""
    (ax0, ay0, aw, ah), (bx0, by0, bw, bh) = BOXES[a], BOXES[b]
    if ax0 >= bx0 + bw and ay0 == by0:  # back, right to left: over the top
        return (ax0 + aw / 2, ay0 + ah), (bx0 + bw / 2, by0 + bh)
    if ax0 + aw <= bx0:  # left to right
        y = (max(ay0, by0) + min(ay0 + ah, by0 + bh)) / 2
        return (ax0 + aw, y), (bx0, y)
    x = (max(ax0, bx0) + min(ax0 + aw, bx0 + bw)) / 2  # one above the other
    return ((x, ay0), (x, by0 + bh)) if ay0 > by0 else ((x, ay0 + ah), (x, by0))


def draw_dataflow(out_path=None, n_components=None):
    """The figure of DyLam's data flow; ``out_path`` and the return as ``runs.run_plots.finish``
    (the figure itself if ``out_path`` is None). ``n_components`` (an int >= 1, or None for
    the symbol N) is the number of reward components written in the labels."""
    from matplotlib.patches import FancyBboxPatch
    if n_components is not None and (not isinstance(n_components, numbers.Integral)
                                     or isinstance(n_components, bool) or n_components < 1):
        raise ValueError(f"n_components must be an integer >= 1 or None, got {n_components!r}")
    fig, axes = new_figure((9.1, 5.6))
    fig.subplots_adjust(0, 0, 1, 1)  # tight_layout measures the texts at this, their scale
    ax = axes[0, 0]
    ax.set_xlim(0, 100)
    ax.set_ylim(0, 60)
    ax.axis("off")
    for name, (title, body) in box_texts(n_components).items():
        x0, y0, w, h = BOXES[name]
        ax.add_patch(FancyBboxPatch((x0, y0), w, h, boxstyle="round,pad=0,rounding_size=1",
                                    fc=COLOURS[name], ec="#444444", lw=1, gid=name))
        ax.text(x0 + w / 2, y0 + h - 1.2, title, ha="center", va="top", fontsize=10,
                weight="bold", gid=name)
        ax.text(x0 + w / 2, y0 + (h - 3.5) / 2, body, ha="center", va="center", fontsize=9,
                linespacing=1.35, gid=name)
    for start, end, label in ARROWS:
        (x0, y0), (x1, y1) = _edge_points(start, end)
        over = start == "actor"
        ax.annotate("", xy=(x1, y1), xytext=(x0, y0), gid=f"{start}->{end}",
                    arrowprops=dict(arrowstyle="-|>", color="#333333", lw=1.3, shrinkA=0,
                                    shrinkB=0, mutation_scale=14, connectionstyle=(
                                        "bar,fraction=0.06" if over else "arc3")))
        if over:
            ax.text((x0 + x1) / 2, y0 + 4.4, label, ha="center", va="center", fontsize=9,
                    bbox=dict(fc="white", ec="none", pad=1))
        elif y0 == y1:
            ax.text((x0 + x1) / 2, y0 + 0.8, label, ha="center", va="bottom", fontsize=9)
        else:
            ax.text(x0 + 1, (y0 + y1) / 2, label, ha="left", va="center", fontsize=9)
    for k, note in enumerate(NOTES):
        ax.text(1, 6.5 - 4 * k, note, ha="left", va="center", fontsize=9, style="italic")
    return finish(fig, out_path)

_SKILL_STATE = re.compile(r"^skill(\d+)\[(\d+)\]( off)?$")


def _skills_layout(mdp):
    """state index -> (column, row) of ``theory.examples.skills_mdp``'s states, read from their names
    (row 1: the "on" track, row 0: the "failed" track; the terminal state last, on row 1),
    and the columns of each skill as ``[(first, last), ...]``."""
    names = mdp.state_names or ()
    if len(names) != mdp.n_states:
        raise ValueError("draw_skills_mdp needs the state names of theory.skills_mdp")
    parsed, lengths = {}, {}
    for k, name in enumerate(names):
        m = _SKILL_STATE.match(name)
        if m:
            i, j = int(m.group(1)), int(m.group(2))
            parsed[k] = (i, j, m.group(3) is None)
            lengths[i] = max(lengths.get(i, 0), j + 1)
        elif not (mdp.terminal is not None and mdp.terminal[k]):
            raise ValueError(f"state {name!r} is not a state of theory.skills_mdp")
    if sorted(lengths) != list(range(len(lengths))):
        raise ValueError(f"the skills are not numbered 0..N-1: {sorted(lengths)}")
    first = np.cumsum([0] + [lengths[i] for i in range(len(lengths))])
    where = {k: (int(first[i]) + j, 1 if on else 0) for k, (i, j, on) in parsed.items()}
    for k in range(mdp.n_states):
        if k not in where:
            where[k] = (int(first[-1]), 1)
    return where, [(int(first[i]), int(first[i + 1]) - 1) for i in range(len(lengths))]


def _actions(acts, n):
    """A set of actions in words: any a, a=0, a≠0 or a∈{...}."""
    acts = sorted(acts)
    if len(acts) == n:
        return "any $a$"
    if len(acts) == 1:
        return f"$a={acts[0]}$"
    if acts == list(range(1, n)):
        return r"$a\neq0$"
    return "$a\\in\\{" + ",".join(map(str, acts)) + "\\}$"


def skills_transitions(mdp):
    """The arrows ``draw_skills_mdp`` draws: ``(s, s2, actions, rewards)`` for every pair of
    states with ``P[s, a, s2] > 0`` for some action, except a terminal state's loop onto
    itself; ``rewards`` is ``[(i, value, actions), ...]`` for each component ``i`` that pays
    on that transition (``R[i, s, a, s2] != 0``)."""
    out = []
    for s, s2 in np.argwhere(mdp.P.max(axis=1) > 0):
        if s == s2 and mdp.terminal is not None and mdp.terminal[s]:
            continue
        acts = np.flatnonzero(mdp.P[s, :, s2] > 0)
        pays = []
        for i in range(mdp.R.shape[0]):
            r = mdp.R[i, s, :, s2]
            if np.any(r[acts] != 0):
                values = set(r[acts][r[acts] != 0])
                pays.append((i, float(values.pop()) if len(values) == 1 else None,
                             [int(a) for a in acts if r[a] != 0]))
        out.append((int(s), int(s2), [int(a) for a in acts], pays))
    return out


def draw_skills_mdp(mdp, out_path=None):
    """The MDP of ``theory.examples.skills_mdp`` as a graph; ``out_path`` and the return as
    ``runs.run_plots.finish``. Drawn from the MDP's own arrays: one circle per state (``gid`` its
    name; the terminal one doubled), placed by its name (the "on" track above, the "failed"
    track below, the skills left to right), and one arrow per transition of
    ``skills_transitions`` (``gid`` ``"name->name"``), labelled with its actions and, where
    ``R`` pays, with the component and its reward. A bracket over each skill names its reward
    component (``mdp.reward_names``)."""
    from matplotlib.patches import Circle
    where, skills = _skills_layout(mdp)
    names, n_actions = mdp.state_names, mdp.n_actions
    n_cols = max(c for c, _ in where.values()) + 1
    (xa, xb), (ya, yb) = (-1.5, n_cols - 0.6), (-0.55, 2.05)
    fig, axes = new_figure((1.3 * (xb - xa), 1.3 * (yb - ya)))
    ax = axes[0, 0]
    ax.set_xlim(xa, xb)
    ax.set_ylim(ya, yb)
    ax.set_aspect("equal")
    ax.axis("off")
    radius = 0.24
    on_colour, off_colour = "#e3f1dc", "#eeeeee"
    for k, (c, row) in where.items():
        name = names[k]
        terminal = mdp.terminal is not None and mdp.terminal[k]
        ax.add_patch(Circle((c, row), radius, fc="#dde8f4" if terminal else (
            on_colour if row else off_colour), ec="#444444", lw=1, gid=name))
        if terminal:
            ax.add_patch(Circle((c, row), radius * 0.8, fc="none", ec="#444444", lw=1,
                                gid=f"{name} (inner ring)"))
            label = name
        else:
            m = _SKILL_STATE.match(name)
            label = str(int(m.group(2)) + 1)
        ax.text(c, row, label, ha="center", va="center", fontsize=9, gid=name)
        if mdp.mu0[k] > 0:
            ax.text(c - radius - 0.06, row + radius + 0.02, "start", ha="right", va="bottom",
                    fontsize=8, style="italic")
    ax.text(-0.45, 1, "all right\nso far", ha="right", va="center", fontsize=8)
    ax.text(-0.45, 0, "a wrong\naction: the\nskill failed,\nactions do\nnothing",
            ha="right", va="center", fontsize=7)
    for s, s2, acts, pays in skills_transitions(mdp):
        (x0, y0), (x1, y1) = where[s], where[s2]
        d = np.hypot(x1 - x0, y1 - y0)
        ux, uy = (x1 - x0) / d, (y1 - y0) / d
        paying = bool(pays)
        ax.annotate("", xy=(x1 - ux * radius, y1 - uy * radius),
                    xytext=(x0 + ux * radius, y0 + uy * radius), gid=f"{names[s]}->{names[s2]}",
                    arrowprops=dict(arrowstyle="-|>", color="#b35a1f" if paying else "#333333",
                                    lw=1.6 if paying else 1.1, shrinkA=0, shrinkB=0,
                                    mutation_scale=12))
        label = _actions(acts, n_actions)
        for i, value, pay_acts in pays:
            what = "pays" if value is None else f"pays {value:g}"
            label += f"\n{_actions(pay_acts, n_actions)} {what}\non $r^{{{i + 1}}}$"
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        if y0 == y1:
            ax.text(mx, my + (0.05 if y0 else -0.05), label, ha="center",
                    va="bottom" if y0 else "top", fontsize=7.5,
                    color="#b35a1f" if paying else "black")
        else:
            ax.text(mx + 0.05, my, label, ha="left", va="center", fontsize=7.5,
                    color="#b35a1f" if paying else "black")
    reward_names = mdp.reward_names or tuple(str(i + 1) for i in range(len(skills)))
    for i, (a, b) in enumerate(skills):
        y = 1.55
        ax.plot([a - 0.3, a - 0.3, b + 0.3, b + 0.3], [y - 0.06, y, y, y - 0.06], color="#444444",
                lw=1)
        n = b - a + 1
        ax.text((a + b) / 2, y + 0.05, f"skill {i + 1}: {n} decision{'s' if n > 1 else ''}\n"
                f"reward component $r^{{{i + 1}}}$ ({reward_names[i]})", ha="center",
                va="bottom", fontsize=8)
    return finish(fig, out_path)


def main(argv=None):
    p = ArgumentParser(prog="python -m dylam_np.diagram", description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, type=nonblank,
                   help=f"the image to write, e.g. {FIGURE} (the docs' copy)")
    p.add_argument("--components", type=positive_int, metavar="N",
                   help="write this number of reward components in place of the symbol N")
    try:
        args = p.parse_args(argv)
        check_backend()
        kind = os.path.splitext(args.out)[1].lstrip(".").lower()
        if kind not in ("png", "svg", "pdf"):
            raise UsageError(f"--out must end in .png, .svg or .pdf, got {args.out!r}")
        path = draw_dataflow(args.out, args.components)
    except UsageError as e:
        return report(p.prog, e)
    except OSError as e:
        return report(p.prog, UsageError(f"cannot write {args.out!r}: {e.strerror or e}"))
    print(f"{path} ({os.path.getsize(path) / 1024:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
