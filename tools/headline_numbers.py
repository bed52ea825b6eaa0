"""The numbers README.md and docs/results.md quote, printed from the shipped data alone.

    python tools/headline_numbers.py

Every run behind a quoted number is summarised in ``docs/data`` (``docs/data/README.md``:
which command made each group), the Lunar Lander runs with their exact facts
(``run_summary --target 200``, and ``--evaluate 100`` where an evaluation is quoted). This
script prints, from those files only, every such number in the words and tables of the
text that quotes it (the benchmarks' own table functions, fed from the facts instead of the
run directories); ``tests/test_headline_numbers.py`` checks that README.md and
docs/results.md say exactly this, so the text cannot drift from the data.
"""
import json
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
sys.path.insert(0, os.path.join(ROOT, "studies"))
GROUP = os.path.join(ROOT, "docs", "data", "ppo_lunar_main_2M")
THESIS = os.path.join(ROOT, "docs", "data", "ppo_lunar_thesis_2M")  # lunar-thesis, seeds 1-2
MAIN_1M = os.path.join(ROOT, "docs", "data", "ppo_lunar_main")  # the lunar preset at 1M steps
SEEDS = (1, 2, 3, 4, 5)


DATA = os.path.join(ROOT, "docs", "data")


def load(seed, group=GROUP, name="dylam"):
    with open(os.path.join(group, f"{name}__{seed}", "facts.json")) as f:
        return json.load(f)


def row(group, name, seed):
    """``benchmarks/ppo_lunar.py``'s row of one shipped run, from its ``facts.json``."""
    from ppo_lunar import from_facts
    return from_facts(load(seed, os.path.join(DATA, group), name))


def _seeded(group, name, seeds):
    return [(s, row(group, name, s)) for s in seeds]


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
    """The 1M-step sentence of docs/results.md's "In short" about the lunar preset, from ``group``'s facts."""
    import numpy as np
    firsts = [load(s, group)["first_reach"]["200"] for s in SEEDS]
    reached = [f for f in firsts if f is not None]
    median = np.median([f if f is not None else np.inf for f in firsts])
    return (f"DyLam reaches 200 in {len(reached)} of {len(firsts)} seeds (at "
            + ", ".join(_k(f) if f is not None else "never" for f in firsts)
            + f"; median {_k(median)};")


SOCCER = os.path.join(ROOT, "docs", "data", "soccer")  # the soccer preset, 3 seeds x 1M


def soccer_lines(group=SOCCER, arms=("DyLam", "Balanced", "Move_null")):
    """``benchmarks/ddpg_soccer.py``'s table as docs/results.md's "In short" quotes it (without the machine's
    steps per second): each arm's goal score and Move return at the end, the last 100
    episodes' means, mean +- s.e. over its 3 seeds, from the summaries' last row."""
    from dylam_np.experiments.measures import mean_stderr
    from dylam_np.runs.run_dir import load_csv
    lines = []
    for arm in arms:
        last = [load_csv(os.path.join(group, f"{arm}__{s}", "metrics.csv")) for s in (1, 2, 3)]
        goal = mean_stderr([m["goal"][-1] for m in last])
        move = mean_stderr([m["return_Move"][-1] for m in last])
        lines.append(f"{arm:<11} goal score {goal[0]:.3f} +- {goal[1]:.3f}, Move return "
                     f"{move[0]:.3f} +- {move[1]:.3f} (mean +- s.e. over 3 seeds)")
    return lines


# ----------------------------------------------------------------- docs/results.md's tables

def fig15_block():
    """``python benchmarks/ppo_lunar.py``: lunar-thesis, DyLam and plain PPO, seeds 1-3, 1M."""
    from ppo_lunar import table_lines
    return table_lines("lunar-thesis", 1_000_000, {
        "dylam": _seeded("ppo_lunar", "dylam", (1, 2, 3)),
        "scalar": _seeded("ppo_lunar", "scalar", (1, 2, 3))})


def main_1m_block():
    """``ppo_lunar.py --preset lunar --seeds 1 2 3 4 5``; plain PPO's seeds 1-3 are Fig. 15's."""
    from ppo_lunar import table_lines
    return table_lines("lunar", 1_000_000, {
        "dylam": _seeded("ppo_lunar_main", "dylam", SEEDS),
        "scalar": _seeded("ppo_lunar", "scalar", (1, 2, 3))
        + _seeded("ppo_lunar_default", "scalar", (4, 5))})


def thesis_2m_block():
    """``ppo_lunar.py --total-steps 2000000 --weightings dylam``: lunar-thesis at 2M."""
    from ppo_lunar import table_lines
    return table_lines("lunar-thesis", 2_000_000,
                       {"dylam": _seeded("ppo_lunar_thesis_2M", "dylam", (1, 2, 3))})


def _first(step):
    return f"{step:,}" if step is not None else "never"


def _median_k(firsts):
    import numpy as np
    median = np.median([f if f is not None else np.inf for f in firsts])
    return _k(median) if np.isfinite(median) else "never"


def configs_rows():
    """The table of the three configurations on seeds 1-5 at 1M (first step at 200)."""
    rows = []
    for label, group, bold in (("`lunar-thesis` (Table 3 as printed)", "ppo_lunar", False),
                               ("component + floor, tau 0.995", "ppo_lunar_default", False),
                               ("`lunar`: component + floor + tau 0", "ppo_lunar_main", True)):
        firsts = [row(group, "dylam", s)["first_200"] for s in SEEDS]
        reached = f"{sum(f is not None for f in firsts)}/{len(firsts)}"
        median = _median_k(firsts)
        if bold:
            label, reached, median = f"**{label}**", f"**{reached}**", f"**{median}**"
        rows.append(f"| {label} | " + " | ".join(_first(f) for f in firsts)
                    + f" | {reached} | {median} |")
    return rows


def _eval(ev):
    return f"{ev['mean_return']:.1f} +- {ev['stderr']:.1f} ({ev['success_rate']:.2f})"


def main_2m_rows():
    """The table of the main job's 2M runs: first step at 200, final mean, evaluations."""
    rows = []
    for s in SEEDS:
        f = load(s)
        rows.append(f"| {s} | {_first(f['first_reach']['200'])} | {f['final_return']:.1f} "
                    f"({f['final_success']:.2f}) | {_eval(f['evaluation']['greedy'])} | "
                    f"{_eval(f['evaluation']['sampled'])} |")
    return rows


def main_2m_line():
    """The sentence under the 2M table: how many final greedy policies pass 200, the lowest."""
    facts = {s: load(s) for s in SEEDS}
    greedy = {s: f["evaluation"]["greedy"]["mean_return"] for s, f in facts.items()}
    low = min(greedy, key=greedy.get)
    above = sum(g > 200 for g in greedy.values())
    return (f"{'Four' if above == 4 else above} of five final greedy policies score above 200, "
            f"the default seed 1 among them ({greedy[1]:.1f}); seed {low} ends at "
            f"{greedy[low]:.1f} after peaking at {facts[low]['peak_return']:.0f}")


def tau995_2m_lines():
    """The sentences on the same flags with tau 0.995 at 2M (``ppo_lunar_tau995_2M``)."""
    import numpy as np
    group = os.path.join(DATA, "ppo_lunar_tau995_2M")
    smooth = [load(s, group) for s in SEEDS]
    greedy = [f["evaluation"]["greedy"]["mean_return"] for f in smooth]
    firsts = [f["first_reach"]["200"] for f in smooth]
    main = [load(s)["evaluation"]["greedy"]["mean_return"] for s in SEEDS]
    above = sum(g > 200 for g in greedy)
    return ["With tau = 0.995 (the same flags otherwise) the five final greedy policies score "
            + ", ".join(f"{g:.1f}" for g in greedy[:-1]) + f" and {greedy[-1]:.1f} "
            f"({'all five' if above == 5 else f'{above} of five'} above 200), and reach 200 at "
            + ", ".join(_k(f) if f is not None else "never" for f in firsts),
            f"The mean greedy return over the five seeds is {np.mean(main):.1f} without "
            f"smoothing and {np.mean(greedy):.1f} with it"]


def ablation_block():
    """``python benchmarks/ppo_lunar_ablations.py``, from the facts of its 9 runs."""
    from ppo_lunar_ablations import table_lines
    with open(os.path.join(DATA, "ppo_lunar", "static_mean__1", "config.json")) as f:
        weights = ",".join(f"{x:.6f}" for x in json.load(f)["weights"])
    arms = {"DyLam": "dylam", "static_mean": "static_mean", "DyLam tau=0": "tau0"}
    rows = {label: [row("ppo_lunar", name, s) for s in (1, 2, 3)] for label, name in arms.items()}
    variances = {}
    for label in ("DyLam", "DyLam tau=0"):
        facts = [load(s, os.path.join(DATA, "ppo_lunar"), arms[label])["policy_loss"]
                 for s in (1, 2, 3)]
        variances[label] = [(f["variance"], f["window_variance"]) for f in facts]
    return table_lines(1_000_000, (1, 2, 3), weights, rows, variances)


def auto_ranges_block():
    """``python studies/auto_ranges.py``; its lunar/thesis runs are Fig. 15's DyLam runs."""
    from auto_ranges import table_lines
    rows = {"lunar/thesis": _seeded("ppo_lunar", "dylam", (1, 2, 3))}
    for arm in ("lunar/auto", "mo-lunar/hand", "mo-lunar/auto"):
        rows[arm] = _seeded("auto_ranges", arm.replace("/", "_"), (1, 2, 3))
    return table_lines(1_000_000, rows)


def thesis_2m_eval_lines():
    """``evaluate --episodes 100 --policy both`` of the thesis's configuration at 2M: seed 2's
    printout, and seed 1's greedy score (``ppo_lunar_thesis_2M``'s facts)."""
    group = os.path.join(DATA, "ppo_lunar_thesis_2M")
    two, one = load(2, group)["evaluation"], load(1, group)["evaluation"]["greedy"]
    return [f" greedy policy, 100 episodes: mean return {two['greedy']['mean_return']:.1f} +- "
            f"{two['greedy']['stderr']:.1f} (s.e.), landing rate {two['greedy']['success_rate']:.2f}",
            f"sampled policy, 100 episodes: mean return {two['sampled']['mean_return']:.1f} +- "
            f"{two['sampled']['stderr']:.1f} (s.e.), landing rate {two['sampled']['success_rate']:.2f}",
            f"seed 1's final greedy policy scores {one['mean_return']:.1f} +- {one['stderr']:.1f} "
            f"(landing {one['success_rate']:.2f})"]


def fig16_line():
    """How often seed 1's DyLam (Fig. 15's run) set lambda_Y to 0 (``facts.json``'s weights)."""
    w = load(1, os.path.join(DATA, "ppo_lunar"))["weights"]
    return f"is 0 at {w['zero']['Y']} of seed 1's {w['updates']} updates"


def agents_1m_line():
    """The evaluation of Fig. 15's three DyLam agents (final checkpoints, 100 episodes)."""
    parts = []
    for s in (1, 2, 3):
        ev = load(s, os.path.join(DATA, "ppo_lunar"))["evaluation"]
        g, p = ev["greedy"], ev["sampled"]
        parts.append(f"seed {s} {g['mean_return']:.0f} greedy / {p['mean_return']:.0f} sampled "
                     f"(landing {g['success_rate']:.2f} / {p['success_rate']:.2f})")
    return "The three 1M-step agents, 100 episodes each: " + ", ".join(parts)


# ------------------------------------------------ the bullets of docs/results.md's "In short"

def readme_bullets():
    """The sentences of docs/results.md's "In short" on Fig. 15, the tau 0.995 variant and Figs. 17 and 19."""
    d = [row("ppo_lunar", "dylam", s) for s in (1, 2, 3)]
    p = [row("ppo_lunar", "scalar", s) for s in (1, 2, 3)]
    reached = [r["first_200"] for r in d if r["first_200"] is not None]
    failed = [(s, r) for s, r in zip((1, 2, 3), d) if r["first_200"] is None]
    default = [row("ppo_lunar_default", "dylam", s)["first_200"] for s in SEEDS]
    landed = {name: sum(row("ppo_lunar", name, s)["final_landed"] for s in (1, 2, 3)) / 3
              for name in ("dylam", "static_mean")}
    change = ablation_block()[-1]
    whole, windows = (int(x) for x in re.findall(r"-(\d+)%", change))
    return [
        "DyLam's 100-episode mean return first reaches 200 at "
        + " and ".join(f"{f:,}" for f in reached) + f" steps ({len(reached)} of 3 seeds; "
        + "; ".join(f"seed {s} peaks at {r['peak_return']:.0f}" for s, r in failed)
        + "), plain PPO in " + ("none" if all(r["first_200"] is None for r in p) else "some")
        + " (peaks " + ", ".join(f"{r['peak_return']:.0f}" for r in p) + ")",
        f"with Table 3's tau 0.995 instead of 0, {sum(f is not None for f in default)} of 5 "
        f"and a median of {_median_k(default)}",
        f"DyLam's mean weights as static weights land less often than DyLam "
        f"({landed['static_mean']:.2f} against {landed['dylam']:.2f})",
        f"makes the policy loss's standard deviation {min(whole, windows)}-{max(whole, windows)}% "
        "lower",
    ]


# ------------------------------------------------------------------------------ soccer

def soccer_grid_cells(group=os.path.join(DATA, "soccer_grid"), seeds=(1, 2)):
    """Per experiment of a soccer summary group: the goal score and Move return cells of the
    sweep's table (each seed's mean over its last 100 episodes, the summary's last row; then
    mean +- s.e. over seeds)."""
    from dylam_np.experiments.measures import mean_stderr
    from dylam_np.runs.run_dir import load_csv
    from dylam_np.experiments.sweep import _pm
    names = sorted({d.rsplit("__", 1)[0] for d in os.listdir(group)})
    cells = {}
    for name in names:
        last = [load_csv(os.path.join(group, f"{name}__{s}", "metrics.csv")) for s in seeds]
        cells[name] = (_pm(*mean_stderr([m["goal"][-1] for m in last])),
                       _pm(*mean_stderr([m["return_Move"][-1] for m in last])))
    return cells


SOCCER_VSS_GRID = os.path.join(DATA, "soccer_vss_grid")


def soccer_vss_grid_block(group=SOCCER_VSS_GRID, reduced=os.path.join(DATA, "soccer_grid")):
    """Table 1's grid in both settings side by side: each experiment's goal score and Move
    return at 300k steps, alone on the field and 3 against 3 (``soccer_grid_cells``' cells)."""
    from dylam_np.experiments.arms import TABLE_1
    alone, crowd = soccer_grid_cells(reduced), soccer_grid_cells(group)
    lines = [f"{'':15}{'alone on the field':^36}   {'3 against 3':^36}",
             f"{'experiment':15}" + f"{'goal score':>17} {'Move return':>17}   " * 2]
    for name in [*TABLE_1, "DyLam"]:
        lines.append(f"{name:15}{alone[name][0]:>17} {alone[name][1]:>17}   "
                     f"{crowd[name][0]:>17} {crowd[name][1]:>17}")
    return [line.rstrip() for line in lines]


def soccer_vss_grid_line(group=SOCCER_VSS_GRID, seeds=(1, 2)):
    """The sentence of docs/results.md's "In short" on Table 1's grid in the 3-against-3 setting, from its summaries:
    the range of every run's final goal score, Move_null's Move return, and DyLam's Move
    return against the rows that weight Move."""
    import numpy as np
    from dylam_np.course.ch5 import grid_finals
    from dylam_np.experiments.arms import TABLE_1
    finals = grid_finals(group, [*TABLE_1, "DyLam"], seeds)  # each seed's (goal, Move)
    goal = np.concatenate([g for g, _ in finals.values()])
    move = {n: m.mean() for n, (_, m) in finals.items()}
    rows = [move[n] for n in TABLE_1 if n != "Move_null"]
    return (f"no row scores yet at 300k steps (every run's goal score between {goal.min():+.2f} "
            f"and {goal.max():+.2f}), so only Fig. 8's claim can be checked, and it holds: "
            f"without Move the robot does not go to the ball (Move return {move['Move_null']:.2f}); "
            f"DyLam's Move return is the lowest of every row that weights Move "
            f"({move['DyLam']:.3f} against {min(rows):.3f}-{max(rows):.3f})")


def soccer_seed_cells(group=SOCCER, arms=("DyLam", "Balanced", "Move_null"), seeds=(1, 2, 3)):
    """``benchmarks/ddpg_soccer.py``'s per-seed goal score and Move return (the last 100
    episodes' means, the summary's last row): ``{(arm, seed): ("0.980", "0.571")}``."""
    from dylam_np.runs.run_dir import load_csv
    cells = {}
    for arm in arms:
        for seed in seeds:
            m = load_csv(os.path.join(group, f"{arm}__{seed}", "metrics.csv"))
            cells[arm, seed] = (f"{m['goal'][-1]:.3f}", f"{m['return_Move'][-1]:.3f}")
    return cells


def fig7_line(group=SOCCER):
    """The Balanced runs' components over their last 100 episodes, mean +- s.e. over seeds."""
    from dylam_np.experiments.arms import COMPONENTS
    from dylam_np.experiments.measures import mean_stderr
    from dylam_np.runs.run_dir import load_csv
    last = [load_csv(os.path.join(group, f"Balanced__{s}", "metrics.csv")) for s in (1, 2, 3)]
    parts = [f"{c} {m:+.3f} +- {se:.3f}" for c, (m, se) in
             ((c, mean_stderr([x[f"return_{c}"][-1] for x in last])) for c in COMPONENTS)]
    return "The last 100 episodes: " + ", ".join(parts)


def soccer_tau_line():
    """The reading in docs/results.md's "In short" of Fig. 18, from the shipped summaries (ch5's numbers)."""
    from dylam_np.experiments.measures import mean_stderr
    from dylam_np.runs.run_dir import load_csv
    from dylam_np.experiments.measures import summary_window_std
    tau0 = [os.path.join(DATA, "soccer_grid", f"DyLam__{s}") for s in (1, 2)]
    scaled = [os.path.join(DATA, "soccer_tau", f"DyLam_smooth_scaled__{s}") for s in (1, 2)]
    smooth = [os.path.join(DATA, "soccer_tau", f"DyLam_smooth__{s}") for s in (1, 2)]
    goal = {k: mean_stderr([load_csv(os.path.join(d, "metrics.csv"))["goal"][-1] for d in dirs])
            for k, dirs in (("scaled", scaled), ("tau0", tau0))}
    base = summary_window_std(tau0)
    lower = {k: 100 * (1 - summary_window_std(dirs) / base)
             for k, dirs in (("scaled", scaled), ("smooth", smooth))}
    return (f"({goal['scaled'][0]:.2f} +- {goal['scaled'][1]:.2f} against {goal['tau0'][0]:.2f} "
            f"+- {goal['tau0'][1]:.2f} at 300k, 2 seeds) and the policy loss's standard deviation "
            f"within 50-iteration windows is {lower['scaled']:.0f}% lower (the thesis: about "
            f"80%); Table 2's 0.99999 taken literally leaves the weights nearly fixed over 300k "
            f"steps (-{lower['smooth']:.0f}%)")


COMPARE = os.path.join(DATA, "lunar_compare")
RIVALS = ("scalar", "uniform", "uniform_thesis", "static_tuned", "dylam_thesis", "dylam_auto", "dwa", "lagrangian")


def compare_block(group=COMPARE):
    """``python -m dylam_np.compare docs/data/lunar_compare``: the table, from the facts."""
    from dylam_np.experiments import compare
    return compare.table_lines(compare.collect([group], 200.0), reference="dylam")


def compare_seed_block(group=COMPARE):
    """What ``compare`` prints under that table: each seed and the exact tests."""
    from dylam_np.experiments import compare
    return compare.seed_lines(compare.collect([group], 200.0), reference="dylam")


def standing_line(group=COMPARE):
    """The sentence of docs/results.md's "In short" on DyLam against each arm, on the report seeds."""
    from dylam_np.experiments import compare
    iqm, n, parts = _standing(compare.collect([group], 200.0), "final_return", RIVALS, "{:.1f}")
    return (f"the final 100-episode return of the lunar preset's DyLam has an IQM of "
            f"{iqm} over the {n} report seeds, and the probability that a DyLam run ends "
            f"higher than a run of each other arm is: {parts}")


def _iqm_ci(final, fmt):
    """The IQM of one arm's runs with its 95% stratified-bootstrap CI, as docs/results.md writes it."""
    from dylam_np.experiments import stats
    point, low, high = stats.stratified_bootstrap_ci(final, stats.iqm, reps=2000, seed=0)
    return f"{fmt.format(point)} [95% CI {fmt.format(low)}, {fmt.format(high)}]"


def _standing(arms, key, rivals, fmt, reference="dylam"):
    """The IQM of ``key`` over ``reference``'s runs with its CI, and for each rival the
    probability that a ``reference`` run ends higher, as docs/results.md writes them."""
    import numpy as np
    from dylam_np.experiments import stats
    final = {a: np.array([f[key] for f in runs.values()])[:, None] for a, runs in arms.items()}
    parts = []
    for arm in rivals:
        p, lo, hi = stats.probability_of_improvement_ci(final[reference], final[arm], reps=2000,
                                                        seed=0)
        if stats.separation(final[reference][:, 0], final[arm][:, 0]):
            parts.append(f"{arm} {p:.2f} (full separation)")
        else:
            parts.append(f"{arm} {p:.2f} [{lo:.2f}, {hi:.2f}]")
    return _iqm_ci(final[reference], fmt), len(arms[reference]), ", ".join(parts)


def tuned_ppo_lines(group=COMPARE):
    """The sentences of docs/results.md's "In short" on DyLam against plain PPO with RL Baselines3 Zoo's settings,
    DyLam on those settings, and DyLam's mean weights fixed: IQMs, reach counts and the exact
    two-sided p-values ``compare`` prints under its table."""
    import numpy as np
    from dylam_np.experiments import compare, stats
    arms = compare.collect([group], 200.0)
    m = compare.MEASURES["lunar"]

    def final(arm):
        return np.array([f["final_return"] for f in arms[arm].values()])

    def iqm(arm):
        return f"{stats.iqm(final(arm)):.1f}"

    def p_final(a, b):
        return stats.mann_whitney_exact(final(a), final(b))[1]

    def p_first(a, b):
        x, y = compare.ranked_last(compare.first_steps(arms[a], m, 200.0),
                                   compare.first_steps(arms[b], m, 200.0))
        return stats.mann_whitney_exact(x, y)[1]

    def reach(arm):
        firsts = [f["first_reach"]["200"] for f in arms[arm].values()]
        return sum(f is not None for f in firsts), len(firsts), firsts

    (kd, n, fd), (kz, _, fz), (kdz, _, fdz) = reach("dylam"), reach("scalar_zoo"), reach("dylam_zoo")
    earliest = _k(min(f for f in fz if f is not None))
    return [
        f"plain PPO with RL Baselines3 Zoo's LunarLander settings (`scalar_zoo`) ends at an IQM "
        f"of {iqm('scalar_zoo')} against DyLam's {iqm('dylam')}: the final returns are not "
        f"separated (exact Mann-Whitney p = {p_final('dylam', 'scalar_zoo'):.2f} over the "
        f"{n} report seeds)",
        f"it reaches 200 in {kz} of {n} seeds, none before {earliest} steps, against "
        f"DyLam's {kd} of {n} at a median of {_median_k(fd)} (p = "
        f"{p_first('dylam', 'scalar_zoo'):.2g}, a run that never reaches 200 ranked last)",
        f"DyLam given the same settings (`dylam_zoo`) ends level with it ({iqm('dylam_zoo')}, "
        f"p = {p_final('dylam_zoo', 'scalar_zoo'):.2f}) and reaches 200 in {kdz} of {n} "
        f"(median {_median_k(fdz)}; p = {p_first('dylam_zoo', 'scalar_zoo'):.2g})",
        f"DyLam's own mean weights, fixed (`dylam_mean_weights`), end at an IQM of "
        f"{iqm('dylam_mean_weights')} (p = {p_final('dylam', 'dylam_mean_weights'):.2g} "
        f"against DyLam)",
        f"plain PPO with RL Zoo's settings on the plain sum of the ten components "
        f"(`scalar_sum_zoo`) ends at {iqm('scalar_sum_zoo')} and lands in "
        + ("none" if max(f["final_success"] for f in arms["scalar_sum_zoo"].values()) == 0
           else "some") + " of its last episodes",
    ]


VSS_RIVALS = ("scalar", "uniform", "static_tuned", "dylam_auto", "dwa", "lagrangian")


def vss_standing_line(group=None):
    """The sentence of docs/results.md's "In short" on DyLam against each arm on the reduced robot soccer."""
    from dylam_np.experiments import compare
    arms = compare.collect([group or VSS_COMPARE])
    iqm, n, parts = _standing(arms, "final_success", VSS_RIVALS, "{:.2f}")
    return (f"DyLam's final 100-episode goal score has an IQM of {iqm} over the {n} report "
            f"seeds, and the probability that a DyLam run ends higher than a run of each other "
            f"arm is: {parts}")


VSS3V3_COMPARE = os.path.join(DATA, "vss3v3_compare")


def vss3v3_block(group=VSS3V3_COMPARE):
    """``python -m dylam_np.compare docs/data/vss3v3_compare --reference DyLam``: DyLam
    against Balanced in the thesis's 3-against-3 setting."""
    from dylam_np.experiments import compare
    return compare.table_lines(compare.collect([group]), reference="DyLam")


def vss3v3_line(group=None):
    """The sentence of docs/results.md's "In short" on DyLam against Balanced in the 3-against-3 setting: with three
    seeds an arm, each arm's mean final goal score and Move return, and the exact two-sided
    Mann-Whitney p of the goal scores (whose smallest possible value, at full separation, is
    2 / C(6, 3) = 0.10)."""
    import numpy as np
    from dylam_np.experiments import compare, stats
    arms = compare.collect([group or VSS3V3_COMPARE])
    goal = {a: np.array([f["final_success"] for f in runs.values()]) for a, runs in arms.items()}
    move = {a: np.array([f["final_components"]["Move"] for f in runs.values()])
            for a, runs in arms.items()}
    n = len(goal["DyLam"])
    u, p = stats.mann_whitney_exact(goal["DyLam"], goal["Balanced"])
    floor = stats.mann_whitney_exact(np.arange(n) + 10.0, np.arange(n))[1]
    lower = move["DyLam"].mean() < move["Balanced"].mean()
    return (f"DyLam's final 100-episode goal score is {goal['DyLam'].mean():.2f} on average "
            f"over the {n} report seeds against Balanced's {goal['Balanced'].mean():.2f} (DyLam's "
            f"run is the higher in {u:g} of {n * n} pairs; exact Mann-Whitney p = {p:.2f}, where "
            f"{n} seeds a side can give no less than {floor:.2f}), and its Move return is "
            f"{'lower' if lower else 'not lower'} ({move['DyLam'].mean():.3f} against "
            f"{move['Balanced'].mean():.3f})")


VSS3V3_DIAGNOSIS = os.path.join(DATA, "vss3v3_diagnosis")


def vss3v3_diagnosis_block(group=VSS3V3_DIAGNOSIS):
    """``python -m dylam_np.compare docs/data/vss3v3_diagnosis --reference DyLam``: the
    preset's DyLam, its three variants and Balanced on the tuning seeds 1-2."""
    from dylam_np.experiments import compare
    return compare.table_lines(compare.collect([group]), reference="DyLam")


def vss3v3_diagnosis_line(group=None):
    """The sentence of docs/results.md's "In short" on the diagnosis: each arm's mean final goal score over the
    tuning seeds 1-2, the variants of DyLam in the order of the sweep."""
    import numpy as np
    from dylam_np.experiments import compare
    arms = compare.collect([group or VSS3V3_DIAGNOSIS])
    goal = {a: np.mean([f["final_success"] for f in runs.values()]) for a, runs in arms.items()}
    names = {"DyLam_move1": "Move's R_max raised from 0.5 to 1",
             "DyLam_floor": "a floor of 0.1 under every weight",
             "DyLam_auto": "ranges read from the run"}
    parts = [f"{goal[a]:.2f} with {text}" for a, text in names.items()]
    return (f"On the tuning seeds 1-2 at 1M steps the mean goal score is {goal['DyLam']:.2f} "
            f"for the preset's DyLam and {goal['Balanced']:.2f} for Balanced, and "
            + ", ".join(parts[:-1]) + f" and {parts[-1]}")


MO_LUNAR_RIVALS = ("scalar", "uniform", "uniform_thesis", "dylam_thesis", "dylam_auto", "dwa",
                   "lagrangian")


def mo_lunar_standing_line(group=None):
    """The sentence of docs/results.md's "In short" on DyLam against each arm on MO-Gymnasium's Lunar Lander."""
    from dylam_np.experiments import compare
    arms = compare.collect([group or MO_LUNAR_COMPARE], 200.0)
    iqm, n, parts = _standing(arms, "final_return", MO_LUNAR_RIVALS, "{:.1f}")
    return (f"DyLam's final 100-episode return has an IQM of {iqm} over the {n} report seeds, "
            f"and the probability that a DyLam run ends higher than a run of each other arm "
            f"is: {parts}")


RANGES = os.path.join(DATA, "lunar_ranges")


def ranges_block(group=RANGES, compare_group=COMPARE):
    """``python -m dylam_np.compare docs/data/lunar_ranges docs/data/lunar_compare --seeds
    1001-1005``: DyLam with shifted ranges beside every arm, on the same five report seeds."""
    from dylam_np.experiments import compare
    from dylam_np.experiments.sweeps import SWEEPS
    seeds = SWEEPS["lunar-ranges"].seeds
    return compare.table_lines(compare.collect([group, compare_group], 200.0, seeds),
                               reference="dylam")


def compare_reach_line(group=COMPARE):
    """The count in docs/results.md's "In short" of report seeds reaching 200, DyLam's preset and as printed."""
    from dylam_np.experiments.arms import REPORT_SEEDS
    out = {}
    for arm in ("dylam", "dylam_thesis"):
        firsts = [load(s, group, arm)["first_reach"]["200"] for s in REPORT_SEEDS]
        out[arm] = (sum(f is not None for f in firsts), len(firsts), _median_k(firsts))
    (a, n, ma), (b, _, mb) = out["dylam"], out["dylam_thesis"]
    return (f"The main job's DyLam reaches 200 in {a} of {n} of these seeds (median {ma} steps; "
            f"DyLam as printed, {b} of {n}, {mb})")


def compare_facts(group=COMPARE):
    """The numbers results.md's reading of the comparison quotes, from the summaries."""
    import numpy as np
    from dylam_np.runs.run_dir import load_csv
    from dylam_np.experiments.arms import REPORT_SEEDS
    lengths = [load_csv(os.path.join(group, f"uniform__{s}", "metrics.csv"))["length"][-1]
               for s in REPORT_SEEDS]
    land = [load(s, group, "uniform")["final_success"] for s in REPORT_SEEDS]
    w = [load_csv(os.path.join(group, f"dwa__{s}", "weights.csv"))["lambda_Land"]
         for s in REPORT_SEEDS]
    dwa_land = np.mean([x[len(x) // 2:].mean() for x in w])
    return [f"never land ({'0.00 in every seed' if max(land) == 0 else max(land)})",
            f"episodes of {min(lengths):.0f} to {max(lengths):.0f} steps that end in a crash",
            f"Land gets {dwa_land:.3f} of the weight on average over the second half of the runs"]


STATIC_SEARCH = os.path.join(DATA, "lunar_static_search")
PPO_SEARCH = os.path.join(DATA, "lunar_ppo_search")
PPO_SEARCH_SUM = os.path.join(DATA, "lunar_ppo_search_sum")
VSS_COMPARE = os.path.join(DATA, "vss_compare")
VSS_RANGES = os.path.join(DATA, "vss_ranges")
MO_LUNAR_COMPARE = os.path.join(DATA, "mo_lunar_compare")


def static_search_block(group=STATIC_SEARCH):
    """``python -m dylam_np.compare docs/data/lunar_static_search``: the tuned static arm's
    search on the tuning seeds."""
    from dylam_np.experiments import compare
    return compare.table_lines(compare.collect([group], 200.0))


def ppo_search_block(group=PPO_SEARCH):
    """``python -m dylam_np.compare docs/data/lunar_ppo_search``: plain PPO's search on
    Gymnasium's reward, on the tuning seeds, with the per-seed finals."""
    from dylam_np.experiments import compare
    arms = compare.collect([group], 200.0)
    return compare.table_lines(arms) + compare.seed_lines(arms)


def ppo_search_line(group=PPO_SEARCH):
    """results.md's sentence on the search's choice, from its facts."""
    from dylam_np.experiments import arms as arm_sets, compare, stats
    import numpy as np
    runs = compare.collect([group], 200.0)
    finals = {a: [f["final_return"] for f in runs[a].values()] for a in runs}
    best = arm_sets.best_static(finals)
    order = sorted(finals, key=lambda a: -stats.iqm(np.asarray(finals[a])))
    return (f"The search's best by the IQM of the final return over the tuning seeds is {best} "
            f"({stats.iqm(np.asarray(finals[best])):.1f}; the next, {order[1]}, "
            f"{stats.iqm(np.asarray(finals[order[1]])):.1f})")


def vss_compare_block(group=VSS_COMPARE):
    """``python -m dylam_np.compare docs/data/vss_compare``: the soccer task's comparison."""
    from dylam_np.experiments import compare
    return compare.table_lines(compare.collect([group]), reference="dylam")


def vss_ranges_block(group=VSS_RANGES, compare_group=VSS_COMPARE):
    """``python -m dylam_np.compare docs/data/vss_ranges docs/data/vss_compare``."""
    from dylam_np.experiments import compare
    return compare.table_lines(compare.collect([group, compare_group]), reference="dylam")


def mo_lunar_block(group=MO_LUNAR_COMPARE):
    """``python -m dylam_np.compare docs/data/mo_lunar_compare``."""
    from dylam_np.experiments import compare
    return compare.table_lines(compare.collect([group], 200.0), reference="dylam")


def mo_lunar_facts(group=MO_LUNAR_COMPARE):
    """The numbers results.md's reading of the MO-Gymnasium comparison quotes, from the
    summaries: each run's last 100-episode means of the episode length and of each component
    (``r0`` landing, ``r1`` shaping, ``r2`` main fuel, ``r3`` side fuel), and DyLam as
    printed's mean weights over the second half of its runs."""
    import numpy as np
    from dylam_np.experiments.sweeps import SWEEPS
    from dylam_np.runs.run_dir import load_csv
    seeds = SWEEPS["mo-lunar-compare"].seeds

    def last(arm, column):
        return np.array([load_csv(os.path.join(group, f"{arm}__{s}", "metrics.csv"))[column][-1]
                         for s in seeds])

    def span(x, fmt="{:.0f}"):
        return f"{fmt.format(np.min(x))} to {fmt.format(np.max(x))}"

    crashers = ("uniform", "dwa", "dylam_auto")
    fuel = np.concatenate([last(a, c) for a in crashers for c in ("return_r2", "return_r3")])
    length = np.concatenate([last(a, "length") for a in crashers])
    w = [load_csv(os.path.join(group, f"dylam_thesis__{s}", "weights.csv")) for s in seeds]
    half = {k: np.array([x[k][len(x[k]) // 2:].mean() for x in w]) for k in ("lambda_r0", "lambda_r2")}
    return [f"fuel returns of {span(fuel, '{:.1f}')} and episodes of {span(length)} steps",
            f"episodes of {span(last('scalar', 'length'))} steps, main fuel "
            f"{span(last('scalar', 'return_r2'))}",
            f"main-engine fuel {span(half['lambda_r2'], '{:.2f}')} of the weight and landing "
            f"{span(half['lambda_r0'], '{:.2f}')}",
            f"its fuel returns ({span(last('dylam_thesis', 'return_r2'))})",
            f"({span(last('dylam_thesis', 'length'))} steps against "
            f"{span(last('uniform_thesis', 'length'))})",
            f"(mean landing return {span(last('dylam_thesis', 'return_r0'))} against "
            f"{span(last('uniform_thesis', 'return_r0'))})"]


def _optional(name, make, group):
    """``{name: make()}`` once ``group`` is shipped, else nothing."""
    return {name: make()} if os.path.isdir(group) else {}


KERNELS = os.path.join(DATA, "main_job_kernels")
#: The main job's seed 1 on each machine and BLAS kernel it ran on: (label, group, arm).
KERNEL_RUNS = (("Intel Xeon, its own kernel (the earlier reference machine)", GROUP, "dylam"),
               ("AMD EPYC, its own kernel (Haswell)", KERNELS, "dylam_haswell"),
               ("AMD EPYC, OPENBLAS_CORETYPE=Sandybridge", KERNELS, "dylam_sandybridge"),
               ("AMD EPYC, OPENBLAS_CORETYPE=Prescott", KERNELS, "dylam_prescott"))


def kernels_table(runs=KERNEL_RUNS):
    """docs/reproducibility.md's table: the main job (``train lunar``, seed 1, 2M steps) on each
    machine and kernel, from each run's facts, with the spread over them."""
    facts = [(label, load(1, group, name)) for label, group, name in runs]
    rows = ["| where it ran | first 100-episode mean >= 200 | best mean | final mean (landed) "
            "| greedy, 100 episodes | sampled, 100 episodes |", "|---|---|---|---|---|---|"]
    for label, f in facts:
        rows.append(f"| {label} | {_first(f['first_reach']['200'])} | {f['peak_return']:.1f} | "
                    f"{f['final_return']:.1f} ({f['final_success']:.2f}) | "
                    f"{_eval(f['evaluation']['greedy'])} | {_eval(f['evaluation']['sampled'])} |")

    def spread(values, fmt):
        return f"{fmt(min(values))} to {fmt(max(values))}"
    first = [f["first_reach"]["200"] for _, f in facts]
    rows.append(f"| spread over the {len(facts)} | {spread(first, _k)} | "
                f"{spread([f['peak_return'] for _, f in facts], lambda v: f'{v:.1f}')} | "
                f"{spread([f['final_return'] for _, f in facts], lambda v: f'{v:.1f}')} | "
                f"{spread([f['evaluation']['greedy']['mean_return'] for _, f in facts], lambda v: f'{v:.1f}')} | "
                f"{spread([f['evaluation']['sampled']['mean_return'] for _, f in facts], lambda v: f'{v:.1f}')} |")
    return rows


def kernels_line(runs=KERNEL_RUNS):
    """The README's sentence on the main job's spread over the machine settings."""
    facts = [load(1, group, name) for _, group, name in runs]
    greedy = [f["evaluation"]["greedy"]["mean_return"] for f in facts]
    first = [f["first_reach"]["200"] for f in facts]
    return (f"the main job's seed 1 on {len(facts)} machine settings ends with a greedy return of "
            f"{min(greedy):.1f} to {max(greedy):.1f}, first reaching 200 at {_k(min(first))} to "
            f"{_k(max(first))} steps")


def readme_table_header():
    """The README's results table's header. Its DyLam column is the project's presets, not the
    thesis's configuration (``lunar-thesis``): read from the sweeps the rows come from, the
    Lunar Lander rows' (``lunar-compare``, ``mo-lunar-compare``) and the soccer rows'."""
    from dylam_np.experiments.sweeps import SWEEPS

    def preset(name):
        return SWEEPS[name].presets[0]
    assert preset("lunar-compare") == preset("mo-lunar-compare")
    return (f"| comparison | DyLam (`{preset('lunar-compare')}` preset; soccer: "
            f"`{preset('vss-compare')}`, `{preset('vss3v3-compare')}`) | the other arm | reading |")


def readme_table():
    """The README's table of results: per comparison, DyLam's number, the rival's and the
    reading, each computed from docs/data (the exact tests as ``compare`` prints them)."""
    import numpy as np
    from dylam_np.experiments import compare, stats

    def finals(arms, key):
        return {a: np.array([f[key] for f in runs.values()]) for a, runs in arms.items()}

    lunar = compare.collect([COMPARE], 200.0)
    fl = finals(lunar, "final_return")
    iqm = {a: stats.iqm(v) for a, v in fl.items()}
    firsts = {a: [f["first_reach"]["200"] for f in r.values()] for a, r in lunar.items()}
    reach = {a: f"{sum(x is not None for x in v)}/{len(v)}" for a, v in firsts.items()}
    table3 = [a for a in RIVALS if a != "dylam_thesis"]
    separated = all(stats.separation(fl["dylam"], fl[a]) == "x above" for a in table3)
    best = max(table3, key=lambda a: iqm[a])
    p_zoo = stats.mann_whitney_exact(fl["dylam"], fl["scalar_zoo"])[1]
    m = compare.MEASURES["lunar"]
    x, y = compare.ranked_last(compare.first_steps(lunar["dylam"], m, 200.0),
                               compare.first_steps(lunar["scalar_zoo"], m, 200.0))
    p_first = stats.mann_whitney_exact(x, y)[1]
    p_mean = stats.mann_whitney_exact(fl["dylam"], fl["dylam_mean_weights"])[1]
    soccer = finals(compare.collect([VSS_COMPARE]), "final_success")
    p_soccer = [stats.mann_whitney_exact(soccer["dylam"], soccer[a])[1] for a in VSS_RIVALS]
    three = finals(compare.collect([VSS3V3_COMPARE]), "final_success")
    p_three = stats.mann_whitney_exact(three["DyLam"], three["Balanced"])[1]
    mo = finals(compare.collect([MO_LUNAR_COMPARE], 200.0), "final_return")
    mo_best = max((a for a in mo if a != "dylam"), key=lambda a: stats.iqm(mo[a]))
    mo_sep = stats.separation(mo[mo_best], mo["dylam"]) == "x above"
    n = len(fl["dylam"])
    return [
        f"| Lunar Lander, Table 3's PPO ({n} seeds) | {iqm['dylam']:.1f}, 200 in "
        f"{reach['dylam']} | best fixed or rival weighting: {best} {iqm[best]:.1f}, "
        f"{reach[best]}; plain PPO {iqm['scalar']:.1f} | "
        + ("every run above every run of theirs" if separated else "not separated") + " |",
        f"| Lunar Lander, plain PPO tuned with DyLam's budget (RL Zoo's settings won) | {iqm['dylam']:.1f}, 200 in "
        f"{reach['dylam']} | {iqm['scalar_zoo']:.1f}, 200 in {reach['scalar_zoo']} | level at "
        f"the end (p = {p_zoo:.2f}); DyLam reaches 200 sooner (p = {p_first:.2g}) |",
        f"| Lunar Lander, DyLam's mean weights fixed | {iqm['dylam']:.1f} | "
        f"{iqm['dylam_mean_weights']:.1f}, 200 in {reach['dylam_mean_weights']} | moving the "
        f"weights is what helps (p = {p_mean:.2g}) |",
        f"| Robot soccer alone, DDPG ({len(soccer['dylam'])} seeds) | goal score "
        f"{stats.iqm(soccer['dylam']):.2f} | six rivals, "
        f"{min(stats.iqm(soccer[a]) for a in VSS_RIVALS):.2f} to "
        f"{max(stats.iqm(soccer[a]) for a in VSS_RIVALS):.2f} | "
        + ("no arm separated" if min(p_soccer) > 0.05 else "separated from some")
        + f" (p >= {min(p_soccer):.2f}) |",
        f"| Robot soccer, 3 against 3 ({len(three['DyLam'])} seeds) | "
        f"{three['DyLam'].mean():.2f} (mean) | Balanced {three['Balanced'].mean():.2f} | "
        f"DyLam trails; not separated (p = {p_three:.2f}) |",
        f"| MO-Gymnasium's Lunar Lander ({len(mo['dylam'])} seeds) | "
        f"{stats.iqm(mo['dylam']):.1f} | {mo_best} {stats.iqm(mo[mo_best]):.1f} | DyLam loses"
        + (" (every run below every run of theirs)" if mo_sep else "") + " |",
    ]


def results_blocks():
    """Every block and table row of docs/results.md this script prints, by name."""
    return {"fig15": fig15_block(), "main_1m": main_1m_block(), "thesis_2m": thesis_2m_block(),
            "configs": configs_rows(), "main_2m": main_2m_rows(), "tau995_2m": tau995_2m_lines(),
            "main_2m_text": [main_2m_line()],
            "ablation": ablation_block(), "auto_ranges": auto_ranges_block(),
            "agents_1m": [agents_1m_line()], "compare": compare_block(),
            "compare_seeds": compare_seed_block(),
            "compare_text": compare_facts(), "ranges": ranges_block(), "fig16": [fig16_line()], "thesis_2m_eval": thesis_2m_eval_lines(),
            "static_search": static_search_block(),
            **_optional("ppo_search", ppo_search_block, PPO_SEARCH),
            **_optional("ppo_search_text", lambda: [ppo_search_line()], PPO_SEARCH),
            **_optional("ppo_search_sum", lambda: ppo_search_block(PPO_SEARCH_SUM),
                        PPO_SEARCH_SUM),
            **_optional("ppo_search_sum_text", lambda: [ppo_search_line(PPO_SEARCH_SUM)],
                        PPO_SEARCH_SUM),
            **_optional("vss_compare", vss_compare_block, VSS_COMPARE),
            **_optional("vss_ranges", vss_ranges_block, VSS_RANGES),
            **_optional("vss3v3_compare", vss3v3_block, VSS3V3_COMPARE),
            **_optional("soccer_vss_grid", soccer_vss_grid_block, SOCCER_VSS_GRID),
            **_optional("vss3v3_diagnosis", vss3v3_diagnosis_block, VSS3V3_DIAGNOSIS),
            **_optional("mo_lunar", mo_lunar_block, MO_LUNAR_COMPARE),
            **_optional("mo_lunar_text", mo_lunar_facts, MO_LUNAR_COMPARE)}


def main():
    print("[kernels]\n" + "\n".join(kernels_table()) + "\n")
    for line in headline_lines() + [main_1m_line()] + soccer_lines() + readme_bullets() \
            + [soccer_tau_line()]:
        print(line)
    for name, lines in results_blocks().items():
        print(f"\n[{name}]")
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
