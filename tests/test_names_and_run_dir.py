"""Bringing an environment (issue 32): ``--names`` names its components (validated: as many
as the components, non-empty, CSV-safe, none twice), and the default run directory holds
the weighting flags that tell two runs apart, so that a second run differing only in
``--ranges`` or ``--param`` does not land in the first's directory."""
import pytest

from dylam_np.runs import train
from dylam_np.runs.options import parse_names
from dylam_np.runs.run_config import run_name

TRAIN = "python -m dylam_np.train"
TEN = lambda x: ",".join([x] * 10)  # noqa: E731  (Lunar Lander has 10 components)


def dry_run(capsys, *argv):
    code = train.main([*argv, "--dry-run"])
    out, err = capsys.readouterr()
    return code, out, err


def output_dir(capsys, *argv):
    code, out, err = dry_run(capsys, *argv)
    assert code == 0, err
    return next(x for x in out.splitlines() if x.startswith("output")).split()[1]


def test_parse_names():
    assert parse_names(" fuel, goal ", 2) == ["fuel", "goal"]
    for text, n, why in (("a,b,c", 2, "gives 3 names but the reward has 2 components"),
                         ("a", 2, "gives 1 names"), ("a,a", 2, "'a' given twice"),
                         ("a,", 2, "'' is not a name"), ("a,b c", 2, "'b c' is not a name"),
                         ("a,b\"", 2, "is not a name")):
        with pytest.raises(ValueError, match=why):
            parse_names(text, n)


def test_names_name_the_components_of_an_env_run(capsys):
    code, out, err = dry_run(capsys, "--env", "dylam/GridWorld-v0", "--names", "fuel,goal")
    assert code == 0, err
    assert "(2 reward components: fuel, goal)" in out


@pytest.mark.parametrize("argv, why", [
    (["--env", "dylam/GridWorld-v0", "--names=a,a"], "--names: 'a' given twice"),
    (["--env", "dylam/GridWorld-v0", "--names=a,b,c"], "--names gives 3 names but the reward "
                                                        "has 2 components"),
    (["--env", "dylam/GridWorld-v0", "--names=a,"], "--names: '' is not a name"),
    (["lunar", "--names=" + TEN("a")], "--names is for --env runs; the preset 'lunar' names"),
    (["--env", "CartPole-v1", "--weighting=scalar", "--names=a"], "--names: 'CartPole-v1' "
                                                                   "returns a scalar reward"),
])
def test_bad_names_are_one_line(capsys, argv, why):
    code, out, err = dry_run(capsys, *argv)
    assert code == 2 and err.startswith(f"{TRAIN}: error: {why}") and err.count("\n") == 1, err


def test_the_default_directory_tells_apart_runs_that_differ_in_ranges_params_or_weights(capsys):
    base = output_dir(capsys, "lunar")
    assert base == "runs/LunarLanderStrat-v0__ppo__dylam__1"  # as it always was
    dirs = [base] + [output_dir(capsys, "lunar", flag) for flag in (
        "--ranges=auto", "--ranges=" + TEN("-1:1"), "--ranges=" + TEN("-2:1"))]
    dirs += [output_dir(capsys, "lunar", "--weighting=dwa", "--param", p)
             for p in ("temperature=1", "temperature=3")]
    dirs += [output_dir(capsys, "lunar", "--weighting=static", "--weights=" + w)
             for w in (TEN("0.1"), TEN("0.2"))]
    assert len(set(dirs)) == len(dirs), dirs
    assert dirs[1] == "runs/LunarLanderStrat-v0__ppo__dylam__ranges-auto__1"
    assert dirs[4] == "runs/LunarLanderStrat-v0__ppo__dwa__temperature1__1"
    assert output_dir(capsys, "lunar", "--seed=2") == "runs/LunarLanderStrat-v0__ppo__dylam__2"


def test_two_spellings_of_one_configuration_share_their_directory(capsys):
    # the values count, not the flags: the environment's own ranges, a parameter's default
    # (and the presets' documented equivalences, tests/test_dry_run.py) change no name
    assert output_dir(capsys, "--env", "dylam/GridWorld-v0") == \
        output_dir(capsys, "--env", "dylam/GridWorld-v0", "--ranges=0:1,0:1") == \
        "runs/GridWorld-v0__ppo__dylam__1"
    assert output_dir(capsys, "--env", "dylam/GridWorld-v0", "--ranges=0:2,0:1") != \
        "runs/GridWorld-v0__ppo__dylam__1"
    assert output_dir(capsys, "lunar", "--weighting=dwa") == \
        output_dir(capsys, "lunar", "--weighting=dwa", "--param", "temperature=2") == \
        "runs/LunarLanderStrat-v0__ppo__dwa__1"


def test_the_default_directory_tells_apart_runs_that_differ_in_any_other_setting(capsys):
    # DyLam's tau, E and floor, and the algorithm's hyperparameters (--set, --num-envs):
    # each moved off the preset's value gets its own directory; at the preset's value, none
    base = output_dir(capsys, "lunar")
    moved = {flags: output_dir(capsys, "lunar", *flags) for flags in (
        ("--tau=0.5",), ("--queue-len=20",), ("--floor=0.05",), ("--num-envs=8",),
        ("--set", "learning_rate=1e-4"), ("--set", "gamma=0.999"))}
    assert len(set(moved.values()) | {base}) == len(moved) + 1, moved
    assert moved[("--tau=0.5",)] == "runs/LunarLanderStrat-v0__ppo__dylam__tau0.5__1"
    assert moved[("--queue-len=20",)] == "runs/LunarLanderStrat-v0__ppo__dylam__E20__1"
    assert moved[("--floor=0.05",)] == "runs/LunarLanderStrat-v0__ppo__dylam__floor0.05__1"
    assert moved[("--num-envs=8",)].startswith("runs/LunarLanderStrat-v0__ppo__dylam__hp-")
    # the preset's own values spelled out change nothing
    assert output_dir(capsys, "lunar", "--tau=0", "--floor=0.02", "--queue-len=10",
                      "--num-envs=4", "--set", "learning_rate=2.5e-4") == base


def test_an_env_run_defaults_to_no_smoothing_as_the_presets_do(capsys):
    # the thesis's tau 0.995 would leave a short run's weights almost where they start
    from dylam_np.runs.presets import PRESETS
    code, out, err = dry_run(capsys, "--env", "dylam/GridWorld-v0")
    assert code == 0, err
    assert PRESETS["lunar"]["tau"] == 0.0
    assert "settings     tau 0, queue_len 10" in out, out


def test_run_name():
    assert run_name("mo_gymnasium:mo-lunar-lander-v3", "ppo", "dylam", 3, ["tau0.9"]) == \
        "mo-lunar-lander-v3__ppo__dylam__tau0.9__3"


def test_an_env_that_names_no_components_is_told_how_to_name_them(capsys):
    pytest.importorskip("mo_gymnasium")
    from dylam_np.experiments.arms import MO_LUNAR
    code, out, err = dry_run(capsys, "--env", MO_LUNAR, "--ranges=-1:1,-1:1,-1:1,-1:1")
    assert code == 0, err
    assert ("(4 reward components: r0, r1, r2, r3); the environment declares no reward_names: "
            "--names name0,name1,name2,name3 names them") in out
    code, out, err = dry_run(capsys, "--env", MO_LUNAR, "--ranges=-1:1,-1:1,-1:1,-1:1",
                             "--names", "landed,shaping,main,side")
    assert "(4 reward components: landed, shaping, main, side)" in out
