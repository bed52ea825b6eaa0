"""The DyLam explorer (dylam_np/figures/explorer.py, issue 20 item 5): the weights it recomputes
against a hand loop of Eqs. 4.5-4.7 written here, and against the weights a shipped run
logged; its settings per row; its sliders, each one redrawing; bad values as one clear
``ValueError``; and the committed static figure what the code draws now."""
import math
import os

import matplotlib
import numpy as np
import pytest
from matplotlib.image import imread
from PIL import Image

from dylam_np.figures import explorer
from dylam_np.experiments import replay
from dylam_np.experiments.replay import load_run, recompute, recompute_run

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOCCER = os.path.join(ROOT, "docs", "data", "soccer", "DyLam__1")
LUNAR = os.path.join(ROOT, "docs", "data", "ppo_lunar", "dylam__2")  # tau 0.995 per rollout
PNG = os.path.join(ROOT, "docs", "figures", "dylam_explorer.png")


def hand_loop(returns, r_min, r_max, tau, queue_len, floor=0.0, eps=1e-4):
    """Eqs. 4.5-4.7 over the rows, one row into the queue and one update per row, in plain
    Python: uniform weights until the queue holds E rows; then the queue mean R_t, the
    smoothed Rbar_t = R_t + tau (Rbar_{t-1} - R_t) (the first Rbar is R_t), zeta clipped to
    [0, 1], lambda_i = (e^zeta_i - 1) / (sum_j (e^zeta_j - 1) + eps), and a floor
    (1 - N floor) lambda + floor."""
    n = len(r_min)
    queue, r_bar, out = [], None, {"r_bar": [], "zeta": [], "lam": []}
    for row in returns:
        queue = (queue + [list(row)])[-queue_len:]
        if len(queue) < queue_len:
            for key in ("r_bar", "zeta"):
                out[key].append([math.nan] * n)
            out["lam"].append([1.0 / n] * n)
            continue
        mean = [sum(q[i] for q in queue) / queue_len for i in range(n)]
        r_bar = mean if r_bar is None else [m + tau * (b - m) for m, b in zip(mean, r_bar)]
        zeta = [min(max((r_max[i] - r_bar[i]) / (r_max[i] - r_min[i]), 0.0), 1.0)
                for i in range(n)]
        g = [math.exp(z) - 1.0 for z in zeta]
        lam = [x / (sum(g) + eps) for x in g]
        lam = [(1.0 - n * floor) * x + floor for x in lam]
        out["r_bar"].append(r_bar)
        out["zeta"].append(zeta)
        out["lam"].append(lam)
    return {k: np.array(v) for k, v in out.items()}


def assert_same(got, expected):
    np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
    np.testing.assert_allclose(np.nan_to_num(got), np.nan_to_num(expected), rtol=1e-12,
                               atol=1e-13)


@pytest.fixture(scope="module")
def soccer():
    return load_run(SOCCER)


@pytest.fixture(scope="module")
def lunar():
    return load_run(LUNAR)


# ------------------------------------------------ what it recomputes, against Eqs. 4.5-4.7

@pytest.mark.parametrize("tau, queue_len, floor", [
    (0.0, 1, 0.0), (0.0, 3, 0.0), (0.7, 1, 0.0), (0.9, 5, 0.05), (0.3, 200, 0.0)])
def test_recompute_is_a_hand_loop_of_eqs_4_5_to_4_7_over_the_same_returns(soccer, tau,
                                                                          queue_len, floor):
    """On a shipped summary's returns (rows of 100-episode means, so the run's logged
    weights are not an exact reference: the run saw its last 10 episodes at each update),
    with the run's ranges and Move's moved, so that a component is clipped at each end."""
    r_min, r_max = soccer.r_min.copy(), soccer.r_max.copy()
    r_max[0] = 0.55
    got = recompute(soccer.returns, r_min, r_max, tau, queue_len, floor)
    ref = hand_loop(soccer.returns.tolist(), r_min.tolist(), r_max.tolist(), tau, queue_len,
                    floor)
    for key in ("r_bar", "zeta", "lam"):
        assert_same(getattr(got, key), ref[key])
    full = np.isfinite(ref["zeta"][:, 0])
    assert full.sum() == len(soccer.steps) - queue_len + 1
    if queue_len == 1 and tau == 0:  # both ends of Eq. 4.6's clip occur
        assert np.any(got.zeta == 0) and np.any(got.zeta == 1)


def test_recompute_on_a_made_up_stream_by_hand():
    """Three rows of two components, E = 2, tau = 0.5, worked out on paper."""
    returns = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]
    got = recompute(returns, [0.0, 0.0], [2.0, 2.0], tau=0.5, queue_len=2)
    # row 0: queue not full -> uniform; row 1: R = (0.5, 1) = Rbar; row 2: R = (1, 0.5),
    # Rbar = R + 0.5 (Rbar_prev - R) = (0.75, 0.75)
    np.testing.assert_allclose(got.r_bar[1:], [[0.5, 1.0], [0.75, 0.75]])
    np.testing.assert_allclose(got.zeta[1:], [[0.75, 0.5], [0.625, 0.625]])
    g = np.exp([0.75, 0.5]) - 1
    np.testing.assert_allclose(got.lam, [[0.5, 0.5], g / (g.sum() + 1e-4),
                                         [0.5 / (1 + 1e-4 / (2 * (math.exp(0.625) - 1)))] * 2])


def test_at_the_runs_own_settings_the_weights_are_close_to_those_it_logged(lunar):
    """The settings nearest the run's own, per row (E = 1 row, its tau with the same time
    constant in rows), give weights within 0.025 of the logged ones on average, for every component of
    a smoothed run (tau 0.995 per rollout); its tau taken per row instead (the same number,
    about ten times the time constant) does not."""
    logged = np.column_stack([np.interp(lunar.steps, lunar.logged_steps, lunar.logged_lam[:, j])
                              for j in range(len(lunar.names))])
    own = recompute_run(lunar, lunar.defaults()).lam
    assert np.abs(own - logged)[20:].mean(axis=0).max() < 0.025
    literal = recompute_run(lunar, lunar.setting(tau=lunar.tau)).lam
    assert np.abs(literal - logged)[20:].mean(axis=0).max() > 0.1


def test_defaults_are_the_runs_settings_counted_in_rows(soccer, lunar):
    assert soccer.names == ["Move", "Ball", "Energy", "Goal"] and soccer.summary
    s = soccer.defaults()
    np.testing.assert_array_equal(s["r_min"], [0.0, 0.0, -2.0, 0.0])
    np.testing.assert_array_equal(s["r_max"], [0.5, 1.0, -1.0, 1.0])
    assert (s["tau"], s["queue_len"], s["floor"]) == (0.0, 1, 0.0)
    # PPO: a weight update per rollout of 4 envs x 128 steps; about 5,000 steps per row
    rollouts = np.median(np.diff(lunar.steps)) / (4 * 128)
    assert 9 < rollouts < 11
    assert lunar.defaults()["tau"] == pytest.approx(0.995 ** rollouts, rel=1e-12)
    # DDPG: a weight update per gradient step, one per 4 stored transitions
    assert soccer.updates_per_row == pytest.approx(np.median(np.diff(soccer.steps)) / 4)
    # a change touches the named component and the copy only
    changed = soccer.setting("Energy", r_max=-0.2, tau=0.5)
    assert changed["r_max"].tolist() == [0.5, 1.0, -0.2, 1.0] and changed["tau"] == 0.5
    assert soccer.defaults()["r_max"][2] == -1.0


def test_load_run_refuses_a_run_that_is_not_dylam():
    with pytest.raises(ValueError, match="is not a run of a method with ranges"):
        load_run(os.path.join(ROOT, "docs", "data", "ppo_lunar", "scalar__1"))


# ------------------------------------------------------------------- bad values

@pytest.mark.parametrize("change, message", [
    ({"r_min": [0.6, 0, -2, 0]}, r"R_max of Move \(0.5\) must be above its R_min \(0.6\)"),
    ({"r_max": [0.5, 1, -2, 1]}, r"R_max of Energy \(-2\) must be above its R_min \(-2\)"),
    ({"r_max": [0.5, 1, 1]}, "R_max has 3 values, the returns 4 components"),
    ({"r_min": [0, float("nan"), -2, 0]}, "R_min must be finite"),
    ({"tau": 1.0}, r"tau must be in \[0, 1\)"),
    ({"tau": -0.1}, r"tau must be in \[0, 1\)"),
    ({"queue_len": 0}, "E, the queue length, must be a whole number >= 1, got 0"),
    ({"queue_len": 2.5}, "must be a whole number >= 1, got 2.5"),
    ({"queue_len": 201}, "E = 201 rows is more than the 200 rows of returns"),
    ({"floor": 0.25}, r"floor must be in \[0, 1/N\) = \[0, 0.25\), got 0.25"),
])
def test_a_bad_setting_is_one_clear_value_error(soccer, change, message):
    args = dict(r_min=soccer.r_min, r_max=soccer.r_max, tau=0.0, queue_len=1, floor=0.0)
    args.update(change)
    with pytest.raises(ValueError, match=message) as err:
        recompute(soccer.returns, names=soccer.names, **args)
    assert "\n" not in str(err.value)


def test_bad_returns_and_an_unknown_component_are_value_errors(soccer):
    bad = soccer.returns.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="returns must be finite"):
        recompute(bad, soccer.r_min, soccer.r_max, 0.0, 1)
    with pytest.raises(ValueError, match=r"shape \(200,\)"):
        recompute(soccer.returns[:, 0], [0], [1], 0.0, 1)
    with pytest.raises(ValueError, match="no component 'Kick'.*Move, Ball, Energy, Goal"):
        soccer.setting("Kick", r_max=1.0)
    with pytest.raises(ValueError, match="unknown setting 'E'"):
        soccer.setting(E=3)


# ------------------------------------------------------------- the drawing and the sliders

def lambda_lines(fig, row=0):
    """The recomputed lambda drawn in a row's third panel, by component."""
    ax = fig.axes[3 * row + 2]
    return {line.get_label(): line.get_ydata() for line in ax.get_lines()}


def test_draw_shows_what_recompute_gives_one_row_per_setting(soccer):
    from dylam_np.runs.run_plots import check_drawn
    settings = explorer.static_settings(soccer)
    assert settings[1]["r_max"][0] == 1.0 and settings[0]["r_max"][0] == 0.5
    fig = check_drawn(explorer.draw(soccer, settings, "Move"))
    assert len(fig.axes) == 6
    for row, s in enumerate(settings):
        expected = recompute_run(soccer, s).lam
        lines = lambda_lines(fig, row)
        for j, name in enumerate(soccer.names):
            np.testing.assert_array_equal(lines[name], expected[:, j])
    # the top row is the setting nearest the run's, and its title says how it is not the run's
    top, bottom = fig.axes[0].get_title(), fig.axes[3].get_title()
    assert "(nearest the run's:\n100-episode means, not its queue of 10 episodes)" in top
    assert "nearest" not in bottom and "the run's own" not in top + bottom


def test_describe_says_how_the_nearest_setting_differs_from_the_runs(soccer):
    """On a summary, a row is a 100-episode mean where the run's queue held E episodes; on a
    run directory (a row per episode) the run's E is kept but the weights move per episode.
    Any other setting has no such note."""
    import dataclasses
    own = explorer.describe(soccer, soccer.defaults(), "Move")
    assert own.splitlines() == ["Move: $R_{min}$ = 0, $R_{max}$ = 0.5 (dashed)",
                                "E = 1 row, tau = 0 per row (nearest the run's:",
                                "100-episode means, not its queue of 10 episodes)"]
    per_episode = dataclasses.replace(soccer, summary=False)
    assert explorer.describe(per_episode, per_episode.defaults(), "Move").splitlines()[1:] == [
        "E = 10 rows, tau = 0 per row (nearest the run's:", "its E, but one update per episode)"]
    other = explorer.describe(soccer, soccer.setting("Move", r_max=1.0), "Move")
    assert len(other.splitlines()) == 2 and "nearest" not in other


def test_the_callback_redraws_with_each_slider_changed(soccer):
    pytest.importorskip("ipywidgets")
    ex = explorer.explore(soccer)
    assert ex.component.value == "Move" and ex.draws == 1 and ex.message == ""
    assert bytes(ex.image.value).startswith(b"\x89PNG")
    changes = [("r_max", 0.8), ("r_min", 0.1), ("tau", 0.5), ("queue_len", 4)]
    for key, value in changes:
        before = bytes(ex.image.value)
        ex.sliders[key].value = value
        assert ex.message == "" and bytes(ex.image.value) != before, key
    assert ex.draws == 1 + len(changes)
    expected = soccer.setting("Move", r_min=0.1, r_max=0.8, tau=0.5, queue_len=4)
    assert ex.setting["r_min"][0] == pytest.approx(0.1)
    np.testing.assert_array_equal(lambda_lines(ex.figure)["Move"],
                                  recompute_run(soccer, {**expected,
                                                         "r_min": ex.setting["r_min"],
                                                         "r_max": ex.setting["r_max"]}).lam[:, 0])
    # another component: its range on the sliders, Move's change kept
    ex.component.value = "Energy"
    assert ex.draws == 1 + len(changes) + 1
    assert (ex.r_min.value, ex.r_max.value) == (-2.0, -1.0)
    assert ex.r_min.min < soccer.returns[:, 2].min() and ex.r_max.max > soccer.returns[:, 2].max()
    ex.sliders["r_max"].value = -0.2
    assert ex.setting["r_max"].tolist() == pytest.approx([0.8, 1.0, -0.2, 1.0])
    bundle = ex._repr_mimebundle_()
    assert "application/vnd.jupyter.widget-view+json" in bundle
    assert bundle["text/plain"].startswith("DyLam explorer on DyLam__1")


def test_a_bad_slider_value_shows_the_error_and_keeps_the_last_figure(soccer):
    pytest.importorskip("ipywidgets")
    ex = explorer.explore(soccer, component="Ball")
    figure, image, draws = ex.figure, bytes(ex.image.value), ex.draws
    ex.sliders["r_min"].value = 1.2                  # above Ball's R_max of 1
    assert ex.message == ("R_max of Ball (1) must be above its R_min (1.2): Eq. 4.6 divides "
                          "by R_max - R_min")
    assert "must be above" in ex.status.value
    assert (ex.figure, bytes(ex.image.value), ex.draws) == (figure, image, draws)
    ex.sliders["r_min"].value = 0.0                  # fixed: drawn again, the message gone
    assert ex.message == "" and ex.status.value == "" and ex.draws == draws + 1


# ---------------------------------------------------------------- the static figure

def test_committed_png_is_what_the_code_draws(tmp_path):
    """Exact, pixel for pixel, under the matplotlib that drew the committed PNG; under
    another one, the same shape and at most 2% of the pixels visibly different."""
    out = str(tmp_path / "explorer.png")
    assert explorer.main(["--out", out]) == 0
    committed, now = imread(PNG), imread(out)
    assert committed.shape == now.shape
    with Image.open(PNG) as im:
        software = im.info.get("Software", "")
    hint = "redraw it: python -m dylam_np.explorer --out docs/figures/dylam_explorer.png"
    if f"version{matplotlib.__version__}," in software:
        assert np.array_equal(committed, now), hint
    else:
        changed = np.mean(np.max(np.abs(committed - now), axis=-1) > 0.25)
        assert changed <= 0.02, f"{changed:.1%} of the pixels differ; {hint}"
    assert os.path.getsize(PNG) < 100 * 1024


@pytest.mark.parametrize("args, message", [
    (["--out", "figure.jpg"], "must end in .png"),
    (["--out", "/no/such/directory/x.png"], "cannot write"),
    (["--out", "x.png", "--run", os.path.join(ROOT, "docs", "data", "ppo_lunar", "scalar__1")],
     "is not a run of a method with ranges"),
])
def test_main_refuses_bad_input_in_one_line(args, message, capsys):
    assert explorer.main(args) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_components_table_counts_what_the_csvs_hold(soccer):
    """Each entry against the summary's CSVs read here: Energy above R_max = -1 in most
    rows, its logged weight 0 at most steps, Ball's mean weight over the second half."""
    from dylam_np.runs.run_dir import load_csv
    m = load_csv(os.path.join(SOCCER, "metrics.csv"))
    w = load_csv(os.path.join(SOCCER, "weights.csv"))
    rows = {row[0]: row for row in explorer.components_table(soccer).rows}
    assert list(rows) == ["Move", "Ball", "Energy", "Goal"]
    energy = rows["Energy"]
    assert energy[1] == "[-2, -1]" and energy[2] == f"{m['return_Energy'][-1]:.2f}"
    assert energy[3] == f"{np.mean(m['return_Energy'] >= -1):.0%}"
    assert energy[4] == f"{np.mean(w['lambda_Energy'] == 0):.0%}"
    late = w["step"] >= (w["step"][0] + w["step"][-1]) / 2
    assert rows["Ball"][5] == f"{w['lambda_Ball'][late].mean():.2f}"
    assert float(rows["Ball"][5]) > 0.5 and energy[5] == "0.00"
