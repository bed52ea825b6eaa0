"""Dynamic Weight Average (Liu, Johns and Davison, "End-to-End Multi-Task Learning with
Attention", CVPR 2019, Eq. 7), adapted to read DyLam's inverse scores: a component whose score
falls slowly gets more weight, ``lambda_i = softmax_i(w_i / T)``, ``w_i = L_i(t-1) / L_i(t-2)``.

Shapes: ``N`` components; every vector ``(N,)``.
"""
import numpy as np

from .dylam import inverse_score, with_floor
from .episode_window import EpisodeWindow
from .registry import register


@register
class DynamicWeightAverage(EpisodeWindow):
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
