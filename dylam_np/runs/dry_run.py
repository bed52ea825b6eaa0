"""What ``python -m dylam_np.train --dry-run`` prints: the resolved configuration.

``train.main`` makes every check a run makes before it writes (``runs.train.check``), then, with
``--dry-run``, prints ``describe(config, args)`` instead of creating the run directory: the
preset and where the configuration departs from the thesis (``runs.presets.departures``, with
the errata entries), the environment, algorithm and weighting, the seed, the budget and the
output directory. Nothing is written.
"""
import os

import numpy as np

from . import presets
from .run_dir import run_state
from ..weighting import METHODS


def _ranges(config, declared):
    if config["ranges"] == "auto":
        return (f"auto, estimated from the run's episodes (beyond the thesis; errata "
                f"{presets.AUTO_RANGES_ERRATUM})")
    pairs = ",".join(f"{lo:g}:{hi:g}" for lo, hi in zip(*config["ranges"]))
    thesis = presets.THESIS.get(config["env"])
    if declared is not None and presets.fmt(config["ranges"]) == presets.fmt(declared):
        return pairs + (f" (the environment's: the thesis's, {thesis['ranges']})" if thesis
                        else " (the environment's)")
    return pairs + " (given)"


def declared_ranges(env):
    """The environment's own DyLam ranges as a configuration holds them, or None."""
    from .env_probe import probe_env
    found = probe_env(env)["reward_ranges"]
    if found is None:
        return None
    rr = np.asarray(found)
    return [rr[:, 0].tolist(), rr[:, 1].tolist()]


#: What a method that trains on one scalar reward (``scalar_reward``) trains on, in words.
SCALAR_REWARDS = {"original": "the environment's original (scalar) reward",
                  "sum": "the sum of the reward components"}


def describe(config, args):
    """The lines ``--dry-run`` prints for a configuration ``runs.train.check`` accepted."""
    out, env = config["out"], config["env"]
    lines = ["dry run: every check passed; nothing was written"]
    if args.resume:
        state, step, total = run_state(out)
        lines.append(f"resume       {out}: {state} at step {step:,} of {total:,}; continues to "
                     f"{config['total_steps']:,} as its config.json says")
    elif args.preset:
        lines.append(f"preset       {args.preset}: {presets.about(args.preset)}")
    else:
        lines.append("preset       none (--env)")
    names = config["reward_names"]
    unnamed = (getattr(args, "names", None) is None and len(names) > 1
               and names == [f"r{i}" for i in range(len(names))])
    lines.append(f"environment  {env} ({len(names)} reward component"
                 f"{'s' * (len(names) != 1)}: {', '.join(names)})"
                 + ("; the environment declares no reward_names: --names "
                    + ",".join(f"name{i}" for i in range(len(names))) + " names them"
                    if unnamed else ""))
    lines.append(f"algorithm    {config['algo']}, weighting {config['weighting']}")
    method = METHODS[config["weighting"]]
    lines.append(f"method       {method.about}")
    if not method.vector:
        lines.append(f"reward       {SCALAR_REWARDS[method.scalar_reward]}")
    settings = [f"{k} {presets.fmt(config[k])}" for k in ("weights", "tau", "queue_len", "floor")
                if k in method.options]
    settings += [f"{k} {v:g}" for k, v in (config.get("params") or {}).items()]
    declared = None
    if "ranges" in method.options:
        declared = declared_ranges(env) if config["ranges"] != "auto" else None
        settings.append(f"ranges {_ranges(config, declared)}")
    if settings:
        lines.append(f"settings     {', '.join(settings)}")
    lines.append(f"seed         {config['seed']}")
    lines.append(f"steps        {config['total_steps']:,}, a checkpoint every "
                 f"{config['checkpoint_every']:,}")
    where = ("resumed in place" if args.resume else "exists, holds no run" if os.path.isdir(out)
             else "would be created")
    lines.append(f"output       {out} ({where})")
    thesis = presets.THESIS.get(env)
    if thesis is None:
        lines.append("thesis       not an environment of the thesis: nothing to compare with")
        return "\n".join(lines)
    found = presets.departures(config, declared)
    if not found:
        lines.append(f"thesis       no departure from the thesis ({thesis['table']})")
    else:
        lines.append(f"departs from the thesis ({thesis['table']}):")
        lines += [f"  {presets.describe(*d, thesis['table'])}" for d in found]
    return "\n".join(lines)
