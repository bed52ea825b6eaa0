"""DyLam, Eqs. (4.5)-(4.7): the weights follow the agent's performance (Theorem 4.2.1).

The critic learns one value per reward component; the actor is trained on the weighted sum
``sum_i lambda_i Q_i`` (DDPG) or ``sum_i lambda_i A_i`` (PPO). This module decides lambda.

* ``DyLam(r_min, r_max, ...)``:
  After every episode the agent's per-component undiscounted return goes into a reward queue
  of the last ``E = queue_len`` episodes; ``update()`` then computes

  ====================  ===============================================================
  ``R_t``               mean of the queue, per component
  ``r_bar`` (Eq. 4.5)   ``Rbar_t = R_t + tau (Rbar_{t-1} - R_t)``: an exponential moving
                        average of the *previous smoothed* value; the first one is the
                        first full-queue mean
  ``zeta`` (Eq. 4.6)    ``(R_max - Rbar) / (R_max - R_min)``, clipped to [0, 1]
  ``lam`` (Eq. 4.7)     ``(e^zeta_i - 1) / (sum_j (e^zeta_j - 1) + eps)``
  ====================  ===============================================================

  A component whose smoothed return reaches ``R_max`` has ``zeta = 0`` and weight 0 ("DyLam
  annuls it"); one still at ``R_min`` has the largest weight. The weights are uniform, 1/N,
  until the queue holds ``E`` episodes. Because of ``+ eps`` they sum to slightly less than
  1, and to exactly 0 when every component is mastered (see ``docs/errata.md``: the thesis
  prints ``- eps``).

A variant of DyLam is a subclass that overrides ``weights_from_scores(zeta)`` (Eq. 4.7 by
default), the step from the inverse scores to the weights; the queue, Eq. 4.5, Eq. 4.6, the
floor and ``--ranges auto`` (``AutoRanges``) stay DyLam's.

Shapes: ``N`` components; ``r_min``, ``r_max``, ``returns``, ``weights``: ``(N,)``.
"""
from collections import deque

import numpy as np

from ..core.state_dicts import check_array, check_flag, check_int, check_parts
from .inputs import (as_vector, check_floor, check_queue_len, check_ranges, check_rows,
                     config_values, finite_vector)
from .registry import register


def smooth_returns(r_bar_prev, r_t, tau):
    """Smoothed returns, Eq. (4.5): ``Rbar_t = R_t + tau * (Rbar_{t-1} - R_t)``.

    ``tau = 0`` is no smoothing (``Rbar_t = R_t``); ``tau -> 1`` freezes ``Rbar``.
    """
    return r_t + tau * (r_bar_prev - r_t)


def inverse_score(r_bar, r_min, r_max):
    """Inverse score ``zeta``, Eq. (4.6), clipped to [0, 1] (docs/errata.md, entry 2).

    ``zeta = 1`` at or below ``R_min`` (nothing learned), ``0`` at or above ``R_max``.
    """
    return np.clip((r_max - r_bar) / (r_max - r_min), 0.0, 1.0)


def dynamic_weights(zeta, eps=1e-4):
    """Dynamic weights, Eq. (4.7): ``lam_i = (e^zeta_i - 1) / (sum_j (e^zeta_j - 1) + eps)``.

    Assumes ``zeta`` in [0, 1], so every term is in [0, e - 1] and the weights are in
    [0, 1] with a sum below 1 (exactly 0 when all ``zeta`` are 0).
    """
    g = np.expm1(zeta)
    return g / (g.sum() + eps)


def with_floor(weights, floor):
    """``(1 - N floor) lam + floor``: every weight at least ``floor``, their order kept
    (not in the thesis; ``docs/errata.md`` entry 37). ``floor`` 0 returns ``weights``."""
    return (1.0 - weights.size * floor) * weights + floor if floor else weights


@register
class DyLam:
    """Dynamic weights from the agent's recent per-component returns, Eqs. (4.5)-(4.7).

    Parameters
    ----------
    r_min, r_max : the ranges ``[R_min^i, R_max^i]`` of each component's episode return.
    queue_len : ``E``, how many recent episodes the reward queue holds (Tables 2, 3: 10).
    tau : the smoothing factor of Eq. (4.5), in [0, 1) (PPO/Lunar Lander: 0.995).
    eps : the small constant of Eq. (4.7)'s denominator (1e-4).
    keep_history : record every ``update()``'s weights in ``history`` (for plots).
    floor : a lower bound on every weight, in [0, 1/N) (not in the thesis; 0 is Eq. 4.7;
        ``docs/errata.md`` entry 37). The weights become ``(1 - N floor) lam + floor``: each
        component keeps at least ``floor`` (a mastered one is still defended), their order
        is kept, and when every component is mastered they are uniform instead of all 0.
    """

    name = "dylam"
    about = "DyLam, Eqs. 4.5-4.7 (the default)"
    options = ("ranges", "tau", "queue_len", "floor")
    auto_ranges = True

    @classmethod
    def from_config(cls, config):
        """This class as configured, its ``params`` passed on; with ``ranges`` "auto" the same
        rule with its ranges estimated from the run (``with_auto_ranges``)."""
        ranges, queue_len, tau = config_values(config, cls.name, "ranges", "queue_len", "tau")
        kw = dict(queue_len=queue_len, tau=tau, keep_history=False,
                  floor=config.get("floor", 0.0), **config.get("params", {}))
        if ranges == "auto":
            (names,) = config_values(config, cls.name, "reward_names")
            return with_auto_ranges(cls)(len(names), **kw)
        return cls(*ranges, **kw)

    def __init__(self, r_min, r_max, queue_len=10, tau=0.995, eps=1e-4, keep_history=True,
                 floor=0.0):
        r_min, r_max = check_ranges(r_min, r_max)
        queue_len = check_queue_len(queue_len)
        if not (np.isfinite(tau) and 0.0 <= tau < 1.0):
            raise ValueError(f"tau must be in [0, 1), got {tau!r}")
        if not (np.isfinite(eps) and eps > 0):
            raise ValueError(f"eps must be positive, got {eps!r}")
        self.r_min, self.r_max = r_min, r_max
        self.n = r_min.size
        self.floor = check_floor(floor, self.n)
        self.queue_len, self.tau, self.eps = queue_len, float(tau), float(eps)
        self.queue = deque(maxlen=self.queue_len)
        self.r_bar = None
        self.weights = np.full(self.n, 1.0 / self.n)
        self.keep_history = keep_history
        self.history = []

    def add_episode(self, returns):
        """Push one finished episode's undiscounted per-component return into the queue;
        the oldest episode drops out once the queue holds ``E``."""
        self.queue.append(as_vector("episode returns", returns, self.n))

    def update(self):
        """Recompute lambda from the queue (Algorithms 3 and 4) and return it."""
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar = r_t if self.r_bar is None else smooth_returns(self.r_bar, r_t, self.tau)
            if self.ranges_known():
                zeta = inverse_score(self.r_bar, self.r_min, self.r_max)
                self.weights = with_floor(self.weights_from_scores(zeta), self.floor)
        if self.keep_history:
            self.history.append(self.weights.copy())
        return self.weights.copy()

    def weights_from_scores(self, zeta):
        """The weights from the inverse scores ``zeta``, Eq. (4.7); a DyLam variant changes
        this step only."""
        return dynamic_weights(zeta, self.eps)

    def ranges_known(self):
        """Whether ``r_min``, ``r_max`` hold ranges yet (always, when they are given)."""
        return True

    def pop_range_updates(self):
        """New ``(r_min, r_max)`` since the last call: none, the ranges are fixed."""
        return []

    def state_dict(self):
        return {
            "queue": np.array(self.queue).reshape(len(self.queue), self.n),
            "r_bar": np.full(self.n, np.nan) if self.r_bar is None else self.r_bar.copy(),
            "weights": self.weights.copy(),
        }

    def check_state_dict(self, state, where=""):
        """``ValueError`` (one line) unless ``state`` is a state of this DyLam (its queue at
        most ``queue_len`` episodes of ``n`` components); changes nothing."""
        check_parts(state, {"queue": lambda v, w: check_rows(v, w, self.n, self.queue_len),
                            "r_bar": lambda v, w: check_array(v, w, (self.n,)),
                            "weights": finite_vector(self.n)}, where)

    def load_state_dict(self, state):
        self.check_state_dict(state)  # every entry (a subclass's too) before loading any
        self.queue = deque((np.array(q, dtype=np.float64) for q in state["queue"]),
                           maxlen=self.queue_len)
        r_bar = np.asarray(state["r_bar"], dtype=np.float64)
        self.r_bar = None if np.all(np.isnan(r_bar)) else r_bar.copy()
        self.weights = np.asarray(state["weights"], dtype=np.float64).copy()


class AutoRanges:
    """A mixin: DyLam (or a variant of it) whose ranges ``[R_min, R_max]`` are estimated from the episodes it sees.

    The thesis sets each component's range by hand and lists that as a limitation
    (Section 6.3). Here they come from the run itself (``--ranges auto``):

    * ``R_min_i``: the mean return of component i over the first ``probe`` episodes, the
      level of the initial policy ("nothing learned yet");
    * ``R_max_i``: the highest ``quantile`` of component i over the last ``window``
      episodes seen so far, a ratchet that only rises: the level the agent's better
      episodes have reached. As the agent improves it rises, so a component counts as
      mastered when the agent's *typical* return reaches what its best episodes achieved.
    * ``R_max_i >= R_min_i + min_width`` keeps Eq. 4.6 defined where a component hardly
      varies.

    Until ``probe`` episodes have been seen the weights stay uniform, 1/N; then Eqs.
    4.5-4.7 run as in ``DyLam`` with the current estimates. ``pop_range_updates()`` gives
    each new ``(r_min, r_max)`` since the last call, for ``ranges.csv``.
    """

    def __init__(self, n, queue_len=10, tau=0.995, eps=1e-4, probe=100, window=100,
                 quantile=0.9, min_width=1e-3, keep_history=True, floor=0.0, **params):
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        super().__init__(np.zeros(int(n)), np.ones(int(n)), queue_len=queue_len, tau=tau,
                         eps=eps, keep_history=keep_history, floor=floor, **params)
        for name, value in (("probe", probe), ("window", window)):
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if not 0.0 < quantile <= 1.0:
            raise ValueError(f"quantile must be in (0, 1], got {quantile!r}")
        if not (np.isfinite(min_width) and min_width > 0):
            raise ValueError(f"min_width must be positive, got {min_width!r}")
        self.probe, self.window = int(probe), int(window)
        self.quantile, self.min_width = float(quantile), float(min_width)
        self.recent = deque(maxlen=self.window)
        self.seen = 0
        self.probe_sum = np.zeros(self.n)
        self.settled = False
        self._range_updates = []

    def add_episode(self, returns):
        super().add_episode(returns)
        r = self.queue[-1]
        self.recent.append(r)
        self.seen += 1
        if self.seen <= self.probe:
            self.probe_sum += r
        if self.seen < self.probe:
            return
        high = np.quantile(np.array(self.recent), self.quantile, axis=0)
        if not self.settled:
            self.r_min = self.probe_sum / self.probe
            self.r_max = np.maximum(high, self.r_min + self.min_width)
            self.settled = True
        elif np.any(high > self.r_max):
            self.r_max = np.maximum(self.r_max, high)
        else:
            return
        self._range_updates.append((self.r_min.copy(), self.r_max.copy()))

    def ranges_known(self):
        return self.settled

    def pop_range_updates(self):
        """The ``(r_min, r_max)`` estimates made since the last call (and forget them)."""
        records, self._range_updates = self._range_updates, []
        return records

    def state_dict(self):
        state = super().state_dict()
        state.update(r_min=self.r_min.copy(), r_max=self.r_max.copy(),
                     recent=np.array(self.recent).reshape(len(self.recent), self.n),
                     probe_sum=self.probe_sum.copy(), seen=int(self.seen),
                     settled=bool(self.settled))
        return state

    def check_state_dict(self, state, where=""):
        super().check_state_dict(state, where)
        vector = finite_vector(self.n)
        check_parts(state, {"r_min": vector, "r_max": vector, "probe_sum": vector,
                            "recent": lambda v, w: check_rows(v, w, self.n, self.window),
                            "seen": check_int, "settled": check_flag}, where)

    def load_state_dict(self, state):
        super().load_state_dict(state)  # which checks all of it first
        self.r_min = np.asarray(state["r_min"], dtype=np.float64).copy()
        self.r_max = np.asarray(state["r_max"], dtype=np.float64).copy()
        self.recent = deque((np.array(r, dtype=np.float64) for r in state["recent"]),
                            maxlen=self.window)
        self.probe_sum = np.asarray(state["probe_sum"], dtype=np.float64).copy()
        self.seen, self.settled = int(state["seen"]), bool(state["settled"])


class AutoRangeDyLam(AutoRanges, DyLam):
    """DyLam with ``--ranges auto``: its ranges estimated from the run (``AutoRanges``)."""


_AUTO = {DyLam: AutoRangeDyLam}


def with_auto_ranges(cls):
    """``cls`` (DyLam or a subclass) with ``AutoRanges`` mixed in, made once per class."""
    if cls not in _AUTO:
        _AUTO[cls] = type(f"AutoRange{cls.__name__}", (AutoRanges, cls), {})
    return _AUTO[cls]
