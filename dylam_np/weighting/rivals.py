"""The weighting methods DyLam is compared with (docs/experiments.md, "The rivals").

Each reads the same per-component episode returns as DyLam and, where it needs a scale, the
same ranges ``[R_min, R_max]``, so that the comparison is of how the weights move, not of
what the methods are told:

* ``UniformWeights``: lambda_i = 1/N for ever, the simplest static weighting of the
  decomposed reward.
* ``DynamicWeightAverage``: Liu, Johns and Davison, "End-to-End Multi-Task Learning with
  Attention", CVPR 2019, Eq. 7. A task whose loss falls slowly gets more weight:
  ``lambda_i = softmax_i(w_i / T)``, ``w_i = L_i(t-1) / L_i(t-2)``.
* ``LagrangianWeights``: a multiplier per component, raised by gradient ascent on the
  constraint "component i's return reaches R_max", as the Lagrange multiplier of RCPO
  (Tessler, Mankowitz and Mannor, "Reward Constrained Policy Optimization", ICLR 2019,
  Eq. 10); the actor's weights are the multipliers normalised to sum 1.

Shapes: ``N`` components; every vector ``(N,)``.
"""
from collections import deque

import numpy as np

from ..state_checks import check_array, check_parts
from .dylam import (StaticWeights, _finite_vector, _vector, check_floor, check_queue_len,
                    check_ranges, check_rows, inverse_score, with_floor)
from .registry import register


@register
class UniformWeights(StaticWeights):
    """``lambda_i = 1 / N``: static weights nobody chose."""

    name = "uniform"
    about = "static weights 1/N on the decomposed reward (a control for DyLam)"
    options = ()

    def __init__(self, n):
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        super().__init__(np.full(int(n), 1.0 / int(n)))

    @classmethod
    def from_config(cls, config):
        return cls(len(config["reward_names"]))


class _EpisodeWeights:
    """What the two dynamic rivals share: ranges, a queue of recent episodes, a state, and
    DyLam's floor under every weight (``with_floor``; 0, the default, is the paper's rule)."""

    options = ("ranges", "queue_len", "floor")

    @classmethod
    def from_config(cls, config):
        return cls(*config["ranges"], queue_len=config["queue_len"],
                   floor=config.get("floor", 0.0), **config["params"])

    def __init__(self, r_min, r_max, queue_len, keep, floor=0.0):
        self.r_min, self.r_max = check_ranges(r_min, r_max)
        self.n = self.r_min.size
        self.floor = check_floor(floor, self.n)
        self.queue_len = check_queue_len(queue_len)
        self.episodes = deque(maxlen=keep * self.queue_len)
        self.weights = np.full(self.n, 1.0 / self.n)

    def add_episode(self, returns):
        self.episodes.append(_vector("episode returns", returns, self.n))

    def pop_range_updates(self):
        return []

    def state_dict(self):
        return {"episodes": np.array(self.episodes).reshape(len(self.episodes), self.n),
                "weights": self.weights.copy()}

    def check_state_dict(self, state, where=""):
        check_parts(state, {"episodes": lambda v, w: check_rows(v, w, self.n,
                                                                self.episodes.maxlen),
                            "weights": _finite_vector(self.n)}, where)

    def load_state_dict(self, state):
        self.check_state_dict(state)
        self.episodes = deque((np.array(e, dtype=np.float64) for e in state["episodes"]),
                              maxlen=self.episodes.maxlen)
        self.weights = np.asarray(state["weights"], dtype=np.float64).copy()


@register
class DynamicWeightAverage(_EpisodeWeights):
    """Dynamic Weight Average (Liu et al., CVPR 2019, Eq. 7) on episode returns.

    A component's "loss" is its inverse score, Eq. (4.6): ``L_i = zeta_i``, 1 at R_min and 0
    at R_max, floored at ``delta`` so that the ratio exists. ``update()`` compares the mean
    return of the last ``E`` episodes with that of the ``E`` before them (DWA's two last
    epochs): ``w_i = L_i(recent) / L_i(earlier)``, ``lambda = softmax(w / temperature)``.
    A component that stopped improving (``w_i`` near 1, or above 1 when it got worse) gains
    weight over one improving fast. The paper scales the softmax by the number of tasks;
    here the weights sum to 1, as DyLam's. Uniform until ``2 E`` episodes are in.
    """

    name = "dwa"
    about = ("Dynamic Weight Average (Liu et al., CVPR 2019) on each component's inverse "
             "score (Eq. 4.6)")
    params = {"temperature": (2.0, 0.0, 1e6)}

    def __init__(self, r_min, r_max, queue_len=10, temperature=2.0, delta=1e-3, floor=0.0):
        super().__init__(r_min, r_max, queue_len, keep=2, floor=floor)
        if not (np.isfinite(temperature) and temperature > 0):
            raise ValueError(f"temperature must be positive, got {temperature!r}")
        self.temperature, self.delta = float(temperature), float(delta)

    def update(self):
        if len(self.episodes) == self.episodes.maxlen:
            rows = np.array(self.episodes)
            earlier, recent = rows[:self.queue_len].mean(axis=0), rows[self.queue_len:].mean(axis=0)
            loss = [np.maximum(inverse_score(r, self.r_min, self.r_max), self.delta)
                    for r in (earlier, recent)]
            z = loss[1] / loss[0] / self.temperature
            e = np.exp(z - z.max())
            self.weights = with_floor(e / e.sum(), self.floor)
        return self.weights.copy()


@register
class LagrangianWeights(_EpisodeWeights):
    """Lagrange multipliers on "each component's return reaches R_max" (RCPO's Eq. 10).

    After each update's mean return ``R`` of the last ``E`` episodes, every multiplier takes
    a step of projected gradient ascent on the constraint's violation, measured in units of
    the component's range: ``mu_i <- max(0, mu_i + lr (R_max_i - R_i) / (R_max_i - R_min_i))``.
    A component short of ``R_max`` pulls ever harder; one past it loses its multiplier at
    the same rate. The weights are ``mu / sum(mu)`` (uniform while every ``mu_i`` is 0), so
    they sum to 1 as DyLam's. ``mu`` starts at 1 for every component (uniform weights).
    RCPO treats a cost below a threshold; here every component is a reward to bring up to
    its ``R_max``, the level at which DyLam calls it mastered.
    """

    name = "lagrangian"
    about = ("Lagrange multipliers that grow while a component's return is below R_max "
             "(RCPO, Tessler et al., ICLR 2019)")
    params = {"lr": (0.05, 0.0, 1e6)}

    def __init__(self, r_min, r_max, queue_len=10, lr=0.05, floor=0.0):
        super().__init__(r_min, r_max, queue_len, keep=1, floor=floor)
        if not (np.isfinite(lr) and lr > 0):
            raise ValueError(f"lr must be positive, got {lr!r}")
        self.lr = float(lr)
        self.mu = np.ones(self.n)

    def update(self):
        if len(self.episodes) == self.queue_len:
            short = (self.r_max - np.mean(self.episodes, axis=0)) / (self.r_max - self.r_min)
            self.mu = np.maximum(0.0, self.mu + self.lr * short)
            total = self.mu.sum()
            self.weights = with_floor(self.mu / total if total > 0 else
                                      np.full(self.n, 1.0 / self.n), self.floor)
        return self.weights.copy()

    def state_dict(self):
        return dict(super().state_dict(), mu=self.mu.copy())

    def check_state_dict(self, state, where=""):
        super().check_state_dict(state, where)
        check_parts(state, {"mu": lambda v, w: check_array(v, w, (self.n,), finite=True)}, where)

    def load_state_dict(self, state):
        super().load_state_dict(state)
        self.mu = np.asarray(state["mu"], dtype=np.float64).copy()
