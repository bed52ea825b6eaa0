"""Chapter 4's exercises on DyLam: Eqs. 4.5-4.7, the weighted advantage, DyLam's update, DyLam in the loop; and Appendix D's: the weighted advantage with per-component normalisation, DyLam's floor.

Each ``check_*`` runs the student's function and the library's on the same seeded inputs
(``checking.py`` says how) and, on a mismatch, names the known slip the answer makes
(``ch4_slips.py``); ``REFERENCES`` maps each to the library code it compares with."""
import copy

import numpy as np

from ... import theory
from .checking import (REFERENCES, ExerciseError, call_checked, compare_outputs,
                       method_of, run_cases)
from .ch4_slips import (SlipWatch, advantage_slips, component_slips, inverse_score_slips,
                        smooth_slips, weights_slips)
from ...core.ppo import weighted_advantage as _lib_weighted
from ...weighting import DyLam, dynamic_weights, inverse_score, smooth_returns


REFERENCES.update({
    "check_smooth_returns": smooth_returns,
    "check_inverse_score": inverse_score,
    "check_dynamic_weights": dynamic_weights,
    "check_weighted_advantage": lambda adv, lam: _lib_weighted(adv, lam, "weighted"),
    "check_dylam_update": lambda *args: DyLam(*args, keep_history=False),
})
def check_smooth_returns(fn, seed=0):
    """``fn(r_bar_prev, r_t, tau) -> r_bar``, Eq. (4.5): ``Rbar_t = R_t + tau (Rbar_{t-1} - R_t)``.

    ``r_bar_prev`` and ``r_t`` are ``(N,)``, ``tau`` a float in [0, 1); returns ``(N,)``.
    """
    rng = np.random.default_rng(seed)
    cases = [(f"N={n}, tau={tau}", {"r_bar_prev": rng.normal(0, 10, n),
                                     "r_t": rng.normal(0, 10, n), "tau": tau})
             for n, tau in [(3, 0.995), (1, 0.0), (2, 0.9), (4, 0.3)]]
    same = rng.normal(0, 10, 3)
    cases.append(("N=3, r_bar_prev == r_t", {"r_bar_prev": same, "r_t": same.copy(), "tau": 0.8}))
    return run_cases("check_smooth_returns", fn, cases, REFERENCES["check_smooth_returns"], ("r_bar",),
                     slips=smooth_slips)


def check_inverse_score(fn, seed=0):
    """``fn(r_bar, r_min, r_max) -> zeta``, Eq. (4.6): ``(R_max - Rbar) / (R_max - R_min)``
    clipped to [0, 1]. All ``(N,)``, ``r_max > r_min``."""
    rng = np.random.default_rng(seed)
    cases = []
    for label, n, where in [("N=3, inside the ranges", 3, (0.05, 0.95)), ("N=1", 1, (0.0, 1.0)),
                            ("N=4, some below R_min, some above R_max", 4, (-0.5, 1.5)),
                            ("N=2, negative ranges", 2, (0.0, 1.0))]:
        r_min = rng.uniform(-300, -200, n) if "negative" in label else rng.uniform(-5, 5, n)
        r_max = r_min + rng.uniform(1, 100, n)
        r_bar = r_min + (r_max - r_min) * rng.uniform(*where, n)
        if n == 4:
            r_bar[0], r_bar[1] = r_min[0] - 3.0, r_max[1] + 3.0
        cases.append((label, {"r_bar": r_bar, "r_min": r_min, "r_max": r_max}))
    lo, hi = np.array([0.0, -1.0]), np.array([1.0, 2.0])
    cases.append(("N=2, exactly at R_min and at R_max", {"r_bar": np.array([0.0, 2.0]),
                                                          "r_min": lo, "r_max": hi}))
    return run_cases("check_inverse_score", fn, cases, REFERENCES["check_inverse_score"], ("zeta",),
                     slips=inverse_score_slips)


def check_dynamic_weights(fn, seed=0):
    """``fn(zeta, eps) -> lam``, Eq. (4.7): ``(e^zeta_i - 1) / (sum_j (e^zeta_j - 1) + eps)``.

    ``zeta`` is ``(N,)`` in [0, 1] and ``eps`` a small positive float (the project's
    ``+ eps``, docs/errata.md); returns ``(N,)``.
    """
    rng = np.random.default_rng(seed)
    cases = [("N=3", rng.uniform(0, 1, 3), 1e-4), ("N=1", np.array([0.7]), 1e-4),
             ("N=3, every component mastered (zeta = 0)", np.zeros(3), 1e-4),
             ("N=4, one mastered", np.r_[0.0, rng.uniform(0, 1, 3)], 1e-4),
             ("N=2, nothing learned (zeta = 1)", np.ones(2), 1e-4),
             ("N=4, eps=0.1", rng.uniform(0, 1, 4), 0.1)]
    cases = [(label, {"zeta": z, "eps": eps}) for label, z, eps in cases]
    return run_cases("check_dynamic_weights", fn, cases, REFERENCES["check_dynamic_weights"], ("lam",),
                     slips=weights_slips)


def check_weighted_advantage(fn, seed=0):
    """``fn(advantages, lam) -> rhat``, Eq. (4.12) as PPO trains on it.

    ``advantages[B, N]``, ``lam[N]``; ``rhat = sum_i lam_i A_i`` (``[B]``), then normalised
    over the batch: ``(rhat - mean) / (std + 1e-8)``, with NumPy's ``std`` (ddof = 0).
    """
    rng = np.random.default_rng(seed)
    cases = [(f"B={b}, N={n}{note}", {"advantages": scale * rng.standard_normal((b, n)),
                                       "lam": rng.dirichlet(np.ones(n))})
             for b, n, scale, note in [(8, 3, 1.0, ""), (1, 1, 1.0, ": one row"),
                                       (5, 1, 2.0, ""), (16, 4, 100.0, ", large advantages")]]
    cases.append(("B=6, N=2, a zero weight", {"advantages": rng.standard_normal((6, 2)),
                                               "lam": np.array([0.0, 1.0])}))
    cases.append(("B=4, N=2, every row the same (std 0)",
                  {"advantages": np.tile([1.0, 2.0], (4, 1)), "lam": np.array([0.25, 0.75])}))
    return run_cases("check_weighted_advantage", fn, cases, REFERENCES["check_weighted_advantage"], ("rhat",),
                     slips=advantage_slips)
def check_dylam_update(cls, seed=0):
    """``cls(r_min, r_max, queue_len, tau, eps)``: a DyLam of your own, Eqs. (4.5)-(4.7).

    ``obj.add_episode(returns)`` takes one episode's return ``(N,)`` into a queue of the last
    ``queue_len``; ``obj.update()`` returns the weights ``(N,)``: uniform, 1/N, until the
    queue is full, then from its mean ``R_t``: ``Rbar`` (Eq. 4.5; the first one is ``R_t``
    itself), ``zeta`` (4.6), ``lam`` (4.7). Compared after every ``update()`` with
    ``weighting.DyLam`` on streams of episodes, with 0 to 2 updates after each; a mismatch
    names the slip of ``ch4_slips.DYLAM_SLIPS`` whose weights yours have had throughout.
    """
    if not callable(cls):
        raise ExerciseError(f"check_dylam_update needs your class, got a {type(cls).__name__}")
    rng = np.random.default_rng(seed)
    cases = [("N=3, E=10, tau=0.995 as for Lunar Lander", 3, 10, 0.995, 1e-4, 60),
             ("N=1, E=1, tau=0: no smoothing", 1, 1, 0.0, 1e-4, 15),
             ("N=2, E=3, tau=0.5, eps=0.01", 2, 3, 0.5, 1e-2, 30),
             ("N=4, E=5, tau=0.9", 4, 5, 0.9, 1e-4, 40),
             ("N=3, E=4, tau=0.8, the caller reuses its returns array", 3, 4, 0.8, 1e-4, 25)]
    for k, (label, n, E, tau, eps, n_episodes) in enumerate(cases, 1):
        where = f"check_dylam_update failed on case {k} of {len(cases)} ({label})"
        r_min = rng.uniform(-5, 0, n)
        r_max = r_min + rng.uniform(1, 10, n)
        args = {"r_min": r_min, "r_max": r_max, "queue_len": E, "tau": tau, "eps": eps}
        ref = REFERENCES["check_dylam_update"](*copy.deepcopy(list(args.values())))
        obj = call_checked(where, cls, args)
        _drive_dylam(where, ref, obj, rng, r_min, r_max, n_episodes, 1.3, SlipWatch(args),
                     "reuses" in label)
    return f"check_dylam_update: passed on {len(cases)} random cases"


def _drive_dylam(where, ref, obj, rng, r_min, r_max, n_episodes, top, watch, reuse=False):
    """Feed the library's DyLam ``ref``, the student's ``obj`` and the known slips ``watch``
    (a ``SlipWatch``) the same stream of episodes, each component drifting noisily from near
    ``R_min`` to ``top`` of its range, with 0 to 2 ``update()`` calls after each, and compare
    the weights after every update, naming the slip on a mismatch. With ``reuse`` every
    episode's returns come in the same array, overwritten (as a caller that reuses its
    buffer does)."""
    n = len(r_min)
    add, update = method_of(where, obj, "add_episode"), method_of(where, obj, "update")
    start, speed = rng.uniform(-0.3, 0.5, n), rng.uniform(0.5, 2.0, n)
    buffer, updates = np.zeros(n), 0
    for episode in range(n_episodes + 1):
        if episode:
            level = start + (top - start) * (episode / n_episodes) ** speed
            returns = r_min + (r_max - r_min) * (level + 0.2 * rng.standard_normal(n))
            if reuse:
                buffer[...] = returns
                returns = buffer
            ref.add_episode(returns.copy())
            watch.add_episode(returns)
            call_checked(where + f", episode {episode}", add, {"returns": returns})
        for _ in range(1 if episode == 0 else rng.choice(3, p=[0.3, 0.55, 0.15])):
            updates += 1
            step = f"{where}, update {updates} after {episode} episode" + "s" * (episode != 1)
            _compare_weights(step, ref.update(), call_checked(step, update, {}), watch)


def _compare_weights(where, expected, got, watch):
    """``compare_outputs`` of one update's weights, with the slip ``watch`` names if wrong."""
    hint = watch.hint(expected, got)
    try:
        compare_outputs(where, ("weights",), expected, got)
    except ExerciseError as err:
        raise ExerciseError(f"{err}{hint}") from None
# ---- ch4 exercises ---------------------------------------------------------------------------
# Chapter 4's build-it exercises beyond Eqs. 4.5-4.7: your DyLam steering the tiny training
# loop of its section "DyLam in the loop" (theory.weighted_policy_ascent), and Eqs. 4.10-4.11,
# DDPG's critic and actor losses for an N-head critic, against dylam_np.ddpg. Also
# ``solution_source``, which prints a solution under the name of the notebook's stub (my_*).


REFERENCES.update({
    "check_dylam_in_the_loop": lambda *args: DyLam(*args, keep_history=False),
})

#: The loop of ch4's "DyLam in the loop": Eq. 2.7 ascent (step 3) on Theorem 4.1.1's exact
#: gradient, 10 sampled episodes per iteration into the weighting, skills of 3 actions.
_LOOP = {"step_size": 3.0, "n_episodes": 10}


def _first_reaching(values, level=0.9):
    """The first row at which each column of ``values`` reaches ``level`` (-1: never)."""
    hit = values >= level
    return np.where(hit.any(axis=0), hit.argmax(axis=0), -1)


class _InTheLoop:
    """The student's DyLam as ``weighted_policy_ascent`` sees it: each call checked (an
    exception, a changed input), each ``update()`` compared with the reference fed the
    same episodes, so a wrong weight is reported at the iteration where it first appears,
    with the known slip it matches (``watch``). Every episode's returns reach the student's
    ``add_episode`` in one array, overwritten for the next episode, as a caller that reuses
    its buffer does: a queue that keeps that array instead of a copy is caught."""

    def __init__(self, where, obj, shadow, watch):
        self.where, self.shadow, self.watch, self.iteration = where, shadow, watch, 0
        self._add = method_of(where, obj, "add_episode")
        self._update = method_of(where, obj, "update")
        self.buffer = None

    def add_episode(self, returns):
        self.shadow.add_episode(returns.copy())
        if self.buffer is None:
            self.buffer = np.array(returns, dtype=np.float64)
        self.buffer[...] = returns
        self.watch.add_episode(self.buffer)
        call_checked(f"{self.where}, iteration {self.iteration}", self._add,
                     {"returns": self.buffer})

    def update(self):
        step = f"{self.where}, iteration {self.iteration}"
        got = call_checked(step, self._update, {})
        _compare_weights(step, self.shadow.update(), got, self.watch)
        self.iteration += 1
        return got


def check_dylam_in_the_loop(cls, seed=0):
    """``cls(r_min, r_max, queue_len, tau, eps)``: your DyLam (the class of
    ``check_dylam_update``) steering the training loop of Chapter 4's "DyLam in the loop".

    ``theory.dylam_loop.weighted_policy_ascent`` on ``theory.examples.skills_mdp`` (10 sampled
    episodes per iteration into ``add_episode``, then ``update()``, then one ascent step
    with your weights), with the ranges [0, 1] of a skill's 0-or-1 return, except in case 3,
    whose ranges the returns pass at both ends, so that Eq. 4.6's clip binds. Each episode's
    returns come in one array that the loop overwrites for the next episode (keep a copy).
    Each update is compared with ``weighting.DyLam`` fed the same episodes; at the end, the
    iteration at which each skill's success probability first reaches 0.9 with those of the
    same loop run with ``weighting.DyLam``. With ``seed=0`` case 1 is the notebook's loop,
    whose skills reach 0.9 at iterations 26, 71 and 135.
    """
    check = "check_dylam_in_the_loop"
    if not callable(cls):
        raise ExerciseError(f"{check} needs your class, got a {type(cls).__name__}")
    cases = [("the notebook's loop: skills (1, 3, 6), E=10, tau=0.9", (1, 3, 6), 10, 0.9, 1e-4,
              400, seed, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)),
             ("skills (1, 3, 6), E=1, tau=0: the weights follow the last episode", (1, 3, 6),
              1, 0.0, 1e-4, 150, seed + 1, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)),
             ("skills (1, 2), E=25, tau=0.5, eps=0.01, ranges [0, 0.6] and [0.2, 1], which the "
              "returns pass: the queue is full from the third iteration on", (1, 2), 25, 0.5,
              1e-2, 100, seed + 2, (0.0, 0.2), (0.6, 1.0))]
    for k, (label, lengths, E, tau, eps, n_iterations, loop_seed, r_min, r_max) in enumerate(
            cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        mdp = theory.skills_mdp(lengths, n_actions=3, gamma=0.99)
        args = {"r_min": np.array(r_min), "r_max": np.array(r_max), "queue_len": E, "tau": tau,
                "eps": eps}
        loop = dict(_LOOP, n_iterations=n_iterations, seed=loop_seed)

        def reference():
            return REFERENCES[check](*copy.deepcopy(list(args.values())))

        yours = _InTheLoop(where, call_checked(where, cls, args), reference(), SlipWatch(args))
        got = _first_reaching(theory.weighted_policy_ascent(mdp, yours, **loop).expected_returns)
        expected = _first_reaching(theory.weighted_policy_ascent(mdp, reference(), **loop)
                                   .expected_returns)
        if not np.array_equal(got, expected):
            raise ExerciseError(f"{where}: with your class the skills first reach a success "
                                f"probability of 0.9 at iterations {got.tolist()}, expected "
                                f"{expected.tolist()} (-1: never)")
    return f"{check}: passed on {len(cases)} random cases"


# ---- ch4 exercises (round 2) ----------------------------------------------------------------
# Chapter 4's two departures of the lunar preset from the thesis, as build-it exercises: Eq.
# 4.12 with each component's advantage standardised before the weighting
# (adv_norm="component"), and DyLam with a floor under every weight (docs/errata.md 37).

REFERENCES.update({
    "check_component_advantage": lambda adv, lam: _lib_weighted(adv, lam, "component"),
    "check_dylam_floor": lambda *args: DyLam(*args[:5], keep_history=False, floor=args[5]),
})


def check_component_advantage(fn, seed=0):
    """``fn(advantages, lam) -> rhat``, Eq. (4.12) as the lunar preset trains on it
    (``core.ppo.weighted_advantage(..., "component")``).

    ``advantages[B, N]``, ``lam[N]``. First standardise each column over the batch,
    ``z_i = (A_i - mean(A_i)) / (std(A_i) + 1e-8)``; then ``rhat = sum_i lam_i z_i``
    (``[B]``), normalised over the batch as in ``check_weighted_advantage``:
    ``(rhat - mean) / (std + 1e-8)``. NumPy's ``std`` (ddof = 0) throughout.
    """
    rng = np.random.default_rng(seed)
    cases = [("B=8, N=3", rng.standard_normal((8, 3)), rng.dirichlet(np.ones(3))),
             ("B=1, N=1: one row", rng.standard_normal((1, 1)), np.array([1.0])),
             ("B=16, N=4, columns whose spreads differ by 10^5",
              rng.standard_normal((16, 4)) * np.array([1e-3, 1.0, 10.0, 100.0]),
              rng.dirichlet(np.ones(4))),
             ("B=6, N=2, a zero weight", rng.standard_normal((6, 2)), np.array([0.0, 1.0])),
             ("B=5, N=3, a column that never varies (std 0)",
              np.column_stack([rng.standard_normal(5), np.full(5, 1.5), rng.standard_normal(5)]),
              np.array([0.5, 0.3, 0.2])),
             ("B=32, N=10, Lunar Lander's shape, a floor of 0.02 under the weights",
              rng.standard_normal((32, 10)) * rng.uniform(0.05, 0.6, 10),
              0.8 * rng.dirichlet(np.ones(10)) + 0.02)]
    cases = [(label, {"advantages": adv, "lam": lam}) for label, adv, lam in cases]
    return run_cases("check_component_advantage", fn, cases, REFERENCES["check_component_advantage"], ("rhat",),
                     slips=component_slips)


def check_dylam_floor(cls, seed=0):
    """``cls(r_min, r_max, queue_len, tau, eps, floor)``: your DyLam (``check_dylam_update``'s
    class) with a floor under every weight, as ``weighting.DyLam(..., floor=...)``.

    Until the queue is full the weights are uniform, 1/N, as before; from then on each
    ``update()`` computes Eq. 4.7's ``lam`` and returns ``(1 - N floor) lam + floor``. Every
    weight is then at least ``floor``, and when every component is mastered (``lam`` all 0)
    each is exactly ``floor``. ``floor`` is in [0, 1/N); 0 is DyLam without a floor.
    Compared after every ``update()`` with the library's ``DyLam`` on streams of episodes
    that drift from near ``R_min`` to past ``R_max``, with 0 to 2 updates after each.
    """
    check = "check_dylam_floor"
    if not callable(cls):
        raise ExerciseError(f"{check} needs your class, got a {type(cls).__name__}")
    rng = np.random.default_rng(seed)
    cases = [("N=10, E=10, tau=0, floor=0.02: the lunar preset", 10, 10, 0.0, 0.02, 50),
             ("N=3, E=4, tau=0.9, floor=0: no floor", 3, 4, 0.9, 0.0, 30),
             ("N=2, E=3, tau=0.5, floor=0.25", 2, 3, 0.5, 0.25, 30),
             ("N=4, E=5, tau=0.8, floor=0.2: N floor = 0.8, every component mastered at the "
              "end", 4, 5, 0.8, 0.2, 40),
             ("N=1, E=2, tau=0, floor=0.5", 1, 2, 0.0, 0.5, 15)]
    for k, (label, n, E, tau, floor, n_episodes) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        r_min = rng.uniform(-5, 0, n)
        r_max = r_min + rng.uniform(1, 10, n)
        args = {"r_min": r_min, "r_max": r_max, "queue_len": E, "tau": tau, "eps": 1e-4,
                "floor": floor}
        ref = REFERENCES[check](*copy.deepcopy(list(args.values())))
        obj = call_checked(where, cls, args)
        _drive_dylam(where, ref, obj, rng, r_min, r_max, n_episodes, 1.6,  # well past R_max
                     SlipWatch(args, floor=floor))
    return f"{check}: passed on {len(cases)} random cases"
