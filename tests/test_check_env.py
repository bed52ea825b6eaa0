"""``python -m dylam_np.check_env`` (``dylam_np/runs/check_env.py``): Gymnasium's checker,
the reward contract, random episodes and the ranges they suggest, checked against a direct
rollout with the same seed."""
import os
import subprocess
import sys

import numpy as np
import pytest

from dylam_np.runs.check_env import outward, range_warnings, suggest_ranges

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def check_env(*argv, timeout=180):
    return subprocess.run([sys.executable, "-m", "dylam_np.check_env", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ, MPLBACKEND="Agg"))


def direct_returns(env_id, episodes, seed):
    """Per-episode returns of random actions, computed without the project's code."""
    import gymnasium as gym
    import envs  # noqa: F401
    import tests.broken_envs  # noqa: F401
    env = gym.make(env_id)
    env.action_space.seed(seed)
    returns = []
    for i in range(episodes):
        env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            _, r, term, trunc, _ = env.step(env.action_space.sample())
            total = total + np.asarray(r, dtype=np.float64)
            done = term or trunc
        returns.append(total)
    env.close()
    return np.array(returns)


def suggested(stdout):
    line = next(x for x in stdout.splitlines() if x.startswith("suggested"))
    text = line.split("--ranges=")[1]
    return np.array([[float(v) for v in item.split(":")] for item in text.split(",")])


def table(stdout, names):
    """``{name: [min, 5%, ..., max]}`` from the printed table."""
    rows = {}
    for line in stdout.splitlines():
        parts = line.split()
        if parts and parts[0] in names and len(parts) >= 8:
            rows[parts[0]] = [float(v) for v in parts[1:8]]
    return rows


@pytest.mark.parametrize("env_id, episodes, seed", [
    ("dylam/LunarLanderStrat-v0", 12, 5),
    ("dylam/GridWorld-v0", 40, 2),
])
def test_the_suggested_ranges_bracket_every_random_return(env_id, episodes, seed):
    proc = check_env(env_id, "--episodes", str(episodes), "--seed", str(seed))
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "gymnasium's check_env: passed" in out and "reward contract: passed" in out
    assert "The reward returned" not in out + proc.stderr  # the one warning silenced
    direct = direct_returns(env_id, episodes, seed)
    ranges = suggested(out)
    assert ranges.shape == (direct.shape[1], 2)
    assert np.all(ranges[:, 0] <= direct.min(axis=0)) and np.all(ranges[:, 1] >= direct.max(axis=0))
    assert np.all(ranges[:, 0] < ranges[:, 1])
    import gymnasium as gym
    names = list(gym.make(env_id).unwrapped.reward_names)
    rows = table(out, names)
    assert list(rows) == names
    for i, name in enumerate(names):  # the printed min and max are the direct rollout's
        np.testing.assert_allclose([rows[name][0], rows[name][-1]],
                                   [direct[:, i].min(), direct[:, i].max()], rtol=1e-3, atol=1e-3)
        np.testing.assert_allclose(rows[name][3], np.median(direct[:, i]), rtol=1e-3, atol=1e-3)
    assert "cannot tell: R_max" in out and "per-episode returns" in out


def test_lunar_landers_y_range_is_always_exceeded_by_random_play():
    # Y is -|y| as a potential difference: the lander starts high and comes down, so every
    # episode's Y return is > 0, above the thesis's R_max of 0
    out = check_env("dylam/LunarLanderStrat-v0", "--episodes", "10").stdout
    assert "warning: Y: every random episode's return" in out and "always exceeded" in out


def test_a_broken_env_fails_the_check_in_one_line_each():
    proc = check_env("tests.broken_envs:NamesFew-v0", "--episodes", "3")
    assert proc.returncode == 1
    assert proc.stderr == ("python -m dylam_np.check_env: error: reward contract: environment "
                           "'tests.broken_envs:NamesFew-v0' breaks the reward contract: "
                           "reward_names: has 1 names but the reward has 2 components: "
                           "['progress']\n")
    assert "reward contract: FAILED: environment 'tests.broken_envs:NamesFew-v0' breaks the " \
           "reward contract: reward_names: has 1 names" in proc.stdout
    proc = check_env("tests.broken_envs:FlagLater-v0", "--episodes", "200")
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and "random episodes: environment" in proc.stderr
    assert ("random episodes: FAILED: environment 'tests.broken_envs:FlagLater-v0' broke the "
            "reward contract at the environment's step 700: info[\"landed\"]") in proc.stdout
    proc = check_env("tests.broken_envs:RaisesFirst-v0")
    assert proc.returncode == 1 and "Traceback" not in proc.stderr + proc.stdout
    assert "FAILED" in proc.stdout


def test_gymnasiums_checker_failure_is_one_line_and_the_rest_still_runs():
    proc = check_env("tests.broken_envs:Unseeded-v0", "--episodes", "5")
    assert proc.returncode == 1, proc.stderr
    fails = [x for x in proc.stdout.splitlines() if "FAILED" in x]
    assert fails == ["gymnasium's check_env: FAILED: AssertionError: Using `env.reset(seed=123)` "
                     "is non-deterministic as the observations are not equivalent."]
    assert "reward contract: passed" in proc.stdout and "suggested" in proc.stdout
    assert proc.stderr == ("python -m dylam_np.check_env: error: gymnasium's check_env: "
                           + fails[0].split("FAILED: ")[1] + "\n")


@pytest.mark.parametrize("argv, message", [
    (["nope-v0"], "unknown environment 'nope-v0'"),
    (["dylam/GridWorld-v0", "--episodes", "0"], "--episodes: expected a positive integer"),
    (["dylam/GridWorld-v0", "--seed", "-1"], "--seed: expected an integer >= 0"),
    (["tests.toy_envs:ToyVec-v0", "--episodes", "100000000000", "--max-steps", "1"],
     "--episodes: expected a positive integer up to 1,000,000"),  # not a 1.5 TiB allocation
])
def test_bad_input_is_one_line_exit_2(argv, message):
    proc = check_env(*argv)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("python -m dylam_np.check_env: error: ") and message in proc.stderr


def test_mo_gymnasiums_lunar_lander_is_checked():
    pytest.importorskip("mo_gymnasium")
    from dylam_np.experiments.arms import MO_LUNAR
    proc = check_env(MO_LUNAR, "--episodes", "6")
    assert proc.returncode == 0, proc.stderr
    assert "reward contract: passed: 4 components" in proc.stdout
    assert "no reward_ranges declared" in proc.stdout
    assert "The reward returned" not in proc.stdout + proc.stderr
    # other warnings are not hidden: MO-Gymnasium's reward_space casts its bounds
    assert "gymnasium warns: Box low's precision" in proc.stdout
    direct = direct_returns(MO_LUNAR, 6, 0)
    ranges = suggested(proc.stdout)
    assert np.all(ranges[:, 0] <= direct.min(axis=0)) and np.all(ranges[:, 1] >= direct.max(axis=0))


def test_outward_rounding_and_a_constant_component():
    assert outward(-0.01978, False) == -0.019 and outward(-0.01978, True) == -0.02
    assert outward(1.414, False) == 1.5 and outward(0.2965, True) == 0.29
    assert outward(0.0, True) == 0.0 and outward(-100.0, True) == -100.0
    got = suggest_ranges(np.array([[-1.0, 0.3], [-1.0, 0.71]]))
    assert got == [(-2.0, 0.0), (0.3, 0.71)]


def test_range_warnings():
    returns = np.array([[2.0, -5.0, 0.5], [3.0, -4.0, 0.7]])
    lines = range_warnings(["a", "b", "c"], returns, [[0, 1], [0, 1], [0, 1]])
    assert len(lines) == 2
    assert lines[0].startswith("a: ") and "always exceeded" in lines[0]
    assert lines[1].startswith("b: ") and "never reaches the range" in lines[1]
    assert range_warnings(["a"], returns[:, :1], None) == []


def test_ctrl_c_is_one_line_and_exit_130():
    import signal
    p = subprocess.Popen([sys.executable, "-u", "-m", "dylam_np.check_env",
                          "dylam/LunarLanderStrat-v0", "--episodes", "1000000"], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for line in p.stdout:  # once the random episodes have begun
        if line.startswith("reward contract: passed"):
            break
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130 and err == "python -m dylam_np.check_env: interrupted\n", err


def test_an_episode_that_does_not_end_is_cut_and_said_so():
    proc = check_env("dylam/GridWorld-v0", "--episodes", "10", "--max-steps", "5")
    assert proc.returncode == 0, proc.stderr
    assert "10 random episodes (seed 0): 50 steps, lengths 5-5; 10 cut at --max-steps 5" \
        in proc.stdout


def scripted_returns(env_id, episodes, seed, act):
    """Per-episode returns of ``act(env, obs)``, computed without the project's code."""
    import gymnasium as gym
    import envs  # noqa: F401
    env = gym.make(env_id)
    returns = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(act(env.unwrapped, obs))
            total = total + np.asarray(r, dtype=np.float64)
            done = term or trunc
        returns.append(total)
    env.close()
    return np.array(returns)


def test_a_scripted_policy_plays_instead_of_random_actions():
    # Gymnasium's own heuristic lander on the project's Lunar Lander: the printed table is
    # that policy's returns, and the suggested ranges bracket them
    from gymnasium.envs.box2d.lunar_lander import heuristic
    proc = check_env("dylam/LunarLanderStrat-v0", "--episodes", "4", "--seed", "3",
                     "--policy", "gymnasium.envs.box2d.lunar_lander:heuristic")
    assert proc.returncode == 0, proc.stderr
    assert "4 episodes of --policy gymnasium.envs.box2d.lunar_lander:heuristic" in proc.stdout
    assert "what a scripted policy tells" in proc.stdout
    direct = scripted_returns("dylam/LunarLanderStrat-v0", 4, 3, heuristic)
    ranges = suggested(proc.stdout)
    assert np.all(ranges[:, 0] <= direct.min(axis=0)) and np.all(ranges[:, 1] >= direct.max(axis=0))
    import gymnasium as gym
    env = gym.make("dylam/LunarLanderStrat-v0")
    names = list(env.unwrapped.reward_names)
    env.close()
    rows = table(proc.stdout, names)
    assert sorted(rows) == sorted(names)
    # the min and max columns are the direct rollout's (printed to 4 significant digits)
    got = np.array([rows[n] for n in names])
    for column, expected in ((0, direct.min(axis=0)), (6, direct.max(axis=0))):
        assert np.allclose(got[:, column], expected, rtol=1e-3, atol=1e-6), (column, got)


@pytest.mark.parametrize("policy, code, message", [
    ("nope", 2, "--policy 'nope': expected MODULE:FUNCTION"),
    ("tests.nope:f", 2, "--policy 'tests.nope:f': cannot import 'tests.nope'"),
    ("tests.scripted_policies:nope", 2, "module 'tests.scripted_policies' has no 'nope'"),
    ("os:getcwd", 2, "--policy 'os:getcwd' takes 0 arguments"),
    ("tests.scripted_policies:raises", 1, "the policy raised RuntimeError: no policy here at "
                                          "episode 0, step 0"),
    ("tests.scripted_policies:out_of_range", 1, "the policy's action 7 at episode 0, step 0 "
                                                "is not in Discrete(4) (out of range)"),
    ("tests.scripted_policies:a_string", 1, "the policy's action 'left' at episode 0, step 0 "
                                            "is not in Discrete(4) (not an integer)"),
])
def test_a_bad_policy_is_one_line(policy, code, message):
    proc = check_env("dylam/GridWorld-v0", "--episodes", "3", "--policy", policy)
    assert proc.returncode == code and proc.stderr.count("\n") == 1, proc.stderr
    assert message in proc.stderr, proc.stderr
    if code == 2:  # refused before any work
        assert proc.stdout == "", proc.stdout


def test_a_policy_of_one_or_two_arguments_is_called_as_it_expects():
    for name in ("first_action", "first_action_of_env"):
        proc = check_env("dylam/GridWorld-v0", "--episodes", "3",
                         "--policy", f"tests.scripted_policies:{name}")
        assert proc.returncode == 0, proc.stderr
        direct = scripted_returns("dylam/GridWorld-v0", 3, 0, lambda env, obs: 0)
        ranges = suggested(proc.stdout)
        assert np.all(ranges[:, 0] <= direct.min(axis=0) + 1)
        assert np.all(ranges[:, 1] >= direct.max(axis=0) - 1)


@pytest.mark.parametrize("policy, message", [
    ("not_finite", "the policy's action array([nan], dtype=float32) at episode 0, step 0 is "
                   "not in Box(1,) (not finite)"),
    ("wrong_shape", "is not in Box(1,) (of shape (5,), not (1,))")])
def test_a_policys_action_outside_a_box_is_one_line(policy, message):
    proc = check_env("tests.toy_envs:ToyCont-v0", "--episodes", "3", "--policy",
                     f"tests.scripted_policies:{policy}")
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1, proc.stderr
    assert message in proc.stderr, proc.stderr


@pytest.mark.parametrize("env_id, message", [
    ("NaNLater-v0", "random episodes: environment 'tests.broken_envs:NaNLater-v0' returned a "
                    "non-finite reward at episode "),
    ("NaNReward-v0", "reward: component 'cost' is nan at its first step"),
    ("SysExit-v0", "failed at the environment's step 700: its step raised SystemExit: 3"),
    ("SysExitFirst-v0", "failed its first reset and step: SystemExit: 3"),
    ("ResetNoInfoLater-v0", "reset: its info must be a dict, got NoneType None"),
    ("TermNoneLater-v0", "terminated: must be a bool")])
def test_a_check_fails_in_one_line_on_what_the_fuzz_found(env_id, message):
    """Non-finite returns are refused (not suggested as nan ranges), an env's sys.exit() is
    its failure, and a broken reset or terminated is named."""
    proc = check_env(f"tests.broken_envs:{env_id}", "--episodes", "200")
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1, proc.stderr
    assert message in proc.stderr, proc.stderr
    assert "suggested" not in proc.stdout and "Traceback" not in proc.stderr
    if env_id == "NaNLater-v0":
        assert "component 'cost' is nan" in proc.stderr


def test_a_render_that_raises_is_one_line_for_the_gif():
    import tests.broken_envs  # noqa: F401
    from dylam_np.runs.errors import UsageError
    from dylam_np.runs.evaluate import check_renders
    with pytest.raises(UsageError, match="cannot render frames .*RuntimeError: the renderer "
                                         "lost its window"):
        check_renders("RenderRaises-v0", 0)


def test_rewards_whose_episode_return_overflows_fail_the_check_in_one_line():
    # each reward is finite, their sum is not: no nan percentiles, no inf:inf ranges suggested
    proc = check_env("tests.broken_envs:HugeRewards-v0", "--episodes", "3")
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1, proc.stderr
    assert ("return of component 'progress' in episode 0 overflows to inf at step 2, though "
            "each reward is finite") in proc.stderr
    assert "suggested" not in proc.stdout and "RuntimeWarning" not in proc.stderr
