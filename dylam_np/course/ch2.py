"""Chapter 2's figures and its two PPO demonstrations, kept out of the notebook's cells.

Every ``plot_*`` function draws what ``notebooks/ch2_background.ipynb`` shows beside an
equation and takes ``out_path=None`` (``runs.run_plots.finish``): with None it returns the figure,
so that ``figures.notebook.show(plot_..., ...)`` displays it and a test can read back what
was drawn (``figures.notebook.drawn``). Nothing here implements an equation: the values,
gradients and losses come from ``theory``, ``buffers``, ``nn`` and ``ppo``, and the notebook
checks them before they are drawn.

``kl_under_ppo_epochs`` is the experiment of appendix E (``appendix_e_ppo_kl_under_clipping``),
Eq. 2.13 measured: one Lunar
Lander rollout, then epochs of the real ``core.ppo.PPO`` update on it, with the exact mean KL
divergence from the old policy after each epoch.
"""
from dataclasses import dataclass

import numpy as np

from ..runs.run_plots import finish


def _figure(figsize, ncols=1):
    """A figure off pyplot (a notebook shows it through ``figures.notebook.show``, once)."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, (axes[0] if ncols == 1 else axes)


# ---- 2.1 and 2.2 ------------------------------------------------------------------------

#: Where ``draw_fig3`` puts S0, S1, S2 and S_F.
FIG3_LAYOUT = {0: (0.0, 0.0), 1: (1.5, 1.0), 2: (1.5, -1.0), 3: (3.0, 0.0)}


def draw_fig3(mdp, out_path=None):
    """The MDP of Fig. 3 as a graph drawn from ``mdp.P`` and ``mdp.R`` (nothing typed twice):
    one arrow per transition of positive probability, blue for a0 and orange for a1,
    labelled with its probability and, where it pays, the reward of ``mdp.R[0]``. The
    terminal state's self-loops are left out."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, FancyArrowPatch

    names, pos = mdp.state_names, FIG3_LAYOUT
    fig, ax = _figure((7.5, 5.0))
    for s, (x, y) in pos.items():
        ax.add_patch(Circle((x, y), 0.2, fc="#f2f2f2" if s < 3 else "#d9d9d9", ec="k", zorder=3))
        ax.text(x, y, names[s], ha="center", va="center", zorder=4, fontsize=11)
    for s in range(mdp.n_states - 1):
        for a in range(mdp.n_actions):
            for s2 in np.flatnonzero(mdp.P[s, a]):
                (x1, y1), (x2, y2), rad = pos[s], pos[s2], 0.12 + 0.22 * a
                ax.add_patch(FancyArrowPatch((x1, y1), (x2, y2), connectionstyle=f"arc3,rad={rad}",
                                             arrowstyle="-|>,head_length=0.9,head_width=0.45",
                                             mutation_scale=16, shrinkA=17, shrinkB=18,
                                             color=f"C{a}", lw=1.4))
                reward = mdp.R[0, s, a, s2]
                label = f"{mdp.P[s, a, s2]:.1f}" + (f", r={reward:g}" if reward else "")
                ax.text((x1 + x2) / 2 + rad * (y2 - y1) / 2, (y1 + y2) / 2 - rad * (x2 - x1) / 2,
                        label, fontsize=8, color=f"C{a}", ha="center", va="center",
                        bbox=dict(fc="w", ec="none", pad=0.5))
    ax.legend(handles=[Line2D([], [], color=f"C{a}", label=f"$a_{a}$") for a in range(mdp.n_actions)],
              loc="lower left")
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set(xlim=(-0.4, 3.4), ylim=(-1.45, 1.45), title="Fig. 3, reconstructed (reward r = r1 + r2/2)")
    return finish(fig, out_path)


def fig3_transitions(mdp):
    """The transitions ``draw_fig3`` draws, as a table read from ``mdp.P`` and ``mdp.R[0]``:
    one row per (state, action, next state) of positive probability, the terminal state's
    self-loops left out, so that each arrow's direction can be read off in words."""
    from ..figures.tables import Table

    names = mdp.state_names
    rows = [(names[s], f"a{a}", names[s2], f"{mdp.P[s, a, s2]:.1f}", f"{mdp.R[0, s, a, s2]:g}")
            for s in range(mdp.n_states - 1) for a in range(mdp.n_actions)
            for s2 in np.flatnonzero(mdp.P[s, a])]
    return Table(["from", "action", "to", "probability", "reward r"], rows)

def plot_running_means(running, V, names, out_path=None):
    """Eq. 2.1 by sampling: the mean of the first n sampled returns from each start state
    (``running[s]``, one value per n) against n, with ``V[s]`` dashed."""
    fig, ax = _figure((6.4, 3.2))
    for s, curve in running.items():
        n = np.arange(1, len(curve) + 1)
        ax.plot(n, curve, color=f"C{s}", lw=1, label=f"mean of n sampled returns from {names[s]}")
        ax.axhline(V[s], color=f"C{s}", ls="--", lw=1)
    ax.set(xscale="log", xlabel="episodes n", ylabel="return",
           title=r"Eq. 2.1: the sample mean settles on $V_\pi(s)$ (dashed)")
    ax.legend(fontsize=8)
    return finish(fig, out_path)


# ---- 2.3 ----------------------------------------------------------------------------------

def q_errors(history, Q_star, live):
    """``max |Q - Q*|`` over the live (non-terminal) states, one value per recorded table."""
    return np.abs(np.asarray(history) - Q_star)[:, live].max(axis=(1, 2))


def plot_q_learning(steps, errors, Q_star, Q_learned, live, names, out_path=None):
    """Left: ``errors`` (``{label: max |Q - Q*| per recorded step}``) against ``steps``, log-log.
    Right: the learned table's entries beside Q*'s, for every live state and action."""
    fig, axes = _figure((10, 3.3), ncols=2)
    for label, e in errors.items():
        axes[0].plot(steps, e, lw=1.2, label=label)
    axes[0].set(xscale="log", yscale="log", xlabel="environment steps", ylabel=r"max $|Q - Q^*|$",
                title="Section 2.3: Q-learning converges to $Q^*$")
    axes[0].legend(fontsize=8)
    live_states = np.flatnonzero(live)
    pairs = [f"{names[s]},a{a}" for s in live_states for a in range(Q_star.shape[1])]
    x = np.arange(len(pairs))
    axes[1].bar(x - 0.2, Q_star[live].ravel(), 0.4, label=r"$Q^*$ (value iteration)")
    axes[1].bar(x + 0.2, Q_learned[live].ravel(), 0.4, label=f"Q-learning, {steps[-1] // 1000}k steps")
    axes[1].set_xticks(x, pairs, fontsize=8)
    axes[1].set_ylim(0, 1.2)
    axes[1].legend(fontsize=8, ncol=2)
    axes[1].set(ylabel="action value", title="learned table against the exact $Q^*$")
    return finish(fig, out_path)


def plot_q_errors(steps, errors, title, out_path=None):
    """``errors`` (``{label: max |Q - Q*| per recorded step}``) against ``steps``, log-log."""
    fig, ax = _figure((6.4, 3.0))
    for label, e in errors.items():
        ax.plot(steps, e, lw=1.2, label=label)
    ax.set(xscale="log", yscale="log", xlabel="environment steps", ylabel=r"max $|Q - Q^*|$",
           title=title)
    ax.legend(fontsize=8)
    return finish(fig, out_path)


# ---- 2.4 ----------------------------------------------------------------------------------

def plot_gradient_ascent(J_history, V_star_0, out_path=None):
    """Eq. 2.7 with the exact gradient: ``J(theta_t)`` per step, and the optimum ``V*(S0)``."""
    fig, ax = _figure((6.4, 3.0))
    ax.plot(np.arange(len(J_history)), J_history, marker=".", label=r"$J(\theta_t)$")
    ax.axhline(V_star_0, color="grey", ls="--", label=r"$V^*(S_0)$")
    ax.set(xlabel="gradient step t", ylabel="J", title="Eq. 2.7 on Fig. 3 with the exact gradient")
    ax.legend()
    return finish(fig, out_path)


def plot_estimator_error(ns, rel_err, n_batches, out_path=None):
    """The relative error of the mean of n score-function estimates against n, log-log, with
    a 1/sqrt(n) line through its first point."""
    fig, ax = _figure((6.4, 3.4))
    ax.loglog(ns, rel_err, "o-", label=f"score-function estimate (RMS over {n_batches} batches)")
    ax.loglog(ns, rel_err[0] * np.sqrt(ns[0] / ns), "k--", lw=1, label=r"$\propto 1/\sqrt{n}$")
    ax.set(xlabel="episodes n", ylabel=r"$\|\bar g_n - \nabla J\| \,/\, \|\nabla J\|$",
           title="Eq. 2.8 from sampled episodes converges to the exact gradient")
    ax.legend(fontsize=8)
    return finish(fig, out_path)


# ---- 2.5 ----------------------------------------------------------------------------------

def param_gap(net_a, net_b):
    """``max |p_a - p_b|`` over every parameter of two networks of the same shape."""
    return max(np.abs(p - q).max() for p, q in zip(net_a.params(), net_b.params()))


def plot_soft_update(gap, gap0, rate, out_path=None):
    """The measured gap ``max |w' - w|`` after n soft updates, and ``(1 - rate)^n gap0``."""
    n = np.arange(1, len(gap) + 1)
    fig, ax = _figure((6.4, 2.8))
    ax.semilogy(n, gap, label=r"max $|w' - w|$ measured")
    ax.semilogy(n, gap0 * (1 - rate) ** n, "k--", lw=1, label=r"$(1-\tau_{\mathrm{P}})^n\,|w'_0 - w|$")
    ax.set(xlabel="soft updates n", ylabel="gap", title=rf"Polyak averaging, $\tau_{{\mathrm{{P}}}} = {rate}$")
    ax.legend(fontsize=8)
    return finish(fig, out_path)


# ---- 2.6 ----------------------------------------------------------------------------------

def plot_clipped_objective(eps_clip, out_path=None):
    """One sample's ``L^CLIP`` (Eq. 2.14, from ``core.ppo.clipped_surrogate``) against the ratio,
    for an advantage of +1 (left) and -1 (right), beside the unclipped ``rho * A``."""
    from ..core.ppo import clipped_surrogate

    r_grid = np.linspace(0.01, 2.0, 400)
    fig, axes = _figure((10, 3.2), ncols=2)
    for ax, adv in zip(axes, (1.0, -1.0)):
        L_clip = [-clipped_surrogate(np.log([r]), np.zeros(1), np.array([adv]), eps_clip)[0]
                  for r in r_grid]
        ax.plot(r_grid, r_grid * adv, ls=":", color="grey",
                label=r"$\rho\hat A$ (unclipped, Eq. 2.13's objective)")
        ax.plot(r_grid, L_clip, lw=2, label=r"$L^{CLIP}$ (Eq. 2.14)")
        ax.axvspan(1 - eps_clip, 1 + eps_clip, color="C2", alpha=0.12,
                   label=r"$[1-\varepsilon_{clip}, 1+\varepsilon_{clip}]$")
        ax.set(xlabel=r"ratio $\rho_t(\theta)$", title=fr"$\hat A = {adv:+.0f}$")
    axes[0].set_ylabel("objective (maximised)")
    axes[0].legend(fontsize=8)
    return finish(fig, out_path)


def plot_gae_weights(gamma, lambdas=(0.0, 0.5, 0.95, 1.0), horizon=40, out_path=None):
    """The weight ``(gamma lambda_GAE)^l`` GAE gives the TD error ``l`` steps ahead."""
    ls = np.arange(horizon)
    fig, ax = _figure((6.4, 2.8))
    for lam in lambdas:
        ax.plot(ls, (gamma * lam) ** ls, marker=".", ms=3, label=rf"$\lambda_{{GAE}} = {lam}$")
    ax.set(xlabel=r"horizon $l$", ylabel=r"weight $(\gamma\lambda_{GAE})^l$ of $\delta_{t+l}$",
           title=rf"How far GAE looks ahead ($\gamma = {gamma}$, Table 3)")
    ax.legend(fontsize=8)
    return finish(fig, out_path)


def lunar_scalar():
    """``dylam/LunarLanderStrat-v0`` with Gymnasium's own scalar reward (one component)."""
    import gymnasium as gym

    import envs  # noqa: F401  (registers the dylam/ environments)
    from envs.wrappers import OriginalReward
    return OriginalReward(gym.make("dylam/LunarLanderStrat-v0"))


@dataclass
class KLRun:
    """What ``kl_under_ppo_epochs`` measured."""

    kl: np.ndarray  # (n_epochs,) mean KL[pi_old || pi_theta] over the rollout's states, per epoch
    clipfrac: float  # the share of samples clipped in the last epoch (PPO's own log)
    p_old: np.ndarray  # (M, A) the rollout's policy at its M valid states
    p_new: np.ndarray  # (M, A) the policy after the last epoch


def kl_under_ppo_epochs(clip_coef, learning_rate=1e-3, n_epochs=30, seed=0, num_envs=2,
                        num_steps=128):
    """One rollout of scalar PPO on Lunar Lander (``lunar_scalar``), then ``n_epochs`` calls
    of ``PPO.learn`` on it (one epoch of minibatch updates each), the mean KL divergence
    from the rollout's policy measured exactly after each (``theory.kl_divergence`` on the
    categorical probabilities at every state of the rollout).

    The value and entropy terms are switched off (``vf_coef = ent_coef = 0``) so only the
    actor moves, and the learning rate is not annealed. The same seed gives the same
    network and the same rollout, whatever ``clip_coef`` and ``learning_rate``."""
    from envs.vector import make_vector_env

    from ..core.buffers import gae
    from ..core.distributions import Categorical
    from ..core.ppo import PPO, PPOConfig
    from ..theory import kl_divergence
    from ..weighting import StaticWeights

    cfg = PPOConfig(num_envs=num_envs, num_steps=num_steps, update_epochs=1, anneal_lr=False,
                    learning_rate=learning_rate, ent_coef=0.0, vf_coef=0.0, clip_coef=clip_coef)
    envs = make_vector_env(lunar_scalar, cfg.num_envs, 1)
    agent = PPO(envs, StaticWeights([1.0]), cfg, seed=seed, total_steps=10**6)
    agent.collect()  # Algorithm 2: the rollout
    envs.close()
    buf = agent.buffer
    adv, ret = gae(buf.rewards, buf.values, buf.terminated, buf.truncated, buf.valid, cfg.gamma,
                   cfg.gae_lambda)
    data = buf.flat_valid(adv, ret)

    def policy():
        return Categorical(agent.actor.forward(data["obs"].astype(agent.dtype))).probs

    p_old, kl, last = policy(), [], {}
    for _ in range(n_epochs):
        last = agent.learn(data, np.array([1.0]))  # one epoch of minibatch updates
        kl.append(kl_divergence(p_old, policy()).mean())
    return KLRun(np.array(kl), float(last["clipfrac"]), p_old, policy())


def plot_kl(kl, marked_epoch=4, out_path=None):
    """``kl`` (``{label: mean KL per epoch}``) against the epoch, log scale, with Table 3's
    number of epochs marked."""
    fig, ax = _figure((6.4, 3.4))
    top = max(np.max(curve) for curve in kl.values())
    for label, curve in kl.items():
        ax.semilogy(np.arange(1, len(curve) + 1), curve, marker=".", label=label)
    ax.axvline(marked_epoch, color="grey", ls=":", lw=1)
    ax.text(marked_epoch + 0.3, top / 2, f"Table 3: {marked_epoch} epochs", fontsize=8, color="grey")
    ax.set(xlabel="PPO epochs on one rollout", ylabel=r"mean KL[$\pi_{old}, \pi_\theta$]",
           title="Eq. 2.13's quantity under PPO updates (lr 1e-3)")
    ax.legend(fontsize=8)
    return finish(fig, out_path)
