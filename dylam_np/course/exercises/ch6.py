"""Chapter 6's exercise: DyLam with ranges estimated from the data.

Each ``check_*`` runs the student's function and the library's on the same seeded inputs
(``checking.py`` says how); ``REFERENCES`` maps each to the library code it compares with."""
import copy

import numpy as np

from ... import theory
from .checking import REFERENCES, ExerciseError, call_checked, compare_outputs, method_of
from ...weighting import DyLam, dynamic_weights, inverse_score


# ---- ch6 exercises (round 2)
# Chapter 6's exercise 1, Section 6.3's limitation: DyLam with ranges that widen to take in
# the queue means it sees. The checker runs the student's class in Chapter 4's loop and on
# streams of made-up returns, and checks what the exercise asks of it: with the designer's
# range [0, 1] on returns of 0 and 1 it is DyLam (weighting.DyLam), update by update; a
# component that has not succeeded once has zeta = 1; the range holds every queue mean seen
# and is at least min_width wide; the weights are Eqs. 4.6-4.7 (weighting.inverse_score and
# dynamic_weights) of that range. Then every update against RangesFromData, the reference.


class RangesFromData(DyLam):
    """DyLam whose range ``[R_min, R_max]`` for each component widens to the smallest and the
    largest queue mean seen so far, and is never narrower than ``min_width``: the reference
    of ``check_ranges_from_data`` (Chapter 6, exercise 1). With ``r_min`` and ``r_max`` it
    starts from the designer's range; without, from the first full queue's mean."""

    def __init__(self, n, r_min=None, r_max=None, min_width=1e-3, queue_len=10, tau=0.9,
                 eps=1e-4):
        from_data = r_min is None
        super().__init__(np.zeros(n) if from_data else r_min, np.ones(n) if from_data else r_max,
                         queue_len, tau, eps, keep_history=False)
        if from_data:  # nothing seen yet: the first full queue sets the range
            self.r_min, self.r_max = np.full(self.n, np.inf), np.full(self.n, -np.inf)
        self.min_width = float(min_width)

    def update(self):
        if len(self.queue) == self.queue_len:  # the queue mean R_t that DyLam.update uses
            r_t = np.mean(self.queue, axis=0)
            self.r_min = np.minimum(self.r_min, r_t)
            self.r_max = np.maximum(np.maximum(self.r_max, r_t), self.r_min + self.min_width)
        return super().update()


REFERENCES.update({"check_ranges_from_data": RangesFromData})


def _attribute(where, obj, name, n):
    value = getattr(obj, name, None)
    if value is None:
        raise ExerciseError(f"{where}: your object has no {name} after a full queue's update "
                            "(keep DyLam's r_bar and your range in r_min and r_max)")
    value = np.asarray(value, dtype=np.float64)
    if value.shape != (n,):
        raise ExerciseError(f"{where}: your {name} has shape {value.shape}, expected ({n},)")
    return value


class _RangesWatch:
    """The student's class as the loop (or a stream of returns) sees it: each call checked,
    and after each update the exercise's properties, then the reference's weights and range."""

    def __init__(self, where, obj, ref, args, dylam=None, successes=False):
        self.where, self.ref, self.dylam, self.successes = where, ref, dylam, successes
        self.n, self.E = args["n"], args["queue_len"]
        self.min_width, self.eps = args["min_width"], args["eps"]
        self._add = method_of(where, obj, "add_episode")
        self._update = method_of(where, obj, "update")
        self.obj, self.returns, self.means, self.updates = obj, [], [], 0

    def add_episode(self, returns):
        self.ref.add_episode(returns.copy())
        if self.dylam is not None:
            self.dylam.add_episode(returns.copy())
        self.returns.append(np.array(returns, dtype=np.float64))
        call_checked(f"{self.where}, update {self.updates + 1}", self._add, {"returns": returns})

    def update(self):
        self.updates += 1
        step = f"{self.where}, update {self.updates}"
        got = call_checked(step, self._update, {})
        expected = self.ref.update()
        if self.dylam is not None:
            compare_outputs(step + " (the designer's range [0, 1] never widens on returns of 0 "
                            "and 1, so your weights must be DyLam's)", ("weights",),
                            self.dylam.update(), got)
        if len(self.returns) >= self.E:  # a full queue: the range is the data's from now on
            self.means.append(np.mean(self.returns[-self.E:], axis=0))
            self._properties(step, got)
        compare_outputs(step, ("weights",), expected, got)
        if len(self.returns) >= self.E:
            for name in ("r_min", "r_max"):
                compare_outputs(step, (name,), getattr(self.ref, name),
                                _attribute(step, self.obj, name, self.n))
        return got

    def _properties(self, step, weights):
        r_min, r_max, r_bar = (_attribute(step, self.obj, name, self.n)
                               for name in ("r_min", "r_max", "r_bar"))
        seen = np.array(self.means)
        low, high = seen.min(axis=0), seen.max(axis=0)
        for i in range(self.n):
            if r_min[i] > low[i] + 1e-12 or r_max[i] < high[i] - 1e-12:
                raise ExerciseError(
                    f"{step}: component {i}'s range [{r_min[i]:.6g}, {r_max[i]:.6g}] does not "
                    f"hold every queue mean seen so far ({low[i]:.6g} to {high[i]:.6g}): "
                    "widen it with each full queue's mean before DyLam's update uses it")
            if r_max[i] - r_min[i] < self.min_width * (1 - 1e-9):
                raise ExerciseError(
                    f"{step}: component {i}'s range [{r_min[i]:.6g}, {r_max[i]:.6g}] is "
                    f"narrower than min_width = {self.min_width:g}, and Eq. 4.6 divides by "
                    "its width: keep R_max >= R_min + min_width")
        zeta = inverse_score(r_bar, r_min, r_max)
        never = [i for i in range(self.n)
                 if self.successes and not np.any(np.array(self.returns)[:, i] > 0)]
        for i in never:
            if abs(zeta[i] - 1.0) > 1e-12:
                raise ExerciseError(
                    f"{step}: component {i} has not succeeded once, so its zeta must be 1; "
                    f"your r_bar, r_min and r_max give {zeta[i]:.6g}")
        compare_outputs(step + " (your weights must be Eqs. 4.6-4.7 of your range: "
                        "dynamic_weights(inverse_score(r_bar, r_min, r_max), eps))",
                        ("weights",), dynamic_weights(zeta, self.eps), weights)


def check_ranges_from_data(cls, seed=0):
    """``cls(n, r_min, r_max, min_width, queue_len, tau, eps)``: DyLam with ranges from the
    data (Chapter 6, exercise 1).

    ``r_min``, ``r_max`` are the designer's ranges ``(n,)``, or both None: then each range
    starts at the first full queue's mean. ``add_episode(returns)`` and ``update()`` are
    DyLam's; before each update with a full queue, the range widens to take in that queue's
    mean ``R_t`` (``R_min = min(R_min, R_t)``, ``R_max = max(R_max, R_t, R_min + min_width)``),
    and DyLam's Eqs. 4.5-4.7 then use it. After each ``update()`` the checker reads the
    weights it returns and the attributes ``r_min``, ``r_max`` (the range) and ``r_bar``
    (Eq. 4.5's smoothed return, as ``weighting.DyLam`` keeps it). Cases: Chapter 4's loop
    (``theory.dylam_loop.weighted_policy_ascent`` on ``theory.examples.skills_mdp((1, 3, 6))``) with the designer's
    range [0, 1], which must be DyLam's run, and from the data, where a skill that has not
    succeeded once must have ``zeta = 1``; then streams of returns outside any range.
    """
    check = "check_ranges_from_data"
    if not callable(cls):
        raise ExerciseError(f"{check} needs your class, got a {type(cls).__name__}")
    rng = np.random.default_rng(seed)
    skills = theory.skills_mdp((1, 3, 6), n_actions=3, gamma=0.99)
    ones = np.ones(3)
    loops = [("Chapter 4's loop with the designer's range [0, 1]: DyLam's run", 0 * ones, ones,
              150),
             ("Chapter 4's loop, the ranges from the data", None, None, 150)]
    streams = [("the designer's range [0, 1], returns that leave it", 2, [0.0, 0.0], [1.0, 1.0],
                1e-3, 5, 0.5, 40),
               ("from the data: one component, E = 1, tau = 0", 1, None, None, 1e-3, 1, 0.0, 20),
               ("from the data: Lunar Lander's scale, min_width 0.05", 4, None, None, 0.05, 10,
                0.995, 60)]
    total = len(loops) + len(streams)
    for k, (label, r_min, r_max, n_iterations) in enumerate(loops, 1):
        where = f"{check} failed on case {k} of {total} ({label})"
        args = {"n": 3, "r_min": r_min, "r_max": r_max, "min_width": 1e-3, "queue_len": 10,
                "tau": 0.9, "eps": 1e-4}
        ref = REFERENCES[check](*copy.deepcopy(list(args.values())))
        dylam = (None if r_min is None else
                 DyLam(r_min, r_max, 10, 0.9, 1e-4, keep_history=False))
        watch = _RangesWatch(where, call_checked(where, cls, args), ref, args, dylam,
                             successes=True)
        theory.weighted_policy_ascent(skills, watch, n_iterations=n_iterations, step_size=3.0,
                                      n_episodes=10, seed=seed)
    for k, (label, n, r_min, r_max, width, E, tau, n_episodes) in enumerate(streams,
                                                                             len(loops) + 1):
        where = f"{check} failed on case {k} of {total} ({label})"
        args = {"n": n, "r_min": r_min, "r_max": r_max, "min_width": width, "queue_len": E,
                "tau": tau, "eps": 1e-4}
        ref = REFERENCES[check](*copy.deepcopy(list(args.values())))
        watch = _RangesWatch(where, call_checked(where, cls, args), ref, args)
        drift = rng.normal(0.0, 0.3, n)
        for episode in range(n_episodes):
            watch.add_episode(rng.normal(drift * episode, 1.0 + np.arange(n)))
            for _ in range(rng.choice(3, p=[0.2, 0.6, 0.2])):
                watch.update()
    return f"{check}: passed on {total} random cases"
