"""Figures and the statistics drawn in them: each statistic and each drawn line against a
plain-Python computation on the same numbers, with NaN where a value is missing (before a
run's first loss, after its last, and in gaps), as the run summaries of docs/data have it."""
import math
import os

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from dylam_np.figures.curves import full_window_step, plot_improvement, mean_and_stderr, plot_components, plot_groups, plot_weights_mean
from dylam_np.runs.smoothing import curve_on_grid, rolling_std_on_grid
from dylam_np.figures.dylam_run import plot_dylam_run
from dylam_np.runs.run_plots import EmptyFigure, check_drawn, run_figures
from dylam_np.runs.smoothing import rolling_std, running_mean
from dylam_np.runs.run_dir import load_csv
from dylam_np.runs.run_writer import RunWriter

NAN = float("nan")


# ---------------------------------------------- plain-Python statistics, the references

def finite(values):
    return [v for v in values if not math.isnan(v)]


def py_running_mean(x, window):
    out = []
    for i in range(len(x)):
        vals = finite(x[max(0, i - window + 1): i + 1])
        out.append(sum(vals) / len(vals) if vals else NAN)
    return out


def py_std(vals):
    m = sum(vals) / len(vals)
    return math.sqrt(sum((v - m) ** 2 for v in vals) / (len(vals) - 1))


def py_interp(steps, ys, t):
    """Linear between the finite points, NaN outside them."""
    pts = [(s, y) for s, y in zip(steps, ys) if not math.isnan(y)]
    if not pts or t < pts[0][0] or t > pts[-1][0]:
        return NAN
    for (s0, y0), (s1, y1) in zip(pts, pts[1:]):
        if s0 <= t <= s1:
            return y0 if s1 == s0 else y0 + (y1 - y0) * (t - s0) / (s1 - s0)
    return pts[-1][1]


def py_mean_over_runs(curves):
    out = []
    for column in zip(*curves):
        vals = finite(column)
        out.append(sum(vals) / len(vals) if vals else NAN)
    return out


def assert_same(got, expected):
    """Equal where finite, NaN at the same places."""
    got, expected = np.asarray(got, float), np.asarray(expected, float)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
    np.testing.assert_allclose(got[~np.isnan(got)], expected[~np.isnan(expected)], rtol=1e-9,
                               atol=1e-12)


# With NaN where a summary has no value: leading (no loss yet), a gap, trailing.
HOLEY = [NAN, NAN, NAN, 1.0, 4.0, NAN, 2.0, 8.0, 3.0, NAN, NAN, 5.0, 7.0, 6.0, NAN]


# -------------------------------------------------------------------- the statistics

def test_running_mean_matches_a_direct_window_average():
    x = np.random.default_rng(0).normal(size=37)
    expected = [x[max(0, i - 9): i + 1].mean() for i in range(len(x))]
    np.testing.assert_allclose(running_mean(x, 10), expected, rtol=1e-12)


@pytest.mark.parametrize("window", [1, 2, 3, 100])
def test_running_mean_leaves_missing_values_out(window):
    assert_same(running_mean(HOLEY, window), py_running_mean(HOLEY, window))
    assert np.isfinite(running_mean(HOLEY, 1)[3])  # not poisoned by the leading NaN


def test_rolling_std_is_the_std_of_each_window():
    x = np.random.default_rng(1).normal(size=40) * 3 + 1e4  # a large offset: no cancellation
    expected = [np.std(x[k:k + 7], ddof=1) for k in range(40 - 7 + 1)]
    np.testing.assert_allclose(rolling_std(x, 7), expected, rtol=1e-9)
    assert rolling_std(x[:5], 7).size == 0


@pytest.mark.parametrize("window", [2, 3, 4])
def test_rolling_std_leaves_missing_values_out(window):
    expected = []
    for k in range(len(HOLEY) - window + 1):
        vals = finite(HOLEY[k:k + window])
        expected.append(py_std(vals) if len(vals) >= 2 else NAN)
    assert_same(rolling_std(HOLEY, window), expected)


def test_rolling_std_on_grid_counts_only_the_logged_values():
    steps = [100.0 * (k + 1) for k in range(len(HOLEY))]
    grid = np.arange(0.0, 1700.0, 50.0)
    logged = [(s, v) for s, v in zip(steps, HOLEY) if not math.isnan(v)]
    window = 3
    # each window of 3 logged values, placed at the step of its last one
    at = [logged[k + window - 1][0] for k in range(len(logged) - window + 1)]
    stds = [py_std([v for _, v in logged[k:k + window]]) for k in range(len(at))]
    assert_same(rolling_std_on_grid(steps, HOLEY, grid, window),
                [py_interp(at, stds, t) for t in grid])
    assert np.all(np.isnan(rolling_std_on_grid(steps, HOLEY, grid, 9)))  # 8 values: no window


def test_curve_on_grid_is_nan_outside_the_run_and_bridges_gaps():
    y = curve_on_grid(np.array([10.0, 20.0]), np.array([1.0, 3.0]), np.array([0.0, 15.0, 30.0]), 1)
    assert np.isnan(y[0]) and y[1] == 2.0 and np.isnan(y[2])
    steps = [100.0 * (k + 1) for k in range(len(HOLEY))]
    grid = np.linspace(0, 1600, 33)
    for window in (1, 2):
        smooth = py_running_mean(HOLEY, window)
        assert_same(curve_on_grid(steps, HOLEY, grid, window),
                    [py_interp(steps, smooth, t) for t in grid])


def test_mean_and_stderr_by_hand():
    curves = np.array([[1.0, 2.0], [3.0, 2.0], [5.0, np.nan]])
    mean, se = mean_and_stderr(curves)
    np.testing.assert_allclose(mean, [3.0, 2.0])
    np.testing.assert_allclose(se, [2.0 / np.sqrt(3), 0.0])  # std([1,3,5], ddof=1) = 2


# ------------------------------------------------------------------------ check_drawn

def _figure(figsize, ncols):
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(1, ncols, squeeze=False)


def test_check_drawn_refuses_an_axes_without_data_and_a_curve_of_one_point():
    fig, axes = _figure((6, 3), 2)
    axes[0, 0].plot([0, 1, 2], [1.0, 2.0, 0.5], label="fine")
    axes[0, 0].plot([1], [1.0], ".", label="a marker is not a curve")
    axes[0, 1].plot([0, 1, 2], [NAN, NAN, NAN], label="all NaN")
    axes[0, 1].fill_between([0, 1, 2], [NAN] * 3, [NAN] * 3)
    axes[0, 1].axhline(200)  # a reference line is not data
    axes[0, 1].set_title("right")
    with pytest.raises(EmptyFigure) as e:
        check_drawn(fig)
    assert "'right': curve 'all NaN' has 0 finite point(s)" in str(e.value)
    assert "'right': no finite data point" in str(e.value)
    assert "fine" not in str(e.value) and "marker" not in str(e.value)

    fig, axes = _figure((6, 3), 2)
    axes[0, 0].plot([0, 1, 2], [1.0, NAN, NAN], label="one point")
    axes[0, 1].plot([0, 1], [0, 1])
    with pytest.raises(EmptyFigure, match="curve 'one point' has 1 finite point"):
        check_drawn(fig)
    fig, axes = _figure((6, 3), 2)
    axes[0, 0].plot([0, 1], [0, 1])  # the right-hand axes holds nothing at all
    with pytest.raises(EmptyFigure, match="'axes 1': no finite data point"):
        check_drawn(fig)
    axes[0, 1].scatter([1.0], [2.0])
    assert check_drawn(fig) is fig
    # bars are data; a band across the axes (axvspan) is not, nor a bar of NaN height
    fig, axes = _figure((6, 3), 2)
    axes[0, 0].bar([0, 1], [0.5, 0.0])
    axes[0, 1].axvspan(0, 1)
    axes[0, 1].bar([0], [NAN])
    with pytest.raises(EmptyFigure, match="'axes 1': no finite data point"):
        check_drawn(fig)
    axes[0, 1].bar([1], [2.0])
    assert check_drawn(fig) is fig


# ------------------------------------------------- the figures: what each line holds

def _fake_run(path, seed, n=39):
    rng = np.random.default_rng(seed)
    run = RunWriter(str(path), {"seed": seed}, ["a", "b"], ["loss"], success_key="landed")
    for k in range(1, n + 1):
        run.log_episode({"step": 100 * k + seed, "original_return": float(k + rng.normal()),
                         "returns": rng.normal(size=2), "length": 10, "success": float(k > 20)})
        run.log_weights(100 * k + seed, rng.dirichlet([1.0, 1.0]))
        # no loss before the first gradient step, and one iteration without one later
        run.log_losses(100 * k, {"loss": NAN if k < 4 or k == 20 else 1.0 / k + rng.normal()})
    run.close()
    return str(path)


def _lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def test_run_figures_draw_the_running_means_and_the_weights(tmp_path):
    d = _fake_run(tmp_path / "r1", 1)
    figures = run_figures(d, window=10)
    assert sorted(figures) == ["return.png", "weights.png"]
    m, w = (load_csv(os.path.join(d, f)) for f in ("metrics.csv", "weights.csv"))
    ret, landed = (check_drawn(figures["return.png"]).axes[k].get_lines()[0] for k in (0, 1))
    assert_same(ret.get_ydata(), py_running_mean(list(m["original_return"]), 10))
    assert_same(landed.get_ydata(), py_running_mean(list(m["landed"]), 10))
    lines = _lines(check_drawn(figures["weights.png"]).axes[0])
    for name in ("a", "b"):
        assert_same(lines[name].get_ydata(), w[f"lambda_{name}"])
        assert_same(lines[name].get_xdata(), w["step"])


def test_plot_groups_draws_the_mean_over_runs_of_each_curve(tmp_path):
    dirs = [_fake_run(tmp_path / f"r{s}", s) for s in range(1, 4)]
    tables = [load_csv(os.path.join(d, "losses.csv")) for d in dirs]
    # a summary's losses.csv: leading NaN and a gap, drawn with window 1
    fig = plot_groups({"x": dirs}, "loss", None, "loss", source="losses.csv", grid_points=50)
    line = _lines(check_drawn(fig).axes[0])["x (n=3)"]
    grid = line.get_xdata()
    assert grid[0] == 0 and grid[-1] == min(t["step"][-1] for t in tables) and len(grid) == 50
    expected = py_mean_over_runs([[py_interp(list(t["step"]), list(t["loss"]), g) for g in grid]
                                  for t in tables])
    assert_same(line.get_ydata(), expected)
    assert np.isfinite(line.get_ydata()).sum() > 40  # drawn from the first loss on
    # metrics.csv, with the running mean of 10 episodes
    ms = [load_csv(os.path.join(d, "metrics.csv")) for d in dirs]
    fig = plot_groups({"x": dirs}, "original_return", None, "return", window=10, hline=0)
    line = _lines(check_drawn(fig).axes[0])["x (n=3)"]
    expected = py_mean_over_runs([
        [py_interp(list(m["step"]), py_running_mean(list(m["original_return"]), 10), g)
         for g in line.get_xdata()] for m in ms])
    assert_same(line.get_ydata(), expected)


def _episodes_at_each_step(lengths, num_envs):
    """(counted steps, finished episodes) after each vector step of ``num_envs`` lockstep
    sub-environments whose episodes last ``lengths[k]`` transitions in turn, with
    Gymnasium's next-step autoreset: the step after an episode's last transition resets
    that sub-environment and counts no transition (as ``core.agent.Agent.global_step``)."""
    queue = [list(lengths[k]) for k in range(num_envs)]
    left = [q.pop(0) for q in queue]
    resetting = [False] * num_envs
    counted = finished = 0
    out = []
    while all(queue):
        for k in range(num_envs):
            if resetting[k]:
                resetting[k], left[k] = False, queue[k].pop(0)
                continue
            counted += 1
            left[k] -= 1
            if left[k] == 0:
                finished += 1
                resetting[k] = True
        out.append((counted, finished))
    return out


@pytest.mark.parametrize("num_envs, max_len, window", [(4, 400, 100), (3, 7, 10), (1, 5, 4)])
def test_full_window_step_holds_a_full_window_whatever_the_episode_lengths(num_envs, max_len,
                                                                          window):
    bound = full_window_step(max_len, num_envs, window)
    assert bound == num_envs * math.ceil(window / num_envs) * (max_len + 1)
    rng = np.random.default_rng(0)
    worst = [[max_len] * (window + 2)] * num_envs            # every episode as long as allowed
    for lengths in [worst] + [rng.integers(1, max_len + 1, size=(num_envs, window + 2))
                              for _ in range(5)]:
        steps = _episodes_at_each_step(lengths, num_envs)
        assert all(done >= window for counted, done in steps if counted >= bound)
    # and not much later than needed: with the longest episodes the window fills within one
    # episode per sub-environment of the bound
    first_full = next(counted for counted, done in _episodes_at_each_step(worst, num_envs)
                      if done >= window)
    assert bound - num_envs * (max_len + 1) < first_full <= bound
    assert full_window_step(400, 4) == 40_100                # the soccer task's 400-step episodes
    for bad in [(0, 4), (400, 0), (400, 4, 0), (400.5, 4)]:
        with pytest.raises(ValueError, match="positive integer"):
            full_window_step(*bad)


def test_plot_groups_and_plot_components_from_a_start_step(tmp_path):
    """``start``: each run's rows before it are left out and the curve begins at the latest
    first row of the runs, so that no drawn point averages fewer runs than the others."""
    dirs = [_fake_run(tmp_path / f"r{s}", s) for s in range(1, 4)]
    ms = [load_csv(os.path.join(d, "metrics.csv")) for d in dirs]
    start = 1000
    kept = [{k: v[m["step"] >= start] for k, v in m.items()} for m in ms]
    fig = check_drawn(plot_groups({"x": dirs}, "original_return", None, "return", window=10,
                                  start=start))
    line = _lines(fig.axes[0])["x (n=3)"]
    grid = line.get_xdata()
    assert grid[0] == max(k["step"][0] for k in kept) == 1003 and grid[-1] == 3901
    expected = py_mean_over_runs([
        [py_interp(list(k["step"]), py_running_mean(list(k["original_return"]), 10), g)
         for g in grid] for k in kept])
    assert_same(line.get_ydata(), expected)
    assert np.all(np.isfinite(line.get_ydata()))             # every run at every point
    fig = check_drawn(plot_components(dirs, None, window=1, start=start))
    for ax in fig.axes:
        line = ax.get_lines()[0]
        assert line.get_xdata()[0] == 1003
        column = f"return_{ax.get_title()}"
        expected = py_mean_over_runs([[py_interp(list(k["step"]), list(k[column]), g)
                                       for g in line.get_xdata()] for k in kept])
        assert_same(line.get_ydata(), expected)
    # without start, as before: the grid from step 0, and where only seed 1 has begun (steps
    # 101 to 102) the curve is seed 1's alone
    fig = plot_groups({"x": dirs}, "original_return", None, "return", window=1, grid_points=7803)
    line = _lines(fig.axes[0])["x (n=3)"]
    x, y = line.get_xdata(), line.get_ydata()
    first = int(np.flatnonzero(np.isfinite(y))[0])
    assert x[0] == 0 and ms[0]["step"][0] <= x[first] < ms[1]["step"][0]
    assert y[first] == py_interp(list(ms[0]["step"]), list(ms[0]["original_return"]), x[first])


def test_plot_weights_mean_and_plot_components_draw_the_mean_over_runs(tmp_path):
    dirs = [_fake_run(tmp_path / f"r{s}", s) for s in range(1, 4)]
    ws = [load_csv(os.path.join(d, "weights.csv")) for d in dirs]
    lines = _lines(check_drawn(plot_weights_mean(dirs, None)).axes[0])
    for name in ("a", "b"):
        grid = lines[name].get_xdata()
        expected = py_mean_over_runs([[py_interp(list(w["step"]), list(w[f"lambda_{name}"]), g)
                                       for g in grid] for w in ws])
        assert_same(lines[name].get_ydata(), expected)
    ms = [load_csv(os.path.join(d, "metrics.csv")) for d in dirs]
    fig = check_drawn(plot_components(dirs, None, window=10, title="Fig. 7"))
    assert [ax.get_title() for ax in fig.axes] == ["a", "b"]
    for ax in fig.axes:
        line = ax.get_lines()[0]
        column = f"return_{ax.get_title()}"
        expected = py_mean_over_runs([
            [py_interp(list(m["step"]), py_running_mean(list(m[column]), 10), g)
             for g in line.get_xdata()] for m in ms])
        assert_same(line.get_ydata(), expected)
    assert plot_components([], str(tmp_path / "none.png")) is None


def test_plot_weights_mean_draws_small_multiples_for_many_weights(tmp_path):
    """``legend="panels"``: one panel per weight, titled with its component, on shared axes,
    the same mean curve as the single axes draws (Fig. 16's ten curves on one axes cannot be
    told apart)."""
    dirs = [_fake_run(tmp_path / f"r{s}", s) for s in range(1, 4)]
    one = check_drawn(plot_weights_mean(dirs, None))
    panels = check_drawn(plot_weights_mean(dirs, None, legend="panels"))
    shown = [ax for ax in panels.axes if ax.get_visible()]
    assert [ax.get_title() for ax in shown] == ["a", "b"]
    for k, ax in enumerate(shown):
        (line,) = ax.get_lines()
        x, y = one.axes[0].get_lines()[k].get_data()
        np.testing.assert_allclose(line.get_xdata() * 1e6, x)
        np.testing.assert_array_equal(line.get_ydata(), y)
    assert shown[0].get_ylim() == shown[1].get_ylim()


def test_plot_weights_mean_puts_its_legend_where_it_hides_no_curve(tmp_path):
    """By default the legend stands to the right of the axes (Fig. 16's ten names once sat on
    the curves' start); "inside" keeps it within the axes; anything else is refused."""
    dirs = [_fake_run(tmp_path / f"r{s}", s) for s in range(1, 4)]
    for where in ("outside", "inside"):
        fig = check_drawn(plot_weights_mean(dirs, None, legend=where))
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        ax = fig.axes[0]
        box, frame = ax.get_legend().get_window_extent(renderer), ax.get_window_extent(renderer)
        assert [t.get_text() for t in ax.get_legend().get_texts()] == ["a", "b"]
        if where == "outside":
            assert box.x0 >= frame.x1 and box.x1 <= fig.bbox.x1   # beside the axes, on the figure
        else:
            assert frame.contains(box.x0, box.y0) and frame.contains(box.x1, box.y1)
    with pytest.raises(ValueError, match="legend must be 'outside', 'inside' or 'panels'"):
        plot_weights_mean(dirs, None, legend="top")
    path = plot_components(dirs, str(tmp_path / "c.png"), window=10)  # saving still works
    assert path == str(tmp_path / "c.png") and os.path.isfile(path)


def test_plot_groups_with_iqm_bands_draws_the_iqm_over_runs(tmp_path):
    """band="iqm": the interquartile mean of the runs at each drawn point (five runs: one cut
    at each end), by hand, and a shaded interval that holds it."""
    dirs = [_fake_run(tmp_path / f"r{s}", s) for s in range(1, 6)]
    ms = [load_csv(os.path.join(d, "metrics.csv")) for d in dirs]
    fig = check_drawn(plot_groups({"x": dirs}, "original_return", None, "return", window=10,
                                  band="iqm"))
    line = _lines(fig.axes[0])["x (n=5)"]
    per_run = [[py_interp(list(m["step"]), py_running_mean(list(m["original_return"]), 10), g)
                for g in line.get_xdata()] for m in ms]
    drawn = line.get_ydata()
    for j, y in enumerate(drawn):
        column = [run[j] for run in per_run]
        if all(np.isfinite(column)):
            assert y == pytest.approx(sum(sorted(column)[1:4]) / 3, abs=1e-9)
        else:
            assert np.isnan(y)
    assert np.isfinite(drawn).sum() > 100
    with pytest.raises(ValueError, match="band must be 'se' or 'iqm', got 'ci'"):
        plot_groups({"x": dirs}, "original_return", None, "return", band="ci")


def test_plot_improvement_draws_each_probability_and_its_interval():
    fig = check_drawn(plot_improvement({"a": (0.7, 0.5, 0.9), "b": (0.4, 0.1, 0.6)}, "dylam",
                                       None))
    ax = fig.axes[0]
    xs = ax.get_lines()[0].get_xdata()
    assert list(xs) == [0.7, 0.4] and [t.get_text() for t in ax.get_yticklabels()] == ["a", "b"]


def _fake_dylam_run(path, summary, n=30):
    """A tiny DyLam run of three components with ranges [0, 1], [-1, 0], [0, 2]; with
    ``summary`` its config.json has no ``out`` (a summary's rows are drawn as they are)."""
    rng = np.random.default_rng(5)
    config = {"seed": 1, "weighting": "dylam", "reward_names": ["a", "b", "c"],
              "ranges": [[0.0, -1.0, 0.0], [1.0, 0.0, 2.0]], "tau": 0.0, "queue_len": 2}
    if not summary:
        config["out"] = str(path)
    run = RunWriter(str(path), config, ["a", "b", "c"], ["loss"])
    for k in range(1, n + 1):
        run.log_episode({"step": 10 * k, "original_return": NAN, "length": 10,
                         "returns": [k / n * 1.2, -1.2 + k / n, rng.uniform(0, 2)]})
        run.log_weights(10 * k + 5, rng.dirichlet([1.0, 1.0, 1.0]))
    run.close()
    return str(path)


@pytest.mark.parametrize("summary", [True, False])
def test_plot_dylam_run_draws_return_zeta_and_lambda_of_each_component(tmp_path, summary):
    """Figs. 14 and 16 in ch4's layout: per component, its return and a dotted R_max, its
    zeta (Eq. 4.6 by hand on that return), and the logged lambda with its running mean."""
    d = _fake_dylam_run(tmp_path / "r", summary)
    m, w = (load_csv(os.path.join(d, f)) for f in ("metrics.csv", "weights.csv"))
    r_min, r_max = [0.0, -1.0, 0.0], [1.0, 0.0, 2.0]
    window = 1 if summary else 4
    fig = check_drawn(plot_dylam_run(d, window=window, lambda_window=3))
    returns_ax, zeta_ax, lam_ax = fig.axes[:3]
    assert [len(ax.get_lines()) for ax in (returns_ax, zeta_ax, lam_ax)] == [6, 3, 6]
    curves = _lines(returns_ax)
    dotted = [line for line in returns_ax.get_lines() if line.get_linestyle() == ":"]
    assert sorted(line.get_ydata()[0] for line in dotted) == sorted(r_max)
    for i, name in enumerate("abc"):
        ret = py_running_mean(list(m[f"return_{name}"]), window)
        assert_same(curves[name].get_ydata(), ret)
        zeta = [min(max((r_max[i] - x) / (r_max[i] - r_min[i]), 0.0), 1.0) for x in ret]
        assert_same(_lines(zeta_ax)[name].get_ydata(), zeta)
        assert_same(_lines(lam_ax)[name].get_ydata(),
                    py_running_mean(list(w[f"lambda_{name}"]), 3))
        assert_same(_lines(lam_ax)[name].get_xdata(), w["step"])
    # the raw weights are drawn too, thin, one per component
    raw = [line for line in lam_ax.get_lines() if line.get_label().startswith("_")]
    assert sorted(tuple(line.get_ydata()) for line in raw) == sorted(
        tuple(w[f"lambda_{name}"]) for name in "abc")


@pytest.mark.parametrize("summary", [True, False])
def test_plot_dylam_run_from_a_start_step_leaves_out_the_same_steps_in_every_panel(tmp_path,
                                                                                  summary):
    """``start``: the return, zeta and weights panels all begin at the first row at or after
    it (each running mean is still taken over every row before), and the three panels share
    one x range, so Fig. 14's lambda does not begin at another step than its returns."""
    d = _fake_dylam_run(tmp_path / "r", summary)
    m, w = (load_csv(os.path.join(d, f)) for f in ("metrics.csv", "weights.csv"))
    window = 1 if summary else 4
    fig = check_drawn(plot_dylam_run(d, window=window, lambda_window=3, start=95))
    returns_ax, zeta_ax, lam_ax = fig.axes[:3]
    kept, kept_w = m["step"] >= 95, w["step"] >= 95
    for name in "abc":
        ret = np.asarray(py_running_mean(list(m[f"return_{name}"]), window))[kept]
        assert_same(_lines(returns_ax)[name].get_xdata(), m["step"][kept])
        assert_same(_lines(returns_ax)[name].get_ydata(), ret)
        assert _lines(zeta_ax)[name].get_xdata()[0] == 100
        lam = np.asarray(py_running_mean(list(w[f"lambda_{name}"]), 3))[kept_w]
        assert_same(_lines(lam_ax)[name].get_xdata(), w["step"][kept_w])
        assert_same(_lines(lam_ax)[name].get_ydata(), lam)
    raw = [line for line in lam_ax.get_lines() if line.get_label().startswith("_")]
    assert all(line.get_xdata()[0] == 95 for line in raw)      # the first weight at or after 95
    # one x range: from the first step drawn (the weight at 95) to the last (the weight at 305)
    assert [ax.get_xlim() for ax in (returns_ax, zeta_ax, lam_ax)] == [(95.0, 305.0)] * 3


@pytest.mark.parametrize("summary", [True, False])
def test_plot_dylam_run_panels_share_one_x_range(tmp_path, summary):
    """Without ``start`` too: the weights are logged at other steps than the returns (here 5
    steps later), and all three panels span the first to the last step of either."""
    d = _fake_dylam_run(tmp_path / "r", summary)
    fig = check_drawn(plot_dylam_run(d, window=1 if summary else 4, lambda_window=3))
    assert [ax.get_xlim() for ax in fig.axes[:3]] == [(10.0, 305.0)] * 3


def test_plot_dylam_run_refuses_a_run_that_is_not_dylam(tmp_path):
    d = _fake_run(tmp_path / "static", 1)
    with pytest.raises(ValueError, match="is not a run of a method with ranges"):
        plot_dylam_run(d)


def test_advantage_shares_are_lambda_times_spread_or_lambda_by_the_normalisation():
    """Eq. 4.12's Rhat standardised as a whole (or the array jointly): a component's share
    is lambda_i std(A_i) / sum_j lambda_j std(A_j); each A_i standardised first: lambda_i /
    sum_j lambda_j. Advantages of very different spreads, one component constant."""
    from dylam_np.figures.dylam_run import advantage_shares
    rng = np.random.default_rng(3)
    spread = np.array([0.01, 0.5, 0.1, 0.0])
    a = rng.normal(size=(400, 4)) * spread + rng.normal(size=4)
    a[:, 3] = 0.7                                       # no spread: no pull, whatever lambda
    lam = np.array([0.4, 0.05, 0.25, 0.3])
    std = a.std(axis=0)
    for norm in ("weighted", "joint", "none"):
        expected = lam * std / np.sum(lam * std)
        np.testing.assert_allclose(advantage_shares(a, lam, norm), expected, atol=1e-9)
    expected = np.array([0.4, 0.05, 0.25, 0.0]) / 0.7
    np.testing.assert_allclose(advantage_shares(a, lam, "component"), expected, atol=1e-6)
    # the small-spread component with the largest weight pulls less than one of an eighth of it
    weighted = advantage_shares(a, lam, "weighted")
    assert weighted[0] < 0.1 and weighted[1] > 0.4   # weights 0.4 and 0.05
    assert np.all(advantage_shares(a, np.zeros(4)) == 0)


def test_plot_bars_draws_one_bar_per_name_and_series():
    from dylam_np.figures.curves import plot_bars
    fig = plot_bars(["a", "b", "c"], {"x": [1, 2, 3], "y": [0.5, 0.0, 2.0]}, ylabel="share")
    ax = fig.axes[0]
    heights = [[p.get_height() for p in c.patches] for c in ax.containers]
    assert heights == [[1, 2, 3], [0.5, 0.0, 2.0]]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["a", "b", "c"]
    with pytest.raises(ValueError, match="series 'y' has 2 values for 3 names"):
        plot_bars(["a", "b", "c"], {"y": [1, 2]})
