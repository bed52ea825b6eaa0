"""Tests of dylam_np/course/answers/ch3.py: each worked answer of Chapter 3 runs, and returns what its
notebook answer quotes (every function also asserts its own claims as it runs)."""
import numpy as np

from dylam_np.course.answers import ch3


def test_exercise_1_repair_the_door():
    out = ch3.exercise_1(figure=False)
    assert np.isclose(out["enter"], 0.475) and out["leave"] == -0.5 and out["loop"] == 0.0
    assert len(out["path"]) == 9


def test_exercise_2_break_the_project_s_potentials():
    out = ch3.exercise_2(figure=False)
    assert len(out[0.5]["sparse_path"]) - 1 == 10 and len(out[0.5]["broken"]) == 4
    assert out[0.9]["broken"] == []


def test_exercise_3_where_optimal_values_do_not_add_up():
    out = ch3.exercise_3()
    assert round(out["gap"], 3) == 0.163 and round(out["apart"], 3) == 0.172
    assert (out["strict"], out["strict_open"]) == (32, 64)


def test_exercise_4_weights_choose_among_shortest_paths():
    out = ch3.exercise_4(figure=False)
    assert out["differ"] == [(2, 2), (0, 1), (0, 0), (1, 0), (2, 0)]
    assert out["paths"]["(1, 1)"] == out["paths"]["(1, 3)"] != out["paths"]["(3, 1)"]
