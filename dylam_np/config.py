"""The command line's configuration: parsing, presets, validation, and the factories that
build what a configuration names (environments, weighting, agent).

``train``, ``evaluate`` and ``sweep`` read their options through the public functions here.
Bad input raises ``UsageError``, which each command prints as one line with exit code 2.
The library validates its own arguments (``DyLam``, ``StaticWeights``, ``PPOConfig``,
``DDPGConfig`` raise ``ValueError``); this module builds them once while resolving a
configuration and turns their ``ValueError`` into ``UsageError``, so no check is typed twice.
"""
import argparse
import dataclasses
import math
import os
import re

import numpy as np

from . import run_dir

PRESETS = {
    # The main job: the thesis's settings plus, for DyLam, the three levers of the Lunar
    # Lander study (docs/results.md): each component's advantage standardised before
    # weighting, a floor of 0.02 under every weight, and no smoothing of the returns
    # (tau = 0; docs/errata.md entries 37-39). With --weighting static or scalar it is the
    # thesis's configuration.
    "lunar": {
        "env": "dylam/LunarLanderStrat-v0",
        "total_steps": 2_000_000,
        "tau": 0.0,
        "queue_len": 10,
        "floor": 0.02,
        "dylam_algo_config": {"adv_norm": "component"},
    },
    # Table 3 and Section 5.2.3 as printed: what the reproduction of Figs. 15-17 and 19 uses.
    "lunar-thesis": {
        "env": "dylam/LunarLanderStrat-v0",
        "total_steps": 2_000_000,
        "tau": 0.995,
        "queue_len": 10,
    },
    "soccer": {
        "env": "dylam/VSSStrat-v0",
        "total_steps": 1_000_000,
        "tau": 0.0,
        "queue_len": 10,
        # Sized for ~12 minutes per 1M-step run, two runs on two cores (docs/errata.md 19,
        # 20): the exploration schedule ten times faster than Table 2's, 2 x 128 networks,
        # learning rates 3e-4 (actor) and 1e-3 (critic).
        "algo_config": {"sigma_decay_every": 300, "actor_hidden": (128, 128),
                        "critic_hidden": (128, 128), "actor_lr": 3e-4, "critic_lr": 1e-3},
    },
    # Table 2 as printed (ddpg.table2_preset), DyLam's smoothing 0.99999 and the ~8M steps
    # of the thesis's soccer curves. Hours per run on a CPU; here for fidelity.
    "soccer-table2": {
        "env": "dylam/VSSStrat-v0",
        "total_steps": 8_000_000,
        "tau": 0.99999,
        "queue_len": 10,
        "algo_config": "table2",
    },
}
DEFAULTS = {"total_steps": 1_000_000, "tau": 0.995, "queue_len": 10, "seed": 1,
            "checkpoint_every": 100_000}
SUCCESS_KEYS = ("landed", "goal")
#: Optional packages of environments, and the command that installs each.
INSTALL_HINTS = {"mo_gymnasium": "pip install -r requirements-mo.txt"}


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse, raising ``UsageError`` instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def report(prog, error):
    """Print a ``UsageError`` as the one line every command prints; returns exit code 2."""
    import sys
    print(f"{prog}: error: {error}", file=sys.stderr)
    return 2


def positive_int(text):
    """argparse type: ``"1_000"`` -> 1000; anything below 1 is an error."""
    try:
        value = int(text.replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def parse_floats(text, what):
    """``"0.1,0.2"`` -> ``[0.1, 0.2]``."""
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise UsageError(f"{what} must be comma-separated numbers, got {text!r}")


def parse_ranges(text):
    """``"-1:0,0:1"`` -> ``([-1, 0], [0, 1])``, the (r_min, r_max) lists (``DyLam``
    checks that they are finite and not inverted)."""
    r_min, r_max = [], []
    for item in text.split(","):
        try:
            lo, hi = (float(x) for x in item.split(":"))
        except ValueError:
            raise UsageError(f"--ranges: each range must be lo:hi, got {item!r} in {text!r}")
        r_min.append(lo)
        r_max.append(hi)
    return r_min, r_max


def parse_set(items, config_class):
    """``["actor_lr=3e-4", "critic_hidden=128,128"]`` -> typed values for ``config_class``.

    Each value is read by the type of the field's annotation: tuples as comma-separated
    integers, bools as true/false, ``none`` for a field whose default is None.
    """
    fields = {f.name: f for f in dataclasses.fields(config_class)}
    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep:
            raise UsageError(f"--set expects KEY=VALUE, got {item!r}")
        if key not in fields:
            raise UsageError(f"--set: {config_class.__name__} has no field {key!r}; valid: "
                             + ", ".join(sorted(fields)))
        f = fields[key]
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        try:
            if text.strip().lower() == "none" and f.default is None:
                value = None
            elif kind == "tuple":
                value = [positive_int(x) for x in text.split(",")]
            elif kind == "bool":
                if text.strip().lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                value = text.strip().lower() in ("true", "1")
            elif kind == "int":
                value = int(text.replace("_", ""))
            elif kind == "float":
                value = float(text)
                if not math.isfinite(value):
                    raise ValueError
            else:
                value = text
        except (ValueError, argparse.ArgumentTypeError):
            expect = {"tuple": "comma-separated positive integers", "bool": "true or false",
                      "int": "an integer", "float": "a finite number"}.get(kind, kind)
            raise UsageError(f"--set {key}: expected {expect}, got {text!r}")
        values[key] = value
    return values


def train_parser():
    """The options of ``python -m dylam_np.train``."""
    p = ArgumentParser(prog="python -m dylam_np.train",
                       description="Train an agent with static or dynamic reward weights.")
    p.add_argument("preset", nargs="?", choices=sorted(PRESETS),
                   help="a ready-made experiment (may be left out with --env or --resume)")
    p.add_argument("--env", help="any gymnasium id with a vector reward (module:Name-v0 ok)")
    p.add_argument("--ranges", help="DyLam ranges R_min:R_max per component, comma-separated, "
                   "or 'auto' to estimate them from the run's own episodes")
    p.add_argument("--weighting", choices=("dylam", "static", "scalar"), default=None,
                   help="dylam (default), static (--weights) or scalar (original reward)")
    p.add_argument("--weights", help="static weights w1,...,wN")
    p.add_argument("--total-steps", type=positive_int, help="environment steps to train for")
    p.add_argument("--seed", type=int, help="seed of every random source (default 1)")
    p.add_argument("--num-envs", type=positive_int, help="concurrent environments")
    p.add_argument("--tau", type=float, help="DyLam smoothing factor of Eq. 4.5, in [0, 1)")
    p.add_argument("--queue-len", type=positive_int, help="DyLam reward queue length E")
    p.add_argument("--floor", type=float, help="DyLam: a lower bound on every weight, in "
                   "[0, 1/N) (default 0; the lunar preset 0.02)")
    p.add_argument("--adv-norm", choices=("weighted", "joint", "none", "component"),
                   help="PPO advantage normalisation (default weighted; the lunar preset "
                        "component)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="set one field of the algorithm's config (PPOConfig or DDPGConfig), "
                        "e.g. actor_lr=3e-4 or hidden=128,128; repeatable")
    p.add_argument("--checkpoint-every", type=positive_int, default=None,
                   help="steps between checkpoints (default 100000)")
    p.add_argument("--out", help="run directory (default runs/<env>__<algo>__<weighting>__<seed>)")
    p.add_argument("--resume", metavar="DIR", help="continue the run saved in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def run_name(env_id, algo, weighting, seed):
    short = re.sub(r"[^A-Za-z0-9_.-]+", "_", env_id.split(":")[-1].split("/")[-1])
    return f"{short}__{algo}__{weighting}__{seed}"


# --------------------------------------------------------------------------- environments

def make_env_fn(env_id, scalar):
    """A picklable factory for one training environment (``scalar``: train on the
    environment's original reward, ``envs.wrappers.OriginalReward``)."""
    def make():
        import gymnasium as gym
        import envs  # noqa: F401  (registers dylam/ environments)
        from envs.wrappers import OriginalReward
        env = gym.make(env_id)
        return OriginalReward(env) if scalar else env
    return make


def _install_hint(env_id):
    """``"; install it with: ..."`` when ``env_id`` names an optional package that is missing."""
    import importlib
    root = env_id.split(":")[0].split(".")[0] if ":" in env_id else None
    if root not in INSTALL_HINTS:
        return ""
    try:
        importlib.import_module(root)
    except ImportError:
        return f"; install it with: {INSTALL_HINTS[root]}"
    return ""


def probe_env(env_id):
    """Make one env to learn its reward layout and action space; UsageError if it can't."""
    import gymnasium as gym
    import envs  # noqa: F401
    from envs.vector import reward_dim
    try:
        env = gym.make(env_id)
    except (gym.error.Error, ImportError, AttributeError) as e:
        raise UsageError(f"unknown environment {env_id!r}: {e}{_install_hint(env_id)}")
    except Exception as e:  # a registered env that fails to build
        raise UsageError(f"environment {env_id!r} could not be made: {type(e).__name__}: {e}")
    u = env.unwrapped
    dim = reward_dim(env)
    # one step tells which info key flags success: "landed" (Lunar Lander), "goal" (soccer)
    env.reset(seed=0)
    step_info = env.step(env.action_space.sample())[4]
    info = {
        "reward_dim": dim,
        "reward_names": list(getattr(u, "reward_names", []) or
                             ([f"r{i}" for i in range(dim)] if dim else [])),
        "reward_ranges": (np.asarray(u.reward_ranges, dtype=float).tolist()
                          if getattr(u, "reward_ranges", None) is not None else None),
        "discrete": isinstance(env.action_space, gym.spaces.Discrete),
        "continuous": isinstance(env.action_space, gym.spaces.Box),
        "success_key": next((k for k in SUCCESS_KEYS if k in step_info), None),
    }
    env.close()
    return info


# --------------------------------------------------------------------------- configuration

def load_run_config(path):
    """The ``config.json`` of a run directory, or UsageError."""
    try:
        return run_dir.read_config(path)
    except run_dir.NotARunDirectory as e:
        raise UsageError(str(e))


def resolve_config(args):
    """Turn ``train_parser``'s arguments into a full, validated run configuration
    (writes nothing)."""
    if args.resume:
        if args.set:
            raise UsageError("--set cannot change a saved run's hyperparameters; --resume "
                             "continues it as it was configured")
        if not run_dir.has_checkpoint(args.resume):
            raise UsageError(f"--resume {args.resume!r}: no {run_dir.CHECKPOINT} in that "
                             "directory")
        config = load_run_config(args.resume)
        if args.total_steps:
            config["total_steps"] = args.total_steps
        config["out"] = args.resume
        return config

    if args.preset is None and args.env is None:
        raise UsageError(f"name a preset ({', '.join(sorted(PRESETS))}) or an environment "
                         "with --env GYM_ID")
    preset = PRESETS.get(args.preset, {})
    env_id = args.env or preset["env"]
    weighting = args.weighting or "dylam"
    probe = probe_env(env_id)
    if probe["discrete"]:
        algo = "ppo"
    elif probe["continuous"]:
        algo = "ddpg"
    else:
        raise UsageError(f"environment {env_id!r} has an action space this project does not "
                         "train (need Discrete for PPO or Box for DDPG)")
    n = probe["reward_dim"]
    if n is None and weighting != "scalar":
        raise UsageError(f"environment {env_id!r} returns a scalar reward; DyLam and static "
                         "weights need a vector reward (reward_space), or use --weighting scalar")
    names = probe["reward_names"] if n else ["reward"]

    ranges = None
    if args.ranges == "auto":
        if weighting != "dylam":
            raise UsageError(f"--ranges auto is only used with --weighting dylam, not {weighting!r}")
        ranges = "auto"
    elif args.ranges is not None:
        r_min, r_max = parse_ranges(args.ranges)
        if len(r_min) != n:
            raise UsageError(f"--ranges gives {len(r_min)} ranges but {env_id!r} has a reward "
                             f"vector of length {n}")
        ranges = [r_min, r_max]
    elif probe["reward_ranges"] is not None:
        rr = np.asarray(probe["reward_ranges"])
        ranges = [rr[:, 0].tolist(), rr[:, 1].tolist()]
    if weighting == "dylam" and ranges is None:
        raise UsageError(f"environment {env_id!r} declares no reward_ranges; give DyLam's "
                         "ranges with --ranges=lo:hi,lo:hi,...")

    weights = None
    if weighting == "static":
        if args.weights is None:
            raise UsageError("--weighting static needs --weights w1,...,wN")
        weights = parse_floats(args.weights, "--weights")
        if len(weights) != n:
            raise UsageError(f"--weights gives {len(weights)} weights but {env_id!r} has "
                             f"{n} reward components")
    elif args.weights is not None:
        raise UsageError(f"--weights is only used with --weighting static, not {weighting!r}")
    if weighting != "dylam":
        for flag, value in (("--tau", args.tau), ("--queue-len", args.queue_len),
                            ("--floor", args.floor)):
            if value is not None:
                raise UsageError(f"{flag} is only used with --weighting dylam, not {weighting!r}")

    seed = DEFAULTS["seed"] if args.seed is None else args.seed
    config = {
        "env": env_id,
        "algo": algo,
        "weighting": weighting,
        "reward_names": names,
        "train_reward_names": ["original"] if weighting == "scalar" else names,
        "ranges": ranges,
        "weights": weights,
        "tau": preset.get("tau", DEFAULTS["tau"]) if args.tau is None else args.tau,
        "queue_len": args.queue_len or preset.get("queue_len", DEFAULTS["queue_len"]),
        "floor": (preset.get("floor", 0.0) if args.floor is None else args.floor)
                 if weighting == "dylam" else 0.0,
        "total_steps": args.total_steps or preset.get("total_steps", DEFAULTS["total_steps"]),
        "seed": seed,
        "checkpoint_every": args.checkpoint_every or DEFAULTS["checkpoint_every"],
        "success_key": probe["success_key"],
    }
    config["out"] = args.out or os.path.join("runs", run_name(env_id, algo, weighting, seed))
    try:
        make_weighting(config)  # DyLam / StaticWeights validate tau, E, ranges and weights
    except ValueError as e:
        flag = {"static": "--weights", "dylam": "--ranges/--tau/--queue-len/--floor"}[weighting]
        raise UsageError(f"{flag}: {e}")
    saved = _preset_saved(preset, weighting)
    config["algo_config"] = algo_config(algo, args, saved=saved).to_dict()
    if run_dir.has_checkpoint(config["out"]):
        raise UsageError(f"{config['out']!r} already holds a run; continue it with --resume "
                         f"{config['out']} or choose another --out")
    return config


def prepare_out_dir(config):
    """Create the run directory, or UsageError naming the path that cannot be written."""
    out = config["out"]
    try:
        os.makedirs(out, exist_ok=True)
        if not os.access(out, os.W_OK | os.X_OK):
            raise PermissionError("not writable")
    except OSError as e:
        raise UsageError(f"cannot write the run directory {out!r}: "
                         f"{e.strerror or e}")


def _preset_saved(preset, weighting="dylam"):
    """The hyperparameter values a preset (a dict of ``PRESETS``) sets for ``weighting``,
    None for none (``dylam_algo_config`` applies to DyLam runs only)."""
    saved = preset.get("algo_config")
    if saved == "table2":
        from .ddpg import table2_preset
        saved = table2_preset().to_dict()
    if weighting == "dylam" and "dylam_algo_config" in preset:
        saved = dict(saved or {}, **preset["dylam_algo_config"])
    return saved


def preset_algo_config(name):
    """The DDPG hyperparameters a soccer preset gives a new run, as ``to_dict()``."""
    return algo_config("ddpg", saved=_preset_saved(PRESETS[name])).to_dict()


def algo_config(algo, args=None, saved=None):
    """The algorithm's hyperparameter dataclass, from saved values and the command line."""
    if algo == "ppo":
        from .ppo import PPOConfig as Config
    else:
        from .ddpg import DDPGConfig as Config
    values = dict(saved or {})
    if args is not None:
        if args.num_envs:
            values["num_envs"] = args.num_envs
        if getattr(args, "adv_norm", None) and algo == "ppo":
            values["adv_norm"] = args.adv_norm
        values.update(parse_set(getattr(args, "set", None) or [], Config))
    try:
        return Config(**values)
    except (TypeError, ValueError) as e:
        raise UsageError(str(e))


def make_weighting(config):
    """``StaticWeights``, ``DyLam`` or (``ranges`` "auto") ``AutoRangeDyLam`` as configured
    (``ValueError`` on bad values)."""
    from .weighting import AutoRangeDyLam, DyLam, StaticWeights
    if config["weighting"] == "scalar":
        return StaticWeights([1.0])
    if config["weighting"] == "static":
        return StaticWeights(config["weights"])
    floor = config.get("floor", 0.0)
    if config["ranges"] == "auto":
        return AutoRangeDyLam(len(config["reward_names"]), queue_len=config["queue_len"],
                              tau=config["tau"], keep_history=False, floor=floor)
    r_min, r_max = config["ranges"]
    return DyLam(r_min, r_max, queue_len=config["queue_len"], tau=config["tau"],
                 keep_history=False, floor=floor)


def build_agent(config, num_envs=None):
    """Vector env, weighting and agent for a configuration (the same for train, resume and
    evaluate; ``num_envs`` overrides the configured number of environments)."""
    from envs.vector import make_vector_env
    from .ddpg import DDPG
    from .ppo import PPO
    saved = dict(config["algo_config"], **({"num_envs": num_envs} if num_envs else {}))
    cfg = algo_config(config["algo"], saved=saved)
    scalar = config["weighting"] == "scalar"
    envs = make_vector_env(make_env_fn(config["env"], scalar), cfg.num_envs,
                           len(config["train_reward_names"]))
    agent_class = {"ppo": PPO, "ddpg": DDPG}[config["algo"]]
    return agent_class(envs, make_weighting(config), cfg, seed=config["seed"],
                       total_steps=config["total_steps"], success_key=config.get("success_key"))
