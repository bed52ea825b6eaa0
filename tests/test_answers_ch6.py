"""Chapter 6's worked answers (dylam_np/course/answers/ch6.py) run, print the numbers their answers
quote and hold the claims they assert."""
import numpy as np
import pytest

from dylam_np.course.answers import ch6

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")  # Box2D's SWIG types


def test_exercise_1_ranges_from_the_data(capsys):
    m_dyn, m_data = ch6.exercise_1()
    assert m_dyn.tolist() == [26, 71, 135] and m_data.tolist() == [14, 86, 138]
    assert "its zeta before that: [1.]" in capsys.readouterr().out


def test_exercise_2_the_hard_skills_r_min_at_one_half(capsys):
    m_dyn, m_half = ch6.exercise_2()
    assert m_half.tolist() == [26, 71, 133]
    assert "identical up to iteration 14" in capsys.readouterr().out


def test_exercise_3_fewer_episodes_per_update_widen_the_spread():
    spread = ch6.exercise_3(n_seeds=10)
    assert np.ptp(spread[2].max(axis=1)) > np.ptp(spread[10].max(axis=1))


def test_exercise_4_no_range_on_y_tells_a_landing_from_a_crash(capsys):
    behaviours, nearest = ch6.exercise_4()
    assert max(nearest.values()) < 0.01 and len(behaviours) == 3
    out = capsys.readouterr().out
    assert "4 landings, 26 crashes" in out and "scripted lander" in out
