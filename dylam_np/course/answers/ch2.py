"""Worked answers to the open exercises of ``notebooks/ch2_background.ipynb``.

Read this once you have tried the exercises: it gives them away. One function per exercise;
each runs the experiment its answer describes, prints every number the answer quotes and
asserts what the answer claims, so that the notebook's folded answer is followed by one line,
``ch2.exercise_k(...)``, whose output backs it. The arguments are the notebook's own objects
(Fig. 3's MDP with the reward ``r1 + r2 / 2``, the random policy ``theta``, ...); the seeds
are the notebook's.

``exercise_k`` answers the chapter's exercise k (``exercise_4``: soft updates);
``exercise_appendix_e`` (how fast PPO may learn) is asked and answered in
``notebooks/appendix_e_ppo_kl_under_clipping.ipynb``, beside the KL experiment it extends.
"""
import copy

import numpy as np

from ... import theory as T
from ...core.buffers import ReplayBuffer, gae
from ...course import ch2 as course
from ...core.nn import soft_update


def _draw(fig, show):
    if show:
        from ...figures.notebook import show as display_figure
        display_figure(lambda out_path=None: fig)
    return fig


# ---- exercise 1 -----------------------------------------------------------------------------

def reinforce(mdp, theta, rng, n_episodes, baseline):
    """One score-function estimate of Eq. 2.8 per episode of ``pi_theta`` on ``mdp``, with
    ``G_t - baseline[s_t]`` in place of ``G_t``; shape ``(n_episodes, S, A)``. Written as an
    explicit episode loop, independently of ``theory.gradients.sample_policy_gradient``."""
    S, A = mdp.n_states, mdp.n_actions
    pi = T.softmax_policy(theta)
    cum_pi, cum_P, cum_mu0 = np.cumsum(pi, axis=1), np.cumsum(mdp.P, axis=2), np.cumsum(mdp.mu0)
    g = np.zeros((n_episodes, S, A))
    for k in range(n_episodes):
        s, steps = int(np.searchsorted(cum_mu0, rng.random(), side="right")), []
        while not mdp.terminal[s]:  # play the episode
            a = int(np.searchsorted(cum_pi[s], rng.random(), side="right"))
            s_next = int(np.searchsorted(cum_P[s, a], rng.random(), side="right"))
            steps.append((s, a, mdp.R[0, s, a, s_next]))
            s = s_next
        G = 0.0
        for t in reversed(range(len(steps))):  # G_t, from the end backwards
            s_t, a_t, r_t = steps[t]
            G = r_t + mdp.gamma * G
            g[k, s_t] += mdp.gamma ** t * (np.eye(A)[a_t] - pi[s_t]) * (G - baseline[s_t])
    return g


def exercise_1(mdp, theta, n_episodes=10_000, seed=0):
    """A baseline lowers the variance of Eq. 2.8's estimate and leaves its mean alone: the
    same episodes with ``G_t`` and with ``G_t - V_pi(s_t)``, each mean within 4.5 standard
    errors of the exact gradient, and the per-episode variance divided by more than 3."""
    grad_J = T.policy_gradient(mdp, theta)[0]
    V_exact = T.V_pi(mdp, T.softmax_policy(theta))[0]
    g_plain = reinforce(mdp, theta, np.random.default_rng([seed, 5]), n_episodes, np.zeros(mdp.n_states))
    g_base = reinforce(mdp, theta, np.random.default_rng([seed, 5]), n_episodes, V_exact)  # same episodes
    for label, g in (("G_t", g_plain), ("G_t - V(s_t)", g_base)):
        se = g.std(axis=0) / np.sqrt(n_episodes)
        worst = np.max(np.abs(g.mean(axis=0) - grad_J) / np.maximum(se, 1e-300))
        print(f"{label:>12}: mean within {worst:.1f} standard errors of grad J; "
              f"per-episode variance {g.var(axis=0).sum():.4f}")
        assert np.all(np.abs(g.mean(axis=0) - grad_J) <= 4.5 * se + 1e-15)  # unbiased, both
    ratio = g_plain.var(axis=0).sum() / g_base.var(axis=0).sum()
    print(f"the baseline divides the variance by {ratio:.1f}")
    assert ratio > 3
    return {"plain": g_plain, "baseline": g_base, "variance_ratio": ratio}


# ---- exercise 2 -----------------------------------------------------------------------------

def q_learning_replay(mdp, rng, n_steps, n_replay=4, epsilon=0.2, step_exponent=0.8,
                      record_every=100):
    """Tabular Q-learning that, after every environment step, updates on ``n_replay``
    transitions sampled from a ``core.buffers.ReplayBuffer`` of every step so far, with the step
    size ``n^-step_exponent`` on the n-th update of a pair. Returns ``(Q, history)`` as
    ``theory.sampling.q_learning`` does."""
    S, A = mdp.n_states, mdp.n_actions
    cum_P, cum_mu0 = np.cumsum(mdp.P, axis=2), np.cumsum(mdp.mu0)
    replay = ReplayBuffer(n_steps, obs_dim=1, action_dim=1, n_components=1)
    Q, visits, history = np.zeros((S, A)), np.zeros((S, A)), []
    s = int(np.searchsorted(cum_mu0, rng.random(), side="right"))
    for t in range(n_steps):
        a = int(rng.integers(A)) if rng.random() < epsilon else int(np.argmax(Q[s]))
        s_next = min(int(np.searchsorted(cum_P[s, a], rng.random(), side="right")), S - 1)
        replay.add([[s]], [[a]], [[mdp.R[0, s, a, s_next]]], [[s_next]], [mdp.terminal[s_next]])
        b = replay.sample(n_replay, rng)
        for bs, ba, br, bn, bd in zip(b["obs"][:, 0].astype(int), b["action"][:, 0].astype(int),
                                      b["reward"][:, 0], b["next_obs"][:, 0].astype(int),
                                      b["terminated"]):
            visits[bs, ba] += 1
            target = br + mdp.gamma * (1 - bd) * Q[bn].max()
            Q[bs, ba] += visits[bs, ba] ** -step_exponent * (target - Q[bs, ba])
        if mdp.terminal[s_next]:
            s = int(np.searchsorted(cum_mu0, rng.random(), side="right"))
        else:
            s = s_next
        if (t + 1) % record_every == 0:
            history.append(Q.copy())
    return Q, np.array(history)


def settled(steps, err, level):
    """The first recorded step from which ``err`` stays below ``level``."""
    above = np.flatnonzero(err >= level)
    return int(steps[above[-1] + 1]) if above.size else int(steps[0])


def exercise_2(mdp, n_steps=20_000, seed=0, show=True):
    """Experience replay on Fig. 3's table: 4 replayed transitions per environment step
    against plain Q-learning (the notebook's run), by environment steps. Replay converges
    too (its greedy policy is optimal) but is hardly faster."""
    every = 100
    Q_star = T.value_iteration(mdp)[1]
    live = ~mdp.terminal
    _, history = T.q_learning(mdp, np.random.default_rng([seed, 3]), n_steps, epsilon=0.2,
                              record_every=every)
    Q_replay, history_replay = q_learning_replay(mdp, np.random.default_rng([seed, 8]), n_steps,
                                                 record_every=every)
    steps = every * np.arange(1, len(history) + 1)
    err_plain, err_replay = course.q_errors(history, Q_star, live), course.q_errors(history_replay, Q_star, live)
    fig = course.plot_q_errors(steps, {"plain Q-learning: one update per step": err_plain,
                                       "replay: 4 sampled transitions per step": err_replay},
                               "Exercise 2: experience replay on Fig. 3's table")
    _draw(fig, show)
    at_1000 = int(np.flatnonzero(steps == 1000)[0])
    print(f"max |Q - Q*| after 1,000 steps: plain {err_plain[at_1000]:.4f}, replay {err_replay[at_1000]:.4f}; "
          f"after {n_steps:,}: plain {err_plain[-1]:.4f}, replay {err_replay[-1]:.4f}")
    print(f"below 0.05 for good from step {settled(steps, err_plain, 0.05):,} (plain) and "
          f"{settled(steps, err_replay, 0.05):,} (replay); below 0.02 from "
          f"{settled(steps, err_plain, 0.02):,} and {settled(steps, err_replay, 0.02):,}")
    greedy = np.eye(mdp.n_actions)[Q_replay.argmax(axis=1)]
    assert err_replay[-1] < 0.03 and np.allclose(T.Q_pi(mdp, greedy)[0], Q_star, atol=1e-10)
    return {"steps": steps, "plain": err_plain, "replay": err_replay, "figure": fig}


# ---- exercise 3 -----------------------------------------------------------------------------

def exercise_3(T_long=200, gamma=0.99, seed=0):
    """GAE's bias: the critic's targets ``A_t + V(s_t)`` on one long episode with a zero
    critic and with the exact one, for lambda_GAE in {0, 0.5, 0.95, 1}. Only at 1 are they
    the same whatever the critic; the zero critic's bias, measured on the expected rewards
    (GAE is linear in them), shrinks as lambda_GAE grows."""
    r_long = np.random.default_rng([seed, 7]).normal(1.0, 1.0, T_long)  # rewards of mean 1
    done = np.zeros((T_long, 1), bool)
    done[-1] = True  # terminated at the end
    no_trunc, all_valid = np.zeros((T_long, 1), bool), np.ones((T_long, 1), bool)
    V_true = (1 - gamma ** (T_long - np.arange(T_long + 1))) / (1 - gamma)  # E[G_t], 0 after the end
    critics = {"zero": np.zeros(T_long + 1), "exact": V_true}

    def targets(rewards, values, lam):
        return gae(rewards[:, None, None], values[:, None, None], done, no_trunc, all_valid,
                   gamma, lam)[1][:, 0, 0]

    out = {}
    for lam in (0.0, 0.5, 0.95, 1.0):
        apart = np.abs(targets(r_long, critics["zero"], lam) - targets(r_long, critics["exact"], lam)).max()
        bias = np.mean(targets(np.ones(T_long), critics["zero"], lam) - V_true[:-1])
        print(f"lambda_GAE = {lam}: the two critics' targets differ by up to {apart:.2f}; "
              f"the zero critic's targets are off by {bias:.2f} on average")
        assert (apart < 1e-9) == (lam == 1.0)
        out[lam] = (apart, bias)
    assert np.allclose(targets(np.ones(T_long), critics["exact"], 0.5), V_true[:-1])  # no bias
    return out


# ---- appendix E's exercise ---------------------------------------------------------------------

def exercise_appendix_e(seed=0, kl_at_4_epochs=None):
    """How fast PPO may learn: the mean KL after Table 3's 4 epochs on one Lunar Lander
    rollout, for learning rates 0.001 to 0.008, doubling. It passes delta = 0.01 between
    0.002 and 0.004. ``kl_at_4_epochs``: appendix E's Eq. 2.13 run at 0.001 after 4 epochs,
    which the first rate must reproduce."""
    from ...core.ppo import PPOConfig

    rates = 1e-3 * 2.0 ** np.arange(4)
    runs = [course.kl_under_ppo_epochs(0.2, learning_rate=lr, n_epochs=4, seed=seed) for lr in rates]
    kl4 = np.array([run.kl[3] for run in runs])
    table3 = PPOConfig().learning_rate
    for lr, k, run in zip(rates, kl4, runs):
        print(f"learning rate {lr:.3f} ({lr / table3:.0f} x Table 3's): mean KL after 4 epochs {k:.2e}, "
              f"clipped in the 4th epoch: {run.clipfrac:.0%} of the samples")
    print("KL growth per doubling of the rate:", ", ".join(f"{x:.1f}" for x in kl4[1:] / kl4[:-1]))
    if kl_at_4_epochs is not None:
        assert np.isclose(kl4[0], kl_at_4_epochs)  # the Eq. 2.13 cell's run
    assert kl4[1] < 0.01 < kl4[2]  # it passes delta between 0.002 and 0.004
    return {"rates": rates, "kl": kl4, "clipfrac": np.array([run.clipfrac for run in runs])}


# ---- exercise 4 -----------------------------------------------------------------------------

def exercise_4(online, target_start, rates=(0.005, 0.05)):
    """Soft updates towards a fixed ``online`` network from a target whose parameters are
    ``target_start``: the gap is within 1% of its start after ``ceil(ln 0.01 / ln(1 - rate))``
    updates, and not one update sooner."""
    gap0 = max(np.abs(p0 - p).max() for p0, p in zip(target_start, online.params()))
    out = {}
    for rate in rates:
        n_needed = int(np.ceil(np.log(0.01) / np.log(1 - rate)))  # (1 - rate)^n <= 0.01
        target = copy.deepcopy(online)
        for p_t, p0 in zip(target.params(), target_start):
            p_t[...] = p0
        gaps = []
        for _ in range(n_needed + 1):
            soft_update(target, online, rate)
            gaps.append(course.param_gap(target, online) / gap0)
        first = int(np.argmax(np.array(gaps) <= 0.01)) + 1  # measured: the first n with gap <= 1%
        print(f"tau_P = {rate}: (1 - tau_P)^n <= 0.01 from n = {n_needed}; measured, the gap is "
              f"{gaps[n_needed - 2]:.4%} after {n_needed - 1} updates and {gaps[n_needed - 1]:.4%} after {n_needed}")
        assert first == n_needed
        out[rate] = n_needed
    print(f"ln 100 = {np.log(100):.1f}: n is about {np.log(100):.1f} / tau_P for a small tau_P")
    return out
