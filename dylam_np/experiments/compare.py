"""Arms compared under one protocol: ``python -m dylam_np.compare DIR [DIR ...]``.

    python -m dylam_np.compare runs/sweep_lunar_compare            # the runs themselves
    python -m dylam_np.compare docs/data/lunar_compare --reference dylam
    python -m dylam_np.compare docs/data/lunar_ranges docs/data/lunar_compare --seeds 1001-1005

Each ``DIR`` holds ``<arm>__<seed>`` directories: run directories, or their shipped
summaries with ``facts.json`` (``run_summary --target 200``). Per arm, over its seeds, this
prints (docs/experiments.md, "The protocol"):

* Lunar Lander: the final 100-episode mean return, the landing rate at the end, and the
  mean return over every episode (``auc``, the area under the learning curve per episode);
  the soccer task (``MEASURES``): the final goal score (the 100-episode mean of +1 for a
  goal, -1 for one conceded, 0 for a timeout), the final Move return and the mean goal
  score over every episode. Each is the interquartile mean over runs with its 95%
  stratified-bootstrap interval (``experiments.stats.iqm``, ``experiments.stats.stratified_bootstrap_ci``,
  rliable's definitions);
* how many runs reach ``--target`` (a 100-episode mean return, or goal score) and the
  median first step (a run that never does counts as later than any); for another
  environment's runs only with an explicit ``--target``, 200 being Lunar Lander's;
* the probability that a run of ``--reference`` ends higher (return, or goal score) than a
  run of the arm (``experiments.stats.probability_of_improvement``), with its interval, or
  "full separation" where every run of one ends above every run of the other;
* under the table, each arm's per-seed values, and the exact two-sided p-values of the
  Mann-Whitney U test and of a permutation test of the mean difference against the
  reference (``experiments.stats.mann_whitney_exact``, ``permutation_test``), which hold for
  the handful of seeds an arm has where a bootstrap interval does not.

The numbers are exact, from every episode (a summary's ``facts.json`` holds them); the
bootstrap is seeded (``--seed``), so the same files print the same table. Writes nothing.
An arm whose runs are of different environments is refused (exit 2, one line).
"""
import json
import os
import sys

import numpy as np

from . import stats
from ..runs.errors import UsageError
from ..runs.options import ArgumentParser, nonblank, positive_int, report
from ..runs.run_dir import success_column, METRICS, is_summary, read_config, read_table
from .summaries import FACTS
from .measures import SUCCESS_TARGETS, episode_facts

#: What each kind of run is compared on: (facts key, header, format) per column, the facts
#: whose first reach is counted and its default target, and the number the probability of
#: improvement compares. A run is ``soccer`` if its success rate is the goal score.
MEASURES = {
    "lunar": {"shown": (("final_return", "final return", "{:.1f}"),
                        ("final_success", "landed", "{:.2f}"),
                        ("auc_return", "auc", "{:.1f}")),
              "reach": "first_reach", "target": 200.0, "improve": "final_return"},
    "soccer": {"shown": (("final_success", "goal score", "{:.2f}"),
                         ("final_components.Move", "Move return", "{:.3f}"),
                         ("auc_success", "auc goal", "{:.2f}")),
               "reach": "first_success", "target": 0.5, "improve": "final_success"},
}
METRICS_SHOWN = MEASURES["lunar"]["shown"]


def measure_of(facts):
    """``soccer`` for a run whose success rate is the goal score, else ``lunar``."""
    return "soccer" if facts.get("success_key") == "goal" else "lunar"


def fact(facts, key):
    """``facts[key]``, with ``a.b`` reading ``facts[a][b]``; NaN where there is none."""
    for part in key.split("."):
        facts = facts.get(part, {}) if isinstance(facts, dict) else {}
    return facts if isinstance(facts, (int, float)) else np.nan


def run_facts(path, target=None, window=100):
    """A run's (or a summary's) facts: ``facts.json`` when the directory has one holding
    ``target``'s first reach (its measure's default target when None), else
    ``episode_facts`` of its ``metrics.csv``."""
    facts_path = os.path.join(path, FACTS)
    if os.path.isfile(facts_path):
        with open(facts_path) as f:
            facts = json.load(f)
        m = MEASURES[measure_of(facts)]
        t = m["target"] if target is None else target
        if f"{t:g}" in facts.get(m["reach"], {}) and "auc_return" in facts:
            return facts
    if is_summary(read_config(path)):  # its metrics.csv is smoothed: no exact facts in it
        raise UsageError(f"{path!r} is a summary without the facts of --target "
                         f"{'(its default)' if target is None else f'{target:g}'}: summarise "
                         "its run with run_summary --target 200 (soccer summaries hold the "
                         "goal score's first reach of " + ", ".join(map(str, SUCCESS_TARGETS))
                         + ")")
    metrics = read_table(path, METRICS)
    if metrics is None or metrics["step"].size < window:
        raise UsageError(f"{path!r} has fewer than {window} episodes: nothing to compare")
    kind = "soccer" if success_column(metrics) == "goal" else "lunar"
    t = MEASURES[kind]["target"] if target is None else target
    if kind == "lunar":
        return episode_facts(metrics, window, (t,))
    return episode_facts(metrics, window, (), tuple(sorted(set(SUCCESS_TARGETS) | {t})))


def is_lunar(env_id):
    """Whether ``env_id`` is a Lunar Lander (this project's or MO-Gymnasium's), whose
    100-episode mean return of 200 is the default ``--target``."""
    return "lunar" in str(env_id).lower()


def run_env(path):
    """The environment of a run or summary directory (its config.json's ``env``), or None."""
    try:
        return read_config(path).get("env")
    except (OSError, ValueError, UsageError):
        return None


def collect(dirs, target=None, seeds=None):
    """``{arm: {seed: facts}}`` from every ``<arm>__<seed>`` directory under ``dirs`` (only
    ``seeds``' when given); each run's facts hold its environment under ``"env"``.
    ``UsageError`` for an arm whose runs are of different environments: pooling them would
    average unlike returns."""
    arms = {}
    for top in dirs:
        if not os.path.isdir(top):
            raise UsageError(f"{top!r} is not a directory")
        for name in sorted(os.listdir(top)):
            arm, sep, seed = name.rpartition("__")
            if not sep or not seed.isdigit() or not os.path.isdir(os.path.join(top, name)):
                continue
            if seeds is not None and int(seed) not in seeds:
                continue
            if int(seed) in arms.get(arm, {}):
                raise UsageError(f"{arm}__{seed} is in two of the directories given")
            facts = dict(run_facts(os.path.join(top, name), target))
            facts["env"] = run_env(os.path.join(top, name))
            arms.setdefault(arm, {})[int(seed)] = facts
    if not arms:
        raise UsageError(f"no <arm>__<seed> directories under {', '.join(map(repr, dirs))}")
    for arm, runs in arms.items():
        envs = {}
        for seed, f in runs.items():
            envs.setdefault(f["env"], seed)
        if len(envs) > 1:
            (a, sa), (b, sb) = list(envs.items())[:2]
            raise UsageError(f"arm {arm!r} mixes environments: seed {sa} is of {a!r}, seed "
                             f"{sb} of {b!r}; give each environment's runs an arm name of "
                             "their own")
    kinds = {measure_of(f) for runs in arms.values() for f in runs.values()}
    if len(kinds) > 1:
        raise UsageError("the directories mix Lunar Lander and soccer runs; compare each "
                         "task on its own")
    return arms


#: Fewer runs than this and the IQM is the mean (3) or the median (4), and a bootstrap
#: interval is little more than the runs' range: the cell says so instead.
MIN_RUNS_FOR_CI = 5


def _interval(values, reps, seed, fmt):
    n = len(values)
    if n < MIN_RUNS_FOR_CI:
        what = {1: "one run", 4: "median of 4"}.get(n, f"mean of {n}")
        centre = np.median(values) if n == 4 else np.mean(values)
        return f"{fmt.format(centre)} ({what})"
    point, low, high = stats.stratified_bootstrap_ci(np.asarray(values)[:, None], stats.iqm,
                                                     reps=reps, seed=seed)
    return f"{fmt.format(point)} [{fmt.format(low)}, {fmt.format(high)}]"


def _improvement_cell(ref, mine, reps, seed):
    """P(reference > arm) with its interval, or "full separation" where every run of one
    is above every run of the other (the bootstrap interval is then one point), or no
    interval where either arm has fewer than ``MIN_RUNS_FOR_CI`` runs."""
    p, low, high = stats.probability_of_improvement_ci(ref[:, None], mine[:, None], reps=reps,
                                                       seed=seed)
    if stats.separation(ref, mine):
        return f"{p:.2f}, full separation"
    if min(ref.size, mine.size) < MIN_RUNS_FOR_CI:   # a bootstrap of 3 runs is their range
        return f"{p:.2f}"
    return f"{p:.2f} [{low:.2f}, {high:.2f}]"


def first_steps(runs, m, target):
    """Each run's first step at ``target``, a run that never reaches it as ``inf``."""
    return np.array([np.inf if (x := f[m["reach"]][f"{target:g}"]) is None else x
                     for f in runs.values()], dtype=float)


def ranked_last(*samples):
    """The samples with every ``inf`` replaced by one value above every finite step, so that
    a rank test counts a run that never reaches the target as later than any that does (the
    nevers tie among themselves)."""
    finite = np.concatenate([s[np.isfinite(s)] for s in samples] + [np.zeros(1)])
    return [np.where(np.isfinite(s), s, finite.max() + 1.0) for s in samples]


def seed_lines(arms, reference=None, target=None):
    """Under the table: each arm's per-seed values of the compared measure, and against the
    reference the exact two-sided p-values of the Mann-Whitney U test and of the permutation
    test of the mean difference (``experiments.stats``), which hold for a handful of seeds;
    then the Mann-Whitney test of the first step at ``target``, where a run that never
    reaches it ranks after every run that does (only where ``shows_reach``)."""
    m = MEASURES[measure_of(next(iter(next(iter(arms.values())).values())))]
    reach = shows_reach(arms, target)
    target = m["target"] if target is None else target
    key, fmt = m["improve"], {"final_return": "{:.1f}", "final_success": "{:.2f}"}[m["improve"]]
    lines = [f"per seed ({key}):"]
    for arm, runs in arms.items():
        lines.append(f"  {arm:<22}" + "  ".join(f"{seed}: {fmt.format(fact(f, key))}"
                                               for seed, f in runs.items()))
    if reference:
        if reference not in arms:
            raise UsageError(f"--reference {reference!r} is not an arm here "
                             f"(arms: {', '.join(arms)})")
        ref = np.array([fact(f, key) for f in arms[reference].values()])
        ref_first = first_steps(arms[reference], m, target)
        lines.append(f"exact two-sided tests of {reference} against each arm: {key} (U: the "
                     f"pairs of runs where {reference}'s is higher)" + (
                         f", and the first step at {target:g} (a run that never reaches it "
                         "counts as later than any):" if reach else ":"))
        for arm, runs in arms.items():
            if arm == reference:
                continue
            mine = np.array([fact(f, key) for f in runs.values()])
            u, p_u = stats.mann_whitney_exact(ref, mine)
            d, p_d = stats.permutation_test(ref, mine)
            a, b = ranked_last(ref_first, first_steps(runs, m, target))
            u_first, p_first = stats.mann_whitney_exact(a, b)
            lines.append(f"  {arm:<22}Mann-Whitney U {u:g} of {ref.size * mine.size}, p = "
                         f"{p_u:.3g}; mean difference {fmt.format(d)}, permutation p = "
                         f"{p_d:.3g}" + (f"; first step later in {u_first:g} of "
                                         f"{ref.size * mine.size} pairs, p = {p_first:.3g}"
                                         if reach else ""))
    return lines


def _steps(x):
    return f"{x / 1000:.0f}k"


def shows_reach(arms, target=None):
    """Whether the table has its "reached" column: with an explicit ``target``, for soccer
    runs, and for Lunar Lander runs (the default target of 200 is theirs); not for the
    default target of any other environment's runs."""
    runs = [f for r in arms.values() for f in r.values()]
    if target is not None or measure_of(runs[0]) == "soccer":
        return True
    return all(f.get("env") is None or is_lunar(f["env"]) for f in runs)


def table_lines(arms, reference=None, target=None, reps=2000, seed=0):
    """The comparison table (see the module docstring), one line per arm; the "reached"
    column only where ``shows_reach``."""
    m = MEASURES[measure_of(next(iter(next(iter(arms.values())).values())))]
    reach = shows_reach(arms, target)
    target = m["target"] if target is None else target
    width, name_width = 26, max([15] + [len(a) + 1 for a in arms])
    head = f"{'arm':<{name_width}}{'runs':>5}"
    head += "".join(f"{h:>{width}}" for _, h, _ in m["shown"])
    head += f"{f'reached {target:g}':>22}" if reach else ""
    if reference:
        head += f"{f'P({reference} > arm)':>{width}}"
    lines = [f"IQM over runs [95% stratified-bootstrap CI, {reps} replicates; with fewer than "
             f"{MIN_RUNS_FOR_CI} runs, their mean or median and no interval]; final: the last 100 "
             "episodes", head]
    ref = None
    if reference:
        if reference not in arms:
            raise UsageError(f"--reference {reference!r} is not an arm here "
                             f"(arms: {', '.join(arms)})")
        ref = np.array([fact(f, m["improve"]) for f in arms[reference].values()])
    for arm, runs in arms.items():
        facts = list(runs.values())
        cells = []
        for key, _, fmt in m["shown"]:
            values = [fact(f, key) for f in facts]
            cells.append(_interval(values, reps, seed, fmt) if all(np.isfinite(values))
                         else "n/a")
        firsts = [f[m["reach"]][f"{target:g}"] for f in facts]
        median = np.median([x if x is not None else np.inf for x in firsts])
        reached = (f"{sum(x is not None for x in firsts)}/{len(firsts)}, "
                   + (_steps(median) if np.isfinite(median) else "never"))
        line = f"{arm:<{name_width}}{len(facts):>5}"
        line += "".join(f"{c:>{width}}" for c in cells)
        line += f"{reached:>22}" if reach else ""
        if ref is not None and arm != reference:
            mine = np.array([fact(f, m["improve"]) for f in facts])
            line += f"{_improvement_cell(ref, mine, reps, seed):>{width}}"
        lines.append(line)
    return lines


def main(argv=None):
    from .sweep import seed_list
    p = ArgumentParser(prog="python -m dylam_np.compare", description=__doc__.split("\n")[0])
    p.add_argument("dirs", nargs="+", type=nonblank, metavar="DIR",
                   help="directories of <arm>__<seed> run directories or summaries")
    p.add_argument("--reference", help="the arm whose probability of improvement over each "
                   "other arm is printed (default dylam, if there is one)")
    p.add_argument("--target", type=float, default=None,
                   help="the level whose first reach is counted: the 100-episode mean return "
                   "of a Lunar Lander run (default 200) or the goal score of a soccer run "
                   "(0.5, 0.7 or 0.9; default 0.5)")
    p.add_argument("--seeds", type=seed_list, default=None,
                   help="only these seeds: N (1..N), A-B or A,B,... (default every seed found)")
    p.add_argument("--reps", type=positive_int, default=2000, help="bootstrap replicates")
    p.add_argument("--seed", type=int, default=0, help="the bootstrap's seed (default 0)")
    try:
        args = p.parse_args(argv)
        if args.target is not None and not np.isfinite(args.target):
            raise UsageError(f"--target must be a finite number, got {args.target}")
        arms = collect(args.dirs, args.target, args.seeds)
        reference = args.reference or ("dylam" if "dylam" in arms else None)
        lines = table_lines(arms, reference, args.target, args.reps, args.seed)
        lines += [""] + seed_lines(arms, reference, args.target)
    except (UsageError, ValueError) as e:
        return report(p.prog, e)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
