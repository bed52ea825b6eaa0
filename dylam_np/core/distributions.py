"""The categorical distribution of PPO's discrete actor, with its gradients w.r.t. logits."""
import numpy as np


def log_softmax(logits):
    """``log p = z - logsumexp(z)`` along the last axis, stable for large logits.

    (``np.maximum.reduce`` and ``np.add.reduce`` are what ``.max()`` and ``.sum()`` call,
    without their Python wrappers: the rollout calls this once per environment step.)
    """
    z = logits - np.maximum.reduce(logits, axis=-1, keepdims=True)
    return z - np.log(np.add.reduce(np.exp(z), axis=-1, keepdims=True))


class NonFiniteLogits(ValueError):
    """The actor's logits hold a NaN or an infinity (its parameters have diverged)."""


def _inverse_cdf(probs, rng):
    """One action per row: the number of CDF entries below a uniform draw ``u``.

    Only the first ``K - 1`` entries are compared, so a draw above a last entry that
    rounding left just under 1 still gives the last action, ``K - 1``.
    """
    u = rng.random(probs.shape[0])
    cdf = np.cumsum(probs, axis=1)
    return np.add.reduce(cdf[:, :-1] < u[:, None], axis=1)


def sample_actions(logits, rng):
    """``(actions, log_probs)``: one action per row of ``logits[B, A]`` drawn as
    ``Categorical(logits).sample(rng)`` draws it (the same bits), and the rows'
    log-probabilities ``log p[B, A]``.

    The rollout's per-step call, so it does no more than sampling needs: it does not check
    the logits (a NaN or infinite logit makes its row of ``log_probs`` non-finite, which
    the caller tests once for the whole rollout) and leaves picking ``log p[a]`` to the
    caller, for all steps at once.
    """
    log_probs = log_softmax(np.asarray(logits, dtype=np.float64))
    return _inverse_cdf(np.exp(log_probs), rng), log_probs


class Categorical:
    """A batch of categorical distributions ``p = softmax(z)`` from logits ``z[B, K]``."""

    def __init__(self, logits):
        logits = np.asarray(logits, dtype=np.float64)
        if logits.ndim != 2:
            raise ValueError(f"logits must have shape (batch, n_actions), got {logits.shape}")
        if not np.isfinite(logits).all():
            raise NonFiniteLogits("logits contain NaN or inf")
        self.logits = logits
        self.log_probs = log_softmax(logits)
        self.probs = np.exp(self.log_probs)
        self._entropy = None

    def sample(self, rng):
        """One action per row by inverting the CDF at a uniform draw from ``rng``."""
        return _inverse_cdf(self.probs, rng)

    def mode(self):
        """The most probable action of each row (the greedy policy)."""
        return self.logits.argmax(axis=1)

    def log_prob(self, actions):
        return self.log_probs[np.arange(len(actions)), actions]

    def entropy(self):
        """``H = -sum_k p_k log p_k`` (computed once, kept)."""
        if self._entropy is None:
            self._entropy = -(self.probs * self.log_probs).sum(axis=1)
        return self._entropy

    def grad_log_prob(self, actions):
        """``d log p_a / d z_k = 1[k = a] - p_k``, one row per sample."""
        grad = -self.probs
        grad[np.arange(len(actions)), actions] += 1.0
        return grad

    def grad_entropy(self):
        """``d H / d z_k = -p_k (log p_k + H)``."""
        return -self.probs * (self.log_probs + self.entropy()[:, None])
