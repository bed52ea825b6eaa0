"""The command line's configuration: parsing, validation, and the factories that build what a
configuration names (environments, weighting, agent). The presets, and where each departs
from the thesis, are ``presets.py``'s; the help is written from them.

``train``, ``evaluate`` and ``sweep`` read their options through the public functions here.
Bad input raises ``UsageError``, which each command prints as one line with exit code 2.
The library validates its own arguments (``DyLam``, ``StaticWeights``, ``PPOConfig``,
``DDPGConfig`` raise ``ValueError``; the dataclasses' ranges are declared per field and
checked by ``validation.validate``); this module builds them once while resolving a
configuration, with what only the command line knows (``validation``'s checks of the
environment's spaces, of memory and of ``--weights``, and which options go together), and
turns their ``ValueError`` into ``UsageError``, so no check is typed twice.
"""
import argparse
import os
import re
import sys
import textwrap

import numpy as np

from . import run_dir
from .presets import (DEFAULTS, PRESETS, option_help, preset_algo_config,  # noqa: F401
                      preset_lines, preset_saved)
from .validation import check_memory, check_static_weights, parse_floats, parse_params, \
    parse_ranges, parse_set
from .weighting import METHODS, param_values

from .env_probe import INSTALL_HINTS, SUCCESS_KEYS, make_env_fn, probe_env  # noqa: F401
from .errors import UsageError


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """argparse's, keeping the epilog's lines and never breaking a name at its hyphen."""

    def _split_lines(self, text, width):
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)


class ArgumentParser(argparse.ArgumentParser):
    """argparse, raising ``UsageError`` instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def report(prog, error):
    """Print a ``UsageError`` as the one line every command prints; returns exit code 2."""
    print(f"{prog}: error: {error}", file=sys.stderr)
    return 2


def _integer(text, low, expected, high=None):
    try:
        value = int(text.replace("_", ""))
    except ValueError:
        value = None
    if value is None or value < low or (high is not None and value > high):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


#: The largest step count a run may be given: int64 holds it with room (steps add up in
#: int64 arrays), and no run on any machine reaches it.
MAX_COUNT = 2 ** 62


def positive_int(text):
    """argparse type: ``"1_000"`` -> 1000; anything below 1, or above ``MAX_COUNT``, is an
    error."""
    return _integer(text, 1, "a positive integer up to 2**62", MAX_COUNT)


def queue_len(text):
    """argparse type of ``--queue-len``: a positive integer a ``deque`` can hold."""
    return _integer(text, 1, f"a positive integer up to {sys.maxsize}", sys.maxsize)


def seed_int(text):
    """argparse type of ``--seed``: an integer >= 0, which numpy's ``SeedSequence`` and
    Gymnasium's ``reset`` take however large (a negative one they refuse)."""
    return _integer(text, 0, "an integer >= 0")


def nonblank(text):
    """argparse type of a name or path (``--env``, ``--out``, ``--resume``): not blank."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a name, got {text!r}")
    return text


def train_parser():
    """The options of ``python -m dylam_np.train``."""
    p = ArgumentParser(prog="python -m dylam_np.train",
                       description="Train an agent with static or dynamic reward weights.",
                       epilog=preset_lines(), formatter_class=HelpFormatter)
    p.add_argument("preset", nargs="?", choices=sorted(PRESETS),
                   help="a ready-made experiment, listed below (may be left out with --env "
                        "or --resume)")
    p.add_argument("--env", type=nonblank,
                   help="any gymnasium id with a vector reward (module:Name-v0 ok)")
    p.add_argument("--ranges", help="DyLam ranges R_min:R_max per component, comma-separated, "
                   "or 'auto'; " + option_help("ranges"))
    p.add_argument("--weighting", choices=sorted(METHODS), default=None,
                   help="; ".join(f"{k}: {METHODS[k].about}" for k in sorted(METHODS)))
    p.add_argument("--weights", help="static weights w1,...,wN")
    p.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a parameter of the weighting method, e.g. temperature=2 for dwa or "
                        "lr=0.05 for lagrangian; repeatable")
    p.add_argument("--total-steps", type=positive_int, help="environment steps to train for")
    p.add_argument("--seed", type=seed_int, help="seed of every random source, an integer >= 0 "
                   "(default 1)")
    p.add_argument("--num-envs", type=positive_int, help="concurrent environments")
    p.add_argument("--tau", type=float, help="DyLam smoothing factor of Eq. 4.5, in [0, 1); "
                   + option_help("tau"))
    p.add_argument("--queue-len", type=queue_len, help="DyLam reward queue length E")
    p.add_argument("--floor", type=float, help="DyLam: a lower bound on every weight, in "
                   "[0, 1/N); " + option_help("floor"))
    p.add_argument("--adv-norm", choices=("weighted", "joint", "none", "component"),
                   help="PPO advantage normalisation; " + option_help("adv_norm"))
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="set one field of the algorithm's config (PPOConfig or DDPGConfig), "
                        "e.g. actor_lr=3e-4 or hidden=128,128; repeatable")
    p.add_argument("--checkpoint-every", type=positive_int, default=None,
                   help="steps between checkpoints (default 100000)")
    p.add_argument("--out", type=nonblank,
                   help="run directory (default runs/<env>__<algo>__<weighting>__<seed>)")
    p.add_argument("--resume", type=nonblank, metavar="DIR", help="continue the run saved in DIR "
                   "(with --total-steps, --checkpoint-every and --quiet only)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--dry-run", action="store_true", help="check everything a run checks "
                   "before it writes, print the resolved configuration (where it departs from "
                   "the thesis, with the errata entries) and write nothing")
    return p


def run_name(env_id, algo, weighting, seed):
    short = re.sub(r"[^A-Za-z0-9_.-]+", "_", env_id.split(":")[-1].split("/")[-1])
    return f"{short}__{algo}__{weighting}__{seed}"


# --------------------------------------------------------------------------- configuration

def load_run_config(path):
    """The ``config.json`` of a run directory, or UsageError."""
    try:
        return run_dir.read_config(path)
    except run_dir.NotARunDirectory as e:
        raise UsageError(str(e))


#: What ``--resume`` may be given with: every other option would be ignored.
RESUME_OPTIONS = ("resume", "total_steps", "checkpoint_every", "quiet", "dry_run")


def check_resume_options(args):
    """UsageError naming the first option given with ``--resume`` that the resumed run would
    ignore: it continues as its ``config.json`` says (``RESUME_OPTIONS`` apply)."""
    defaults = vars(train_parser().parse_args([]))
    for key, value in vars(args).items():
        if key not in RESUME_OPTIONS and value != defaults.get(key):
            what = f"the preset {value!r}" if key == "preset" else "--" + key.replace("_", "-")
            raise UsageError(f"{what} cannot change a saved run; --resume continues it as it "
                             "was configured")


#: The flags of the run settings a weighting method may read (``Method.options``).
METHOD_FLAGS = ("ranges", "tau", "queue_len", "floor", "weights")


def check_method_options(args, method):
    """UsageError naming the first flag given that ``method`` does not read (and which
    methods do), or ``--param`` given to a method without parameters."""
    for key in METHOD_FLAGS:
        value = getattr(args, key)
        if value is not None and key not in method.options:
            users = ", ".join(k for k in sorted(METHODS) if key in METHODS[k].options
                              and (value != "auto" or METHODS[k].auto_ranges))
            flag = f"--{key.replace('_', '-')}" + (f" {value}" if key == "ranges" else "")
            raise UsageError(f"{flag} is only used with --weighting {users}, not "
                             f"{method.name!r}")
    if args.param and not method.params:
        raise UsageError(f"--param {args.param[0]}: --weighting {method.name} has no "
                         "parameters")


def resolve_config(args):
    """Turn ``train_parser``'s arguments into a full, validated run configuration
    (writes nothing)."""
    if args.resume:
        check_resume_options(args)
        if not run_dir.has_checkpoint(args.resume):
            raise UsageError(f"--resume {args.resume!r}: no {run_dir.CHECKPOINT} in that "
                             "directory")
        from .evaluate import load_config  # every setting checked, the env made once
        config = load_config(args.resume)
        reached = run_dir.checkpoint_step(args.resume)
        if args.total_steps and args.total_steps < reached:
            raise UsageError(f"--total-steps {args.total_steps:,} is below the step the run "
                             f"has reached, {reached:,}; give at least that")
        for key in ("total_steps", "checkpoint_every"):
            if getattr(args, key):
                config[key] = getattr(args, key)
        config["out"] = args.resume
        return config

    if args.preset is None and args.env is None:
        raise UsageError(f"name a preset ({', '.join(sorted(PRESETS))}) or an environment "
                         "with --env GYM_ID")
    preset = PRESETS.get(args.preset, {})
    env_id = args.env or preset["env"]
    weighting = args.weighting or "dylam"
    method = METHODS[weighting]
    check_method_options(args, method)
    try:
        params = param_values(weighting, parse_params(args.param)) if method.params else None
    except ValueError as e:
        raise UsageError(str(e))
    probe = probe_env(env_id)
    algo = probe["algo"]
    if args.adv_norm is not None and algo != "ppo":
        raise UsageError(f"--adv-norm is PPO's; {env_id!r} has a continuous action space, "
                         "so it trains with DDPG")
    n = probe["reward_dim"]
    if n is None and method.vector:
        raise UsageError(f"environment {env_id!r} returns a scalar reward; DyLam and static "
                         "weights need a vector reward (reward_space), or use --weighting scalar")
    names = probe["reward_names"] if n else ["reward"]

    ranges = None
    if args.ranges == "auto":
        ranges = "auto"
    elif args.ranges is not None:
        try:
            r_min, r_max = parse_ranges(args.ranges)
        except ValueError as e:
            raise UsageError(str(e))
        if len(r_min) != n:
            raise UsageError(f"--ranges gives {len(r_min)} ranges but {env_id!r} has a reward "
                             f"vector of length {n}")
        ranges = [r_min, r_max]
    elif probe["reward_ranges"] is not None:
        rr = np.asarray(probe["reward_ranges"])
        ranges = [rr[:, 0].tolist(), rr[:, 1].tolist()]
    if "ranges" in method.options and ranges is None:
        raise UsageError(f"environment {env_id!r} declares no reward_ranges; give "
                         f"{weighting}'s ranges with --ranges=lo:hi,lo:hi,...")
    if ranges == "auto" and not method.auto_ranges:
        raise UsageError(f"--ranges auto is DyLam's; --weighting {weighting} needs ranges "
                         "lo:hi,... (or the environment's)")

    weights = None
    if "weights" in method.options:
        if args.weights is None:
            raise UsageError("--weighting static needs --weights w1,...,wN")
        try:
            weights = parse_floats(args.weights, "--weights")
        except ValueError as e:
            raise UsageError(str(e))
        if len(weights) != n:
            raise UsageError(f"--weights gives {len(weights)} weights but {env_id!r} has "
                             f"{n} reward components")

    seed = DEFAULTS["seed"] if args.seed is None else args.seed
    config = {
        "env": env_id,
        "algo": algo,
        "weighting": weighting,
        "reward_names": names,
        "train_reward_names": names if method.vector else [method.scalar_reward],
        "ranges": ranges,
        "weights": weights,
        "tau": preset.get("tau", DEFAULTS["tau"]) if args.tau is None else args.tau,
        "queue_len": args.queue_len or preset.get("queue_len", DEFAULTS["queue_len"]),
        "floor": (preset.get("floor", 0.0) if args.floor is None else args.floor)
                 if "floor" in method.options else 0.0,
        "total_steps": args.total_steps or preset.get("total_steps", DEFAULTS["total_steps"]),
        "seed": seed,
        "checkpoint_every": args.checkpoint_every or DEFAULTS["checkpoint_every"],
        "success_key": probe["success_key"],
    }
    if params is not None:
        config["params"] = params
    config["out"] = args.out or os.path.join("runs", run_name(env_id, algo, weighting, seed))
    try:
        if weights is not None:
            check_static_weights(weights)  # their signs; StaticWeights: that they are finite
        make_weighting(config)  # each method validates its tau, E, ranges, weights, params
    except ValueError as e:
        flags = [f"--{k.replace('_', '-')}" for k in method.options] + ["--param"] * bool(params)
        raise UsageError(f"{'/'.join(flags) or '--weighting ' + weighting}: {e}")
    cfg = algo_config(algo, args, saved=preset_saved(preset, weighting))
    try:
        check_memory(cfg, probe["obs_dim"], probe["n_out"], len(config["train_reward_names"]))
    except ValueError as e:
        raise UsageError(str(e))
    config["algo_config"] = cfg.to_dict()
    return config  # whether config["out"] may be written is train.check's to say


def check_out_dir(out):
    """UsageError naming ``out`` if the run directory could not be created or written;
    creates nothing (what ``prepare_out_dir`` checks first, and ``--dry-run`` alone)."""
    path = os.path.abspath(out)
    while not os.path.lexists(path):
        path = os.path.dirname(path)
    why = ("not a directory" if not os.path.isdir(path) else
           "not writable" if not os.access(path, os.W_OK | os.X_OK) else None)
    if why:
        where = "" if path == os.path.abspath(out) else f" ({path} is {why})"
        raise UsageError(f"cannot write the run directory {out!r}: {why}{where}")


def prepare_out_dir(config):
    """Create the run directory, or UsageError naming the path that cannot be written."""
    out = config["out"]
    check_out_dir(out)
    try:
        os.makedirs(out, exist_ok=True)
        if not os.access(out, os.W_OK | os.X_OK):
            raise PermissionError("not writable")
    except OSError as e:
        raise UsageError(f"cannot write the run directory {out!r}: "
                         f"{e.strerror or e}")


def algo_config(algo, args=None, saved=None):
    """The algorithm's hyperparameter dataclass, from saved values and the command line
    (UsageError for a value set twice, by a flag and by ``--set``)."""
    if algo == "ppo":
        from .ppo import PPOConfig as Config
    else:
        from .ddpg import DDPGConfig as Config
    values = dict(saved or {})
    if args is not None:
        try:
            given = parse_set(getattr(args, "set", None) or [], Config)
        except ValueError as e:
            raise UsageError(str(e))
        for key in ("num_envs", "adv_norm"):
            flag = getattr(args, key, None)
            if flag and key in given:
                raise UsageError(f"--{key.replace('_', '-')} {flag} and --set {key}="
                                 f"{given[key]} both set {key}; give one")
            if flag:
                values[key] = flag
        values.update(given)
    try:
        return Config(**values)
    except (TypeError, ValueError) as e:
        raise UsageError(str(e))


def make_weighting(config):
    """The weighter ``config["weighting"]`` names, built by its class's ``from_config``
    (``ValueError`` on bad values)."""
    return METHODS[config["weighting"]].from_config(dict(config, params=config.get("params") or {}))


def build_agent(config, num_envs=None):
    """Vector env, weighting and agent for a configuration (the same for train, resume and
    evaluate; ``num_envs`` overrides the configured number of environments)."""
    from envs.vector import make_vector_env
    from .ddpg import DDPG
    from .ppo import PPO
    saved = dict(config["algo_config"], **({"num_envs": num_envs} if num_envs else {}))
    cfg = algo_config(config["algo"], saved=saved)
    envs = make_vector_env(make_env_fn(config["env"], METHODS[config["weighting"]].scalar_reward),
                           cfg.num_envs,
                           len(config["train_reward_names"]))
    agent_class = {"ppo": PPO, "ddpg": DDPG}[config["algo"]]
    return agent_class(envs, make_weighting(config), cfg, seed=config["seed"],
                       total_steps=config["total_steps"], success_key=config.get("success_key"))
