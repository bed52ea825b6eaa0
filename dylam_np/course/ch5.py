"""Chapter 5's figures, tables and small computations, so that the notebook's cells read as
one idea each: the environments' components and frames, Tables 2 and 3 beside the code, the
two small training runs drawn from their CSV files, and the numbers the result sections read
off the shipped run summaries (``docs/data``).

The drawing functions follow ``dylam_np.figures.curves``: ``out_path=None`` returns the figure, so the
notebook shows them with ``figures.notebook.show`` (which refuses an empty panel). Nothing
here implements an equation: the environments, ``weighting``, ``experiments`` and
``thesis_figures`` do, and these helpers call them.
"""
import json
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np


from ..experiments import arms
from ..figures.notebook import drawn
from ..runs.run_plots import new_figure, finish
from ..runs.smoothing import running_mean
from ..runs.run_dir import load_csv
from ..experiments.measures import summary_window_std

#: The shipped run summaries (``docs/data/README.md``).
DATA = Path(__file__).resolve().parents[2] / "docs" / "data"

# ------------------------------------------------------------------------------ 5.1 environments


def components_table(env):
    """A Markdown table of an environment's reward components and the ranges DyLam uses."""
    u = env.unwrapped
    rows = [f"| {i} | {name} | [{lo:g}, {hi:g}] |"
            for i, (name, (lo, hi)) in enumerate(zip(u.reward_names, u.reward_ranges), start=1)]
    return ("| # | component | DyLam range $[R_{min}, R_{max}]$ (Eq. 4.6) |\n|---|---|---|\n"
            + "\n".join(rows))


def play_random_episode(env, seed):
    """One episode of uniformly random actions from ``env.reset(seed=seed)``: its
    observations ``obs[T + 1]`` (the first is the reset's), ``actions[T]``, the reward
    vectors ``rewards[T, N]``, Gymnasium's own return (``info["original_reward"]`` summed),
    whether it ended by termination and whether it landed."""
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    observations, actions, rewards, original, done = [obs], [], [], 0.0, False
    while not done:
        actions.append(int(env.action_space.sample()))
        obs, r, terminated, truncated, info = env.step(actions[-1])
        observations.append(obs)
        rewards.append(r)
        original += info["original_reward"]
        done = terminated or truncated
    return {"obs": np.array(observations, dtype=np.float64), "actions": np.array(actions),
            "rewards": np.array(rewards), "original": original, "terminated": terminated,
            "landed": bool(info["landed"])}


def attacker_episode(env, seed, frame_at=40):
    """One VSSStrat episode of the scripted attacker (``envs.vss_strat.attacker_action``)
    from ``env.reset(seed=seed)``: the frames at the reset and after ``frame_at`` steps
    (``render_mode="rgb_array"``), the episode's length, its goal flag and its returns."""
    from envs.vss_strat import attacker_action

    env.reset(seed=seed)
    frames, G, t, done = [env.render()], 0.0, 0, False
    while not done:
        u = env.unwrapped
        _, r, terminated, truncated, info = env.step(attacker_action(u.robot_pose,
                                                                     u.ball_position))
        G, t, done = G + r, t + 1, terminated or truncated
        if t == frame_at:
            frames.append(env.render())
    return {"frames": frames, "length": t, "goal": info["goal"],
            "returns": dict(zip(env.unwrapped.reward_names, np.asarray(G, dtype=float)))}


def plot_frames(frames, titles, out_path=None):
    """Rendered frames side by side, each with its title."""
    fig, axes = new_figure((4.5 * len(frames), 3.6), ncols=len(frames))
    for ax, frame, title in zip(axes[0], frames, titles):
        ax.imshow(frame)
        ax.set_title(title)
        ax.axis("off")
    return finish(fig, out_path)


# ------------------------------------------------------------------------------ Tables 2 and 3

#: Table 2 of the thesis (DDPG on rSoccer): (its row, the printed value, the key in
#: ``DDPGConfig``; "keep" is the share the target network keeps, 1 - soft_update_rate).
TABLE_2 = [
    ("Actor units (hidden)", "256x256x512x512x256", "actor_hidden"),
    ("Critic units (hidden)", "512x512x1024x512x512", "critic_hidden"),
    ("Actor alpha", 0.0001, "actor_lr"), ("Critic alpha", 0.0001, "critic_lr"),
    ("DDPG soft update (kept by the target)", 0.995, "keep"),
    ("Noise sigma initial", 0.8, "sigma_init"), ("Noise sigma decay", 0.99, "sigma_decay"),
    ("Noise sigma min", 0.15, "sigma_min"), ("Noise sigma update steps", 3000, "sigma_decay_every"),
    ("Noise mu", 0.0, "noise_mu"), ("Noise theta", 0.15, "noise_theta"), ("gamma", 0.95, "gamma"),
    ("Replay size", 5_000_000, "buffer_size"), ("Init training", 100_000, "learning_starts"),
    ("Batch size", 256, "batch_size"), ("Concurrent environments", 4, "num_envs"),
    ("Steps per policy update", 20, "env_steps_per_update"),
]


def _table2_value(cfg, key):
    if key == "keep":
        return round(1 - cfg["soft_update_rate"], 6)
    v = cfg[key]
    return "x".join(map(str, v)) if isinstance(v, (tuple, list)) else v


def table2_rows():
    """Table 2's rows: ``(row, thesis, table2_preset(), the soccer preset)``, DyLam's two
    settings last (from the ``soccer-table2`` and ``soccer`` presets)."""
    from ..runs.presets import PRESETS
    from ..core.ddpg import DDPGConfig
    from ..core.hyperparams import table2_preset

    t2 = asdict(table2_preset())
    soccer = PRESETS["soccer"]
    ours = asdict(DDPGConfig(**soccer["algo_config"]))
    rows = [(label, thesis, _table2_value(t2, key), _table2_value(ours, key))
            for label, thesis, key in TABLE_2]
    dylam_t2 = PRESETS["soccer-table2"]
    return rows + [("DyLam reward buffer length", 10, dylam_t2["queue_len"], soccer["queue_len"]),
                   ("DyLam soft update (tau)", 0.99999, dylam_t2["tau"], soccer["tau"])]


def table3_rows():
    """Table 3's rows: ``(row, thesis, PPOConfig() or the lunar-thesis preset)``."""
    from ..runs.presets import PRESETS
    from ..core.ppo import PPOConfig

    t3, preset = asdict(PPOConfig()), PRESETS["lunar-thesis"]
    return [("Actor / critic units (hidden)", "64x64", "x".join(map(str, t3["hidden"]))),
            ("Actor / critic alpha", 0.00025, t3["learning_rate"]),
            ("GAE lambda", 0.95, t3["gae_lambda"]), ("Clipping coefficient", 0.2, t3["clip_coef"]),
            ("Entropy coefficient", 0.01, t3["ent_coef"]),
            ("Value function coefficient", 0.5, t3["vf_coef"]),
            ("Maximum gradient norm", 0.5, t3["max_grad_norm"]), ("gamma", 0.99, t3["gamma"]),
            ("DyLam reward buffer length", 10, preset["queue_len"]),
            ("DyLam soft update (tau)", 0.995, preset["tau"]),
            ("Concurrent environments", 4, t3["num_envs"]),
            ("Steps per policy update", 128, t3["num_steps"]),
            ("Number of minibatches", 4, t3["num_minibatches"]),
            ("Minibatch size", 128, t3["num_envs"] * t3["num_steps"] // t3["num_minibatches"]),
            ("Update epochs", 4, t3["update_epochs"])]


def print_table(title, header, rows, widths):
    """Rows of values in columns: the first left-aligned to 40 characters, the others
    right-aligned to ``widths``."""
    print(f"{title:40} " + " ".join(f"{h:>{w}}" for h, w in zip(header, widths)))
    for label, *values in rows:
        print(f"{label:40} " + " ".join(f"{v!s:>{w}}" for v, w in zip(values, widths)))


# ------------------------------------------------------------------------------ the small runs

def read_weights(run_dir):
    """A run's ``weights.csv``: the components' names, the steps and ``lam[steps, N]``."""
    weights = load_csv(os.path.join(run_dir, "weights.csv"))
    names = [k[len("lambda_"):] for k in weights if k.startswith("lambda_")]
    return names, weights["step"], np.stack([weights[f"lambda_{n}"] for n in names], axis=1)


def _weights_panel(ax, run_dir, legend):
    names, steps, lam = read_weights(run_dir)
    for i, n in enumerate(names):
        ax.plot(steps, lam[:, i], label=n, color=f"C{i}")
    ax.set(xlabel="environment steps", ylabel=r"$\lambda_i$", title="DyLam weights (weights.csv)")
    ax.legend(**legend)


def plot_lunar_run(run_dir, out_path=None):
    """A short PPO + DyLam run: its weights (left) and Gymnasium's return of every episode
    with the mean of the last 20 (right), from its CSV files."""
    fig, axes = new_figure((10, 3.2), ncols=2)
    (ax1, ax2) = axes[0]
    _weights_panel(ax1, run_dir, dict(fontsize=7, ncol=2))
    metrics = load_csv(os.path.join(run_dir, "metrics.csv"))
    ax2.plot(metrics["step"], metrics["original_return"], ".", ms=3, alpha=0.4, label="episode")
    ax2.plot(metrics["step"], running_mean(metrics["original_return"], 20),
             label="mean of last 20")
    ax2.set(xlabel="environment steps", ylabel="Gymnasium return", title="return (metrics.csv)")
    ax2.legend(fontsize=8)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    return finish(fig, out_path)


def plot_soccer_run(run_dir, out_path=None):
    """A short DDPG + DyLam run, from its CSV files, on three axes: its weights (left; the
    components that share a weight are drawn with different dashes so that none hides the
    others), the critic's loss (middle) and the exploration noise's sigma (right)."""
    fig, axes = new_figure((12, 3.2), ncols=3)
    (ax1, ax2, ax3) = axes[0]
    names, steps, lam = read_weights(run_dir)
    for i, n in enumerate(names):
        ax1.plot(steps, lam[:, i], label=n, color=f"C{i}", ls=("-", "--", ":", "-.")[i % 4],
                 lw=2.5 - 0.5 * (i % 4))
    ax1.set(xlabel="environment steps", ylabel=r"$\lambda_i$", title="DyLam weights (weights.csv)")
    ax1.legend(fontsize=8)
    losses = load_csv(os.path.join(run_dir, "losses.csv"))
    ax2.plot(losses["step"], losses["critic_loss"], label="critic loss (Eq. 4.10)", color="C4")
    ax2.set(xlabel="environment steps", ylabel="critic loss", title="critic loss, Eq. 4.10 (losses.csv)")
    ax3.plot(losses["step"], losses["sigma"], label=r"OU $\sigma$", color="C5")
    ax3.set(xlabel="environment steps", ylabel=r"$\sigma$", title=r"exploration noise's $\sigma$ (losses.csv)")
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    return finish(fig, out_path)


# ------------------------------------------------------------------------------ 5.2 the results

def mean_se(x):
    """The mean of ``x`` and its standard error (``ddof=1``)."""
    x = np.asarray(x, dtype=float)
    return x.mean(), x.std(ddof=1) / np.sqrt(len(x))


def below(fig, lower, upper):
    """The share of the steps where both curves of ``fig``'s first axes are drawn at which
    curve ``lower`` lies below ``upper``, and how many such steps there are."""
    curves = drawn(fig)
    a, b = curves[lower][1], curves[upper][1]
    both = np.isfinite(a) & np.isfinite(b)
    return float(np.mean(a[both] < b[both])), int(both.sum())


def window_std(dirs, column):
    """Each run's policy-loss standard deviation in 50-iteration windows
    (``experiments.measures.summary_window_std``: the root of the mean, over its summary steps, of
    the shipped rolling variance)."""
    return np.array([summary_window_std([d], column) for d in dirs])


def smoothing_change(smoothed, base):
    """How much smoothing changes the window standard deviation: the root of the ratio of
    the two arms' mean variances, minus 1 (``window_std`` of each arm's runs)."""
    return float(np.sqrt(np.mean(np.square(smoothed)) / np.mean(np.square(base))) - 1)


def fig18_change(column="actor_loss_rolling_std"):
    """Fig. 18b's numbers from the shipped summaries: per arm (tau = 0, Table 2's tau, the
    rescaled tau) its runs' ``window_std`` and the change against tau = 0
    (``smoothing_change``). Chapter 6 quotes these."""
    groups = {"tau = 0": ("soccer_grid", "DyLam"),
              "tau = 0.99999 (Table 2)": ("soccer_tau", "DyLam_smooth"),
              "tau = 0.9999455 (rescaled)": ("soccer_tau", "DyLam_smooth_scaled")}
    ws = {label: window_std([DATA / group / f"{name}__{seed}" for seed in (1, 2)], column)
          for label, (group, name) in groups.items()}
    return {label: (w, smoothing_change(w, ws["tau = 0"])) for label, w in ws.items()}


def phase_weights(weights, names, lo, hi):
    """The mean weight of each component between two fractions of a run (``weights.csv``)."""
    n = len(weights["step"])
    return np.array([weights[f"lambda_{c}"][int(lo * n):int(hi * n)].mean() for c in names])


def mean_at(dirs, step, column="original_return"):
    """The mean over seeds of a ``metrics.csv`` column at ``step``, a number or an array of
    steps (each run interpolated there)."""
    return np.mean([np.interp(step, m["step"], m[column])
                    for m in (load_csv(os.path.join(d, "metrics.csv")) for d in dirs)], axis=0)


def lowest_entropy(dirs, until=500_000):
    """Each run's lowest policy entropy (``losses.csv``: the mean between summary steps) in
    its first ``until`` steps. A uniform choice of Lunar Lander's 4 actions has ln 4 = 1.39."""
    out = []
    for d in dirs:
        losses = load_csv(os.path.join(d, "losses.csv"))
        out.append(float(np.nanmin(losses["entropy"][losses["step"] <= until])))
    return np.array(out)


def facts_first_reach(dirs, target=200):
    """Each run's first step at which its 100-episode mean reaches ``target``, from every
    episode (``facts.json``, ``run_summary --target``); None where it never does."""
    return [json.load(open(os.path.join(d, "facts.json")))["first_reach"][f"{target:g}"]
            for d in dirs]


def median_step(firsts):
    """The median of first-reach steps, a run that never reaches counting as infinitely
    late (so the median is inf when fewer than half reach)."""
    return float(np.median([np.inf if f is None else f for f in firsts]))


def first_at_least(dirs, column, level, start=0):
    """Each run's first summary step from ``start`` on at which ``column`` is ``>= level``."""
    out = []
    for d in dirs:
        m = load_csv(os.path.join(d, "metrics.csv"))
        out.append(int(m["step"][np.flatnonzero((m[column] >= level) & (m["step"] >= start))[0]]))
    return out


def tau_rescaling_rows():
    """Fig. 18's arithmetic with the code's numbers: ``(run, weight updates, tau)`` for the
    thesis's soccer runs and the 300k-step ablation, with Table 2's tau and the rescaled one."""
    from ..runs.presets import preset_algo_config

    thesis = arms.gradient_steps(**arms.THESIS_SOCCER_RUN)
    ours = arms.gradient_steps(arms.ABLATION_STEPS, **preset_algo_config("soccer"))
    return [("thesis: ~8M steps, Table 2's tau", thesis, arms.SMOOTH_TAU),
            ("here: 300k steps, Table 2's tau", ours, arms.SMOOTH_TAU),
            ("here: 300k steps, rescaled tau", ours, arms.SMOOTH_TAU_SCALED)]


def print_tau_rescaling(rows):
    """Each row's time constant ``1 / (1 - tau)``, its share of the run and what the
    smoothed return keeps of its first value at the end (``tau`` to the run's updates)."""
    print(f"{'run':34} {'weight updates':>14} {'tau':>10} {'1/(1-tau)':>10} "
          f"{'share of the run':>17} {'Rbar keeps of its first value':>30}")
    for label, updates, tau in rows:
        print(f"{label:34} {updates:14,} {tau:10.7f} {1 / (1 - tau):10,.0f} "
              f"{1 / (1 - tau) / updates:17.1%} {tau ** updates:30.1%}")


def arm_weights(dirs, components):
    """``lam[seed, step, N]`` of an arm's shipped ``weights.csv``."""
    return np.array([np.stack([w[f"lambda_{c}"] for c in components], axis=1)
                     for w in (load_csv(os.path.join(d, "weights.csv")) for d in dirs)])


def weights_moved(lam):
    """The mean, over the seeds and the steps between summary points, of
    ``sum_i |change of lambda_i|`` (``lam[seed, step, N]``)."""
    return float(np.abs(np.diff(lam, axis=1)).sum(axis=2).mean())


# ------------------------------------------------------------------------------ 3 against 3

def grid_finals(group, names, seeds):
    """Per experiment of a Table 1 grid (``docs/data/<group>/<name>__<seed>``, or ``group``
    itself if it is an absolute path): each seed's final goal score and Move return (the last
    100-episode means), ``{name: (goal, move)}``."""
    finals = {}
    for name in names:
        last = [load_csv(os.path.join(DATA, group, f"{name}__{s}", "metrics.csv")) for s in seeds]
        finals[name] = (np.array([m["goal"][-1] for m in last]),
                        np.array([m["return_Move"][-1] for m in last]))
    return finals


def plot_grid_beside(settings, out_path=None):
    """Table 1's grid in several settings side by side: for each experiment, one bar per
    setting of the mean final goal score (left) and Move return (right) over the seeds, the
    standard error as the error bar. ``settings`` maps a label to ``grid_finals``' dict."""
    labels = list(settings)
    names = list(settings[labels[0]])
    fig, axes = new_figure((11, 0.32 * len(names) + 1.6), ncols=2)
    y = np.arange(len(names))[::-1]
    height = 0.8 / len(labels)
    for ax, k, title in zip(axes[0], (0, 1), ("goal score", "Move return")):
        for j, label in enumerate(labels):
            values = [settings[label][n][k] for n in names]
            mean = [v.mean() for v in values]
            se = [v.std(ddof=1) / np.sqrt(len(v)) for v in values]
            ax.barh(y + (len(labels) - 1 - 2 * j) * height / 2, mean, height, xerr=se,
                    color=f"C{j}", label=label, capsize=2)
        ax.axvline(0, color="black", lw=0.8)
        ax.set_yticks(y, names)
        ax.set(xlabel=f"{title} at 300k steps (mean of the last 100 episodes)",
               title=f"Table 1's grid: {title} (mean +- s.e.)")
        ax.grid(alpha=0.3, axis="x")
    axes[0][1].legend(fontsize=8, loc="lower left")
    return finish(fig, out_path)


def order(a, b):
    """How two arms' seeds order: ``"above"`` if every run of ``a`` ends above every run of
    ``b``, ``"below"`` if every one ends below, else ``"overlap"``. With two seeds each, two
    equally good arms are ordered one way or the other by chance once in three."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.min() > b.max():
        return "above"
    if a.max() < b.min():
        return "below"
    return "overlap"
