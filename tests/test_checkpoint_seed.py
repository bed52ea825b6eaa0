"""A checkpoint says whose it is: PPO's, as DDPG's, stores its seed (``counters/seed``), and
``--resume`` and ``evaluate`` refuse another run's checkpoint (or best.npz) in one line, even
when its shapes fit; a PPO checkpoint written before it stored its seed still loads."""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from dylam_np.core.state_dicts import check_seed
from tests.test_ppo import make_agent

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = dict(os.environ, MPLBACKEND="Agg")


def cli(entry, *argv):
    return subprocess.run([sys.executable, "-m", f"dylam_np.{entry}", *argv], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=300)


def test_a_ppo_checkpoint_holds_its_seed_and_another_seeds_is_refused():
    state = make_agent(seed=1).state_dict()
    assert state["counters"] == {"seed": 1}
    other = make_agent(seed=2)
    before = [p.copy() for p in other.actor.state_dict().values()]
    with pytest.raises(ValueError, match=r"^counters/seed is 1, this agent's is 2: the "
                                         r"checkpoint of another run$"):
        other.load_state_dict(state)
    assert all(np.array_equal(a, b) for a, b in zip(before, other.actor.state_dict().values()))
    make_agent(seed=1).load_state_dict(state)


def test_a_ppo_checkpoint_without_its_seed_still_loads():
    state = make_agent(seed=1).state_dict()
    del state["counters"]  # as PPO wrote them before
    make_agent(seed=2).load_state_dict(state)  # nothing tells whose it is: accepted


@pytest.mark.parametrize("counters, error", [
    ({"seed": 10 ** 30}, None), ({"seed": np.array(5)}, "is 5, this agent's is"),
    ({}, None), ({"seed": True}, "expected an integer >= 0"), ({"seed": "1"}, "expected an"),
    ({"seed": -1}, "expected an integer >= 0"), ([1], "is a list, expected a dict")])
def test_check_seed(counters, error):
    if error is None:
        check_seed(counters, "counters", 10 ** 30)
    else:
        with pytest.raises(ValueError, match=error):
            check_seed(counters, "counters", 10 ** 30)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two PPO Lunar Lander runs of seeds 1 and 2, with best.npz (12,000 steps each)."""
    top = tmp_path_factory.mktemp("seeds")
    for seed in (1, 2):
        proc = cli("train", "lunar", "--total-steps", "12000", "--checkpoint-every", "4096",
                   "--seed", str(seed), "--quiet", "--out", str(top / f"s{seed}"))
        assert proc.returncode == 0, proc.stderr
    return top


def swapped(runs, tmp_path, name):
    """Run 1 with run 2's ``name`` in place of its own."""
    run = tmp_path / "run"
    shutil.copytree(runs / "s1", run)
    shutil.copy(runs / "s2" / name, run / name)
    return run


def files(path):
    return {n: (path / n).read_bytes() for n in sorted(os.listdir(path))}


@pytest.mark.parametrize("entry, name, extra", [
    ("train", "checkpoint.npz", ["--total-steps", "14000"]),
    ("evaluate", "checkpoint.npz", ["--episodes", "1"]),
    ("evaluate", "best.npz", ["--episodes", "1", "--checkpoint", "best"])])
def test_another_runs_checkpoint_is_refused_in_one_line(runs, tmp_path, entry, name, extra):
    run = swapped(runs, tmp_path, name)
    before = files(run)
    argv = ["--resume", str(run), "--quiet"] if entry == "train" else [str(run)]
    proc = cli(entry, *argv, *extra)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert "counters/seed is 2" in proc.stderr and "another run" in proc.stderr
    assert files(run) == before


def test_a_ppo_checkpoint_without_its_seed_resumes_and_evaluates(runs, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(runs / "s1", run)
    state = dict(np.load(run / "checkpoint.npz"))
    del state["json:counters/seed"]
    np.savez(run / "checkpoint.npz", **state)
    proc = cli("train", "--resume", str(run), "--total-steps", "14000", "--quiet")
    assert proc.returncode == 0, proc.stderr
    proc = cli("evaluate", str(run), "--episodes", "1", "--policy", "greedy")
    assert proc.returncode == 0, proc.stderr
