"""Small summaries of run directories, to ship with the repository: ``python -m dylam_np.run_summary``.

    python -m dylam_np.run_summary --out docs/data/ppo_lunar runs/bench_ppo_lunar/dylam__1 ...

A run directory holds one row per episode and per iteration (megabytes per run, and not
committed); a figure needs a few hundred points per curve. For each run this writes a
directory of the same name under ``--out`` holding

    metrics.csv   at ``points`` steps: the running mean over ``window`` episodes of every
                  column of the run's metrics.csv (the original return, each component's
                  return, the length, the success flag), as the thesis's figures smooth it
    weights.csv   each lambda_i at ``points`` steps (the value in force at that step)
    losses.csv    each loss at ``points`` steps (the mean of the iterations since the
                  previous point), and ``<loss>_rolling_std``: the standard deviation of
                  the policy loss over the last ``loss_window`` iterations (Figs. 18b, 19b)
    config.json   the run's configuration (without its path on the machine that ran it)
    facts.json    the numbers a text quotes, exact, from the run's own per-episode rows
                  (``facts``): the final and peak ``window``-episode mean return and success
                  rate, ``best.npz``'s mean and step, the first step at which the mean
                  reaches each ``--target``, the policy loss's variance over the run and
                  within ``loss_window``-iteration windows, how many updates set each weight
                  to 0, and with ``--evaluate N`` what
                  ``evaluate`` reports for N episodes of each policy

in the format of a run directory, so ``runs.run_format.load_csv`` reads it and the plotting code of
``figures/curves.py`` draws it (already smoothed: with ``window=1``).

Every run is read and checked, and every summary made, before anything is written: a
damaged file, a summary given as a run (its config.json has no ``out``), two runs of the
same name (their summaries would be one directory), or an ``--out`` that would write over
a run directory, is one line on stderr with exit code 2, and nothing is written.
"""
import argparse
import json
import os
import sys

import numpy as np

from ..runs.env_contract import EnvContractError, EnvStepError, broken_env_message
from ..runs.errors import NonFinitePolicy, UsageError
from ..runs.options import ArgumentParser, nonblank, positive_int, report
from ..runs.locking import DirLock
from ..runs.smoothing import curve_on_grid, rolling_std_on_grid
from .measures import episode_facts, policy_loss_variance
from ..runs.run_dir import (CHECKPOINT, CONFIG, LOSSES, METRICS, WEIGHTS, NotARunDirectory,
                      atomic_write, best_so_far, config_text, is_summary, read_config,
                      read_tables)

POLICY_LOSSES = ("actor_loss", "policy_loss")
FACTS = "facts.json"
#: What a summary must say about its run: the figures group runs by them (thesis_figures).
SUMMARY_KEYS = ("env", "weighting", "seed")


def at_least_2(text):
    """argparse type of ``--points``: a curve needs two points."""
    value = positive_int(text)
    if value < 2:
        raise argparse.ArgumentTypeError(f"expected an integer >= 2, got {text!r}")
    return value


def _csv_text(columns):
    names = list(columns)
    rows = np.column_stack([columns[n] for n in names])
    return "".join([",".join(names) + "\n"] + [
        ",".join("" if np.isnan(x) else f"{x:.7g}" for x in row) + "\n" for row in rows])


def _grid(steps, points):
    return np.unique(np.linspace(steps[0], steps[-1], points).round())


def summarise_metrics(m, points, window):
    steps = m["step"]
    grid = _grid(steps, points)
    return {"step": grid, **{k: curve_on_grid(steps, v, grid, window)
                             for k, v in m.items() if k != "step"}}


def summarise_weights(w, points):
    grid = _grid(w["step"], points)
    idx = np.searchsorted(w["step"], grid, side="right") - 1  # the update in force
    return {"step": grid, **{k: v[idx] for k, v in w.items() if k != "step"}}


def summarise_losses(lo, points, loss_window):
    steps = lo["step"]
    grid = _grid(steps, points)
    # bin b holds the iterations after grid[b-1] up to grid[b]
    bins = np.searchsorted(grid, steps, side="left")
    out = {"step": grid}
    for name, col in lo.items():
        if name == "step":
            continue
        ok = np.isfinite(col)
        sums = np.bincount(bins[ok], col[ok], minlength=len(grid))
        counts = np.bincount(bins[ok], minlength=len(grid))
        with np.errstate(invalid="ignore"):
            out[name] = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
        if name in POLICY_LOSSES and ok.sum() >= loss_window:
            out[f"{name}_rolling_std"] = rolling_std_on_grid(steps, col, grid, loss_window)
    return out


def loss_facts(run_dir, loss_window=50):
    """The policy loss's variance over the whole run and within ``loss_window``-iteration
    windows (``experiments.measures.policy_loss_variance``, Figs. 18b and 19b), from every
    iteration of ``run_dir``; None where there are too few iterations."""
    whole, windows = policy_loss_variance([run_dir], loss_window)[0]
    return {"window": loss_window,
            "variance": float(whole) if np.isfinite(whole) else None,
            "window_variance": float(windows) if np.isfinite(windows) else None}


def weight_facts(weights):
    """How many updates a run's ``weights.csv`` has, and at how many of them each lambda is
    exactly 0 (DyLam annuls a component it counts as mastered)."""
    names = [k for k in weights if k.startswith("lambda_")]
    return {"updates": int(weights["step"].size),
            "zero": {k[len("lambda_"):]: int(np.sum(weights[k] == 0)) for k in names}}


def check_targets(targets):
    """``UsageError`` for a target that is not a finite number, as ``compare`` refuses it (no
    mean return ever reaches NaN, and every one reaches -inf)."""
    for target in targets:
        if not np.isfinite(target):
            raise UsageError(f"--target must be a finite number, got {target}")


def facts(run_dir, metrics, window=100, targets=(), evaluate_episodes=0, loss_window=50,
          weights=None):
    """The numbers of ``facts.json`` (see the module docstring): ``episode_facts`` of the
    run's ``metrics``, ``best.npz``'s mean, which the training loop tracks once per
    iteration, the policy loss's variances (``loss_facts``), and with ``evaluate_episodes``
    what ``evaluate`` reports for each policy."""
    check_targets(targets)
    if metrics["step"].size < window:
        raise UsageError(f"{run_dir!r} has fewer than {window} episodes: no facts to summarise")
    out = episode_facts(metrics, window, targets)
    out["policy_loss"] = loss_facts(run_dir, loss_window)
    if weights is not None and weights["step"].size:
        out["weights"] = weight_facts(weights)
    best = best_so_far(run_dir)
    if best is not None:
        out["best_npz"] = {"mean_return": best[0], "step": best[1]}
    if evaluate_episodes:
        from ..runs.evaluate import evaluate, load_policy
        loaded = load_policy(run_dir)  # one agent for both policies, as evaluate's CLI
        try:
            out["evaluation"] = {
                r["policy"]: {k: r[k] for k in ("episodes", "mean_return", "stderr",
                                                "success_rate")}
                for r in (evaluate(run_dir, evaluate_episodes, greedy=g, loaded=loaded)
                          for g in ((True, False) if loaded[0]["algo"] == "ppo" else (True,)))}
        except (EnvContractError, EnvStepError) as e:  # main's one line names the env
            e.env_id = loaded[0]["env"]
            raise
    return out


def json_safe(value):
    """``value`` with every NaN or infinite float replaced by None (JSON's null): a run
    without a success flag has no success rate, and ``json.dumps`` would write NaN, which
    is not JSON."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def summarise(run_dir, points=200, window=100, loss_window=50, targets=(),
              evaluate_episodes=0, with_facts=False):
    """The files of the summary of ``run_dir``, ``{name: text}`` (see the module docstring),
    from files read and checked by ``run_dir`` (``DamagedRunFile``); writes nothing.
    ``facts.json`` is made when ``with_facts``, ``targets`` or ``evaluate_episodes`` ask
    for it."""
    config = read_config(run_dir, SUMMARY_KEYS)
    if is_summary(config):
        raise UsageError(f"{os.path.join(run_dir, CONFIG)} has no 'out': {run_dir!r} is a "
                         "summary (already smoothed), not a run directory")
    files = {CONFIG: config_text({k: v for k, v in config.items() if k != "out"})}
    tables = read_tables(run_dir, config)  # every run has all three
    for name, summarise_table in (
            (METRICS, lambda t: summarise_metrics(t, points, window)),
            (WEIGHTS, lambda t: summarise_weights(t, points)),
            (LOSSES, lambda t: summarise_losses(t, points, loss_window))):
        table = tables[name]
        if table["step"].size:
            files[name] = _csv_text(summarise_table(table))
    if with_facts or targets or evaluate_episodes:
        files[FACTS] = json.dumps(json_safe(facts(run_dir, tables[METRICS], window, targets,
                                                  evaluate_episodes, loss_window,
                                                  tables[WEIGHTS])),
                                  indent=2, sort_keys=True, allow_nan=False) + "\n"
    return files


def write_summary(out_dir, files):
    """Write ``summarise``'s files into ``out_dir``; a table this summary has not (a run
    without rows) is removed if an earlier summary left one there."""
    os.makedirs(out_dir, exist_ok=True)
    for name in (CONFIG, METRICS, WEIGHTS, LOSSES, FACTS):
        path = os.path.join(out_dir, name)
        if name in files:
            atomic_write(path, files[name].encode())
        elif os.path.isfile(path):
            os.remove(path)
    return out_dir


def summarise_run(run_dir, out_dir, points=200, window=100, loss_window=50):
    """Write the summary of ``run_dir`` into ``out_dir`` (see the module docstring)."""
    return write_summary(out_dir, summarise(run_dir, points, window, loss_window))


def targets(run_dirs, out, overwrite=False):
    """``[(run_dir, summary directory)]``; ``UsageError`` for a directory that is not a run,
    two runs of one name, a summary directory that is a run directory, or (unless
    ``overwrite``) one that already holds a summary."""
    by_name, pairs = {}, []
    for d in run_dirs:
        if not os.path.isfile(os.path.join(d, CONFIG)):
            raise UsageError(f"{d!r} has no {CONFIG} (is it a run directory?)")
        name = os.path.basename(os.path.normpath(d))
        target = os.path.join(out, name)
        if name in by_name:
            raise UsageError(f"{by_name[name]!r} and {d!r} are both named {name!r}: their "
                             f"summaries would be one directory, {target!r}; summarise them "
                             "into different --out directories")
        by_name[name] = d
        if os.path.realpath(target) == os.path.realpath(d):
            raise UsageError(f"--out {out!r} would write the summary of {d!r} over the run")
        if os.path.isfile(os.path.join(target, CHECKPOINT)) or (
                os.path.isfile(os.path.join(target, CONFIG)) and not is_summary(
                    read_config(target))):
            raise UsageError(f"{target!r} holds a run directory, not a summary; choose "
                             "another --out")
        if os.path.isfile(os.path.join(target, CONFIG)) and not overwrite:
            raise UsageError(f"{target!r} already holds a summary; --overwrite replaces it")
        pairs.append((d, target))
    return pairs


def main(argv=None):
    p = ArgumentParser(prog="python -m dylam_np.run_summary", description=__doc__.split("\n")[0])
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    p.add_argument("--out", required=True, type=nonblank,
                   help="directory of the summaries, one per run")
    p.add_argument("--points", type=at_least_2, default=200, help="points per curve (>= 2)")
    p.add_argument("--window", type=positive_int, default=100,
                   help="episodes of the running mean (default 100, the thesis's)")
    p.add_argument("--loss-window", type=positive_int, default=50,
                   help="iterations of the policy loss's rolling standard deviation")
    p.add_argument("--target", type=float, action="append", default=[],
                   help="write facts.json with the first step the mean return reaches this "
                        "(repeatable)")
    p.add_argument("--facts", action="store_true",
                   help="write facts.json even without --target or --evaluate (a soccer run: "
                        "its goal score's first reach of 0.5, 0.7 and 0.9 is always there)")
    p.add_argument("--evaluate", type=positive_int, metavar="EPISODES",
                   help="write facts.json with evaluate's result over EPISODES episodes of "
                        "the final policy (greedy, and sampled for PPO)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace summaries already in --out (default: refuse them)")
    lock = None
    try:
        args = p.parse_args(argv)
        check_targets(args.target)
        lock = DirLock(args.out, tidy=True).acquire()  # one writer of --out
        summaries = [(d, target, summarise(d, args.points, args.window, args.loss_window,
                                           args.target, args.evaluate or 0, args.facts))
                     for d, target in targets(args.run_dirs, args.out, args.overwrite)]
        for d, target, files in summaries:  # all read and checked: now write
            out = write_summary(target, files)
            size = sum(os.path.getsize(os.path.join(out, f)) for f in os.listdir(out))
            print(f"{d} -> {out} ({size / 1024:.0f} kB)")
    except (UsageError, NotARunDirectory) as e:  # DamagedRunFile too
        return report(p.prog, e)
    except NonFinitePolicy as e:  # --evaluate's episodes, before anything is written
        print(f"{p.prog}: error: --evaluate: {e}; nothing written", file=sys.stderr)
        return 1
    except (EnvContractError, EnvStepError) as e:  # the environment broke in --evaluate
        print(f"{p.prog}: error: --evaluate: {broken_env_message(e.env_id, e)}; nothing "
              "written", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"{p.prog}: error: writing {args.out!r} failed: {e.strerror or e}",
              file=sys.stderr)
        return 1
    finally:
        if lock is not None:
            lock.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
