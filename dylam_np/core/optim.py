"""Adam and gradient clipping by global norm, over lists of parameter arrays."""
import numpy as np

from .state_dicts import check_array, check_int, check_parts, check_real


class Adam:
    """Adam (Kingma and Ba, 2015) with bias correction, updating arrays in place.

    For each parameter ``p`` with gradient ``g``, at step ``t = 1, 2, ...``, written as NumPy
    evaluates it, each product and quotient in the order ``step`` computes it (left to right,
    inner parentheses first). Floating-point products do not associate, so a re-implementation
    that wants the same bits must keep this order: ``(1 - beta2) * g * g`` is
    ``((1 - beta2) * g) * g``, which can differ from ``(g * g) * (1 - beta2)`` in the last bit::

        m = m * beta1 + g * (1 - beta1)
        v = v * beta2 + (g * g) * (1 - beta2)
        m_hat = m / (1 - beta1 ** t)
        v_hat = v / (1 - beta2 ** t)
        p = p - (m_hat * lr) / (np.sqrt(v_hat) + eps)

    ``lr`` is a plain attribute so a schedule can anneal it between steps. PPO uses
    ``eps = 1e-5`` (as the thesis's reference PPO implementation does); the default 1e-8 is
    Adam's own.
    """

    def __init__(self, params, grads, lr=1e-3, betas=(0.9, 0.999), eps=1e-8):
        if len(params) != len(grads):
            raise ValueError(f"got {len(params)} parameter arrays but {len(grads)} gradients")
        if not lr > 0:
            raise ValueError(f"learning rate must be positive, got {lr}")
        if not (0.0 <= betas[0] < 1.0 and 0.0 <= betas[1] < 1.0):
            raise ValueError(f"betas must be in [0, 1), got {betas}")
        if not eps > 0:
            raise ValueError(f"eps must be positive, got {eps}")
        self.params, self.grads = list(params), list(grads)
        self.lr, self.betas, self.eps = float(lr), tuple(betas), float(eps)
        self.t = 0
        self.m = [np.zeros_like(p) for p in self.params]
        self.v = [np.zeros_like(p) for p in self.params]
        # scratch arrays: the step writes its intermediates into them instead of new ones
        self._scratch = [(np.empty_like(p), np.empty_like(p)) for p in self.params]

    def step(self):
        self.t += 1
        beta1, beta2 = self.betas
        c1 = 1.0 - beta1 ** self.t
        c2 = 1.0 - beta2 ** self.t
        for p, g, m, v, (s1, s2) in zip(self.params, self.grads, self.m, self.v, self._scratch):
            m *= beta1
            m += np.multiply(g, 1.0 - beta1, out=s1)
            v *= beta2
            v += np.multiply(np.multiply(g, g, out=s1), 1.0 - beta2, out=s1)
            # p -= lr * (m / c1) / (sqrt(v / c2) + eps), one operation at a time
            step = np.multiply(np.divide(m, c1, out=s1), self.lr, out=s1)
            denom = np.sqrt(np.divide(v, c2, out=s2), out=s2)
            denom += self.eps
            p -= np.divide(step, denom, out=s1)

    def state_dict(self):
        return {"t": self.t, "lr": self.lr,
                "m": {str(i): m.copy() for i, m in enumerate(self.m)},
                "v": {str(i): v.copy() for i, v in enumerate(self.v)}}

    def check_state_dict(self, state, where=""):
        """``ValueError`` (one line) unless ``state`` is an Adam state for these parameters;
        changes nothing."""
        moments = {str(i): (lambda v, w, p=p: check_array(v, w, p.shape))
                   for i, p in enumerate(self.params)}
        check_parts(state, {"t": check_int, "lr": lambda v, w: check_real(v, w, 0.0, above=True),
                            "m": lambda v, w: check_parts(v, moments, w),
                            "v": lambda v, w: check_parts(v, moments, w)}, where)

    def load_state_dict(self, state):
        self.check_state_dict(state)  # every array before loading any
        self.t, self.lr = int(state["t"]), float(state["lr"])
        for i, (m, v) in enumerate(zip(self.m, self.v)):
            m[...] = state["m"][str(i)]
            v[...] = state["v"][str(i)]


def global_norm(grads):
    """The Euclidean norm of all gradient arrays taken together as one vector."""
    return float(np.sqrt(sum(float(np.vdot(g, g)) for g in grads)))


def clip_grad_norm(grads, max_norm):
    """Scale all gradients in place so that their global norm is at most ``max_norm``.

    Returns the norm before clipping. Above the bound the gradients are multiplied by
    ``max_norm / norm``, so the norm afterwards equals the bound (PyTorch adds 1e-6 to the
    denominator; we do not, so the bound is met exactly); at or below it nothing changes.
    """
    if not max_norm > 0:
        raise ValueError(f"max_norm must be positive, got {max_norm}")
    norm = global_norm(grads)
    if norm > max_norm:
        scale = max_norm / norm
        for g in grads:
            g *= scale
    return norm
