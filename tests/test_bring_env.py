"""Bringing an environment of one's own (issue 32 item 3): ``--ranges -1:0,...`` without
``=``, an unknown id, a missing optional dependency, each component's mean in ``evaluate``."""
import os
import subprocess
import sys

import numpy as np
import pytest

import tests.broken_envs  # noqa: F401  (registers the broken envs)
from dylam_np.runs import evaluate, options, run_config
from dylam_np.runs.options import join_negative_values
from dylam_np.runs.train import main as train_main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOY = ["--env", "tests.toy_envs:ToyVec-v0"]


def refused(argv, capsys):
    assert train_main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("python -m dylam_np.train: error: "), err
    return err.strip().removeprefix("python -m dylam_np.train: error: ")


def test_ranges_that_start_with_a_minus_need_no_equals_sign(tmp_path):
    args = options.train_parser().parse_args(TOY + ["--ranges", "-1:0,0:1", "--out",
                                                    str(tmp_path / "x")])
    assert args.ranges == "-1:0,0:1"
    config = run_config.resolve_config(args)
    assert config["ranges"] == [[-1.0, 0.0], [0.0, 1.0]]
    for value in ("-.5:0,0:1", "-1e-3:0,0:1"):
        assert options.train_parser().parse_args(TOY + ["--ranges", value]).ranges == value


def test_a_negative_weight_reaches_the_weights_check(capsys, tmp_path):
    err = refused(TOY + ["--weighting", "static", "--weights", "-1,2", "--out",
                         str(tmp_path / "x")], capsys)
    assert err.startswith("--weights: weights must be >= 0"), err


def test_an_option_after_ranges_is_still_an_option(capsys):
    assert refused(TOY + ["--ranges", "--quiet"], capsys) == \
        "argument --ranges: expected one argument"


def test_join_negative_values_leaves_everything_else_alone():
    opts = ("--ranges",)
    assert join_negative_values(["--ranges", "-1:0"], opts) == ["--ranges=-1:0"]
    assert join_negative_values(["--ranges", "-x"], opts) == ["--ranges", "-x"]
    assert join_negative_values(["--seed", "-1"], opts) == ["--seed", "-1"]
    assert join_negative_values(["--", "--ranges", "-1:0"], opts) == ["--", "--ranges", "-1:0"]
    assert join_negative_values(["--ranges"], opts) == ["--ranges"]


def test_the_subprocess_command_line_takes_ranges_without_equals(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "dylam_np.train", *TOY, "--ranges", "-1:0,0:1",
                           "--dry-run", "--out", str(tmp_path / "x")], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("env_id", ["NoSuchEnv-v9", "dylam/NoSuch-v0", "nosuchspace/X-v0"])
def test_an_unknown_id_names_the_namespaces_and_the_module_form(env_id, capsys, tmp_path):
    err = refused(["--env", env_id, "--out", str(tmp_path / "x")], capsys)
    assert err.startswith(f"unknown environment {env_id!r}: ")
    assert "registered namespaces: dylam, " in err and "the module: form" in err
    assert "--env my_package:MyEnv-v0" in err
    assert not (tmp_path / "x").exists()


def test_an_mo_gymnasium_id_without_its_module_is_pointed_to_it(tmp_path):
    pytest.importorskip("mo_gymnasium")  # a fresh process: this one may have imported it
    proc = subprocess.run([sys.executable, "-m", "dylam_np.train", "--env",
                           "resource-gathering-v0", "--out", str(tmp_path / "x")], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    err = proc.stderr.strip().removeprefix("python -m dylam_np.train: error: ")
    assert err == ("unknown environment 'resource-gathering-v0': it is registered by "
                   "mo_gymnasium, which registers its ids when imported: --env "
                   "mo_gymnasium:resource-gathering-v0")


def test_a_module_that_does_not_exist_is_unknown(capsys, tmp_path):
    err = refused(["--env", "tests.nosuch:X-v0", "--out", str(tmp_path / "x")], capsys)
    assert err.startswith("unknown environment 'tests.nosuch:X-v0': there is no module "
                          "'tests.nosuch' to import")


def test_a_missing_dependency_is_named_with_its_install_command(capsys, tmp_path):
    env = "tests.broken_envs:NeedsPackage-v0"
    err = refused(["--env", env, "--out", str(tmp_path / "x")], capsys)
    assert err.startswith(f"environment {env!r} needs the module 'no_such_simulator_pkg', "
                          "which is not installed")
    assert err.endswith("install it with: pip install no_such_simulator_pkg")
    assert "unknown" not in err
    env = "tests.broken_envs:NeedsBox2D-v0"  # Gymnasium's DependencyNotInstalled
    err = refused(["--env", env, "--out", str(tmp_path / "x")], capsys)
    assert err.startswith(f"environment {env!r} needs an optional dependency that is not "
                          'installed: Box2D is not installed') and "gymnasium[box2d]" in err


def test_minecart_without_scipy_names_scipy():
    pytest.importorskip("mo_gymnasium")
    code = ("import sys; sys.modules['scipy'] = None; "  # as if it were not installed
            "from dylam_np.train import main; sys.exit(main(sys.argv[1:]))")
    proc = subprocess.run([sys.executable, "-c", code, "--env", "mo_gymnasium:minecart-v0",
                           "--dry-run"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "needs the module 'scipy" in proc.stderr and "install it with: pip install scipy" \
        in proc.stderr and "unknown environment" not in proc.stderr


def test_evaluate_prints_each_components_mean_return(tmp_path, capsys):
    out = str(tmp_path / "toy")
    assert train_main(TOY + ["--total-steps", "600", "--quiet", "--out", out]) == 0
    capsys.readouterr()
    result = evaluate.evaluate(out, episodes=4, seed=3)
    means = result["component_means"]
    assert list(means) == ["progress", "cost"]
    # ToyWalk's original reward is the sum of its components: the means add up to the return
    assert sum(means.values()) == pytest.approx(result["mean_return"])
    assert evaluate.main([out, "--episodes", "4", "--seed", "3", "--policy", "greedy"]) == 0
    printed = capsys.readouterr().out
    assert (f"each component's mean return: progress {means['progress']:.3g}, cost "
            f"{means['cost']:.3g}") in printed


def test_evaluate_stops_in_one_line_when_the_env_breaks(tmp_path, capsys):
    out = str(tmp_path / "raises")
    assert train_main(["--env", "tests.broken_envs:Raises-v0", "--total-steps", "600",
                       "--quiet", "--out", out]) == 0  # 600 steps over 4 envs: not yet broken
    capsys.readouterr()
    assert evaluate.main([out, "--episodes", "400", "--policy", "greedy"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("python -m dylam_np.evaluate: error: environment "
                          "'tests.broken_envs:Raises-v0' failed at the environment's step 700")
    assert np.isfinite(evaluate.evaluate(out, episodes=2)["mean_return"])
