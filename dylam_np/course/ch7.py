"""Chapter 7's demonstrations: DyLam against its rivals, read off the shipped run summaries.

The rivals are ``dylam_np.weighting``'s classes (``dwa.py``, ``lagrangian.py``), the statistics
``dylam_np.experiments.stats``' and the comparison table ``dylam_np.compare``'s; nothing here
re-implements them. This module drives the student's versions of the rivals as the classes
are driven (``toy_weights``), shows the written-out solutions (``show_solutions``) and prints
the tables the notebook reads: each run's first step at 200, the weights each method gave,
the components' returns at the end, and DyLam's margin over its printed version on two sets
of seeds.

Run directories are ``docs/data/<sweep>/<arm>__<seed>`` summaries (``facts.json``,
``metrics.csv``, ``weights.csv``: one row per about 17k steps, the mean of the weights over
those steps' updates).
"""
import json
import os

import numpy as np

from ..experiments import stats
from ..runs.run_dir import load_csv

#: The components of each run's last 100 episodes that section 6 prints.
LAST_COLUMNS = ("length", "return_Land", "return_Power_X", "return_Power_Y", "return_Y")


def run_dirs(top, arm, seeds):
    """The summaries ``top/<arm>__<seed>`` of ``arm``'s runs, one per seed, as strings."""
    return [os.path.join(str(top), f"{arm}__{s}") for s in seeds]


# ------------------------------------------------------------------ section 1

#: Where section 1's three components end: at R_max, short of it, and near R_min.
TOY_FINAL = (1.0, 0.6, 0.1)


def toy_returns(episodes=60, noise=0.03, seed=0):
    """Section 1's made-up stream ``[episodes, 3]`` on the range [0, 1]: the first component
    is learned by the middle of the stream (then stays at 1, its R_max), the second slowly
    (to 0.6), the third not at all (0.1), each with Gaussian noise of scale ``noise``."""
    rng = np.random.default_rng(seed)
    progress = np.linspace(0, 1, episodes)
    first, second, third = TOY_FINAL
    returns = np.stack([np.minimum(first, 2.0 * progress), second * progress,
                        np.full(episodes, third)], axis=1)
    return returns + rng.normal(scale=noise, size=returns.shape)


# ------------------------------------------------------------------ section 1's exercises

def toy_weights(dwa_weights, lagrangian_update, returns, r_min, r_max, queue_len,
                temperature=2.0, lr=0.05, delta=1e-3):
    """The weights after the last episode of ``returns[T, N]`` (oldest first) of a student's
    Dynamic Weight Average and Lagrange multipliers, driven as ``DynamicWeightAverage`` and
    ``LagrangianWeights`` are after every episode: DWA on the last ``2 E`` episodes once that
    many are in (uniform before), one multiplier step on the mean of the last ``E`` from the
    ``E``-th episode on, from ``mu = 1``. Returns ``{"DWA": weights, "Lagrangian": weights}``."""
    returns = np.asarray(returns, dtype=np.float64)
    n, E = returns.shape[1], queue_len
    dwa = (dwa_weights(returns[-2 * E:], r_min, r_max, temperature, delta)
           if len(returns) >= 2 * E else np.full(n, 1.0 / n))
    mu, lagrangian = np.ones(n), np.full(n, 1.0 / n)
    for k in range(E, len(returns) + 1):
        mu, lagrangian = lagrangian_update(mu, returns[k - E:k].mean(axis=0), r_min, r_max, lr)
    return {"DWA": np.asarray(dwa), "Lagrangian": np.asarray(lagrangian)}


def show_solutions(checks, renames=()):
    """Display each checker's written-out solution in a folded ``<details>`` block, under the
    name of its stub (``renames``: solution -> stub), then run the same check on it."""
    from IPython.display import Markdown, display

    from .solutions import SOLUTIONS
    from .exercises import attempt, solution_source

    for check in checks:
        name = check.__name__
        display(Markdown(f"<details><summary>Solution: <code>{name}</code></summary>\n\n"
                         f"```python\n{solution_source(name, renames)}```\n</details>"))
        attempt(check, SOLUTIONS[name])


# ------------------------------------------------------------------ section 3: reached 200

def first_reach(runs, target=200.0):
    """Each run's first step at ``target`` (None: never), sorted, the runs that never reach
    it last: ``runs`` is ``{seed: facts}`` (``experiments.compare.collect``)."""
    firsts = [facts["first_reach"][f"{target:g}"] for facts in runs.values()]
    return sorted(firsts, key=lambda x: (x is None, x or 0))


def print_first_reach(arms, names, target=200.0):
    """Per arm of ``names``: its runs' first steps at ``target``, sorted, the middle one or two
    (the median's) marked with ``*``; returns ``{arm: sorted first steps}``."""
    out = {}
    for arm in names:
        firsts = first_reach(arms[arm], target)
        n = len(firsts)
        middle = {(n - 1) // 2, n // 2}
        shown = [("never" if x is None else f"{x / 1e3:.0f}k") + ("*" if k in middle else "")
                 for k, x in enumerate(firsts)]
        print(f"{arm:<13} {sum(x is not None for x in firsts)}/{n} reach {target:g}: "
              + " ".join(shown))
        out[arm] = firsts
    return out


# ------------------------------------------------------------------ section 6: the last episodes

def last_episodes(arms, dirs_of, columns=LAST_COLUMNS):
    """Per arm, the IQM over its runs of each column's last row of ``metrics.csv`` (a row is
    the mean of the last 100 episodes); prints the table, returns ``{arm: {column: value}}``."""
    print(f"{'arm':<14}{'length':>8}{'Land':>8}{'Power_X':>9}{'Power_Y':>9}{'Y':>7}   "
          "(IQM over the seeds of each run's last 100 episodes)")
    last = {}
    for arm in arms:
        rows = [load_csv(os.path.join(d, "metrics.csv")) for d in dirs_of(arm)]
        last[arm] = v = {k: stats.iqm([r[k][-1] for r in rows]) for k in columns}
        print(f"{arm:<14}{v['length']:8.0f}{v['return_Land']:8.2f}{v['return_Power_X']:9.3f}"
              f"{v['return_Power_Y']:9.3f}{v['return_Y']:7.2f}")
    return last


#: MO-Gymnasium's Lunar Lander components, as its runs' metrics.csv names them.
MO_COLUMNS = (("length", "length"), ("return_r0", "landing"), ("return_r1", "shaping"),
              ("return_r2", "main fuel"), ("return_r3", "side fuel"))


def last_rows(arms, dirs_of, columns=MO_COLUMNS):
    """Like ``last_episodes`` for any columns, ``((column, header), ...)``: per arm, the IQM
    over its runs of each column's last 100-episode mean; prints the table, returns
    ``{arm: {column: value}}``."""
    print(f"{'arm':<16}" + "".join(f"{h:>11}" for _, h in columns)
          + "   (IQM over the seeds of each run's last 100 episodes)")
    last = {}
    for arm in arms:
        rows = [load_csv(os.path.join(d, "metrics.csv")) for d in dirs_of(arm)]
        last[arm] = v = {k: stats.iqm([r[k][-1] for r in rows]) for k, _ in columns}
        print(f"{arm:<16}" + "".join(f"{v[k]:11.1f}" for k, _ in columns))
    return last


# ------------------------------------------------------------------ section 7: the weights

def weights_of(dirs):
    """The ``weights.csv`` of each run: ``[{"step": ..., "lambda_<name>": ...}]``."""
    return [load_csv(os.path.join(d, "weights.csv")) for d in dirs]


def second_half_weights(dirs):
    """``{component: mean weight over the second half of the runs' rows, mean over runs}``."""
    w = weights_of(dirs)
    names = [k for k in w[0] if k.startswith("lambda_")]
    return {k[len("lambda_"):]: float(np.mean([x[k][len(x[k]) // 2:].mean() for x in w]))
            for k in names}


def weight_facts(dirs, component="Land", at_step=200_000):
    """What section 7 reads off a weight figure: ``second_half`` (``second_half_weights``),
    ``at_step``: ``component``'s weight at that step (interpolated, mean over runs), and
    ``moves``: how far the weight vector moves from one row to the next in the second half
    (the sum over components of each change's size, mean over rows and runs)."""
    w = weights_of(dirs)
    names = [k for k in w[0] if k.startswith("lambda_")]
    moves = [np.abs(np.diff(np.stack([x[k][len(x[k]) // 2:] for k in names], axis=1),
                            axis=0)).sum(axis=1).mean() for x in w]
    return {"second_half": second_half_weights(dirs),
            "at_step": float(np.mean([np.interp(at_step, x["step"], x[f"lambda_{component}"])
                                      for x in w])),
            "moves": float(np.mean(moves))}


def print_weight_table(dirs_of, arms, component="Land", at_step=200_000):
    """One row per arm: each component's mean weight over the second half of the runs, then
    ``component``'s weight at ``at_step`` and how far the weights move per row (``weight_facts``).
    Returns ``{arm: weight_facts}``."""
    facts = {arm: weight_facts(dirs_of(arm), component, at_step) for arm in arms}
    names = list(next(iter(facts.values()))["second_half"])
    print("mean weight over the second half of the runs (mean over seeds); "
          f"{component} at {at_step / 1e3:.0f}k steps; how far the weights move per row (~17k steps)")
    print(f"{'arm':<13}" + "".join(f"{n:>10}" for n in names)
          + f"{component + ' ' + f'{at_step / 1e3:.0f}k':>11}{'moves':>7}")
    for arm, f in facts.items():
        print(f"{arm:<13}" + "".join(f"{f['second_half'][n]:10.3f}" for n in names)
              + f"{f['at_step']:11.3f}{f['moves']:7.3f}")
    return facts


# ------------------------------------------------------------------ sections 9 and 12

def final_returns(runs, key="final_return"):
    """The runs' ``key`` (``experiments.compare.collect``'s ``{seed: facts}``) as an array, in seed order."""
    return np.array([runs[s][key] for s in sorted(runs)], dtype=np.float64)


def margin(arms, arm, reference="dylam", key="final_return"):
    """``reference`` against ``arm`` on the runs of ``arms``: both arms' IQM of ``key`` and
    ``P(reference > arm)`` with its 95% interval (the table's seeded bootstrap)."""
    ref, other = final_returns(arms[reference], key), final_returns(arms[arm], key)
    p, low, high = stats.probability_of_improvement_ci(ref[:, None], other[:, None], reps=2000,
                                                       seed=0)
    return {"seeds": sorted(arms[reference]), "iqm": (stats.iqm(ref), stats.iqm(other)),
            "p": (p, low, high)}


def print_margins(seed_sets, arm, reference="dylam"):
    """``margin`` of ``reference`` over ``arm`` on each ``{label: arms}`` of ``seed_sets``,
    one line each; returns ``{label: margin}``."""
    out = {}
    for label, arms in seed_sets.items():
        m = out[label] = margin(arms, arm, reference)
        (a, b), (p, low, high) = m["iqm"], m["p"]
        print(f"{label}: IQM final return {reference} {a:.1f}, {arm} {b:.1f}; "
              f"P({reference} > {arm}) = {p:.2f} [{low:.2f}, {high:.2f}]")
    return out


def zero_weight_updates(dirs, component="Move"):
    """Per run, the number of weight updates at which ``component``'s weight was exactly 0
    (``facts.json``'s ``weights.zero``)."""
    out = []
    for d in dirs:
        with open(os.path.join(d, "facts.json")) as f:
            out.append(json.load(f)["weights"]["zero"][component])
    return out


def weight_update_totals(dirs):
    """Per run, the total number of weight updates (``facts.json``'s ``weights.updates``): what
    ``zero_weight_updates``' counts are out of."""
    out = []
    for d in dirs:
        with open(os.path.join(d, "facts.json")) as f:
            out.append(json.load(f)["weights"]["updates"])
    return out
