"""Per-component episode returns of a policy on LunarLanderStrat (data-derived DyLam ranges).

    python studies/lunar_component_returns.py random --episodes 500
    python studies/lunar_component_returns.py runs/SOME_RUN --policy sampled --episodes 100

Prints, for each of the ten components, the mean, standard deviation and the 5/50/95th
percentiles of the undiscounted episode return, plus the original (Gymnasium) return, the
landing rate and the episode length. A random policy's returns suggest R_min, a solved
policy's R_max (docs/lunar_study.md).
"""
import argparse
import json
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def rollout(policy, episodes, seed, env_id="dylam/LunarLanderStrat-v0"):
    import gymnasium as gym
    import envs  # noqa: F401
    env = gym.make(env_id)
    names = env.unwrapped.reward_names
    comps, orig, landed, lengths = [], [], [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, ret, done, n, info = np.zeros(len(names)), 0.0, False, 0, {}
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            total += r
            ret += info["original_reward"]
            n += 1
            done = term or trunc
        comps.append(total)
        orig.append(ret)
        landed.append(float(info["landed"]))
        lengths.append(n)
    env.close()
    return names, np.array(comps), np.array(orig), np.array(landed), np.array(lengths)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("source", help="'random' or a run directory with checkpoint.npz")
    p.add_argument("--policy", choices=("greedy", "sampled"), default="sampled")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=20_000)
    p.add_argument("--json", help="also write the per-component summary here")
    p.add_argument("--env", default="dylam/LunarLanderStrat-v0")
    args = p.parse_args()
    if args.source == "random":
        rng = np.random.default_rng(args.seed)
        policy = lambda obs: int(rng.integers(4))  # noqa: E731
    else:
        from dylam_np.runs.evaluate import load_policy
        _, agent = load_policy(args.source)
        greedy = args.policy == "greedy"
        policy = lambda obs: int(agent.act(np.asarray(obs)[None], greedy=greedy)[0])  # noqa: E731
    names, comps, orig, landed, lengths = rollout(policy, args.episodes, args.seed, args.env)
    print(f"{args.source} ({'uniform' if args.source == 'random' else args.policy}), "
          f"{args.episodes} episodes: original return {orig.mean():.1f} +- "
          f"{orig.std(ddof=1) / np.sqrt(len(orig)):.1f}, landed {landed.mean():.2f}, "
          f"length {lengths.mean():.0f}")
    print(f"{'component':<10}{'mean':>8}{'std':>8}{'p5':>8}{'p50':>8}{'p95':>8}")
    summary = {}
    for k, n in enumerate(names):
        c = comps[:, k]
        q = np.percentile(c, [5, 50, 95])
        summary[n] = {"mean": float(c.mean()), "std": float(c.std()), "p5": float(q[0]),
                      "p50": float(q[1]), "p95": float(q[2])}
        print(f"{n:<10}{c.mean():8.3f}{c.std():8.3f}{q[0]:8.3f}{q[1]:8.3f}{q[2]:8.3f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"source": args.source, "policy": args.policy, "episodes": args.episodes,
                       "original_return": float(orig.mean()), "landed": float(landed.mean()),
                       "components": summary}, f, indent=2)


if __name__ == "__main__":
    main()
