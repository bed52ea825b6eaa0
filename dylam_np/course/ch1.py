"""Chapter 1's demonstration: weights chosen by hand against DyLam's, on two skills.

The problem is ``theory.examples.skills_mdp(lengths=(1, 5), n_actions=3, gamma=0.99)``: an easy skill
(one right decision out of three) and a hard one (five right decisions in a row), each paying
1 on its own reward component. The learner is ``theory.dylam_loop.weighted_policy_ascent``: exact
policy-gradient ascent on the weighted reward, in the order of Algorithm 4 (play
``n_episodes`` episodes, hand their returns to the weighting, take one gradient step).

This module runs the chapter's sweeps (cached, so that the notebook and its answers share one
computation; callers must not change what they get), scores them, takes DyLam's weights apart
and draws the chapter's figures. The equations are ``dylam_np.weighting``'s (Eqs. 4.5-4.7);
nothing here re-implements them.

======================  ==================================================================
``successes``           ``(K + 1, N)`` each skill's success probability before iteration k
                        (``AscentHistory.expected_returns``: a skill's return is 0 or 1)
``run.lam``             ``(K, N)`` the weights iteration k's gradient step used
``run.sampled_returns`` ``(K, E, N)`` the ``E`` episodes iteration k handed to DyLam
``zeta``                ``(K, N)`` the inverse scores behind ``run.lam`` (Eq. 4.6)
======================  ==================================================================
"""
import os
from functools import lru_cache

import numpy as np

from ..runs.run_plots import finish
from ..runs.run_dir import load_csv
from ..theory import skills_mdp, weighted_policy_ascent
from ..weighting import DyLam, StaticWeights, inverse_score, smooth_returns

#: The chapter's problem: a skill of one decision, a skill of five; three actions; gamma.
LENGTHS, N_ACTIONS, GAMMA = (1, 5), 3, 0.99
#: One training run: 300 iterations, each 10 episodes and one gradient step of size 3.
RUN = dict(n_iterations=300, step_size=3.0, n_episodes=10)
#: The 19 hand-chosen weights of the hard skill, 0.05 to 0.95 (lambda_easy = 1 - lambda_hard).
HAND_GRID = tuple(float(x) for x in np.round(np.arange(0.05, 0.96, 0.05), 2))
#: DyLam's own settings in the chapter: the queue holds one iteration's 10 episodes.
QUEUE_LEN, TAU = 10, 0.9
#: The success level at which a skill counts as mastered.
LEVEL = 0.9


def two_skills(lengths=LENGTHS):
    """The chapter's MDP (``theory.examples.skills_mdp``), with skills of the given lengths."""
    return skills_mdp(lengths=tuple(lengths), n_actions=N_ACTIONS, gamma=GAMMA)


def first_both_mastered(successes, level=LEVEL):
    """The chapter's score: the first iteration k at which every skill succeeds with
    probability at least ``level`` (``successes[k] >= level`` in every column), or None if
    no iteration does. ``successes`` is ``(K + 1, N)``."""
    ok = np.all(np.asarray(successes) >= level, axis=1)
    return int(ok.argmax()) if ok.any() else None


def first_mastered(successes, level=LEVEL):
    """Per skill, the first iteration at which it succeeds with probability >= ``level``
    (None for a skill that never does): a list of N entries."""
    ok = np.asarray(successes) >= level
    return [int(col.argmax()) if col.any() else None for col in ok.T]


@lru_cache(maxsize=None)
def hand_sweep(lengths=LENGTHS, n_iterations=RUN["n_iterations"], lam_hards=HAND_GRID, seed=0):
    """One run per hand-chosen weight: ``{lambda_hard: AscentHistory}`` with
    ``StaticWeights([1 - lambda_hard, lambda_hard])`` (cached)."""
    mdp, run = two_skills(lengths), dict(RUN, n_iterations=n_iterations)
    return {lam: weighted_policy_ascent(mdp, StaticWeights([1 - lam, lam]), seed=seed, **run)
            for lam in lam_hards}


@lru_cache(maxsize=None)
def dylam_seeds(lengths=LENGTHS, n_iterations=RUN["n_iterations"], r_max=(1.0, 1.0),
                queue_len=QUEUE_LEN, tau=TAU, seeds=(0, 1, 2)):
    """DyLam with ranges ``[0, r_max]``, one run per seed: a tuple of ``AscentHistory``
    (cached)."""
    mdp, run = two_skills(lengths), dict(RUN, n_iterations=n_iterations)
    return tuple(weighted_policy_ascent(mdp, DyLam(np.zeros(len(r_max)), r_max,
                                                   queue_len=queue_len, tau=tau), seed=s, **run)
                 for s in seeds)


def score_rows(hand, dylam_runs, n_iterations=RUN["n_iterations"]):
    """The rows of the chapter's table: each weighting and its ``first_both_mastered``."""
    rows = [[f"({1 - lam:.2f}, {lam:.2f})",
             first_both_mastered(run.expected_returns) or f"> {n_iterations}"]
            for lam, run in hand.items()]
    return rows + [[f"DyLam, seed {s}", first_both_mastered(run.expected_returns)]
                   for s, run in enumerate(dylam_runs)]


def replayed_zeta(run, r_min, r_max, tau=TAU):
    """The inverse scores zeta behind a DyLam run's weights, ``(K, N)``, rebuilt from the
    episodes it was fed: per iteration the queue's mean ``R_t`` (the queue holds exactly one
    iteration's episodes, ``queue_len = n_episodes``), Eq. 4.5 (``smooth_returns``; the
    first smoothed return is the first mean) and Eq. 4.6 (``inverse_score``)."""
    r_bar, zeta = None, []
    for episodes in run.sampled_returns:
        r_t = episodes.mean(axis=0)
        r_bar = r_t if r_bar is None else smooth_returns(r_bar, r_t, tau)
        zeta.append(inverse_score(r_bar, np.asarray(r_min, float), np.asarray(r_max, float)))
    return np.array(zeta)


def weight_flips(run, zeta, level=LEVEL, jump=0.1):
    """How DyLam's two weights move, as a dict: ``easy_done``, ``hard_done`` (the iterations
    each skill is mastered); ``low``, the iteration between them where ``lambda_easy`` is
    lowest; ``cross``, every iteration where the larger weight changes sides; ``largest``,
    the iteration of ``lambda_easy``'s largest one-iteration rise, and ``fails``, how many of
    its episodes failed the easy skill; ``jumps``, after the hard skill is mastered, every
    iteration in which ``lambda_easy`` moved by more than ``jump``, as ``(iteration, the
    skills that failed an episode there, the skill whose weight rose)``."""
    lam, episodes = run.lam, run.sampled_returns
    easy_done, hard_done = first_mastered(run.expected_returns[:-1], level)
    low = easy_done + int(np.argmin(lam[easy_done:hard_done, 0]))
    cross = np.flatnonzero(np.diff(lam[:, 0] > lam[:, 1])) + 1
    largest = int(np.argmax(np.diff(lam[:, 0]))) + 1
    fails = int(round(episodes.shape[1] * (1 - episodes[largest, :, 0].mean())))
    moved = np.flatnonzero(np.abs(np.diff(lam[:, 0])) > jump) + 1
    jumps = [(int(k), [i for i in range(lam.shape[1]) if np.any(episodes[k, :, i] < 1)],
              int(np.argmax(lam[k] - lam[k - 1]))) for k in moved if k > hard_done]
    return dict(easy_done=easy_done, hard_done=hard_done, low=low,
                cross=[int(c) for c in cross], largest=largest, fails=fails, jumps=jumps)


#: The soccer grid sweep's run summaries, shipped with the repository.
SOCCER_GRID = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "data", "soccer_grid")


def soccer_grid_goal_scores(data_dir=SOCCER_GRID):
    """The last 100-episode mean of the goal score of each arm of a soccer sweep (the run
    summaries shipped in ``data_dir``: by default the grid's, ``docs/data/soccer_grid``; Chapter
    1 reads ``docs/data/vss3v3_compare`` too), averaged over its seeds: ``(goal,
    n_runs, steps)``, with ``goal`` ``{arm: score}`` and ``steps`` the largest step a run
    reached."""
    goal_at_end, steps = {}, []
    for name in sorted(os.listdir(data_dir)):
        metrics = load_csv(os.path.join(data_dir, name, "metrics.csv"))
        goal_at_end.setdefault(name.rsplit("__", 1)[0], []).append(metrics["goal"][-1])
        steps.append(metrics["step"][-1])
    return {arm: float(np.mean(g)) for arm, g in goal_at_end.items()}, len(steps), max(steps)


# ------------------------------------------------------------------------------- figures

def show_dataflow(width=720):
    """Display the method in one picture, ``dylam_np.figures.diagram.draw_dataflow`` (the figure of
    Chapter 4 and the README), as a PNG ``width`` pixels wide, and return the figure. It is a
    diagram, not a plot, so ``figures.notebook.show``'s check for data does not apply."""
    from ..figures.diagram import draw_dataflow
    from ..figures.notebook import display_png

    fig = draw_dataflow()
    display_png(fig, width)
    return fig


def _figure(figsize, nrows=1, ncols=1, **kwargs):
    from matplotlib.figure import Figure  # off-screen: no pyplot state is touched
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, squeeze=False, **kwargs)


#: The runs Fig. 1 draws: two usual hand choices, the best of the grid, DyLam.
SHOWN = ((0.2, "by hand (0.8, 0.2)", "C1"), (0.5, "by hand (0.5, 0.5)", "C0"),
         (0.9, "by hand (0.1, 0.9), the grid's best", "C4"))


def plot_skills_learned(hand, dylam_run, out_path=None):
    """Each skill's success probability against iterations, one panel per skill, for the
    hand choices of ``SHOWN`` and one DyLam run, with the mastery level dashed."""
    fig, axes = _figure((10, 3.4), 1, 2, sharey=True)
    curves = [(hand[lam].expected_returns, label, c) for lam, label, c in SHOWN]
    curves.append((dylam_run.expected_returns, "DyLam (ranges only)", "C2"))
    for k, (ax, skill) in enumerate(zip(axes[0], ("easy skill (1 decision)",
                                                  "hard skill (5 decisions)"))):
        for successes, label, c in curves:
            ax.plot(successes[:, k], color=c, lw=2.2 if c == "C2" else 1.4, label=label)
        ax.axhline(LEVEL, color="0.5", ls=":", lw=1)
        ax.set(xlabel="iteration", title=skill, ylim=(-0.02, 1.02))
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("success probability")
    axes[0, 1].legend(fontsize=8, loc="lower right")
    return finish(fig, out_path)


def plot_price_of_hand_choice(hand, dylam_runs, out_path=None, n_iterations=RUN["n_iterations"]):
    """Iterations until both skills are mastered against the hand-chosen lambda_hard (one run
    each; the failed ones marked at the top), with DyLam's seeds as a horizontal band."""
    fig, axes = _figure((6.4, 3.4))
    ax = axes[0, 0]
    steps = {lam: first_both_mastered(run.expected_returns) for lam, run in hand.items()}
    ok = {lam: s for lam, s in steps.items() if s is not None}
    never = [lam for lam, s in steps.items() if s is None]
    ax.plot(list(ok), list(ok.values()), "o-", color="C0", label="by hand, one run per weight")
    ax.plot(never, [n_iterations] * len(never), "x", color="C3", ms=7,
            label=f"by hand, not within {n_iterations}")
    dylam = [first_both_mastered(run.expected_returns) for run in dylam_runs]
    ax.axhspan(min(dylam) - 1, max(dylam) + 1, color="C2", alpha=0.5,
               label=f"DyLam, seeds 0-{len(dylam) - 1}: {min(dylam)}-{max(dylam)}")
    ax.set(xlabel=r"hand-chosen $\lambda_{hard}$  ($\lambda_{easy} = 1 - \lambda_{hard}$)",
           ylabel="iterations until both >= 0.9", ylim=(0, n_iterations + 15), xlim=(0, 1))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center")
    return finish(fig, out_path)


def plot_dylam_weights(run, out_path=None, last=80):
    """One DyLam run's weights (green) and its skills' success (grey) over iterations
    ``0..last``, dashed the easy skill and solid the hard one, with dotted lines where each
    skill is mastered (``first_mastered``)."""
    fig, axes = _figure((8.4, 3.4))
    ax = axes[0, 0]
    it = np.arange(last + 1)
    ax.plot(it, run.lam[: last + 1, 0], color="C2", ls="--", lw=1.8, label=r"$\lambda_{easy}$")
    ax.plot(it, run.lam[: last + 1, 1], color="C2", lw=1.8, label=r"$\lambda_{hard}$")
    ax.plot(it, run.expected_returns[: last + 1, 0], color="0.4", ls="--", lw=1,
            label="easy skill's success")
    ax.plot(it, run.expected_returns[: last + 1, 1], color="0.4", lw=1,
            label="hard skill's success")
    for k, done in enumerate(first_mastered(run.expected_returns[:-1])):
        if done is not None and done <= last:
            ax.axvline(done, color="0.3", ls=":", lw=1)
            ax.text(done + 0.8, 0.5, f"{('easy', 'hard')[k]} skill\nmastered ({done})",
                    fontsize=8, color="0.3")
    ax.set(xlabel="iteration", ylabel="weight, or success probability", xlim=(0, last),
           ylim=(-0.02, 1.02))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return finish(fig, out_path)


def plot_weight_flips(run, zeta, out_path=None, start=58):
    """After the hard skill is mastered: both weights (top) and both zeta on a log scale
    (bottom) from iteration ``start`` on, with a tick under every iteration in which an
    episode failed a skill (red: the easy one, blue: the hard one)."""
    fig, axes = _figure((7.6, 4.8), 2, 1, sharex=True)
    top, bottom = axes[:, 0]
    it = np.arange(start, len(run.lam))
    top.plot(it, run.lam[start:, 0], color="C2", ls="--", lw=1.5, label=r"$\lambda_{easy}$")
    top.plot(it, run.lam[start:, 1], color="C2", lw=1.5, label=r"$\lambda_{hard}$")
    for k, (name, colour, y) in enumerate((("easy", "C3", -0.07), ("hard", "C0", -0.15))):
        failed = it[(run.sampled_returns[start:, :, k] < 1).any(axis=1)]
        top.plot(failed, np.full(len(failed), y), "|", color=colour, ms=8,
                 label=f"{name} skill failed in an episode")
    top.set(ylabel="weight", ylim=(-0.2, 1.02))
    top.legend(fontsize=8, loc="lower left", bbox_to_anchor=(0, 1.0), ncol=4, frameon=False)
    bottom.semilogy(it, zeta[start:, 0], color="C1", ls="--", lw=1.5, label=r"$\zeta_{easy}$")
    bottom.semilogy(it, zeta[start:, 1], color="C1", lw=1.5, label=r"$\zeta_{hard}$")
    bottom.set(xlabel="iteration", ylabel=r"inverse score $\zeta$ (log scale)",
               xlim=(start, len(run.lam)))
    bottom.legend(fontsize=8, loc="lower left", ncol=2)
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    return finish(fig, out_path)


def plot_settings(runs, out_path=None, last=150):
    """``lambda_hard`` of seed 0 for each of DyLam's settings (``runs``: ``{label: (run,
    colour)}``) over iterations ``0..last``."""
    fig, axes = _figure((7.2, 3.0))
    ax = axes[0, 0]
    for label, (run, colour) in runs.items():
        ax.plot(run.lam[: last + 1, 1], color=colour, lw=1.2, label=label)
    ax.set(xlabel="iteration", ylabel=r"$\lambda_{hard}$ (seed 0)", xlim=(0, last),
           ylim=(-0.02, 1.02))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return finish(fig, out_path)
