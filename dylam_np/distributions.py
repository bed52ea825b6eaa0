"""The categorical distribution of PPO's discrete actor, with its gradients w.r.t. logits."""
import numpy as np


def log_softmax(logits):
    """``log p = z - logsumexp(z)`` along the last axis, stable for large logits."""
    z = logits - logits.max(axis=-1, keepdims=True)
    return z - np.log(np.exp(z).sum(axis=-1, keepdims=True))


class NonFiniteLogits(ValueError):
    """The actor's logits hold a NaN or an infinity (its parameters have diverged)."""


class Categorical:
    """A batch of categorical distributions ``p = softmax(z)`` from logits ``z[B, K]``."""

    def __init__(self, logits):
        logits = np.asarray(logits, dtype=np.float64)
        if logits.ndim != 2:
            raise ValueError(f"logits must have shape (batch, n_actions), got {logits.shape}")
        if not np.all(np.isfinite(logits)):
            raise NonFiniteLogits("logits contain NaN or inf")
        self.logits = logits
        self.log_probs = log_softmax(logits)
        self.probs = np.exp(self.log_probs)

    def sample(self, rng):
        """One action per row by inverting the CDF at a uniform draw from ``rng``."""
        u = rng.random(self.probs.shape[0])
        cdf = np.cumsum(self.probs, axis=1)
        actions = (cdf < u[:, None]).sum(axis=1)
        return np.minimum(actions, self.probs.shape[1] - 1)

    def mode(self):
        """The most probable action of each row (the greedy policy)."""
        return self.logits.argmax(axis=1)

    def log_prob(self, actions):
        return self.log_probs[np.arange(len(actions)), actions]

    def entropy(self):
        """``H = -sum_k p_k log p_k``."""
        return -(self.probs * self.log_probs).sum(axis=1)

    def grad_log_prob(self, actions):
        """``d log p_a / d z_k = 1[k = a] - p_k``, one row per sample."""
        grad = -self.probs.copy()
        grad[np.arange(len(actions)), actions] += 1.0
        return grad

    def grad_entropy(self):
        """``d H / d z_k = -p_k (log p_k + H)``."""
        return -self.probs * (self.log_probs + self.entropy()[:, None])
