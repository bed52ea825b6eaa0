"""Chapter 5's worked answers (dylam_np/course/answers/ch5.py) run, print the numbers their answers
quote and hold the claims they assert."""
import numpy as np

from dylam_np.course.answers import ch5


def test_exercise_1_two_of_two_is_one_time_in_four(capsys):
    sweep, spread = ch5.exercise_1(draws=20_000)
    assert sweep[2] == 0.25 and sweep[3] == 0.125
    assert spread[3][0] < 0.4 and spread[3][1] > 1.4
    assert "0.250 (n = 2)" in capsys.readouterr().out


def test_exercise_2_one_lever_alone_on_the_same_seeds(capsys):
    firsts = ch5.exercise_2()
    assert [sum(f is not None for f in v) for v in firsts.values()] == [4, 5]
    out = capsys.readouterr().out
    assert "8 configurations per seed, 40M environment steps" in out
    assert "median first step 545,046" in out and "median first step 370,414" in out


def test_exercise_3_early_weights_differ_from_their_mean(capsys):
    early, static = ch5.exercise_3()
    assert early.shape == static.shape == (10,)
    assert np.isclose(static.sum(), 1.0, atol=1e-3)
    assert "largest difference: X, 0.079" in capsys.readouterr().out


def test_exercise_4_a_weight_rises_when_the_others_are_annulled(capsys):
    out = ch5.exercise_4()
    assert [out[s][0] for s in (1, 2, 3)] == ["Land", "X", "X"]
    text = capsys.readouterr().out
    assert "seed 3: rises most X (+0.208)" in text and "late weight of the two speeds 0.000" in text
