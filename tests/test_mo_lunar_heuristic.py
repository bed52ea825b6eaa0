"""studies/mo_lunar_heuristic.py: the scripted lander's returns on MO-Gymnasium's Lunar
Lander, the check of the mo-lunar-compare ranges that docs/results.md quotes."""
import os
import sys

import numpy as np
import pytest

pytest.importorskip("mo_gymnasium")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "studies"))
import mo_lunar_heuristic  # noqa: E402


def test_the_components_add_up_to_gymnasiums_own_return():
    """Each episode's landing + shaping + 0.3 main fuel + 0.03 side fuel is the scalar Lunar
    Lander return of the same actions, which Gymnasium's own environment gives."""
    import gymnasium as gym
    from gymnasium.envs.box2d.lunar_lander import heuristic
    rows = mo_lunar_heuristic.heuristic_returns(2)
    env = gym.make("LunarLander-v3")
    for seed, row in enumerate(rows):
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(heuristic(env.unwrapped, obs))
            total += r
            done = terminated or truncated
        assert row[0] in (-100.0, 100.0) and row[2] <= 0 and row[3] <= 0
        assert row[0] + row[1] + 0.3 * row[2] + 0.03 * row[3] == pytest.approx(total, abs=0.5)


def test_bad_episode_count_is_refused(capsys):
    with pytest.raises(SystemExit) as e:
        mo_lunar_heuristic.main(["--episodes", "0"])
    assert e.value.code == 2 and "got 0" in capsys.readouterr().err
