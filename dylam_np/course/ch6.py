"""Chapter 6's demonstrations and figures, so that the notebook's cells read as one idea each:
Chapter 4's closed loop (``theory.dylam_loop.weighted_policy_ascent``) run with other smoothing factors,
other ranges and on Fig. 3's competing components; the first PPO updates of two budgets; a
few episodes of LunarLanderStrat; and the table of every number the chapter quotes from
``docs/results.md`` (``RESULTS_QUOTES``; ``tests/test_ch6_quotes.py`` checks each passage
against that file, so the chapter cannot drift from it).

The drawing functions follow ``dylam_np.figures.curves``: ``out_path=None`` returns the figure, for
``figures.notebook.show``. The equations live in ``weighting`` and ``theory``.
"""
import warnings

import numpy as np

from ..runs.run_plots import new_figure, finish
from ..figures.tables import Table
from ..theory import skills_mdp, weighted_policy_ascent
from ..weighting import DyLam, StaticWeights

#: Chapter 4's loop on the three skills: 400 iterations of Eq. 2.7 ascent with step 3, ten
#: sampled episodes per iteration into the weighting.
LOOP = dict(n_iterations=400, step_size=3.0, n_episodes=10)
#: Fig. 3's competing components: 300 iterations of step 1, from a policy leaning to R_1.
MO = dict(n_iterations=300, step_size=1.0, n_episodes=10)
LUNAR = "dylam/LunarLanderStrat-v0"
SKILL_NAMES = ("easy", "medium", "hard")


def three_skills():
    """``theory.examples.skills_mdp((1, 3, 6))``: an easy, a medium and a hard skill, returns 0 or 1."""
    return skills_mdp((1, 3, 6), n_actions=3, gamma=0.99)


def first_reaching(values, level=0.9):
    """The first iteration at which each column of ``values`` reaches ``level`` (-1: never)."""
    hit = values >= level
    return np.where(hit.any(axis=0), hit.argmax(axis=0), -1)


def dylam_run(mdp, seed=0, r_min=(0, 0, 0), r_max=(1, 1, 1), tau=0.9, **loop):
    """Chapter 4's loop on ``mdp`` with DyLam (E = 10) steering it."""
    weighting = DyLam(np.array(r_min, float), np.array(r_max, float), queue_len=10, tau=tau)
    return weighted_policy_ascent(mdp, weighting, seed=seed, **dict(LOOP, **loop))


# ------------------------------------------------------------------------------ 6.1

def chapter1_iterations(seed=0):
    """Chapter 1's two-skill problem: the iterations until both skills succeed with
    probability 0.9, for the hard skill's static weight 0.9 (the best of Chapter 1's 19),
    0.5 (uniform) and 0.2."""
    two_skills = skills_mdp((1, 5), n_actions=3, gamma=0.99)
    out = {}
    for lam_hard in (0.9, 0.5, 0.2):
        run = weighted_policy_ascent(two_skills, StaticWeights([1 - lam_hard, lam_hard]),
                                     seed=seed, **dict(LOOP, n_iterations=300))
        out[lam_hard] = int(np.all(run.expected_returns >= 0.9, axis=1).argmax())
    return out


def lunar_env():
    """``gym.make(LUNAR)``, without Box2D's import warnings."""
    import gymnasium as gym
    import envs  # noqa: F401  (registers the dylam/ environments)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # Box2D's SWIG types, on import
        return gym.make(LUNAR)


def first_updates(budget, n=2, seed=1):
    """(learning rate, all parameters) after each of the first ``n`` PPO updates of DyLam on
    LunarLanderStrat (the thesis's ranges and Table 3) with this step ``budget``."""
    from envs.vector import make_vector_env

    from ..core.ppo import PPO, PPOConfig

    r = lunar_env().unwrapped.reward_ranges
    vec = make_vector_env(lunar_env, 4, 10)
    agent = PPO(vec, DyLam(r[:, 0], r[:, 1], queue_len=10, tau=0.995), PPOConfig(), seed=seed,
                total_steps=budget)
    out = []
    for _ in range(n):
        agent.iterate()  # sets the learning rate, then learns
        out.append((agent.optimizer.lr, agent.flat_params.copy()))
    vec.close()
    return out


def plot_two_budgets(run_dirs, out_path=None):
    """One seed's Lunar Lander runs under two budgets (Appendix F): the learning rate each used
    (``losses.csv``) and its 100-episode mean return (``metrics.csv``), against the step; the
    dotted line is the return 200 the thesis counts as solved. ``run_dirs``: {label: run dir}."""
    from ..runs.run_dir import load_csv

    fig, axes = new_figure((12, 3.4), ncols=2)
    for k, (label, d) in enumerate(run_dirs.items()):
        losses, metrics = load_csv(f"{d}/losses.csv"), load_csv(f"{d}/metrics.csv")
        axes[0, 0].plot(losses["step"], losses["learning_rate"], color=f"C{k}", lw=1.5, label=label)
        axes[0, 1].plot(metrics["step"], metrics["original_return"], color=f"C{k}", lw=1, label=label)
    axes[0, 1].axhline(200, color="k", ls=":", lw=1)
    axes[0, 0].set(title="learning rate, annealed over each budget", xlabel="step", ylabel="learning rate")
    axes[0, 1].set(title="return (100-episode mean)", xlabel="step")
    for ax in axes[0]:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9)
    return finish(fig, out_path)


def smoothing_study(mdp, taus=(0.0, 0.5, 0.9, 0.99), seed=0, window=20):
    """DyLam's loop with each smoothing factor: per ``tau`` the run, the mean weight jump per
    update ``||lam_t - lam_t-1||_1``, the standard deviation of the actor's loss
    ``-sum_i lam_i J_i`` within ``window``-iteration windows and over the whole run, and the
    iteration at which all skills reach 0.9."""
    out = {}
    for tau in taus:
        run = dylam_run(mdp, seed, tau=tau)
        objective = -(run.lam * run.J[:-1]).sum(axis=1)  # the actor's loss, per iteration
        out[tau] = dict(run=run, jump=np.abs(np.diff(run.lam, axis=0)).sum(axis=1).mean(),
                        window_std=objective.reshape(-1, window).std(axis=1).mean(),
                        run_std=objective.std(),
                        mastered=int(first_reaching(run.expected_returns).max()))
    return out


def smoothing_table(study):
    """``smoothing_study`` as a table, each spread beside its change against ``tau = 0``."""
    base = study[0.0]
    rows = [[tau, f"{s['jump']:.3f}",
             f"{s['window_std']:.4f} ({s['window_std'] / base['window_std'] - 1:+.0%})",
             f"{s['run_std']:.3f} ({s['run_std'] / base['run_std'] - 1:+.0%})", s["mastered"]]
            for tau, s in study.items()]
    return Table(["tau", "mean weight jump per update", "loss std, 20-iteration windows",
                  "loss std, whole run", "all skills >= 0.9 at iteration"], rows)


def plot_smoothing_weights(study, taus=(0.0, 0.9), out_path=None):
    """DyLam's weights in the loop, one panel per smoothing factor."""
    fig, axes = new_figure((12, 3.3), ncols=len(taus))
    for ax, tau in zip(axes[0], taus):
        for i, name in enumerate(SKILL_NAMES):
            ax.plot(study[tau]["run"].lam[:, i], lw=1, label=name)
        ax.set(title=fr"DyLam's weights, E = 10, $\tau$ = {tau}", xlabel="iteration")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel(r"$\lambda_i$")
    axes[0, 0].legend(fontsize=8)
    return finish(fig, out_path)


# ------------------------------------------------------------------------------ 6.3

#: The easy skill's range three ways (Section 6.3): as designed, R_max too low, too high.
EASY_RANGES = {"as designed [0, 1]": [1, 1, 1], "easy's R_max too low [0, 0.5]": [0.5, 1, 1],
               "easy's R_max too high [0, 3]": [3, 1, 1]}


def range_runs(mdp, seed=0):
    """DyLam's loop with each of ``EASY_RANGES`` (R_min 0 for every skill)."""
    return {name: dylam_run(mdp, seed, r_max=r_max) for name, r_max in EASY_RANGES.items()}


def plot_range_runs(runs, out_path=None):
    """Per range (a column): the skills' success probability (top) and weights (bottom)."""
    fig, axes = new_figure((13, 5), ncols=len(runs), nrows=2)
    for col, (name, run) in enumerate(runs.items()):
        for i, skill in enumerate(SKILL_NAMES):
            axes[0, col].plot(run.expected_returns[:, i], label=skill)
            axes[1, col].plot(run.lam[:, i], lw=1, label=skill)
        axes[0, col].set(title=name, ylim=(-0.05, 1.05))
        axes[1, col].set(xlabel="iteration", ylim=(-0.05, 1.05))
    axes[0, 0].set_ylabel("success probability")
    axes[1, 0].set_ylabel(r"$\lambda_i$")
    axes[0, 0].legend(fontsize=8)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    return finish(fig, out_path)


def range_table(runs):
    """Per range: the iterations at which the skills reach 0.9, their final success and
    their mean weights over iterations 200-400."""
    rows = [[name, first_reaching(run.expected_returns), np.round(run.expected_returns[-1], 3),
             np.round(run.lam[200:].mean(axis=0), 2)] for name, run in runs.items()]
    return Table(["easy skill's range", "iteration reaching 0.9 (easy, medium, hard)",
                  "final success", "mean lambda, iterations 200-400"], rows)


def play_lunar(env, policy, seeds):
    """Each episode's component returns, start height and end height: ``policy(obs)`` from
    ``env.reset(seed=s)`` for each of ``seeds``, as three arrays."""
    episodes = []
    for s in seeds:
        obs, _ = env.reset(seed=int(s))
        start, total, done = obs[1], 0.0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(policy(obs))
            total, done = total + r, terminated or truncated
        episodes.append((total, start, obs[1]))
    return [np.array(v) for v in zip(*episodes)]


def random_lunar_episodes(n=20, seed=0):
    """``n`` episodes of uniformly random actions on LunarLanderStrat (reset seeds ``seed``
    to ``seed + n - 1``, the action space seeded with ``seed``): their component returns
    ``G[n, 10]``, start heights, end heights, and the environment's names and ranges."""
    env = lunar_env()
    env.action_space.seed(seed)
    G, start, end = play_lunar(env, lambda obs: env.action_space.sample(), seed + np.arange(n))
    u = env.unwrapped
    env.close()
    return {"G": G, "y_0": start, "y_T": end, "names": list(u.reward_names),
            "ranges": u.reward_ranges}


# ------------------------------------------------------------------------------ 6.4

def lean_to_r1():
    """Fig. 3's MDP's policy parameters that lean towards R_1 (success about 0.58)."""
    theta = np.zeros((4, 2))
    theta[:, 0] = 1.0
    return theta


def competing_runs(mdp, statics=(0.3, 0.4, 0.5, 0.6), seeds=(0, 1, 2)):
    """Fig. 3's competing components from ``lean_to_r1``: static weights ``(l1, 1 - l1)``,
    DyLam (ranges [0, 1], tau 0.9) with each seed, and then, from DyLam's first policy,
    100 iterations of the weights (0, 1): an R_2 specialist."""
    theta0 = lean_to_r1()
    static = {l1: weighted_policy_ascent(mdp, StaticWeights([l1, 1 - l1]), seed=0, theta=theta0,
                                         **MO) for l1 in statics}
    dylam = [weighted_policy_ascent(mdp, DyLam([0, 0], [1, 1], queue_len=10, tau=0.9), seed=s,
                                    theta=theta0, **MO) for s in seeds]
    specialist = weighted_policy_ascent(mdp, StaticWeights([0.0, 1.0]), seed=0,
                                        theta=dylam[0].theta[-1], **dict(MO, n_iterations=100))
    return {"static": static, "dylam": dylam, "specialist": specialist}


def plot_competing(runs, out_path=None):
    """E[G^1] of each static weighting (dashed), of DyLam's seeds (black) and of the
    specialist that continues from DyLam's first seed."""
    fig, axes = new_figure((8, 3.4))
    ax = axes[0, 0]
    it = np.arange(MO["n_iterations"] + 1)
    for k, (l1, run) in enumerate(runs["static"].items()):
        ax.plot(it, run.expected_returns[:, 0], color=f"C{k}", lw=1, ls="--",
                label=fr"static $\lambda$ = ({l1}, {1 - l1:.1f})")
    for s, run in enumerate(runs["dylam"]):
        ax.plot(it, run.expected_returns[:, 0], color="k", lw=1.5, alpha=0.5 + 0.25 * (s == 0),
                label=f"DyLam ({len(runs['dylam'])} seeds)" if s == 0 else None)
    ax.plot(it[-1] + np.arange(101), runs["specialist"].expected_returns[:, 0], color="C4", lw=2,
            label=r"then $\lambda$ = (0, 1): an $R_2$ specialist")
    ax.set(xlabel="iteration", ylabel=r"$E[G^1]$  (and $E[G^2] = 1 - E[G^1]$)",
           title="Fig. 3's competing components: static weights pick a corner, DyLam holds "
                 "the balance")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1, 0.5))
    ax.grid(alpha=0.3)
    return finish(fig, out_path)


def static_path(mdp, l1, n_iterations=MO["n_iterations"], seed=0):
    """E[G^1] along the static weighting ``(l1, 1 - l1)`` from ``lean_to_r1`` (the path does
    not depend on the seed: static weights ignore the sampled episodes)."""
    return weighted_policy_ascent(mdp, StaticWeights([l1, 1 - l1]), seed=seed,
                                  theta=lean_to_r1(),
                                  **dict(MO, n_iterations=n_iterations)).expected_returns[:, 0]


def weight_ending_at_half(mdp, lo=0.49, hi=0.50, steps=14):
    """The static ``lambda_1`` in ``[lo, hi]`` whose path ends at E[G^1] = 0.5 after 300
    iterations, by bisection (the end moves continuously with ``lambda_1``)."""
    for _ in range(steps):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if static_path(mdp, mid)[-1] < 0.5 else (lo, mid)
    return (lo + hi) / 2


# ------------------------------------------------------------------------------ the quotes

#: What this chapter quotes from docs/results.md: ``(what, the value as the chapter reads it,
#: the passages of docs/results.md it comes from)``. tests/test_ch6_quotes.py checks that each
#: passage is in that file (whitespace aside) and every number of the value in a passage.
RESULTS_QUOTES = [
    ("Lunar Lander, PPO, 1M steps, 3 seeds: DyLam's 100-episode mean reaches 200",
     "in 2 of 3 seeds, at about 450k steps; seed 1 stays below 70; plain PPO in none "
     "(best seed's peak 77)",
     ["in 2 of 3 seeds (at about 450k steps), plain PPO in none (its best seed peaks at 77). "
      "Seed 1 is a failure of DyLam: its return stays below 70"]),
    ("... seeds 2 and 3: first step at 200, peak, final return, landing rate",
     "463,490, 239.9, 230.2, 0.87 and 446,481, 236.3, 220.7, 0.87",
     ["dylam 2 463,490 239.9 230.2 0.87", "dylam 3 446,481 236.3 220.7 0.87"]),
    ("Lunar Lander, lunar-thesis, 2M steps, 3 seeds",
     "3 of 3 seeds reach 200, seed 1 at 747,093 steps (the median too); final 100-episode "
     "means 167 to 173",
     ["LunarLanderStrat, PPO (lunar-thesis), 2,000,000 steps per run",
      "dylam 1 747,093 217.6 173.2 0.69",
      "dylam med 747,093 220.6 173.2 0.68 reached 200 in 3/3 seeds",
      "(final 100-episode means 167 to 173)"]),
    ("Robot soccer, DDPG, 1M steps, 3 seeds: goal score",
     "DyLam 0.983 +- 0.003, Balanced 0.980 +- 0.000",
     ["DyLam goal score 0.983 +- 0.003", "Balanced goal score 0.980 +- 0.000"]),
    ("... first step at a goal score of 0.5",
     "DyLam 223,398, 232,958 and 292,873; Balanced 308,522, 312,289 and 243,786",
     ["first reaches 0.5 at 223,398, 232,958 and 292,873 steps for DyLam and at 308,522, "
      "312,289 and 243,786 for Balanced"]),
    ("Table 1's grid, 2 seeds x 300k steps: goal score",
     "DyLam 0.68 +- 0.01, ahead of every static vector, which range from Ball_null's +0.060 "
     "to Ball_double's +0.605",
     ["### Table 1's grid search (Figs. 8-14), 2 seeds x 300k steps",
      "**DyLam** (Figs. 13, 14): 0.68 +- 0.01, ahead of every static vector",
      "Ball_null 2/2 934 +0.060", "Ball_double 2/2 924 +0.605"]),
    ("Fig. 18, Table 2's tau, from every iteration: change in the policy loss's std",
     "-68% in 50-iteration windows, -16% over the whole run",
     ["its standard deviation by -68% (50-iteration windows",
      "its standard deviation by -16% (whole run"]),
    ("Fig. 18, the rescaled tau, from every iteration: change in the policy loss's std",
     "-65% in 50-iteration windows, +0% over the whole run",
     ["against DyLam_tau0: variance +1%, standard deviation +0% (whole run)",
      "against DyLam_tau0: variance -88%, standard deviation -65% (50-iteration windows)"]),
    ("Robot soccer, 3 against 3 (the thesis's setting), DDPG, 2M steps, 3 seeds: goal score",
     "DyLam 0.21, Balanced 0.41 (the mean of the 3 seeds; exact Mann-Whitney p = 0.40, where "
     "three seeds a side can give no less than 0.10); "
     "per seed DyLam 0.07, 0.16 and 0.40 against Balanced's 0.56, 0.30 and 0.37",
     ["Balanced 3 0.41 (mean of 3)", "DyLam 3 0.21 (mean of 3)",
      "the exact two-sided Mann-Whitney p of the goal scores is 0.40, and three seeds a side can "
      "give no less than 0.10",
      "Per seed, DyLam ends at 0.07, 0.16 and 0.40 against Balanced's 0.56, 0.30 and 0.37"]),
    ("Fig. 14, soccer: when Goal's weight is 0",
     "at 39-47% of the updates, once nearly every episode ends in a goal",
     ["once nearly every episode ends in a goal, Goal (0 at 39-47%"]),
    ("Fig. 16, Lunar Lander, seed 1: when lambda_Y is 0",
     "at 1959 of 1961 updates",
     ["is 0 at 1959 of seed 1's 1961 updates"]),
]


def results_table():
    """``RESULTS_QUOTES`` as a readable table: what, and what docs/results.md says."""
    return Table(["result (docs/results.md)", "value"],
                 [[what, value] for what, value, _ in RESULTS_QUOTES])
