"""PPO with reward weighting: Algorithms 2 and 4 of the thesis, in one implementation.

Key equations (Section 2.6 and 4.3)::

    r_t(theta) = pi_theta(a_t | s_t) / pi_theta_old(a_t | s_t)                     (2.12)
    Rhat_t     = sum_i lambda_i A_t,i                                              (4.12)
    L^CLIP     = E_t[ min(r_t Rhat_t, clip(r_t, 1 - eps, 1 + eps) Rhat_t) ]        (4.13, 2.14)

Scalar PPO (Algorithm 2) is the case N = 1, lambda = [1]. The critic is one MLP with N
linear heads, ``V_i(s)``, trained on each component's own GAE return with the clipped value
loss averaged over heads; the actor sees only the weighted advantage ``Rhat``. The weights
come from ``weighting/`` and move once per rollout, before the update epochs.

Shapes: ``T`` steps per rollout, ``K`` environments, ``N`` components, ``A`` actions,
``M`` valid transitions in the rollout, ``B`` a minibatch.

=================  ===========  ==============================================
array              shape        meaning
=================  ===========  ==============================================
``obs``            [B, obs]     observations
``logits``         [B, A]       actor output
``values``         [B, N]       critic output, one column per component
``advantages``     [B, N]       per-component GAE
``rhat``           [B]          ``advantages @ lambda`` (Eq. 4.12)
=================  ===========  ==============================================

All gradients are written out by hand; each is checked against finite differences in
``tests/test_ppo.py``.
"""
import numpy as np

from .buffers import RolloutBuffer, gae
from .distributions import Categorical, NonFiniteLogits, sample_actions
from .nn import MLP, SQRT2, flatten_params
from .state_dicts import check_int, check_parts, check_rng, check_seed
from .optim import Adam, clip_grad_norm
from .agent import Agent
from .blas import one_blas_thread
from .hyperparams import ADV_NORMS, PPOConfig  # noqa: F401  (their home: Table 3)

def _mean(x):
    """``x.mean()`` over all entries, the same bits. NumPy's ``mean`` and ``std`` pass through
    Python wrappers that cost more than the arithmetic on a minibatch of 128, and the
    updates call them about a hundred times per rollout (``tests/test_ppo.py`` checks both
    against NumPy's)."""
    return np.add.reduce(x, axis=None, dtype=np.float64 if x.dtype == bool else None) / x.size


def _std(x):
    """``x.std()`` over all entries, the same bits (NumPy's own two passes, unwrapped)."""
    d = x - np.add.reduce(x, axis=None, keepdims=True) / x.size
    d *= d
    return np.sqrt(np.add.reduce(d, axis=None) / x.size)


def normalise(x):
    """``(x - mean) / (std + 1e-8)`` over all entries (PPO's advantage normalisation)."""
    return (x - _mean(x)) / (_std(x) + 1e-8)


def weighted_advantage(advantages, lam, adv_norm="weighted"):
    """``Rhat = sum_i lambda_i A_i``, Eq. (4.12), with the chosen normalisation.

    "weighted" normalises ``Rhat`` itself, exactly as scalar PPO normalises its advantage,
    so static lambda on N components is scalar PPO on the composed reward (Theorem 4.1).
    "joint" normalises the ``[B, N]`` array with one mean and std, then weights it.
    "component" standardises each column ``A_i`` first (so ``lambda_i`` is component i's
    share of ``Rhat`` whatever the spread of its advantage), then normalises ``Rhat``.
    """
    if adv_norm == "joint":
        return normalise(advantages) @ lam
    if adv_norm == "component":
        a = (advantages - advantages.mean(axis=0)) / (advantages.std(axis=0) + 1e-8)
        return normalise(a @ lam)
    rhat = advantages @ lam
    return normalise(rhat) if adv_norm == "weighted" else rhat


def head_diagnostics(data):
    """Per-head critic diagnostics of one rollout (``PPOConfig.log_heads``): explained
    variance ``1 - var(G - V) / var(G)``, value error ``0.5 mean (V - G)^2`` of the values
    the rollout was collected with, and the std of each component's advantage."""
    v, g, a = data["values"], data["returns"], data["advantages"]
    var_g = g.var(axis=0)
    ev = np.where(var_g > 1e-12, 1.0 - (g - v).var(axis=0) / np.maximum(var_g, 1e-12), np.nan)
    vmse, astd = 0.5 * ((v - g) ** 2).mean(axis=0), a.std(axis=0)
    out = {}
    for i in range(v.shape[1]):
        out[f"ev_{i}"], out[f"vmse_{i}"], out[f"astd_{i}"] = ev[i], vmse[i], astd[i]
    return out


def _stack_info(values, shape):
    """One info entry of every step of a rollout as an array of ``shape`` (0 where a step
    lacked it), or None if no step had it."""
    if all(v is None for v in values):
        return None
    like = next(v for v in values if v is not None)
    return np.reshape([np.zeros_like(like) if v is None else v for v in values], shape)


def clipped_surrogate(new_log_prob, old_log_prob, rhat, clip_coef):
    """The clipped surrogate loss ``-L^CLIP`` (Eq. 4.13) and its gradient w.r.t. log pi.

    ``loss = mean(max(-rhat * r, -rhat * clip(r, 1 - eps, 1 + eps)))`` with
    ``r = exp(new_log_prob - old_log_prob)`` and ``d r / d log pi = r``. The gradient
    follows whichever term is the max: ``-rhat * r / B`` through the unclipped one, and
    the same times ``1[1 - eps < r < 1 + eps]`` through the clipped one (0 where it binds).
    """
    ratio = np.exp(new_log_prob - old_log_prob)
    clipped = np.minimum(np.maximum(ratio, 1.0 - clip_coef), 1.0 + clip_coef)
    neg = -rhat
    loss1 = neg * ratio
    loss2 = neg * clipped
    loss = np.maximum(loss1, loss2)
    inside = (ratio > 1.0 - clip_coef) & (ratio < 1.0 + clip_coef)
    grad = np.where(loss1 >= loss2, loss1, loss1 * inside) / len(rhat)
    return _mean(loss), grad, ratio


def clipped_value_loss(new_values, old_values, returns, clip_coef, clip=True):
    """``0.5 * mean over batch and heads of max((V - G)^2, (V_clip - G)^2)`` and ``dL/dV``.

    ``V_clip = V_old + clip(V - V_old, -eps, eps)``. The gradient follows whichever error
    is the max: ``(V - G) / count`` through the unclipped one, ``(V_clip - G) / count``
    times ``1[|V - V_old| < eps]`` through the clipped one. (Inside the clip ``V_clip``
    equals ``V`` only up to rounding, so either branch may win there; both give the same
    gradient.) Without ``clip`` it is plain MSE / 2.
    """
    err = new_values - returns
    sq = err * err
    count = new_values.size
    if not clip:
        return 0.5 * _mean(sq), err / count
    delta = new_values - old_values
    v_clip = old_values + np.minimum(np.maximum(delta, -clip_coef), clip_coef)
    err_clip = v_clip - returns
    sq_clip = err_clip * err_clip
    loss = 0.5 * _mean(np.maximum(sq, sq_clip))
    inside = np.abs(delta) < clip_coef
    grad = np.where(sq >= sq_clip, err, err_clip * inside) / count
    return loss, grad


class PPO(Agent):
    """PPO + reward weighting on a Gymnasium vector env with a vector reward ``[K, N]``.

    ``iterate()`` runs one rollout of ``num_steps`` in each of ``num_envs`` environments,
    updates lambda once, and trains ``update_epochs`` epochs of ``num_minibatches``. The
    constructor and the attributes are those of ``core.agent.Agent`` (seeding explained there);
    ``total_steps`` is required when the learning rate is annealed.
    """

    loss_names = ("policy_loss", "value_loss", "entropy", "approx_kl", "clipfrac",
                  "grad_norm", "learning_rate")
    monitored_losses = ("policy_loss", "value_loss", "entropy", "approx_kl", "grad_norm")

    @one_blas_thread
    def __init__(self, envs, weighting, config=None, seed=0, total_steps=None, success_key=None):
        config = PPOConfig() if config is None else config
        if config.anneal_lr and total_steps is None:
            raise ValueError("PPO anneals its learning rate over total_steps; give total_steps "
                             "or set anneal_lr=False")
        super().__init__(envs, weighting, config, seed, total_steps, success_key)
        if config.log_heads:
            self.loss_names = type(self).loss_names + tuple(
                f"{k}_{i}" for k in ("ev", "vmse", "astd") for i in range(self.n_components))
        obs_dim = int(np.prod(envs.single_observation_space.shape))
        n_actions = int(envs.single_action_space.n)
        init_rng = np.random.default_rng([self.seed, 0])
        hidden = list(config.hidden)
        self.dtype = np.dtype(config.dtype)
        self.actor = MLP([obs_dim, *hidden, n_actions], "tanh", hidden_gain=SQRT2,
                         output_gain=0.01, rng=init_rng, dtype=self.dtype)
        self.critic = MLP([obs_dim, *hidden, self.n_components], "tanh", hidden_gain=SQRT2,
                          output_gain=1.0, rng=init_rng, dtype=self.dtype)
        # one flat vector for all parameters (and one for their gradients): Adam and the
        # global-norm clip then cost a few NumPy calls instead of a few per array
        self.flat_params, self.flat_grads = flatten_params(self.actor, self.critic)
        self.optimizer = Adam([self.flat_params], [self.flat_grads],
                              lr=config.learning_rate, eps=config.adam_eps)
        self.act_rng = np.random.default_rng([self.seed, 1])
        self.batch_rng = np.random.default_rng([self.seed, 2])
        K, T = config.num_envs, config.num_steps
        self.buffer = RolloutBuffer(T, K, obs_dim, self.n_components)
        self.iteration = 0
        self.reset_envs(self.seed)

    # ---------------------------------------------------------------- environment
    def reset_envs(self, seed):
        """Reset every sub-environment (seeded); their episode sums start from zero."""
        obs, _ = self.envs.reset(seed=int(seed))
        self.next_obs = np.asarray(obs, dtype=np.float64).reshape(self.config.num_envs, -1)
        self.next_done = np.zeros(self.config.num_envs, dtype=bool)
        self.tracker.reset()

    @one_blas_thread
    def act(self, obs, greedy=True):
        """Actions for a batch of observations: the most probable one, or a sample."""
        dist = Categorical(self.actor.forward(np.asarray(obs, dtype=self.dtype).reshape(len(obs), -1)))
        return dist.mode() if greedy else dist.sample(self.act_rng)

    @one_blas_thread
    def collect(self):
        """One rollout into the buffer (Algorithm 4, "Run policy ... for T steps").

        The loop does only what each step needs (act, step the envs, keep the results);
        the buffer is filled and the episodes are booked once, after the rollout, which
        costs a fraction of doing it step by step and gives the same numbers.
        """
        K, T = self.config.num_envs, self.config.num_steps
        obs_rows, actions, log_probs, rewards, terms, truncs, infos_at = [], [], [], [], [], [], []
        obs = self.next_obs
        valid0 = ~self.next_done  # the step after a done is Gymnasium's reset step: no transition
        for t in range(T):
            obs_rows.append(obs)
            # the first observation of a run is float64, the env's own are float32: either
            # way the actor reads the same numbers in its dtype
            action, log_prob = sample_actions(
                self.actor.forward(np.asarray(obs, dtype=self.dtype)), self.act_rng)
            actions.append(action)
            log_probs.append(log_prob)
            obs, reward, term, trunc, infos = self.envs.step(action)
            if obs.ndim != 2:  # the networks read flat observations, one row per env
                obs = np.reshape(obs, (K, -1))
            rewards.append(reward)
            terms.append(term)
            truncs.append(trunc)
            infos_at.append(infos)
        # a NaN reward or logit is found here, after the rollout, and the steps before it
        # are booked before the error: the same outcome as stopping at that step
        buf = self.buffer
        terms, truncs = np.reshape(terms, (T, K)), np.reshape(truncs, (T, K))
        done = terms | truncs
        valid = buf.valid
        valid[0] = valid0
        valid[1:] = ~done[:-1]
        comps = _stack_info([i.get("vector_reward") for i in infos_at], (T, K, -1))
        originals = _stack_info([i.get("original_reward") for i in infos_at], (T, K))
        rewards = np.reshape(rewards, (T, K, -1))
        log_probs = np.reshape(log_probs, (T, K, -1))
        finite = np.isfinite(log_probs).all(axis=(1, 2))
        if not finite.all():  # the actor diverged at step t: book the steps before it
            t = int(np.argmin(finite))
            self.record_steps(rewards[:t], terms[:t], truncs[:t], valid[:t], infos_at,
                              None if comps is None else comps[:t],
                              None if originals is None else originals[:t])
            raise NonFiniteLogits(f"logits contain NaN or inf at rollout step {t}")
        self.record_steps(rewards, terms, truncs, valid, infos_at, comps, originals)
        # kept in the env's dtype: buf.obs stores it as float64 and the actor reads it as
        # self.dtype, both exact conversions of the same numbers
        buf.obs[:] = np.reshape(np.concatenate(obs_rows), buf.obs.shape)
        buf.actions[:], buf.rewards[:] = actions, rewards
        buf.log_probs[:] = np.take_along_axis(log_probs, buf.actions[..., None], axis=2)[..., 0]
        buf.terminated[:], buf.truncated[:] = terms, truncs
        self.next_obs = obs
        self.next_done = done[-1]
        # V(s_t) is only needed for GAE, after the rollout: one batched pass over the T + 1
        # observations costs much less than T + 1 small ones
        all_obs = np.concatenate([buf.obs, self.next_obs[None].astype(np.float64)]).reshape(
            (T + 1) * K, -1)
        buf.values[:] = self.critic.forward(all_obs.astype(self.dtype)).reshape(T + 1, K, -1)

    # ---------------------------------------------------------------- learning
    def loss_and_grads(self, mb, lam, weigh=None):
        """Total loss on one minibatch; fills the actor's and critic's gradients.

        ``loss = -L^CLIP - ent_coef * H + vf_coef * L^V`` (Eq. 4.13 with PPO's usual terms).
        ``weigh(advantages, lam) -> rhat`` replaces ``weighted_advantage`` (the course's
        capstone passes the student's). Returns a dict of the loss terms.
        """
        cfg = self.config
        if weigh is None:
            rhat = weighted_advantage(mb["advantages"], lam, cfg.adv_norm)
        else:
            rhat = weigh(mb["advantages"], lam)
        self.flat_grads.fill(0.0)  # every gradient of actor and critic is a view of it
        obs = np.asarray(mb["obs"], dtype=self.dtype)
        dist = Categorical(self.actor.forward(obs))
        new_log_prob = dist.log_prob(mb["actions"])
        pg_loss, d_logp, ratio = clipped_surrogate(new_log_prob, mb["log_probs"], rhat,
                                                   cfg.clip_coef)
        entropy = dist.entropy()
        d_logits = (d_logp[:, None] * dist.grad_log_prob(mb["actions"])
                    - cfg.ent_coef / len(entropy) * dist.grad_entropy())
        self.actor.backward(d_logits.astype(self.dtype), input_grad=False)
        new_values = self.critic.forward(obs)
        v_loss, d_values = clipped_value_loss(new_values, mb["values"], mb["returns"],
                                              cfg.clip_coef, cfg.clip_vloss)
        self.critic.backward((cfg.vf_coef * d_values).astype(self.dtype), input_grad=False)
        log_ratio = new_log_prob - mb["log_probs"]
        mean_entropy = _mean(entropy)
        return {
            "loss": pg_loss - cfg.ent_coef * mean_entropy + cfg.vf_coef * v_loss,
            "policy_loss": pg_loss,
            "value_loss": v_loss,
            "entropy": float(mean_entropy),
            "approx_kl": float(_mean((ratio - 1.0) - log_ratio)),
            "clipfrac": float(_mean(np.abs(ratio - 1.0) > cfg.clip_coef)),
        }

    @one_blas_thread
    def learn(self, data, lam, weigh=None):
        """``update_epochs`` passes of minibatch updates over the rollout's valid samples
        (``weigh`` as in ``loss_and_grads``)."""
        cfg = self.config
        m = len(data["actions"])
        data = dict(data, obs=data["obs"].astype(self.dtype))  # once, not once per minibatch
        grads = [self.flat_grads]
        sums = {}
        count = 0
        # minibatch i is rows edges[i]:edges[i + 1] of each epoch's shuffled copy, the
        # same rows np.array_split(permutation, num_minibatches) would pick
        sizes = [len(part) for part in np.array_split(np.arange(m), cfg.num_minibatches)]
        edges = np.cumsum([0] + sizes)
        for _ in range(cfg.update_epochs):
            order = self.batch_rng.permutation(m)
            shuffled = {k: v[order] for k, v in data.items()}
            for lo, hi in zip(edges[:-1], edges[1:]):
                if hi - lo < 2:
                    continue
                mb = {k: v[lo:hi] for k, v in shuffled.items()}
                terms = self.loss_and_grads(mb, lam, weigh)
                terms["grad_norm"] = clip_grad_norm(grads, cfg.max_grad_norm)
                self.optimizer.step()
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + float(v)
                count += 1
        return {k: v / max(count, 1) for k, v in sums.items()}

    @one_blas_thread
    def iterate(self):
        """Collect one rollout, move lambda once, train on it; returns the mean losses."""
        cfg = self.config
        if cfg.anneal_lr:
            self.optimizer.lr = cfg.learning_rate * max(1.0 - self.global_step / self.total_steps, 0.0)
        self.collect()
        lam = np.array(self.weighting.update(), dtype=np.float64)
        self.record_weights(lam)
        buf = self.buffer
        advantages, returns = gae(buf.rewards, buf.values, buf.terminated, buf.truncated,
                                  buf.valid, cfg.gamma, cfg.gae_lambda)
        data = buf.flat_valid(advantages, returns)
        losses = self.learn(data, lam)
        if cfg.log_heads:
            losses.update(head_diagnostics(data))
        losses["learning_rate"] = self.optimizer.lr
        self.iteration += 1
        return losses

    # ---------------------------------------------------------------- checkpoints
    def state_dict(self):
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "weighting": self.weighting.state_dict(),
            "act_rng": self.act_rng.bit_generator.state,
            "batch_rng": self.batch_rng.bit_generator.state,
            "global_step": self.global_step,
            "iteration": self.iteration,
            "counters": {"seed": self.seed},  # whose checkpoint it is, as DDPG's says
        }

    def check_state_dict(self, state):
        """``ValueError`` (one line, naming the entry) unless ``state`` is a ``state_dict`` of
        this agent: every part there, every array of its shape, its seed this agent's (a
        checkpoint written before PPO stored its seed has none, and is accepted). Changes
        nothing."""
        if isinstance(state, dict) and "counters" in state:
            check_seed(state["counters"], "counters", self.seed)
        check_parts(state, {
            "actor": self.actor.check_state_dict, "critic": self.critic.check_state_dict,
            "optimizer": self.optimizer.check_state_dict,
            "weighting": self.weighting.check_state_dict,
            "act_rng": lambda v, w: check_rng(self.act_rng.bit_generator, v, w),
            "batch_rng": lambda v, w: check_rng(self.batch_rng.bit_generator, v, w),
            "global_step": check_int, "iteration": check_int})

    def load_state_dict(self, state):
        """Restore networks, optimiser, weights and RNGs, after ``check_state_dict`` (a
        wrong checkpoint changes nothing). The environments cannot be restored mid-episode
        (Box2D state is not serialisable), so they are reset with a seed derived from the
        run's seed and the restored step."""
        self.check_state_dict(state)
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.weighting.load_state_dict(state["weighting"])
        self.act_rng.bit_generator.state = state["act_rng"]
        self.batch_rng.bit_generator.state = state["batch_rng"]
        self.global_step = int(state["global_step"])
        self.iteration = int(state["iteration"])
        self.reset_envs(self.seed + 7919 * (self.iteration + 1))
