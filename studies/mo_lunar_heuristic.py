"""What Gymnasium's scripted lander earns on each of MO-Gymnasium's Lunar Lander components:
a check of the DyLam ranges ``experiments.arms.MO_LUNAR_RANGES`` against a policy that lands.

    python studies/mo_lunar_heuristic.py              # 20 episodes, seeds 0-19
    python studies/mo_lunar_heuristic.py --episodes 100

Needs ``pip install -r requirements-mo.txt``. Prints, per component (landing, shaping, main
fuel, side fuel) and for the episode length, the mean, min and max over the episodes of
``gymnasium.envs.box2d.lunar_lander.heuristic`` (the discrete scripted controller), beside the
range the sweep ``mo-lunar-compare`` gives DyLam. The fuel components are ``-m_power`` and
``-s_power`` per firing step (0.5 to 1 each), unscaled; the environment's scalar reward
weights them 0.3 and 0.03.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from dylam_np.experiments.arms import MO_LUNAR_RANGES  # noqa: E402

NAMES = ("landing", "shaping", "main fuel", "side fuel")


def heuristic_returns(episodes):
    """``(episodes, 5)``: each episode's return per component, then its length."""
    import mo_gymnasium as mo
    from gymnasium.envs.box2d.lunar_lander import heuristic
    env = mo.make("mo-lunar-lander-v3")
    rows = []
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        total, steps, done = np.zeros(4), 0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(heuristic(env.unwrapped, obs))
            total += reward
            steps += 1
            done = terminated or truncated
        rows.append([*total, steps])
    return np.array(rows)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--episodes", type=int, default=20)
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be at least 1, got {args.episodes}")
    try:
        import mo_gymnasium  # noqa: F401
    except ImportError:
        print("mo_gymnasium is not installed: pip install -r requirements-mo.txt", file=sys.stderr)
        return 2
    r = heuristic_returns(args.episodes)
    ranges = [tuple(float(v) for v in part.split(":")) for part in MO_LUNAR_RANGES.split(",")]
    print(f"Gymnasium's scripted lander on mo-lunar-lander-v3, {args.episodes} episodes "
          f"(seeds 0-{args.episodes - 1})")
    print(f"{'component':<12}{'mean':>9}{'min':>9}{'max':>9}   DyLam range of mo-lunar-compare")
    for k, name in enumerate(NAMES + ("length",)):
        rng = f"[{ranges[k][0]:g}, {ranges[k][1]:g}]" if k < 4 else ""
        print(f"{name:<12}{r[:, k].mean():>9.1f}{r[:, k].min():>9.1f}{r[:, k].max():>9.1f}   {rng}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
