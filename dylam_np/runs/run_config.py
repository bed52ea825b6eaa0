"""A run's configuration: what ``config.json`` holds, resolved from the command line's options
(``options.py``), and what it builds (environments, weighting, agent).

``resolve_config(args)`` turns parsed options into the configuration of a new run (a preset's
settings, the environment's reward layout from ``env_probe``, the method's options and
parameters, the hyperparameters) and checks it: the library validates its own arguments
(``DyLam``, ``StaticWeights``, ``PPOConfig``, ``DDPGConfig`` raise ``ValueError``), and what only
the command line knows (the environment's spaces, memory, the signs of ``--weights``, which
options go together) is checked here, each ``ValueError`` turned into ``UsageError``, which
each command prints as one line with exit code 2. ``load_config`` reads a run's saved
configuration back and checks it; ``build_agent`` makes the vector env, the weighter and the
agent that train, resume and evaluate share.
"""
import hashlib
import json
import os
import re

import numpy as np

from . import run_dir
from .env_probe import probe_env, make_env_fn
from .errors import UsageError
from .locking import check_path_length, make_dirs, remove_made
from .memory import check_memory
from .options import (parse_floats, parse_names, parse_params, parse_ranges, parse_set,
                      train_parser)
from .presets import DEFAULTS, PRESETS, preset_saved, preset_tau
from .run_dir import CONFIG, RUN_KEYS, NotARunDirectory, read_config
from ..weighting import METHODS, param_values
from ..weighting.static import check_static_weights


def run_name(env_id, algo, weighting, seed, tags=()):
    """The default run directory's name, ``<env>__<algo>__<weighting>[__<tag>...]__<seed>``:
    ``tags`` (``weighting_tags``) tell apart runs that differ only in their weighting's
    flags, so the second does not land in the first's directory."""
    short = re.sub(r"[^A-Za-z0-9_.-]+", "_", env_id.split(":")[-1].split("/")[-1])
    return f"{short}__{algo}__{weighting}" + "".join(f"__{t}" for t in tags) + f"__{seed}"


def weighting_tags(method, ranges, declared, weights, params):
    """What the default run directory's name adds for the weighting settings that tell runs
    apart, from their values (so that two spellings of one configuration share it):
    ``ranges-auto``, or ``ranges-`` and 8 hex digits of their SHA-1 where they are not the
    environment's ``declared`` ones; ``weights-`` and theirs; each parameter off its
    method's default, as ``temperature2``."""
    def digest(value):
        return hashlib.sha1(json.dumps(value).encode()).hexdigest()[:8]
    tags = []
    if ranges == "auto":
        tags.append("ranges-auto")
    elif ranges is not None and ranges != declared:
        tags.append("ranges-" + digest(ranges))
    if weights is not None:
        tags.append("weights-" + digest(weights))
    tags += [f"{k}{v:g}" for k, v in sorted((params or {}).items()) if v != method.params[k][0]]
    return tags


def settings_tags(config, defaults, cfg, default_cfg):
    """What the default run directory's name adds for the other settings that differ from
    the environment's first preset's (with ``--env``, from the project's defaults): ``tau0.5``, ``E20`` and
    ``floor0.05`` for DyLam's smoothing, queue length and floor, and ``hp-`` with 8 hex
    digits of the SHA-1 of the algorithm's hyperparameters that ``--set``, ``--num-envs`` or
    ``--adv-norm`` changed. Two runs that differ in any of them get two directories."""
    tags = [f"{short}{config[key]:g}" for key, short in (("tau", "tau"), ("queue_len", "E"),
                                                        ("floor", "floor"))
            if config[key] != defaults[key]]
    moved = {k: v for k, v in sorted(cfg.items()) if default_cfg.get(k) != v}
    if moved:
        tags.append("hp-" + hashlib.sha1(json.dumps(moved).encode()).hexdigest()[:8])
    return tags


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


#: The first word of a weighting method's ValueError -> the run setting it is about.
MESSAGE_FLAGS = {"tau": "tau", "floor": "floor", "queue_len": "queue_len", "r_min": "ranges",
                 "r_max": "ranges", "component": "ranges", "weights": "weights",
                 "one": "weights"}


def flag_of(message, method, params=None):
    """The one flag a weighting method's ``ValueError`` message is about (``--tau`` for "tau
    must be in [0, 1), ..."), ``--param`` for one of ``params``, or None where it names none
    of them."""
    first = message.split(" ", 1)[0]
    key = MESSAGE_FLAGS.get(first)
    if key is not None and key in method.options:
        return f"--{key.replace('_', '-')}"
    if params and (first in params or any(first == f"{method.name}'s" and f" {k} " in message
                                          for k in params)):
        return "--param"
    return None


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
    if args.names is not None:
        if args.env is None:
            raise UsageError(f"--names is for --env runs; the preset {args.preset!r} names its "
                             f"components ({', '.join(names)})")
        if not n:
            raise UsageError(f"--names: {env_id!r} returns a scalar reward, which has no "
                             "components to name")
        try:
            names = parse_names(args.names, n)
        except ValueError as e:
            raise UsageError(str(e))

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
    declared = None
    if probe["reward_ranges"] is not None:
        rr = np.asarray(probe["reward_ranges"])
        declared = [rr[:, 0].tolist(), rr[:, 1].tolist()]
    if ranges is None:
        ranges = declared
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
        "tau": preset_tau(preset) if args.tau is None else args.tau,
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
    cfg = algo_config(algo, args, saved=preset_saved(preset, weighting))
    # names are measured from the environment's first preset (lunar, soccer, soccer-vss),
    # so that lunar-thesis, or lunar with lunar-thesis's flags, get a directory of their own
    base = next((p for p in PRESETS.values() if p["env"] == env_id), {})
    default_cfg = algo_config(algo, saved=preset_saved(base, weighting))
    defaults = {"tau": preset_tau(base),
                "queue_len": base.get("queue_len", DEFAULTS["queue_len"]),
                "floor": base.get("floor", 0.0) if "floor" in method.options else 0.0}
    config["out"] = args.out or os.path.join("runs", run_name(
        env_id, algo, weighting, seed,
        weighting_tags(method, ranges, declared, weights, params)
        + settings_tags(config, defaults, cfg.to_dict(), default_cfg.to_dict())))
    try:
        if weights is not None:
            check_static_weights(weights)  # their signs; StaticWeights: that they are finite
        make_weighting(config)  # each method validates its tau, E, ranges, weights, params
    except ValueError as e:
        flag = flag_of(str(e), method, params)
        if flag == "--ranges" and args.ranges is None:
            flag = f"the reward_ranges of {env_id!r}"
        if flag is None:  # a message that names no one flag: every flag it may come from
            flags = ([f"--{k.replace('_', '-')}" for k in method.options]
                     + ["--param"] * bool(params))
            flag = "/".join(flags) or "--weighting " + weighting
        raise UsageError(f"{e}" if str(e).startswith("--weighting") else f"{flag}: {e}")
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
    if os.path.isdir(path):
        try:
            check_path_length(out)
        except UsageError as e:
            raise UsageError(f"cannot write the run directory: {e}") from None
    why = ("not a directory" if not os.path.isdir(path) else
           "not writable" if not os.access(path, os.W_OK | os.X_OK) else None)
    if why:
        where = "" if path == os.path.abspath(out) else f" ({path} is {why})"
        raise UsageError(f"cannot write the run directory {out!r}: {why}{where}")


def prepare_out_dir(config):
    """Create the run directory, or UsageError naming the path that cannot be written.
    Returns the directories it made (``locking.remove_made`` takes them away again if the
    run is refused after all)."""
    out = config["out"]
    check_out_dir(out)
    made = []
    try:
        made = make_dirs(out)
        if not os.access(out, os.W_OK | os.X_OK):
            raise PermissionError("not writable")
    except OSError as e:
        remove_made(made)
        raise UsageError(f"cannot write the run directory {out!r}: "
                         f"{e.strerror or e}")
    return made


def algo_config(algo, args=None, saved=None):
    """The algorithm's hyperparameter dataclass, from saved values and the command line
    (UsageError for a value set twice, by a flag and by ``--set``)."""
    if algo == "ppo":
        from ..core.ppo import PPOConfig as Config
    else:
        from ..core.ddpg import DDPGConfig as Config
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
    from ..core.ddpg import DDPG
    from ..core.ppo import PPO
    saved = dict(config["algo_config"], **({"num_envs": num_envs} if num_envs else {}))
    cfg = algo_config(config["algo"], saved=saved)
    envs = make_vector_env(make_env_fn(config["env"], METHODS[config["weighting"]].scalar_reward,
                                       config.get("success_key")),
                           cfg.num_envs,
                           len(config["train_reward_names"]))
    agent_class = {"ppo": PPO, "ddpg": DDPG}[config["algo"]]
    return agent_class(envs, make_weighting(config), cfg, seed=config["seed"],
                       total_steps=config["total_steps"], success_key=config.get("success_key"))


def load_config(run_dir):
    """The run's ``config.json``, checked to hold every setting of a run, an environment
    that can be made and whose reward and action space are the run's, and values its
    weighting and algorithm accept; ``UsageError`` naming the file otherwise."""
    try:
        config = read_config(run_dir, RUN_KEYS)
    except NotARunDirectory as e:  # DamagedRunFile too
        raise UsageError(str(e))
    path = os.path.join(run_dir, CONFIG)
    try:
        probe = probe_env(config["env"])
    except UsageError as e:
        raise UsageError(f"{path}: setting 'env': {e}")
    n, names = probe["reward_dim"] or 1, config["reward_names"]
    if len(names) != n or probe["algo"] != config["algo"]:
        kind = {"ppo": "discrete", "ddpg": "continuous"}[probe["algo"]]
        raise UsageError(f"{path}: a {config['algo']} run with {len(names)} reward components, "
                         f"but {config['env']!r} has {n} and a {kind} action space")
    try:
        make_weighting(config)
    except (ValueError, TypeError, OverflowError) as e:
        raise UsageError(f"{path}: weighting {config['weighting']!r}: {e}")
    try:
        algo_config(config["algo"], saved=config["algo_config"])
    except UsageError as e:
        raise UsageError(f"{path}: setting 'algo_config': {e}")
    return config
