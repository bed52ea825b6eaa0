"""Lagrange multipliers on "each component's return reaches R_max", adapted from the multiplier
of RCPO (Tessler, Mankowitz and Mannor, "Reward Constrained Policy Optimization", ICLR 2019,
Eq. 10): a multiplier per component, raised by projected gradient ascent while the component
falls short; the actor's weights are the multipliers normalised to sum 1.

Shapes: ``N`` components; every vector ``(N,)``.
"""
import numpy as np

from ..core.state_dicts import check_array, check_parts
from .episode_window import EpisodeWindow
from .dylam import with_floor
from .registry import register


@register
class LagrangianWeights(EpisodeWindow):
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
