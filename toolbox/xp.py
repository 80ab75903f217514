"""One array vocabulary for the learners and networks: batched torch tensors or CasADi symbols.

A learner's or network's mathematics is written once, as a function of a namespace ``ns`` returned
by :func:`namespace`, and then runs two ways:

- **torch**, eagerly, on tensors with leading *run* dimensions ``(R, ..., B, n)``: ``R``
  independent runs at once, gradients by :mod:`torch.autograd`;
- **casadi**, symbolically, on ``SX`` matrices ``(B, n)`` of *one* run: the expression is traced
  once, compiled into a :class:`casadi.Function` and mapped over the runs; gradients by CasADi's
  algorithmic differentiation.

The convention that lets one source serve both: every quantity is a matrix ``(B, n)`` (samples
by features; a per-run scalar is ``(1, 1)``), and code only ever addresses the last two axes, never
the run axes, which torch broadcasts and casadi does not have. Concatenation, sums, maxima and
softmax act along the last axis (:func:`Namespace.cat`, ...); rows are picked with
:meth:`Namespace.rows`, columns with :meth:`Namespace.cols`.

Examples
--------
>>> import torch, casadi as ca
>>> def layer(ns, w, x):
...     return ns.tanh(ns.matmul(x, w))
>>> w = torch.ones(3, 2, 4, dtype=torch.float64)          # three runs
>>> layer(namespace(w), w, torch.zeros(3, 5, 2, dtype=torch.float64)).shape
torch.Size([3, 5, 4])
>>> ws = ca.SX.sym("w", 2, 4)                            # one run, symbolic
>>> layer(namespace(ws), ws, ca.SX.zeros(5, 2)).shape
(5, 4)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca

_SYMBOLIC = (ca.SX, ca.MX, ca.DM)


class Namespace:
    """The operations a learner may use; see the module docstring for the shape convention.

    Attributes
    ----------
    name : ``"torch"`` or ``"casadi"``.
    """

    name = ""

    # elementwise ---------------------------------------------------------------------------
    def tanh(self, x: Any) -> Any:
        """Hyperbolic tangent, elementwise."""
        raise NotImplementedError

    def exp(self, x: Any) -> Any:
        """Exponential, elementwise."""
        raise NotImplementedError

    def log(self, x: Any) -> Any:
        """Natural logarithm, elementwise."""
        raise NotImplementedError

    def sin(self, x: Any) -> Any:
        """Sine, elementwise."""
        raise NotImplementedError

    def cos(self, x: Any) -> Any:
        """Cosine, elementwise."""
        raise NotImplementedError

    def sqrt(self, x: Any) -> Any:
        """Square root, elementwise."""
        raise NotImplementedError

    def abs(self, x: Any) -> Any:
        """Absolute value, elementwise."""
        raise NotImplementedError

    def fmax(self, a: Any, b: Any) -> Any:
        """Elementwise maximum of two arrays of one shape (or an array and a number)."""
        raise NotImplementedError

    def fmin(self, a: Any, b: Any) -> Any:
        """Elementwise minimum of two arrays of one shape (or an array and a number)."""
        raise NotImplementedError

    def clip(self, x: Any, low: float, high: float) -> Any:
        """``x`` limited to ``[low, high]`` elementwise."""
        return self.fmin(self.fmax(x, low), high)

    def where(self, cond: Any, a: Any, b: Any) -> Any:
        """``a`` where ``cond`` is true (nonzero), else ``b``, elementwise."""
        raise NotImplementedError

    def step(self, x: Any) -> Any:
        """``1.0`` where ``x > 0``, else ``0.0`` (a float mask, differentiable as a constant)."""
        raise NotImplementedError

    # matrices ------------------------------------------------------------------------------
    def matmul(self, a: Any, b: Any) -> Any:
        """Matrix product over the last two axes."""
        raise NotImplementedError

    def T(self, x: Any) -> Any:
        """Swap the last two axes."""
        raise NotImplementedError

    def cat(self, items: Sequence[Any]) -> Any:
        """Concatenate along the last axis (columns)."""
        raise NotImplementedError

    def vcat(self, items: Sequence[Any]) -> Any:
        """Concatenate along the second-to-last axis (rows)."""
        raise NotImplementedError

    def cols(self, x: Any, start: int, stop: int | None = None) -> Any:
        """Columns ``start:stop`` (``stop=None``: the one column ``start``)."""
        raise NotImplementedError

    def rows(self, x: Any, start: int, stop: int | None = None) -> Any:
        """Rows ``start:stop`` (``stop=None``: the one row ``start``)."""
        raise NotImplementedError

    def take(self, x: Any, index: Sequence[int]) -> Any:
        """The columns ``index`` (a list of ints, repeats allowed), in that order."""
        raise NotImplementedError

    def sum(self, x: Any) -> Any:
        """Sum over the last axis, kept as a column ``(B, 1)``."""
        raise NotImplementedError

    def max(self, x: Any) -> Any:
        """Maximum over the last axis, kept as a column ``(B, 1)``."""
        raise NotImplementedError

    def sum_rows(self, x: Any) -> Any:
        """Sum over the second-to-last axis, kept as a row ``(1, n)``."""
        raise NotImplementedError

    def softmax(self, x: Any) -> Any:
        """Softmax along the last axis (shifted by the maximum, so it does not overflow)."""
        e = self.exp(x - self.max(x))
        return e / self.sum(e)

    def ones(self, like: Any, n: int = 1) -> Any:
        """A ``(B, n)`` array of ones with the leading shape (run axes and rows) of ``like``."""
        raise NotImplementedError

    def zeros(self, like: Any, n: int = 1) -> Any:
        """A ``(B, n)`` array of zeros with the leading shape of ``like``."""
        raise NotImplementedError

    def reshape(self, x: Any, rows: int, cols: int) -> Any:
        """The entries of ``x`` (row-major) as a ``(rows, cols)`` matrix per run."""
        raise NotImplementedError

    def solve(self, a: Any, b: Any) -> Any:
        """``a^-1 b`` for square ``a`` over the last two axes."""
        raise NotImplementedError

    def const(self, a: Any) -> Any:
        """A float64 numpy array (or a number) as a constant of this namespace (no run axes)."""
        raise NotImplementedError

    # differentiation -----------------------------------------------------------------------
    def gradient(self, y: Any, w: Any) -> Any:
        """``d y / d w`` for a per-run scalar ``y`` ``(1, 1)``; the result has ``w``'s shape.

        In torch ``w`` must require gradients and ``y`` depend on it; the runs are independent,
        so the gradient of their sum is every run's own gradient.
        """
        raise NotImplementedError

    def jtimes(self, y: Any, w: Any, v: Any) -> Any:
        """``(d y / d w)' v``: the vector-Jacobian product, ``v`` shaped like ``y``."""
        raise NotImplementedError


class TorchNamespace(Namespace):
    """:class:`Namespace` on torch tensors with leading run axes."""

    name = "torch"

    def __init__(self) -> None:
        import torch

        self._torch = torch
        for op in ("tanh", "exp", "log", "sin", "cos", "sqrt", "abs", "where"):
            setattr(self, op, getattr(torch, op))

    def fmax(self, a: Any, b: Any) -> Any:
        torch = self._torch
        return torch.maximum(a, torch.as_tensor(b, dtype=a.dtype)) if not torch.is_tensor(b) \
            else torch.maximum(a, b)

    def fmin(self, a: Any, b: Any) -> Any:
        torch = self._torch
        return torch.minimum(a, torch.as_tensor(b, dtype=a.dtype)) if not torch.is_tensor(b) \
            else torch.minimum(a, b)

    def step(self, x: Any) -> Any:
        return (x > 0).to(x.dtype)

    def matmul(self, a: Any, b: Any) -> Any:
        return self._torch.matmul(a, b)

    def T(self, x: Any) -> Any:
        return x.transpose(-1, -2)

    def cat(self, items: Sequence[Any]) -> Any:
        items = list(items)
        shape = self._torch.broadcast_shapes(*(i.shape[:-1] for i in items))
        return self._torch.cat([i.expand(*shape, i.shape[-1]) for i in items], dim=-1)

    def vcat(self, items: Sequence[Any]) -> Any:
        items = list(items)
        lead = self._torch.broadcast_shapes(*(i.shape[:-2] for i in items))
        return self._torch.cat([i.expand(*lead, *i.shape[-2:]) for i in items], dim=-2)

    def cols(self, x: Any, start: int, stop: int | None = None) -> Any:
        return x[..., start:start + 1 if stop is None else stop]

    def rows(self, x: Any, start: int, stop: int | None = None) -> Any:
        return x[..., start:start + 1 if stop is None else stop, :]

    def take(self, x: Any, index: Sequence[int]) -> Any:
        return x[..., list(index)]

    def sum(self, x: Any) -> Any:
        return x.sum(-1, keepdim=True)

    def max(self, x: Any) -> Any:
        return x.amax(-1, keepdim=True)

    def sum_rows(self, x: Any) -> Any:
        return x.sum(-2, keepdim=True)

    def softmax(self, x: Any) -> Any:
        return self._torch.softmax(x, dim=-1)

    def ones(self, like: Any, n: int = 1) -> Any:
        return self._torch.ones(*like.shape[:-1], n, dtype=like.dtype)

    def zeros(self, like: Any, n: int = 1) -> Any:
        return self._torch.zeros(*like.shape[:-1], n, dtype=like.dtype)

    def reshape(self, x: Any, rows: int, cols: int) -> Any:
        return x.reshape(*x.shape[:-2], rows, cols)

    def solve(self, a: Any, b: Any) -> Any:
        return self._torch.linalg.solve(a, b)

    def const(self, a: Any) -> Any:
        return self._torch.as_tensor(a, dtype=self._torch.float64)

    def gradient(self, y: Any, w: Any) -> Any:
        return self._torch.autograd.grad(y.sum(), w, create_graph=True, retain_graph=True)[0]

    def jtimes(self, y: Any, w: Any, v: Any) -> Any:
        return self._torch.autograd.grad(y, w, v, create_graph=True, retain_graph=True)[0]


class CasadiNamespace(Namespace):
    """:class:`Namespace` on CasADi ``SX`` (or ``MX``) matrices of one run."""

    name = "casadi"

    tanh, exp, log = staticmethod(ca.tanh), staticmethod(ca.exp), staticmethod(ca.log)
    sin, cos, sqrt = staticmethod(ca.sin), staticmethod(ca.cos), staticmethod(ca.sqrt)
    abs, fmax, fmin = staticmethod(ca.fabs), staticmethod(ca.fmax), staticmethod(ca.fmin)
    where = staticmethod(ca.if_else)

    def step(self, x: Any) -> Any:
        return x > 0

    def matmul(self, a: Any, b: Any) -> Any:
        return ca.mtimes(a, b)

    def T(self, x: Any) -> Any:
        return x.T

    def cat(self, items: Sequence[Any]) -> Any:
        return ca.horzcat(*items)

    def vcat(self, items: Sequence[Any]) -> Any:
        return ca.vertcat(*items)

    def cols(self, x: Any, start: int, stop: int | None = None) -> Any:
        return x[:, start:start + 1 if stop is None else stop]

    def rows(self, x: Any, start: int, stop: int | None = None) -> Any:
        return x[start:start + 1 if stop is None else stop, :]

    def take(self, x: Any, index: Sequence[int]) -> Any:
        return ca.horzcat(*[x[:, int(i)] for i in index])

    def sum(self, x: Any) -> Any:
        return ca.sum2(x)

    def max(self, x: Any) -> Any:
        return ca.mmax(x) if x.shape[0] == 1 else ca.vertcat(*[ca.mmax(x[k, :])
                                                              for k in range(x.shape[0])])

    def sum_rows(self, x: Any) -> Any:
        return ca.sum1(x)

    def ones(self, like: Any, n: int = 1) -> Any:
        return ca.SX.ones(like.shape[0], n)

    def zeros(self, like: Any, n: int = 1) -> Any:
        return ca.SX.zeros(like.shape[0], n)

    def reshape(self, x: Any, rows: int, cols: int) -> Any:
        # casadi reshapes column-major; the transposes make it row-major like torch
        return ca.reshape(x.T, cols, rows).T

    def solve(self, a: Any, b: Any) -> Any:
        return ca.solve(a, b)

    def const(self, a: Any) -> Any:
        return ca.DM(a)

    def gradient(self, y: Any, w: Any) -> Any:
        g = ca.gradient(y, ca.vec(w))
        return ca.reshape(g, w.shape[0], w.shape[1])

    def jtimes(self, y: Any, w: Any, v: Any) -> Any:
        g = ca.jtimes(ca.vec(y), ca.vec(w), ca.vec(v), True)
        return ca.reshape(g, w.shape[0], w.shape[1])


TORCH: Namespace = TorchNamespace()
CASADI: Namespace = CasadiNamespace()


def namespace(*values: Any) -> Namespace:
    """The namespace that fits ``values``: :data:`CASADI` if any is a CasADi matrix, else torch.

    Examples
    --------
    >>> import casadi as ca
    >>> namespace(ca.SX.sym("x")).name, namespace(1.0).name
    ('casadi', 'torch')
    """
    if any(isinstance(v, _SYMBOLIC) for v in values):
        return CASADI
    return TORCH
