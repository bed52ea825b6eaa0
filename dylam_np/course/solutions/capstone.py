"""The capstone, solved as a student would write it: one iteration of DyLam-PPO (Algorithm 4)
from the library's building blocks (the networks, ``sample_actions``, ``agent.learn``)."""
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


SOLUTIONS = {"check_dylam_ppo_iteration": dylam_ppo_iteration}
