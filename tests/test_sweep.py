"""The soccer sweeps (dylam_np/sweep.py) and their figures (dylam_np/plot.py): Table 1, the
run-state logic, real tiny sweeps on the command line, Ctrl-C, bad input, the figures."""
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from dylam_np import plot, sweep
from dylam_np.nn import load_state, save_state
from dylam_np.runs import Run

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Table 1 of the thesis ("Grid Search table for the static lambda vector"), typed again from
# the thesis text: experiment, Move, Ball, Energy, Goal.
PRINTED_TABLE_1 = """
Balanced       0.2500 0.2500 0.2500 0.2500
Move_double    0.4000 0.2000 0.2000 0.2000
Move_half      0.1428 0.2857 0.2857 0.2857
Move_null      0.0000 0.3333 0.3333 0.3333
Ball_double    0.2400 0.4400 0.2400 0.2400
Ball_half      0.2857 0.1428 0.2857 0.2857
Ball_null      0.3333 0.0000 0.3333 0.3333
Energy_double  0.2400 0.2400 0.4400 0.2400
Energy_half    0.2857 0.2857 0.1428 0.2857
Energy_null    0.3333 0.3333 0.0000 0.3333
Goal_double    0.2400 0.2400 0.2400 0.4400
Goal_half      0.2857 0.2857 0.2857 0.1428
Goal_null      0.3333 0.3333 0.3333 0.0000
"""


def printed_rows():
    rows = [line.split() for line in PRINTED_TABLE_1.strip().splitlines()]
    return {r[0]: [float(x) for x in r[1:]] for r in rows}


def run_sweep(*argv, timeout=120, **kwargs):
    return subprocess.run([sys.executable, "-m", "dylam_np.sweep", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout, **kwargs)


def global_step(run_dir):
    return int(load_state(os.path.join(run_dir, "checkpoint.npz"))["counters"]["global_step"])


# --------------------------------------------------------------------------- Table 1

def test_table_1_is_the_printed_table():
    printed = printed_rows()
    assert list(sweep.TABLE_1) == list(printed)  # 13 rows, the thesis's names and order
    assert len(sweep.TABLE_1) == 13
    for name, row in printed.items():
        assert list(sweep.TABLE_1[name]) == row, name
    # Ten rows sum to 1 to the table's 4 decimals; the thesis's Ball/Energy/Goal_double
    # rows (0.24 x 3 + 0.44) sum to 1.16 as printed (see sweep's docstring).
    for name, row in printed.items():
        expected = 1.16 if name in ("Ball_double", "Energy_double", "Goal_double") else 1.0
        assert abs(sum(row) - expected) <= 2e-4, (name, sum(row))
    # each component has its double/half/null row, with that component changed
    for i, comp in enumerate(sweep.COMPONENTS):
        assert printed[f"{comp}_null"][i] == 0.0
        assert printed[f"{comp}_half"][i] < 0.25 < printed[f"{comp}_double"][i]


def test_the_sweeps_pass_table_1_and_the_taus_to_the_command_line():
    grid = {e.name: e for e in sweep.SWEEPS["soccer-grid"]}
    assert list(grid) == list(printed_rows()) + ["DyLam"]
    for name, row in printed_rows().items():
        args = grid[name].train_args()
        assert args[:2] == ["--weighting", "static"] and args[2] == "--weights"
        assert [float(x) for x in args[3].split(",")] == row
    assert grid["DyLam"].train_args() == ["--weighting", "dylam"]
    tau = {e.name: e.train_args() for e in sweep.SWEEPS["soccer-tau"]}
    assert tau == {"DyLam_tau0": ["--weighting", "dylam", "--tau", "0.0"],
                   "DyLam_smooth": ["--weighting", "dylam", "--tau", "0.99999"]}


# --------------------------------------------------------------------------- run state

def _config(run_dir, total_steps, **extra):
    os.makedirs(run_dir, exist_ok=True)
    with open(os.path.join(run_dir, "config.json"), "w") as f:
        json.dump({"total_steps": total_steps, **extra}, f)


def test_run_state_of_fabricated_directories(tmp_path):
    assert sweep.run_state(str(tmp_path / "missing")) == ("fresh", None, None)
    os.makedirs(tmp_path / "empty")
    assert sweep.run_state(str(tmp_path / "empty")) == ("fresh", None, None)

    broken = str(tmp_path / "broken")
    _config(broken, 1000)
    assert sweep.run_state(broken) == ("broken", None, None)

    # PPO keeps global_step at the top level of its state, DDPG under counters/
    ppo = str(tmp_path / "ppo")
    _config(ppo, 1000)
    save_state(os.path.join(ppo, "checkpoint.npz"), {"global_step": 500, "w": np.ones(3)})
    assert sweep.run_state(ppo) == ("interrupted", 500, 1000)

    for step, state in ((999, "interrupted"), (1000, "finished"), (1200, "finished")):
        ddpg = str(tmp_path / f"ddpg{step}")
        _config(ddpg, 1000)
        save_state(os.path.join(ddpg, "checkpoint.npz"),
                   {"counters": {"global_step": step, "n_updates": 7},
                    "replay": {"obs": np.zeros((4, 3), dtype=np.float32)}})
        assert sweep.run_state(ddpg) == (state, step, 1000)

    orphan = str(tmp_path / "orphan")  # a checkpoint without its config: not ours to judge
    os.makedirs(orphan)
    save_state(os.path.join(orphan, "checkpoint.npz"), {"global_step": 5})
    with pytest.raises(ValueError):
        sweep.run_state(orphan)


def test_run_job_skips_a_finished_run_and_leaves_another_experiments_run_alone(tmp_path):
    grid = {e.name: e for e in sweep.SWEEPS["soccer-grid"]}
    lines = []
    done = str(tmp_path / "Balanced__1")
    _config(done, 1000, weighting="static", weights=[0.25] * 4, seed=1)
    save_state(os.path.join(done, "checkpoint.npz"), {"counters": {"global_step": 1000}})
    r = sweep.run_job(sweep.Job(grid["Balanced"], 1, done, 1000), log=lines.append)
    assert r["status"] == "skipped" and "skipped" in lines[-1]
    assert not os.path.exists(os.path.join(done, "train.log"))  # nothing was launched

    other = str(tmp_path / "Move_null__1")  # holds Balanced's weights: refuse to touch it
    _config(other, 1000, weighting="static", weights=[0.25] * 4, seed=1)
    r = sweep.run_job(sweep.Job(grid["Move_null"], 1, other, 1000), log=lines.append)
    assert r["status"] == "failed" and "another run" in lines[-1]
    assert sorted(os.listdir(other)) == ["config.json"]


# --------------------------------------------------------------------------- real sweeps

def test_tiny_sweep_runs_removes_a_broken_run_then_skips_both(tmp_path):
    out = str(tmp_path / "sweep")
    broken = os.path.join(out, "DyLam__1")  # killed before its first checkpoint
    _config(broken, 200, weighting="dylam", seed=1)
    open(os.path.join(broken, "stale.txt"), "w").close()
    argv = ["soccer-grid", "--only", "Balanced,DyLam", "--seeds", "1", "--total-steps", "200",
            "--workers", "2", "--out", out]
    proc = run_sweep(*argv)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert re.search(r"DyLam__1 +removed", proc.stdout)
    assert len(re.findall(r"__1 +started", proc.stdout)) == 2
    assert len(re.findall(r"__1 +finished", proc.stdout)) == 2
    assert sorted(os.listdir(out)) == ["Balanced__1", "DyLam__1"]
    assert not os.path.exists(os.path.join(broken, "stale.txt"))
    for name, weighting in (("Balanced__1", "static"), ("DyLam__1", "dylam")):
        run_dir = os.path.join(out, name)
        with open(os.path.join(run_dir, "config.json")) as f:
            config = json.load(f)
        assert config["weighting"] == weighting and config["total_steps"] == 200
        assert config["seed"] == 1 and config["env"] == "dylam/VSSStrat-v0"
        assert 200 <= global_step(run_dir) < 400
        (call,) = sweep.read_invocations(run_dir)
        assert call["returncode"] == 0 and call["start_step"] == 0
        assert call["end_step"] == global_step(run_dir)
        assert 20_000 < call["max_rss_kb"] < 4_000_000  # a Python with numpy: tens of MB
    assert json.load(open(os.path.join(out, "Balanced__1", "config.json")))["weights"] == [0.25] * 4
    mtimes = {n: os.path.getmtime(os.path.join(out, n, "checkpoint.npz")) for n in os.listdir(out)}

    again = run_sweep(*argv)
    assert again.returncode == 0, again.stderr
    assert len(re.findall(r"__1 +skipped", again.stdout)) == 2
    assert "started" not in again.stdout
    assert mtimes == {n: os.path.getmtime(os.path.join(out, n, "checkpoint.npz"))
                      for n in os.listdir(out)}
    assert len(sweep.read_invocations(os.path.join(out, "DyLam__1"))) == 1


def test_an_interrupted_run_is_resumed(tmp_path):
    out = str(tmp_path / "sweep")
    argv = ["soccer-grid", "--only", "Balanced", "--seeds", "1", "--out", out]
    assert run_sweep(*argv, "--total-steps", "200").returncode == 0
    run_dir = os.path.join(out, "Balanced__1")
    step = global_step(run_dir)
    path = os.path.join(run_dir, "config.json")
    config = json.load(open(path))
    config["total_steps"] = 400  # the checkpoint now falls short of its run's budget
    json.dump(config, open(path, "w"))
    assert sweep.run_state(run_dir) == ("interrupted", step, 400)
    proc = run_sweep(*argv, "--total-steps", "400")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert re.search(rf"Balanced__1 +resumed +at step {step:,} of 400", proc.stdout)
    assert global_step(run_dir) >= 400
    first, second = sweep.read_invocations(run_dir)
    assert "--resume" in second["cmd"] and second["start_step"] == step


def test_ctrl_c_checkpoints_the_running_child_and_starts_no_other(tmp_path):
    out = str(tmp_path / "sweep")
    proc = subprocess.Popen(
        [sys.executable, "-m", "dylam_np.sweep", "soccer-grid", "--only", "Balanced,DyLam",
         "--seeds", "1", "--workers", "1", "--total-steps", "50000", "--out", out],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)  # its own process group, as a terminal's foreground job
    config = os.path.join(out, "Balanced__1", "config.json")
    deadline = time.monotonic() + 60
    while not os.path.exists(config) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)  # the child installs its SIGINT handler right after writing the config
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C does: the whole group
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stdout + stderr
    assert re.search(r"Balanced__1 +interrupted at step", stdout)
    assert re.search(r"DyLam__1 +not started", stdout)
    state, step, total = sweep.run_state(os.path.join(out, "Balanced__1"))
    assert state == "interrupted" and 0 < step < total == 50000
    assert not os.path.exists(os.path.join(out, "DyLam__1"))


@pytest.mark.parametrize("argv", [
    ["soccer-nope"],
    ["soccer-grid", "--seeds", "0"],
    ["soccer-grid", "--workers", "0"],
    ["soccer-grid", "--only", "Balanced,Nope"],
    ["soccer-tau", "--only", "DyLam"],  # a grid experiment, not one of this sweep's
    ["soccer-grid", "--only", ","],
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, argv):
    out = str(tmp_path / "out")
    assert sweep.main(argv + ["--out", out]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.strip().splitlines()) == 1
    assert captured.err.startswith("python -m dylam_np.sweep: error:")
    assert not os.path.exists(out)


def test_bad_input_exit_code_on_the_real_command_line(tmp_path):
    proc = run_sweep("soccer-grid", "--seeds", "0", "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1


def test_summary_table_by_hand(tmp_path):
    grid = {e.name: e for e in sweep.SWEEPS["soccer-grid"]}
    goals, moves = [], []
    jobs = sweep.make_jobs([grid["Balanced"]], [1, 2], str(tmp_path), 1000)
    for job in jobs:
        rng = np.random.default_rng(job.seed)
        run = Run(job.run_dir, {}, sweep.COMPONENTS, ["loss"], success_key="goal")
        g = rng.choice([-1.0, 0.0, 1.0], size=130)
        m = rng.normal(size=130)
        for k in range(130):
            run.log_episode({"step": 10 * k, "original_return": np.nan,
                             "returns": [m[k], 0.0, 0.0, g[k]], "length": 5, "success": g[k]})
        run.close()
        goals.append(g[-100:].mean())
        moves.append(m[-100:].mean())
    lines = sweep.summary_table(jobs)
    cells = lines[-1].split()
    assert cells[:3] == ["Balanced", "0/2", "130"]
    se = lambda x: np.std(x, ddof=1) / np.sqrt(len(x))  # noqa: E731
    assert float(cells[3]) == pytest.approx(np.mean(goals), abs=5e-4)
    assert float(cells[5]) == pytest.approx(se(goals), abs=5e-4)
    assert float(cells[6]) == pytest.approx(np.mean(moves), abs=5e-4)
    assert float(cells[8]) == pytest.approx(se(moves), abs=5e-4)


# --------------------------------------------------------------------------- figures

def test_plot_on_a_tiny_real_sweep_draws_figs_13_and_14_and_skips_the_rest(tmp_path):
    out = str(tmp_path / "sweep")
    # 10,000 warm-up steps (no gradient step, fast) and one or two iterations of updates:
    # episodes for the goal score and a few DyLam weight rows
    proc = run_sweep("soccer-grid", "--only", "Balanced,DyLam", "--seeds", "1",
                     "--total-steps", "10400", "--workers", "2", "--out", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    figures = str(tmp_path / "figures")
    shown = subprocess.run([sys.executable, "-m", "dylam_np.plot", out, "--out", figures],
                           cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert shown.returncode == 0, shown.stderr
    assert sorted(os.listdir(figures)) == ["fig13_dylam_vs_balanced.png",
                                           "fig14_dylam_weights.png"]
    for name in os.listdir(figures):
        assert f"wrote {os.path.join(figures, name)}" in shown.stdout
    skipped = re.findall(r"^skipped (\S+):", shown.stdout, flags=re.M)
    assert sorted(skipped) == ["fig08_move.png", "fig09_ball.png", "fig10_energy.png",
                               "fig11_energy_length.png", "fig12_goal.png",
                               "fig18a_smoothing_goal.png", "fig18b_smoothing_policy_loss.png"]


def test_rolling_std_is_the_std_of_each_window():
    x = np.random.default_rng(1).normal(size=40) * 3 + 1e4  # a large offset: no cancellation
    expected = [np.std(x[k:k + 7], ddof=1) for k in range(40 - 7 + 1)]
    np.testing.assert_allclose(plot.rolling_std(x, 7), expected, rtol=1e-9)
    assert plot.rolling_std(x[:5], 7).size == 0


def _fake_runs(sweep_dir, experiments, seeds=(1, 2)):
    """Run directories as the sweep writes them, with known actor losses."""
    losses = {}
    names = ("critic_loss", "actor_loss", "q_mean", "sigma", "updates", "buffer_size")
    for exp in experiments:
        for seed in seeds:
            rng = np.random.default_rng(1000 * seed + len(exp))
            d = os.path.join(sweep_dir, f"{exp}__{seed}")
            run = Run(d, {"seed": seed}, sweep.COMPONENTS, names, success_key="goal")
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
                                    "DyLam_tau0", "DyLam_smooth"])
    assert plot.main([sweep_dir, "--loss-window", "20"]) == 0
    stdout = capsys.readouterr().out
    figures = os.path.join(sweep_dir, "figures")
    assert sorted(os.listdir(figures)) == [
        "fig08_move.png", "fig13_dylam_vs_balanced.png", "fig14_dylam_weights.png",
        "fig18a_smoothing_goal.png", "fig18b_smoothing_policy_loss.png"]
    assert "without Move_double" in stdout  # drawn, and says what is missing
    for name in ("fig09_ball.png", "fig10_energy.png", "fig11_energy_length.png",
                 "fig12_goal.png"):
        assert f"skipped {name}" in stdout
    # the variances, against a direct computation on the losses written
    table = {}
    for exp in ("DyLam_tau0", "DyLam_smooth"):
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
    change = 100 * (table["DyLam_smooth"] / table["DyLam_tau0"] - 1)
    assert f"variance by {change:+.0f}%" in stdout


def test_plot_with_a_missing_directory_is_bad_input(tmp_path):
    assert plot.main([str(tmp_path / "nope")]) == 2
