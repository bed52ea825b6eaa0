"""DyLam's weights recomputed from a logged run's returns, with other ranges, smoothing or
queue length: the interactive explorer of Chapter 4 (``explore``) and its static figure.

    python -m dylam_np.explorer --out docs/figures/dylam_explorer.png

Three layers, each usable without the next:

* ``load_run(dir)``: a DyLam run (or its summary in ``docs/data``) as a ``LoggedRun``: each
  component's episode returns in the rows of its ``metrics.csv``, its ranges, its settings
  and the weights it logged.
* ``recompute(returns, r_min, r_max, tau, queue_len)``: a pure function. It feeds the rows
  one by one to the package's own ``weighting.DyLam`` (Eqs. 4.5-4.7: the queue mean, its
  smoothing, the inverse score ``zeta``, the weights ``lambda``) and returns what DyLam
  computed after each row. Nothing of Eqs. 4.5-4.7 is written again here.
* ``draw(run, settings, component)``: a matplotlib ``Figure`` (drawn off-screen), one row of
  three panels per setting: the component's return and its smoothed queue mean between its
  ``R_min`` and ``R_max``; every ``zeta`` (Eq. 4.6); every ``lambda`` (Eq. 4.7) with the
  weight the run itself logged for the component, dotted.

``explore(run)`` wires ipywidgets sliders (``R_min``, ``R_max`` of a chosen component,
``tau``, ``E``) to ``draw``: each change recomputes and redraws.

**What a row is.** A summary's ``metrics.csv`` holds, at 200 steps, the mean of the last 100
episodes; a run directory's holds one row per episode. The explorer puts one row into the
queue per weight update, so here ``E`` counts rows and ``tau`` acts once per row. On a
summary one row already averages 100 episodes, ten times the run's own queue of 10, so the
settings nearest the run's are ``E = 1`` row and its ``tau`` per weight update raised to the
number of updates between two rows (the same time constant, ``LoggedRun.defaults``), with its
ranges. They are not the run's own: the weights recomputed from a summary are close to those
the run logged, not equal to them, since the run saw its last 10 episodes at each of its own
updates, and the explorer sees one 100-episode mean per row. The figures say so.
"""
import io
import os
import sys

import numpy as np

from ..experiments.replay import load_run, recompute_run
from ..runs.run_plots import check_backend, new_figure, finish
from ..runs.smoothing import running_mean

FIGURE = os.path.join("docs", "figures", "dylam_explorer.png")
_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the repo
#: The run the static figure and the notebook explore: DDPG + DyLam on the soccer task, 1M
#: steps (Figs. 13, 14), and the component whose range the sliders move first.
DEFAULT_RUN = os.path.join("docs", "data", "soccer", "DyLam__1")
DEFAULT_COMPONENT = "Move"
#: The static figure's contrasting setting: Move's R_max from the thesis's 0.5 to 1.0, a
#: return the agent never reaches (Chapter 6: a range set too high).
CONTRAST = {"component": "Move", "r_max": 1.0}


def describe(run, setting, component):
    """``component``'s range in ``setting``, then its queue length and smoothing; for the
    setting nearest the run's own (``LoggedRun.defaults``), how it differs from what the run
    did: on a summary a row is a 100-episode mean, where the run's queue held its last E
    episodes; on a run directory the weights move once per episode (the run moved them once
    per rollout or gradient step)."""
    i = run.index(component)
    own = run.defaults()
    same = all(np.array_equal(setting[k], own[k]) for k in ("r_min", "r_max")) and all(
        setting[k] == own[k] for k in ("tau", "queue_len", "floor"))
    rows = "row" if setting["queue_len"] == 1 else "rows"
    return (f"{component}: $R_{{min}}$ = {setting['r_min'][i]:g}, "
            f"$R_{{max}}$ = {setting['r_max'][i]:g} (dashed)\n"
            f"E = {setting['queue_len']} {rows}, tau = {setting['tau']:.3g} per row"
            + (f" (nearest the run's:\n100-episode means, not its queue of {run.queue_len} "
               "episodes)" if same and run.summary else
               " (nearest the run's:\nits E, but one update per episode)" if same else ""))


def draw(run, settings, component, width=12.5, row_height=3.2, logged_window=10):
    """A ``Figure`` (off-screen, ``course.ch1._figure``): per setting in ``settings`` (one dict, or
    a list of them: ``LoggedRun.setting``) a row of three panels, recomputed by
    ``recompute_run``:

    1. ``component``'s return in each row (thin), DyLam's smoothed queue mean of it (Eq.
       4.5, thick), and its ``R_min`` and ``R_max`` (dashed);
    2. every component's ``zeta`` (Eq. 4.6), ``component`` thick;
    3. every component's ``lambda`` (Eq. 4.7), ``component`` thick, and the weight the run
       logged for ``component`` (dotted black: its running mean over ``logged_window``
       logged values, as the run's weights jump from update to update).

    ``ValueError`` for a setting ``recompute`` refuses or an unknown component."""
    settings = [settings] if isinstance(settings, dict) else list(settings)
    i = run.index(component)
    results = [recompute_run(run, s) for s in settings]
    fig, axes = new_figure((width, row_height * len(settings)), 3, len(settings))
    x = run.steps
    logged = running_mean(run.logged_lam[:, i], logged_window)
    for row, (s, res) in enumerate(zip(settings, results)):
        ax_r, ax_z, ax_l = axes[row]
        color = f"C{i % 10}"
        ax_r.plot(x, run.returns[:, i], color=color, lw=0.7, alpha=0.5, label="each row")
        ax_r.plot(x, res.r_bar[:, i], color=color, lw=2, label=r"$\overline{R}$, Eq. 4.5")
        ax_r.axhline(s["r_max"][i], color="k", ls="--", lw=1)
        ax_r.axhline(s["r_min"][i], color="grey", ls="--", lw=1)
        ax_r.set_title(describe(run, s, component), fontsize=9)
        for j, name in enumerate(run.names):
            thick = dict(lw=2.2, zorder=3) if j == i else dict(lw=0.9, alpha=0.8)
            ax_z.plot(x, res.zeta[:, j], color=f"C{j % 10}", label=name, **thick)
            ax_l.plot(x, res.lam[:, j], color=f"C{j % 10}", label=name, **thick)
        ax_l.plot(run.logged_steps, logged, color="k", ls=":", lw=1.4,
                  label=f"{component} as the run logged it")
        ax_z.set_title(r"Eq. 4.6: $\zeta$ of every component", fontsize=9)
        ax_l.set_title(r"Eq. 4.7: $\lambda$ recomputed" + (f" (floor {s['floor']:g})"
                                                           if s.get("floor") else ""), fontsize=9)
        for ax in (ax_z, ax_l):
            ax.set_ylim(-0.05, 1.05)
        for ax in (ax_r, ax_z, ax_l):
            ax.grid(alpha=0.3)
            if row == len(settings) - 1:
                ax.set_xlabel("environment steps")
        ax_r.legend(fontsize=7, loc="lower right")
    axes[0, 1].legend(fontsize=7, loc="upper right")
    axes[0, 2].legend(handles=axes[0, 2].get_lines()[-1:], fontsize=7, loc="upper right")
    return finish(fig, None)


def png_bytes(fig, dpi=80):
    """``fig`` as PNG bytes, in 256 colours (the same picture in about a third of the bytes,
    so a notebook that shows it stays small)."""
    from PIL import Image, PngImagePlugin
    raw = io.BytesIO()
    fig.savefig(raw, format="png", dpi=dpi)
    image = Image.open(raw)
    info = PngImagePlugin.PngInfo()  # keep matplotlib's "Software" (its version) in the file
    for key, value in image.info.items():
        if isinstance(value, str):
            info.add_text(key, value)
    out = io.BytesIO()
    image.convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE).save(
        out, "PNG", pnginfo=info)
    return out.getvalue()


def static_settings(run, contrast=CONTRAST):
    """The two settings of the static figure: the nearest to the run's own
    (``LoggedRun.defaults``), and ``contrast``'s one change."""
    contrast = dict(contrast)
    component = contrast.pop("component")
    return [run.defaults(), run.setting(component, **contrast)]


class Explorer:
    """Sliders for ``R_min`` and ``R_max`` of a chosen component, ``tau`` and ``E``, wired to
    ``redraw``: each change recomputes the weights (``recompute``) and redraws (``draw``)
    into an image widget; a setting DyLam cannot take shows its ``ValueError`` in place of
    the figure's update. ``widget`` is what a notebook displays (the object displays it);
    ``figure``, ``draws`` and ``message`` say what the last redraw did (for a test)."""

    def __init__(self, run, component=None, dpi=72):
        import ipywidgets as w
        self.run, self.dpi = run, dpi
        component = component or run.names[0]
        run.index(component)
        self.setting = run.defaults()
        self.figure, self.draws, self.message = None, 0, ""
        self._syncing = False
        style = {"description_width": "70px"}
        layout = w.Layout(width="360px")
        self.component = w.Dropdown(options=run.names, value=component,
                                    description="component", style=style)
        self.r_min = w.FloatSlider(description="R_min", continuous_update=False,
                                   readout_format=".3g", style=style, layout=layout)
        self.r_max = w.FloatSlider(description="R_max", continuous_update=False,
                                   readout_format=".3g", style=style, layout=layout)
        self.tau = w.FloatSlider(value=self.setting["tau"], min=0.0, max=0.99, step=0.01,
                                 description="tau / row", continuous_update=False,
                                 readout_format=".3g", style=style, layout=layout)
        self.queue_len = w.IntSlider(value=self.setting["queue_len"], min=1,
                                     max=min(50, len(run.steps)), description="E (rows)",
                                     continuous_update=False, style=style, layout=layout)
        self.sliders = {"component": self.component, "r_min": self.r_min, "r_max": self.r_max,
                        "tau": self.tau, "queue_len": self.queue_len}
        self.image = w.Image(format="png")
        self.status = w.HTML()
        self._range_sliders(component)
        self.component.observe(self._on_component, names="value")
        for key in ("r_min", "r_max", "tau", "queue_len"):
            self.sliders[key].observe(self._on_change, names="value")
        self.widget = w.VBox([w.HBox([self.component, self.r_min, self.r_max]),
                              w.HBox([self.tau, self.queue_len]), self.status, self.image])
        self.redraw()

    def _range_sliders(self, component):
        """Put ``R_min``/``R_max`` on ``component``: bounds that hold its returns and its
        range with room to spare, values from the current setting, without redrawing."""
        i = self.run.index(component)
        lo = min(self.setting["r_min"][i], self.run.returns[:, i].min())
        hi = max(self.setting["r_max"][i], self.run.returns[:, i].max())
        pad = max(0.5 * (hi - lo), 1e-3)
        self._syncing = True
        try:
            for slider, value in ((self.r_min, self.setting["r_min"][i]),
                                  (self.r_max, self.setting["r_max"][i])):
                slider.min, slider.max = -1e12, 1e12  # so neither bound clips the other
                slider.min, slider.max = lo - pad, hi + pad
                slider.step = (hi - lo + 2 * pad) / 400
                slider.value = float(value)
        finally:
            self._syncing = False

    def _on_component(self, change):
        self._range_sliders(change["new"])
        self.redraw()

    def _on_change(self, change):
        if self._syncing:
            return
        i = self.run.index(self.component.value)
        self.setting["r_min"][i] = self.r_min.value
        self.setting["r_max"][i] = self.r_max.value
        self.setting["tau"] = float(self.tau.value)
        self.setting["queue_len"] = int(self.queue_len.value)
        self.redraw()

    def redraw(self):
        """Recompute and redraw with the current setting; a ``ValueError`` is shown (and
        kept in ``message``) instead, and the last figure stays."""
        try:
            fig = draw(self.run, self.setting, self.component.value)
        except ValueError as e:
            self.message = str(e)
            self.status.value = f"<span style='color:#b00'>{_escape(self.message)}</span>"
            return
        self.figure, self.message = fig, ""
        self.status.value = ""
        self.image.value = png_bytes(fig, self.dpi)
        self.draws += 1

    def _repr_mimebundle_(self, **kwargs):
        bundle = self.widget._repr_mimebundle_(**kwargs)
        bundle["text/plain"] = (f"DyLam explorer on {self.run.name}: sliders for R_min, R_max, "
                                "tau and E (run the notebook to move them)")
        return bundle


def _escape(text):
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _default_run(path):
    """``path``; the shipped default run from anywhere (it lives in the repository)."""
    if path == DEFAULT_RUN and not os.path.isdir(path):
        return os.path.join(_ROOT, DEFAULT_RUN)
    return path


def explore(run=DEFAULT_RUN, component=None, dpi=72):
    """The interactive explorer (``Explorer``) of a ``LoggedRun`` or a run directory."""
    run = load_run(_default_run(run)) if isinstance(run, (str, os.PathLike)) else run
    return Explorer(run, component or (DEFAULT_COMPONENT if DEFAULT_COMPONENT in run.names
                                       else None), dpi)


def main(argv=None):
    from ..runs.errors import UsageError
    from ..runs.options import ArgumentParser, nonblank, report
    p = ArgumentParser(prog="python -m dylam_np.explorer", description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, type=nonblank,
                   help=f"the image to write, e.g. {FIGURE} (the docs' copy)")
    p.add_argument("--run", default=DEFAULT_RUN, type=nonblank,
                   help=f"the run or summary to explore (default {DEFAULT_RUN})")
    try:
        args = p.parse_args(argv)
        check_backend()
        if not args.out.lower().endswith(".png"):
            raise UsageError(f"--out must end in .png, got {args.out!r}")
        try:
            run = load_run(_default_run(args.run))
            fig = draw(run, static_settings(run), CONTRAST["component"])
        except ValueError as e:
            raise UsageError(str(e))
        with open(args.out, "wb") as f:
            f.write(png_bytes(fig, dpi=80))
    except UsageError as e:
        return report(p.prog, e)
    except OSError as e:
        return report(p.prog, UsageError(f"cannot write {args.out!r}: {e.strerror or e}"))
    print(f"{args.out} ({os.path.getsize(args.out) / 1024:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())


def components_table(run):
    """A ``figures.tables.Table`` of what moved the weights of a logged run, per component: its
    range; its return in the last row; the share of rows at or above its
    ``R_max`` (where Eq. 4.6 gives ``zeta = 0``); the share of the run's logged weights that
    are exactly 0 (DyLam annulled it) and their mean over the second half of the run."""
    from .tables import Table
    late = run.logged_steps >= (run.logged_steps[0] + run.logged_steps[-1]) / 2
    rows = []
    for i, name in enumerate(run.names):
        ret, lam = run.returns[:, i], run.logged_lam[:, i]
        rows.append([name, f"[{run.r_min[i]:g}, {run.r_max[i]:g}]", f"{ret[-1]:.2f}",
                     f"{np.mean(ret >= run.r_max[i]):.0%}",
                     f"{np.mean(lam == 0):.0%}", f"{lam[late].mean():.2f}"])
    return Table(["component", "[R_min, R_max]", "return, last row",
                  "rows at or above R_max", "logged lambda = 0", "mean lambda, second half"],
                 rows)
