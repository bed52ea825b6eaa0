"""Tests of dylam_np/course/answers/ch1.py: each worked answer of Chapter 1 runs, and says what its
notebook answer quotes (every function also asserts its own claims as it runs)."""
from dylam_np.course.answers import ch1


def test_exercise_1_a_harder_hard_skill(capsys):
    out = ch1.exercise_1()
    assert out["best"] == 0.95 and out["steps"][0.95] == 245 and out["dylam"] == [243, 243, 244]
    assert "hard / easy = 0.0034 = 3^-5.18" in capsys.readouterr().out


def test_exercise_2_three_skills_by_hand():
    assert ch1.exercise_2() == dict(three=231, positive=171, two=21, ten=10_015_005)


def test_exercise_3_dylam_s_own_settings(capsys):
    out = ch1.exercise_3(figure=False)
    assert out == {"E=10, tau=0.9 (the chapter's)": [58, 58, 59], "E=1, tau=0": [100, 130, 136],
                   "E=50, tau=0.99": [67, 64, 65]}
    printed = capsys.readouterr().out
    assert "share of those iterations with lambda_hard < 0.5: 54%, 65%, 65%" in printed


def test_exercise_4_a_range_set_too_low():
    out = ch1.exercise_4()
    assert [round(o["easy"], 2) for o in out] == [0.84, 0.67, 0.77]
    assert [o["zero"] for o in out] == [288, 285, 289]
    assert [o["frozen"] for o in out] == [274, 17, 11]
