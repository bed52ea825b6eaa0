"""Static and dynamic reward weights: Section 4.1 and Eqs. (4.5)-(4.7) of the thesis.

The critic learns one value per reward component; the actor is trained on the weighted sum
``sum_i lambda_i Q_i`` (DDPG) or ``sum_i lambda_i A_i`` (PPO). This module decides lambda.

* ``StaticWeights(lam)``: lambda fixed by the designer (Theorem 4.1.1).
* ``DyLam(r_min, r_max, ...)``: lambda follows the agent's performance (Theorem 4.2.1).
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

Shapes: ``N`` components; ``r_min``, ``r_max``, ``returns``, ``weights``: ``(N,)``.
"""
from collections import deque

import numpy as np


def _vector(name, value, n=None):
    arr = np.array(value, dtype=np.float64)  # a copy: callers may reuse their array
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got {value!r}")
    if n is not None and arr.size != n:
        raise ValueError(f"{name} must have {n} components, got {arr.size}: {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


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


class StaticWeights:
    """Fixed weights lambda (Section 4.1, Theorem 4.1.1)."""

    def __init__(self, lam):
        self.weights = _vector("weights", lam)
        self.n = self.weights.size
        self.history = []

    def add_episode(self, returns):
        _vector("episode returns", returns, self.n)

    def update(self):
        return self.weights.copy()

    def state_dict(self):
        return {"weights": self.weights.copy()}

    def load_state_dict(self, state):
        self.weights = _vector("weights", state["weights"], self.n)


class DyLam:
    """Dynamic weights from the agent's recent per-component returns, Eqs. (4.5)-(4.7).

    Parameters
    ----------
    r_min, r_max : the ranges ``[R_min^i, R_max^i]`` of each component's episode return.
    queue_len : ``E``, how many recent episodes the reward queue holds (Tables 2, 3: 10).
    tau : the smoothing factor of Eq. (4.5), in [0, 1) (PPO/Lunar Lander: 0.995).
    eps : the small constant of Eq. (4.7)'s denominator (1e-4).
    keep_history : record every ``update()``'s weights in ``history`` (for plots).
    """

    def __init__(self, r_min, r_max, queue_len=10, tau=0.995, eps=1e-4, keep_history=True):
        r_min = _vector("r_min", r_min)
        r_max = _vector("r_max", r_max)
        if r_min.size != r_max.size:
            raise ValueError(f"r_min has {r_min.size} components ({r_min.tolist()}) but r_max "
                             f"has {r_max.size} ({r_max.tolist()})")
        bad = np.flatnonzero(r_max <= r_min)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"component {i}: r_max ({r_max[i]}) must be greater than "
                             f"r_min ({r_min[i]})")
        if int(queue_len) != queue_len or queue_len < 1:
            raise ValueError(f"queue_len must be an integer >= 1, got {queue_len!r}")
        if not (np.isfinite(tau) and 0.0 <= tau < 1.0):
            raise ValueError(f"tau must be in [0, 1), got {tau!r}")
        if not (np.isfinite(eps) and eps > 0):
            raise ValueError(f"eps must be positive, got {eps!r}")
        self.r_min, self.r_max = r_min, r_max
        self.n = r_min.size
        self.queue_len, self.tau, self.eps = int(queue_len), float(tau), float(eps)
        self.queue = deque(maxlen=self.queue_len)
        self.r_bar = None
        self.weights = np.full(self.n, 1.0 / self.n)
        self.keep_history = keep_history
        self.history = []

    def add_episode(self, returns):
        """Push one finished episode's undiscounted per-component return into the queue;
        the oldest episode drops out once the queue holds ``E``."""
        self.queue.append(_vector("episode returns", returns, self.n))

    def update(self):
        """Recompute lambda from the queue (Algorithms 3 and 4) and return it."""
        if len(self.queue) == self.queue_len:
            r_t = np.mean(self.queue, axis=0)
            self.r_bar = r_t if self.r_bar is None else smooth_returns(self.r_bar, r_t, self.tau)
            zeta = inverse_score(self.r_bar, self.r_min, self.r_max)
            self.weights = dynamic_weights(zeta, self.eps)
        if self.keep_history:
            self.history.append(self.weights.copy())
        return self.weights.copy()

    def state_dict(self):
        return {
            "queue": np.array(self.queue).reshape(len(self.queue), self.n),
            "r_bar": np.full(self.n, np.nan) if self.r_bar is None else self.r_bar.copy(),
            "weights": self.weights.copy(),
        }

    def load_state_dict(self, state):
        self.queue = deque((np.array(q, dtype=np.float64) for q in state["queue"]),
                           maxlen=self.queue_len)
        r_bar = np.asarray(state["r_bar"], dtype=np.float64)
        self.r_bar = None if np.all(np.isnan(r_bar)) else r_bar.copy()
        self.weights = np.asarray(state["weights"], dtype=np.float64).copy()
