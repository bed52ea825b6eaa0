"""Chapter 4's figures, tables and agent set-ups, kept out of the notebook's cells.

``notebooks/ch4_proposed_method.ipynb`` computes and checks each equation in its cells; what
is left here is drawing (``plot_*``, each returning a ``Figure`` off pyplot, shown once by
``show``), the line-by-line tables of Algorithms 3 and 4 (``ALGORITHM_3``, ``ALGORITHM_4``,
``code_table``), and the set-ups of the short agent runs (``soccer_ddpg_run``,
``lunar_rollout``, ``make_lunar_agent``, ``toy_minibatch``). Nothing here implements an
equation: every value drawn comes from ``weighting``, ``theory``, ``ppo`` and ``ddpg``.
"""
from dataclasses import dataclass

import numpy as np

from ..runs.run_plots import finish
from ..weighting import DyLam, dynamic_weights, inverse_score, smooth_returns

#: The notebook's two Lunar Lander environments: the ten-component one, and its
#: ``envs.wrappers.OriginalReward`` (Gymnasium's scalar reward) for scalar PPO.
LANDER = "dylam/LunarLanderStrat-v0"


def _figure(figsize, ncols=1, nrows=1, constrained_layout=False, **subplots):
    """A figure off pyplot (``show`` displays it, once) and its axes, squeezed; ``subplots``
    go to ``Figure.subplots`` (``sharex``, ``gridspec_kw``, ...)."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize, constrained_layout=constrained_layout)
    return fig, fig.subplots(nrows, ncols, **subplots)


def show(fig, width=900):
    """Display ``fig`` in a notebook as a compact PNG, after ``runs.run_plots.check_drawn`` has checked
    that every axes holds data; return the figure."""
    from ..figures.explorer import png_bytes
    from ..figures.notebook import display_png
    from ..runs.run_plots import check_drawn
    display_png(fig, width, png=png_bytes(check_drawn(fig)))
    return fig


def first_reaching(values, level=0.9):
    """The first row at which each column of ``values`` reaches ``level`` (-1: never)."""
    hit = np.asarray(values) >= level
    return np.where(hit.any(axis=0), hit.argmax(axis=0), -1)


# ---- Eqs. 4.5-4.7 ---------------------------------------------------------------------------

def smoothed(R_t, tau):
    """Eq. 4.5 iterated along the queue means ``R_t`` (one per weight update), from
    ``R_t[0]``: the smoothed return after each update."""
    r_bar = [R_t[0]]
    for x in R_t[1:]:
        r_bar.append(smooth_returns(r_bar[-1], x, tau))
    return np.array(r_bar)


def plot_smoothing(R_t, taus, out_path=None):
    """Eq. 4.5 on a queue mean that jumps: ``R_t`` as a step, and ``smoothed(R_t, tau)`` for
    each ``tau``, labelled with its half-life ``ln 2 / ln(1 / tau)`` in updates."""
    k = np.arange(len(R_t))
    fig, ax = _figure((7, 3))
    ax.step(k, R_t, where="post", color="k", lw=1, label="queue mean $R_t$")
    for tau in taus:
        label = (fr"$\tau$ = {tau}: half-way after {np.log(2) / np.log(1 / tau):.1f} updates" if tau
                 else r"$\tau$ = 0: no smoothing")
        ax.plot(k, smoothed(R_t, tau), "o-", ms=3, label=label)
    ax.set(xlabel="weight update t", ylabel=r"$\overline{R_t}$",
           title="Eq. 4.5: the smoothed return follows the queue mean")
    ax.legend(loc="lower right")
    return finish(fig, out_path)


def plot_inverse_score(r_bar, ranges, out_path=None):
    """Eq. 4.6 against the smoothed return ``r_bar`` for each ``{name: (R_min, R_max)}``."""
    fig, ax = _figure((7, 3))
    for name, (lo, hi) in ranges.items():
        ax.plot(r_bar, inverse_score(r_bar, lo, hi), label=fr"$[R_{{min}}, R_{{max}}]$ = {name}")
    ax.set(xlabel=r"smoothed return $\overline{R_t}$", ylabel=r"$\zeta$",
           title=r"Eq. 4.6: 1 = nothing learned, 0 = mastered")
    ax.legend(fontsize=7)
    return finish(fig, out_path)


def weights_on_a_plane(n=101, zeta_3=0.5):
    """Eq. 4.7 for three components with ``zeta_3`` fixed, on an ``n x n`` grid of
    ``(zeta_1, zeta_2)`` in [0, 1]^2: ``(Z1, Z2, lam)``, ``lam`` of shape ``(n, n, 3)``."""
    z = np.linspace(0, 1, n)
    Z1, Z2 = np.meshgrid(z, z)
    grid = np.stack([Z1, Z2, np.full_like(Z1, zeta_3)], axis=-1)
    return Z1, Z2, np.apply_along_axis(dynamic_weights, -1, grid)


def plot_weights_of_zeta(Z1, Z2, lam3, zeta_3=0.5, out_path=None):
    """Left: two components' ``lambda_1`` against ``zeta_1`` for four values of ``zeta_2``
    (dotted: the proportional rule ``zeta_1 / (zeta_1 + zeta_2)`` for two of them). Right:
    each of three weights over the plane ``(zeta_1, zeta_2)`` (``weights_on_a_plane``)."""
    z = Z1[0]
    fig, axes = _figure((12, 3.2), ncols=4, gridspec_kw={"width_ratios": [1.3, 1, 1, 1]},
                        constrained_layout=True)
    ax = axes[0]
    for z2 in (0.0, 0.25, 0.5, 1.0):
        lam_1 = np.array([dynamic_weights(np.array([a, z2]))[0] for a in z])
        line, = ax.plot(z, lam_1, label=fr"$\zeta_2$ = {z2}")
        if z2 in (0.25, 1.0):
            ax.plot(z, z / np.maximum(z + z2, 1e-12), ":", color=line.get_color(), lw=1)
    ax.set(xlabel=r"$\zeta_1$", ylabel=r"$\lambda_1$", title="two components")
    ax.legend(fontsize=7)
    for i, ax in enumerate(axes[1:]):
        im = ax.pcolormesh(Z1, Z2, lam3[..., i], vmin=0, vmax=1, cmap="viridis", shading="auto")
        ax.set(xlabel=r"$\zeta_1$", ylabel=r"$\zeta_2$" if i == 0 else None, aspect="equal",
               title=fr"$\lambda_{i + 1}$ of three ($\zeta_3$ = {zeta_3})")
        ax.grid(False)
    fig.colorbar(im, ax=axes[1:], shrink=0.85, label=r"$\lambda$")
    if out_path is None:  # constrained layout already placed the colour bar: no tight_layout
        return fig
    fig.savefig(out_path, dpi=110)
    return out_path


def made_up_stream(seed, n_episodes=60):
    """Episode returns of three components with ranges [0, 1], made up in advance: "easy" is
    learned by episode 15 and then exceeds R_max, "medium" by episode 40, "hard" never;
    normal noise of 0.08 on each. Shape ``(n_episodes, 3)``."""
    ep = np.arange(n_episodes)
    noise = np.random.default_rng([seed, 45]).normal(scale=0.08, size=(n_episodes, 3))
    return np.stack([np.clip(ep / 15, 0, 1.15), np.clip((ep - 15) / 25, 0, 1),
                     np.full(n_episodes, 0.02)], 1) + noise


def plot_stream(G, queue_means, r_bars, zetas, lams, names, queue_len, out_path=None):
    """The made-up stream through DyLam, one panel per stage: the returns ``G`` (dots) with
    the queue mean (dashed) and Eq. 4.5's smoothed return (solid); Eq. 4.6's zeta; Eq. 4.7's
    lambda. Rows are episodes; NaN where the queue is not full yet."""
    ep = np.arange(len(G))
    fig, axes = _figure((13, 3.3), ncols=3, sharex=True)
    for i, name in enumerate(names):
        c = f"C{i}"
        axes[0].plot(ep, G[:, i], ".", color=c, ms=4, alpha=0.6)
        axes[0].plot(ep, queue_means[:, i], color=c, lw=0.8, ls="--")
        axes[0].plot(ep, r_bars[:, i], color=c, lw=2, label=name)
        axes[1].plot(ep, zetas[:, i], color=c, label=name)
        axes[2].plot(ep, lams[:, i], color=c, label=name)
    axes[0].axhline(1, color="k", lw=0.8)
    axes[0].set(title=r"$G$ (dots), $R_t$ (dashed), $\overline{R_t}$ (solid)", xlabel="episode")
    axes[1].set(title=r"Eq. 4.6: $\zeta$", xlabel="episode")
    axes[2].set(title=rf"Eq. 4.7: $\lambda$ (uniform until the queue holds E = {queue_len})",
                xlabel="episode")
    axes[0].legend()
    return finish(fig, out_path)


# ---- DyLam in the loop ----------------------------------------------------------------------

def plot_loop(runs, skill_names, out_path=None):
    """The closed loop, one column per run (``{title: theory.AscentHistory}``): top, each
    skill's exact success probability (thick), the mean of its sampled episodes (thin) and
    the iteration where it first reaches 0.9 (dotted); bottom, the weights."""
    fig, axes = _figure((12, 6), ncols=len(runs), nrows=2, sharex=True, sharey="row")
    for col, (title, run) in enumerate(runs.items()):
        mastered = first_reaching(run.expected_returns)
        it = np.arange(len(run.expected_returns))
        for i, name in enumerate(skill_names):
            c = f"C{i}"
            axes[0, col].plot(it, run.expected_returns[:, i], color=c, lw=2, label=name)
            axes[0, col].plot(it[:-1], run.sampled_returns[:, :, i].mean(axis=1), color=c, lw=0.6,
                              alpha=0.35)
            axes[1, col].plot(it[:-1], run.lam[:, i], color=c, label=name)
            axes[0, col].axvline(mastered[i], color=c, ls=":", lw=1)
        static = np.ptp(run.lam, axis=0).max() == 0
        axes[0, col].set(title=f"{title}: success probability of each skill")
        axes[1, col].set(title=fr"{title}: weights $\lambda_i$"
                               + (f" (fixed: {', '.join(f'{x:.2g}' for x in run.lam[0])})" if static else ""),
                         xlabel="iteration of the ascent")
        axes[0, col].text(0.98, 0.05, f"all >= 0.9 at iteration {mastered.max()}", ha="right",
                          transform=axes[0, col].transAxes, fontsize=9)
    axes[0, 0].set_ylabel("success probability")
    axes[1, 0].set_ylabel(r"$\lambda_i$")
    axes[0, 0].legend(loc="center right", title="thick: exact; thin: mean of\nthe sampled episodes",
                      title_fontsize=7)
    return finish(fig, out_path)


# ---- Theorem 4.2.1 --------------------------------------------------------------------------

def simulated_r_bar_std(queue_len, tau, rng, n_streams=8, n_updates=3000, burn_in=500):
    """The spread of the real ``DyLam``'s smoothed return on independent unit-variance
    returns: ``n_streams`` streams of ``n_updates`` episodes, one update after each, with a
    range wide enough that only ``r_bar`` matters; the mean over the streams of the standard
    deviation of ``r_bar`` after ``burn_in`` updates."""
    streams = rng.normal(size=(n_streams, n_updates))
    measured = []
    for stream in streams:
        d = DyLam([-100.0], [100.0], queue_len=queue_len, tau=tau)
        r_bars = []
        for g in stream:
            d.add_episode([g])
            d.update()
            if d.r_bar is not None:
                r_bars.append(d.r_bar[0])
        measured.append(np.std(r_bars[burn_in:]))
    return float(np.mean(measured))


def lambda_traces(mdp, pi, settings, seed, n_episodes=450, skip=300):
    """``lambda_1`` of the real ``DyLam`` (ranges [0, 1]) after each of ``n_episodes`` sampled
    episodes of ``pi`` on ``mdp``, for each ``(E, tau)`` of ``settings``, the first ``skip``
    left out: ``{(E, tau): trace}``. All settings see the same episodes."""
    from ..theory import sample_episode_returns
    stream = sample_episode_returns(mdp, pi, np.random.default_rng([seed, 49]), n_episodes)
    traces = {}
    for E, tau in settings:
        d = DyLam([0, 0], [1, 1], queue_len=E, tau=tau)
        trace = []
        for g in stream:
            d.add_episode(g)
            trace.append(d.update()[0])
        traces[E, tau] = np.array(trace[skip:])
    return traces


def plot_gap_study(study, predicted, traces, lam_star_1, out_path=None):
    """Theorem 4.2.1's study: left, the weight traces around lambda*_1; middle and right, the
    measured mean gradient gap (dots) and its prediction (lines) against E and 1/(1 - tau)."""
    fig, axes = _figure((12, 3.6), ncols=3)
    for ((E, tau), trace), c in zip(traces.items(), ("C3", "C1", "C2")):
        axes[0].plot(np.arange(len(trace)), trace, color=c, lw=1, label=fr"E = {E}, $\tau$ = {tau}")
    axes[0].axhline(lam_star_1, color="k", ls="--", label=r"$\lambda^*_1$")
    axes[0].set(xlabel="weight update", ylabel=r"$\lambda_{t,1}$", title="what the weights do (fixed policy)")
    axes[0].legend(fontsize=7, loc="lower left")
    horizon = 1 / (1 - np.array(study.taus))
    for j, tau in enumerate(study.taus):
        axes[1].loglog(study.queue_lens, study.mean_gap[:, j], "o", color=f"C{j}", label=fr"$\tau$ = {tau}")
        axes[1].loglog(study.queue_lens, predicted[:, j], "-", color=f"C{j}", lw=1)
    for e, E in enumerate(study.queue_lens):
        axes[2].loglog(horizon, study.mean_gap[e], "o", color=f"C{e}", label=f"E = {E}")
        axes[2].loglog(horizon, predicted[e], "-", color=f"C{e}", lw=1)
    axes[1].set(xlabel="reward-queue length E", ylabel="mean gradient gap", title="gap vs E (lines: predicted)")
    axes[2].set(xlabel=r"$1/(1-\tau)$", ylabel="mean gradient gap", title=r"gap vs $\tau$ (lines: predicted)")
    for ax in axes[1:]:
        ax.legend(fontsize=7)
        ax.grid(True, which="both", alpha=0.3)
    return finish(fig, out_path)


# ---- the real runs --------------------------------------------------------------------------

def y_in_lunar_runs(arms=("dylam", "tau0"), seeds=(1, 2, 3)):
    """Y's return (a 100-episode mean per row) and weight in the shipped Lunar Lander runs
    ``docs/data/ppo_lunar/<arm>__<seed>``: prints one row per run (its tau, Y's first and
    lowest return and the step of the lowest, how many rows have Y below 0, at how many
    logged steps after the first its weight is above 0); returns ``(lowest Y, those counts)``
    keyed by ``(arm, seed)``."""
    from ..experiments.replay import load_run
    print(f"{'run':9} {'tau':>6} {'first Y':>8} {'lowest Y':>9} {'at step':>8} {'rows with Y < 0':>16} "
          f"{'logged lambda_Y > 0 (after the first)':>38}")
    low_Y, lam_Y_back = {}, {}
    for arm in arms:
        for seed in seeds:
            run = load_run(f"docs/data/ppo_lunar/{arm}__{seed}")
            y_ret, y_lam = run.returns[:, run.index("Y")], run.logged_lam[1:, run.index("Y")]
            low_Y[arm, seed], lam_Y_back[arm, seed] = y_ret.min(), int(np.sum(y_lam > 0))
            print(f"{arm}__{seed:<4} {run.tau:6.3f} {y_ret[0]:8.2f} {y_ret.min():9.2f} "
                  f"{int(run.steps[y_ret.argmin()]):8,} {np.sum(y_ret < 0):16} {lam_Y_back[arm, seed]:38}")
    return low_Y, lam_Y_back


# ---- Algorithms 3 and 4, line by line --------------------------------------------------------


# ---- the agents -----------------------------------------------------------------------------

def soccer_ddpg_run(seed=0, n_iterations=8, max_steps=100):
    """``DDPG`` with ``DyLam`` (the thesis's soccer ranges, E = 10, tau = 0) on the reduced
    soccer environment with ``max_steps``-step episodes, small networks (64, 64), 2 envs,
    100 vector steps per iteration, float64; ``n_iterations`` iterations. Returns
    ``(agent, dylam)``."""
    import gymnasium as gym

    import envs  # noqa: F401  (registers the dylam/ environments)
    from envs.vector import make_vector_env

    from ..core.ddpg import DDPG, DDPGConfig
    ranges = gym.make("dylam/VSSStrat-v0").unwrapped.reward_ranges  # (4, 2): [R_min, R_max]
    small = DDPGConfig(actor_hidden=(64, 64), critic_hidden=(64, 64), batch_size=64, learning_starts=256,
                       buffer_size=20_000, num_envs=2, vector_steps_per_iteration=100, dtype="float64")
    soccer = make_vector_env(lambda: gym.make("dylam/VSSStrat-v0", max_steps=max_steps), small.num_envs, 4)
    dylam = DyLam(ranges[:, 0], ranges[:, 1], queue_len=10, tau=0.0)
    agent = DDPG(soccer, dylam, small, seed=seed)
    for _ in range(n_iterations):
        agent.iterate()
    soccer.close()
    return agent, dylam


def make_lunar_agent(n_components, weighting, config, scalar=False, seed=0):
    """A ``PPO`` agent on ``LANDER`` with ``config``: its ten components, or with
    ``scalar=True`` Gymnasium's scalar reward (``OriginalReward``, one component)."""
    import gymnasium as gym

    import envs  # noqa: F401  (registers the dylam/ environments)
    from envs.vector import make_vector_env
    from envs.wrappers import OriginalReward

    from ..core.ppo import PPO
    make_env = (lambda: OriginalReward(gym.make(LANDER))) if scalar else (lambda: gym.make(LANDER))
    return PPO(make_vector_env(make_env, config.num_envs, n_components), weighting, config, seed=seed,
               total_steps=100_000)


def toy_minibatch(actor, lam, rng, B=32, n_components=10, obs_dim=8):
    """A made-up PPO minibatch for ``actor``: random observations, actions sampled from the
    actor, old log-probabilities near the new ones, random per-component values, advantages
    and returns. Returns ``(mb, mb1)``: ``mb1`` is the same batch for one component, its
    values, advantages and returns composed with ``lam``."""
    from ..core.distributions import Categorical
    obs = rng.normal(size=(B, obs_dim))
    dist = Categorical(actor.forward(obs))
    actions = dist.sample(rng)
    mb = {"obs": obs, "actions": actions, "log_probs": dist.log_prob(actions) - 0.1 * rng.normal(size=B),
          "values": rng.normal(size=(B, n_components)), "advantages": rng.normal(size=(B, n_components))}
    mb["returns"] = mb["values"] + rng.normal(size=(B, n_components))
    composed = {key: mb[key] @ lam[:, None] for key in ("values", "advantages", "returns")}
    return mb, dict(mb, **composed)


@dataclass
class LunarBatch:
    """One rollout of ``lunar_rollout``: what Eq. 4.12 weighs."""

    steps: int  # environment steps so far
    advantages: np.ndarray  # (B, N) each component's GAE advantage at the valid steps
    lam: np.ndarray  # (N,) the weights of Eq. 4.7 for this rollout
    dylam_state: dict  # DyLam's queue and R-bar before this rollout's update (state_dict)
    names: tuple  # the components' names
    ranges: np.ndarray  # (N, 2) their [R_min, R_max]


def lunar_rollout(seed=0, n_rollouts=30):
    """A short PPO + DyLam run on Lunar Lander with the thesis's settings (Table 3's
    ``PPOConfig``, DyLam with E = 10, tau = 0.995): ``n_rollouts`` iterations, then one more
    rollout and Algorithm 4's next steps up to the advantages (DyLam's update, GAE)."""
    import gymnasium as gym

    import envs  # noqa: F401  (registers the dylam/ environments)
    from envs.vector import make_vector_env

    from ..core.buffers import gae
    from ..core.ppo import PPO, PPOConfig
    lander = gym.make(LANDER).unwrapped
    table3 = PPOConfig()  # Table 3: 4 envs x 128 steps per rollout, adv_norm "weighted"
    learner = PPO(make_vector_env(lambda: gym.make(LANDER), table3.num_envs, 10),
                  DyLam(*lander.reward_ranges.T, queue_len=10, tau=0.995), table3, seed=seed,
                  total_steps=1_000_000)
    for _ in range(n_rollouts):
        learner.iterate()
    learner.collect()
    before = learner.weighting.state_dict()
    lam = learner.weighting.update()  # Eqs. 4.5-4.7
    buf = learner.buffer
    adv, _ = gae(buf.rewards, buf.values, buf.terminated, buf.truncated, buf.valid, table3.gamma,
                 table3.gae_lambda)
    learner.envs.close()
    return LunarBatch(learner.global_step, adv[buf.valid], lam, before, tuple(lander.reward_names),
                      np.array(lander.reward_ranges))


def plot_clip_per_sample(clip, out_path=None):
    """One sample's ``L^CLIP`` (Eq. 4.13, ``core.ppo.clipped_surrogate``) against the ratio, for
    ``Rhat = +1`` and ``-1``, with the clip's edges dotted."""
    from ..core.ppo import clipped_surrogate
    log_ratio = np.linspace(-0.6, 0.6, 241)
    fig, ax = _figure((6.5, 3))
    for r_hat, c in ((1.0, "C0"), (-1.0, "C3")):
        per_sample = [-clipped_surrogate(np.array([x]), np.array([0.0]), np.array([r_hat]), clip)[0]
                      for x in log_ratio]
        ax.plot(np.exp(log_ratio), per_sample, color=c, label=fr"$\hat R$ = {r_hat:+.0f}")
    for x in (1 - clip, 1 + clip):
        ax.axvline(x, color="k", ls=":", lw=0.8)
    ax.set(xlabel=r"$\rho_t(\theta)$", ylabel=r"one sample's $L^{CLIP}$",
           title=r"Eq. 4.13: flat beyond $1 \pm \epsilon_{clip}$ in the favoured direction")
    ax.legend()
    return finish(fig, out_path)
