"""Evaluate a trained run's greedy policy: ``python -m dylam_np.evaluate RUN_DIR``.

    python -m dylam_np.evaluate runs/LunarLanderStrat-v0__ppo__dylam__1 --episodes 100
    python -m dylam_np.evaluate runs/VSSStrat-v0__ddpg__dylam__1 --gif soccer.gif
    python -m dylam_np.evaluate runs/LunarLanderStrat-v0__ppo__dylam__1 --checkpoint best

Reports the mean original return (Gymnasium's own reward where the env has one, else the
sum of the components), its standard error, and the success rate (landing or goal score)
over ``--episodes`` episodes of the deterministic policy (PPO: the most probable action;
DDPG: the actor's output, no noise). For a discrete policy it also reports the *sampled*
policy PPO trained: on Lunar Lander the two differ sharply, because the lander only counts
as "at rest" once Box2D lets its body sleep, and an argmax policy that keeps one engine
firing near the ground hovers until the time limit (see docs/errata.md). ``--policy``
picks one of them; ``--checkpoint best`` evaluates ``best.npz`` (the policy when the
100-episode mean return was at its best) instead of the final checkpoint; ``--gif FILE``
saves one episode of the first policy evaluated as an animation with matplotlib's Pillow
writer.

Before any episode is played, every file it reads is checked (``config.json``, the
checkpoint, its seed and the actor's shapes and finite weights, ``--gif``'s directory and
``MPLBACKEND``): a damaged or foreign one is one line on stderr and exit code 2, and nothing
is written. A policy whose output turns NaN mid-episode, or an environment whose reward
does, stops with one line, exit code 1. An episode still running after ``--max-steps``
steps (default 10,000, as ``check_env``'s) is cut there and counted in the report line.
"""
import os
import sys

import numpy as np

from ..core.blas import one_blas_thread
from ..core.distributions import NonFiniteLogits
from .env_contract import EnvContractError, EnvStepError, broken_env_message
from .env_probe import make_env_fn
from .errors import NonFinitePolicy, UsageError
from .options import ArgumentParser, positive_int, report, seed_int
from .run_config import build_agent, load_config
from .run_dir import BEST, CHECKPOINT, CONFIG, NotARunDirectory, load_checkpoint
from .run_plots import check_backend


def load_policy(run_dir, checkpoint="final"):
    """The run's configuration and the agent (``agent.act(obs, greedy)`` is the policy) with
    the actor of the final checkpoint or of ``best.npz`` (``checkpoint="best"``); every
    file checked first (``UsageError`` naming the file)."""
    config = load_config(run_dir)
    path = os.path.join(run_dir, {"final": CHECKPOINT, "best": BEST}[checkpoint])
    try:
        state = load_checkpoint(run_dir, checkpoint, only=("actor", "counters"))
    except NotARunDirectory as e:  # DamagedRunFile too
        raise UsageError(str(e))
    counters = state.get("counters")
    seed = counters.get("seed") if isinstance(counters, dict) else None
    if seed is not None and seed != config["seed"]:  # PPO and DDPG keep their seed there
        raise UsageError(f"{path}: counters/seed is {seed}, but {CONFIG} says seed "
                         f"{config['seed']}: the checkpoint of another run")
    # one env is enough to build the networks; only the actor is loaded, because the rest
    # of a checkpoint (OU noise, replay) is shaped for the training envs
    try:
        agent = build_agent(config, num_envs=1)
    except (ValueError, TypeError, OverflowError) as e:  # a value no dataclass checks
        raise UsageError(f"{os.path.join(run_dir, CONFIG)}: the agent cannot be built from "
                         f"its settings ({type(e).__name__}: {' '.join(str(e).split())})")
    agent.envs.close()
    try:
        agent.actor.check_state_dict(state["actor"], "actor")
    except ValueError as e:
        raise UsageError(f"{path}: {e} (the checkpoint of another run or environment?)")
    bad = [key for key, value in state["actor"].items() if not np.all(np.isfinite(value))]
    if bad:  # its actions would be NaN (DDPG) or its logits (PPO): nothing to evaluate
        raise UsageError(f"{path}: actor/{bad[0]} holds a NaN or infinite value"
                         + (f" (and {len(bad) - 1} more of its arrays)" if len(bad) > 1 else "")
                         + ": a diverged policy, which cannot be evaluated")
    agent.actor.load_state_dict(state["actor"])
    return config, agent



def check_gif_path(path):
    """``UsageError`` unless an animated GIF can be written at ``path``: a name ending in
    .gif, not a directory, in a directory that exists and can be written."""
    where = os.path.dirname(path) or "."
    if not path.lower().endswith(".gif"):
        why = "must be a file name ending in .gif"
    elif os.path.isdir(path):
        why = "is a directory; give a file name ending in .gif"
    elif not os.path.isdir(where):
        why = f"is in {where!r}, which is " + ("not a directory" if os.path.exists(where)
                                               else "missing")
    elif not os.access(where, os.W_OK | os.X_OK) or (os.path.exists(path)
                                                     and not os.access(path, os.W_OK)):
        why = "cannot be written (permission denied)"
    else:
        return path
    raise UsageError(f"--gif {path!r} {why}")


#: The default cap on an evaluated episode's length (``--max-steps``), as check_env's.
MAX_STEPS = 10_000


def check_finite_reward(reward, info, names, env_steps, episode, seed):
    """``EnvContractError`` naming the component (or ``info["original_reward"]``) unless
    this step's reward is finite: a NaN would make every mean NaN, silently."""
    parts = np.atleast_1d(np.asarray(reward, dtype=np.float64))
    bad = np.flatnonzero(~np.isfinite(parts))
    where = f"(episode {episode}, seed {seed})"
    if bad.size:
        k = int(bad[0])
        name = f" ({names[k]})" if k < len(names) else ""
        raise EnvContractError(f"reward[{k}]{name}", f"is {parts[k]}, not a finite number "
                               f"{where}", env_steps)
    if "original_reward" in info and not np.isfinite(float(info["original_reward"])):
        raise EnvContractError('info["original_reward"]', f"is {info['original_reward']}, "
                               f"not a finite number {where}", env_steps)


@one_blas_thread
def evaluate(run_dir, episodes=100, seed=10_000, gif=None, greedy=True, checkpoint="final",
             loaded=None, max_steps=MAX_STEPS):
    """Run the greedy (or sampled) policy; returns mean return, its s.e., success rate.
    ``loaded``: what ``load_policy`` returned (default: load it here). An episode still
    running after ``max_steps`` steps is cut there (``result["cut"]`` counts them), so an
    environment that never ends cannot hang it."""
    config, agent = loaded or load_policy(run_dir, checkpoint)
    policy = lambda obs: agent.act(obs, greedy=greedy)  # noqa: E731
    key = config.get("success_key")
    env = make_env_fn(config["env"], success_key=key)()  # every step checked: env_contract
    names = list(config.get("reward_names") or ())
    returns, successes, components, cut = [], [], [], 0
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            total, done, info, parts, t = 0.0, False, {}, 0.0, 0
            while not done:
                if t >= max_steps:
                    cut += 1
                    break
                t += 1
                try:  # a NaN is checked here, not warned of
                    with np.errstate(over="ignore", invalid="ignore"):
                        action = policy(np.asarray(obs)[None])[0]
                except NonFiniteLogits:
                    action = np.nan
                if not np.all(np.isfinite(action)):
                    what = "logits are" if config["algo"] == "ppo" else "action is"
                    raise NonFinitePolicy(f"the policy's {what} NaN or infinite in episode "
                                          f"{i + 1} (seed {seed + i})")
                obs, reward, term, trunc, info = env.step(action)
                check_finite_reward(reward, info, names, getattr(env, "steps", t), i + 1,
                                    seed + i)
                total += (float(info["original_reward"]) if "original_reward" in info
                          else float(np.sum(reward)))
                parts = parts + np.atleast_1d(np.asarray(reward, dtype=np.float64))
                done = term or trunc
            returns.append(total)
            components.append(parts)
            if key:
                successes.append(float(info.get(key, 0.0)))
    finally:
        env.close()
    r = np.array(returns)
    result = {
        "policy": "greedy" if greedy else "sampled",
        "episodes": episodes,
        "cut": cut,
        "max_steps": max_steps,
        "mean_return": float(r.mean()),
        "stderr": float(r.std(ddof=1) / np.sqrt(len(r))) if len(r) > 1 else 0.0,
        "success_key": key,
        "success_rate": float(np.mean(successes)) if successes else float("nan"),
        # each component's mean return, in the order of config["reward_names"]
        "component_means": dict(zip(config["reward_names"],
                                    np.mean(components, axis=0).tolist())),
    }
    if gif:
        result["gif"] = save_gif(config["env"], policy, gif, seed)
    return result


def check_renders(env_id, seed):
    """``UsageError`` unless ``env_id`` made with ``render_mode="rgb_array"`` renders an
    image after reset (what ``--gif`` needs), checked before any episode is played."""
    import gymnasium as gym
    import envs  # noqa: F401
    try:
        env = gym.make(env_id, render_mode="rgb_array")
        try:
            env.reset(seed=seed)
            frame = env.render()
        finally:
            env.close()
    except Exception as e:
        raise UsageError(f"--gif: environment {env_id!r} cannot render frames with "
                         f"render_mode='rgb_array' ({type(e).__name__}: "
                         f"{' '.join(str(e).split())[:200]})") from None
    shape = getattr(frame, "shape", None)
    if shape is not None and getattr(frame, "dtype", None) != np.uint8:
        raise UsageError(f"--gif: environment {env_id!r} rendered an array of "
                         f"{getattr(frame, 'dtype', type(frame).__name__)}, not an RGB image "
                         "of uint8 (as render_mode='rgb_array' returns)")
    if shape is None or len(shape) != 3 or shape[-1] not in (3, 4):
        raise UsageError(f"--gif: environment {env_id!r} rendered "
                         f"{type(frame).__name__ if shape is None else f'an array of shape {shape}'}"
                         ", not an RGB image (H, W, 3)")


def save_gif(env_id, policy, path, seed, fps=30, max_frames=1000):
    """Render one greedy episode to an animated GIF (matplotlib + Pillow)."""
    import gymnasium as gym
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    import envs  # noqa: F401
    env = gym.make(env_id, render_mode="rgb_array")
    obs, _ = env.reset(seed=seed)
    frames, done = [env.render()], False
    while not done and len(frames) < max_frames:
        obs, _, term, trunc, _ = env.step(policy(np.asarray(obs)[None])[0])
        frames.append(env.render())
        done = term or trunc
    env.close()
    h, w = frames[0].shape[:2]
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.axis("off")
    image = ax.imshow(frames[0])
    anim = FuncAnimation(fig, lambda k: [image.set_data(frames[k])], frames=len(frames))
    # written beside PATH and renamed into place: a failed or concurrent write never leaves
    # half a GIF at PATH
    tmp = os.path.join(os.path.dirname(os.path.abspath(path)),
                       f".{os.path.basename(path)}.{os.getpid()}.gif")
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps))
        os.replace(tmp, path)
    except OSError as e:  # a full disk, a directory gone read-only meanwhile
        raise GifWriteError(f"writing the GIF {path!r} failed: {e.strerror or e}; nothing "
                            "written") from None
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


class GifWriteError(Exception):
    """The GIF could not be written (its message is the command's one line)."""


def main(argv=None):
    p = ArgumentParser(prog="python -m dylam_np.evaluate", description=__doc__.split("\n")[0])
    p.add_argument("run_dir")
    p.add_argument("--episodes", type=positive_int, default=100)
    p.add_argument("--seed", type=seed_int, default=10_000,
                   help="seed of the first episode (an integer >= 0)")
    p.add_argument("--policy", choices=("greedy", "sampled", "both"), default="both",
                   help="which policy to evaluate (sampled: discrete actions only)")
    p.add_argument("--gif", metavar="FILE", help="save one episode as an animated GIF")
    p.add_argument("--max-steps", type=positive_int, default=MAX_STEPS,
                   help=f"cut an episode still running after this many steps (default "
                        f"{MAX_STEPS:,}, as check_env's); the cut ones are counted")
    p.add_argument("--checkpoint", choices=("final", "best"), default="final",
                   help="the final checkpoint (default) or best.npz, the policy of the best "
                        "100-episode mean during training")
    try:
        args = p.parse_args(argv)
        if args.gif is not None:  # before any episode is played ('' too)
            check_gif_path(args.gif)
            check_backend()
        loaded = load_policy(args.run_dir, args.checkpoint)  # every file checked: one line
        if args.gif is not None:
            check_renders(loaded[0]["env"], args.seed)
        algo = loaded[0]["algo"]
        modes = {"greedy": [True], "sampled": [False], "both": [True, False]}[args.policy]
        if algo == "ddpg":
            if args.policy == "sampled":
                raise UsageError("--policy sampled needs a discrete (PPO) policy; DDPG's "
                                 "policy is deterministic")
            modes = [True]
        # one agent for both policies: the greedy one draws no random numbers
        results = [evaluate(args.run_dir, args.episodes, args.seed, args.gif if k == 0 else None,
                            greedy, args.checkpoint, loaded, args.max_steps)
                   for k, greedy in enumerate(modes)]
    except UsageError as e:
        return report(p.prog, e)
    except (EnvContractError, EnvStepError) as e:  # the environment broke mid-episode
        print(f"{p.prog}: error: {broken_env_message(loaded[0]['env'], e)}; nothing written",
              file=sys.stderr)
        return 1
    except NonFinitePolicy as e:
        print(f"{p.prog}: error: {e}; nothing written", file=sys.stderr)
        return 1
    except GifWriteError as e:
        print(f"{p.prog}: error: {e}", file=sys.stderr)
        return 1
    for result in results:
        line = (f"{result['policy']:>7} policy, {result['episodes']} episodes: mean return "
                f"{result['mean_return']:.1f} +- {result['stderr']:.1f} (s.e.)")
        if result["success_key"]:
            label = {"landed": "landing rate", "goal": "goal score"}.get(
                result["success_key"], result["success_key"])
            line += f", {label} {result['success_rate']:.2f}"
        if result["cut"]:
            line += (f"; {result['cut']} of them cut at --max-steps {result['max_steps']:,} "
                     "(still running)")
        print(line)
        print("        each component's mean return: " + ", ".join(
            f"{name} {value:.3g}" for name, value in result["component_means"].items()))
    if args.gif:
        print(f"wrote {results[0]['gif']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
