"""The reward contract (``dylam_np/runs/env_contract.py``): checked before anything is
written, and at every step of a run, through the real command line, on the broken
environments of ``tests/broken_envs.py``."""
import os
import subprocess
import sys

import numpy as np
import pytest

from dylam_np.runs.env_contract import (ContractError, check_declared, check_done,
                                        check_finite, check_flag, check_obs, check_reset,
                                        check_reward, check_step)
from tests.broken_envs import BROKEN_DECLARED, BROKEN_STEPS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROG = "python -m dylam_np.train: error: "


def train(*argv, timeout=180):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "dylam_np.train", *argv], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


def one_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(PROG) and "Traceback" not in err, err
    return lines[0]


# ----------------------------------------------------------------------------- the checks

class Declares:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def test_a_float_where_a_vector_is_declared_is_refused_not_broadcast():
    with pytest.raises(ContractError, match="reward: must be a 1-D vector of 2"):
        check_reward(0.5, 2)
    with pytest.raises(ContractError, match="reward"):
        check_reward(np.array([0.5]), 2)  # one entry would broadcast into both
    with pytest.raises(ContractError, match="reward"):
        check_reward(np.zeros((2, 1)), 2)
    with pytest.raises(ContractError, match="reward"):
        check_reward(np.array(["a", "b"]), 2)
    with pytest.raises(ContractError, match="reward"):
        check_reward(np.array([True, False]), 2)
    check_reward(np.array([1, 2]), 2)  # integers are numbers
    check_reward([0.1, 0.2], 2)
    check_reward(np.float32(1.0), None)  # a scalar env's reward
    with pytest.raises(ContractError, match="must be a number"):
        check_reward(np.zeros(2), None)


def test_the_success_flag_is_a_number_or_a_bool():
    for ok in (True, np.bool_(False), 1, 0.0, np.float32(1), np.array(True)):
        check_flag({"landed": ok}, "landed")
    check_flag({}, "landed")
    for bad in ("yes", None, [1], np.zeros(2), 7, -1, 0.5, float("nan"), np.inf):
        with pytest.raises(ContractError, match=r'info\["landed"\]'):
            check_flag({"landed": bad}, "landed")


def test_soccers_goal_flag_may_be_minus_one_a_goal_conceded():
    for ok in (-1, 0, 1, True):
        check_flag({"goal": ok}, "goal")
    for bad in (2, -2, 0.5, float("nan")):
        with pytest.raises(ContractError, match=r'info\["goal"\]: .* -1, 0 or 1'):
            check_flag({"goal": bad}, "goal")
    with pytest.raises(ContractError):
        check_flag({"landed": -1}, "landed")


def test_terminated_and_truncated_are_bools_or_0_or_1():
    for ok in (True, False, np.bool_(True), 0, 1, np.int64(1), np.array(False)):
        check_done(ok, "terminated")
    for bad in ("no", "", None, 2, 0.0, 1.0, np.array([True]), [False]):
        with pytest.raises(ContractError, match="terminated: must be a bool"):
            check_done(bad, "terminated")
    import gymnasium as gym
    space = gym.spaces.Box(-1, 1, (3,))
    with pytest.raises(ContractError, match="truncated"):
        check_step(space, 2, (np.zeros(3), np.zeros(2), False, None, {}), None)


def test_a_reset_is_a_pair_of_an_observation_and_a_dict():
    import gymnasium as gym
    space = gym.spaces.Box(-1, 1, (3,))
    obs = np.zeros(3, np.float32)
    assert check_reset((obs, {}), space)[0] is obs
    for bad, message in [(obs, "reset: must return \\(obs, info\\)"),
                         ((obs, {}, {}), "reset: must return"),
                         ((obs, None), "reset: its info must be a dict, got NoneType None")]:
        with pytest.raises(ContractError, match=message):
            check_reset(bad, space)


def test_a_non_finite_reward_or_observation_names_its_component():
    import gymnasium as gym
    check_finite(np.ones(2), ["progress", "cost"], "its first step")
    with pytest.raises(ContractError, match="reward: component 'cost' is nan at its first"):
        check_finite(np.array([0.0, np.nan]), ["progress", "cost"], "its first step")
    check_finite(np.array([1, 2]), ["a", "b"], "x")  # integers
    space = gym.spaces.Box(-np.inf, np.inf, (2,))
    with pytest.raises(ContractError, match="observation: entry 1 .* is inf"):
        check_obs(np.array([0.0, np.inf]), space)
    check_obs(np.array([1, 2]), space)


def test_contract_messages_are_one_line():
    with pytest.raises(ContractError) as e:
        check_declared(Declares(reward_dim=2, reward_ranges=np.array([["a", "b"], ["c", "d"]])))
    assert "\n" not in str(e.value)
    with pytest.raises(ContractError) as e:
        check_reward(np.arange(40.0).reshape(20, 2).tolist(), 2)
    assert "\n" not in str(e.value)


def test_an_observation_of_another_shape_is_refused():
    import gymnasium as gym
    space = gym.spaces.Box(-1, 1, (3,))
    check_obs(np.zeros(3, np.float32), space)
    with pytest.raises(ContractError, match="observation"):
        check_obs(np.zeros(4, np.float32), space)
    check_obs(2, gym.spaces.Discrete(4))
    with pytest.raises(ContractError, match="step"):
        check_step(space, 2, (np.zeros(3), np.zeros(2), False, False), None)


def test_what_an_env_declares():
    box = lambda *shape: __import__("gymnasium").spaces.Box(-1, 1, shape)  # noqa: E731
    got = check_declared(Declares(reward_space=box(2)))
    assert got == {"reward_dim": 2, "reward_names": ["r0", "r1"], "reward_ranges": None}
    assert check_declared(Declares())["reward_dim"] is None
    for kw, field in [(dict(reward_space=box(2, 1)), "reward_space"),
                      (dict(reward_space=box(2), reward_dim=3), "reward_dim"),
                      (dict(reward_dim=True), "reward_dim"),
                      (dict(reward_dim=2, reward_names="ab"), "reward_names"),
                      (dict(reward_dim=2, reward_names=("a", 3)), "reward_names"),
                      (dict(reward_dim=2, reward_names=("a b", "c")), "reward_names"),
                      (dict(reward_dim=2, reward_names=("a", "c,d")), "reward_names"),
                      (dict(reward_dim=2, reward_names=('a"b', "c")), "reward_names"),
                      (dict(reward_dim=2, reward_names=("a", "c\nd")), "reward_names"),
                      (dict(reward_dim=2, reward_names=("../x", "y")), "reward_names"),
                      (dict(reward_dim=2, reward_ranges=[["a", 1], [0, 1]]), "reward_ranges"),
                      (dict(reward_dim=2, reward_ranges=[[0, 0], [0, 1]]), "reward_ranges"),
                      (dict(reward_ranges=[[0, 1]]), "reward_ranges")]:
        with pytest.raises(ContractError, match=field):
            check_declared(Declares(**kw))


# ------------------------------------------------------------- through the command line

DECLARED_FIELD = {"RangesRows-v0": "reward_ranges: has shape (3, 2)",
                  "Ranges1D-v0": "reward_ranges: has shape (2,)",
                  "RangesInverted-v0": "reward_ranges: row 1",
                  "RangesNaN-v0": "reward_ranges: must be finite",
                  "NamesFew-v0": "reward_names: has 1 names",
                  "NamesRepeated-v0": "reward_names: 'progress' given twice",
                  "NamesEmpty-v0": "reward_names: '' is not a non-empty string",
                  "RewardSpace2D-v0": "reward_space: must be 1-D",
                  "FloatReward-v0": "at its first step: reward: must be a 1-D vector of 2",
                  "StrFlag-v0": 'at its first step: info["landed"]',
                  "RaisesFirst-v0": "failed its first reset and step: RuntimeError",
                  "NamesNotColumns-v0": "reward_names: 'prog ress' is not a name of letters",
                  "RangesStrings-v0": "reward_ranges: must be numbers of shape (2, 2), got an "
                                      "array of shape (2, 2) and dtype <U1",
                  "NaNReward-v0": "at its first step: reward: component 'cost' is nan",
                  "NaNObs-v0": "at its first step: observation: entry 0 (flat index) is nan; "
                               "an observation must be finite numbers",
                  "FlagSeven-v0": 'at its first step: info["landed"]: the success flag must be '
                                  "a bool, 0 or 1, got int 7",
                  "TermString-v0": "at its first step: terminated: must be a bool (or the "
                                   "integer 0 or 1), got str 'no'",
                  "SysExitFirst-v0": "failed its first reset and step: SystemExit: 3",
                  "GenExitFirst-v0": "failed its first reset and step: GeneratorExit: gen",
                  "ResetNoInfo-v0": "at its first reset: reset: its info must be a dict",
                  "ResetObsOnly-v0": "at its first reset: reset: must return (obs, info), got "
                                     "an array of shape (3,)"}


def test_every_broken_env_has_a_case():
    first = {k for k, v in BROKEN_STEPS.items() if v["after"] == 1}
    assert set(DECLARED_FIELD) == set(BROKEN_DECLARED) | first


@pytest.mark.parametrize("env_id", sorted(DECLARED_FIELD))
def test_a_broken_contract_is_one_line_before_anything_is_written(tmp_path, env_id):
    out = tmp_path / "out"
    proc = train("--env", f"tests.broken_envs:{env_id}", "--total-steps", "600", "--quiet",
                 "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc.stderr)
    assert f"environment 'tests.broken_envs:{env_id}'" in line
    assert DECLARED_FIELD[env_id] in line, line
    assert not out.exists() and not os.listdir(tmp_path)


MIDRUN = {"LongerReward-v0": "reward: must be a 1-D vector of 2 numbers",
          "FloatLater-v0": "reward: must be a 1-D vector of 2 numbers",
          "ObsShape-v0": "observation: must have the observation space's shape (3,)",
          "FlagLater-v0": 'info["landed"]: the success flag must be a number or a bool',
          "Raises-v0": "failed at step",
          "LongerRewardCont-v0": "reward: must be a 1-D vector of 2 numbers",
          "RaisesCont-v0": "its step raised RuntimeError: the simulator lost its state",
          "FlagSevenLater-v0": 'info["landed"]: the success flag must be a bool, 0 or 1',
          "TermNoneLater-v0": "terminated: must be a bool (or the integer 0 or 1), got "
                              "NoneType None",
          "SysExit-v0": "its step raised SystemExit: 3",
          "GenExit-v0": "its step raised GeneratorExit: gen",
          "NaNObsLater-v0": "observation: entry 0 (flat index) is nan"}  # not "diverged"


@pytest.mark.parametrize("env_id", sorted(MIDRUN))
def test_a_contract_broken_mid_run_stops_it_with_a_checkpoint(tmp_path, env_id):
    out = str(tmp_path / "out")
    extra = (["--set", "learning_starts=100", "--set", "batch_size=32"] if "Cont" in env_id
             else ["--checkpoint-every", "100000"])
    proc = train("--env", f"tests.broken_envs:{env_id}", "--total-steps", "6000", "--quiet",
                 "--out", out, *extra)
    assert proc.returncode == 1, proc.stderr
    line = one_line(proc.stderr)
    assert MIDRUN[env_id] in line and "(the environment's step 700)" in line, line
    # the step of the run is named, and the checkpoint written there (not the first one)
    step = int(line.split(" of the run")[0].rsplit("at step ", 1)[1].replace(",", ""))
    assert 700 <= step < 6000
    assert f"the checkpoint at step {step:,} is kept" in line
    from dylam_np.runs.run_dir import checkpoint_step
    assert checkpoint_step(out) == step
    # and the run continues from it (here to break again at its env's step 700)
    again = train("--resume", out, "--total-steps", "6000", "--quiet")
    assert again.returncode == 1 and "of the run (the environment's step 700)" in again.stderr


@pytest.mark.parametrize("env_id, message", [
    ("ResetNoInfoLater-v0", "reset: its info must be a dict, got NoneType None"),
    ("ResetObsOnlyLater-v0", "reset: must return (obs, info), got an array of shape (3,)")])
def test_a_reset_broken_mid_run_stops_it_with_a_checkpoint(tmp_path, env_id, message):
    out = str(tmp_path / "out")
    proc = train("--env", f"tests.broken_envs:{env_id}", "--total-steps", "6000", "--quiet",
                 "--out", out, "--checkpoint-every", "100000")
    assert proc.returncode == 1, proc.stderr
    line = one_line(proc.stderr)
    assert "broke the reward contract at step" in line and message in line, line
    step = int(line.split(" of the run")[0].rsplit("at step ", 1)[1].replace(",", ""))
    assert f"the checkpoint at step {step:,} is kept" in line


def test_an_import_error_of_the_users_module_is_named_as_such(tmp_path):
    proc = train("--env", "tests.raises_on_import:X-v0", "--out", str(tmp_path / "x"))
    assert proc.returncode == 2, proc.stderr
    assert one_line(proc.stderr) == (
        PROG + "environment 'tests.raises_on_import:X-v0': importing module "
        "'tests.raises_on_import' raised ImportError: the module's own bug: a name it imports "
        "from itself was renamed")
    assert not os.listdir(tmp_path)
    # the same module as a registered id's entry point: not "a dependency not installed"
    proc = train("--env", "tests.broken_envs:EntryRaisesImportError-v0", "--out",
                 str(tmp_path / "x"))
    assert proc.returncode == 2, proc.stderr
    assert one_line(proc.stderr) == (
        PROG + "environment 'tests.broken_envs:EntryRaisesImportError-v0' could not be made: "
        "importing its entry point raised ImportError: the module's own bug: a name it imports "
        "from itself was renamed")


def test_gymnasiums_reward_type_warning_alone_is_silenced_in_a_run(tmp_path):
    """A vector reward is the contract, so the passive checker's warning that the reward is
    not a float is silenced at a run's first step; MO-Gymnasium's other warnings are not."""
    pytest.importorskip("mo_gymnasium")
    proc = train("--env", "mo_gymnasium:mo-lunar-lander-v3", "--ranges",
                 "-100:100,-100:150,-100:0,-100:0", "--total-steps", "600", "--quiet",
                 "--out", str(tmp_path / "mo"))
    assert proc.returncode == 0, proc.stderr
    assert "The reward returned by `step()`" not in proc.stderr
    assert "Box low's precision lowered" in proc.stderr  # not ours to hide


def test_the_wrappers_fast_path_refuses_what_check_step_refuses():
    """ContractWrapper.step takes a quick path for the common case; on each of these steps it
    must refuse exactly what ``check_step`` refuses."""
    import gymnasium as gym
    from dylam_np.runs.env_contract import ContractWrapper, EnvContractError
    space = gym.spaces.Box(-1, 1, (3,), np.float32)
    obs, r = np.zeros(3, np.float32), np.zeros(2)
    steps = [(obs, r, False, False, {}), (obs, r, False, False, {"landed": True}),
             (obs, r, False, False, {"landed": np.float32(1)}),
             (obs, r.astype(bool), False, False, {}), (obs, r.astype(np.int64), False, False, {}),
             (obs, r.astype(complex), False, False, {}), (obs, r[:1], False, False, {}),
             (obs, np.float64(1.0), False, False, {}), (obs.astype(object), r, False, False, {}),
             (obs[:2], r, False, False, {}), (obs, r, False, False, {"landed": "yes"}),
             (obs, r, False, False, {"landed": 7}), (obs, r, False, False, {"landed": np.nan}),
             (obs, r, False, False, {"landed": -1}), (obs * np.nan, r, False, False, {}),
             (obs, r, "no", False, {}), (obs, r, False, None, {}), (obs, r, 1, 0, {}),
             (obs, r, np.bool_(True), False, {}),
             (obs, r, False, False, []), (obs, r, False, False), [obs, r, False, False, {}]]

    class Replay(gym.Env):
        observation_space, action_space = space, gym.spaces.Discrete(2)

        def step(self, action):
            return self.next

    for step in steps:
        try:
            check_step(space, 2, step, "landed")
            want = None
        except ContractError as e:
            want = e.field
        env = Replay()
        env.next = step
        wrapped = ContractWrapper(env, 2, "landed")
        try:
            wrapped.step(0)
            got = None
        except EnvContractError as e:
            got = e.field
        assert got == want, (step, got, want)
    assert want == "step"  # the last one: a list, not a tuple
