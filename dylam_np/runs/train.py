"""Train an agent with static or dynamic reward weights: ``python -m dylam_np.train``.

Examples::

    python -m dylam_np.train lunar                          # PPO + DyLam on LunarLanderStrat
    python -m dylam_np.train lunar --weighting scalar       # plain PPO, the thesis's baseline
    python -m dylam_np.train lunar --weighting static --weights 0.1,0.1,...
    python -m dylam_np.train soccer                         # DDPG + DyLam on VSSStrat
    python -m dylam_np.train soccer --set actor_lr=3e-4 --set critic_hidden=256,256
    python -m dylam_np.train --env my_pkg:MyEnv-v0 --ranges=-1:0,0:1
    python -m dylam_np.train --resume runs/LunarLanderStrat-v0__ppo__dylam__1
    python -m dylam_np.train lunar --dry-run                # what it would run, nothing written

``--env`` takes any id ``gymnasium.make`` accepts (``module:Name-v0`` imports ``module``
first) whose reward is a vector (the MO-Gymnasium convention). The algorithm follows the
action space: discrete -> PPO, continuous -> DDPG. The options are parsed and checked in
``options.py`` and ``run_config.py``; bad input exits with code 2 and one line on stderr, before anything is
written (``check``), and ``--dry-run`` stops there, printing the resolved configuration and
where it departs from the thesis (``dry_run.py``). This module is the loop. Ctrl-C (SIGINT)
or SIGTERM (what ``timeout``, Slurm and ``docker stop`` send) stops it at the end of the
current iteration: it writes a checkpoint, flushes the CSVs, prints one line and exits with
130 or 143 (``--resume DIR`` continues from it). A NaN or infinite reward component or
loss, or a write that fails (a full disk), stops the run with one line and exit code 1,
keeping the last good checkpoint (a NaN reward, as a broken contract, writes one at its
step). A run in which no episode ended warns in one line. A second process that would
write the same directory is refused (``locking.py``); a resumed run rebuilds its
100-episode window and best mean from its files (``runs.run_dir.history``). The guarantees, and what ``kill -9`` can lose:
docs/experiments.md.
"""
import math
import os
import signal
import sys
import threading
import time
from collections import deque

import numpy as np

from . import options, run_config as cli, dry_run
from ..core.agent import NonFiniteError
from ..core.blas import one_blas_thread
from ..core.distributions import NonFiniteLogits
from .env_contract import EnvContractError, EnvStepError, broken_env_message
from .locking import lock_dir, refuse_if_locked, refuse_shipped, remove_made
from .run_dir import (BEST, CHECKPOINT, DamagedRunFile, best_so_far, check_run,
                      checkpoint_step, history, load_checkpoint, run_files)
from .run_plots import check_backend
from .run_writer import RunWriter
from .stopping import EXIT_SIGINT, EXIT_SIGTERM, PARENT_ENV, Stop, watch_parent  # noqa: F401

#: A monitored loss this many times its early level (the median of its first 10 values),
#: or above ``EXPLODED`` in size, gets a warning line: finite, but exploding (a learning
#: rate far too high, say).
EXPLODING, EXPLODED = 1e6, 1e10
SUCCESS_LABELS = {"landed": "landed", "goal": "goal"}
PROG = "python -m dylam_np.train"  # what each line on stderr starts with, as argparse's


class Progress:
    """The last 100 episodes and the progress line: steps, steps/s, [updates/s,] mean
    original return of the last 100 episodes, success rate, the best such mean so far and
    lambda. Rates are since the first line."""

    def __init__(self, success_key, best=None):
        self.success_key = success_key
        self.recent = deque(maxlen=100)
        self.best = best  # (mean return, step) of best.npz
        self._t0 = self._step0 = self._updates0 = None

    def mean_return(self):
        """Mean original return of the last 100 episodes (the sum of the components where
        the env has no original reward); None before 100 episodes."""
        if len(self.recent) < self.recent.maxlen:
            return None
        orig = [e["original_return"] for e in self.recent]
        if not np.isnan(orig[0]):
            return float(np.mean(orig))
        return float(np.mean([e["returns"].sum() for e in self.recent]))

    def criterion(self):
        """What the 100-episode mean (and so best.npz) is taken over, in words."""
        if self.recent and np.isnan(self.recent[0]["original_return"]):
            return ("the sum of the reward components: the environment gives no "
                    "info['original_reward']")
        return "the environment's original reward"

    def improved(self, step):
        """True (and remembers it) if the 100-episode mean is the best so far."""
        mean = self.mean_return()
        if mean is None or (self.best is not None and mean <= self.best[0]):
            return False
        self.best = (mean, int(step))
        return True

    def line(self, step, total_steps, weights, updates=None):
        now = time.perf_counter()
        if self._step0 is None:
            self._step0, self._t0, self._updates0 = step, now, updates
        elapsed = max(now - self._t0, 1e-9)
        sps = (step - self._step0) / elapsed
        ups = (f" | {(updates - self._updates0) / elapsed:6.0f} updates/s"
               if updates is not None and self._updates0 is not None else "")
        if self.recent:
            orig = [e["original_return"] for e in self.recent]
            ret = np.mean(orig) if not np.isnan(orig[0]) else np.mean(
                [e["returns"].sum() for e in self.recent])
            ret_s = f"{ret:8.1f}"
            succ_s = (f"{np.mean([e['success'] for e in self.recent]):5.2f}"
                      if self.success_key else "  n/a")
        else:
            ret_s, succ_s = "     n/a", "  n/a"
        w = " ".join(f"{x:.2f}" for x in weights)
        label = SUCCESS_LABELS.get(self.success_key, "success")
        best = f" | best {self.best[0]:.1f}" if self.best else ""
        return (f"step {step:>9,}/{total_steps:,} | {sps:7.0f} steps/s{ups} | return(100) "
                f"{ret_s} | {label} {succ_s}{best} | lambda [{w}]")


class LossWatch:
    """Stops on a NaN/inf monitored loss; warns once per loss when one explodes."""

    def __init__(self, agent):
        self.agent = agent
        self.early = {name: [] for name in agent.monitored_losses}
        self.warned = set()

    def check(self, losses, step):
        bad = self.agent.nonfinite_loss(losses)
        if bad is not None:
            raise NonFiniteError(f"the {bad} is {losses[bad]}", bad, step)
        for name, early in self.early.items():
            value = losses.get(name)
            if value is None or not math.isfinite(value) or name in self.warned:
                continue
            scale = max(float(np.median(early)), 1e-8) if len(early) == 10 else None
            if abs(value) > EXPLODED or (scale is not None and abs(value) > EXPLODING * scale):
                self.warned.add(name)
                against = (f"{abs(value) / scale:.1g} times its early level {scale:.3g}"
                           if scale is not None and abs(value) <= EXPLODED else
                           f"above {EXPLODED:.0e}")
                print(f"warning: {name} is {value:.3g} at step {step:,}, {against}: the run "
                      "may be diverging (a learning rate too high?)", file=sys.stderr, flush=True)
            elif len(early) < 10:
                early.append(abs(value))


@one_blas_thread
def train(config, resume=False, quiet=False, stop=None):
    """Run (or continue) training as configured.

    Returns True if it ran to the end, False if it was interrupted (a checkpoint is written
    either way). A non-finite reward or loss raises ``NonFiniteError`` after the CSVs are
    flushed; the checkpoint on disk is then the last good one. ``stop`` (default a new
    ``Stop``) hears SIGINT and SIGTERM from the start, while the agent is built too, when
    it is callable and this is the main thread. The run uses one BLAS thread however the
    process started (``blas.py``).
    """
    stop = stop or Stop()
    in_main = threading.current_thread() is threading.main_thread()
    old_handlers = ({sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
                    if callable(stop) and in_main else {})
    if isinstance(stop, Stop) and os.environ.get(PARENT_ENV, "").isdigit():
        watch_parent(stop, int(os.environ[PARENT_ENV]))
    try:
        return _train(config, resume, quiet, stop)
    finally:
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)


def _train(config, resume, quiet, stop):
    """``train``'s work, with ``stop`` in place."""
    from .run_plots import plot_run

    agent = cli.build_agent(config)
    resume_step = None
    if resume:
        try:
            agent.load_state_dict(load_checkpoint(config["out"]))
        except (ValueError, KeyError, OSError) as e:  # damaged, foreign or another run's
            agent.envs.close()
            raise cli.UsageError(f"--resume {config['out']!r}: cannot load its "
                                 f"{CHECKPOINT}: {e}") from None
        resume_step = agent.global_step
    try:
        run = RunWriter(config["out"], config, config["reward_names"], agent.loss_names,
                        config.get("success_key"), resume_step, config["train_reward_names"],
                        log_ranges=config.get("ranges") == "auto")
    except DamagedRunFile as e:
        agent.envs.close()
        raise cli.UsageError(f"--resume {config['out']!r}: {e}") from None
    progress, watch = Progress(config.get("success_key")), LossWatch(agent)
    if resume:  # the window and the best mean as an uninterrupted run would have them
        for notice in run.notices:
            print(f"notice: {notice}", file=sys.stderr, flush=True)
        recent, progress.best = history(config["out"], resume_step)
        progress.recent.extend(recent)
        best = best_so_far(config["out"])
        if best is not None and best[1] > resume_step:  # its rows were dropped too
            os.remove(os.path.join(config["out"], BEST))
    total = int(config["total_steps"])
    every = int(config["checkpoint_every"])
    next_ckpt = (agent.global_step // every + 1) * every
    last_print, healthy, io_error, start_step, ended = 0.0, False, False, agent.global_step, 0
    try:
        while agent.global_step < total and not stop.requested:
            try:
                with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                    losses = agent.iterate()  # a divergence is reported below, not by NumPy
            except NonFiniteLogits:
                raise NonFiniteError("the actor's logits are NaN or inf", "logits",
                                     agent.global_step) from None
            for ep in agent.pop_episodes():
                run.log_episode(ep)
                progress.recent.append(ep)
                ended += 1
            for step, w in agent.pop_weights():
                run.log_weights(step, w)
            revised = agent.weighting.pop_range_updates()
            if revised:  # the iteration's last estimate
                run.log_ranges(agent.global_step, *revised[-1])
            run.log_losses(agent.global_step, losses)
            watch.check(losses, agent.global_step)
            if progress.improved(agent.global_step):
                run.save_best(agent.actor.state_dict(), *progress.best)
            if agent.global_step >= next_ckpt:
                run.flush()  # first: a checkpoint on disk always has its CSV rows on disk
                run.save_checkpoint(agent.state_dict())
                next_ckpt += every
            now = time.perf_counter()
            if not quiet and (now - last_print > 2.0 or agent.global_step >= total):
                print(progress.line(agent.global_step, total, agent.weighting.weights,
                                    agent.n_updates), flush=True)
                last_print = now
        healthy = True
    except KeyboardInterrupt:  # a second Ctrl-C: the state between two updates is sound
        healthy = True
        raise
    except (EnvContractError, EnvStepError, NonFiniteError) as e:
        # so is it when the env breaks mid-step, or returns a NaN reward (refused before any
        # update sees it); a NaN loss or logits keeps the last periodic checkpoint instead
        healthy = not isinstance(e, NonFiniteError) or isinstance(e.what, int)
        for ep in agent.pop_episodes() if healthy else ():
            run.log_episode(ep)
        for step, w in agent.pop_weights() if healthy else ():
            run.log_weights(step, w)
        e.run_step = agent.global_step
        raise
    except OSError:  # a full disk or an I/O error: keep the last good checkpoint
        io_error = True
        raise
    finally:
        try:
            if not io_error:
                run.flush()
                if healthy:
                    run.save_checkpoint(agent.state_dict())
        finally:
            run.close()  # cuts off a row a failed write left half-written
            agent.envs.close()
    if stop.requested:
        print(f"{PROG}: {getattr(stop, 'why', 'stopped')}: stopped at step {agent.global_step:,}, "
              f"checkpoint written, CSVs flushed; continue with: python -m dylam_np.train "
              f"--resume {config['out']}", file=sys.stderr)
        return False
    written = plot_run(config["out"])
    if not quiet:
        print("\n".join([f"wrote {path}" for path in written] + [summary(config, progress)]))
    if not ended and agent.global_step > start_step:  # --quiet or not: the run learnt nothing
        print(f"{PROG}: warning: no episode ended in the {agent.global_step - start_step:,} steps"
              f" of this run: {config['env']!r} never returned terminated or truncated (give it"
              " a time limit, e.g. max_episode_steps when registering it)", file=sys.stderr)
    return True


def summary(config, progress):
    """The end-of-run lines: the final and the best 100-episode mean, and where each is."""
    out, final = config["out"], progress.mean_return()
    lines = [f"final: 100-episode mean return "
             f"{'n/a' if final is None else f'{final:.1f}'} -> {os.path.join(out, 'checkpoint.npz')}"]
    if progress.best and os.path.isfile(os.path.join(out, BEST)):
        mean, step = progress.best
        lines.append(f"best:  100-episode mean return {mean:.1f} at step {step:,} -> "
                     f"{os.path.join(out, BEST)}  (python -m dylam_np.evaluate {out} "
                     "--checkpoint best)")
    if progress.recent:
        lines.append(f"       (returns here are of {progress.criterion()})")
    return "\n".join(lines)


def _kept(out):
    """What a stopped run leaves to continue from."""
    try:
        return (f"the checkpoint at step {checkpoint_step(out):,} is kept (--resume {out} "
                "continues from it)")
    except (OSError, KeyError, ValueError):
        return "no checkpoint was written yet"


def _nonfinite_message(config, error):
    """One line naming the environment, the reward component or loss, and the step."""
    if isinstance(error.what, int):
        names = config["train_reward_names"]
        name = names[error.what] if error.what < len(names) else str(error.what)
        what = (f"environment {config['env']!r} returned a non-finite reward: component "
                f"{name!r} ({error})")
    else:
        what = f"training diverged: {error}"
    return f"{what} at step {error.step:,}; stopped, CSVs flushed, {_kept(config['out'])}"


def _refuse_others_run(out):
    """``UsageError`` if ``out`` holds any file of a run: a new run never writes over one."""
    found = run_files(out)
    if found and CHECKPOINT in found:
        raise cli.UsageError(f"{out!r} already holds a run ({', '.join(found)}); continue it "
                             f"with --resume {out} or choose another --out")
    if found:
        raise cli.UsageError(f"{out!r} holds files of a run ({', '.join(found)}) but no "
                             f"{CHECKPOINT} to resume from (stopped before its first one?); "
                             "move them away or choose another --out")


def _io_message(config, error):
    """One line for a write that failed (a full disk, an I/O error)."""
    out = config["out"]
    where = f" ({error.filename})" if getattr(error, "filename", None) else ""
    return (f"writing the run directory {out!r} failed: {error.strerror or error}{where}; "
            f"stopped, {_kept(out)}")


def check(args):
    """Every check a run makes before it writes anything, ``--dry-run``'s too: the resolved
    configuration, or ``UsageError`` / ``DamagedRunFile``. Creates nothing."""
    check_backend()  # the run draws its PNGs at its end: a backend that fails, at once
    if args.resume or args.out:
        refuse_if_locked(args.resume or args.out)
    config = cli.resolve_config(args)
    if args.resume:  # every file of the run, before anything is built or written
        check_run(config["out"])
    refuse_shipped(config["out"], "--resume" if args.resume else "--out")
    if not args.resume:
        _refuse_others_run(config["out"])
    refuse_if_locked(config["out"])  # what lock_dir would refuse, for the default --out too
    cli.check_out_dir(config["out"])
    return config


def main(argv=None):
    """The command line; exit codes: 0 done (or ``--dry-run`` valid), 1 diverged or a write
    failed, 2 bad input (nothing written), 130 stopped by SIGINT, 143 by SIGTERM
    (checkpoint written)."""
    parser = options.train_parser()
    lock, made = None, []
    try:
        args = parser.parse_args(argv)
        config = check(args)
        if args.dry_run:  # what would run, and nothing written
            print(dry_run.describe(config, args))
            return 0
        made = cli.prepare_out_dir(config)
        lock = lock_dir(config["out"])  # one writer: held until this process ends
        if not args.resume:
            _refuse_others_run(config["out"])  # again, now that no one else can write it
    except (cli.UsageError, DamagedRunFile) as e:
        if lock is not None:
            lock.release()
        remove_made(made)  # a refused run leaves no directory of its own making
        return options.report(parser.prog, e)
    stop = Stop()
    try:
        if not args.quiet:
            what = "resuming" if args.resume else "training"
            print(f"{what} {config['algo']} + {config['weighting']} on {config['env']} for "
                  f"{config['total_steps']:,} steps -> {config['out']}", flush=True)
        finished = train(config, resume=bool(args.resume), quiet=args.quiet, stop=stop)
    except cli.UsageError as e:
        return options.report(parser.prog, e)
    except NonFiniteError as e:
        print(f"{parser.prog}: error: {_nonfinite_message(config, e)}", file=sys.stderr)
        return 1
    except (EnvContractError, EnvStepError) as e:  # the environment broke mid-run
        print(f"{parser.prog}: error: {broken_env_message(config['env'], e)}; stopped, CSVs "
              f"flushed, {_kept(config['out'])}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"{parser.prog}: error: {_io_message(config, e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # a second signal: aborted mid-iteration, checkpoint written
        print(f"{parser.prog}: aborted; the checkpoint is written: python -m dylam_np.train --resume "
              f"{config['out']}", file=sys.stderr)
        return stop.exit_code
    finally:
        lock.release()
    return 0 if finished else stop.exit_code


if __name__ == "__main__":
    sys.exit(main())
