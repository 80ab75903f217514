"""What every analytic twin shares: one expression for two back-ends, integrators, linearisation.

A plant's equations are written once, against the small namespace returned by :func:`ops`; called
with numpy arrays they return numpy arrays, called with casadi symbols they return casadi
expressions, so the Jacobians that :func:`jacobian_ss` takes are exact (casadi's algorithmic
differentiation), not finite differences.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from types import SimpleNamespace
from typing import Any, TypeVar

import casadi as ca
import control
import numpy as np

P = TypeVar("P")
Dynamics = Callable[[Any, Any, Any], Any]


def ops(*values: Any) -> SimpleNamespace:
    """Return the math namespace (numpy or casadi) that fits ``values``.

    Examples
    --------
    >>> ops(np.zeros(2)).sin is np.sin
    True
    """
    if any(isinstance(v, (ca.SX, ca.MX, ca.DM)) for v in values):
        return SimpleNamespace(sin=ca.sin, cos=ca.cos, sign=ca.sign, zeros=ca.SX.zeros,
                               solve=ca.solve, matmul=ca.mtimes,
                               vector=lambda items: ca.vertcat(*items))
    return SimpleNamespace(sin=np.sin, cos=np.cos, sign=np.sign, zeros=lambda n, m: np.zeros((n, m)),
                           solve=np.linalg.solve, matmul=np.matmul,
                           vector=lambda items: np.array([np.asarray(i).item() for i in items]))


def with_overrides(base: P, overrides: dict[str, Any]) -> P:
    """Return ``base`` with ``overrides`` applied, refusing unknown names and non-finite numbers.

    Examples
    --------
    >>> from toolbox.models.cartpole import CartPoleParams
    >>> with_overrides(CartPoleParams(), {"m": 0.2}).m
    0.2
    """
    known = {f.name: f for f in dataclasses.fields(base)}
    for name, value in overrides.items():
        if name not in known:
            raise TypeError(f"parameter {name!r} is not a parameter of {type(base).__name__}; "
                            f"allowed: {', '.join(sorted(known))}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"parameter {name}={value!r} must be a finite number")
    return dataclasses.replace(base, **overrides)


def check_ranges(p: Any, *, positive: Sequence[str] = (), nonnegative: Sequence[str] = ()) -> None:
    """Refuse physically impossible parameters of the dataclass ``p``, naming the first one.

    Every number must be finite; the fields in ``positive`` (lengths, masses, inertias, times,
    bounds) must be ``> 0`` and those in ``nonnegative`` (damping, friction, stiffness, weights)
    ``>= 0``.

    Examples
    --------
    >>> from toolbox.models.cartpole import CartPoleParams
    >>> CartPoleParams(l=-0.5)
    Traceback (most recent call last):
    ...
    ValueError: parameter l=-0.5 of CartPoleParams is not allowed; allowed: a number > 0
    """
    def number(value: Any) -> bool:
        return isinstance(value, (int, float)) and not isinstance(value, bool)

    for f in dataclasses.fields(p):
        value = getattr(p, f.name)
        if number(value) and not math.isfinite(value):
            raise ValueError(f"parameter {f.name}={value!r} of {type(p).__name__} is not "
                             "allowed; allowed: a finite number")
    for names, low, ok in ((positive, "> 0", lambda v: v > 0),
                           (nonnegative, ">= 0", lambda v: v >= 0)):
        for name in names:
            value = getattr(p, name)
            if not (number(value) and ok(value)):
                raise ValueError(f"parameter {name}={value!r} of {type(p).__name__} is not "
                                 f"allowed; allowed: a number {low}")


def rk4_step(f: Dynamics, x: Any, u: Any, dt: float, params: Any) -> Any:
    """One classical Runge-Kutta step of ``x_dot = f(x, u, params)`` with ``u`` held.

    Examples
    --------
    >>> float(rk4_step(lambda x, u, p: -x, np.array([1.0]), None, 0.1, None)[0])  # exp(-0.1)
    0.9048375
    """
    k1 = f(x, u, params)
    k2 = f(x + dt / 2 * k1, u, params)
    k3 = f(x + dt / 2 * k2, u, params)
    k4 = f(x + dt * k3, u, params)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def simulate(step: Callable[[np.ndarray, np.ndarray], np.ndarray], x0: Sequence[float],
             inputs: np.ndarray) -> np.ndarray:
    """Roll ``step(x, u)`` over the rows of ``inputs``; return the states, ``x0`` first.

    Examples
    --------
    >>> simulate(lambda x, u: x + u, [0.0], np.ones((3, 1)))[:, 0]
    array([0., 1., 2., 3.])
    """
    xs = [np.asarray(x0, dtype=float)]
    for u in np.asarray(inputs, dtype=float):
        xs.append(np.asarray(step(xs[-1], u), dtype=float))
    return np.array(xs)


def casadi_function(name: str, f: Dynamics, nx: int, nu: int, params: Any) -> ca.Function:
    """Wrap ``f`` as a casadi ``Function`` ``(x, u) -> x_dot`` over SX symbols.

    Examples
    --------
    >>> fun = casadi_function("decay", lambda x, u, p: -x + u, 1, 1, None)
    >>> float(fun(2.0, 1.0))
    -1.0
    """
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    return ca.Function(name, [x, u], [f(x, u, params)], ["x", "u"], ["x_dot"])


def jacobian_ss(f: Dynamics, h: Dynamics, x0: Sequence[float], u0: Sequence[float], params: Any,
                states: Sequence[str], inputs: Sequence[str], outputs: Sequence[str],
                name: str) -> control.StateSpace:
    """Exact linearisation of ``x_dot = f(x, u)``, ``y = h(x, u)`` at ``(x0, u0)`` by casadi.

    Examples
    --------
    >>> sys = jacobian_ss(lambda x, u, p: -x + u, lambda x, u, p: x, [0.0], [0.0], None,
    ...                   ["x"], ["u"], ["y"], "decay")
    >>> float(sys.A[0, 0]), sys.state_labels
    (-1.0, ['x'])
    """
    x, u = ca.SX.sym("x", len(states)), ca.SX.sym("u", len(inputs))
    fx, hx = f(x, u, params), h(x, u, params)
    jac = ca.Function("linearisation", [x, u], [ca.jacobian(fx, x), ca.jacobian(fx, u),
                                      ca.jacobian(hx, x), ca.jacobian(hx, u)])
    a, b, c, d = (np.array(m, dtype=float) for m in jac(np.asarray(x0, float), np.asarray(u0, float)))
    return control.ss(a, b, c, d, states=list(states), inputs=list(inputs),
                      outputs=list(outputs), name=name)
