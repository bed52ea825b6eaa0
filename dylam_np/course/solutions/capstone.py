"""The capstone, solved as a student would write it: one iteration of DyLam-PPO (Algorithm 4)
from the library's building blocks (the networks, ``sample_actions``, ``agent.learn``), the
minibatch update (stage 2), and the update epochs and learning-rate schedule (stage 3)."""
import numpy as np

from ...core.distributions import sample_actions


def weighted_advantage(advantages, lam):
    """Eq. (4.12): weight first, ``Rhat = sum_i lam_i A_i``, then normalise over the minibatch."""
    rhat = advantages @ lam
    return (rhat - rhat.mean()) / (rhat.std() + 1e-8)


def dylam_ppo_iteration(agent, sums):
    """One rollout, lambda once, per-component GAE and targets, then the update epochs."""
    cfg = agent.config
    T, K, N = cfg.num_steps, cfg.num_envs, agent.n_components
    obs_rows, actions, log_probs, rewards = [], [], [], []
    terminated = np.zeros((T, K), dtype=bool)
    truncated = np.zeros((T, K), dtype=bool)
    valid = np.zeros((T, K), dtype=bool)
    sums, episodes = sums.copy(), []
    obs, done = agent.next_obs, agent.next_done
    for t in range(T):
        valid[t] = ~done  # the step after an episode's end is the autoreset: no transition
        obs_rows.append(np.asarray(obs, dtype=np.float64))
        action, logp = sample_actions(agent.actor.forward(np.asarray(obs, dtype=agent.dtype)),
                                      agent.act_rng)
        obs, reward, term, trunc, _ = agent.envs.step(action)
        actions.append(action)
        log_probs.append(logp[np.arange(K), action])
        rewards.append(reward)
        terminated[t], truncated[t] = term, trunc
        agent.global_step += int(valid[t].sum())
        sums = sums + reward * valid[t][:, None]  # a reset step adds nothing
        done = term | trunc
        for k in range(K):
            if done[k] and valid[t, k]:  # an episode ended: record it, start the next from 0
                episodes.append((agent.global_step, k, sums[k].copy()))
                agent.weighting.add_episode(sums[k].copy())
                sums[k] = 0.0
    agent.next_obs, agent.next_done = obs, done
    lam = np.array(agent.weighting.update(), dtype=np.float64)  # after the rollout's episodes

    # V(s_t) for t = 0..T in one pass of the critic, rows step-major
    all_obs = np.concatenate(obs_rows + [np.asarray(obs, dtype=np.float64)])
    values = agent.critic.forward(all_obs.astype(agent.dtype)).reshape(T + 1, K, N)
    rewards = np.array(rewards).reshape(T, K, N)

    # per-component GAE: one shared done mask, N columns
    gamma, lam_gae = cfg.gamma, cfg.gae_lambda
    advantages = np.zeros((T, K, N))
    last = np.zeros((K, N))
    for t in reversed(range(T)):
        not_term = 1.0 - terminated[t].astype(float)[:, None]
        goes_on = 1.0 - (terminated[t] | truncated[t]).astype(float)[:, None]
        delta = rewards[t] + gamma * values[t + 1] * not_term - values[t]
        last = (delta + gamma * lam_gae * goes_on * last) * valid[t].astype(float)[:, None]
        advantages[t] = last
    returns = (advantages + values[:T]) * valid.astype(float)[..., None]  # N targets, one per head

    keep = valid.reshape(-1)
    data = {"obs": np.array(obs_rows).reshape(T * K, -1)[keep],
            "actions": np.array(actions).reshape(T * K)[keep],
            "log_probs": np.array(log_probs).reshape(T * K)[keep],
            "values": values[:T].reshape(T * K, N)[keep],
            "advantages": advantages.reshape(T * K, N)[keep],
            "returns": returns.reshape(T * K, N)[keep]}
    agent.learn(data, lam, weigh=weighted_advantage)
    return sums, episodes, lam, advantages, returns


def ppo_update(agent, mb, lam):
    """Stage 2: one minibatch update, the losses of Eq. 4.13 with PPO's value loss and entropy
    bonus, their gradients by hand, the global-norm clip and Adam's step."""
    cfg = agent.config
    B = len(mb["actions"])
    rows = np.arange(B)
    rhat = weighted_advantage(mb["advantages"], lam)
    obs = np.asarray(mb["obs"], dtype=agent.dtype)
    agent.flat_grads.fill(0.0)  # backward adds to the gradient arrays: start them at 0

    # the actor: log-softmax of the logits, the ratio, the clipped surrogate
    logits = agent.actor.forward(obs)
    z = logits - logits.max(axis=1, keepdims=True)
    log_p = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
    p = np.exp(log_p)
    new_log_prob = log_p[rows, mb["actions"]]
    ratio = np.exp(new_log_prob - mb["log_probs"])
    unclipped = -rhat * ratio
    clipped = -rhat * np.clip(ratio, 1.0 - cfg.clip_coef, 1.0 + cfg.clip_coef)
    policy_loss = np.maximum(unclipped, clipped).mean()  # minus the min of the two surrogates
    # d loss / d log pi: -rhat r / B, except where the clipped term is the larger and the clip
    # binds (clip(r) is a constant there)
    inside = (ratio > 1.0 - cfg.clip_coef) & (ratio < 1.0 + cfg.clip_coef)
    d_logp = np.where(unclipped >= clipped, unclipped, unclipped * inside) / B
    entropy = -(p * log_p).sum(axis=1)
    d_log_p_a = -p
    d_log_p_a[rows, mb["actions"]] += 1.0            # d log pi(a) / d logits
    d_entropy = -p * (log_p + entropy[:, None])      # d H / d logits
    d_logits = d_logp[:, None] * d_log_p_a - cfg.ent_coef / B * d_entropy
    agent.actor.backward(d_logits, input_grad=False)

    # the critic: N heads, each on its own component's target
    v = agent.critic.forward(obs)
    err = v - mb["returns"]
    if cfg.clip_vloss:
        v_clip = mb["values"] + np.clip(v - mb["values"], -cfg.clip_coef, cfg.clip_coef)
        err_clip = v_clip - mb["returns"]
        value_loss = 0.5 * np.maximum(err * err, err_clip * err_clip).mean()
        inside_v = np.abs(v - mb["values"]) < cfg.clip_coef
        d_v = np.where(err * err >= err_clip * err_clip, err, err_clip * inside_v) / v.size
    else:
        value_loss = 0.5 * (err * err).mean()
        d_v = err / v.size
    agent.critic.backward(cfg.vf_coef * d_v, input_grad=False)
    loss = policy_loss - cfg.ent_coef * entropy.mean() + cfg.vf_coef * value_loss

    # one scale for all gradients, from their global norm
    g = agent.flat_grads
    grad_norm = float(np.sqrt(np.dot(g, g)))
    if grad_norm > cfg.max_grad_norm:
        g *= cfg.max_grad_norm / grad_norm

    # Adam, with bias correction
    opt = agent.optimizer
    beta1, beta2 = opt.betas
    opt.t += 1
    m, v2 = opt.m[0], opt.v[0]
    m *= beta1
    m += g * (1.0 - beta1)
    v2 *= beta2
    v2 += g * g * (1.0 - beta2)
    m_hat = m / (1.0 - beta1 ** opt.t)
    v_hat = v2 / (1.0 - beta2 ** opt.t)
    agent.flat_params -= m_hat * opt.lr / (np.sqrt(v_hat) + opt.eps)
    return policy_loss, value_loss, entropy.mean(), loss, grad_norm


def learn(agent, data, lam, update):
    """Stage 3: the update epochs, each over a fresh permutation cut into the minibatches."""
    cfg = agent.config
    m = len(data["actions"])
    sums = [0.0] * 5
    count = 0
    for epoch in range(cfg.update_epochs):
        order = agent.batch_rng.permutation(m)  # a new order every epoch, from the agent's RNG
        for rows in np.array_split(order, cfg.num_minibatches):
            if len(rows) < 2:  # one row: its advantage cannot be normalised
                continue
            mb = {k: v[rows] for k, v in data.items()}
            out = update(agent, mb, lam)
            sums = [s + float(x) for s, x in zip(sums, out)]
            count += 1
    if count == 0:
        return {}
    names = ("policy_loss", "value_loss", "entropy", "loss", "grad_norm")
    return {name: s / count for name, s in zip(names, sums)}


def anneal_lr(agent):
    """Stage 3: the learning rate falls linearly to 0 over the run, set before each rollout."""
    cfg = agent.config
    if cfg.anneal_lr:
        done = agent.global_step / agent.total_steps
        agent.optimizer.lr = cfg.learning_rate * max(1.0 - done, 0.0)


SOLUTIONS = {"check_dylam_ppo_iteration": dylam_ppo_iteration, "check_ppo_update": ppo_update,
             "check_ppo_learn": learn, "check_lr_annealing": anneal_lr}
