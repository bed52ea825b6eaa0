"""Worked answers to Chapter 6's exercises (Section 6.3's limitation, the ranges, and the
spread over seeds).

Each function computes what its answer quotes, prints it and asserts the answer's claims.
Exercise 1 is also a build-it exercise: its class is ``course.exercises.ch6.RangesFromData`` (the
checker's reference) and its written-out solution ``exercise_solutions.ch6.MyRangesFromData``.
Run them after trying the exercises: they give the answers away.
"""
import numpy as np

from ..ch6 import (LOOP, dylam_run, first_reaching, lunar_env, play_lunar,
                          random_lunar_episodes, three_skills)
from ...theory import weighted_policy_ascent
from ...weighting import DyLam, inverse_score


def _show(table):
    """A table as Markdown in a notebook, as aligned text anywhere else."""
    try:
        from IPython import get_ipython
        if get_ipython() is not None:
            from IPython.display import display
            display(table)
            return
    except ImportError:
        pass
    print(table)


def exercise_1(seed=0):
    """Ranges from the data in the loop: with the designer's [0, 1] it is DyLam's run bit for
    bit; from the data alone still a curriculum, and a skill that has not succeeded once has
    zeta = 1 (its range is [0, min_width] and its smoothed return 0)."""
    from ..exercises.ch6 import RangesFromData

    class Watched(RangesFromData):  # keeps each update's zeta, to show it
        def update(self):
            weights = super().update()
            if self.r_bar is not None:
                self.zetas.append(inverse_score(self.r_bar, self.r_min, self.r_max))
            return weights

    skills, ones = three_skills(), np.ones(3)
    dyn = dylam_run(skills, seed)
    from_design = weighted_policy_ascent(skills, RangesFromData(3, 0 * ones, ones), seed=seed,
                                         **LOOP)
    assert np.array_equal(from_design.lam, dyn.lam)         # [0, 1] never widens: DyLam's run
    estimated = Watched(3)
    estimated.zetas = []
    from_data = weighted_policy_ascent(skills, estimated, seed=seed, **LOOP)
    m_dyn = first_reaching(dyn.expected_returns)
    m_data = first_reaching(from_data.expected_returns)
    first_hard = int(np.flatnonzero(from_data.sampled_returns[:, :, 2].max(axis=1) > 0)[0])
    before = np.unique(np.array(estimated.zetas)[:first_hard, 2])
    print("with the designer's range [0, 1]: the same weights as DyLam at every one of "
          f"{len(dyn.lam)} iterations")
    print("iteration at which each skill (easy, medium, hard) reaches success 0.9:")
    print("  DyLam, the designer's range", m_dyn, "  ranges from the data", m_data)
    print(f"the hard skill first succeeds at iteration {first_hard}; its zeta before that: "
          f"{before}")
    assert np.all(before == 1.0)                             # zeta = 1 until the first success
    assert m_data[0] < m_data[1] < m_data[2] and m_data.max() < 200   # a curriculum, all learned
    return m_dyn, m_data


def exercise_2(seed=0):
    """The hard skill's R_min at 0.5: identical weights until its first success, nearly so
    while its success stays below 0.1, then more weight for it."""
    skills = three_skills()
    dyn = dylam_run(skills, seed)
    half = dylam_run(skills, seed, r_min=(0.0, 0.0, 0.5))
    first_diff = int(np.argmax(np.any(half.lam != dyn.lam, axis=1)))
    first_success = int(np.flatnonzero(dyn.sampled_returns[:, :, 2].max(axis=1) > 0)[0])
    gap = np.abs(half.lam - dyn.lam)[dyn.expected_returns[:-1, 2] < 0.1].max()
    late_half, late_design = half.lam[200:].mean(axis=0), dyn.lam[200:].mean(axis=0)
    m_dyn, m_half = first_reaching(dyn.expected_returns), first_reaching(half.expected_returns)
    print(f"the weights are identical up to iteration {first_diff}; the hard skill first "
          f"succeeds at {first_success}")
    print(f"largest weight difference while its success is below 0.1: {gap:.3f}")
    print("iteration reaching 0.9:  range [0, 1]", m_dyn, "  [0.5, 1]", m_half)
    print(f"mean weights, iterations 200-400:  range [0, 1] {np.round(late_design, 2)}   "
          f"[0.5, 1] {np.round(late_half, 2)}")
    assert first_diff == first_success and gap < 0.05
    assert m_half[2] <= m_dyn[2] and late_half[2] > late_design[2]
    return m_dyn, m_half


def exercise_3(n_seeds=10):
    """The spread over seeds of the iteration at which all three skills are mastered, with
    10 and with 2 episodes per update (E = n_episodes)."""
    skills = three_skills()
    spread = {}
    for n_episodes in (10, 2):
        firsts = np.array([first_reaching(weighted_policy_ascent(
            skills, DyLam(np.zeros(3), np.ones(3), queue_len=n_episodes, tau=0.9), seed=s,
            **dict(LOOP, n_episodes=n_episodes)).expected_returns) for s in range(n_seeds)])
        spread[n_episodes] = firsts
        print(f"{n_episodes:2} episodes per update: all three mastered at {firsts.max(axis=1)} "
              f"(standard deviation {firsts.max(axis=1).std(ddof=1):.2f}); per skill, from "
              f"{firsts.min(axis=0)} to {firsts.max(axis=0)}")
    assert all(np.all((f[:, 0] < f[:, 1]) & (f[:, 1] < f[:, 2])) for f in spread.values())
    assert np.ptp(spread[10].max(axis=1)) <= 2
    assert np.ptp(spread[2].max(axis=1)) >= 2.5 * np.ptp(spread[10].max(axis=1))
    assert spread[2].max(axis=1).std(ddof=1) >= 2.5 * spread[10].max(axis=1).std(ddof=1)
    return spread


def exercise_4(seed=0):
    """Three behaviours, three ranges on Y, and the Land component: Y's return is
    |y_0| - |y_T|, so no range on Y tells a landing from a crash; Land does."""
    from gymnasium.envs.box2d.lunar_lander import heuristic  # Gymnasium's scripted lander

    from ...figures.tables import Table

    random = random_lunar_episodes(20, seed)
    names = random["names"]
    y, land = names.index("Y"), names.index("Land")
    env = lunar_env()
    behaviours = {"random (the 20 of Section 6.3)": (random["G"], random["y_0"], random["y_T"]),
                  "main engine always on": play_lunar(env, lambda obs: 2, range(100, 105)),
                  "scripted lander": play_lunar(env, lambda obs: heuristic(env.unwrapped, obs),
                                                range(200, 205))}
    env.close()
    y_ranges = [(-1.5, 1.5), (1.2, 1.39), (0.0, 1.5)]
    rows = []
    for name, (returns, start, end) in behaviours.items():
        assert np.allclose(returns[:, y], np.abs(start) - np.abs(end), atol=1e-6)  # |y_0| - |y_T|
        zetas = [inverse_score(returns[:, y], *r) for r in y_ranges]
        rows.append([name, f"[{returns[:, y].min():.2f}, {returns[:, y].max():.2f}]"]
                    + [f"[{z.min():.2f}, {z.max():.2f}]" for z in zetas]
                    + [np.round(returns[:, land]).astype(int).tolist()])
    table = Table(["behaviour", "Y returns"] + [f"zeta_Y in [{lo}, {hi}]" for lo, hi in y_ranges]
                  + ["Land returns"], rows)
    returns = np.concatenate([b[0] for b in behaviours.values()])
    landings, crashes = returns[returns[:, land] == 1, y], returns[returns[:, land] == -1, y]
    nearest = {r: max(np.abs(inverse_score(crashes, *r) - z).min()
                      for z in inverse_score(landings, *r)) for r in y_ranges}
    _show(table)
    print(f"{len(landings)} landings, {len(crashes)} crashes; the crash nearest to a landing in "
          "zeta_Y, at most: " + ", ".join(f"{d:.3f} in [{lo}, {hi}]"
                                          for (lo, hi), d in nearest.items()))
    engine = behaviours["main engine always on"][0]
    assert len(landings) >= 3 and np.all(engine[:, land] == -1)
    assert all(np.all(inverse_score(engine[:, y], *r) == 1) for r in y_ranges)
    assert max(nearest.values()) < 0.01
    return behaviours, nearest
