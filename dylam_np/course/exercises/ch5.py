"""Chapter 5's exercises: Lunar Lander's ten components, the first step at 200, the rescaled tau,
and which of DyLam's weights rise and fall over a run.

Each ``check_*`` runs the student's function and the library's on the same seeded inputs
(``checking.py`` says how); ``REFERENCES`` maps each to the library code it compares with."""
import copy

import numpy as np

from .checking import REFERENCES, ExerciseError, call_checked, compare_outputs, run_cases

from ...experiments import arms, measures as _measures


# ---- ch5 exercises (round 2)
# Chapter 5's checkable pieces, each against its home in the library: Lunar Lander's ten
# reward components of an episode (envs.lunar_lander_strat.LunarLanderStrat.potential and
# reward_vector, whose nine potential differences telescope), the first step at which a
# run's 100-episode mean return reaches 200 (measures.episode_facts, what facts.json
# records), and Fig. 18's rescaled tau (experiments.gradient_steps and tau_for_run).


#: Gymnasium's Lunar Lander actions that fire an engine: 1 and 3 the side engines, 2 the main.
_SIDE, _MAIN = (1, 3), 2


def _ref_lunar_rewards(obs, actions, terminated, landed):
    import warnings
    with warnings.catch_warnings():  # Box2D's SWIG types warn on import; imported when needed
        warnings.simplefilter("ignore", DeprecationWarning)
        from envs.lunar_lander_strat import LunarLanderStrat
    phi_prev = LunarLanderStrat.potential(obs[0], side_on=0.0, main_on=0.0)  # as reset() does
    rows = []
    for t, action in enumerate(actions):
        phi = LunarLanderStrat.potential(obs[t + 1], side_on=float(action in _SIDE),
                                         main_on=float(action == _MAIN))
        last = t == len(actions) - 1
        rows.append(LunarLanderStrat.reward_vector(None, phi, phi_prev, terminated and last,
                                                   landed and last))
        phi_prev = phi
    return np.array(rows)


def _ref_first_reach(steps, returns, target, window):
    metrics = {"step": np.asarray(steps), "original_return": np.asarray(returns, dtype=float)}
    facts = _measures.episode_facts(metrics, window=window, targets=(target,))
    return facts["first_reach"][f"{target:g}"]


def _ref_rescaled_tau(tau, thesis_run, run):
    updates = arms.gradient_steps(**thesis_run)
    run_updates = arms.gradient_steps(**run)
    return updates, run_updates, arms.tau_for_run(tau, updates, run_updates)


def _ref_weight_shift(lam):
    from ..ch5 import phase_weights  # what Fig. 16's table prints: 0-20% and 80-100% of the rows
    names = [str(i) for i in range(lam.shape[1])]
    weights = {"step": np.arange(len(lam)), **{f"lambda_{c}": lam[:, i] for i, c in enumerate(names)}}
    return phase_weights(weights, names, 0.8, 1.0) - phase_weights(weights, names, 0.0, 0.2)


REFERENCES.update({
    "check_lunar_rewards": _ref_lunar_rewards,
    "check_first_reach": _ref_first_reach,
    "check_rescaled_tau": _ref_rescaled_tau,
    "check_weight_shift": _ref_weight_shift,
})


def _lunar_episode(rng, T, actions=None):
    """Observations o_0..o_T of a made-up episode (x, y, vx, vy, angle, omega, two legs 0/1)
    and its T actions: not physics, but every entry the ten components read."""
    obs = rng.normal(0.0, 0.6, (T + 1, 8))
    obs[:, 1] = np.abs(obs[:, 1]) + np.linspace(1.4, 0.0, T + 1)  # starts high, comes down
    obs[:, 6:] = (rng.uniform(size=(T + 1, 2)) < np.linspace(0, 0.8, T + 1)[:, None]) * 1.0
    return obs, (rng.integers(0, 4, T) if actions is None else np.asarray(actions))


def check_lunar_rewards(fn, seed=0):
    """``fn(obs, actions, terminated, landed) -> rewards``: the ten components of Section 5.1.2,
    step by step, for one episode of LunarLanderStrat.

    ``obs[T + 1, 8]`` holds Gymnasium's observations ``o_0`` (after ``reset``) to ``o_T``,
    each ``(x, y, vx, vy, angle, omega, leg_left, leg_right)``; ``actions[T]`` the actions
    (0 none, 1 left engine, 2 main engine, 3 right engine; ``actions[t]`` led from ``o_t`` to
    ``o_{t+1}``); ``terminated`` whether the episode ended by termination (a crash, leaving
    the screen or coming to rest) rather than by the time limit; ``landed`` whether it came to
    rest. Returns ``rewards[T, 10]``: per step ``phi(s_t) - phi(s_{t-1})`` of the nine
    potentials ``-|x|, -|y|, -|vx|, -|vy|, -|angle|, -(side engine fired), -(main engine
    fired), leg_left, leg_right`` (the engines count as off at ``o_0``), then Land: +1 on the
    last step of a landing, -1 on the last step of any other termination, 0 otherwise.
    Compared with ``LunarLanderStrat.potential`` and ``reward_vector``, entry by entry.
    """
    rng = np.random.default_rng(seed)
    cases = []
    for label, T, actions, terminated, landed in [
            ("T=30, a crash", 30, None, True, False),
            ("T=25, a landing", 25, None, True, True),
            ("T=40, cut by the time limit: Land stays 0", 40, None, False, False),
            ("T=1, the main engine on the first step (off at reset)", 1, [2], True, False),
            ("T=6, only the side engines", 6, [1, 3, 3, 1, 0, 3], True, False),
            ("T=5, no engine", 5, [0, 0, 0, 0, 0], True, True)]:
        obs, acts = _lunar_episode(rng, T, actions)
        cases.append((label, {"obs": obs, "actions": acts, "terminated": terminated,
                              "landed": landed}))
    return run_cases("check_lunar_rewards", fn, cases, REFERENCES["check_lunar_rewards"],
                     ("rewards",), atol=1e-12)


def _learning_curve(rng, n, start, end, noise, spread=1.0):
    """``n`` episodes whose return rises from ``start`` to ``end``, and the (increasing,
    unevenly spaced) steps at which they end, as four environments' episodes do."""
    returns = np.linspace(start, end, n) + noise * rng.standard_normal(n)
    steps = np.cumsum(rng.integers(int(60 * spread), int(1000 * spread), n)) // 4
    return steps, returns


def check_first_reach(fn, seed=0):
    """``fn(steps, returns, target, window) -> step or None``: the step at which the mean
    return of the last ``window`` episodes first reaches ``target`` (``>=``).

    ``steps[n]`` are the steps at which the run's ``n`` episodes ended, in order, and
    ``returns[n]`` their returns. Only full windows count: the mean at episode ``k`` (counting
    from 0) is that of episodes ``k - window + 1`` to ``k``, defined from ``k = window - 1`` on.
    Returns ``steps[k]`` at the first such ``k`` whose mean is ``>= target``, or None if none
    is (also when the run has fewer than ``window`` episodes). Compared with
    ``experiments.measures.episode_facts``, the ``first_reach`` that ``facts.json`` records.
    """
    check = "check_first_reach"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    lucky = _learning_curve(rng, 600, -150.0, 280.0, 30.0)
    lucky[1][:3] = 260.0  # a lucky start: partial windows must not count
    exact = np.concatenate([np.full(150, 100.0), np.full(300, 200.0)])  # integers: exact means
    cases = [("1,000 episodes rising to about 240, window 100",
              *_learning_curve(rng, 1000, -200.0, 240.0, 40.0), 200.0, 100),
             ("never reaches the target", *_learning_curve(rng, 500, -200.0, 150.0, 20.0),
              200.0, 100),
             ("three lucky first episodes above 200: partial windows do not count", *lucky,
              200.0, 100),
             ("the mean reaches exactly 200: >= counts", np.arange(1, 451) * 400, exact,
              200.0, 100),
             ("50 episodes, fewer than the window", *_learning_curve(rng, 50, 250.0, 300.0, 5.0),
              200.0, 100),
             ("window 1: the first episode at the target",
              *_learning_curve(rng, 80, -50.0, 120.0, 30.0), 100.0, 1),
             ("a landing rate: 0/1 flags, target 0.9, window 20",
              np.arange(1, 301) * 250, (rng.uniform(size=300) < np.linspace(0.2, 1.0, 300)) * 1.0,
              0.9, 20)]
    for k, (label, steps, returns, target, window) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"steps": steps, "returns": returns, "target": target, "window": window}
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        if got is None or expected is None:
            if got is None and expected is None:
                continue
            if expected is None:
                hint = (" (return None when the mean never reaches it)"
                        if isinstance(got, (int, float, np.number)) and got < 0 else "")
                raise ExerciseError(f"{where}: first is {got!r}, expected None: no mean of "
                                    f"{window} episodes reaches {target:g}{hint}")
            raise ExerciseError(f"{where}: first is None, expected step {expected:,}")
        hint = ""
        index = int(np.searchsorted(steps, expected))
        if isinstance(got, (int, np.integer)) and got == index:
            hint = f" (that is the episode's index, {index}; return its step, steps[{index}])"
        try:
            compare_outputs(where, ("first",), expected, got, rtol=0.0, atol=0.0)
        except ExerciseError as err:
            raise ExerciseError(str(err) + hint) from None
    return f"{check}: passed on {len(cases)} random cases"


def check_rescaled_tau(fn, seed=0):
    """``fn(tau, thesis_run, run) -> (updates, run_updates, tau_run)``: Eq. 4.5's smoothing
    factor ``tau`` carried from the thesis's runs to a run of another length.

    ``thesis_run`` and ``run`` are dicts of ``total_steps``, ``learning_starts`` (the warm-up,
    without gradient steps) and ``env_steps_per_update``. DDPG updates DyLam's weights once
    per gradient step, so ``updates`` and ``run_updates`` are each run's gradient steps:
    ``(total_steps - learning_starts) // env_steps_per_update``, whole steps. ``tau_run`` gives
    the time constant ``1 / (1 - tau)`` the same share of ``run_updates`` as ``tau``'s has of
    ``updates``. Compared with ``experiments.arms.gradient_steps`` and ``experiments.arms.tau_for_run``
    (the updates exactly, ``tau_run`` to 1e-13).
    """
    check = "check_rescaled_tau"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)

    def run(total, warm_up, every):
        return {"total_steps": total, "learning_starts": warm_up, "env_steps_per_update": every}

    thesis = dict(arms.THESIS_SOCCER_RUN)
    ablation = run(arms.ABLATION_STEPS, 10_000, 4)
    cases = [("Table 2's tau, the thesis's ~8M-step runs to the ablation's 300k", 0.99999,
              thesis, ablation),
             ("the same run: tau unchanged", 0.99999, thesis, dict(thesis)),
             ("a run half the thesis's length: 1 - tau doubles", 0.99999, thesis,
              run(4_050_000, 100_000, 20)),
             ("a run longer than the thesis's: tau closer to 1", 0.9999, thesis,
              run(16_000_000, 100_000, 20)),
             ("300,001 steps: whole gradient steps only", 0.99999, thesis,
              run(300_001, 10_000, 4)),
             ("no warm-up, one environment step per update", 0.999, run(1_000_000, 0, 1),
              run(250_000, 0, 1))]
    total = int(rng.integers(200_000, 2_000_000))
    cases.append((f"{total:,} steps, a random warm-up and update rate",
                  round(float(rng.uniform(0.99, 0.9999)), 5), thesis,
                  run(total, int(rng.integers(0, 50_000)), int(rng.integers(1, 9)))))
    for k, (label, tau, thesis_run, this_run) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"tau": tau, "thesis_run": thesis_run, "run": this_run}
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        compare_outputs(where, ("updates", "run_updates", "tau_run"), expected, got,
                        rtol=0.0, atol=1e-13)
    return f"{check}: passed on {len(cases)} random cases"


def _weight_shift_slips(lam):
    """The weight shift's known slips: each ``(change, what)``."""
    n = len(lam)
    early, late = lam[:int(0.2 * n)].mean(axis=0), lam[int(0.8 * n):].mean(axis=0)
    # first: where round() and int() cut the rows differently, a round() answer can equal
    # the last row minus the first (T = 7), and would be named as that
    return [(lam[round(0.8 * n):].mean(axis=0) - lam[:max(1, round(0.2 * n))].mean(axis=0),
             "the fifths cut with round() instead of int(): the first fifth is rows 0 to "
             "int(0.2 n) - 1, the last rows int(0.8 n) to n - 1"),
            (lam[-1] - lam[0],
             "the last row minus the first: the change is between the *means* of the first and "
             "the last fifth of the rows, since the weights jitter from one update to the next "
             "and the first row is the uniform 1/N of a queue not yet full"),
            (lam[n // 2:].mean(axis=0) - lam[:n // 2].mean(axis=0),
             "halves instead of fifths: the first fifth is rows 0 to int(0.2 n) - 1, the last "
             "rows int(0.8 n) to n - 1"),
            (late / early, "a ratio: the change is the difference late - early, which stays "
                           "finite for a weight that starts at 0")]


def _weight_rows(rng, T, N, kind):
    """``T`` rows of ``N`` made-up DyLam weights (each row sums to 1) with trends of ``kind``."""
    t = np.linspace(0.0, 1.0, T)[:, None]
    slopes = rng.uniform(-2.0, 2.0, N)
    logits = slopes * t + 0.3 * rng.standard_normal((T, N))
    if kind == "annulled":
        logits[1:, 0] = -np.inf                      # component 0 at 0 after the first row
    lam = np.exp(logits - logits.max(axis=1, keepdims=True))
    lam /= lam.sum(axis=1, keepdims=True)
    if kind != "spike":
        lam[0] = 1.0 / N                             # the uniform weights of a queue not yet full
    else:
        lam[-1] = np.eye(N)[int(np.argmin(slopes))]  # the last row says the opposite of the trend
    return lam


def check_weight_shift(fn, seed=0):
    """``fn(lam) -> change``: how much each of DyLam's weights moved over a run.

    ``lam[T, N]`` holds the weights in force at a run's ``T`` summary steps, in order (the
    ``lambda_*`` columns of a shipped ``weights.csv``); returns ``change[N]``, each component's
    mean weight over the last fifth of the rows (rows ``int(0.8 T)`` to ``T - 1``) minus its
    mean over the first fifth (rows 0 to ``int(0.2 T) - 1``). Compared with
    ``course.ch5.phase_weights``, which prints Fig. 16's early and late weights.
    """
    rng = np.random.default_rng(seed)
    cases = []
    for label, T, N, kind in [("T=200, N=10, as weights.csv", 200, 10, "trend"),
                              ("T=50, N=3", 50, 3, "trend"),
                              ("T=7, N=4: fifths of one row and of two", 7, 4, "trend"),
                              ("T=40, N=4, component 0 annulled after the first row", 40, 4,
                               "annulled"),
                              ("T=30, N=5, a last row against the trend", 30, 5, "spike")]:
        cases.append((label, {"lam": _weight_rows(rng, T, N, kind)}))
    return run_cases("check_weight_shift", fn, cases, REFERENCES["check_weight_shift"],
                     ("change",), atol=1e-12, slips=_weight_shift_slips)
