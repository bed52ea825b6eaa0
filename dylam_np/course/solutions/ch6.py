"""Chapter 6's exercises, solved as a student would write them: plain NumPy, a few
lines each, without the library's speed-ups, so that a notebook can show one in a folded
block (``source``). ``SOLUTIONS`` maps each checker's name to its solution."""
import numpy as np

from .ch4 import MyDyLam


SOLUTIONS = {}


# ---- ch6 exercises (round 2)

class MyRangesFromData(MyDyLam):
    """DyLam whose range of each component widens to the smallest and the largest queue
    mean seen so far, never narrower than ``min_width``; without the designer's range it
    starts from the first full queue."""

    def __init__(self, n, r_min, r_max, min_width, queue_len, tau, eps):
        from_data = r_min is None
        super().__init__(np.zeros(n) if from_data else r_min,
                         np.ones(n) if from_data else r_max, queue_len, tau, eps)
        if from_data:  # nothing seen yet: the first full queue sets the range
            self.r_min, self.r_max = np.full(n, np.inf), np.full(n, -np.inf)
        self.min_width = min_width

    def update(self):
        if len(self.queue) == self.queue_len:  # widen first: the update uses this range
            r_t = np.mean(self.queue, axis=0)
            self.r_min = np.minimum(self.r_min, r_t)
            self.r_max = np.maximum(np.maximum(self.r_max, r_t), self.r_min + self.min_width)
        return super().update()


SOLUTIONS.update({"check_ranges_from_data": MyRangesFromData})
