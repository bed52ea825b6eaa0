"""Layers, the MLP and backpropagation written by hand, in plain NumPy.

Every layer has an explicit ``forward(x)`` that caches what the backward pass needs, and a
``backward(grad_out)`` that returns the gradient with respect to the layer's *input* and
accumulates the gradients of its parameters (``+=``, so call ``zero_grad`` between steps).
There is no tape: the MLP simply calls its layers' ``backward`` in reverse order.

Shapes: a batch of ``B`` inputs of width ``n_in`` is an array ``x[B, n_in]``; a ``Linear``
layer stores ``W[n_in, n_out]`` and ``b[n_out]`` and computes ``y = x @ W + b``.

The gradient with respect to the input is a first-class result. DDPG needs
``grad_a Q(s, a)`` (Eqs. 2.9 and 2.11 of the thesis) without touching the critic's
parameter gradients: ``backward(grad_out, param_grads=False)`` gives exactly that.
"""
import json
import os
import tempfile

import numpy as np

from .state_dicts import join_key

SQRT2 = float(np.sqrt(2.0))


def orthogonal(n_in, n_out, gain, rng, dtype=np.float64):
    """An ``(n_in, n_out)`` matrix with orthonormal rows or columns, times ``gain``.

    Saxe et al.'s orthogonal initialisation, the one PPO implementations use: the QR
    decomposition of a standard normal matrix, with the signs of R's diagonal folded into Q
    so that the result is uniformly distributed over orthogonal matrices. ``gain`` may be a
    scalar or one gain per output column (per critic head).
    """
    rows, cols = n_out, n_in  # torch's (out, in) convention; transposed at the end
    a = rng.standard_normal((max(rows, cols), min(rows, cols)))
    q, r = np.linalg.qr(a)
    q = q * np.sign(np.diag(r))
    if rows < cols:
        q = q.T
    w = q[:rows, :cols].T  # (n_in, n_out)
    gain = np.broadcast_to(np.asarray(gain, dtype=np.float64), (n_out,))
    return (w * gain).astype(dtype)


class Linear:
    """Affine layer ``y = x W + b``."""

    def __init__(self, n_in, n_out, gain=SQRT2, rng=None, dtype=np.float64):
        rng = np.random.default_rng() if rng is None else rng
        self.W = orthogonal(n_in, n_out, gain, rng, dtype)
        self.b = np.zeros(n_out, dtype=dtype)
        self.dW = np.zeros_like(self.W)
        self.db = np.zeros_like(self.b)
        self._x = None

    # np.dot rather than @: for these 2-D arrays both are the same BLAS call, giving the
    # same bits, and np.dot's dispatch costs less, which counts at a batch of 4 rows
    def forward(self, x):
        self._x = x
        y = np.dot(x, self.W)
        y += self.b  # in place: the same sum as x W + b, one array fewer
        return y

    def backward(self, grad_out, param_grads=True, input_grad=True):
        # dL/dW = x^T dL/dy ; dL/db = sum over the batch of dL/dy ; dL/dx = dL/dy W^T
        if param_grads:
            self.dW += np.dot(self._x.T, grad_out)
            self.db += np.add.reduce(grad_out, axis=0)  # grad_out.sum(axis=0), unwrapped
        return np.dot(grad_out, self.W.T) if input_grad else None

    def params(self):
        return [self.W, self.b]

    def grads(self):
        return [self.dW, self.db]


class Tanh:
    """Element-wise ``tanh``."""

    def forward(self, x):
        self._y = np.tanh(x)
        return self._y

    def backward(self, grad_out, param_grads=True):
        # d tanh(x)/dx = 1 - tanh(x)^2
        return grad_out * (1.0 - self._y * self._y)

    def params(self):
        return []

    def grads(self):
        return []


class ReLU:
    """Element-wise ``max(x, 0)``; the derivative at exactly 0 is taken as 0."""

    def forward(self, x):
        self._mask = x > 0
        return x * self._mask

    def backward(self, grad_out, param_grads=True):
        # d relu(x)/dx = 1 if x > 0 else 0
        return grad_out * self._mask

    def params(self):
        return []

    def grads(self):
        return []


ACTIVATIONS = {"tanh": Tanh, "relu": ReLU}


class MLP:
    """A multilayer perceptron ``sizes[0] -> ... -> sizes[-1]`` with hand-written backprop.

    Hidden layers use ``activation`` ("tanh" or "relu") and orthogonal weights with gain
    ``hidden_gain``; the last layer is linear with gain ``output_gain`` (a scalar, or one
    gain per output: the N-head critic of DyLam is an MLP whose last layer has N outputs),
    followed by ``output_activation`` if given ("tanh" for the DDPG actor). Biases start at 0.
    """

    def __init__(self, sizes, activation="tanh", output_activation=None, hidden_gain=SQRT2,
                 output_gain=1.0, rng=None, dtype=np.float64):
        sizes = [int(s) for s in sizes]
        if len(sizes) < 2 or min(sizes) < 1:
            raise ValueError(f"sizes must list at least two positive widths, got {sizes}")
        for name in (activation, output_activation):
            if name is not None and name not in ACTIVATIONS:
                raise ValueError(f"unknown activation {name!r}; valid: {sorted(ACTIVATIONS)}")
        rng = np.random.default_rng() if rng is None else rng
        self.sizes = sizes
        self.layers = []
        for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
            last = i == len(sizes) - 2
            self.layers.append(Linear(n_in, n_out, output_gain if last else hidden_gain, rng, dtype))
            if not last:
                self.layers.append(ACTIVATIONS[activation]())
            elif output_activation is not None:
                self.layers.append(ACTIVATIONS[output_activation]())
        self.linears = [layer for layer in self.layers if isinstance(layer, Linear)]

    def forward(self, x):
        for layer in self.layers:
            x = layer.forward(x)
        return x

    __call__ = forward

    def backward(self, grad_out, param_grads=True, input_grad=True):
        """Backpropagate ``dL/d output``; returns ``dL/d input``.

        With ``param_grads=False`` nothing is accumulated into the parameter gradients:
        this is how DDPG's actor update reads ``grad_a Q(s, a)`` from the critic. With
        ``input_grad=False`` the first layer skips ``dL/dx`` (nobody needs the gradient
        with respect to an observation) and None is returned.
        """
        first = self.layers[0]
        for layer in reversed(self.layers[1:]):
            grad_out = layer.backward(grad_out, param_grads)
        return first.backward(grad_out, param_grads, input_grad)

    def input_grad(self, x, grad_out):
        """``d (grad_out . f(x)) / dx`` at ``x``: a forward pass, then backward without
        touching the parameter gradients."""
        self.forward(x)
        return self.backward(grad_out, param_grads=False)

    def params(self):
        return [p for layer in self.linears for p in layer.params()]

    def grads(self):
        return [g for layer in self.linears for g in layer.grads()]

    def zero_grad(self):
        for g in self.grads():
            g.fill(0.0)

    @property
    def n_params(self):
        return sum(p.size for p in self.params())

    def state_dict(self):
        return {f"{i}.{name}": p.copy() for i, layer in enumerate(self.linears)
                for name, p in zip(("W", "b"), layer.params())}

    def check_state_dict(self, state, where=""):
        """``ValueError`` (one line, naming the parameter) unless ``state`` holds exactly this
        network's parameters, each a float array of its shape; changes nothing."""
        return self._loadable(state, where)

    def _loadable(self, state, where=""):
        if not isinstance(state, dict):
            raise ValueError(f"{where or 'the state'} is a {type(state).__name__}, expected "
                             "a dict of parameters")
        pairs, keys = [], set()
        for i, layer in enumerate(self.linears):  # check every array before loading any
            for name, p in zip(("W", "b"), layer.params()):
                key = f"{i}.{name}"
                keys.add(key)
                if key not in state:
                    raise ValueError(f"parameter {join_key(where, key)} is missing from the state")
                value = np.asarray(state[key])
                if value.shape != p.shape:
                    raise ValueError(f"parameter {join_key(where, key)} has shape "
                                     f"{value.shape}, the network expects {p.shape}")
                if value.dtype.kind != "f":
                    raise ValueError(f"parameter {join_key(where, key)} holds {value.dtype}, "
                                     "expected floating-point numbers")
                pairs.append((p, value))
        extra = sorted(set(state) - keys)
        if extra:
            raise ValueError(f"{where or 'the state'} has {', '.join(extra[:4])}, which this "
                             f"network of {len(self.linears)} layers has not")
        return pairs

    def load_state_dict(self, state):
        for p, value in self._loadable(state):
            p[...] = value


def flatten_params(*modules):
    """Move the parameters and gradients of ``modules`` into two flat vectors.

    Every ``Linear`` layer's ``W``, ``b``, ``dW``, ``db`` become views into one parameter
    vector and one gradient vector (values kept), so an optimiser can update all of them
    with a handful of NumPy calls instead of a handful per array: for PPO's small networks
    that is most of the cost of an Adam step. The layers work as before. Returns
    ``(params, grads)``, 1-D arrays of equal length.
    """
    linears = [layer for m in modules for layer in m.linears]
    total = sum(layer.W.size + layer.b.size for layer in linears)
    dtype = np.result_type(*[layer.W for layer in linears])
    params, grads = np.zeros(total, dtype=dtype), np.zeros(total, dtype=dtype)
    offset = 0
    for layer in linears:
        for name, gname in (("W", "dW"), ("b", "db")):
            value = getattr(layer, name)
            n = value.size
            view = params[offset:offset + n].reshape(value.shape)
            view[...] = value
            setattr(layer, name, view)
            setattr(layer, gname, grads[offset:offset + n].reshape(value.shape))
            offset += n
    return params, grads


def soft_update(target, source, rate):
    """Polyak update ``theta' <- rho * theta + (1 - rho) * theta'`` (Section 2.5, Algorithm 1,
    where the thesis calls ``rho = rate`` tau; this project keeps tau for Eq. 4.5).

    ``rate`` is the fraction of the *source* network taken at each call (DDPG's small step,
    e.g. 0.005); ``rate = 1`` copies the source.
    """
    if not 0.0 <= rate <= 1.0:
        raise ValueError(f"rate must be in [0, 1], got {rate}")
    targets, sources = target.params(), source.params()
    shapes_t, shapes_s = [p.shape for p in targets], [p.shape for p in sources]
    if shapes_t != shapes_s:  # checked before anything changes
        raise ValueError(f"networks differ in shape: {shapes_t} vs {shapes_s}")
    for p_t, p_s in zip(targets, sources):
        p_t *= 1.0 - rate
        p_t += rate * p_s


# --------------------------------------------------------------------------------------
# Saving and loading state: nested dicts of arrays (and JSON-able values) in one .npz file
# --------------------------------------------------------------------------------------

def _flatten(state, prefix=""):
    flat = {}
    for key, value in state.items():
        name = f"{prefix}{key}"
        if "/" in str(key):
            raise ValueError(f"state keys may not contain '/', got {key!r}")
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "/"))
        elif isinstance(value, np.ndarray):
            flat[name] = value
        elif isinstance(value, np.generic):  # numpy scalars: as 0-d arrays, type kept
            flat[name] = np.asarray(value)
        else:  # scalars, lists, RNG states (big ints): stored as a JSON string
            flat["json:" + name] = np.array(json.dumps(value))
    return flat


def save_state(path, state):
    """Write a nested dict of arrays to ``path`` (.npz) atomically.

    The file is written beside its destination and renamed into place, so an interrupted
    save never leaves a truncated checkpoint behind.
    """
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=directory, suffix=".tmp.npz")
    os.close(fd)
    try:
        np.savez(tmp, **_flatten(state))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def read_state_entry(path, key):
    """One entry of a file ``save_state`` wrote, ``key`` a ``/``-separated path, without
    reading the rest (a DDPG checkpoint holds the whole replay buffer)."""
    with np.load(os.fspath(path), allow_pickle=False) as data:
        if "json:" + key in data.files:
            return json.loads(str(data["json:" + key]))
        if key in data.files:
            return data[key]
    raise KeyError(f"{path} holds no {key!r}")


def load_state(path, keys=None):
    """Read what ``save_state`` wrote, as the same nested dict; with ``keys``, only the
    entries under those top-level keys (the others are not read)."""
    state = {}
    with np.load(os.fspath(path), allow_pickle=False) as data:
        for flat_key in data.files:
            is_json = flat_key.startswith("json:")
            key = flat_key[5:] if is_json else flat_key
            if keys is not None and key.split("/")[0] not in keys:
                continue
            value = json.loads(str(data[flat_key])) if is_json else data[flat_key]
            *parents, leaf = key.split("/")
            node = state
            for parent in parents:
                node = node.setdefault(parent, {})
            node[leaf] = value
    return state
