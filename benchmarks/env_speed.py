"""Speed of VSSStrat (steps/s, one process) and how solvable it is (scripted controller's goal rate).

Run from the repository root::

    python benchmarks/env_speed.py [--steps 20000] [--episodes 50]

Prints, side by side in one run: environment steps per second with uniform random actions
for the reduced default (1 blue robot) and for 1 teammate + 1 opponent, both on the raw env
and through ``gym.make`` (which adds Gymnasium's order-enforcing and passive-checker
wrappers); then the goal rate, episode length and per-component episode returns of the
scripted attacker (:func:`envs.vss_strat.attacker_action`) and of random actions.
"""
import argparse
import os
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import gymnasium as gym  # noqa: E402

import envs  # noqa: E402,F401  (registers dylam/VSSStrat-v0)
from envs.vss_strat import VSSStrat, attacker_action  # noqa: E402


def steps_per_second(env, n_steps, sample_actions=False, seed=0, repeats=3):
    """Random-action steps per second, resets included; best of ``repeats`` runs (less noise)."""
    actions = np.random.default_rng(seed).uniform(-1, 1, size=(n_steps, 2)).astype(np.float32)
    best = 0.0
    for _ in range(repeats):
        env.reset(seed=seed)
        env.action_space.seed(seed)
        t0 = time.perf_counter()
        for a in actions:
            if sample_actions:
                a = env.action_space.sample()
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        best = max(best, n_steps / (time.perf_counter() - t0))
    return best


def episode_stats(env, policy, n_episodes, seed0=0):
    """Goal outcomes, lengths and (n_episodes, 4) returns of ``policy(env, rng)``."""
    goals, lengths, returns = [], [], []
    for k in range(n_episodes):
        env.reset(seed=seed0 + k)
        rng = np.random.default_rng(seed0 + k)
        ret = np.zeros(4)
        while True:
            _, r, terminated, truncated, info = env.step(policy(env, rng))
            ret += r
            if terminated or truncated:
                break
        goals.append(info["goal"])
        lengths.append(env.elapsed_steps)
        returns.append(ret)
    return np.array(goals), np.array(lengths), np.array(returns)


def scripted(env, rng):
    return attacker_action(env.robot_pose, env.ball_position)


def uniform_random(env, rng):
    return rng.uniform(-1.0, 1.0, size=2)


class OUNoise:
    """DDPG's exploration noise alone (Table 2: theta 0.15, sigma 0.8), restarted per episode."""

    def __init__(self, theta=0.15, sigma=0.8):
        self.theta, self.sigma, self.x, self.t = theta, sigma, np.zeros(2), -1

    def __call__(self, env, rng):
        if env.elapsed_steps < self.t or self.t < 0:
            self.x = np.zeros(2)
        self.t = env.elapsed_steps
        self.x = self.x + self.theta * (0.0 - self.x) + self.sigma * rng.standard_normal(2)
        return np.clip(self.x, -1.0, 1.0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="steps per speed measurement")
    parser.add_argument("--episodes", type=int, default=50, help="episodes per policy")
    args = parser.parse_args()
    # gym.make's passive checker warns once that the reward is a vector: expected (MO-Gymnasium)
    warnings.filterwarnings("ignore", message=".*reward returned by `step\\(\\)` must be a float")

    print(f"VSSStrat speed, {args.steps} random-action steps each, best of 3 (single process)")
    rows = [
        ("reduced default (1 robot), raw env", lambda: VSSStrat(), False),
        ("reduced default, raw env, action_space.sample()", lambda: VSSStrat(), True),
        ("reduced default via gym.make", lambda: gym.make("dylam/VSSStrat-v0"), False),
        ("1 teammate + 1 opponent, raw env", lambda: VSSStrat(n_teammates=1, n_opponents=1), False),
        ("1 teammate + 1 opponent via gym.make",
         lambda: gym.make("dylam/VSSStrat-v0", n_teammates=1, n_opponents=1), False),
    ]
    base = None
    for name, make, sample in rows:
        sps = steps_per_second(make(), args.steps, sample_actions=sample)
        base = base or sps
        print(f"  {name:50s} {sps:9.0f} steps/s  ({sps / base:.2f} x first row)")

    for title, env_kwargs in (("reduced default", {}),
                              ("1 teammate + 1 opponent", dict(n_teammates=1, n_opponents=1))):
        env = VSSStrat(**env_kwargs)
        print(f"\n{title}: max_steps = {env.max_steps} ({env.max_steps * 0.025:.1f} s), "
              f"{args.episodes} episodes per policy, seeds 0..{args.episodes - 1}")
        for pname, policy in (("scripted attacker", scripted), ("uniform random", uniform_random),
                              ("OU noise, sigma 0.8", OUNoise())):
            goals, lengths, rets = episode_stats(env, policy, args.episodes)
            scored = lengths[goals == 1]
            print(f"  {pname}: goal rate {np.mean(goals == 1):.2f}, conceded {np.mean(goals == -1):.2f}, "
                  f"length mean {lengths.mean():.0f} steps"
                  + (f", scoring episodes median {np.median(scored):.0f} / max {scored.max()} steps"
                     if len(scored) else ""))
            for k, name in enumerate(env.reward_names):
                c = rets[:, k]
                print(f"    {name:6s} return  min {c.min():+.3f}  mean {c.mean():+.3f}  max {c.max():+.3f}")
    full = 2 * 46.0 / 20000 * VSSStrat().max_steps
    print(f"\nEnergy return at full wheel speed for a whole episode: {-full:+.3f} "
          f"(thesis range [-2, -1] was set for 1200-step episodes: {-full * 3:+.3f})")


if __name__ == "__main__":
    main()
