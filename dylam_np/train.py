"""Train an agent with static or dynamic reward weights: ``python -m dylam_np.train``.

Examples::

    python -m dylam_np.train lunar                          # PPO + DyLam on LunarLanderStrat
    python -m dylam_np.train lunar --weighting scalar       # plain PPO, the thesis's baseline
    python -m dylam_np.train lunar --weighting static --weights 0.1,0.1,...
    python -m dylam_np.train soccer                         # DDPG + DyLam on VSSStrat
    python -m dylam_np.train soccer --set actor_lr=3e-4 --set critic_hidden=256,256
    python -m dylam_np.train --env my_pkg:MyEnv-v0 --ranges=-1:0,0:1
    python -m dylam_np.train --resume runs/LunarLanderStrat-v0__ppo__dylam__1

``--env`` takes any id ``gymnasium.make`` accepts (``module:Name-v0`` imports ``module``
first) whose reward is a vector (the MO-Gymnasium convention). The algorithm follows the
action space: discrete -> PPO, continuous -> DDPG. Bad input exits with code 2 and one line
on stderr, before anything is written. Ctrl-C stops at the end of the current iteration,
writes a checkpoint and flushes the CSVs; ``--resume DIR`` continues from it.
"""
import argparse
import json
import math
import os
import re
import signal
import sys
import time

import numpy as np

PRESETS = {
    "lunar": {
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
        # Sized for ~12 minutes per 1M-step run, two runs on two cores (docs/errata.md 19, 20):
        # * Table 2 decays the exploration sigma every 3000 gradient updates, sized for runs
        #   of 8M+ steps; at this budget sigma would stay above 0.35 (OU spread ~1.9 sigma,
        #   i.e. mostly noise). Ten times faster reaches the 0.15 floor after ~50k updates.
        # * 2 x 128 networks make ~2.5x the updates per second of 2 x 256;
        # * Table 2's learning rates (1e-4 both) left DyLam and Balanced below a goal score
        #   of 0.25 after 1M steps; 3e-4 (actor) and 1e-3 (critic) score from ~300k steps.
        "algo_config": {"sigma_decay_every": 300, "actor_hidden": (128, 128),
                        "critic_hidden": (128, 128), "actor_lr": 3e-4, "critic_lr": 1e-3},
    },
    # Table 2 as printed: its six-layer networks, 5M replay, 100k warm-up, 20 environment
    # steps per gradient step, learning rates 1e-4, DyLam's soft update 0.99999, and the
    # ~8M steps of the thesis's soccer curves. Hours per run on a CPU; here for fidelity.
    "soccer-table2": {
        "env": "dylam/VSSStrat-v0",
        "total_steps": 8_000_000,
        "tau": 0.99999,
        "queue_len": 10,
        "algo_config": "table2",
    },
}
DEFAULTS = {"total_steps": 1_000_000, "tau": 0.995, "queue_len": 10, "seed": 1}
SUCCESS_KEYS = ("landed", "goal")


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def build_parser():
    p = _Parser(prog="python -m dylam_np.train", description=__doc__.split("\n")[0],
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("preset", nargs="?", choices=sorted(PRESETS),
                   help="a ready-made experiment (may be left out with --env or --resume)")
    p.add_argument("--env", help="any gymnasium id with a vector reward (module:Name-v0 ok)")
    p.add_argument("--ranges", help="DyLam ranges R_min:R_max per component, comma-separated")
    p.add_argument("--weighting", choices=("dylam", "static", "scalar"), default=None,
                   help="dylam (default), static (--weights) or scalar (original reward)")
    p.add_argument("--weights", help="static weights w1,...,wN")
    p.add_argument("--total-steps", type=_positive_int, help="environment steps to train for")
    p.add_argument("--seed", type=int, help="seed of every random source (default 1)")
    p.add_argument("--num-envs", type=_positive_int, help="concurrent environments")
    p.add_argument("--tau", type=float, help="DyLam smoothing factor of Eq. 4.5, in [0, 1)")
    p.add_argument("--queue-len", type=_positive_int, help="DyLam reward queue length E")
    p.add_argument("--adv-norm", choices=("weighted", "joint", "none"),
                   help="PPO advantage normalisation (default weighted)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="set one field of the algorithm's config (PPOConfig or DDPGConfig), "
                        "e.g. actor_lr=3e-4 or hidden=128,128; repeatable")
    p.add_argument("--checkpoint-every", type=_positive_int, default=None,
                   help="steps between checkpoints (default 100000)")
    p.add_argument("--out", help="run directory (default runs/<env>__<algo>__<weighting>__<seed>)")
    p.add_argument("--resume", metavar="DIR", help="continue the run saved in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def _positive_int(text):
    try:
        value = int(text.replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def parse_floats(text, what):
    """``"0.1,0.2"`` -> ``[0.1, 0.2]``, finite numbers only."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise UsageError(f"{what} must be comma-separated numbers, got {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{what} must be finite numbers, got {text!r}")
    return values


def parse_ranges(text):
    """``"-1:0,0:1"`` -> ``([-1, 0], [0, 1])`` as (r_min, r_max) lists, checked."""
    r_min, r_max = [], []
    for item in text.split(","):
        parts = item.split(":")
        try:
            lo, hi = (float(x) for x in parts)
        except ValueError:
            raise UsageError(f"--ranges: each range must be lo:hi, got {item!r} in {text!r}")
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise UsageError(f"--ranges: bounds must be finite, got {item!r}")
        if hi <= lo:
            raise UsageError(f"--ranges: range {item!r} is empty or inverted (need lo < hi)")
        r_min.append(lo)
        r_max.append(hi)
    return r_min, r_max


def parse_set(items, config_class):
    """``["actor_lr=3e-4", "critic_hidden=128,128"]`` -> typed values for ``config_class``.

    Each value is read by the type of the field's annotation: tuples as comma-separated
    integers, bools as true/false, ``none`` for a field whose default is None.
    """
    import dataclasses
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
                value = [_positive_int(x) for x in text.split(",")]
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


def run_name(env_id, algo, weighting, seed):
    short = re.sub(r"[^A-Za-z0-9_.-]+", "_", env_id.split(":")[-1].split("/")[-1])
    return f"{short}__{algo}__{weighting}__{seed}"


# --------------------------------------------------------------------------- environments

def make_env_fn(env_id, scalar):
    """A picklable factory for one training environment."""
    def make():
        import gymnasium as gym
        import envs  # noqa: F401  (registers dylam/ environments)
        from envs.wrappers import OriginalReward
        env = gym.make(env_id)
        return OriginalReward(env) if scalar else env
    return make


def probe_env(env_id):
    """Make one env to learn its reward layout and action space; UsageError if it can't."""
    import gymnasium as gym
    import envs  # noqa: F401
    from envs.vector import reward_dim
    try:
        env = gym.make(env_id)
    except (gym.error.Error, ModuleNotFoundError, ImportError, AttributeError) as e:
        raise UsageError(f"unknown environment {env_id!r}: {e}")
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

def read_run_config(run_dir):
    """The ``config.json`` of a run directory; UsageError if there is none."""
    path = os.path.join(run_dir, "config.json")
    if not os.path.isfile(path):
        raise UsageError(f"{run_dir!r} has no config.json (is it a run directory?)")
    with open(path) as f:
        return json.load(f)


def resolve_config(args):
    """Turn the command line into a full, validated run configuration (writes nothing)."""
    if args.resume:
        if args.set:
            raise UsageError("--set cannot change a saved run's hyperparameters; --resume "
                             "continues it as it was configured")
        path = os.path.join(args.resume, "checkpoint.npz")
        if not os.path.isfile(path):
            raise UsageError(f"--resume {args.resume!r}: no checkpoint.npz in that directory")
        config = read_run_config(args.resume)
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
    if args.ranges is not None:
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

    tau = preset.get("tau", DEFAULTS["tau"]) if args.tau is None else args.tau
    if not (math.isfinite(tau) and 0.0 <= tau < 1.0):
        raise UsageError(f"--tau must be in [0, 1), got {tau}")
    seed = DEFAULTS["seed"] if args.seed is None else args.seed
    config = {
        "env": env_id,
        "algo": algo,
        "weighting": weighting,
        "reward_names": names,
        "train_reward_names": ["original"] if weighting == "scalar" else names,
        "ranges": ranges,
        "weights": weights,
        "tau": tau,
        "queue_len": args.queue_len or preset.get("queue_len", DEFAULTS["queue_len"]),
        "total_steps": args.total_steps or preset.get("total_steps", DEFAULTS["total_steps"]),
        "seed": seed,
        "checkpoint_every": args.checkpoint_every or 100_000,
        "success_key": probe["success_key"],
    }
    config["out"] = args.out or os.path.join("runs", run_name(env_id, algo, weighting, seed))
    saved = preset.get("algo_config")
    if saved == "table2":
        from .ddpg import table2_preset
        saved = table2_preset().to_dict()
    algo_cfg = algo_config(algo, args, saved=saved)
    config["algo_config"] = algo_cfg.to_dict()
    if os.path.isfile(os.path.join(config["out"], "checkpoint.npz")):
        raise UsageError(f"{config['out']!r} already holds a run; continue it with --resume "
                         f"{config['out']} or choose another --out")
    return config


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
    from .weighting import DyLam, StaticWeights
    if config["weighting"] == "scalar":
        return StaticWeights([1.0])
    if config["weighting"] == "static":
        return StaticWeights(config["weights"])
    r_min, r_max = config["ranges"]
    return DyLam(r_min, r_max, queue_len=config["queue_len"], tau=config["tau"],
                 keep_history=False)


def build_agent(config):
    """Vector env, weighting and agent for a configuration (the same for train and resume)."""
    from envs.vector import make_vector_env
    cfg = algo_config(config["algo"], saved=config["algo_config"])
    scalar = config["weighting"] == "scalar"
    n_train = len(config["train_reward_names"])
    envs = make_vector_env(make_env_fn(config["env"], scalar), cfg.num_envs, n_train)
    weighting = make_weighting(config)
    success_key = config.get("success_key")
    if config["algo"] == "ppo":
        from .ppo import PPO
        agent = PPO(envs, weighting, cfg, config["seed"], config["total_steps"], success_key)
    else:
        from .ddpg import DDPG
        agent = DDPG(envs, weighting, cfg, config["seed"], success_key)
    return agent


# --------------------------------------------------------------------------- the loop

class _Stop:
    """Ctrl-C asks the loop to stop after the current iteration; a second one aborts."""

    def __init__(self):
        self.requested = False

    def __call__(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print("\ninterrupt: finishing this iteration, then writing a checkpoint "
              "(Ctrl-C again to abort)", file=sys.stderr, flush=True)


def train(config, resume=False, quiet=False, stop=None):
    """Run (or continue) training as configured. Returns True if it ran to the end,
    False if it was interrupted (a checkpoint is written either way)."""
    from .nn import load_state, save_state
    from .runs import Run

    agent = build_agent(config)
    resume_step = None
    if resume:
        agent.load_state_dict(load_state(os.path.join(config["out"], "checkpoint.npz")))
        resume_step = agent.global_step
    run = Run(config["out"], config, config["reward_names"], agent.loss_names,
              config.get("success_key"), resume_step, config["train_reward_names"])
    total = int(config["total_steps"])
    every = int(config["checkpoint_every"])
    next_ckpt = (agent.global_step // every + 1) * every
    stop = stop or _Stop()
    old_handler = signal.signal(signal.SIGINT, stop) if callable(stop) and _main_thread() else None
    last_print = 0.0
    try:
        while agent.global_step < total and not stop.requested:
            losses = agent.iterate()
            for ep in agent.pop_episodes():
                run.log_episode(ep)
            for step, w in agent.pop_weights():
                run.log_weights(step, w)
            run.log_losses(agent.global_step, losses)
            if agent.global_step >= next_ckpt:
                save_state(run.checkpoint_path, agent.state_dict())
                run.flush()
                next_ckpt += every
            now = time.perf_counter()
            if not quiet and (now - last_print > 2.0 or agent.global_step >= total):
                print(run.progress_line(agent.global_step, total, agent.weighting.weights,
                                        getattr(agent, "n_updates", None)), flush=True)
                last_print = now
    finally:
        save_state(run.checkpoint_path, agent.state_dict())
        run.flush()
        run.close()
        agent.envs.close()
        if old_handler is not None:
            signal.signal(signal.SIGINT, old_handler)
    if stop.requested:
        print(f"stopped at step {agent.global_step:,}; checkpoint written. Continue with:\n"
              f"  python -m dylam_np.train --resume {config['out']}", file=sys.stderr)
        return False
    from .plots import plot_run
    for path in plot_run(config["out"]):
        if not quiet:
            print(f"wrote {path}")
    return True


def _main_thread():
    import threading
    return threading.current_thread() is threading.main_thread()


def main(argv=None):
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        config = resolve_config(args)
    except UsageError as e:
        print(f"{parser.prog}: error: {e}", file=sys.stderr)
        return 2
    if not args.quiet:
        what = "resuming" if args.resume else "training"
        print(f"{what} {config['algo']} + {config['weighting']} on {config['env']} for "
              f"{config['total_steps']:,} steps -> {config['out']}", flush=True)
    finished = train(config, resume=bool(args.resume), quiet=args.quiet)
    return 0 if finished else 130


if __name__ == "__main__":
    sys.exit(main())
