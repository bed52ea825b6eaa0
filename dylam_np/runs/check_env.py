"""Check an environment against the vector-reward contract and suggest its DyLam ranges:
``python -m dylam_np.check_env ID``.

    python -m dylam_np.check_env dylam/LunarLanderStrat-v0 --episodes 50
    python -m dylam_np.check_env mo_gymnasium:mo-lunar-lander-v3
    python -m dylam_np.check_env my_package:MyEnv-v0 --episodes 500 --seed 3

In order: Gymnasium's own ``check_env`` (each failure or warning one line; its warning that
the reward is not a float is silenced, since a vector reward is the contract, and nothing
else), the project's reward contract (``env_contract``: what the env declares, one reset
and step), then ``--episodes`` episodes of uniformly random actions (or of a scripted
``--policy MODULE:FUNCTION``), every step checked against the contract. It prints each component's per-episode return (min, percentiles,
max) beside the declared range, a ``--ranges`` string that brackets every observed return,
what random play can and cannot say about the ranges, and a warning for each declared range
that random play always exceeds or never reaches. Exit status: 0 checked (warnings
allowed), 1 a check failed (and one line on stderr naming the first failure), 2 bad input,
130 Ctrl-C.
"""
import math
import re
import sys
import warnings

import numpy as np

from .env_probe import algo_for_spaces, make_checked, probe_env
from .errors import UsageError
from .options import ArgumentParser, positive_int, report, seed_int

PROG = "python -m dylam_np.check_env"
#: The most ``--episodes`` one check plays: far more than any range estimate needs.
MAX_EPISODES = 1_000_000
PERCENTILES = (5, 25, 50, 75, 95)
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def gymnasium_check(env):
    """``(failure or None, [warning lines])`` of Gymnasium's ``check_env`` on the unwrapped
    env, without its reward-type warning."""
    from gymnasium.utils.env_checker import check_env
    from .env_contract import REWARD_WARNING
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.filterwarnings("ignore", message=REWARD_WARNING)
        try:
            check_env(env.unwrapped, skip_render_check=True)
            failure = None
        except (Exception, SystemExit) as e:  # an env's sys.exit() is a failure of the check
            failure = f"{type(e).__name__}: {one_line(str(e)) or '(no message)'}"
    lines = []
    for w in caught:
        text = one_line(ANSI.sub("", str(w.message))).removeprefix("WARN: ")
        if text not in lines:
            lines.append(text)
    return failure, lines


def space_name(space):
    """``Box(8,)``, ``Discrete(4)``: a space in a few characters."""
    if type(space).__name__ == "Discrete":
        return str(space)
    return f"{type(space).__name__}{getattr(space, 'shape', '')}"


def one_line(text):
    return " ".join(ANSI.sub("", text).split())


class PolicyError(Exception):
    """A scripted ``--policy`` that raised or returned an action outside the action space:
    its message names the episode and the step."""


class NonFiniteReturn(Exception):
    """The environment returned a NaN or infinite reward component: its message names the
    episode, the step and the component."""


def action_problem(space, action):
    """Why ``action`` is not an action of ``space`` (a Discrete's integer in range, a Box's
    finite numbers of its shape within its bounds; other spaces' ``contains``), or None."""
    from gymnasium import spaces
    a = action[()] if isinstance(action, np.ndarray) and action.shape == () else action
    if isinstance(space, spaces.Discrete):
        if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
            return "not an integer"
        return None if space.start <= a < space.start + space.n else "out of range"
    if isinstance(space, spaces.Box):
        try:
            x = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            return "not numbers"
        if x.shape != space.shape:
            return f"of shape {x.shape}, not {space.shape}"
        if not np.isfinite(x).all():
            return "not finite"
        return None if np.all(x >= space.low) and np.all(x <= space.high) else "out of bounds"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return None if space.contains(action) else "not in it"
    except Exception:
        return "not in it"


def show_action(action):
    text = one_line(repr(action))
    return text if len(text) <= 60 else text[:60] + "..."


def load_policy(spec):
    """The scripted policy ``MODULE:FUNCTION`` names, as ``act(env, obs) -> action``: a
    function of one argument is called with the observation, one of two with the unwrapped
    env and the observation (as Gymnasium's ``lunar_lander.heuristic(env, s)``). UsageError
    naming ``spec`` if it cannot be imported or is not such a function."""
    import importlib
    import inspect
    module, sep, name = spec.partition(":")
    if not sep or not module or not name:
        raise UsageError(f"--policy {spec!r}: expected MODULE:FUNCTION, e.g. "
                         "gymnasium.envs.box2d.lunar_lander:heuristic")
    try:
        fn = getattr(importlib.import_module(module), name)
    except ImportError as e:
        raise UsageError(f"--policy {spec!r}: cannot import {module!r} ({e})") from None
    except AttributeError:
        raise UsageError(f"--policy {spec!r}: module {module!r} has no {name!r}") from None
    try:
        params = [p for p in inspect.signature(fn).parameters.values()
                  if p.default is p.empty and p.kind in (p.POSITIONAL_ONLY,
                                                         p.POSITIONAL_OR_KEYWORD)]
    except (TypeError, ValueError):
        raise UsageError(f"--policy {spec!r} is not a function") from None
    if len(params) == 1:
        return lambda env, obs: fn(obs)
    if len(params) == 2:
        return lambda env, obs: fn(env.unwrapped, obs)
    raise UsageError(f"--policy {spec!r} takes {len(params)} arguments; give a function of "
                     "the observation, or of the env and the observation")


def random_returns(env_id, n, episodes, seed, max_steps, key=None, policy=None, names=None):
    """``(returns[episodes, n], lengths, truncated by max_steps)`` of uniformly random
    actions (or of ``policy(env, obs)``, ``load_policy``), episode ``i`` reset with
    ``seed + i`` and the action space seeded with ``seed``; every step checked against the
    contract (``EnvContractError`` and ``EnvStepError`` propagate) and for finite rewards
    (``NonFiniteReturn``, naming the component by ``names``); a policy's action outside the
    action space is ``PolicyError``."""
    from .env_contract import ContractWrapper
    env = ContractWrapper(make_checked(env_id), n, key)
    env.action_space.seed(seed)
    names = names or [f"r{i}" for i in range(n)]
    returns, lengths, cut = [], [], 0  # grown per episode: --episodes is not preallocated
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            done, t, total = False, 0, np.zeros(n)
            while not done:
                if policy is None:
                    action = env.action_space.sample()
                else:
                    try:
                        action = policy(env, obs)
                    except Exception as e:
                        raise PolicyError(f"the policy raised {type(e).__name__}: "
                                          f"{one_line(str(e)) or '(no message)'} at episode "
                                          f"{i}, step {t}") from None
                    why = action_problem(env.action_space, action)
                    if why is not None:
                        raise PolicyError(f"the policy's action {show_action(action)} at "
                                          f"episode {i}, step {t} is not in "
                                          f"{space_name(env.action_space)} ({why})")
                obs, reward, term, trunc, _ = env.step(action)
                r = np.asarray(reward, dtype=np.float64).reshape(-1)
                if not np.isfinite(r).all():
                    c = int(np.flatnonzero(~np.isfinite(r))[0])
                    raise NonFiniteReturn(
                        f"environment {env_id!r} returned a non-finite reward at episode {i}, "
                        f"step {t} (the environment's step {env.steps:,}): component "
                        f"{names[c]!r} is {r[c]}")
                with np.errstate(over="ignore"):  # checked just below
                    total = total + r
                if not np.isfinite(total).all():  # each reward finite, their sum not
                    c = int(np.flatnonzero(~np.isfinite(total))[0])
                    raise NonFiniteReturn(
                        f"environment {env_id!r}'s return of component {names[c]!r} in episode "
                        f"{i} overflows to {total[c]} at step {t}, though each reward is finite "
                        "(rewards too large to add up)")
                t += 1
                done = term or trunc
                if not done and t >= max_steps:
                    cut, done = cut + 1, True
            lengths.append(t)
            returns.append(total)
    finally:
        env.close()
    return np.array(returns).reshape(-1, n), np.array(lengths), cut


def outward(x, down):
    """``x`` rounded away from the data to two significant digits (down for a lower bound,
    up for an upper one); 0 stays 0."""
    if x == 0 or not math.isfinite(x):
        return float(x)
    scale = 10.0 ** (math.floor(math.log10(abs(x))) - 1)
    q = x / scale
    q = math.floor(q + 1e-9) if down else math.ceil(q - 1e-9)
    return float(round(q * scale, 12))


def suggest_ranges(returns):
    """``[(lo, hi)]`` per component: the observed min and max of the per-episode returns,
    rounded outward; a component that never varied gets ``lo - 1 .. hi + 1`` (flagged by
    ``constant``)."""
    found = []
    for lo, hi in zip(returns.min(axis=0), returns.max(axis=0)):
        a, b = outward(float(lo), True), outward(float(hi), False)
        if a >= b:
            a, b = a - 1.0, b + 1.0
        found.append((a, b))
    return found


def fmt(x):
    return f"{x:.4g}"


def range_warnings(names, returns, declared, who="random"):
    """One line per declared range that ``who`` play (random, or the scripted policy's)
    always exceeds or never reaches."""
    if declared is None:
        return []
    lines = []
    for name, col, (lo, hi) in zip(names, returns.T, declared):
        if col.min() > hi:
            lines.append(f"{name}: every {who} episode's return ({fmt(col.min())} to "
                         f"{fmt(col.max())}) is above its declared R_max {fmt(hi)}: the range "
                         "is always exceeded, so DyLam counts it mastered from the start and "
                         "gives it the least weight")
        elif col.max() < lo:
            lines.append(f"{name}: every {who} episode's return ({fmt(col.min())} to "
                         f"{fmt(col.max())}) is below its declared R_min {fmt(lo)}: {who} "
                         "play never reaches the range (reachable only by a better policy, "
                         "if at all)")
        elif col.max() < hi and col.min() > lo:
            continue  # inside: the usual case
    return lines


RANDOM_PLAY = ("what random play tells: how each component's return varies when nothing has "
               "been learnt, so the suggested R_min is about where an untrained agent starts. "
               "What it cannot tell: R_max. A good policy reaches returns random play never "
               "does (a landing bonus, a goal), so the suggested R_max underestimates what a "
               "trained agent reaches; raise each to the return you expect a good policy to "
               "earn, since DyLam gives a component less weight as its mean return nears "
               "R_max. The ranges are per-episode returns, not the per-step reward_space "
               "bounds.")


SCRIPTED_PLAY = ("what a scripted policy tells: the returns that policy earns, so where it "
                 "is good the suggested R_max is about what a trained agent can reach; "
                 "combine it with random play's R_min (run once without --policy). The "
                 "ranges are per-episode returns, not the per-step reward_space bounds.")


def report_env(args, out=print):
    """The checks and the report on stdout; returns ``(exit status 0 or 1, the first
    failure or None)``."""
    from .env_contract import EnvContractError, EnvStepError, broken_env_message
    policy = load_policy(args.policy) if args.policy else None  # bad input before any work
    env = make_checked(args.env_id)  # UsageError for an unknown id or a missing package
    try:
        spaces = algo_for_spaces(env.observation_space, env.action_space)
        kind = f"{space_name(env.action_space)} actions ({spaces['algo'].upper()})"
    except ValueError as e:
        kind, spaces = f"{e} (not trainable here)", None
    out(f"environment {args.env_id}: observation {space_name(env.observation_space)}, {kind}")
    failure, notes = gymnasium_check(env)
    env.close()
    out(f"gymnasium's check_env: {'FAILED: ' + failure if failure else 'passed'}"
        + (" (its warning that the reward is not a float is silenced: a vector reward is "
           "the contract)" if not failure else ""))
    for note in notes:
        out(f"  gymnasium warns: {note}")
    first = failure and f"gymnasium's check_env: {failure}"
    try:
        probe = probe_env(args.env_id)
    except UsageError as e:
        out(f"reward contract: FAILED: {e}")
        return 1, f"reward contract: {e}"
    n = probe["reward_dim"]
    if n is None:
        why = ("the environment declares no reward_space (a scalar reward); DyLam needs a "
               "vector reward (reward_space, a Box of shape (N,))")
        out(f"reward contract: FAILED: {why}")
        return 1, f"reward contract: {why}"
    flag = f", success flag info[{probe['success_key']!r}]" if probe["success_key"] else ""
    out(f"reward contract: passed: {n} components {', '.join(probe['reward_names'])}{flag}"
        + ("" if probe["reward_ranges"] else "; no reward_ranges declared"))
    played = f"episodes of --policy {args.policy}" if policy else "random episodes"
    try:
        returns, lengths, cut = random_returns(args.env_id, n, args.episodes, args.seed,
                                               args.max_steps, probe["success_key"], policy,
                                               probe["reward_names"])
    except (EnvContractError, EnvStepError) as e:
        out(f"{played}: FAILED: {broken_env_message(args.env_id, e)}")
        return 1, f"{played}: {broken_env_message(args.env_id, e)}"
    except (PolicyError, NonFiniteReturn) as e:
        out(f"{played}: FAILED: {e}")
        return 1, f"{played}: {e}"
    out(f"{args.episodes} {played} (seed {args.seed}): {int(lengths.sum()):,} steps, "
        f"lengths {lengths.min()}-{lengths.max()}"
        + (f"; {cut} cut at --max-steps {args.max_steps}" if cut else ""))
    declared = probe["reward_ranges"]
    width = max(10, *(len(x) for x in probe["reward_names"]))
    head = ["min", *(f"{p}%" for p in PERCENTILES), "max"]
    out(f"  {'component':<{width}}" + "".join(f" {h:>10}" for h in head) + "   declared range")
    for i, name in enumerate(probe["reward_names"]):
        col = returns[:, i]
        cells = [col.min(), *np.percentile(col, PERCENTILES), col.max()]
        rng = f"[{fmt(declared[i][0])}, {fmt(declared[i][1])}]" if declared else "-"
        out(f"  {name:<{width}}" + "".join(f" {fmt(c):>10}" for c in cells) + f"   {rng}")
    suggested = suggest_ranges(returns)
    out("suggested (the observed per-episode returns, rounded outward): --ranges="
        + ",".join(f"{fmt(lo)}:{fmt(hi)}" for lo, hi in suggested))
    constant = [name for name, col in zip(probe["reward_names"], returns.T) if np.ptp(col) == 0]
    if constant:
        out(f"  constant under {'the policy' if policy else 'random play'}: "
            f"{', '.join(constant)} (its suggested range is "
            "the value +- 1: set it by hand)")
    out(SCRIPTED_PLAY if policy else RANDOM_PLAY)
    for line in range_warnings(probe["reward_names"], returns, declared,
                               "scripted" if policy else "random"):
        out(f"warning: {line}")
    return (1, first) if first else (0, None)


def episodes_int(text):
    """argparse type of ``--episodes``: a positive integer up to ``MAX_EPISODES``."""
    import argparse
    n = positive_int(text)
    if n > MAX_EPISODES:
        raise argparse.ArgumentTypeError(f"expected a positive integer up to "
                                         f"{MAX_EPISODES:,}, got {text!r}")
    return n


def parser():
    p = ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    p.add_argument("env_id", help="any gymnasium id (module:Name-v0 ok)")
    p.add_argument("--episodes", type=episodes_int, default=200,
                   help=f"random episodes to play (default 200, at most {MAX_EPISODES:,})")
    p.add_argument("--seed", type=seed_int, default=0, help="seed of the first episode and "
                   "of the actions (default 0)")
    p.add_argument("--max-steps", type=positive_int, default=10_000,
                   help="cut an episode that has not ended after this many steps (default "
                        "10000; its return is then partial, and the report says how many)")
    p.add_argument("--policy", metavar="MODULE:FUNCTION", default=None,
                   help="play a scripted policy instead of random actions: a function of the "
                        "observation, or of the env and the observation, e.g. "
                        "gymnasium.envs.box2d.lunar_lander:heuristic")
    return p


def main(argv=None):
    p = parser()
    try:
        args = p.parse_args(argv)
        code, failure = report_env(args)
    except UsageError as e:
        return report(p.prog, e)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    if failure:  # the report is on stdout; the command line's one line on stderr
        print(f"{PROG}: error: {failure}", file=sys.stderr)
    return code
