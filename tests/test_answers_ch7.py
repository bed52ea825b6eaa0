"""Chapter 7's worked answers (dylam_np/course/answers/ch7.py) run, print what the notebook's folded
answers quote and hold the claims they assert."""
from dylam_np.course.answers import ch7


def test_exercise_1_no_temperature_gives_land_its_share(capsys):
    shares = ch7.exercise_1()
    out = capsys.readouterr().out
    assert list(shares) == list(ch7.TEMPERATURES)
    assert all(s < 0.1 for s in shares.values())
    assert "T =  2.0: Land's mean weight 0.059" in out and "median 1.00" in out
    assert "T = 1e6: Land's mean weight 0.1000" in out


def test_exercise_2_the_multipliers_remember(capsys):
    result = ch7.exercise_2()
    out = capsys.readouterr().out
    assert "episode 60: the first component's weight 0.207 (Lagrangian), 0.000 (DyLam)" in out
    assert result["episode"] == 444 and result["predicted"] == 453
    assert abs(result["mu"][60][0] - result["mu"][30][0]) < 0.05
