"""The command line: smoke run, reproducibility, interrupt and resume, bad input."""
import csv
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import tests.toy_envs  # noqa: F401  (registers ToyVec-v0, ToyOne-v0)
from dylam_np.runs import options, run_config as cli, train as train_cli
from dylam_np.core.nn import load_state
from dylam_np.weighting import METHODS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def run_cli(*argv, timeout=120):
    return subprocess.run([sys.executable, "-m", "dylam_np.train", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def test_smoke_lunar_writes_every_file(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("lunar", "--total-steps", "1200", "--seed", "3", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "steps/s" in proc.stdout and "lambda [" in proc.stdout
    for name in ("config.json", "metrics.csv", "weights.csv", "losses.csv", "checkpoint.npz",
                 "return.png", "weights.png"):
        assert (out / name).is_file(), name
    names = ["X", "Y", "Speed_X", "Speed_Y", "Angle", "Power_X", "Power_Y", "Leg_left",
             "Leg_right", "Land"]
    header, rows = read_csv(out / "metrics.csv")
    assert header == ["step", "original_return"] + [f"return_{n}" for n in names] + ["length", "landed"]
    assert len(rows) >= 5  # random landers crash within a few hundred steps
    values = np.array(rows, dtype=float)
    assert np.all(np.isfinite(values))
    assert np.all(np.diff(values[:, 0]) >= 0) and values[-1, 0] <= 1200 + 4 * 128
    assert set(values[:, -1]) <= {0.0, 1.0}
    header, rows = read_csv(out / "weights.csv")
    assert header == ["step"] + [f"lambda_{n}" for n in names]
    w = np.array(rows, dtype=float)
    iterations = int(np.ceil(1200 / 512))  # 4 envs x 128 steps, less the reset steps
    assert len(w) in (iterations, iterations + 1)
    assert np.all((w[:, 1:] >= 0) & (w[:, 1:] <= 1)) and np.all(w[:, 1:].sum(1) <= 1 + 1e-12)
    header, rows = read_csv(out / "losses.csv")
    assert header[0] == "step" and "policy_loss" in header and len(rows) == len(w)
    assert np.all(np.isfinite(np.array(rows, dtype=float)))
    state = load_state(out / "checkpoint.npz")
    assert state["global_step"] == int(w[-1, 0])


def _train(argv):
    assert train_cli.main(argv + ["--quiet"]) == 0


def test_same_seed_same_files(tmp_path):
    a, b, c = (str(tmp_path / n) for n in "abc")
    _train(["lunar", "--total-steps", "2000", "--seed", "7", "--out", a])
    _train(["lunar", "--total-steps", "2000", "--seed", "7", "--out", b])
    _train(["lunar", "--total-steps", "2000", "--seed", "8", "--out", c])
    for name in ("metrics.csv", "weights.csv", "losses.csv"):
        with open(os.path.join(a, name)) as fa, open(os.path.join(b, name)) as fb:
            assert fa.read() == fb.read(), name
    with open(os.path.join(a, "metrics.csv")) as fa, open(os.path.join(c, "metrics.csv")) as fc:
        assert fa.read() != fc.read()


def test_static_one_on_a_one_component_env_is_scalar_ppo(tmp_path):
    s, p = str(tmp_path / "static"), str(tmp_path / "scalar")
    env = ["--env", "tests.toy_envs:ToyOne-v0", "--total-steps", "3000", "--seed", "2"]
    _train(env + ["--weighting", "static", "--weights", "1", "--out", s])
    _train(env + ["--weighting", "scalar", "--out", p])
    with open(os.path.join(s, "metrics.csv")) as fs, open(os.path.join(p, "metrics.csv")) as fp:
        assert fs.read() == fp.read()
    assert read_csv(os.path.join(s, "weights.csv"))[1] == read_csv(os.path.join(p, "weights.csv"))[1]
    assert read_csv(os.path.join(s, "losses.csv"))[1] == read_csv(os.path.join(p, "losses.csv"))[1]
    a, b = load_state(os.path.join(s, "checkpoint.npz")), load_state(os.path.join(p, "checkpoint.npz"))
    for key in a["actor"]:
        assert np.array_equal(a["actor"][key], b["actor"][key])


class StopAfter:
    """Stands in for Ctrl-C: asks the loop to stop after ``n`` iterations."""

    def __init__(self, n):
        self.n = n

    @property
    def requested(self):
        self.n -= 1
        return self.n < 0


def test_interrupt_then_resume_restores_step_weights_and_optimiser(tmp_path, monkeypatch):
    out = str(tmp_path / "run")
    args = options.train_parser().parse_args(
        ["lunar", "--total-steps", "6000", "--seed", "4", "--out", out, "--checkpoint-every",
         "100000"])
    config = cli.resolve_config(args)
    assert config["success_key"] == "landed"
    assert train_cli.train(config, quiet=True, stop=StopAfter(5)) is False
    saved = load_state(os.path.join(out, "checkpoint.npz"))
    step = int(saved["global_step"])
    assert 0 < step < 6000 and saved["weighting"]["queue"].shape[0] == 10
    _, rows = read_csv(os.path.join(out, "weights.csv"))
    assert int(rows[-1][0]) == step  # the CSVs were flushed up to the checkpoint

    from dylam_np.core.ppo import PPO
    seen = {}
    original = PPO.iterate

    def spy(self):
        if not seen:  # the first iteration after the resume: state must be the saved one
            seen["step"] = self.global_step
            seen["actor"] = {k: v.copy() for k, v in self.actor.state_dict().items()}
            seen["adam"] = (self.optimizer.t, [m.copy() for m in self.optimizer.m])
            seen["weights"] = self.weighting.weights.copy()
            seen["queue"] = np.array(self.weighting.queue)
            seen["r_bar"] = self.weighting.r_bar.copy()
            seen["rng"] = self.act_rng.bit_generator.state
        return original(self)

    monkeypatch.setattr(PPO, "iterate", spy)
    assert train_cli.main(["--resume", out, "--quiet"]) == 0
    assert seen["step"] == step
    for k, v in saved["actor"].items():
        assert np.array_equal(seen["actor"][k], v)
    assert seen["adam"][0] == saved["optimizer"]["t"] > 0
    for i, m in enumerate(seen["adam"][1]):
        assert np.array_equal(m, saved["optimizer"]["m"][str(i)])
    assert np.array_equal(seen["weights"], saved["weighting"]["weights"])
    assert np.array_equal(seen["queue"], saved["weighting"]["queue"])
    assert np.array_equal(seen["r_bar"], saved["weighting"]["r_bar"])
    assert seen["rng"] == saved["act_rng"]
    final = load_state(os.path.join(out, "checkpoint.npz"))
    assert final["global_step"] >= 6000
    _, rows = read_csv(os.path.join(out, "weights.csv"))
    steps = [int(r[0]) for r in rows]
    assert steps == sorted(steps) and steps[-1] >= 6000
    assert (tmp_path / "run" / "return.png").is_file()


def test_every_checkpoint_is_written_after_its_csv_rows(tmp_path, monkeypatch):
    """Whoever copies a run directory while it trains (the sweep's Ray backend) finds, with
    any checkpoint on disk, every CSV row up to that checkpoint's step."""
    from dylam_np.runs.run_writer import RunWriter
    seen = []
    original = RunWriter.save_checkpoint

    def spy(self, state):
        _, rows = read_csv(os.path.join(self.dir, "weights.csv"))
        seen.append((state["global_step"], int(rows[-1][0]) if rows else None))
        original(self, state)

    monkeypatch.setattr(RunWriter, "save_checkpoint", spy)
    assert train_cli.main(["lunar", "--total-steps", "3000", "--checkpoint-every", "1000",
                           "--out", str(tmp_path / "run"), "--quiet"]) == 0
    assert len(seen) >= 3
    assert all(step == last_row for step, last_row in seen), seen


def test_ctrl_c_writes_a_checkpoint_and_says_how_to_resume(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "dylam_np.train", "lunar", "--total-steps",
                             "2000000", "--out", str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        while time.time() < deadline:  # wait for the first progress line
            line = proc.stdout.readline()
            if line.startswith("step"):
                break
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "--resume" in err
    state = load_state(out / "checkpoint.npz")
    _, rows = read_csv(out / "weights.csv")
    assert int(rows[-1][0]) == int(state["global_step"]) > 0


TOY = ["--env", "tests.toy_envs:ToyVec-v0", "--total-steps", "600"]


@pytest.mark.parametrize("argv, message", [
    (["--env", "NoSuchEnv-v9"], "unknown environment 'NoSuchEnv-v9'"),
    (["--env", "no_such_module:Thing-v0"], "unknown environment 'no_such_module:Thing-v0'"),
    (["lunar", "--weighting", "static", "--weights", "0.5,0.5"],
     "--weights gives 2 weights but 'dylam/LunarLanderStrat-v0' has 10 reward components"),
    (TOY + ["--weighting", "static", "--weights", "0.5,nan"], "--weights: weights must be finite, got [0.5, nan]"),
    (TOY + ["--weighting", "static", "--weights", "0.5,x"], "comma-separated numbers, got '0.5,x'"),
    (TOY + ["--weighting", "static"], "--weighting static needs --weights"),
    (TOY + ["--ranges=0-1,0:1"], "each range must be lo:hi, got '0-1'"),
    (TOY + ["--ranges=1:0,-1:0"], "error: --ranges: component 0: r_max (0.0) must be greater than r_min (1.0)"),
    (TOY + ["--ranges", "auto", "--weighting", "scalar"],
     "--ranges auto is only used with --weighting " + ", ".join(
         sorted(n for n, m in METHODS.items() if m.auto_ranges))),
    (TOY + ["--floor", "0.6"], "error: --floor: floor must be in [0, 1/N) = [0, 0.5), got 0.6"),
    (TOY + ["--floor", "0.1", "--weighting", "scalar"],
     "--floor is only used with --weighting " + ", ".join(
         sorted(n for n, m in METHODS.items() if "floor" in m.options))),
    (TOY + ["--ranges=0:1"], "--ranges gives 1 ranges but 'tests.toy_envs:ToyVec-v0' has a "
                             "reward vector of length 2"),
    (["lunar", "--total-steps", "0"], "expected a positive integer up to 2**62, got '0'"),
    (["lunar", "--total-steps", "-5"], "expected a positive integer up to 2**62, got '-5'"),
    (["lunar", "--num-envs", "0"], "expected a positive integer up to 2**62, got '0'"),
    (["lunar", "--tau", "1.0"], "error: --tau: tau must be in [0, 1), got 1.0"),
    (TOY + ["--ranges=nan:1,0:1"], "error: --ranges: r_min must be finite"),
    (TOY + ["--ranges", "-1:0,", "0:1"], "--ranges '-1:0,' is followed by '0:1' as a word of its "
                                         "own: quote the value or remove the space"),
    (TOY + ["--ranges=-1:0", ",0:1"], "--ranges '-1:0' is followed by ',0:1' as a word of its "
                                      "own: quote the value or remove the space"),
    (TOY + ["--ranges=0:1,", "-1:0"], "--ranges '0:1,' is followed by '-1:0' as a word"),
    (TOY + ["--set", "hidden=8,", "8"], "--set 'hidden=8,' is followed by '8' as a word"),
    (TOY + ["--ranges=-1:0,0:1", "--ranges=-2:0,0:1"],
     "--ranges is given twice (again as '--ranges=-2:0,0:1'); give it once"),
    (TOY + ["--seed", "1", "--seed", "2"], "--seed is given twice (again as '--seed 2'); give it "
                                           "once"),
    (TOY + ["--env", "tests.toy_envs:ToyOne-v0"], "--env is given twice"),
    (TOY + ["--total-steps", "700"], "--total-steps is given twice"),
    (TOY + ["--tot", "700"], "--total-steps is given twice (again as '--tot 700')"),
    (["lunar", "--weighting", "dylam", "--weighting", "scalar"], "--weighting is given twice"),
    (["--env", "CartPole-v1"], "returns a scalar reward"),
    ([], "name a preset"),
    (TOY + ["--set", "lr"], "--set expects KEY=VALUE, got 'lr'"),
    (TOY + ["--set", "nope=1"], "PPOConfig has no field 'nope'; valid: adam_eps, adv_norm,"),
    (TOY + ["--set", "learning_rate=fast"], "--set learning_rate: expected a finite number, got 'fast'"),
    (TOY + ["--set", "hidden=8,0"], "expected comma-separated positive integers, got '8,0'"),
    (TOY + ["--set", "clip_vloss=maybe"], "--set clip_vloss: expected true or false"),
    (TOY + ["--set", "adv_norm=both"], "adv_norm must be one of"),
    (["soccer", "--set", "gamma=2"], "gamma must be in [0, 1], got 2.0"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(argv, message, tmp_path, capsys):
    out = tmp_path / "never"
    assert train_cli.main(argv + ["--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_resume_without_checkpoint_exits_2(tmp_path, capsys):
    assert train_cli.main(["--resume", str(tmp_path)]) == 2
    assert f"--resume '{tmp_path}': no checkpoint.npz" in capsys.readouterr().err


def test_bad_input_from_the_real_command_line(tmp_path):
    proc = run_cli("lunar", "--weights", "1,2", "--weighting", "static", "--out", str(tmp_path / "x"))
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr
    assert not (tmp_path / "x").exists()


def test_negative_ranges_parse_and_module_form_trains(tmp_path):
    out = str(tmp_path / "toy")
    _train(TOY + ["--ranges=-1:0,-1.5:-0.5", "--out", out])
    import json
    with open(os.path.join(out, "config.json")) as f:
        config = json.load(f)
    assert config["ranges"] == [[-1.0, -1.5], [0.0, -0.5]] and config["algo"] == "ppo"


def test_set_reaches_the_saved_config_and_the_networks(tmp_path, capsys):
    out = str(tmp_path / "toy")
    _train(TOY + ["--set", "hidden=5,3", "--set", "learning_rate=1e-3", "--set",
                  "clip_vloss=false", "--out", out])
    import json
    with open(os.path.join(out, "config.json")) as f:
        algo = json.load(f)["algo_config"]
    assert algo["hidden"] == [5, 3] and algo["learning_rate"] == 1e-3
    assert algo["clip_vloss"] is False
    actor = load_state(os.path.join(out, "checkpoint.npz"))["actor"]
    assert [actor[f"{i}.W"].shape for i in range(3)] == [(3, 5), (5, 3), (3, 2)]
    assert train_cli.main(["--resume", out, "--set", "hidden=4,4"]) == 2
    assert "--set cannot change a saved run" in capsys.readouterr().err


def test_ddpg_progress_shows_updates_per_second(tmp_path, capsys):
    argv = ["--env", "tests.toy_envs:ToyCont-v0", "--total-steps", "400", "--set",
            "learning_starts=100", "--set", "batch_size=32", "--out", str(tmp_path / "c")]
    assert train_cli.main(argv) == 0
    line = [x for x in capsys.readouterr().out.splitlines() if x.startswith("step ")][-1]
    assert " steps/s | " in line and " updates/s | " in line, line
    assert train_cli.main(TOY + ["--out", str(tmp_path / "p")]) == 0  # PPO: no update count
    line = [x for x in capsys.readouterr().out.splitlines() if x.startswith("step ")][-1]
    assert " steps/s | " in line and "updates/s" not in line, line


def test_soccer_table2_preset_is_table_2(tmp_path):
    from dylam_np.core.ddpg import table2_preset
    config = cli.resolve_config(options.train_parser().parse_args(
        ["soccer-table2", "--out", str(tmp_path / "t2")]))
    assert config["algo_config"] == table2_preset().to_dict()
    assert (config["tau"], config["queue_len"], config["algo"]) == (0.99999, 10, "ddpg")
    assert config["algo_config"]["critic_hidden"] == [512, 512, 1024, 512, 512]


def test_existing_run_is_not_overwritten(tmp_path, capsys):
    out = str(tmp_path / "toy")
    _train(TOY + ["--out", out])
    assert train_cli.main(TOY + ["--out", out]) == 2
    assert "already holds a run" in capsys.readouterr().err




# --------------------------------------------------------------------------- bad input that
# used to get through: each through the real command line


def test_an_unwritable_out_is_one_line_exit_2_and_writes_nothing():
    proc = run_cli("lunar", "--out", "/proc/forbidden/x")
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "cannot write the run directory '/proc/forbidden/x'" in proc.stderr
    assert not os.path.exists("/proc/forbidden")


def test_a_nan_reward_stops_with_one_line_keeps_the_checkpoint_and_resumes_once_fixed(tmp_path):
    out = str(tmp_path / "broken")
    argv = ["--env", "tests.toy_envs:ToyBroken-v0", "--total-steps", "3000",
            "--checkpoint-every", "200", "--quiet", "--out", out]
    proc = run_cli(*argv)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    err = proc.stderr
    assert "environment 'tests.toy_envs:ToyBroken-v0'" in err and "component 'cost'" in err
    # each of the 4 envs turns NaN at its 300th step: about 4 x 300 transitions in all
    nan_step = int(err.split(" at step ")[1].split(";")[0].replace(",", ""))
    assert 1000 < nan_step < 1300, err
    kept = load_state(os.path.join(out, "checkpoint.npz"))["global_step"]
    assert 0 < kept <= nan_step and f"the checkpoint at step {kept:,} is kept" in err
    _, rows = read_csv(os.path.join(out, "metrics.csv"))
    assert rows and all("nan" not in ",".join(r) for r in rows)  # flushed, and finite
    fixed = subprocess.run([sys.executable, "-m", "dylam_np.train", "--resume", out, "--quiet"],
                           cwd=ROOT, capture_output=True, text=True, timeout=120,
                           env=dict(os.environ, TOY_BROKEN_FIXED="1"))
    assert fixed.returncode == 0, fixed.stderr
    assert load_state(os.path.join(out, "checkpoint.npz"))["global_step"] >= 3000


def test_a_nan_reward_before_any_periodic_checkpoint_writes_one_at_its_step(tmp_path):
    """As at a broken contract: the NaN is refused before any update sees it, so the state at
    that step is sound; --resume continues from it once the environment is fixed."""
    out = str(tmp_path / "broken")
    proc = run_cli("--env", "tests.toy_envs:ToyBroken-v0", "--total-steps", "2048",
                   "--checkpoint-every", "1000000", "--quiet", "--out", out)
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1, proc.stderr
    nan_step = int(proc.stderr.split(" at step ")[1].split(";")[0].replace(",", ""))
    kept = int(load_state(os.path.join(out, "checkpoint.npz"))["global_step"])
    assert kept == nan_step and f"the checkpoint at step {kept:,} is kept" in proc.stderr
    fixed = subprocess.run([sys.executable, "-m", "dylam_np.train", "--resume", out, "--quiet"],
                           cwd=ROOT, capture_output=True, text=True, timeout=120,
                           env=dict(os.environ, TOY_BROKEN_FIXED="1"))
    assert fixed.returncode == 0, fixed.stderr


def test_a_run_in_which_no_episode_ends_warns_in_one_line(tmp_path):
    proc = run_cli("--env", "tests.eval_envs:NeverEnd-v0", "--total-steps", "600", "--quiet",
                   "--out", str(tmp_path / "x"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("python -m dylam_np.train: warning: no episode ended in the "
                                  ), proc.stderr
    assert "never returned terminated or truncated" in proc.stderr


def test_minibatches_of_fewer_than_two_samples_are_bad_input(tmp_path):
    proc = run_cli("lunar", "--set", "num_minibatches=100000", "--out", str(tmp_path / "x"))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "num_minibatches=100000 splits a rollout of 512 transitions" in proc.stderr
    assert "use at most 256" in proc.stderr and not (tmp_path / "x").exists()


def test_a_nan_loss_stops_the_run_naming_the_loss_and_the_step(tmp_path):
    proc = run_cli(*TOY, "--set", "learning_rate=1e30", "--quiet", "--out", str(tmp_path / "x"))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "training diverged: the value_loss is nan at step " in proc.stderr


def test_an_exploding_finite_loss_gets_a_warning_line(tmp_path):
    proc = run_cli("lunar", "--set", "learning_rate=1e9", "--total-steps", "1100", "--quiet",
                   "--out", str(tmp_path / "x"))
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if line.startswith("warning: ")]
    assert any(line.startswith("warning: value_loss is ") for line in warnings), proc.stderr
    assert len(warnings) == len(set(w.split(" is ")[0] for w in warnings))  # once per loss


def test_ranges_auto_estimates_from_the_first_episodes_and_logs_ranges_csv(tmp_path):
    out = str(tmp_path / "auto")
    _train(["--env", "tests.toy_envs:ToyVec-v0", "--total-steps", "4000", "--ranges", "auto",
            "--out", out])
    import json
    with open(os.path.join(out, "config.json")) as f:
        assert json.load(f)["ranges"] == "auto"
    header, rows = read_csv(os.path.join(out, "ranges.csv"))
    assert header == ["step", "rmin_progress", "rmin_cost", "rmax_progress", "rmax_cost"]
    _, episodes = read_csv(os.path.join(out, "metrics.csv"))
    returns = np.array([[float(r[2]), float(r[3])] for r in episodes])
    assert len(returns) > 100 and rows
    # R_min: the mean of the first 100 episodes, in the order they reached the queue
    np.testing.assert_allclose([float(x) for x in rows[0][1:3]], returns[:100].mean(axis=0),
                               rtol=1e-12)
    first_step = int(rows[0][0])
    _, weights = read_csv(os.path.join(out, "weights.csv"))
    before = [w for w in weights if int(w[0]) < first_step]
    assert before and all(w[1:] == ["0.5", "0.5"] for w in before)  # uniform until then
    assert any(w[1:] != ["0.5", "0.5"] for w in weights if int(w[0]) > first_step)


def test_an_mo_gymnasium_environment_trains_with_auto_ranges(tmp_path):
    """A vector-reward environment written by another project (MO-Gymnasium's Lunar Lander,
    four components, no declared ranges) trains through the real command line."""
    pytest.importorskip("mo_gymnasium")
    out = str(tmp_path / "mo")
    proc = run_cli("--env", "mo_gymnasium:mo-lunar-lander-v3", "--ranges", "auto",
                   "--total-steps", "1500", "--quiet", "--out", out)
    assert proc.returncode == 0, proc.stderr
    header, rows = read_csv(os.path.join(out, "metrics.csv"))
    assert header[2:6] == ["return_r0", "return_r1", "return_r2", "return_r3"] and rows
    # MO-Gymnasium passes Lunar Lander's own reward as info["original_reward"]: the return
    # of the figures, the progress line and best.npz is then the task's, not the components' sum
    from dylam_np.runs.smoothing import episode_return
    from dylam_np.runs.run_dir import load_csv
    m = load_csv(os.path.join(out, "metrics.csv"))
    assert np.all(np.isfinite(m["original_return"]))
    np.testing.assert_array_equal(episode_return(m), m["original_return"])
    assert os.path.isfile(os.path.join(out, "ranges.csv"))


def test_a_missing_optional_environment_package_names_the_install_command(tmp_path):
    code = ("import sys; sys.modules['mo_gymnasium'] = None; "  # as if it were not installed
            "from dylam_np.train import main; sys.exit(main(sys.argv[1:]))")
    proc = subprocess.run([sys.executable, "-c", code, "--env", "mo_gymnasium:mo-lunar-lander-v3",
                           "--out", str(tmp_path / "x")], cwd=ROOT, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "install it with: pip install -r requirements-mo.txt" in proc.stderr


def test_lunar_is_the_study_configuration_and_lunar_thesis_the_thesis(tmp_path):
    parse = lambda *argv: cli.resolve_config(options.train_parser().parse_args(  # noqa: E731
        [*argv, "--out", str(tmp_path / "x")]))
    main, thesis = parse("lunar"), parse("lunar-thesis")
    assert (main["floor"], main["algo_config"]["adv_norm"], main["tau"]) == (0.02, "component", 0.0)
    assert (thesis["floor"], thesis["algo_config"]["adv_norm"], thesis["tau"]) == (0.0, "weighted", 0.995)
    for key in ("env", "queue_len", "ranges", "total_steps"):
        assert main[key] == thesis[key], key
    # the levers are DyLam's: static weights and plain PPO run the thesis's configuration
    scalar = parse("lunar", "--weighting", "scalar")
    assert (scalar["floor"], scalar["algo_config"]["adv_norm"]) == (0.0, "weighted")
    assert parse("lunar", "--adv-norm", "weighted")["algo_config"]["adv_norm"] == "weighted"
    assert parse("lunar", "--floor", "0")["floor"] == 0.0
    assert parse("lunar", "--tau", "0.995")["tau"] == 0.995
