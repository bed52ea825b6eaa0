"""Figures and the statistics drawn in them."""
import os

import numpy as np

from dylam_np.plots import (curve_on_grid, mean_and_stderr, plot_groups, plot_run, rolling_std,
                             running_mean)
from dylam_np.run_dir import RunWriter, load_csv


def test_running_mean_matches_a_direct_window_average():
    x = np.random.default_rng(0).normal(size=37)
    expected = [x[max(0, i - 9): i + 1].mean() for i in range(len(x))]
    np.testing.assert_allclose(running_mean(x, 10), expected, rtol=1e-12)


def test_mean_and_stderr_by_hand():
    curves = np.array([[1.0, 2.0], [3.0, 2.0], [5.0, np.nan]])
    mean, se = mean_and_stderr(curves)
    np.testing.assert_allclose(mean, [3.0, 2.0])
    np.testing.assert_allclose(se, [2.0 / np.sqrt(3), 0.0])  # std([1,3,5], ddof=1) = 2


def test_curve_on_grid_is_nan_outside_the_run():
    y = curve_on_grid(np.array([10.0, 20.0]), np.array([1.0, 3.0]), np.array([0.0, 15.0, 30.0]), 1)
    assert np.isnan(y[0]) and y[1] == 2.0 and np.isnan(y[2])


def _fake_run(path, seed):
    rng = np.random.default_rng(seed)
    run = RunWriter(str(path), {"seed": seed}, ["a", "b"], ["loss"], success_key="landed")
    for k in range(1, 40):
        run.log_episode({"step": 100 * k, "original_return": float(k + rng.normal()),
                         "returns": rng.normal(size=2), "length": 10, "success": float(k > 20)})
        run.log_weights(100 * k, [0.5, 0.4])
        run.log_losses(100 * k, {"loss": 1.0 / k})
    run.close()
    return str(path)


def test_plot_run_and_groups_write_figures(tmp_path):
    dirs = [_fake_run(tmp_path / f"r{s}", s) for s in range(3)]
    assert sorted(os.path.basename(p) for p in plot_run(dirs[0])) == ["return.png", "weights.png"]
    out = plot_groups({"x": dirs}, "original_return", str(tmp_path / "g.png"), "return")
    assert os.path.getsize(out) > 1000
    m = load_csv(os.path.join(dirs[0], "metrics.csv"))
    assert m["landed"][-1] == 1.0 and len(m["step"]) == 39




def test_rolling_std_is_the_std_of_each_window():
    x = np.random.default_rng(1).normal(size=40) * 3 + 1e4  # a large offset: no cancellation
    expected = [np.std(x[k:k + 7], ddof=1) for k in range(40 - 7 + 1)]
    np.testing.assert_allclose(rolling_std(x, 7), expected, rtol=1e-9)
    assert rolling_std(x[:5], 7).size == 0


def test_plot_components_draws_one_panel_per_component(tmp_path):
    from dylam_np.plots import plot_components
    dirs = [_fake_run(tmp_path / f"r{s}", s) for s in range(3)]
    path = plot_components(dirs, str(tmp_path / "c.png"), window=10, title="Fig. 7")
    assert os.path.getsize(path) > 1000
    assert plot_components([], str(tmp_path / "none.png")) is None
