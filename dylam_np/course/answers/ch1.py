"""Worked answers to Chapter 1's exercises (``notebooks/ch1_introduction.ipynb``).

Each ``exercise_k()`` runs what its answer quotes, prints those numbers, asserts the claims
the answer makes and returns the numbers as a dict. ``figure=False`` skips the figure an
answer shows (for the tests). The runs come from ``dylam_np.course.ch1`` (cached, so the
chapter's own sweep is not run twice).
"""
from math import comb

import numpy as np

from .. import solutions as exercise_solutions
from ...course import ch1


def exercise_1():
    """A harder hard skill, lengths (1, 7): the gradient ratio at the uniform policy (the
    closed form of the build-it exercise), then the hand sweep and DyLam on 600 iterations."""
    norms = exercise_solutions.ch1.skill_gradient_norms((1, 7), ch1.N_ACTIONS, ch1.GAMMA)
    ratio = norms[1] / norms[0]
    print(f"gradient norms at the uniform policy: {norms}; hard / easy = {ratio:.4f} "
          f"= 3^{np.log(ratio) / np.log(3):.2f}")
    assert np.isclose(ratio, 3.0**-6 * np.sqrt(7) * ch1.GAMMA**7) and 3.0**-6 < ratio < 3.0**-5

    grid = ch1.HAND_GRID + (0.98, 0.99)
    steps = {lam: ch1.first_both_mastered(run.expected_returns)
             for lam, run in ch1.hand_sweep((1, 7), 600, grid).items()}
    on_grid = {lam: s for lam, s in steps.items() if lam in ch1.HAND_GRID and s is not None}
    best = min(on_grid, key=on_grid.get)
    never = max(lam for lam, s in steps.items() if s is None)
    dylam = [ch1.first_both_mastered(run.expected_returns) for run in ch1.dylam_seeds((1, 7), 600)]
    print(f"best of the grid: lambda_hard = {best} ({on_grid[best]} iterations); "
          f"0.9: {steps[0.9]}; past the grid, 0.98: {steps[0.98]}, 0.99: {steps[0.99]}")
    print(f"not within 600 iterations: lambda_hard <= {never}")
    print(f"DyLam, unchanged, seeds 0-2: {dylam} iterations")

    five = {lam: ch1.first_both_mastered(run.expected_returns)
            for lam, run in ch1.hand_sweep().items()}
    best_five = min((lam for lam, s in five.items() if s is not None), key=five.get)
    assert best == 0.95 and best > best_five == 0.9
    assert steps[0.98] < on_grid[best] < steps[0.9] and steps[0.9] - on_grid[best] == 13
    assert max(dylam) <= 1.05 * on_grid[best]
    return dict(ratio=ratio, best=best, steps=steps, dylam=dylam)


def exercise_2():
    """Three skills by hand: the grid of step 0.05 built and counted (the build-it solution),
    and the count for Lunar Lander's ten components by the formula alone."""
    grid3 = exercise_solutions.ch1.simplex_grid(20, 3)
    positive = int(np.all(grid3 > 0, axis=1).sum())
    two = len(exercise_solutions.ch1.simplex_grid(20, 2))
    print(f"step 0.05: {len(grid3)} points for three skills ({positive} without a zero weight), "
          f"{two} for two; ten components: {comb(29, 9):,}")
    assert len(grid3) == comb(22, 2) == 231 and np.allclose(grid3.sum(axis=1), 1)
    assert comb(20 + 10 - 1, 10 - 1) == 10_015_005
    return dict(three=len(grid3), positive=positive, two=two, ten=comb(29, 9))


#: Exercise 3's settings of DyLam: label -> (queue length E, tau, colour of its curve).
SETTINGS = {"E=10, tau=0.9 (the chapter's)": (10, 0.9, "C2"), "E=1, tau=0": (1, 0.0, "C3"),
            "E=50, tau=0.99": (50, 0.99, "C0")}


def exercise_3(figure=True):
    """DyLam's own settings: the chapter's (E = 10, tau = 0.9), a one-episode queue without
    smoothing, a long queue with heavy smoothing; per setting and seed the score, the mean
    lambda_hard before the hard skill is mastered and how often it was below one half."""
    out, shown = {}, {}
    for label, (E, tau, colour) in SETTINGS.items():
        runs = ch1.dylam_seeds(queue_len=E, tau=tau)
        done = [ch1.first_both_mastered(r.expected_returns) for r in runs]
        before = [r.lam[: ch1.first_mastered(r.expected_returns)[1], 1] for r in runs]
        means = ", ".join(f"{b.mean():.2f}" for b in before)
        shares = ", ".join(f"{(b < 0.5).mean():.0%}" for b in before)
        print(f"{label}: both >= 0.9 after {done} iterations; mean lambda_hard before the hard "
              f"skill is mastered {means}; share of those iterations with lambda_hard < 0.5: "
              f"{shares}")
        out[label], shown[label] = done, (runs[0], colour)
    chapter = [ch1.first_both_mastered(r.expected_returns) for r in ch1.dylam_seeds()]
    assert out["E=10, tau=0.9 (the chapter's)"] == chapter
    assert min(out["E=1, tau=0"]) > max(out["E=50, tau=0.99"]) > max(chapter)
    if figure:
        from ...figures.notebook import show
        show(ch1.plot_settings, runs=shown)
    return out


def exercise_4():
    """What DyLam cannot choose for you: the easy skill's range cut to [0, 0.5]. Per seed,
    where each skill's success ends, how often lambda_easy is exactly 0 (where zeta_easy,
    rebuilt from the episodes as in the build-it exercise, is 0), and the iteration from
    which it stays 0; for seed 0, the late steps that moved the easy skill once more."""
    out = []
    for s, run in enumerate(ch1.dylam_seeds(r_max=(0.5, 1.0))):
        easy, hard = run.expected_returns[-1]
        zeta = exercise_solutions.ch1.zeta_history(run.sampled_returns, np.zeros(2),
                                               np.array([0.5, 1.0]), ch1.TAU)
        zero = run.lam[:, 0] == 0
        frozen = int(np.flatnonzero(~zero)[-1]) + 1  # after the last step that moved it
        print(f"seed {s}: the easy skill ends at {easy:.2f}, the hard one at {hard:.3f}; "
              f"lambda_easy is exactly 0 in {int(zero.sum())} of {len(zero)} iterations, and "
              f"from iteration {frozen} on")
        assert np.array_equal(zero, zeta[:, 0] == 0)             # Eq. 4.7: lambda = 0 iff zeta = 0
        assert np.allclose(run.expected_returns[frozen:, 0], easy, rtol=0, atol=1e-12)
        assert 0.5 < easy < 0.9 and hard > 0.99
        assert ch1.first_both_mastered(run.expected_returns) is None
        out.append(dict(easy=easy, hard=hard, zero=int(zero.sum()), frozen=frozen, run=run,
                        zeta=zeta))
    run, zeta = out[0]["run"], out[0]["zeta"]
    first_zero = int(np.argmax(run.lam[:, 0] == 0))
    late = np.flatnonzero(run.lam[first_zero:, 0] > 0) + first_zero
    def listed(values, digits):
        return ", ".join(f"{x:.{digits}f}" for x in values)

    print(f"seed 0: lambda_easy first 0 at iteration {first_zero}, easy success "
          f"{run.expected_returns[first_zero, 0]:.2f}; moved again only at iterations "
          f"{', '.join(map(str, late))} (lambda_easy {listed(run.lam[late, 0], 2)}, zeta_easy "
          f"{listed(zeta[late, 0], 4)}, zeta_hard {listed(zeta[late, 1], 4)}), to "
          f"{run.expected_returns[late[-1] + 1, 0]:.2f}")
    batch = run.sampled_returns[late[0] - 4: late[0] + 1, :, 0].sum(axis=1).astype(int)
    print(f"successes of the easy skill in the ten episodes of iterations {late[0] - 4}-{late[0]}: "
          f"{', '.join(map(str, batch))}")
    assert list(late) == [272, 273] and np.all(run.lam[late, 0] > 0.5)
    return out
