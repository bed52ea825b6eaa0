"""Whether a configuration fits in this machine's memory: ``memory_bytes`` adds up what an agent
allocates, by part; ``check_memory`` refuses, in one line, networks, a rollout or a replay buffer
that would not fit (the command line checks it before anything is written)."""
import os

import numpy as np


def mlp_params(sizes):
    """Parameters (weights and biases) of an MLP with layer widths ``sizes``."""
    return sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:]))


def memory_bytes(config, obs_dim, n_out, n_components):
    """About how many bytes an agent of ``config`` allocates, by part, each part named with
    the fields that size it. ``n_out``: PPO's number of actions, DDPG's action dimension.

    PPO: actor and critic, their gradients and Adam's two moments (4 copies); the rollout
    (``core.buffers.RolloutBuffer``, float64) held about 4 times (buffer, flat copy, copy in the
    networks' dtype, each epoch's shuffled copy), with the critic's activations over it.
    DDPG: actor and critic, their targets, gradients and Adam's moments (5 copies); the
    replay buffer's float32 rows ``(s, a, r, s')`` and bool ``terminated``
    (``core.buffers.ReplayBuffer``), twice if ``checkpoint_replay`` copies them into each
    checkpoint; a minibatch in float64 and its activations, a few times.
    """
    size = np.dtype(config.dtype).itemsize
    if hasattr(config, "hidden"):  # PPOConfig
        params = (mlp_params([obs_dim, *config.hidden, n_out])
                  + mlp_params([obs_dim, *config.hidden, n_components]))
        rows = config.num_envs * (config.num_steps + 1)
        rollout = rows * (32 * (obs_dim + 3 * n_components + 3) + 2 * size * sum(config.hidden))
        return {"the networks (hidden)": 4 * size * params,
                "the rollout (num_envs x num_steps)": rollout}
    a, c = config.actor_hidden, config.critic_hidden
    params = (mlp_params([obs_dim, *a, n_out])
              + mlp_params([obs_dim + n_out, *c, n_components]))
    row = 4 * (2 * obs_dim + n_out + n_components) + 1
    batch = config.batch_size * 4 * (8 * (2 * obs_dim + n_out + n_components) + size * sum(a + c))
    return {"the networks (actor_hidden, critic_hidden)": 5 * size * params,
            "the replay buffer (buffer_size)": config.buffer_size * row
            * (2 if config.checkpoint_replay else 1),
            "the minibatches (batch_size)": batch}


def physical_memory():
    """The machine's physical memory in bytes, or None where the system does not say
    (then no configuration is refused for its size)."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None
    return total if total > 0 else None


def check_memory(config, obs_dim, n_out, n_components, limit=None):
    """``ValueError`` if an agent of ``config`` would need more than ``limit`` bytes
    (default: ``physical_memory()``), naming the size in GiB, the parts that make it (each
    with the fields that size it) and the limit."""
    limit = physical_memory() if limit is None else limit
    parts = memory_bytes(config, obs_dim, n_out, n_components)
    need = sum(parts.values())
    if limit is None or need <= limit:
        return
    gib = lambda b: f"{b / 2 ** 30:.1f} GiB"  # noqa: E731
    detail = ", ".join(f"{k} {gib(v)}" for k, v in sorted(parts.items(), key=lambda kv: -kv[1])
                       if v >= 0.01 * need)
    raise ValueError(f"this configuration needs about {gib(need)} of memory, more than this "
                     f"machine's {gib(limit)}: {detail}")
