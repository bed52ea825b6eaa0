"""A NaN policy is one line in ``evaluate`` (and ``run_summary --evaluate``), for PPO and
DDPG: NaN or infinite actor weights are refused before any episode (exit 2, as any damaged
checkpoint), and a policy whose output turns NaN mid-episode from finite weights stops the
evaluation (exit 1); nothing is written either way."""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from dylam_np.core.distributions import NonFiniteLogits
from dylam_np.core.ppo import PPO
from dylam_np.experiments import summaries
from dylam_np.runs import evaluate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRAIN = {"ppo": ["lunar", "--total-steps", "12000", "--checkpoint-every", "4096"],
         "ddpg": ["soccer", "--total-steps", "2000", "--set", "learning_starts=200",
                  "--set", "batch_size=64"]}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    top = tmp_path_factory.mktemp("nan")
    for algo, argv in TRAIN.items():
        subprocess.run([sys.executable, "-m", "dylam_np.train", *argv, "--quiet", "--out",
                        str(top / algo)], cwd=ROOT, check=True, timeout=300,
                       env=dict(os.environ, MPLBACKEND="Agg"))
    return top


def copy(runs, algo, tmp_path, scale=None):
    """The run, its actor's weights times ``scale`` (or, None, NaN in one array)."""
    d = tmp_path / algo
    shutil.copytree(runs / algo, d)
    path = d / "checkpoint.npz"
    state = dict(np.load(path))
    for key in [k for k in state if k.startswith("actor/") and k.endswith(".W")]:
        if scale is None:
            state[key] = np.where(np.arange(state[key].size).reshape(state[key].shape) == 0,
                                  np.nan, state[key]).astype(state[key].dtype)
            break
        state[key] = (state[key] * scale).astype(state[key].dtype)
    np.savez(path, **state)
    return str(d)


def listing(d):
    return sorted(os.listdir(d))


@pytest.mark.parametrize("algo", ["ppo", "ddpg"])
def test_nan_weights_are_refused_before_any_episode(runs, tmp_path, capsys, algo):
    d = copy(runs, algo, tmp_path)
    before = listing(d)
    assert evaluate.main([d, "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert err == (f"python -m dylam_np.evaluate: error: {d}/checkpoint.npz: actor/0.W holds "
                   "a NaN or infinite value: a diverged policy, which cannot be evaluated\n")
    assert listing(d) == before


def test_a_ddpg_action_that_overflows_mid_episode_stops_in_one_line(runs, tmp_path, capsys):
    d = copy(runs, "ddpg", tmp_path, scale=1e20)  # finite weights, an overflowing action
    assert evaluate.main([d, "--episodes", "2"]) == 1
    err = capsys.readouterr().err
    assert err == ("python -m dylam_np.evaluate: error: the policy's action is NaN or infinite "
                   "in episode 1 (seed 10000); nothing written\n")


def test_ppo_logits_that_turn_nan_mid_episode_stop_in_one_line(runs, capsys, monkeypatch):
    def act(self, obs, greedy=False):
        raise NonFiniteLogits("logits contain NaN or inf")
    monkeypatch.setattr(PPO, "act", act)
    assert evaluate.main([str(runs / "ppo"), "--episodes", "1", "--seed", "3"]) == 1
    assert capsys.readouterr().err == (
        "python -m dylam_np.evaluate: error: the policy's logits are NaN or infinite in "
        "episode 1 (seed 3); nothing written\n")


def test_run_summary_evaluate_of_a_nan_policy_writes_nothing(runs, tmp_path, capsys,
                                                           monkeypatch):
    monkeypatch.setattr(PPO, "act", lambda self, obs, greedy=False: np.array([np.nan]))
    out = tmp_path / "sum"
    assert summaries.main(["--out", str(out), "--evaluate", "1", str(runs / "ppo")]) == 1
    assert capsys.readouterr().err == (
        "python -m dylam_np.run_summary: error: --evaluate: the policy's logits are NaN or "
        "infinite in episode 1 (seed 10000); nothing written\n")
    assert not out.exists() or os.listdir(out) == []
