"""What the two dynamic rivals of DyLam share (``dwa.py``, ``lagrangian.py``): the ranges
``[R_min, R_max]`` DyLam reads, a window of recent episodes' returns, DyLam's floor under
every weight, and the state a checkpoint keeps. Each rival reads the same per-component
episode returns as DyLam and, where it needs a scale, the same ranges, so that the comparison
is of how the weights move, not of what the methods are told (docs/experiments.md)."""
from collections import deque

import numpy as np

from ..core.state_dicts import check_parts
from .inputs import (as_vector, check_floor, check_queue_len, check_ranges, check_rows,
                     config_values, finite_vector)


class EpisodeWindow:
    """What the two dynamic rivals share: ranges, a queue of recent episodes, a state, and
    DyLam's floor under every weight (``with_floor``; 0, the default, is the paper's rule)."""

    options = ("ranges", "queue_len", "floor")

    @classmethod
    def from_config(cls, config):
        ranges, queue_len = config_values(config, cls.name, "ranges", "queue_len")
        return cls(*ranges, queue_len=queue_len, floor=config.get("floor", 0.0),
                   **config.get("params", {}))

    def __init__(self, r_min, r_max, queue_len, keep, floor=0.0):
        self.r_min, self.r_max = check_ranges(r_min, r_max)
        self.n = self.r_min.size
        self.floor = check_floor(floor, self.n)
        self.queue_len = check_queue_len(queue_len)
        self.episodes = deque(maxlen=keep * self.queue_len)
        self.weights = np.full(self.n, 1.0 / self.n)

    def add_episode(self, returns):
        self.episodes.append(as_vector("episode returns", returns, self.n))

    def pop_range_updates(self):
        return []

    def state_dict(self):
        return {"episodes": np.array(self.episodes).reshape(len(self.episodes), self.n),
                "weights": self.weights.copy()}

    def check_state_dict(self, state, where=""):
        check_parts(state, {"episodes": lambda v, w: check_rows(v, w, self.n,
                                                                self.episodes.maxlen),
                            "weights": finite_vector(self.n)}, where)

    def load_state_dict(self, state):
        self.check_state_dict(state)
        self.episodes = deque((np.array(e, dtype=np.float64) for e in state["episodes"]),
                              maxlen=self.episodes.maxlen)
        self.weights = np.asarray(state["weights"], dtype=np.float64).copy()
