"""Steps per second: the environment alone against the whole PPO training loop.

    python benchmarks/throughput.py                  # LunarLanderStrat, 4 envs, 200k steps
    python benchmarks/throughput.py --steps 50000 --num-envs 8

Both measurements run in this one process, one after the other, on the same vector env
(Table 3's 4 environments, random actions for the env-alone number), so their ratio is
the cost of learning. It also steps Gymnasium's plain ``LunarLander-v3`` through
``SyncVectorEnv`` and ``AsyncVectorEnv`` (one process per environment), to show whether
the asynchronous one would pay on this machine. Prints one line per measurement and the
ratios.
"""
import argparse
import os
import platform
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import gymnasium as gym  # noqa: E402

import envs  # noqa: E402,F401
from dylam_np.ppo import PPO, PPOConfig  # noqa: E402
from dylam_np.weighting import DyLam  # noqa: E402
from envs.vector import make_vector_env  # noqa: E402

ENV = "dylam/LunarLanderStrat-v0"


def env_alone(num_envs, steps, vec=None):
    if vec is None:
        n = gym.make(ENV).unwrapped.reward_dim
        vec = make_vector_env(lambda: gym.make(ENV), num_envs, n)
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 4, size=(steps // num_envs + 1, num_envs))
    t0 = time.perf_counter()
    for a in actions:
        vec.step(a)
    elapsed = time.perf_counter() - t0
    vec.close()
    return len(actions) * num_envs / elapsed


def training_loop(num_envs, steps):
    probe = gym.make(ENV).unwrapped
    lo, hi = probe.reward_ranges[:, 0], probe.reward_ranges[:, 1]
    vec = make_vector_env(lambda: gym.make(ENV), num_envs, probe.reward_dim)
    agent = PPO(vec, DyLam(lo, hi, tau=0.995), PPOConfig(num_envs=num_envs), seed=0,
                total_steps=steps)
    agent.iterate()  # warm-up: first allocations, imports
    t0 = time.perf_counter()
    start = agent.global_step
    while agent.global_step - start < steps:
        agent.iterate()
    elapsed = time.perf_counter() - t0
    vec.close()
    return (agent.global_step - start) / elapsed


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--num-envs", type=int, default=4)
    args = p.parse_args()
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numpy {np.__version__}, gymnasium {gym.__version__}; {ENV}, "
          f"{args.num_envs} envs, {args.steps:,} steps each")
    env_sps = env_alone(args.num_envs, args.steps)
    print(f"environment alone (random actions):  {env_sps:10,.0f} steps/s")
    train_sps = training_loop(args.num_envs, args.steps)
    print(f"PPO + DyLam training loop:            {train_sps:10,.0f} steps/s")
    print(f"ratio training / environment alone: {train_sps / env_sps:.2f}")
    make = lambda: gym.make("LunarLander-v3")  # noqa: E731
    sync = env_alone(args.num_envs, args.steps // 4, gym.vector.SyncVectorEnv([make] * args.num_envs))
    asyn = env_alone(args.num_envs, args.steps // 4, gym.vector.AsyncVectorEnv([make] * args.num_envs))
    print(f"LunarLander-v3 alone: SyncVectorEnv {sync:,.0f} steps/s, AsyncVectorEnv "
          f"{asyn:,.0f} steps/s, async / sync {asyn / sync:.2f}")


if __name__ == "__main__":
    main()
