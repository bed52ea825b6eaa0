"""evaluate and run_summary --evaluate on an environment that breaks after training: a NaN
reward or a raising step is one line, exit code 1, nothing written; an episode that never
ends is cut at --max-steps; facts.json is valid JSON."""
import json
import os
import shutil

import pytest

import tests.eval_envs  # noqa: F401
from dylam_np.experiments import summaries
from dylam_np.runs import evaluate
from tests.test_train import TOY, _train


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("eval") / "toy")
    _train(TOY + ["--out", out])
    return out


def _as(trained, tmp_path, env):
    """A copy of the trained run whose config names ``env`` (same spaces)."""
    d = str(tmp_path / "run__1")
    shutil.copytree(trained, d)
    path = os.path.join(d, "config.json")
    with open(path) as f:
        config = json.load(f)
    config["env"] = f"tests.eval_envs:{env}"
    with open(path, "w") as f:
        json.dump(config, f)
    return d


def test_a_nan_reward_mid_episode_is_one_line_exit_1(trained, tmp_path, capsys):
    d = _as(trained, tmp_path, "NaNSoon-v0")
    assert evaluate.main([d, "--episodes", "3"]) == 1
    captured = capsys.readouterr()
    assert "nan" not in captured.out
    err = captured.err.strip()
    assert len(err.splitlines()) == 1, err
    assert "reward[1] (cost)" in err and "not a finite number" in err, err
    assert "at the environment's step 5" in err and err.endswith("nothing written"), err
    out = str(tmp_path / "summary")
    assert summaries.main([d, "--out", out, "--window", "5", "--evaluate", "3"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "reward[1] (cost)" in err, err
    assert not os.path.exists(os.path.join(out, "run__1"))


def test_run_summary_evaluate_of_a_raising_step_is_evaluates_one_line(trained, tmp_path,
                                                                       capsys):
    d = _as(trained, tmp_path, "RaiseSoon-v0")
    assert evaluate.main([d, "--episodes", "3"]) == 1
    line = capsys.readouterr().err.strip()
    assert "its step raised RuntimeError: the simulator lost its state" in line, line
    out = str(tmp_path / "summary")
    assert summaries.main([d, "--out", out, "--window", "5", "--evaluate", "3"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.split("error: --evaluate: ")[1] == line.split("error: ")[1], (err, line)
    assert not os.path.exists(os.path.join(out, "run__1"))


def test_an_episode_that_never_ends_is_cut_at_max_steps(trained, tmp_path, capsys):
    d = _as(trained, tmp_path, "NeverEnd-v0")
    assert evaluate.main([d, "--episodes", "2", "--policy", "greedy", "--max-steps",
                          "50"]) == 0
    out = capsys.readouterr().out
    assert "2 of them cut at --max-steps 50 (still running)" in out, out
    result = evaluate.evaluate(d, 1, max_steps=40)
    assert (result["cut"], result["max_steps"]) == (1, 40)
    assert evaluate.MAX_STEPS == 10_000


def test_facts_json_without_a_success_flag_is_valid_json(trained, tmp_path, capsys):
    d = _as(trained, tmp_path, "ToyVec-v0").replace("eval_envs", "toy_envs")
    out = str(tmp_path / "summary")
    assert summaries.main([d, "--out", out, "--window", "5", "--evaluate", "2"]) == 0
    with open(os.path.join(out, "run__1", "facts.json")) as f:
        text = f.read()
    assert "NaN" not in text and "Infinity" not in text
    facts = json.loads(text)
    assert facts["evaluation"]["greedy"]["success_rate"] is None
