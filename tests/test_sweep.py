"""The sweep runner (dylam_np/experiments/sweep.py): real tiny sweeps on the command line, runs skipped,
resumed or restarted by their state, Ctrl-C, bad input, the summary table."""
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from dylam_np.experiments import sweep
from dylam_np.runs.presets import preset_algo_config
from dylam_np.experiments.sweeps import SWEEPS
from dylam_np.experiments.arms import COMPONENTS
from dylam_np.core.nn import save_state
from dylam_np.runs.run_dir import read_invocations, run_state
from dylam_np.runs.run_writer import RunWriter
from tests.test_run_dir import _soccer_config as _config

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_sweep(*argv, timeout=120, **kwargs):
    return subprocess.run([sys.executable, "-m", "dylam_np.sweep", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout, **kwargs)


def global_step(run_dir):
    return run_state(run_dir)[1]


# --------------------------------------------------------------------------- Table 1


# --------------------------------------------------------------------------- run state


def test_run_job_skips_a_finished_run_and_leaves_another_experiments_run_alone(tmp_path):
    grid = {e.name: e for e in SWEEPS["soccer-grid"]}
    lines = []
    done = str(tmp_path / "Balanced__1")
    _config(done, 1000, weighting="static", weights=[0.25] * 4, seed=1)
    for name in ("metrics.csv", "weights.csv", "losses.csv"):  # a finished run has them all
        with open(os.path.join(done, name), "w") as f:
            f.write("step,x\r\n1000,0.5\r\n")
    save_state(os.path.join(done, "checkpoint.npz"), {"global_step": 1000})
    r = sweep.run_job(sweep.Job(grid["Balanced"], 1, done, 1000), log=lines.append)
    assert r["status"] == "skipped" and "skipped" in lines[-1]
    assert not os.path.exists(os.path.join(done, "train.log"))  # nothing was launched

    os.remove(os.path.join(done, "losses.csv"))  # a finished run missing a table is damaged
    r = sweep.run_job(sweep.Job(grid["Balanced"], 1, done, 1000), log=lines.append)
    assert r["status"] == "failed" and "losses.csv: is missing" in lines[-1]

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
        (call,) = read_invocations(run_dir)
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
    assert len(read_invocations(os.path.join(out, "DyLam__1"))) == 1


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
    assert run_state(run_dir) == ("interrupted", step, 400)
    proc = run_sweep(*argv, "--total-steps", "400")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert re.search(rf"Balanced__1 +resumed +at step {step:,} of 400", proc.stdout)
    assert global_step(run_dir) >= 400
    first, second = read_invocations(run_dir)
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
    assert stderr.strip().splitlines()[-1] == ("python -m dylam_np.sweep: interrupted: rerun "
                                               "the same command to resume"), stderr
    state, step, total = run_state(os.path.join(out, "Balanced__1"))
    assert state == "interrupted" and 0 < step < total == 50000
    assert not os.path.exists(os.path.join(out, "DyLam__1"))


def test_preset_reaches_the_runs_and_a_run_of_another_preset_is_left_alone(tmp_path):
    out = str(tmp_path / "sweep")
    argv = ["soccer-grid", "--only", "Balanced", "--seeds", "1", "--total-steps", "200",
            "--checkpoint-every", "100", "--out", out]
    proc = run_sweep(*argv, "--preset", "soccer-table2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    run_dir = os.path.join(out, "Balanced__1")
    config = json.load(open(os.path.join(run_dir, "config.json")))
    assert config["algo_config"] == json.loads(json.dumps(preset_algo_config("soccer-table2")))
    assert config["tau"] == 0.99999 and config["checkpoint_every"] == 100
    assert preset_algo_config("soccer-table2") != preset_algo_config("soccer")

    again = run_sweep(*argv)  # the soccer preset: not this run's hyperparameters
    assert again.returncode == 1
    assert re.search(r"Balanced__1 +FAILED .*not the soccer preset's", again.stdout)
    assert len(read_invocations(run_dir)) == 1


@pytest.mark.parametrize("argv", [
    ["soccer-nope"],
    ["soccer-grid", "--seeds", "0"],
    ["soccer-grid", "--workers", "0"],
    ["soccer-grid", "--only", "Balanced,Nope"],
    ["soccer-tau", "--only", "DyLam"],  # a grid experiment, not one of this sweep's
    ["soccer-grid", "--only", ","],
    ["soccer-grid", "--backend", "spark"],
    ["soccer-grid", "--address", "127.0.0.1:6379"],  # the Ray backend's options
    ["soccer-grid", "--cpus-per-run", "2"],
    ["soccer-grid", "--sync-every", "60"],
    ["soccer-grid", "--preset", "lunar"],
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


def test_backend_ray_without_ray_is_one_line_naming_the_install_command(tmp_path):
    out = str(tmp_path / "out")
    # Ray hidden as a missing package is: None in sys.modules makes `import ray` fail
    code = ("import sys; sys.modules['ray'] = None; from dylam_np.sweep import main; "
            f"sys.exit(main(['soccer-grid', '--backend', 'ray', '--out', {out!r}]))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == ("python -m dylam_np.sweep: error: --backend ray needs Ray, which is "
                           "not installed: pip install -r requirements-ray.txt\n")
    assert not os.path.exists(out)


def test_summary_table_by_hand(tmp_path):
    grid = {e.name: e for e in SWEEPS["soccer-grid"]}
    goals, moves = [], []
    jobs = sweep.make_jobs([grid["Balanced"]], [1, 2], str(tmp_path), 1000)
    for job in jobs:
        rng = np.random.default_rng(job.seed)
        run = RunWriter(job.run_dir, {}, COMPONENTS, ["loss"], success_key="goal")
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




def test_lunar_summary_table_by_hand(tmp_path):
    """lunar-compare's row: how many seeds reach a 100-episode mean of 200 and the median
    first step (a seed that never does counts as infinitely late), the final mean return and
    landing rate, each against a direct computation."""
    arm = next(e for e in SWEEPS["lunar-compare"] if e.name == "uniform")
    jobs = sweep.make_jobs([arm], [7, 8, 9], str(tmp_path), 1000, "lunar")
    firsts, finals, landed = [], [], []
    for job, (low, high) in zip(jobs, ((150.0, 180.0), (150.0, 280.0), (180.0, 300.0))):
        rng = np.random.default_rng(job.seed)
        run = RunWriter(job.run_dir, {}, ["a", "b"], ["loss"], success_key="landed")
        ret = np.linspace(low, high, 150) + rng.normal(scale=5.0, size=150)
        land = rng.random(150) < 0.7
        for k in range(150):
            run.log_episode({"step": 10 * k, "original_return": ret[k], "returns": [0.0, 0.0],
                             "length": 5, "success": float(land[k])})
        run.close()
        mean100 = np.convolve(ret, np.ones(100) / 100, mode="valid")  # episodes 100..150
        hit = np.flatnonzero(mean100 >= 200)
        firsts.append(10 * (hit[0] + 99) if hit.size else None)
        finals.append(ret[-100:].mean())
        landed.append(land[-100:].mean())
    line = sweep.summary_table(jobs, measure="lunar")[-1]
    reached = [f for f in firsts if f is not None]
    assert len(reached) == 2 and firsts[0] is None and firsts[1] > firsts[2]
    assert f"2/3, median {firsts[1]:,.0f}" in line  # the median of (inf, late, early)
    cells = line.split()
    assert cells[:3] == ["uniform", "0/3", "150"]
    se = lambda x: np.std(x, ddof=1) / np.sqrt(len(x))  # noqa: E731
    i = cells.index("+-")
    assert float(cells[i - 1]) == pytest.approx(np.mean(finals), abs=0.05)
    assert float(cells[i + 1]) == pytest.approx(se(finals), abs=0.05)
    assert float(cells[i + 2]) == pytest.approx(np.mean(landed), abs=5e-3)


def test_a_lunar_run_without_a_landing_flag_is_summarised(tmp_path):
    """MO-Gymnasium's Lunar Lander reports no landing: its runs' metrics.csv has no landed
    column, and mo-lunar-compare's table gives their return with the landing rate n/a
    (the first 30 runs of that sweep were left out of its table for want of the column)."""
    arm = next(e for e in SWEEPS["mo-lunar-compare"] if e.name == "dylam")
    jobs = sweep.make_jobs([arm], [1, 2], str(tmp_path), 1000, "lunar")
    finals = []
    for job in jobs:
        ret = np.random.default_rng(job.seed).normal(100.0, 20.0, size=120)
        run = RunWriter(job.run_dir, {}, ["r0", "r1"], ["loss"], success_key=None)
        for k in range(120):
            run.log_episode({"step": 10 * k, "original_return": ret[k], "returns": [0.0, 0.0],
                             "length": 5})
        run.close()
        finals.append(ret[-100:].mean())
    line = sweep.summary_table(jobs, measure="lunar")[-1]
    assert "left out" not in line and line.rstrip().endswith("n/a")
    cells = line.split()
    assert float(cells[cells.index("+-") - 1]) == pytest.approx(np.mean(finals), abs=0.05)


@pytest.mark.parametrize("text, seeds", [("3", [1, 2, 3]), ("1001-1003", [1001, 1002, 1003]),
                                         ("4,2,9", [4, 2, 9])])
def test_seeds_are_a_count_a_range_or_a_list(text, seeds):
    assert sweep.seed_list(text) == seeds


@pytest.mark.parametrize("text", ["0", "5-3", "1,1", "-2", "a", "1,-1"])
def test_bad_seeds_are_refused(text):
    with pytest.raises(Exception, match="expected N"):
        sweep.seed_list(text)


def test_a_seed_written_as_a_count_is_refused_with_the_way_to_write_it(capsys):
    """``--seeds 1001`` once started 1,001 seeds x the arms; a count above 100 is refused."""
    assert sweep.seed_list("100") == list(range(1, 101))
    assert sweep.seed_list("1001-1001") == [1001]
    assert sweep.main(["vss-compare", "--seeds", "1001", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "write --seeds 1001-1001" in err


@pytest.mark.parametrize("text, n", [("1-100000000", "100,000,000"), ("0-1000", "1,001"),
                                     ("1-" + "9" * 30, "9" * 3 + ",999" * 9),
                                     (",".join(map(str, range(1001))), "1,001")])
def test_a_range_or_list_of_too_many_seeds_is_refused_before_it_is_built(text, n):
    """``--seeds 1-100000000`` once hung building 10^8 jobs; a range is capped as a count is."""
    assert len(sweep.seed_list("1-1000")) == sweep.MAX_SEEDS
    with pytest.raises(Exception, match=f"is {n} seeds; at most 1,000 in one sweep"):
        sweep.seed_list(text)


def test_an_arm_with_its_own_preset_runs_with_it(tmp_path):
    arms = {e.name: e for e in SWEEPS["lunar-compare"]}
    jobs = sweep.make_jobs([arms["dylam_thesis"], arms["dylam"]], [1001], str(tmp_path), 10,
                           "lunar")
    assert [j.preset for j in jobs] == ["lunar-thesis", "lunar"]
    cmd = sweep.plan_job(jobs[0])[1]
    assert cmd[3:6] == ["lunar-thesis", "--weighting", "dylam"]
