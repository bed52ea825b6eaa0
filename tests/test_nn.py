"""Tests of dylam_np/core/nn.py: layers, the MLP and its backprop, initialisation, target updates,
and saving state.

Gradients are checked against centred finite differences in float64 (dylam_np/core/gradcheck.py)
on a random scalar loss ``L = sum(G * f(x))`` with a fixed random ``G``, so every output
matters; where torch is installed, also against torch autograd in float64. Each test prints
its worst error (``pytest -s`` shows the lines).
"""
import re

import numpy as np
import pytest

from dylam_np.core.nn import (SQRT2, MLP, Linear, ReLU, Tanh, load_state, orthogonal,
                         save_state, soft_update)
from dylam_np.core.gradcheck import check_grads, numerical_grad

DEPTHS = [[3, 1], [4, 7, 2], [5, 8, 8, 6, 3]]
TORCH_TOL = 1e-10


# ---- helpers --------------------------------------------------------------------------


def _randomise_biases(net, rng, scale=0.5):
    """Biases start at 0; non-zero ones make the check cover ``+ b`` in every layer."""
    for layer in net.linears:
        layer.b[...] = scale * rng.standard_normal(layer.b.shape)


def _shift_off_kink(values, margin):
    """The smallest shift ``d`` with ``|values + d| >= margin`` for every entry."""
    candidates = [0.0] + [s * 1.001 * margin - v for v in values for s in (1.0, -1.0)]
    for d in sorted(candidates, key=abs):
        if np.all(np.abs(values + d) >= margin):
            return d
    raise AssertionError("unreachable: a large enough shift always works")


def _keep_relu_off_kink(net, x, margin=1e-2):
    """Shift the bias of every unit that feeds a ReLU so that, on the batch ``x``, each of
    its pre-activations is at least ``margin`` from the kink at 0. A finite-difference step
    of 2h = 2e-4 on a weight or input moves a pre-activation by far less than 1e-2."""
    a = x
    for i, layer in enumerate(net.layers):
        if isinstance(layer, Linear):
            z = a @ layer.W + layer.b
            if i + 1 < len(net.layers) and isinstance(net.layers[i + 1], ReLU):
                for j in range(z.shape[1]):
                    layer.b[j] += _shift_off_kink(z[:, j], margin)
                z = a @ layer.W + layer.b
                assert np.min(np.abs(z)) >= 0.999 * margin
            a = z
        else:
            a = np.maximum(a, 0.0) if isinstance(layer, ReLU) else np.tanh(a)


def _analytic(net, x, G):
    """Parameter and input gradients of ``L = sum(G * net(x))`` by backprop (copies)."""
    net.zero_grad()
    net.forward(x)
    dx = net.backward(G)
    return [g.copy() for g in net.grads()], dx


def _param_names(net):
    return [f"{i}.{name}" for i in range(len(net.linears)) for name in ("W", "b")]


def _reference_forward(net, x, activation, output_activation=None):
    """The MLP's forward pass written out independently with einsum."""
    act = {"tanh": np.tanh, "relu": lambda z: np.maximum(z, 0.0)}
    a = x
    for i, lin in enumerate(net.linears):
        a = np.einsum("bi,io->bo", a, lin.W) + lin.b
        if i < len(net.linears) - 1:
            a = act[activation](a)
        elif output_activation is not None:
            a = act[output_activation](a)
    return a


# ---- finite-difference gradient checks: layers -----------------------------------------


def test_linear_gradients_match_finite_differences():
    rng = np.random.default_rng(0)
    layer = Linear(4, 3, rng=rng)
    layer.b[...] = rng.standard_normal(3)
    x = rng.standard_normal((5, 4))
    G = rng.standard_normal((5, 3))
    layer.forward(x)
    dx = layer.backward(G)
    loss = lambda: float(np.sum(G * layer.forward(x)))
    check_grads("Linear(4, 3)", [
        ("x", dx, numerical_grad(loss, x)),
        ("W", layer.dW.copy(), numerical_grad(loss, layer.W)),
        ("b", layer.db.copy(), numerical_grad(loss, layer.b)),
    ])


def test_linear_accumulates_parameter_gradients_until_zeroed():
    rng = np.random.default_rng(1)
    net = MLP([4, 3], rng=rng)
    layer = net.linears[0]
    x, G = rng.standard_normal((6, 4)), rng.standard_normal((6, 3))
    net.zero_grad()
    for _ in range(2):
        net.forward(x)
        net.backward(G)
    # dL/dW = x^T G and dL/db = sum_batch G, added twice
    np.testing.assert_allclose(layer.dW, 2 * (x.T @ G), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(layer.db, 2 * G.sum(axis=0), rtol=1e-14, atol=1e-14)
    net.zero_grad()
    assert all(np.all(g == 0.0) for g in net.grads())


def test_tanh_gradient_matches_finite_differences():
    rng = np.random.default_rng(2)
    x = 2.0 * rng.standard_normal((6, 5))
    G = rng.standard_normal((6, 5))
    layer = Tanh()
    np.testing.assert_allclose(layer.forward(x), np.tanh(x), rtol=0, atol=0)
    dx = layer.backward(G)
    check_grads("Tanh", [("x", dx, numerical_grad(lambda: float(np.sum(G * layer.forward(x))), x))])


def test_relu_gradient_matches_finite_differences_away_from_the_kink():
    rng = np.random.default_rng(3)
    # |x| > 1e-3 by construction, while the stencil moves x by at most 2h = 2e-4
    x = rng.choice([-1.0, 1.0], size=(6, 5)) * (1e-3 + np.abs(rng.standard_normal((6, 5))))
    G = rng.standard_normal((6, 5))
    layer = ReLU()
    np.testing.assert_array_equal(layer.forward(x), np.where(x > 0, x, 0.0))
    dx = layer.backward(G)
    np.testing.assert_array_equal(dx, np.where(x > 0, G, 0.0))
    check_grads("ReLU", [("x", dx, numerical_grad(lambda: float(np.sum(G * layer.forward(x))), x))])


def test_relu_derivative_at_zero_is_zero():
    layer = ReLU()
    layer.forward(np.array([[0.0, -0.0, 1.0]]))
    np.testing.assert_array_equal(layer.backward(np.ones((1, 3))), [[0.0, 0.0, 1.0]])


# ---- finite-difference gradient checks: the MLP ----------------------------------------


def _check_mlp(label, net, x, G):
    grads, dx = _analytic(net, x, G)
    loss = lambda: float(np.sum(G * net.forward(x)))
    pairs = [(name, g, numerical_grad(loss, p))
             for name, g, p in zip(_param_names(net), grads, net.params())]
    pairs.append(("x", dx, numerical_grad(loss, x)))
    return check_grads(label, pairs)


@pytest.mark.parametrize("activation", ["tanh", "relu"])
@pytest.mark.parametrize("sizes", DEPTHS, ids=str)
def test_mlp_gradients_match_finite_differences(sizes, activation):
    rng = np.random.default_rng(10 + len(sizes))
    net = MLP(sizes, activation, rng=rng)
    _randomise_biases(net, rng)
    x = rng.standard_normal((4, sizes[0]))
    G = rng.standard_normal((4, sizes[-1]))
    if activation == "relu":
        _keep_relu_off_kink(net, x)
    np.testing.assert_allclose(net.forward(x), _reference_forward(net, x, activation),
                               rtol=1e-13, atol=1e-13)
    _check_mlp(f"MLP {sizes} {activation}", net, x, G)


@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_multi_head_mlp_gradients_match_finite_differences(activation):
    """The N-head critic: one trunk, N = 5 linear outputs with their own gains."""
    rng = np.random.default_rng(20)
    net = MLP([6, 9, 9, 5], activation, output_gain=[1.0, 0.5, 2.0, 1.0, 0.1], rng=rng)
    _randomise_biases(net, rng)
    x = rng.standard_normal((5, 6))
    G = rng.standard_normal((5, 5))
    if activation == "relu":
        _keep_relu_off_kink(net, x)
    _check_mlp(f"MLP [6, 9, 9, 5] {activation}, 5 heads", net, x, G)


@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_tanh_output_mlp_gradients_match_finite_differences(activation):
    """The DDPG actor: a tanh after the last linear layer."""
    rng = np.random.default_rng(21)
    net = MLP([4, 8, 8, 2], activation, output_activation="tanh", output_gain=1.5, rng=rng)
    _randomise_biases(net, rng)
    x = rng.standard_normal((5, 4))
    G = rng.standard_normal((5, 2))
    if activation == "relu":
        _keep_relu_off_kink(net, x)
    y = net.forward(x)
    np.testing.assert_allclose(y, _reference_forward(net, x, activation, "tanh"),
                               rtol=1e-13, atol=1e-13)
    assert np.all(np.abs(y) < 1.0)
    _check_mlp(f"MLP [4, 8, 8, 2] {activation}, tanh output", net, x, G)


def test_input_grad_matches_finite_differences_and_leaves_param_grads_untouched():
    """DDPG reads grad_a Q(s, a) from the critic without touching its parameter gradients."""
    rng = np.random.default_rng(22)
    net = MLP([5, 8, 8, 3], "relu", rng=rng)
    _randomise_biases(net, rng)
    x = rng.standard_normal((4, 5))
    G = rng.standard_normal((4, 3))
    _keep_relu_off_kink(net, x)
    net.zero_grad()
    dx = net.input_grad(x, G)
    assert all(np.all(g == 0.0) for g in net.grads())
    loss = lambda: float(np.sum(G * net.forward(x)))
    check_grads("MLP.input_grad [5, 8, 8, 3] relu", [("x", dx, numerical_grad(loss, x))])
    # after a real backward the gradients are non-zero; input_grad must leave them as they are
    net.forward(x)
    net.backward(G)
    before = [g.copy() for g in net.grads()]
    assert all(np.any(g != 0.0) for g in before)
    net.input_grad(rng.standard_normal((4, 5)), rng.standard_normal((4, 3)))
    for b, g in zip(before, net.grads()):
        np.testing.assert_array_equal(g, b)


def test_mse_loss_through_mlp_matches_finite_differences():
    """A critic regression ``L = mean((f(x) - y)^2)``: dL/df = 2 (f - y) / size."""
    rng = np.random.default_rng(23)
    net = MLP([4, 10, 10, 3], "tanh", rng=rng)
    _randomise_biases(net, rng)
    x = rng.standard_normal((6, 4))
    y = rng.standard_normal((6, 3))
    loss = lambda: float(np.mean((net.forward(x) - y) ** 2))
    net.zero_grad()
    f = net.forward(x)
    dx = net.backward(2.0 * (f - y) / f.size)
    grads = [g.copy() for g in net.grads()]
    pairs = [(name, g, numerical_grad(loss, p))
             for name, g, p in zip(_param_names(net), grads, net.params())]
    pairs.append(("x", dx, numerical_grad(loss, x)))
    check_grads("MSE loss through MLP [4, 10, 10, 3] tanh", pairs)


# ---- torch autograd in float64 ----------------------------------------------------------


def _torch_copy(torch, net):
    """The same network in torch; torch's Linear weight is (out, in), ours W is (in, out)."""
    modules = []
    for layer in net.layers:
        if isinstance(layer, Linear):
            n_in, n_out = layer.W.shape
            lin = torch.nn.Linear(n_in, n_out, dtype=torch.float64)
            with torch.no_grad():
                lin.weight.copy_(torch.tensor(layer.W.T))
                lin.bias.copy_(torch.tensor(layer.b))
            modules.append(lin)
        else:
            modules.append(torch.nn.Tanh() if isinstance(layer, Tanh) else torch.nn.ReLU())
    return torch.nn.Sequential(*modules)


TORCH_CASES = [(sizes, act, None, 1.0) for sizes in DEPTHS for act in ("tanh", "relu")] + [
    ([6, 9, 9, 5], "tanh", None, [1.0, 0.5, 2.0, 1.0, 0.1]),
    ([4, 8, 8, 2], "relu", "tanh", 1.5),
]


@pytest.mark.parametrize("sizes,activation,output_activation,output_gain", TORCH_CASES,
                         ids=[f"{c[0]}-{c[1]}-{c[2]}" for c in TORCH_CASES])
def test_mlp_matches_torch_autograd(sizes, activation, output_activation, output_gain):
    torch = pytest.importorskip("torch")
    rng = np.random.default_rng(30)
    net = MLP(sizes, activation, output_activation, output_gain=output_gain, rng=rng)
    _randomise_biases(net, rng)
    x = rng.standard_normal((7, sizes[0]))
    G = rng.standard_normal((7, sizes[-1]))
    net.zero_grad()
    y = net.forward(x)
    dx = net.backward(G)

    tnet = _torch_copy(torch, net)
    tx = torch.tensor(x, requires_grad=True)
    ty = tnet(tx)
    (ty * torch.tensor(G)).sum().backward()
    tlinears = [m for m in tnet if isinstance(m, torch.nn.Linear)]
    diffs = {"output": np.max(np.abs(y - ty.detach().numpy())),
             "x": np.max(np.abs(dx - tx.grad.numpy()))}
    for i, (lin, tlin) in enumerate(zip(net.linears, tlinears)):
        diffs[f"{i}.W"] = np.max(np.abs(lin.dW - tlin.weight.grad.numpy().T))
        diffs[f"{i}.b"] = np.max(np.abs(lin.db - tlin.bias.grad.numpy()))
    worst = max(diffs.values())
    print(f"\ntorch MLP {sizes} {activation} out={output_activation}: "
          f"max abs diff {worst:.2e} (output {diffs['output']:.1e}, input grad {diffs['x']:.1e})")
    assert worst <= TORCH_TOL, diffs


# ---- orthogonal initialisation ----------------------------------------------------------


@pytest.mark.parametrize("gain", [1.0, SQRT2, 0.01])
@pytest.mark.parametrize("n_in,n_out", [(5, 3), (3, 5), (4, 4), (1, 6), (6, 1), (64, 64)])
def test_orthogonal_is_gain_times_an_orthonormal_matrix(n_in, n_out, gain):
    W = orthogonal(n_in, n_out, gain, np.random.default_rng(40))
    assert W.shape == (n_in, n_out) and W.dtype == np.float64
    if n_in >= n_out:  # orthonormal columns: W^T W = gain^2 I
        err = np.max(np.abs(W.T @ W - gain**2 * np.eye(n_out)))
        assert err <= 1e-12 * gain**2
    if n_in <= n_out:  # orthonormal rows: W W^T = gain^2 I
        err = np.max(np.abs(W @ W.T - gain**2 * np.eye(n_in)))
        assert err <= 1e-12 * gain**2


def test_orthogonal_per_head_gains_scale_the_columns():
    gains = np.array([1.0, 0.5, 2.0, 0.01])
    W = orthogonal(6, 4, gains, np.random.default_rng(41))
    # orthonormal columns scaled by g_j: W^T W = diag(g^2)
    assert np.max(np.abs(W.T @ W - np.diag(gains**2))) <= 1e-12 * gains.max() ** 2
    # more heads than inputs: the unscaled rows are orthonormal
    W = orthogonal(2, 4, gains, np.random.default_rng(42))
    U = W / gains
    assert np.max(np.abs(U @ U.T - np.eye(2))) <= 1e-12


def test_orthogonal_is_sign_symmetric():
    """The signs of R's diagonal are folded into Q, so entries are symmetric about 0
    (without the fold, LAPACK's QR gives W[0, 0] one sign almost always)."""
    rng = np.random.default_rng(43)
    first = np.array([orthogonal(3, 3, 1.0, rng)[0, 0] for _ in range(4000)])
    # Haar-distributed 3x3: E[w] = 0, Var[w] = 1/3, so the mean has std 0.009
    assert abs(first.mean()) < 0.05
    assert 0.45 < np.mean(first > 0) < 0.55


def test_orthogonal_honours_dtype():
    W = orthogonal(5, 3, 1.0, np.random.default_rng(44), dtype=np.float32)
    assert W.dtype == np.float32


def test_mlp_layers_gains_and_zero_biases():
    net = MLP([6, 5, 4, 3], "relu", "tanh", hidden_gain=2.0, output_gain=[0.5, 1.0, 3.0],
              rng=np.random.default_rng(45))
    assert [type(layer) for layer in net.layers] == [Linear, ReLU, Linear, ReLU, Linear, Tanh]
    assert [lin.W.shape for lin in net.linears] == [(6, 5), (5, 4), (4, 3)]
    for lin in net.linears[:2]:  # hidden: W^T W = 4 I
        n_out = lin.W.shape[1]
        assert np.max(np.abs(lin.W.T @ lin.W - 4.0 * np.eye(n_out))) <= 4e-12
    W = net.linears[2].W  # heads: W^T W = diag(0.25, 1, 9)
    assert np.max(np.abs(W.T @ W - np.diag([0.25, 1.0, 9.0]))) <= 9e-12
    assert all(np.all(lin.b == 0.0) for lin in net.linears)
    assert net.n_params == 6 * 5 + 5 + 5 * 4 + 4 + 4 * 3 + 3


def test_mlp_default_gains_are_sqrt2_hidden_and_1_output():
    net = MLP([8, 64, 64, 1], rng=np.random.default_rng(46))
    W0, W1, W2 = (lin.W for lin in net.linears)
    assert np.max(np.abs(W0 @ W0.T - 2.0 * np.eye(8))) <= 2e-12  # 8 -> 64: rows
    assert np.max(np.abs(W1.T @ W1 - 2.0 * np.eye(64))) <= 2e-12
    assert abs((W2.T @ W2)[0, 0] - 1.0) <= 1e-12
    assert [type(layer) for layer in net.layers] == [Linear, Tanh, Linear, Tanh, Linear]


@pytest.mark.parametrize("kwargs,bad", [({"activation": "sigmoid"}, "'sigmoid'"),
                                        ({"output_activation": "softmax"}, "'softmax'")])
def test_mlp_unknown_activation_raises_naming_it(kwargs, bad):
    with pytest.raises(ValueError, match=bad):
        MLP([3, 4, 2], **kwargs)


@pytest.mark.parametrize("sizes", [[3], [3, 0, 2]])
def test_mlp_invalid_sizes_raise(sizes):
    with pytest.raises(ValueError, match="sizes"):
        MLP(sizes)


# ---- target networks ---------------------------------------------------------------------


def _pair(sizes_t, sizes_s, seed=50):
    return (MLP(sizes_t, rng=np.random.default_rng(seed)),
            MLP(sizes_s, rng=np.random.default_rng(seed + 1)))


@pytest.mark.parametrize("rate", [0.0, 0.005, 0.3, 1.0])
def test_soft_update_is_rate_source_plus_one_minus_rate_target(rate):
    target, source = _pair([3, 5, 2], [3, 5, 2])
    _randomise_biases(source, np.random.default_rng(52))
    old_t = [p.copy() for p in target.params()]
    old_s = [p.copy() for p in source.params()]
    soft_update(target, source, rate)
    for p_t, t0, s0, p_s in zip(target.params(), old_t, old_s, source.params()):
        np.testing.assert_allclose(p_t, rate * s0 + (1.0 - rate) * t0, rtol=1e-15, atol=1e-16)
        np.testing.assert_array_equal(p_s, s0)  # the source is not touched


def test_soft_update_at_1_copies_into_separate_arrays():
    target, source = _pair([3, 5, 2], [3, 5, 2])
    _randomise_biases(source, np.random.default_rng(53))
    soft_update(target, source, 1.0)
    for p_t, p_s in zip(target.params(), source.params()):
        np.testing.assert_array_equal(p_t, p_s)
        assert p_t is not p_s
    x = np.random.default_rng(54).standard_normal((3, 3))
    np.testing.assert_array_equal(target(x), source(x))
    source.linears[0].W += 1.0
    assert not np.array_equal(target.linears[0].W, source.linears[0].W)


@pytest.mark.parametrize("rate", [-0.1, 1.5, float("nan")])
def test_soft_update_rejects_rate_outside_0_1(rate):
    target, source = _pair([3, 2], [3, 2])
    with pytest.raises(ValueError, match=str(rate)):
        soft_update(target, source, rate)


def test_soft_update_shape_mismatch_raises():
    target, source = _pair([3, 4, 2], [3, 4, 3])
    with pytest.raises(ValueError, match=r"\(4, 2\).*\(4, 3\)"):
        soft_update(target, source, 0.5)


def test_soft_update_shape_mismatch_leaves_target_unchanged():
    target, source = _pair([3, 4, 2], [3, 4, 3])
    before = [p.copy() for p in target.params()]
    with pytest.raises(ValueError):
        soft_update(target, source, 0.5)
    for p, b in zip(target.params(), before):
        np.testing.assert_array_equal(p, b)


def test_soft_update_rejects_different_number_of_layers():
    target, source = _pair([3, 4], [3, 4, 4])
    with pytest.raises(ValueError):
        soft_update(target, source, 0.5)


# ---- saving and loading state -----------------------------------------------------------


def _assert_same(loaded, expected, where="state"):
    if isinstance(expected, dict):
        assert isinstance(loaded, dict) and set(loaded) == set(expected), where
        for key in expected:
            _assert_same(loaded[key], expected[key], f"{where}/{key}")
    elif isinstance(expected, np.ndarray):
        assert isinstance(loaded, np.ndarray), where
        assert loaded.dtype == expected.dtype and loaded.shape == expected.shape, where
        np.testing.assert_array_equal(loaded, expected, err_msg=where)
    else:
        assert type(loaded) is type(expected), (where, type(loaded), type(expected))
        if isinstance(expected, list):
            assert len(loaded) == len(expected), where
            for i, (a, b) in enumerate(zip(loaded, expected)):
                _assert_same(a, b, f"{where}[{i}]")
        else:
            assert loaded == expected, where


def test_save_load_state_round_trip_of_nested_dicts(tmp_path):
    rng = np.random.default_rng(60)
    rng.integers(0, 10, size=3, dtype=np.uint32)  # leaves a buffered 32-bit half in the state
    rng_state = rng.bit_generator.state
    assert rng_state["state"]["state"] > 2**64  # a 128-bit int: JSON, not int64
    state = {
        "actor": {"0.W": rng.standard_normal((3, 4)), "0.b": np.zeros(4, dtype=np.float32)},
        "optim": {"t": 12, "lr": 2.5e-4, "m": {"0": np.arange(6.0).reshape(2, 3)}},
        "rng": rng_state,
        "step": 2**70 + 3, "negative": -7, "third": 1 / 3, "flag": True, "name": "ppo",
        "sizes": [8, [64, 64], 4.5, "tanh"],
        "ints": np.array([1, -2, 3], dtype=np.int64), "scalar": np.array(3.25),
        "deep": {"a": {"b": {"c": np.ones((2, 2, 2))}}},
    }
    path = tmp_path / "checkpoint.npz"
    save_state(path, state)
    loaded = load_state(path)
    _assert_same(loaded, state)
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def test_restored_generator_state_reproduces_the_same_draws(tmp_path):
    rng = np.random.default_rng(61)
    rng.standard_normal(7)
    rng.integers(0, 100, size=1, dtype=np.uint32)
    save_state(tmp_path / "rng.npz", {"rng": rng.bit_generator.state})
    expected = (rng.random(5), rng.integers(0, 2**31, size=5, dtype=np.uint32),
                rng.standard_normal(5))
    restored = np.random.Generator(np.random.PCG64())
    restored.bit_generator.state = load_state(tmp_path / "rng.npz")["rng"]
    got = (restored.random(5), restored.integers(0, 2**31, size=5, dtype=np.uint32),
           restored.standard_normal(5))
    for a, b in zip(got, expected):
        np.testing.assert_array_equal(a, b)


def test_save_state_overwrites_and_a_failed_save_keeps_the_old_file(tmp_path):
    path = tmp_path / "ckpt.npz"
    save_state(path, {"x": np.zeros(2)})
    save_state(path, {"x": np.ones(3), "n": 1})
    good = load_state(path)
    with pytest.raises(ValueError, match="'bad/key'"):
        save_state(path, {"x": np.full(3, 9.0), "bad/key": 1})
    with pytest.raises(TypeError):
        save_state(path, {"x": np.full(3, 9.0), "thing": object()})
    _assert_same(load_state(path), good)
    np.testing.assert_array_equal(good["x"], np.ones(3))
    assert list(tmp_path.iterdir()) == [path]


def test_mlp_state_dict_round_trip_gives_identical_outputs(tmp_path):
    a = MLP([4, 6, 3], rng=np.random.default_rng(62))
    _randomise_biases(a, np.random.default_rng(63))
    b = MLP([4, 6, 3], rng=np.random.default_rng(64))
    x = np.random.default_rng(65).standard_normal((5, 4))
    assert not np.allclose(a(x), b(x))
    state = a.state_dict()
    assert set(state) == {"0.W", "0.b", "1.W", "1.b"}
    b.load_state_dict(state)
    np.testing.assert_array_equal(b(x), a(x))
    # the state is a copy: later changes to a do not leak into it
    y = a(x)
    a.linears[0].W += 1.0
    c = MLP([4, 6, 3], rng=np.random.default_rng(66))
    save_state(tmp_path / "net.npz", {"critic": state})
    c.load_state_dict(load_state(tmp_path / "net.npz")["critic"])
    np.testing.assert_array_equal(c(x), y)


@pytest.mark.parametrize("key,value", [("0.W", np.zeros((4, 5))), ("1.b", np.zeros(4))])
def test_mlp_load_state_dict_wrong_shape_names_the_parameter(key, value):
    net = MLP([4, 6, 3], rng=np.random.default_rng(67))
    state = net.state_dict()
    state[key] = value
    with pytest.raises(ValueError, match=re.escape(f"parameter {key} has shape {value.shape}")):
        MLP([4, 6, 3], rng=np.random.default_rng(68)).load_state_dict(state)


def test_flatten_params_keeps_values_and_shares_memory():
    from dylam_np.core.nn import flatten_params
    rng = np.random.default_rng(0)
    a, b = MLP([3, 5, 2], rng=rng), MLP([3, 4, 4, 1], rng=rng)
    x = rng.normal(size=(6, 3))
    before = (a.forward(x).copy(), b.forward(x).copy(), [p.copy() for p in a.params() + b.params()])
    params, grads = flatten_params(a, b)
    assert params.size == a.n_params + b.n_params == grads.size
    assert np.array_equal(params, np.concatenate([p.ravel() for p in before[2]]))
    assert np.array_equal(a.forward(x), before[0]) and np.array_equal(b.forward(x), before[1])
    a.zero_grad()
    b.zero_grad()
    a.forward(x)
    a.backward(np.ones((6, 2)))
    assert np.array_equal(grads[:a.n_params], np.concatenate([g.ravel() for g in a.grads()]))
    assert np.all(grads[a.n_params:] == 0) and np.any(grads != 0)
    params -= 1.0  # an optimiser step on the flat vector moves the layers' own arrays
    assert np.array_equal(a.linears[0].W, before[2][0] - 1.0)
