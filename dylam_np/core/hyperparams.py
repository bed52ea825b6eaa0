"""The hyperparameters of the two algorithms: ``PPOConfig`` (Table 3, Lunar Lander) and
``DDPGConfig`` with ``table2_preset`` (Table 2, rSoccer).

Each field declares its range (``core.fields.param``), which ``core.fields.validate`` checks
when a config is built, so the command line, the presets and the library refuse the same
values with the same one-line message. ``ppo.py`` and ``ddpg.py`` re-export them.
"""
from dataclasses import dataclass

from .agent import AgentConfig
from .nn import SQRT2
from .fields import DTYPES, param

ADV_NORMS = ("weighted", "joint", "none", "component")


@dataclass
class PPOConfig(AgentConfig):
    """PPO hyperparameters; the defaults are Table 3 of the thesis. Each field's valid
    values are declared with it (``core.fields.param``) and checked on construction."""

    learning_rate: float = param(2.5e-4, "> 0")
    """Adam step size for actor and critic (Table 3: 0.00025)."""
    anneal_lr: bool = param(True)
    """Decay the learning rate linearly to 0 over the run."""
    adam_eps: float = param(1e-5, "> 0")
    """Adam's epsilon (the reference PPO implementation's 1e-5)."""
    num_envs: int = param(4, ">= 1")
    """Concurrent environments (Table 3: 4)."""
    num_steps: int = param(128, ">= 1")
    """Steps per environment per rollout (Table 3: 128)."""
    num_minibatches: int = param(4, ">= 1")
    """Minibatches per epoch (Table 3: 4), of 2 transitions at least."""
    update_epochs: int = param(4, ">= 1")
    """Passes over each rollout (Table 3: 4)."""
    gamma: float = param(0.99, "[0, 1]")
    """Discount factor (Table 3: 0.99)."""
    gae_lambda: float = param(0.95, "[0, 1]")
    """GAE's lambda (Table 3: 0.95)."""
    clip_coef: float = param(0.2, "(0, inf]")
    """PPO's clipping epsilon, for the ratio and the value loss (Table 3: 0.2); inf: no clipping
    (Chapter 2's comparison)."""
    clip_vloss: bool = param(True)
    """Clip the value loss around the rollout's old values."""
    ent_coef: float = param(0.01, ">= 0")
    """Entropy bonus coefficient (Table 3: 0.01); negative would penalise exploration."""
    vf_coef: float = param(0.5, ">= 0")
    """Value loss coefficient (Table 3: 0.5)."""
    max_grad_norm: float = param(0.5, "> 0")
    """Global gradient-norm bound (Table 3: 0.5)."""
    adv_norm: str = param("weighted", choices=ADV_NORMS)
    """Advantage normalisation: "weighted" (of Rhat, per minibatch; this project's default),
    "joint" (one mean/std over the [B, N] advantages, another reading of the thesis), "none", or
    "component" (each A_i to mean 0 and std 1 first, then Rhat normalised: lambda_i is then
    component i's share of Rhat whatever the spread of its advantage; docs/errata.md 38)."""
    hidden: tuple = param((64, 64))
    """Hidden widths of actor and critic, one layer at least (Table 3: 64 x 64, tanh)."""
    log_heads: bool = param(False)
    """Log each rollout's per-head critic diagnostics to ``losses.csv``: explained variance
    ``ev_i``, value error ``vmse_i = 0.5 mean (V_i - G_i)^2`` (before the update) and the
    spread ``astd_i`` (std) of each component's advantage (docs/lunar_study.md)."""
    dtype: str = param("float32", choices=DTYPES)
    """Floating type of the networks: "float32" (about twice as fast in the minibatch
    updates) or "float64" (what the gradient checks use). Rollouts, GAE and the losses'
    arithmetic stay in float64."""

    relations = (  # a message when the values do not go together, else False
        lambda c: c.num_envs * c.num_steps // c.num_minibatches < 2 and (
            f"num_minibatches={c.num_minibatches} splits a rollout of {c.num_envs * c.num_steps} "
            f"transitions (num_envs {c.num_envs} x num_steps {c.num_steps}) into minibatches of "
            f"fewer than 2; use at most {c.num_envs * c.num_steps // 2}"),)


@dataclass
class DDPGConfig(AgentConfig):
    """Hyperparameters of DDPG with reward weighting (defaults: a small CPU-sized task). Each
    field's valid values are declared with it (``core.fields.param``), checked on construction."""

    actor_hidden: tuple = param((256, 256))
    """Hidden widths of the actor (ReLU); the output layer is tanh (Table 2: 5 x ReLU, 1 x tanh)."""
    critic_hidden: tuple = param((256, 256))
    """Hidden widths of the critic (ReLU) on concat(obs, action); the output has N heads."""
    actor_lr: float = param(1e-4, "> 0")
    """Adam learning rate of the actor (Table 2: alpha = 0.0001)."""
    critic_lr: float = param(1e-4, "> 0")
    """Adam learning rate of the critic (Table 2: alpha = 0.0001)."""
    adam_eps: float = param(1e-8, "> 0")
    """Adam's epsilon (PyTorch's default)."""
    gamma: float = param(0.95, "[0, 1]")
    """Discount factor (Table 2)."""
    soft_update_rate: float = param(0.005, "(0, 1]")
    """rho, the fraction of the online network taken by each soft target update, theta' <-
    rho theta + (1 - rho) theta' (the thesis's tau of Section 2.5). Table 2's "soft update
    0.995" is what the target keeps, 1 - rho."""
    batch_size: int = param(256, ">= 1")
    """Minibatch size of each gradient step (Table 2), at most ``buffer_size``."""
    buffer_size: int = param(500_000, ">= 1")
    """Replay capacity in transitions (Table 2: 5M; here 1/10 of it for the reduced task)."""
    learning_starts: int = param(10_000, ">= 0")
    """Transitions stored before the first gradient step (Table 2: 100k, i.e. 1/50 of the
    replay; the same ratio here), at least ``batch_size``."""
    env_steps_per_update: int = param(4, ">= 1")
    """Stored transitions (summed over envs) per gradient step (Table 2: 20)."""
    vector_steps_per_iteration: int = param(50, ">= 1")
    """Vector-env steps per call of ``iterate`` (only sets how often losses are reported)."""
    num_envs: int = param(4, ">= 1")
    """Concurrent environments the command line creates (Table 2: 4)."""
    noise_theta: float = param(0.15, "(0, 1]")
    """Ornstein-Uhlenbeck mean-reversion rate (Table 2); ``OrnsteinUhlenbeckNoise``'s range."""
    noise_mu: float = param(0.0, "[-1, 1]")
    """Ornstein-Uhlenbeck mean (Table 2), in the actor's [-1, 1] scale: beyond it every noisy
    action is clipped to a bound."""
    sigma_init: float = param(0.8, ">= 0")
    """Initial Ornstein-Uhlenbeck sigma (Table 2)."""
    sigma_decay: float = param(0.99, "(0, 1]")
    """Factor applied to sigma every ``sigma_decay_every`` gradient updates (Table 2)."""
    sigma_decay_every: int = param(3000, ">= 1")
    """Gradient updates between sigma decays (Table 2)."""
    sigma_min: float = param(0.15, ">= 0")
    """Floor of sigma (Table 2), at most ``sigma_init``."""
    max_grad_norm: float = param(None, "> 0", none=True)
    """Clip each network's gradient to this global norm before Adam; None disables (Table 2
    has no clipping)."""
    actor_output_gain: float = param(0.01, ">= 0")
    """Orthogonal-init gain of the actor's last layer: small, so the first policy is near 0
    and its tanh unsaturated (DDPG's own init draws that layer from +-3e-3)."""
    critic_output_gain: float = param(1.0, ">= 0")
    """Orthogonal-init gain of the critic's last layer (all N heads)."""
    hidden_gain: float = param(SQRT2, "> 0")
    """Orthogonal-init gain of hidden layers (sqrt 2 suits ReLU; 0 would leave every ReLU
    dead)."""
    dtype: str = param("float32", choices=DTYPES)
    """Floating type of networks and minibatches: "float32" (about twice as fast) or
    "float64" (what the gradient checks use); the replay always stores float32."""
    checkpoint_replay: bool = param(True)
    """Put the replay buffer in ``state_dict`` (needed for a bit-for-bit resume; large)."""

    relations = (  # each: a message when the values do not go together, else False
        lambda c: c.batch_size > c.buffer_size and (
            f"batch_size ({c.batch_size}) must be at most buffer_size ({c.buffer_size}): a "
            "gradient step samples batch_size transitions from the replay buffer"),
        lambda c: c.learning_starts < c.batch_size and (
            f"learning_starts ({c.learning_starts}) must be at least batch_size ({c.batch_size}):"
            " the first gradient step samples batch_size transitions from those stored by then"),
        lambda c: c.sigma_min > c.sigma_init and (
            f"sigma_min ({c.sigma_min}) must be at most sigma_init ({c.sigma_init})"))


def table2_preset(**overrides):
    """Table 2's DDPG hyperparameters (rSoccer): GPU-sized networks and replay.

    Actor 256x256x512x512x256 (ReLU) then tanh; critic 512x512x1024x512x512 (ReLU) then N
    linear heads; replay 5M, 100k transitions before training, 20 environment steps per
    gradient step; every other value of Table 2 (learning rates, gamma, soft update, batch,
    4 envs, the noise schedule) is already ``DDPGConfig``'s default. DyLam's own parameters
    (reward queue 10, smoothing 0.99999) belong to ``weighting.DyLam``.
    """
    values = dict(actor_hidden=(256, 256, 512, 512, 256),
                  critic_hidden=(512, 512, 1024, 512, 512),
                  buffer_size=5_000_000, learning_starts=100_000, env_steps_per_update=20)
    values.update(overrides)
    return DDPGConfig(**values)
