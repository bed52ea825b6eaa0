"""The README's numbers for the main job, printed from the shipped data alone.

    python benchmarks/headline_numbers.py

The main job (``python -m dylam_np.train lunar``, 2M steps) was run for seeds 1-5, and the
thesis's configuration (``lunar-thesis``) for seeds 1-2, and each run summarised with its
exact facts (``run_summary --target 200 --evaluate 100``) into ``docs/data/ppo_lunar_main_2M``
and ``docs/data/ppo_lunar_thesis_2M``. This script prints, from those files only, every number the
README quotes about those runs, in the README's own words; ``tests/test_headline_numbers.py``
checks that the README says exactly this, so the text cannot drift from the data.
"""
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
GROUP = os.path.join(ROOT, "docs", "data", "ppo_lunar_main_2M")
THESIS = os.path.join(ROOT, "docs", "data", "ppo_lunar_thesis_2M")  # lunar-thesis, seeds 1-2
MAIN_1M = os.path.join(ROOT, "docs", "data", "ppo_lunar_main")  # the lunar preset at 1M steps
SEEDS = (1, 2, 3, 4, 5)


def load(seed, group=GROUP):
    with open(os.path.join(group, f"dylam__{seed}", "facts.json")) as f:
        return json.load(f)


def _k(step):
    return f"{step / 1000:.0f}k"


def headline_lines(group=GROUP, thesis=THESIS):
    """The README's sentences about the main job, from ``group``'s facts (and ``thesis``'s,
    the same runs with the thesis's configuration)."""
    one = load(1, group)
    ev = one["evaluation"]
    greedy = [load(s, group)["evaluation"]["greedy"]["mean_return"] for s in SEEDS]
    above = sum(g > 200 for g in greedy)
    scores = ", ".join(f"{g:.0f}" for g in greedy[:-1]) + f" and {greedy[-1]:.0f}"
    printed = [load(s, thesis)["evaluation"]["greedy"]["mean_return"] for s in (1, 2)]
    return [
        f"With this default seed the 100-episode mean first reaches 200 at "
        f"{_k(one['first_reach']['200'])} steps, is at its best "
        f"({one['best_npz']['mean_return']:.1f}) at {_k(one['best_npz']['step'])} and ends at "
        f"{one['final_return']:.1f} with {one['final_success'] * 100:.0f}% landings",
        f" greedy policy, 100 episodes: mean return {ev['greedy']['mean_return']:.1f} +- "
        f"{ev['greedy']['stderr']:.1f} (s.e.), landing rate {ev['greedy']['success_rate']:.2f}",
        f"sampled policy, 100 episodes: mean return {ev['sampled']['mean_return']:.1f} +- "
        f"{ev['sampled']['stderr']:.1f} (s.e.), landing rate {ev['sampled']['success_rate']:.2f}",
        f"over seeds 1-5 the final greedy policy scores {scores} "
        f"({'four' if above == 4 else above} of five above 200; the thesis's configuration: "
        f"{printed[0]:.0f} for seed 1, {printed[1]:.0f} for seed 2)",
        f"At the main job's 2M steps {'four' if above == 4 else above} of five final greedy "
        f"policies score above 200 ({', '.join(f'{g:.0f}' for g in greedy)} over 100 episodes)",
    ]


def main_1m_line(group=MAIN_1M):
    """The README's 1M-step sentence about the lunar preset, from ``group``'s facts."""
    import numpy as np
    firsts = [load(s, group)["first_reach"]["200"] for s in SEEDS]
    reached = [f for f in firsts if f is not None]
    median = np.median([f if f is not None else np.inf for f in firsts])
    return (f"DyLam reaches 200 in {len(reached)} of {len(firsts)} seeds (at "
            + ", ".join(_k(f) if f is not None else "never" for f in firsts)
            + f"; median {_k(median)};")


SOCCER = os.path.join(ROOT, "docs", "data", "soccer")  # the soccer preset, 3 seeds x 1M


def soccer_lines(group=SOCCER, arms=("DyLam", "Balanced", "Move_null")):
    """``benchmarks/ddpg_soccer.py``'s table as the README quotes it (without the machine's
    steps per second): each arm's goal score and Move return at the end, the last 100
    episodes' means, mean +- s.e. over its 3 seeds, from the summaries' last row."""
    import numpy as np
    from dylam_np.experiments import mean_stderr
    from dylam_np.run_dir import load_csv
    lines = []
    for arm in arms:
        last = [load_csv(os.path.join(group, f"{arm}__{s}", "metrics.csv")) for s in (1, 2, 3)]
        goal = mean_stderr([m["goal"][-1] for m in last])
        move = mean_stderr([m["return_Move"][-1] for m in last])
        lines.append(f"{arm:<11} goal score {goal[0]:.3f} +- {goal[1]:.3f}, Move return "
                     f"{move[0]:.3f} +- {move[1]:.3f} (mean +- s.e. over 3 seeds)")
    return lines


def main():
    for line in headline_lines() + [main_1m_line()] + soccer_lines():
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
