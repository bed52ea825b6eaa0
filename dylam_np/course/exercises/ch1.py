"""Chapter 1's exercises: each skill's gradient norm, the simplex grid a hand search tries, when every skill is mastered, DyLam's inverse scores over time.

Each ``check_*`` runs the student's function and the library's on the same seeded inputs
(``checking.py`` says how); ``REFERENCES`` maps each to the library code it compares with."""
import copy

import numpy as np

from ... import theory
from .checking import (REFERENCES, ExerciseError, call_checked, compare_outputs, run_cases,
                       slip_hint)
from ...weighting import DyLam, inverse_score

from ...course import ch1 as _course_ch1


# ---- ch1 exercises
# Chapter 1's exercises 1 and 2: the gradient of each skill at the uniform policy (why the
# hard skill learns slowly), and the grid of weight vectors a hand search must try.


def _ref_skill_gradient_norms(lengths, n_actions, gamma):
    mdp = theory.skills_mdp(lengths, n_actions, gamma)
    grad = theory.policy_gradient(mdp, np.zeros((mdp.n_states, mdp.n_actions)))
    return np.linalg.norm(grad.reshape(len(grad), -1), axis=1)


def _ref_simplex_grid(n, n_components):
    points = np.indices((n + 1,) * n_components).reshape(n_components, -1).T  # every k in 0..n
    return points[points.sum(axis=1) == n].astype(np.float64) / n


REFERENCES.update({
    "check_skill_gradient_norms": _ref_skill_gradient_norms,
    "check_simplex_grid": _ref_simplex_grid,
})


def check_skill_gradient_norms(fn, seed=0):
    """``fn(lengths, n_actions, gamma) -> norms``: ``|grad J_i|`` of each skill of
    ``theory.examples.skills_mdp(lengths, n_actions, gamma)`` at the uniform policy (theta = 0), in
    closed form.

    ``lengths`` is a tuple of N chain lengths; returns ``(N,)``, compared with the norm of
    ``theory.gradients.policy_gradient`` (Eq. 2.8 summed exactly) to 1e-8 relative. With ``J_i = gamma^t_i
    prod_j pi(0 | s_ij)`` (``t_i = lengths[0] + ... + lengths[i] - 1``, the step of skill i's
    reward) and ``d log pi(0|s) / d theta[s, b] = 1[b = 0] - pi(b|s)``, only the L_i states of
    skill i's "on" track carry a gradient.
    """
    rng = np.random.default_rng(seed)
    cases = [("lengths (1, 5), 3 actions, gamma=0.99: the chapter's problem", (1, 5), 3, 0.99),
             ("lengths (1, 7), 3 actions, gamma=0.99: exercise 1", (1, 7), 3, 0.99),
             ("lengths (4,): one skill, 2 actions, gamma=0.9", (4,), 2, 0.9),
             ("lengths (2, 3, 6), 2 actions, gamma=0.9", (2, 3, 6), 2, 0.9),
             ("lengths (1, 3), gamma=0: only the first step counts", (1, 3), 3, 0.0),
             ("lengths (3, 1, 12), 4 actions, gamma=0.95: a tiny gradient", (3, 1, 12), 4, 0.95)]
    lengths = tuple(int(L) for L in rng.integers(1, 8, size=rng.integers(1, 4)))
    n_actions, gamma = int(rng.integers(2, 6)), round(float(rng.uniform(0.5, 0.999)), 3)
    cases.append((f"lengths {lengths}, {n_actions} actions, gamma={gamma}", lengths, n_actions,
                  gamma))
    cases = [(label, {"lengths": L, "n_actions": A, "gamma": g}) for label, L, A, g in cases]
    return run_cases("check_skill_gradient_norms", fn, cases,
                     REFERENCES["check_skill_gradient_norms"], ("norms",), atol=1e-14)


def _grid_points(weights, n):
    """The rows of ``weights`` as tuples of integers ``k`` (the weight ``k / n``)."""
    return [tuple(int(k) for k in row) for row in np.rint(np.asarray(weights) * n)]


def _as_weights(point, n):
    return "(" + ", ".join(f"{k / n:g}" for k in point) + ")"


def check_simplex_grid(fn, seed=0):
    """``fn(n, n_components) -> weights``: every weight vector of step ``1 / n`` on the simplex.

    Returns ``weights[M, n_components]``: each row has entries in ``{0, 1/n, ..., 1}`` that sum
    to 1, and every such vector is a row, once, in any order (the checker sorts the rows).
    Exercise 2 of Chapter 1 counts them: ``M`` is the number of runs a grid search needs.
    """
    rng = np.random.default_rng(seed)
    cases = [("n=20, N=3: exercise 2's triangle", 20, 3), ("n=1, N=1", 1, 1),
             ("n=4, N=2", 4, 2), ("n=1, N=4: the corners only", 1, 4), ("n=5, N=4", 5, 4)]
    n, N = int(rng.integers(2, 8)), int(rng.integers(2, 5))
    cases.append((f"n={n}, N={N}", n, N))
    for k, (label, n, N) in enumerate(cases, 1):
        where = f"check_simplex_grid failed on case {k} of {len(cases)} ({label})"
        expected = REFERENCES["check_simplex_grid"](n, N)
        got = call_checked(where, fn, {"n": n, "n_components": N})
        expected = expected[np.lexsort(np.rint(expected * n).T[::-1])]
        if (isinstance(got, np.ndarray) and got.ndim == 2 and got.shape[1] == N
                and got.dtype.kind in "fiu" and np.all(np.isfinite(got))):
            points, wanted = _grid_points(got, n), _grid_points(expected, n)
            missing = [p for p in wanted if p not in set(points)]
            extra = [p for p in points if p not in set(wanted)]
            twice = [p for p in wanted if points.count(p) > 1]
            problems = [f"{_as_weights(missing[0], n)} is missing"] if missing else []
            problems += [f"{_as_weights(extra[0], n)} is not a weight vector of step 1/{n}"
                         ] if extra else []
            problems += [f"{_as_weights(twice[0], n)} appears {points.count(twice[0])} times"
                         ] if twice else []
            if problems:
                count = (f"your grid has {len(got)} points, expected {len(expected)}; "
                         if len(got) != len(expected) else "")
                raise ExerciseError(f"{where}: {count}{' and '.join(problems)}")
            got = got[np.lexsort(np.rint(got * n).T[::-1])]
        compare_outputs(where, ("weights",), expected, got)
    return f"check_simplex_grid: passed on {len(cases)} random cases"
# ---- ch1 exercises (round 2)
# Chapter 1's exercises 3 and 4: the chapter's score, the first iteration at which every skill
# is mastered, and the inverse scores zeta (Eqs. 4.5-4.6) behind a DyLam run's weights,
# rebuilt from the episodes it was fed.


def _ref_zeta_history(sampled_returns, r_min, r_max, tau):
    """DyLam itself, fed each iteration's episodes (its queue holds one iteration): the
    inverse score of its smoothed return after every update."""
    dylam = DyLam(r_min, r_max, queue_len=sampled_returns.shape[1], tau=tau, keep_history=False)
    zeta = []
    for episodes in sampled_returns:
        for returns in episodes:
            dylam.add_episode(returns)
        dylam.update()
        zeta.append(inverse_score(dylam.r_bar, dylam.r_min, dylam.r_max))
    return np.array(zeta)


REFERENCES.update({
    "check_first_both_mastered": _course_ch1.first_both_mastered,
    "check_zeta_history": _ref_zeta_history,
})


def _success_curve(n, start, rate, top=0.999):
    """A rising success probability over ``n`` iterations: ``top`` times a logistic curve."""
    return top / (1.0 + np.exp(-rate * (np.arange(n) - start)))


def check_first_both_mastered(fn, seed=0):
    """``fn(successes, level) -> k``: the first iteration at which every skill is mastered.

    ``successes[K + 1, N]`` holds each skill's success probability before iteration k (a
    run's ``expected_returns``). Returns the first ``k`` with ``successes[k, i] >= level`` for
    every ``i``, as an int, or ``None`` when no iteration has them all at ``level``. A skill
    that was mastered and slipped back does not count until it is back.
    """
    check = "check_first_both_mastered"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    easy, hard = _success_curve(301, 5, 0.4), _success_curve(301, 50, 0.15)
    slips = easy.copy()
    slips[40:60] = 0.85  # mastered at about 11, below 0.9 from 40 to 59
    slow = _success_curve(301, 120, 0.05, top=0.95)
    exact = np.column_stack([easy, hard])
    k_exact = int(np.argmax(hard >= 0.9))
    exact[k_exact - 1, 1] = 0.9  # one iteration earlier, exactly at the level
    cases = [("two skills, both mastered: the hard one decides", np.column_stack([easy, hard]),
              0.9),
             ("the hard skill never reaches 0.9", np.column_stack([easy, 0.5 * hard]), 0.9),
             ("the easy skill slips back below 0.9 while the hard one is learned",
              np.column_stack([slips, _success_curve(301, 45, 0.3)]), 0.9),
             ("a success of exactly 0.9 counts", exact, 0.9),
             ("both mastered before the first step", np.full((11, 2), 0.95), 0.9),
             ("one skill", slow[:, None], 0.9),
             ("three skills, level 0.5", np.column_stack([easy, hard, slow]), 0.5),
             ("one iteration, not mastered", np.array([[0.95, 0.2]]), 0.9)]
    n, N = int(rng.integers(20, 80)), int(rng.integers(1, 5))
    noisy = np.clip(np.cumsum(rng.uniform(-0.05, 0.08, (n, N)), axis=0), 0.0, 1.0)
    cases.append((f"{n} iterations of {N} noisy skills, level 0.7", noisy, 0.7))
    for k, (label, successes, level) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"successes": successes, "level": level}
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        if expected is None or got is None:
            if got is not expected:
                said = "None" if got is None else f"{got!r}"
                wanted = ("None (no iteration has every skill at the level)" if expected is None
                          else f"iteration {expected}")
                raise ExerciseError(f"{where}: expected {wanted}, got {said}")
            continue
        if isinstance(got, (bool, np.bool_)) or not isinstance(got, (int, np.integer, float,
                                                                      np.floating)):
            raise ExerciseError(f"{where}: k is a {type(got).__name__}, expected an int "
                                "(or None)")
        try:
            compare_outputs(where, ("k",), expected, got)
        except ExerciseError as err:
            hint = ""
            if got == max(_course_ch1.first_mastered(successes, level)):
                hint = (" (that is when the last skill first reached the level; the other one "
                        "had slipped back below it then)")
            raise ExerciseError(f"{err}{hint}") from None
    return f"{check}: passed on {len(cases)} random cases"


def _episodes(rng, successes, n_episodes):
    """0-or-1 episode returns ``(K, n_episodes, N)`` drawn with the success probabilities
    ``successes[K, N]``."""
    K, N = successes.shape
    return (rng.uniform(size=(K, n_episodes, N)) < successes[:, None, :]).astype(np.float64)


def _zeta_variants(sampled_returns, r_min, r_max, tau):
    """The zeta of the slips a student plausibly makes, each with what to say about it."""
    means = sampled_returns.mean(axis=1)
    so_far = np.cumsum(means, axis=0) / np.arange(1, len(means) + 1)[:, None]

    def smoothed(r_t, first, new_weight, literal=False):
        r_bar, previous, out = first, None, []
        for row in r_t:
            old = previous if literal else r_bar
            r_bar = row if old is None else new_weight * row + (1 - new_weight) * old
            previous = row
            out.append(r_bar)
        return np.array(out)

    def unclipped(r_bar):
        return (r_max - r_bar) / (r_max - r_min)

    right = smoothed(means, None, 1 - tau)
    return [(unclipped(right), "the missing clip: zeta must stay in [0, 1]: Eq. 4.6 is clipped "
             "at both ends, docs/errata.md entry 2"),
            (np.clip(unclipped(smoothed(means, None, 1 - tau, literal=True)), 0, 1),
             "the literal Eq. 4.5: you smooth with the previous iteration's raw mean R_{t-1}; "
             "smooth the previous smoothed value, Rbar_t = R_t + tau (Rbar_{t-1} - R_t), "
             "docs/errata.md entry 1"),
            (np.clip(unclipped(smoothed(means, None, tau)), 0, 1),
             "tau on the wrong term: Eq. 4.5 puts tau on the old value: Rbar_t = R_t + tau "
             "(Rbar_{t-1} - R_t)"),
            (np.clip(unclipped(smoothed(means, np.zeros_like(r_min), 1 - tau)), 0, 1),
             "the first smoothed return is the first iteration's mean itself, not a step "
             "from 0 (docs/errata.md entry 1)"),
            (1 - np.clip(unclipped(right), 0, 1),
             "that is the score; the inverse score is 1 at R_min and 0 at R_max (Eq. 4.6)"),
            (np.clip(unclipped(smoothed(so_far, None, 1 - tau)), 0, 1),
             "R_t is the mean of the queue, this iteration's episodes only, not of every "
             "episode so far")]


def check_zeta_history(fn, seed=0):
    """``fn(sampled_returns, r_min, r_max, tau) -> zeta``: the inverse scores DyLam computed
    in every iteration of a run whose queue holds exactly one iteration's episodes.

    ``sampled_returns[K, E, N]``: the E episodes' returns of each of K iterations (a run's
    ``sampled_returns``); ``r_min``, ``r_max`` ``(N,)``. Per iteration ``R_t`` is the mean
    of its E episodes; ``Rbar_t = R_t + tau (Rbar_{t-1} - R_t)`` (Eq. 4.5; the first Rbar is
    the first ``R_t``); ``zeta_t = (r_max - Rbar_t) / (r_max - r_min)`` clipped to [0, 1]
    (Eq. 4.6). Returns ``zeta[K, N]``; compared with ``weighting.DyLam`` fed the same
    episodes.
    """
    check = "check_zeta_history"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    two = np.column_stack([_success_curve(60, 5, 0.4), _success_curve(60, 40, 0.2)])
    zero, one = np.zeros(2), np.ones(2)
    cases = [("two skills, ranges [0, 1], tau=0.9: the chapter's setting",
              _episodes(rng, two, 10), zero, one, 0.9),
             ("the easy skill's range cut to [0, 0.5]: exercise 4",
              _episodes(rng, two, 10), zero, np.array([0.5, 1.0]), 0.9),
             ("tau=0: no smoothing", _episodes(rng, two, 10), zero, one, 0.0),
             ("one iteration: Rbar is its mean", _episodes(rng, two[:1], 10), zero, one, 0.9),
             ("one episode per iteration, tau=0.99", _episodes(rng, two, 1), zero, one, 0.99),
             ("three components, returns in [-100, 50] and beyond",
              rng.uniform(-120.0, 70.0, (30, 5, 3)), np.array([-100.0, -50.0, 0.0]),
              np.array([50.0, 0.0, 10.0]), 0.8)]
    K, E, N = int(rng.integers(2, 40)), int(rng.integers(1, 12)), int(rng.integers(1, 5))
    low = rng.normal(0.0, 1.0, N)
    cases.append((f"{K} iterations of {E} episodes, {N} components",
                  rng.normal(0.5, 1.0, (K, E, N)), low, low + rng.uniform(0.5, 2.0, N),
                  round(float(rng.uniform(0.0, 0.99)), 3)))
    for k, (label, returns, r_min, r_max, tau) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"sampled_returns": returns, "r_min": r_min, "r_max": r_max, "tau": tau}
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        try:
            compare_outputs(where, ("zeta",), expected, got)
        except ExerciseError as err:
            hint = slip_hint(("zeta",), expected, got, _zeta_variants(**copy.deepcopy(args)))
            raise ExerciseError(f"{err}{hint}") from None
    return f"{check}: passed on {len(cases)} random cases"
