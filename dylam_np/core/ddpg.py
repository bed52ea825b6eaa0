"""DDPG with reward weighting: Algorithms 1 and 3 of the thesis in one implementation.

Scalar DDPG (Algorithm 1, Section 2.5) is the case ``N = 1`` with ``lambda = [1]``.

Key equations
-------------
The critic ``Q(s, a)`` is one MLP on ``concat(s, a)`` with ``N`` outputs, one Q-value per
reward component; ``mu(s)`` is the actor, an MLP with a tanh output in ``[-1, 1]^A``; primes
mark the target networks. For a minibatch of ``B`` transitions ``(s_i, a_i, r_i, s'_i, d_i)``
(``d_i = 1`` if ``s'_i`` is terminal):

* critic targets, Eq. (4.10):  ``y_ij = r_ij + gamma (1 - d_i) Q'_j(s'_i, mu'(s'_i))``
* critic loss, Eq. (4.10):     ``L_Q = 1/(B N) sum_ij (y_ij - Q_j(s_i, a_i))^2``
* actor loss, Eq. (4.11):      ``L_mu = -1/B sum_i sum_j lambda_j Q_j(s_i, mu(s_i))``, whose
  gradient is ``-1/B sum_i sum_j lambda_j grad_a Q_j(s_i, a)|_{a = mu(s_i)} grad_theta mu(s_i)``
  (Eq. 2.11 with the weighted sum of heads in place of the single Q)
* targets, Section 2.5:        ``w' <- rho w + (1 - rho) w'``, ``theta' <- rho theta + (1 - rho) theta'``
  with ``rho = soft_update_rate`` (the thesis writes tau, which this project keeps for the
  smoothing of Eq. 4.5)

Pseudocode of one gradient step (``DDPG.update``)
-------------------------------------------------
1. sample a minibatch from the replay buffer ``D``;
2. one Adam step on ``L_Q`` (the critic);
3. ``lambda <- weighting.update()`` -- DyLam's Eqs. (4.5)-(4.7), between the critic and the
   actor update, once per gradient step (``docs/errata.md`` item 6);
4. one Adam step on ``L_mu`` (the actor), reading ``grad_a Q`` from the critic's *input*
   gradient without touching the critic's parameter gradients;
5. soft-update both target networks.

Collection interleaves with it (``DDPG.iterate``): every vector step of the ``K`` envs
stores its transitions, and each ``env_steps_per_update`` stored transitions entitle one
gradient step once the buffer holds ``learning_starts`` transitions. Every finished episode's
per-component undiscounted return goes into the reward queue (``weighting.add_episode``).

Shapes
------
==================  ===================  ================================================
``obs``             ``[B, obs_dim]``     observations (``s``)
``action``          ``[B, A]``           actions in the actor's ``[-1, 1]^A`` scale
``reward``          ``[B, N]``           one column per reward component
``terminated``      ``[B]``              1.0 where ``s'`` is terminal (not truncated)
``Q``, ``y``        ``[B, N]``           critic outputs and targets
``lam``             ``[N]``              the weights lambda
==================  ===================  ================================================

Gymnasium 1.x vector envs autoreset on the *next* step: after a sub-environment ends, the
following ``step`` returns its reset observation with reward 0 and ignores the action. That
step is not a transition and is not stored; a time-limit truncation is stored with
``terminated = False``, so its target is bootstrapped (the thesis code treated it as terminal).
"""
import copy

import numpy as np

from .buffers import ReplayBuffer
from .nn import MLP, soft_update
from .state_dicts import check_int, check_parts, check_rng, check_seed
from .noise import OrnsteinUhlenbeckNoise, SigmaSchedule
from .optim import Adam, clip_grad_norm
from .agent import Agent
from .blas import one_blas_thread
from .hyperparams import DDPGConfig, table2_preset  # noqa: F401  (their home: Table 2)


# --------------------------------------------------------------------------------------
# The equations, as functions of the networks
# --------------------------------------------------------------------------------------

def critic_targets(reward, terminated, q_next, gamma):
    """Critic targets, Eq. (4.10): ``y_ij = r_ij + gamma (1 - d_i) Q'_j(s'_i, mu'(s'_i))``.

    ``reward[B, N]``, ``terminated[B]`` (0/1), ``q_next[B, N]`` (the target critic at the next
    state and the target actor's action). No bootstrap where ``s'`` is terminal.
    """
    return reward + gamma * (1.0 - terminated)[:, None] * q_next


def critic_loss_and_grad(critic, critic_target, actor_target, batch, gamma):
    """Critic loss, Eq. (4.10), ``L_Q = mean_ij (y_ij - Q_j(s_i, a_i))^2``; returns
    ``(L_Q, mean_ij Q_ij)`` and leaves ``dL_Q/dw`` in ``critic.grads()`` (zeroed first). The
    targets ``y`` are constants: the target networks get no gradient.

    The mean runs over the batch *and* the N heads, so each head's loss ``L_j`` of
    Eq. (4.10) enters with weight ``1/N``: one Adam step on the sum of the per-head losses
    scaled by ``1/N``.
    """
    obs, next_obs = batch["obs"], batch["next_obs"]
    q_next = critic_target.forward(np.concatenate([next_obs, actor_target.forward(next_obs)], 1))
    y = critic_targets(batch["reward"], batch["terminated"], q_next, gamma)
    q = critic.forward(np.concatenate([obs, batch["action"]], axis=1))
    diff = q - y
    critic.zero_grad()
    # d/dQ_ij of mean_ij (Q_ij - y_ij)^2 = 2 (Q_ij - y_ij) / (B N)
    critic.backward(2.0 * diff / diff.size, input_grad=False)
    return float(np.mean(diff * diff)), float(np.mean(q))


def actor_loss_and_grad(actor, critic, obs, lam):
    """Actor loss, Eq. (4.11), ``L_mu = -mean_i sum_j lam_j Q_j(s_i, mu(s_i))``; returns the
    loss and leaves ``dL_mu/dtheta`` in ``actor.grads()`` (zeroed first).

    The chain rule of Eq. (2.11): ``dL/dQ_ij = -lam_j / B``; the critic's backward pass with
    ``param_grads=False`` turns it into ``dL/d(s, a)`` without touching the critic's parameter
    gradients; its action columns ``dL/da`` go through the actor's backward pass.
    """
    action = actor.forward(obs)
    q = critic.forward(np.concatenate([obs, action], axis=1))
    lam = np.asarray(lam, dtype=q.dtype)
    grad_q = np.broadcast_to(-lam / q.shape[0], q.shape)
    grad_input = critic.backward(grad_q, param_grads=False)
    actor.zero_grad()
    actor.backward(np.ascontiguousarray(grad_input[:, obs.shape[1]:]), input_grad=False)
    return float(-np.mean(q @ lam))


# --------------------------------------------------------------------------------------
# The agent
# --------------------------------------------------------------------------------------

class DDPG(Agent):
    """DDPG with static or dynamic reward weights on a Gymnasium 1.x vector env.

    ``envs`` is a ``gymnasium.vector.VectorEnv`` with a 1-D ``Box`` observation and a
    ``Box`` action space of finite bounds, in next-step autoreset mode, whose ``step``
    returns rewards of shape ``(K, N)`` (or ``(K,)`` when ``N = 1``); ``weighting`` is a
    ``StaticWeights`` or ``DyLam`` with ``N`` components.

    The constructor and the attributes are those of ``core.agent.Agent`` (seeding explained
    there); ``pop_weights`` has one record per iteration that made a gradient step.
    """

    loss_names = ("critic_loss", "actor_loss", "q_mean", "sigma", "updates", "buffer_size")
    monitored_losses = ("critic_loss", "actor_loss", "q_mean")

    @one_blas_thread
    def __init__(self, envs, weighting, config=None, seed=0, total_steps=None, success_key=None):
        config = DDPGConfig() if config is None else config
        super().__init__(envs, weighting, config, seed, total_steps, success_key)
        mode = getattr(envs, "metadata", {}).get("autoreset_mode")
        if mode is not None and str(getattr(mode, "value", mode)) != "NextStep":
            raise ValueError(f"DDPG expects next-step autoreset, the envs use {mode}")
        obs_space, act_space = envs.single_observation_space, envs.single_action_space
        if len(obs_space.shape) != 1 or len(act_space.shape) != 1:
            raise ValueError("DDPG needs 1-D Box observation and action spaces, got "
                             f"{obs_space} and {act_space}")
        if not (np.all(np.isfinite(act_space.low)) and np.all(np.isfinite(act_space.high))):
            raise ValueError(f"the action space needs finite bounds, got {act_space}")
        K, N = self.num_envs, self.n_components
        self.obs_dim, self.action_dim = obs_space.shape[0], act_space.shape[0]
        self.action_low = np.asarray(act_space.low, dtype=np.float64)
        self.action_high = np.asarray(act_space.high, dtype=np.float64)
        self.dtype = np.dtype(config.dtype)

        init_ss, noise_ss, replay_ss = np.random.SeedSequence(self.seed).spawn(3)
        init_rng = np.random.default_rng(init_ss)
        self.noise_rng = np.random.default_rng(noise_ss)
        self.replay_rng = np.random.default_rng(replay_ss)

        net = dict(activation="relu", hidden_gain=config.hidden_gain, rng=init_rng,
                   dtype=self.dtype)
        self.actor = MLP([self.obs_dim, *config.actor_hidden, self.action_dim],
                         output_activation="tanh", output_gain=config.actor_output_gain, **net)
        self.critic = MLP([self.obs_dim + self.action_dim, *config.critic_hidden, N],
                          output_gain=config.critic_output_gain, **net)
        self.actor_target = copy.deepcopy(self.actor)  # theta' <- theta, w' <- w
        self.critic_target = copy.deepcopy(self.critic)
        self.actor_opt = Adam(self.actor.params(), self.actor.grads(), lr=config.actor_lr,
                              eps=config.adam_eps)
        self.critic_opt = Adam(self.critic.params(), self.critic.grads(), lr=config.critic_lr,
                               eps=config.adam_eps)

        self.replay = ReplayBuffer(config.buffer_size, self.obs_dim, self.action_dim, N)
        self.sigma_schedule = SigmaSchedule(config.sigma_init, config.sigma_decay,
                                            config.sigma_decay_every, config.sigma_min)
        self.noise = OrnsteinUhlenbeckNoise((K, self.action_dim), theta=config.noise_theta,
                                            sigma=config.sigma_init, mu=config.noise_mu,
                                            rng=self.noise_rng)

        self.n_updates = 0
        self._update_credit = 0  # stored transitions not yet spent on gradient steps
        # rollout state: the envs are reset lazily, on the first iterate()
        self._obs = None
        self._reset_seed = self.seed
        self._autoreset = np.zeros(K, dtype=bool)

    # ---- acting --------------------------------------------------------------------

    def _to_env(self, action):
        """Map actions from the actor's ``[-1, 1]`` to the env's ``[low, high]``."""
        return self.action_low + 0.5 * (action + 1.0) * (self.action_high - self.action_low)

    def _policy(self, obs):
        return self.actor.forward(np.asarray(obs, dtype=self.dtype)).astype(np.float64)

    @one_blas_thread
    def act(self, obs, greedy=True):
        """Actions for ``obs[K, obs_dim]`` (or one ``obs[obs_dim]``) in the env's scale.

        ``greedy=True``: the deterministic policy ``mu(s)`` (for evaluation; uses no
        randomness). ``greedy=False``: ``clip(mu(s) + N_t, -1, 1)`` with the agent's OU
        noise, which advances it (``obs`` must then hold K rows).
        """
        obs = np.asarray(obs)
        single = obs.ndim == 1
        action = self._policy(obs[None] if single else obs)
        if not greedy:
            action = np.clip(action + self.noise.sample(), -1.0, 1.0)
        action = self._to_env(action)
        return action[0] if single else action

    # ---- learning ------------------------------------------------------------------

    @one_blas_thread
    def update(self, batch=None):
        """One gradient step of Algorithm 3 (see the module docstring); returns
        ``(critic_loss, actor_loss, mean Q)``."""
        cfg = self.config
        if batch is None:
            batch = self.replay.sample(cfg.batch_size, self.replay_rng, self.dtype)
        critic_loss, q_mean = critic_loss_and_grad(self.critic, self.critic_target,
                                                   self.actor_target, batch, cfg.gamma)
        if cfg.max_grad_norm is not None:
            clip_grad_norm(self.critic.grads(), cfg.max_grad_norm)
        self.critic_opt.step()

        lam = self.weighting.update()  # Eqs. (4.5)-(4.7): between critic and actor update

        actor_loss = actor_loss_and_grad(self.actor, self.critic, batch["obs"], lam)
        if cfg.max_grad_norm is not None:
            clip_grad_norm(self.actor.grads(), cfg.max_grad_norm)
        self.actor_opt.step()

        soft_update(self.critic_target, self.critic, cfg.soft_update_rate)
        soft_update(self.actor_target, self.actor, cfg.soft_update_rate)
        self.n_updates += 1
        return critic_loss, actor_loss, q_mean

    def reset_envs(self, seed):
        self._obs, _ = self.envs.reset(seed=seed)
        self._autoreset[:] = False
        self.tracker.reset()
        self.noise.reset()

    def env_step(self):
        """One vector step with exploration noise; stores the real transitions and records
        finished episodes. Returns how many transitions were stored."""
        K, N = self.num_envs, self.n_components
        obs = self._obs
        self.noise.sigma = self.sigma_schedule(self.n_updates)
        action = np.clip(self._policy(obs) + self.noise.sample(), -1.0, 1.0)
        next_obs, reward, terminated, truncated, infos = self.envs.step(self._to_env(action))
        reward = np.asarray(reward, dtype=np.float64)
        if reward.shape != (K, N) and not (N == 1 and reward.shape == (K,)):
            raise ValueError(f"the envs returned rewards of shape {reward.shape}; the "
                             f"weighting has N = {N} components, so expected {(K, N)}")
        reward = reward.reshape(K, N)
        terminated, truncated = np.asarray(terminated, bool), np.asarray(truncated, bool)

        valid = ~self._autoreset  # the reset step of a next-step autoreset is no transition
        self.record_step(reward, terminated, truncated, infos, valid)
        self.replay.add(obs[valid], action[valid], reward[valid], next_obs[valid],
                        terminated[valid])
        # an env that has just been reset starts a new episode: restart its noise at mu
        self.noise.reset(self._autoreset)
        self._autoreset = terminated | truncated
        self._obs = next_obs
        return int(valid.sum())

    @one_blas_thread
    def iterate(self):
        """Run ``vector_steps_per_iteration`` vector steps, each followed by the gradient
        steps its transitions entitle; returns the iteration's mean losses."""
        cfg = self.config
        if self._obs is None:
            self.reset_envs(self._reset_seed)
        critic_losses, actor_losses, q_means = [], [], []
        for _ in range(cfg.vector_steps_per_iteration):
            stored = self.env_step()
            if len(self.replay) >= cfg.learning_starts:
                self._update_credit += stored
                while self._update_credit >= cfg.env_steps_per_update:
                    self._update_credit -= cfg.env_steps_per_update
                    critic_loss, actor_loss, q_mean = self.update()
                    critic_losses.append(critic_loss)
                    actor_losses.append(actor_loss)
                    q_means.append(q_mean)
        if critic_losses:
            self.record_weights(self.weighting.weights)
        mean = lambda xs: float(np.mean(xs)) if xs else float("nan")  # noqa: E731
        return {"critic_loss": mean(critic_losses), "actor_loss": mean(actor_losses),
                "q_mean": mean(q_means), "sigma": float(self.noise.sigma),
                "updates": float(len(critic_losses)), "buffer_size": float(len(self.replay))}

    def nonfinite_loss(self, losses):
        """As ``Agent.nonfinite_loss``; an iteration without gradient steps reports NaN
        losses by design and is not checked."""
        return super().nonfinite_loss(losses) if losses.get("updates") else None

    # ---- checkpoints ---------------------------------------------------------------

    def state_dict(self, include_replay=None):
        """Everything needed to resume: networks, targets, optimisers, noise, the RNGs,
        counters, the weighting and (if ``include_replay``, default
        ``config.checkpoint_replay``) the replay buffer. A nested dict of arrays and
        JSON-able values for ``core.nn.save_state``."""
        include_replay = self.config.checkpoint_replay if include_replay is None else include_replay
        state = {
            "actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_opt": self.actor_opt.state_dict(), "critic_opt": self.critic_opt.state_dict(),
            "noise": self.noise.state_dict(),  # with its Generator, self.noise_rng
            "replay_rng": self.replay_rng.bit_generator.state,
            "weighting": self.weighting.state_dict(),
            "global_step": int(self.global_step),
            "counters": {"n_updates": int(self.n_updates),
                         "update_credit": int(self._update_credit), "seed": self.seed},
        }
        if include_replay:
            state["replay"] = self.replay.state_dict()
        return state

    def check_state_dict(self, state):
        """``ValueError`` (one line, naming the entry) unless ``state`` is a ``state_dict`` of
        this agent: every part there, every array of its shape, its seed this agent's.
        Changes nothing."""
        parts = {name: getattr(self, name).check_state_dict for name in (
            "actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt",
            "noise", "weighting")}
        parts.update(global_step=check_int, counters=self._check_counters,
                     replay_rng=lambda v, w: check_rng(self.replay_rng.bit_generator, v, w))
        if isinstance(state, dict) and "replay" in state:  # optional: checkpoint_replay
            parts["replay"] = self.replay.check_state_dict
        check_parts(state, parts)

    def _check_counters(self, counters, where):
        check_parts(counters, {"n_updates": check_int, "update_credit": check_int}, where)
        check_seed(counters, where, self.seed)

    def load_state_dict(self, state):
        """Restore what ``state_dict`` saved, after ``check_state_dict`` (a wrong checkpoint
        changes nothing).

        An environment's internal state is not part of the checkpoint, so the partial
        episodes are dropped and the envs are reset on the next ``iterate`` with a seed
        derived from ``(seed, global_step)`` (see ``agent.py``, Seeding). Without a saved
        replay buffer the buffer starts empty and learning waits for ``learning_starts``
        new transitions.
        """
        self.check_state_dict(state)
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.critic_target.load_state_dict(state["critic_target"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.noise.load_state_dict(state["noise"])
        self.replay_rng.bit_generator.state = state["replay_rng"]
        self.weighting.load_state_dict(state["weighting"])
        self.global_step = int(state["global_step"])
        counters = state["counters"]
        self.n_updates = int(counters["n_updates"])
        self._update_credit = int(counters["update_credit"])
        if "replay" in state:
            self.replay.load_state_dict(state["replay"])
        else:
            self.replay = ReplayBuffer(self.config.buffer_size, self.obs_dim, self.action_dim,
                                       self.n_components)
        self._obs = None
        self._reset_seed = int(np.random.SeedSequence(
            [self.seed, self.global_step]).generate_state(1)[0])
        self._episodes, self._weight_updates = [], []
