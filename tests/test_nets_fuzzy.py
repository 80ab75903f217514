"""The common network interface, the MLP adapter and the neuro-fuzzy networks (FNN, RNF, TSRNF)."""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
import torch
from matplotlib.figure import Figure

from toolbox.nets import FNN, RNF, TSRNF, BatchedMLP, BatchedNet, MLPNet, make_net
from toolbox.nets.plots import plot_memberships, plot_theta

pytestmark = pytest.mark.usefixtures("one_torch_thread")

KIND_OPTIONS = {
    "mlp": {"n_hidden": 4},
    "fnn": {"n_rules": 5},
    "fnn-grid": {"n_sets": 2},
    "rnf": {"n_sets": 2},
    "rnf-rules": {"n_rules": 4},
    "tsrnf": {"n_sets": 3},
    "tsrnf-rules": {"n_rules": 4},
}


def _make(name: str, runs: int, n_in: int, n_out: int, seed: int = 0, **extra):
    kind = name.split("-")[0]
    g = torch.Generator().manual_seed(seed)
    return make_net(kind, runs, n_in, n_out, generator=g, **{**KIND_OPTIONS[name], **extra})


def _x(runs: int, batch: int, n_in: int, seed: int = 1) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(runs, batch, n_in, generator=g, dtype=torch.float64) * 2 - 1


def _rollout(net, params, xs):
    """Outputs of a sequence ``xs`` (T, R, B, n_in) from the initial state."""
    state = net.initial_state(xs.shape[2])
    ys = []
    for x in xs:
        y, state = net.forward(params, x, state)
        ys.append(y)
    return torch.stack(ys), state


@pytest.mark.parametrize("name", list(KIND_OPTIONS))
def test_shapes_and_protocol(name):
    net = _make(name, 3, 2, 2)
    assert isinstance(net, BatchedNet)
    classes = {"mlp": MLPNet, "fnn": FNN, "rnf": RNF, "tsrnf": TSRNF}
    assert type(net) is classes[name.split("-")[0]]
    p = net.init_params()
    assert all(v.shape[0] == 3 and v.dtype == torch.float64 for v in p.values())
    state = net.initial_state(5)
    assert net.recurrent == name.startswith(("rnf", "tsrnf"))
    if net.recurrent:
        assert state.shape == (3, 5, net.n_state) and torch.all(state == 0)
    else:
        assert state is None
    y, new = net.forward(p, _x(3, 5, 2), state)
    assert y.shape == (3, 5, 2)
    assert (new is None) == (not net.recurrent)
    if net.recurrent:
        assert new.shape == state.shape and torch.all((new > 0) & (new <= 1))


@pytest.mark.parametrize("name", list(KIND_OPTIONS))
def test_runs_are_independent(name):
    net = _make(name, 3, 2, 1)
    p = net.init_params()
    xs = torch.stack([_x(3, 4, 2, seed=s) for s in range(3)])
    y, _ = _rollout(net, p, xs)
    changed = {k: v.clone() for k, v in p.items()}
    for v in changed.values():
        v[1] += 0.3
    y2, _ = _rollout(net, changed, xs)
    assert torch.equal(y[:, 0], y2[:, 0]) and torch.equal(y[:, 2], y2[:, 2])
    assert not torch.allclose(y[:, 1], y2[:, 1])
    single = _make(name, 1, 2, 1)
    for r in range(3):
        pr = {k: v[r:r + 1] for k, v in p.items()}
        yr, _ = _rollout(single, pr, xs[:, r:r + 1])
        torch.testing.assert_close(yr[:, 0], y[:, r], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", list(KIND_OPTIONS))
def test_seeded_init_is_deterministic(name):
    a, b, c = (_make(name, 2, 3, 1, seed=s).init_params() for s in (7, 7, 8))
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert any(not torch.equal(a[k], c[k]) for k in a)


def test_grid_centres_and_widths_from_input_range():
    net = TSRNF(2, 2, 1, n_sets=3, input_range=[(-2.0, 2.0), (0.0, 1.0)])
    p = net.init_params()
    torch.testing.assert_close(p["c"][1, 0], torch.tensor([-2.0, 0.0, 2.0], dtype=torch.float64))
    torch.testing.assert_close(p["c"][0, 1], torch.tensor([0.0, 0.5, 1.0], dtype=torch.float64))
    mu = net.memberships(p, torch.tensor([[-1.0], [0.25]], dtype=torch.float64))
    # halfway between neighbouring centres the two memberships cross at 0.5
    torch.testing.assert_close(mu[0, 0, :2, 0], torch.full((2,), 0.5, dtype=torch.float64))
    torch.testing.assert_close(mu[0, 1, :2, 0], torch.full((2,), 0.5, dtype=torch.float64))
    assert net.n_rules == 9 and net.alpha.tolist() == [list(t) for t in
                                                        itertools.product(range(3), repeat=2)]


def test_rules_layout_is_a_latin_hypercube():
    net = FNN(4, 3, 1, n_rules=6, generator=torch.Generator().manual_seed(3))
    p = net.init_params()
    even = torch.linspace(-1, 1, 6, dtype=torch.float64)
    for r in range(4):
        for i in range(3):
            torch.testing.assert_close(p["c"][r, i].sort().values, even)
    torch.testing.assert_close(p["c"][:, 0], even.expand(4, 6))
    assert not torch.equal(p["c"][0, 1], p["c"][1, 1]) or not torch.equal(p["c"][0, 2],
                                                                          p["c"][1, 2])


def test_fnn_equal_memberships_give_mean_of_consequents():
    net = FNN(2, 2, 3, n_rules=5, generator=torch.Generator().manual_seed(0))
    p = net.init_params()
    p["c"][:] = 0.2
    p["sigma"][:] = 0.7
    x = _x(2, 6, 2)
    y, _ = net.forward(p, x)
    rule = torch.einsum("rbi,rkip->rbkp", x, p["a"]) + p["b"][:, None]
    torch.testing.assert_close(y, rule.mean(2))


@pytest.mark.parametrize("name", ["fnn", "fnn-grid", "tsrnf", "tsrnf-rules"])
def test_normalised_strengths_sum_to_one(name):
    net = _make(name, 2, 2, 1)
    p = net.init_params()
    x = _x(2, 50, 2) * 3
    wbar = net.rule_strengths(p, x, net.initial_state(50))
    assert wbar.shape == (2, 50, net.n_rules)
    torch.testing.assert_close(wbar.sum(-1), torch.ones(2, 50, dtype=torch.float64))
    # far outside every membership all products underflow, the normalisation still holds
    far = torch.full((2, 1, 2), 80.0, dtype=torch.float64)
    y, _ = net.forward(p, far, net.initial_state(1))
    assert torch.isfinite(y).all()


def _numpy_reference(name, p, xs):
    """The recurrent premise, rules, (normalisation), consequents, written out in numpy."""
    c, s, th = (p[k][0].numpy() for k in ("c", "sigma", "theta"))
    n_in, m = c.shape
    prev = np.zeros((xs.shape[1], n_in, m))
    ys, states = [], []
    for x in xs:  # x (B, n_in) of run 0
        mu = np.exp(-((x[:, :, None] + th * prev - c) ** 2) / s**2)
        w = np.array([[np.prod([mu[b, i, rule[i]] for i in range(n_in)])
                       for rule in itertools.product(range(m), repeat=n_in)]
                      for b in range(x.shape[0])])
        if name == "rnf":
            y = w @ p["omega"][0].numpy()
        else:
            wbar = w / w.sum(1, keepdims=True)
            f = np.einsum("bi,kip->bkp", x, p["a"][0].numpy()) + p["b"][0].numpy()
            y = np.einsum("bk,bkp->bp", wbar, f)
        ys.append(y)
        states.append(mu.reshape(x.shape[0], -1))
        prev = mu
    return np.stack(ys), np.stack(states)


@pytest.mark.parametrize("name", ["rnf", "tsrnf"])
def test_recurrent_state_update_matches_hand_formula(name):
    net = _make(name, 2, 2, 2, theta_init=0.8)
    p = net.init_params()
    xs = torch.stack([_x(2, 3, 2, seed=s) for s in range(4)])
    state = net.initial_state(3)
    ys, states = [], []
    for x in xs:
        y, state = net.forward(p, x, state)
        ys.append(y[0])
        states.append(state[0])
    y_ref, s_ref = _numpy_reference(name, p, xs[:, 0].numpy())
    np.testing.assert_allclose(torch.stack(states).numpy(), s_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(torch.stack(ys).numpy(), y_ref, rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("name", ["rnf", "tsrnf", "rnf-rules", "tsrnf-rules"])
def test_theta_zero_equals_theta_false_and_theta_makes_it_recurrent(name):
    rec = _make(name, 2, 2, 1, theta_init=0.5)
    static = _make(name, 2, 2, 1, theta=False)
    assert rec.recurrent and not static.recurrent
    p = rec.init_params()
    xs = torch.stack([_x(2, 4, 2, seed=s) for s in range(3)])
    y_rec, _ = _rollout(rec, p, xs)
    p0 = {**p, "theta": torch.zeros_like(p["theta"])}
    y0, _ = _rollout(rec, p0, xs)
    y_static, _ = _rollout(static, {k: v for k, v in p.items() if k != "theta"}, xs)
    torch.testing.assert_close(y0, y_static, rtol=0, atol=0)
    # first step from the zero state is the static map; later steps depend on the past
    torch.testing.assert_close(y_rec[0], y_static[0], rtol=0, atol=0)
    assert (y_rec[1:] - y_static[1:]).abs().max() > 1e-6
    x = xs[0]
    s1 = torch.rand(2, 4, rec.n_state, generator=torch.Generator().manual_seed(5),
                    dtype=torch.float64)
    assert (rec.forward(p, x, s1)[0] - rec.forward(p, x, rec.initial_state(4))[0]).abs().max() \
        > 1e-6
    assert torch.equal(rec.forward(p, x, None)[0], rec.forward(p, x, rec.initial_state(4))[0])


@pytest.mark.parametrize("name", list(KIND_OPTIONS))
def test_autograd_gradient_matches_finite_differences(name):
    net = _make(name, 2, 2, 1, **({"theta_init": 0.5} if name.startswith(("rnf", "tsrnf"))
                                  else {}))
    p = net.init_params()
    keys = sorted(p)
    x = _x(2, 3, 2)
    state = None
    if net.recurrent:  # a non-trivial previous state
        _, state = net.forward(p, _x(2, 3, 2, seed=9), None)
    inputs = [p[k].clone().requires_grad_(True) for k in keys] + [x.clone().requires_grad_(True)]

    def fn(*args):
        y, s = net.forward(dict(zip(keys, args[:-1], strict=True)), args[-1], state)
        return (y, s) if s is not None else y

    assert torch.autograd.gradcheck(fn, inputs, eps=1e-6, atol=1e-6, rtol=1e-5)


def test_mlp_adapter_matches_batched_mlp():
    g = torch.Generator().manual_seed(4)
    net = make_net("mlp", 3, 2, 1, n_hidden=5, shortcut=True, slope=0.5, init=0.3, generator=g)
    assert isinstance(net, MLPNet) and not net.recurrent and net.initial_state(2) is None
    p = net.init_params()
    assert p["W1"].shape == (3, 3, 5) and p["W2"].shape == (3, 5 + 3, 1)
    x = _x(3, 4, 2).requires_grad_(True)
    ref = BatchedMLP(3, 2, 5, 1, shortcut=True, slope=0.5, init=0.3)
    y_ref = ref.forward(p, x.detach())[0]
    y, state = net.forward(p, x)
    assert state is None
    torch.testing.assert_close(y, y_ref)
    inputs = [p["W1"].clone().requires_grad_(True), p["W2"].clone().requires_grad_(True), x]
    assert torch.autograd.gradcheck(lambda w1, w2, z: net.forward({"W1": w1, "W2": w2}, z)[0],
                                    inputs, eps=1e-6, atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("name", ["fnn", "rnf", "tsrnf", "tsrnf-rules"])
def test_one_forward_pass_for_torch_and_casadi(name):
    """:meth:`apply` traced by CasADi on one run's symbols gives torch's batched numbers, and
    CasADi's weight gradient matches central differences of torch's forward pass."""
    import casadi as ca

    from toolbox.xp import CASADI

    net = _make(name, 2, 2, 2, **({"theta_init": 0.5} if name.startswith(("rnf", "tsrnf"))
                                  else {}))
    p = net.init_params()
    x = _x(2, 3, 2)
    state = net.forward(p, _x(2, 3, 2, seed=9), None)[1] if net.recurrent else None
    y, s = net.forward(p, x, state)
    flat = net.flat(p)
    w, xs = ca.SX.sym("w", 1, flat.shape[-1]), ca.SX.sym("x", 3, 2)
    ss = ca.SX.sym("s", 3, net.n_state) if net.recurrent else None
    yc, sc = net.apply(CASADI, w, xs, ss)
    loss = ca.sum1(ca.sum2(yc * ca.DM(np.arange(6.0).reshape(3, 2))))
    fun = ca.Function("f", [w, xs] + ([ss] if net.recurrent else []),
                      [yc, sc if net.recurrent else ca.SX(0), CASADI.gradient(loss, w)])
    for r in range(2):
        args = [flat[r].numpy(), x[r].numpy()] + ([state[r].numpy()] if net.recurrent else [])
        y_c, s_c, g_c = (np.array(v) for v in fun(*args))
        np.testing.assert_allclose(y_c, y[r].numpy(), rtol=1e-12, atol=1e-14)
        if net.recurrent:
            np.testing.assert_allclose(s_c, s[r].numpy(), rtol=1e-12, atol=1e-14)
        for k in (0, flat.shape[-1] // 2, flat.shape[-1] - 1):
            step = np.zeros(flat.shape[-1])
            step[k] = 1e-6
            f = [float(ca.sum1(ca.sum2(fun(args[0] + sgn * step, *args[1:])[0]
                                       * ca.DM(np.arange(6.0).reshape(3, 2)))))
                 for sgn in (1, -1)]
            assert g_c[0, k] == pytest.approx((f[0] - f[1]) / 2e-6, rel=1e-5, abs=1e-7)


def test_make_net_refuses_bad_kinds_and_options():
    with pytest.raises(ValueError, match=r"kind='rbf'.*allowed: mlp, fnn, rnf, tsrnf"):
        make_net("rbf", 1, 2, 1)
    with pytest.raises(ValueError, match=r"hidden=3.*'mlp'.*allowed: n_hidden"):
        make_net("mlp", 1, 2, 1, hidden=3)
    with pytest.raises(ValueError, match=r"theta=True.*'fnn'.*allowed: n_rules, n_sets"):
        make_net("fnn", 1, 2, 1, theta=True)
    with pytest.raises(ValueError, match=r"n_sets=0"):
        make_net("tsrnf", 1, 2, 1, n_sets=0)
    with pytest.raises(ValueError, match=r"n_sets=2 and n_rules=3"):
        make_net("rnf", 1, 2, 1, n_sets=2, n_rules=3)
    with pytest.raises(ValueError, match=r"grid rules.*n_rules"):
        make_net("rnf", 1, 10, 1, n_sets=3)
    with pytest.raises(ValueError, match=r"input_range=\(1.0, -1.0\)"):
        make_net("fnn", 1, 2, 1, input_range=(1.0, -1.0))
    with pytest.raises(ValueError, match=r"theta='no'.*True or False"):
        make_net("rnf", 1, 2, 1, theta="no")
    with pytest.raises(ValueError, match=r"init=-0.1.*>= 0"):
        make_net("tsrnf", 1, 2, 1, init=-0.1)
    with pytest.raises(ValueError, match=r"out='relu'.*linear, tanh"):
        make_net("mlp", 1, 2, 1, out="relu")
    with pytest.raises(ValueError, match=r"runs=0"):
        make_net("tsrnf", 0, 2, 1)
    with pytest.raises(ValueError, match=r"x of shape \(2, 3, 3\)"):
        net = make_net("fnn", 2, 2, 1)
        net.forward(net.init_params(), torch.zeros(2, 3, 3, dtype=torch.float64))


@pytest.mark.parametrize("name", ["tsrnf", "fnn"])
def test_regression_fit_reduces_mse_tenfold(name):
    torch.manual_seed(0)
    opts = {"n_sets": 4} if name != "fnn" else {"n_rules": 16}
    net = _make(name, 2, 2, 1, **opts)
    p = {k: v.clone().requires_grad_(True) for k, v in net.init_params().items()}
    g = torch.linspace(-1, 1, 12, dtype=torch.float64)
    x = torch.cartesian_prod(g, g).expand(2, -1, -1)
    target = (torch.sin(2 * x[..., 0]) * x[..., 1])[..., None]
    opt = torch.optim.Adam(list(p.values()), lr=0.02)

    def mse():
        return ((net.forward(p, x, net.initial_state(x.shape[1]))[0] - target) ** 2).mean((1, 2))

    first = mse().detach()
    for _ in range(300):
        opt.zero_grad()
        mse().sum().backward()
        opt.step()
    last = mse().detach()
    assert torch.all(last < first / 10), (first, last)


def test_plots_return_figures_with_one_axes_per_input():
    net = TSRNF(2, 3, 1, n_sets=2, generator=torch.Generator().manual_seed(0))
    p0 = net.init_params()
    p1 = {k: v * 1.1 for k, v in p0.items()}
    fig = plot_memberships(net, p0, p1, run=1, input_names=["v", "w", "e"])
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    assert len(fig.axes[0].lines) == 2 * 2  # dashed and solid per set
    assert fig.axes[0].lines[0].get_linestyle() == "--"
    plt.close(fig)
    fig = plot_theta([p0, p1, {k: v * 1.2 for k, v in p0.items()}], run=1)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata()[0], 0.0)
    plt.close(fig)
    with pytest.raises(ValueError, match="fuzzy network"):
        plot_memberships(make_net("mlp", 1, 2, 1), {}, {})
    with pytest.raises(ValueError, match="input_names"):
        plot_memberships(net, p0, p1, input_names=["v"])
