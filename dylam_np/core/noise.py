"""Exploration noise for DDPG: the Ornstein-Uhlenbeck process and Table 2's sigma schedule.

DDPG (Section 2.5, Algorithms 1 and 3) explores with temporally correlated noise added to the
deterministic action, ``a_t = mu(s_t) + N_t``. ``N_t`` is the discrete Ornstein-Uhlenbeck
recursion with time step ``dt = 1``::

    x_{t+1} = x_t + theta * (mu - x_t) + sigma * eps_t,      eps_t ~ N(0, 1)

an AR(1) process that reverts to ``mu`` at rate ``theta``. Its stationary variance solves
``v = (1 - theta)^2 v + sigma^2``, i.e. ``v = sigma^2 / (1 - (1 - theta)^2)``, and its lag-1
autocorrelation is ``1 - theta``. With Table 2's ``theta = 0.15`` and ``sigma = 0.8`` the
stationary standard deviation is about 1.52: at the start of training the clipped actions are
mostly at the bounds.

Shapes: ``K`` environments, ``A`` action dimensions; the state ``x`` is ``(K, A)``, one
independent process per environment and action dimension, restarted at ``x0 = mu`` when its
environment begins a new episode (Algorithm 1: "initialize a random process N" per episode).
"""
from dataclasses import dataclass

import numpy as np

from .state_dicts import check_array, check_parts, check_real, check_rng


class OrnsteinUhlenbeckNoise:
    """``K x A`` independent Ornstein-Uhlenbeck processes, stepped together.

    Parameters
    ----------
    shape : ``(K, A)``.
    theta : rate of mean reversion (Table 2: 0.15).
    sigma : scale of the Gaussian increments (Table 2: 0.8 initially, see ``SigmaSchedule``);
        a plain attribute so the schedule can change it between steps.
    mu : the mean the process reverts to (Table 2: 0).
    rng : a ``numpy.random.Generator``; the only source of randomness of this object.
    """

    def __init__(self, shape, theta=0.15, sigma=0.8, mu=0.0, rng=None):
        if not 0.0 < theta <= 1.0:
            raise ValueError(f"theta must be in (0, 1], got {theta}")
        if not sigma >= 0.0:
            raise ValueError(f"sigma must be non-negative, got {sigma}")
        self.shape = tuple(int(s) for s in shape)
        self.theta, self.sigma, self.mu = float(theta), float(sigma), float(mu)
        self.rng = np.random.default_rng() if rng is None else rng
        self.x = np.full(self.shape, self.mu)

    def sample(self):
        """Advance every process one step and return (a copy of) the new ``x[K, A]``."""
        eps = self.rng.standard_normal(self.shape)
        # x_{t+1} = x_t + theta (mu - x_t) + sigma eps_t
        self.x += self.theta * (self.mu - self.x) + self.sigma * eps
        return self.x.copy()

    __call__ = sample

    def reset(self, envs=None):
        """Restart the processes of some environments at ``x0 = mu``.

        ``envs``: a boolean mask of length ``K`` or a list of indices; ``None`` resets all.
        """
        if envs is None:
            self.x[...] = self.mu
        else:
            self.x[np.asarray(envs)] = self.mu

    @property
    def stationary_std(self):
        """``sqrt(sigma^2 / (1 - (1 - theta)^2))``, the long-run spread of each process."""
        return self.sigma / np.sqrt(1.0 - (1.0 - self.theta) ** 2)

    def state_dict(self):
        return {"x": self.x.copy(), "sigma": self.sigma,
                "rng": self.rng.bit_generator.state}

    def check_state_dict(self, state, where=""):
        """``ValueError`` (one line) unless ``state`` is a state of this process; changes
        nothing."""
        check_parts(state, {"x": lambda v, w: check_array(v, w, self.shape, finite=True),
                            "sigma": lambda v, w: check_real(v, w, 0.0),
                            "rng": lambda v, w: check_rng(self.rng.bit_generator, v, w)}, where)

    def load_state_dict(self, state):
        self.check_state_dict(state)
        self.x[...] = np.asarray(state["x"], dtype=np.float64)
        self.sigma = float(state["sigma"])
        self.rng.bit_generator.state = state["rng"]


@dataclass(frozen=True)
class SigmaSchedule:
    """Table 2's noise schedule: ``sigma(n) = max(sigma_min, sigma_init * decay^(n // every))``.

    ``n`` counts gradient updates: sigma starts at 0.8 and is multiplied by 0.99 every 3000
    updates until it reaches the floor 0.15 (after 167 decays, about 500k updates).

    A loop that multiplies while ``sigma > sigma_min`` lands its last decay slightly
    *below* the floor (0.8 * 0.99^167 = 0.1497); here the floor is exact.
    """

    sigma_init: float = 0.8
    decay: float = 0.99
    every: int = 3000
    sigma_min: float = 0.15

    def __post_init__(self):
        if not 0.0 < self.decay <= 1.0:
            raise ValueError(f"decay must be in (0, 1], got {self.decay}")
        if int(self.every) != self.every or self.every < 1:
            raise ValueError(f"every must be a positive integer, got {self.every}")
        if not 0.0 <= self.sigma_min <= self.sigma_init:
            raise ValueError(f"need 0 <= sigma_min <= sigma_init, got {self.sigma_min}, "
                             f"{self.sigma_init}")

    def __call__(self, n_updates):
        if n_updates < 0:
            raise ValueError(f"n_updates must be non-negative, got {n_updates}")
        return max(self.sigma_min, self.sigma_init * self.decay ** (int(n_updates) // self.every))
