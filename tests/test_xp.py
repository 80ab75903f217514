"""The array namespace: one function, evaluated by torch and by CasADi, gives one number."""

import casadi as ca
import numpy as np
import pytest
import torch

from toolbox.xp import CASADI, TORCH, namespace


def _f(ns, w, x):
    """A function that uses every structural operation of the namespace."""
    h = ns.tanh(ns.matmul(x, w))
    z = ns.cat([h, ns.ones(x, 1), ns.take(x, [1, 0, 1])])
    s = ns.softmax(z) * ns.exp(-ns.abs(z)) + ns.sin(z) * ns.cos(z)
    s = ns.where(z > 0.1, s, 2 * s) + ns.fmax(z, 0.2) - ns.clip(z, -0.1, 0.1)
    m = ns.reshape(ns.rows(s, 0), 2, 4) if s.shape[-1] == 8 else s
    return ns.sum(ns.sum_rows(ns.matmul(ns.T(m), m))) + ns.rows(ns.max(ns.cols(s, 1, 3)), 0)


@pytest.fixture
def data():
    rng = np.random.default_rng(0)
    return rng.normal(size=(3, 2, 4)), rng.normal(size=(3, 2, 2))


def test_torch_and_casadi_agree_with_gradients(data):
    w, x = data
    wt = torch.tensor(w, requires_grad=True)
    y = _f(TORCH, wt, torch.tensor(x))
    g = TORCH.gradient(y, wt)
    ws, xs = ca.SX.sym("w", 2, 4), ca.SX.sym("x", 2, 2)
    ys = _f(CASADI, ws, xs)
    fun = ca.Function("f", [ws, xs], [ys, CASADI.gradient(ys, ws)])
    for r in range(3):
        yc, gc = fun(w[r], x[r])
        assert float(yc) == pytest.approx(float(y[r].detach()), rel=1e-12)
        np.testing.assert_allclose(np.array(gc), g[r].detach().numpy(), rtol=1e-10, atol=1e-12)


def test_gradient_against_finite_differences(data):
    w, x = data
    ws, xs = ca.SX.sym("w", 2, 4), ca.SX.sym("x", 2, 2)
    ys = _f(CASADI, ws, xs)
    fun = ca.Function("f", [ws, xs], [ys, CASADI.gradient(ys, ws)])
    g = np.array(fun(w[0], x[0])[1])
    eps = 1e-6
    for i, j in [(0, 0), (1, 3), (0, 2)]:
        wp, wm = w[0].copy(), w[0].copy()
        wp[i, j] += eps
        wm[i, j] -= eps
        fd = (float(fun(wp, x[0])[0]) - float(fun(wm, x[0])[0])) / (2 * eps)
        assert g[i, j] == pytest.approx(fd, rel=1e-5, abs=1e-8)


def test_reshape_is_row_major_in_both():
    v = np.arange(6.0).reshape(1, 6)
    t = TORCH.reshape(torch.tensor(v), 2, 3).numpy()
    c = np.array(ca.evalf(CASADI.reshape(ca.SX(v), 2, 3)))
    np.testing.assert_array_equal(t, v.reshape(2, 3))
    np.testing.assert_array_equal(c, v.reshape(2, 3))


def test_jtimes_is_the_transposed_jacobian_product(data):
    w, x = data
    ws = ca.SX.sym("w", 2, 4)
    y = CASADI.matmul(ca.DM(x[0]), ws)  # (2, 4)
    v = np.ones((2, 4))
    got = np.array(ca.evalf(ca.substitute(CASADI.jtimes(y, ws, ca.DM(v)), ws, ca.DM(w[0]))))
    np.testing.assert_allclose(got, x[0].T @ v)
    wt = torch.tensor(w, requires_grad=True)
    yt = TORCH.matmul(torch.tensor(x), wt)
    np.testing.assert_allclose(TORCH.jtimes(yt, wt, torch.ones_like(yt))[0].detach().numpy(),
                               x[0].T @ v)


def test_namespace_picks_by_type():
    assert namespace(ca.SX.sym("a")) is CASADI
    assert namespace(torch.zeros(1)) is TORCH


def test_const_is_the_same_matrix_in_both():
    a = np.array([[1.0, 2.0], [3.0, 4.0]])
    x = np.array([[0.5, -1.0]])
    t = TORCH.matmul(torch.tensor(x), TORCH.const(a)).numpy()
    c = np.array(ca.evalf(CASADI.matmul(ca.DM(x), CASADI.const(a))))
    np.testing.assert_array_equal(t, x @ a)
    np.testing.assert_array_equal(c, x @ a)
