"""The figures of Chapter 5 (dylam_np/figures/thesis.py), drawn from real tiny sweeps and
from fabricated run directories."""
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from dylam_np.figures import thesis as thesis_figures
from dylam_np.runs.run_plots import check_drawn
from dylam_np.experiments.sweeps import SWEEPS
from dylam_np.experiments.arms import COMPONENTS
from dylam_np.runs.run_writer import RunWriter
from tests.test_sweep import ROOT, run_sweep


def test_plot_on_a_tiny_real_sweep_draws_figs_13_and_14_and_skips_the_rest(tmp_path):
    out = str(tmp_path / "sweep")
    # 10,000 warm-up steps (no gradient step, fast) and one or two iterations of updates:
    # episodes for the goal score and a few DyLam weight rows
    proc = run_sweep("soccer-grid", "--only", "Balanced,DyLam", "--seeds", "1",
                     "--total-steps", "10400", "--workers", "2", "--out", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    figures = str(tmp_path / "figures")
    shown = subprocess.run([sys.executable, "-m", "dylam_np.thesis_figures", out, "--out", figures],
                           cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert shown.returncode == 0, shown.stderr
    assert sorted(os.listdir(figures)) == ["fig07_balanced_components.png",
                                           "fig13_dylam_vs_balanced.png",
                                           "fig14_dylam_weights.png"]
    for name in os.listdir(figures):
        assert f"wrote {os.path.join(figures, name)}" in shown.stdout
    skipped = re.findall(r"^skipped (\S+):", shown.stdout, flags=re.M)
    assert sorted(skipped) == ["fig08_move.png", "fig09_ball.png", "fig10_energy.png",
                               "fig11_energy_length.png", "fig12_goal.png",
                               "fig18a_smoothing_goal.png", "fig18b_smoothing_policy_loss.png"]


def _config(experiment, seed, run_dir):
    """The settings of ``config.json`` that say which experiment and seed a run is."""
    e = {e.name: e for runs in SWEEPS.values() for e in runs}[experiment]
    return {"env": "dylam/VSSStrat-v0", "algo": "ddpg", "weighting": e.weighting,
            "weights": None if e.weights is None else list(e.weights),
            "tau": 0.0 if e.tau is None else e.tau, "seed": seed, "out": run_dir,
            "reward_names": list(COMPONENTS), "train_reward_names": list(COMPONENTS),
            "success_key": "goal"}


def _fake_runs(sweep_dir, experiments, seeds=(1, 2)):
    """Run directories as the sweep writes them, with known actor losses."""
    losses = {}
    names = ("critic_loss", "actor_loss", "q_mean", "sigma", "updates", "buffer_size")
    for exp in experiments:
        for seed in seeds:
            rng = np.random.default_rng(1000 * seed + len(exp))
            d = os.path.join(sweep_dir, f"{exp}__{seed}")
            run = RunWriter(d, _config(exp, seed, d), COMPONENTS, names, success_key="goal")
            for k in range(1, 150):
                g = float(rng.choice([-1, 0, 1]))
                run.log_episode({"step": 100 * k, "original_return": np.nan,
                                 "returns": [rng.normal(), 0.1, -0.5, g], "length": 90,
                                 "success": g})
            scale = 1.0 if exp == "DyLam_tau0" else 0.3
            actor = np.r_[[np.nan] * 3, -0.02 * np.arange(80) + scale * rng.normal(size=80)]
            for k, a in enumerate(actor):
                run.log_weights(200 * (k + 1), rng.dirichlet(np.ones(4)))
                run.log_losses(200 * (k + 1), {"critic_loss": 0.1, "actor_loss": a,
                                               "q_mean": 1.0, "sigma": 0.8,
                                               "updates": 0.0 if np.isnan(a) else 50.0,
                                               "buffer_size": 200.0 * (k + 1)})
            run.close()
            losses[(exp, seed)] = actor[3:]
    return losses


def test_plot_draws_what_the_runs_allow_and_prints_the_policy_loss_variance(tmp_path, capsys):
    sweep_dir = str(tmp_path / "sweep")
    losses = _fake_runs(sweep_dir, ["Balanced", "DyLam", "Move_null", "Move_half",
                                    "DyLam_tau0", "DyLam_smooth", "DyLam_smooth_scaled"])
    assert thesis_figures.main([sweep_dir, "--loss-window", "20"]) == 0
    stdout = capsys.readouterr().out
    figures = os.path.join(sweep_dir, "figures")
    assert sorted(os.listdir(figures)) == [
        "fig07_balanced_components.png", "fig08_move.png", "fig13_dylam_vs_balanced.png",
        "fig14_dylam_weights.png",
        "fig18a_smoothing_goal.png", "fig18b_smoothing_policy_loss.png"]
    assert "without Move_double" in stdout  # drawn, and says what is missing
    for name in ("fig09_ball.png", "fig10_energy.png", "fig11_energy_length.png",
                 "fig12_goal.png"):
        assert f"skipped {name}" in stdout
    # the variances, against a direct computation on the losses written
    table = {}
    for exp in ("DyLam_tau0", "DyLam_smooth", "DyLam_smooth_scaled"):
        whole = [np.var(losses[(exp, s)], ddof=1) for s in (1, 2)]
        windows = [np.mean([np.var(losses[(exp, s)][k:k + 20], ddof=1) for k in range(61)])
                   for s in (1, 2)]
        line = next(l for l in stdout.splitlines() if l.startswith(exp + " "))
        number = r"[-+]?\d+\.?\d*(?:e[-+]?\d+)?"
        numbers = [float(x) for x in re.findall(number, line[len(exp):])]
        assert numbers[0] == 2  # seeds
        assert numbers[1] == pytest.approx(np.mean(whole), rel=1e-3)
        assert numbers[3] == pytest.approx(np.mean(windows), rel=1e-3)
        table[exp] = np.mean(whole)
    for exp in ("DyLam_smooth", "DyLam_smooth_scaled"):
        change = 100 * (table[exp] / table["DyLam_tau0"] - 1)
        assert f"{exp}: smoothing changes the policy-loss variance by {change:+.0f}%" in stdout


def test_plot_with_a_missing_directory_is_bad_input(tmp_path):
    assert thesis_figures.main([str(tmp_path / "nope")]) == 2


def test_fig_19_policy_loss_from_tiny_real_ppo_runs(tmp_path):
    """Fig. 19b is drawn from PPO runs: their policy_loss column, not DDPG's actor_loss."""
    from dylam_np.runs import train
    from dylam_np.runs.run_dir import load_csv
    groups = {}
    for tau in ("0.995", "0"):
        dirs = []
        for seed in (1, 2):
            out = str(tmp_path / f"tau{tau}__{seed}")
            assert train.main(["--env", "tests.toy_envs:ToyVec-v0", "--tau", tau, "--seed",
                               str(seed), "--total-steps", "3000", "--quiet", "--out", out]) == 0
            dirs.append(out)
        groups[f"tau={tau}"] = dirs
    steps, loss = thesis_figures.actor_loss_series(groups["tau=0"][0])
    expected = load_csv(os.path.join(groups["tau=0"][0], "losses.csv"))
    np.testing.assert_array_equal(loss, expected["policy_loss"])
    np.testing.assert_array_equal(steps, expected["step"])
    fig = check_drawn(thesis_figures.plot_policy_loss(groups, None, window=2, title="Fig. 19b",
                                                      loss="policy loss, Eq. (4.13)"))
    assert [line.get_label() for line in fig.axes[0].get_lines()] == ["tau=0.995 (n=2)",
                                                                     "tau=0 (n=2)"]
    v = thesis_figures.policy_loss_variance(groups["tau=0"], 2)
    assert v.shape == (2, 2)
    np.testing.assert_allclose(v[0, 0], np.var(expected["policy_loss"], ddof=1), rtol=1e-12)


def test_fig_18b_draws_the_mean_loss_and_its_rolling_std_over_seeds(tmp_path):
    """Each line of Fig. 18b against a direct computation from the losses written, which
    start with NaN (iterations of the warm-up, before any gradient step)."""
    sweep_dir = str(tmp_path / "sweep")
    losses = _fake_runs(sweep_dir, ["DyLam_tau0", "DyLam_smooth"])
    runs = thesis_figures.discover([sweep_dir])
    groups = {name: runs[name] for name in ("DyLam_tau0", "DyLam_smooth")}
    window = 20
    fig = check_drawn(thesis_figures.plot_policy_loss(groups, None, window, grid_points=40))
    steps = 200.0 * np.arange(4, 84)  # the steps of the finite losses (rows 4-83)
    for name in groups:
        mean_line, std_line = (next(line for line in ax.get_lines()
                                    if line.get_label() == f"{name} (n=2)") for ax in fig.axes)
        grid = mean_line.get_xdata()
        np.testing.assert_allclose(grid, np.linspace(steps[0], steps[-1], 40))
        loss = [losses[(name, s)] for s in (1, 2)]
        # the mean over seeds of each run's loss, linear between iterations
        direct = [np.mean([np.interp(t, steps, y) for y in loss]) for t in grid]
        np.testing.assert_allclose(mean_line.get_ydata(), direct, rtol=1e-9)
        # each window of 20 losses ends at steps[k + 19]; before the first, nothing is drawn
        ends = steps[window - 1:]
        stds = [[np.std(y[k:k + window], ddof=1) for k in range(len(ends))] for y in loss]
        expected = [np.nan if t < ends[0] else np.mean([np.interp(t, ends, s) for s in stds])
                    for t in grid]
        got = std_line.get_ydata()
        np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
        np.testing.assert_allclose(got[np.isfinite(got)], np.array(expected)[np.isfinite(got)],
                                   rtol=1e-9)
