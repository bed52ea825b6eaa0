"""Steps per second: the environment alone against the whole PPO training loop.

    python benchmarks/throughput.py                  # LunarLanderStrat, 4 envs, 200k steps
    python benchmarks/throughput.py --steps 50000 --num-envs 8 --chunk 4096

Both measurements run in this one process on the same kind of vector env (Table 3's 4
environments, random actions for the env-alone number), so their ratio is the cost of
learning. They take turns in chunks of ``--chunk`` steps (a PPO run of ``--steps`` from
scratch, and as many random steps), and each side's rate is its steps over its summed
time: on a shared machine whose speed drifts from second to second (a virtual machine's
neighbours), a slow spell then slows both sides alike instead of one. The spread of the
per-chunk ratios is printed too. It also steps Gymnasium's plain ``LunarLander-v3`` through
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
from dylam_np.core.ppo import PPO, PPOConfig  # noqa: E402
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


def side_by_side(num_envs, steps, chunk):
    """``(env steps/s, training steps/s, per-chunk ratios)``: a PPO + DyLam run of ``steps``
    (seed 0) and random actions in a second vector env, ``chunk`` steps at a time each.
    The first iteration and the first chunk of random steps (allocation) are not timed."""
    probe = gym.make(ENV).unwrapped
    lo, hi = probe.reward_ranges[:, 0], probe.reward_ranges[:, 1]
    make = lambda: gym.make(ENV)  # noqa: E731
    vec = make_vector_env(make, num_envs, probe.reward_dim)
    agent = PPO(vec, DyLam(lo, hi, tau=0.995), PPOConfig(num_envs=num_envs), seed=0,
                total_steps=steps)
    agent.iterate()
    env = make_vector_env(make, num_envs, probe.reward_dim)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    per_chunk = chunk // num_envs
    for a in rng.integers(0, 4, size=(per_chunk, num_envs)):
        env.step(a)
    train_time = env_time = 0.0
    train_steps = env_steps = 0
    ratios = []
    while train_steps < steps:
        t0 = time.perf_counter()
        start = agent.global_step
        while agent.global_step - start < chunk:
            agent.iterate()
        t1 = time.perf_counter()
        actions = rng.integers(0, 4, size=(per_chunk, num_envs))
        t2 = time.perf_counter()
        for a in actions:
            env.step(a)
        t3 = time.perf_counter()
        n = agent.global_step - start
        train_time, train_steps = train_time + t1 - t0, train_steps + n
        env_time, env_steps = env_time + t3 - t2, env_steps + per_chunk * num_envs
        ratios.append((n / (t1 - t0)) / (per_chunk * num_envs / (t3 - t2)))
    vec.close()
    env.close()
    return env_steps / env_time, train_steps / train_time, ratios


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--chunk", type=int, default=8192,
                   help="steps each side runs before the other takes its turn")
    args = p.parse_args()
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numpy {np.__version__}, gymnasium {gym.__version__}; {ENV}, "
          f"{args.num_envs} envs, {args.steps:,} steps each, taking turns")
    env_sps, train_sps, ratios = side_by_side(args.num_envs, args.steps, args.chunk)
    q = np.percentile(ratios, [0, 25, 50, 75, 100])
    print(f"environment alone (random actions):  {env_sps:10,.0f} steps/s")
    print(f"PPO + DyLam training loop:            {train_sps:10,.0f} steps/s")
    print(f"ratio training / environment alone: {train_sps / env_sps:.2f}  ({len(ratios)} chunks "
          f"of {args.chunk:,} steps; per-chunk ratio min {q[0]:.2f}, quartiles {q[1]:.2f} "
          f"{q[2]:.2f} {q[3]:.2f}, max {q[4]:.2f})")
    make = lambda: gym.make("LunarLander-v3")  # noqa: E731
    sync = env_alone(args.num_envs, args.steps // 4, gym.vector.SyncVectorEnv([make] * args.num_envs))
    asyn = env_alone(args.num_envs, args.steps // 4, gym.vector.AsyncVectorEnv([make] * args.num_envs))
    print(f"LunarLander-v3 alone: SyncVectorEnv {sync:,.0f} steps/s, AsyncVectorEnv "
          f"{asyn:,.0f} steps/s, async / sync {asyn / sync:.2f}")


if __name__ == "__main__":
    main()
