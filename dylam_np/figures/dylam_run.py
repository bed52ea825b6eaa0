"""DyLam's weights on a run beside the returns that move them, and each component's pull on the
policy: ``plot_dylam_run`` (one run's Eq. 4.6 inputs and outputs over time), ``dylam_ranges``
(its ranges, from ``config.json``) and ``advantage_shares`` (``lambda_i * std(A_i)`` as a share of
``Rhat``, what a weight buys under each advantage normalisation)."""
import numpy as np

from ..experiments.replay import dylam_ranges
from ..runs.run_dir import METRICS, WEIGHTS, is_summary, read_config, read_table
from ..runs.run_plots import finish, new_figure
from ..runs.smoothing import running_mean


def plot_dylam_run(run_dir, out_path=None, window=100, lambda_window=10, title=None, start=None):
    """DyLam at work on a logged run, in the three panels Chapter 4 draws for a toy stream
    (the thesis's Figs. 14 and 16 with what moves the weights beside them):

    1. each component's episode return (a run's running mean over ``window`` episodes; a
       summary's rows, already a 100-episode mean, as they are) with its ``R_max`` dotted
       in the same colour;
    2. ``zeta`` of that return, Eq. 4.6 (``weighting.inverse_score``): 0 at or above
       ``R_max``, 1 at or below ``R_min``. DyLam applied Eq. 4.6 to the mean of its last E
       episodes, smoothed by Eq. 4.5, so this is Eq. 4.6 of another average than the one
       the run used (``experiments.replay.recompute`` redoes the run's own);
    3. each ``lambda_i`` the run used (its ``weights.csv``), Eq. 4.7: thin, the value at
       each logged step; thick, its running mean over ``lambda_window`` of them (without
       smoothing, tau = 0, the weights follow the last E episodes and jump).

    One line per component in the first two panels (and a dotted ``R_max`` per component
    in the first), two per component in the third. With ``start`` (a step, e.g.
    ``full_window_step(...)``) every panel leaves out what was logged before it: the returns
    (and their ``zeta``) where a running mean holds fewer than ``window`` episodes, and the
    weights of those steps (each running mean is still taken over everything logged). The
    three panels share one x range, from the first step drawn in any of them to the last,
    so a step is at the same place in each. ``ValueError`` unless ``run_dir`` is a DyLam run
    with ranges set by hand. The path, or the figure (``finish``).
    """
    from ..weighting import inverse_score
    config = read_config(run_dir)
    r_min, r_max = dylam_ranges(config, repr(run_dir))
    names = config["reward_names"]
    metrics = read_table(run_dir, METRICS, config=config)
    weights = read_table(run_dir, WEIGHTS, config=config)
    w = 1 if is_summary(config) else window
    fig, axes = new_figure((13, 3.4), 3)
    first = start if start is not None else -np.inf
    shown, shown_w = metrics["step"] >= first, weights["step"] >= first
    for i, name in enumerate(names):
        color = f"C{i % 10}"
        ret = running_mean(metrics[f"return_{name}"], w)[shown]
        axes[0, 0].plot(metrics["step"][shown], ret, color=color, lw=1.2, label=name)
        axes[0, 0].axhline(r_max[i], color=color, ls=":", lw=1)
        axes[0, 1].plot(metrics["step"][shown], inverse_score(ret, r_min[i], r_max[i]),
                        color=color, lw=1.2, label=name)
        lam = weights[f"lambda_{name}"]
        axes[0, 2].plot(weights["step"][shown_w], lam[shown_w], color=color, lw=0.6, alpha=0.35)
        axes[0, 2].plot(weights["step"][shown_w], running_mean(lam, lambda_window)[shown_w],
                        color=color, lw=1.5, label=name)
    mean_of = "a 100-episode mean" if w == 1 else f"mean of last {w}"
    axes[0, 0].set_title(f"return ({mean_of}); dotted: its $R_{{max}}$", fontsize=9)
    axes[0, 1].set_title(r"Eq. 4.6: $\zeta$ of that return", fontsize=9)
    axes[0, 2].set_title(r"Eq. 4.7: the $\lambda$ the run used" + (
        f" (thick: mean of {lambda_window})" if lambda_window > 1 else ""), fontsize=9)
    axes[0, 1].set_ylim(-0.05, 1.05)
    drawn = np.concatenate([metrics["step"][shown], weights["step"][shown_w]])
    for ax in axes[0]:
        if drawn.size and drawn.max() > drawn.min():  # one x range for the three panels
            ax.set_xlim(drawn.min(), drawn.max())
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    axes[0, 2].legend(fontsize=7, ncol=1 if len(names) <= 5 else 2, loc="upper left",
                      bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if title:
        fig.suptitle(title, fontsize=10)
    return finish(fig, out_path)


def advantage_shares(advantages, lam, adv_norm="weighted"):
    """Each component's share of the advantage PPO trains on, ``Rhat`` of Eq. 4.12 as
    ``core.ppo.weighted_advantage(advantages, lam, adv_norm)`` computes it.

    ``Rhat`` is an affine function of the standardised advantages ``z_i = (A_i - mean) /
    std``: ``Rhat = c_0 + sum_i c_i z_i``. The share of component i is ``|c_i| / sum_j
    |c_j|``, how much one standard deviation of its advantage moves ``Rhat`` relative to the
    others, the coefficients found by least squares (exact, up to round-off, for a batch
    whose ``z_i`` are not collinear). With ``Rhat`` standardised as a whole ("weighted", as
    scalar PPO does) ``c_i`` is proportional to ``lambda_i * std(A_i)``; with each ``A_i``
    standardised first ("component") to ``lambda_i``. A component whose advantage does not
    vary in the batch has share 0. ``advantages[B, N]``, ``lam[N]``; returns ``[N]``."""
    from ..core.ppo import weighted_advantage
    a = np.asarray(advantages, dtype=np.float64)
    rhat = weighted_advantage(a, np.asarray(lam, dtype=np.float64), adv_norm)
    std = a.std(axis=0)
    varies = std > 1e-12 * max(1.0, float(np.abs(a).max()))
    z = (a[:, varies] - a[:, varies].mean(axis=0)) / std[varies]
    coef = np.linalg.lstsq(np.column_stack([z, np.ones(len(a))]), rhat, rcond=None)[0][:-1]
    shares = np.zeros(a.shape[1])
    shares[varies] = np.abs(coef)
    total = shares.sum()
    return shares / total if total > 0 else shares
