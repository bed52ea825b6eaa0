"""Algorithms 3 and 4 line by line: each pseudocode line beside the function that does it and the
line of code that does it there (``ALGORITHM_3``, ``ALGORITHM_4``), drawn as a table by
``code_table``, which asserts every snippet is in its function's source, so a table cannot go
stale."""
import inspect

from ..weighting import DyLam


def code_table(rows):
    """A table of ``(pseudocode line, function, snippet)`` rows, each snippet asserted to be
    in that function's source (so the table cannot go stale): the line, where, the code."""
    from ..figures.tables import Table
    out = []
    for line, fn, snippet in rows:
        assert snippet in inspect.getsource(fn), (fn.__qualname__, snippet)
        where = f"{fn.__module__.removeprefix('dylam_np.')}.{fn.__qualname__}"
        out.append([line, f"`{where}`", f"`{snippet}`"])
    return Table(["Algorithm line", "where", "the line of code"], out)


def _algorithm_rows():
    from ..core import ddpg, ppo
    from ..core.agent import Agent
    from ..core.ddpg import DDPG
    from ..core.ppo import PPO
    from ..weighting import StaticWeights

    algorithm_3 = [
        ("Let NR be the number of reward components", Agent.__init__, "self.n_components = weighting.n"),
        ("Randomly initialize NR critic networks Q(s,a|w_Qi)", DDPG.__init__,
         "self.critic = MLP([self.obs_dim + self.action_dim, *config.critic_hidden, N],"),
        ("... and actor mu(s|theta_mu)", DDPG.__init__,
         "self.actor = MLP([self.obs_dim, *config.actor_hidden, self.action_dim],"),
        ("Initialize NR target networks Q'_i and mu'", DDPG.__init__, "self.critic_target = copy.deepcopy(self.critic)"),
        ("Initialize the replay buffer D", DDPG.__init__,
         "self.replay = ReplayBuffer(config.buffer_size, self.obs_dim, self.action_dim, N)"),
        ("static: initialize lambda with the desired weights", StaticWeights.__init__, 'self.weights = as_vector("weights", lam)'),
        ("DyLam: initialize reward queue RQ empty", DyLam.__init__, "self.queue = deque(maxlen=self.queue_len)"),
        ("DyLam: initialize lambda with the same weights", DyLam.__init__, "self.weights = np.full(self.n, 1.0 / self.n)"),
        ("for episode = 1, M (really: vector steps, one gradient step per 4 stored transitions)", DDPG.iterate,
         "for _ in range(cfg.vector_steps_per_iteration):"),
        ("Initialize a random process N for action exploration", DDPG.env_step, "self.noise.reset(self._autoreset)"),
        ("Receive initial observation state s_1", DDPG.reset_envs, "self._obs, _ = self.envs.reset(seed=seed)"),
        ("Run policy mu for T steps, store the transitions in D", DDPG.env_step,
         "self.replay.add(obs[valid], action[valid], reward[valid], next_obs[valid],"),
        ("Store the accumulated reward of each component in RQ", Agent.record_steps,
         'self.weighting.add_episode(episode["train_returns"])'),
        ("A <- mu'(s_{b+1}|theta_mu')", ddpg.critic_loss_and_grad, "actor_target.forward(next_obs)"),
        ("y_bj <- r_bj + gamma Q'_j(s_{b+1}, A)   (4.10), all j at once", ddpg.critic_targets,
         "return reward + gamma * (1.0 - terminated)[:, None] * q_next"),
        ("Update critic by minimizing L_j   (4.10), mean over j", ddpg.critic_loss_and_grad,
         "critic.backward(2.0 * diff / diff.size, input_grad=False)"),
        ("... one Adam step", DDPG.update, "self.critic_opt.step()"),
        ("DyLam: R_t^i <- mean(RQ_i)", DyLam.update, "r_t = np.mean(self.queue, axis=0)"),
        ("Update lambda by Eq. 4.7 (after Eqs. 4.5, 4.6)", DyLam.weights_from_scores,
         "return dynamic_weights(zeta, self.eps)"),
        ("R_{t-1}^i <- R_t^i (the smoothed value, Eq. 4.5)", DyLam.update,
         "self.r_bar = r_t if self.r_bar is None else smooth_returns(self.r_bar, r_t, self.tau)"),
        ("... between the critic and the actor step", DDPG.update, "lam = self.weighting.update()"),
        ("Update the actor with the sampled policy gradient   (4.11)", DDPG.update,
         'actor_loss = actor_loss_and_grad(self.actor, self.critic, batch["obs"], lam)'),
        ("Update the target networks w'_Qi (the thesis's tau here: `soft_update_rate`)", DDPG.update,
         "soft_update(self.critic_target, self.critic, cfg.soft_update_rate)"),
        ("... and theta_mu'", DDPG.update, "soft_update(self.actor_target, self.actor, cfg.soft_update_rate)"),
        ("if size of RQ > NR: remove the oldest (read as E)", DyLam.__init__, "self.queue = deque(maxlen=self.queue_len)"),
    ]
    algorithm_4 = [
        ("Randomly initialize NR critic networks (one network, N heads)", PPO.__init__,
         "self.critic = MLP([obs_dim, *hidden, self.n_components],"),
        ("... and actor mu(s|theta_mu)", PPO.__init__, "self.actor = MLP([obs_dim, *hidden, n_actions],"),
        ("Initialize episode buffer D", PPO.__init__, "self.buffer = RolloutBuffer(T, K, obs_dim, self.n_components)"),
        ("static / DyLam initialisation: as in Algorithm 3", DyLam.__init__, "self.weights = np.full(self.n, 1.0 / self.n)"),
        ("for episode = 1, M (one rollout of T steps in K envs per call)", PPO.iterate, "self.collect()"),
        ("Receive initial observation state s_1", PPO.reset_envs, "obs, _ = self.envs.reset(seed=int(seed))"),
        ("Run policy mu for T steps and store the transitions in D", PPO.collect,
         "obs, reward, term, trunc, infos = self.envs.step(action)"),
        ("Store the accumulated reward of each component in RQ", Agent.record_steps,
         'self.weighting.add_episode(episode["train_returns"])'),
        ("DyLam: R_t <- mean(RQ); update lambda (Eqs. 4.5-4.7), once per rollout", PPO.iterate,
         "lam = np.array(self.weighting.update(), dtype=np.float64)"),
        ("Compute A_hat_t (per component, once per rollout, before the epochs)", PPO.iterate,
         "advantages, returns = gae(buf.rewards, buf.values, buf.terminated, buf.truncated,"),
        ("Create random minibatches; for t = 1, Epochs", PPO.learn, "for _ in range(cfg.update_epochs):"),
        ("for mb = 1, MiniBatches", PPO.learn, "for lo, hi in zip(edges[:-1], edges[1:]):"),
        ("Compute rho_t(theta)", ppo.clipped_surrogate, "ratio = np.exp(new_log_prob - old_log_prob)"),
        ("Rhat = sum_i lambda_i A_hat_t,i   (4.12)", PPO.loss_and_grads,
         'rhat = weighted_advantage(mb["advantages"], lam, cfg.adv_norm)'),
        ("L^CLIP with Rhat   (4.13)", PPO.loss_and_grads,
         'pg_loss, d_logp, ratio = clipped_surrogate(new_log_prob, mb["log_probs"], rhat,'),
        ("Update the critic (clipped value loss, mean over the N heads)", PPO.loss_and_grads,
         'v_loss, d_values = clipped_value_loss(new_values, mb["values"], mb["returns"],'),
        ("... actor and critic: one Adam step", PPO.learn, "self.optimizer.step()"),
        ("if size of RQ > NR: remove the oldest (read as E)", DyLam.__init__, "self.queue = deque(maxlen=self.queue_len)"),
    ]
    return algorithm_3, algorithm_4


#: Each line of Algorithms 3 and 4 with the function that does it and the line of code that
#: does it there: ``(pseudocode line, function, snippet)`` rows for ``code_table``.
ALGORITHM_3, ALGORITHM_4 = _algorithm_rows()
