"""Batched three-layer tanh MLPs (with Werbos' input-to-output shortcut) and quadratic approximators.

Every weight tensor has a leading *run* dimension ``R``: ``R`` independent networks evaluate and
learn together in one tensor operation, which is how the ADP algorithms advance 100 independent
runs at once. Inputs are ``(R, B, n_in)`` (``B`` samples per run), outputs ``(R, B, n_out)``.

The forward passes are written once, against the array namespace of :mod:`toolbox.xp`
(:func:`mlp_forward`, :func:`quadratic_forward`): torch evaluates them on batched tensors and
differentiates them with :mod:`torch.autograd`; CasADi traces them for one run and differentiates
them algorithmically (the compiled learners of :mod:`toolbox.adp.engine_casadi`). A learner sees a
network's weights as one flat row per run (:meth:`BatchedMLP.flat`, :meth:`BatchedMLP.apply`).

The network of the seed (paper IV Figs. 2-3, paper V Figs. 2-4, after Werbos' generalised MLP):
inputs -> tanh hidden layer -> output, and, with ``shortcut=True``, the output also sees the inputs
directly. With ``n_hidden=0`` and ``shortcut=True`` the network is linear in its inputs (the actor of
the linear-quadratic check).
"""

from __future__ import annotations

from typing import Any

import torch

from toolbox.xp import TORCH, Namespace

Params = dict[str, torch.Tensor]


def mlp_forward(ns: Namespace, w1: Any, w2: Any, x: Any, *, n_hidden: int, shortcut: bool,
                bias: bool, out: str, slope: float) -> Any:
    """``out(W2' [tanh(slope W1' [x, 1]), [x, 1] | 1])``: the three-layer network, any namespace.

    Parameters
    ----------
    ns : the array namespace (:data:`toolbox.xp.TORCH` or :data:`toolbox.xp.CASADI`).
    w1, w2 : ``(n_in + bias, n_hidden)`` and ``(n_z, n_out)`` weights (torch: leading run axes).
    x : ``(B, n_in)`` inputs.
    n_hidden, shortcut, bias, out, slope : the layout (as :class:`BatchedMLP`).

    Returns
    -------
    ``(B, n_out)`` outputs.

    Examples
    --------
    >>> import casadi as ca
    >>> from toolbox.xp import CASADI
    >>> y = mlp_forward(CASADI, ca.DM.zeros(2, 0), ca.DM([[1.0], [2.0]]), ca.DM([[1.0, 1.0]]),
    ...                 n_hidden=0, shortcut=True, bias=False, out="linear", slope=1.0)
    >>> float(y)
    3.0
    """
    xa = ns.cat([x, ns.ones(x, 1)]) if bias else x
    parts = []
    if n_hidden:
        parts.append(ns.tanh(slope * ns.matmul(xa, w1)))
    if shortcut:
        parts.append(xa)
    elif bias:
        parts.append(ns.cols(xa, xa.shape[-1] - 1))
    z = ns.cat(parts) if len(parts) > 1 else parts[0]
    y = ns.matmul(z, w2)
    return ns.tanh(slope * y) if out == "tanh" else y


def quadratic_forward(ns: Namespace, w: Any, x: Any, *, linear: bool) -> Any:
    """``[x, 1]' S [x, 1]`` with ``S`` from the upper-triangle weights ``w`` ``(1, n (n+1) / 2)``.

    The form is ``sum_{i <= j} w_ij x_i x_j``: :meth:`Quadratic.matrix`'s ``S = (U + U') / 2``.

    Examples
    --------
    >>> import casadi as ca
    >>> from toolbox.xp import CASADI
    >>> float(quadratic_forward(CASADI, ca.DM([[1.0, 0.0, 1.0]]), ca.DM([[1.0, 2.0]]),
    ...                         linear=False))
    5.0
    """
    xa = ns.cat([x, ns.ones(x, 1)]) if linear else x
    n = xa.shape[-1]
    rows = [i for i in range(n) for _ in range(i, n)]
    cols = [j for i in range(n) for j in range(i, n)]
    return ns.matmul(ns.take(xa, rows) * ns.take(xa, cols), ns.T(w))


class BatchedMLP:
    """``R`` independent three-layer networks ``y = out(W2 [tanh(W1 [x, 1]), (x, 1 | 1)])``.

    Parameters
    ----------
    runs : number of independent networks ``R``.
    n_in, n_hidden, n_out : layer sizes (``n_hidden`` may be 0 when ``shortcut``).
    shortcut : connect the inputs (and the bias) straight to the outputs (Werbos' generalised MLP).
    bias : append a constant 1 to the inputs and to the hidden layer.
    out : output activation, ``"linear"`` or ``"tanh"``.
    init : weights start uniform in ``[-init, init]``.
    slope : every tanh unit computes ``tanh(slope a)``; 0.5 gives Si & Wang's bipolar sigmoid
        ``(1 - e^-a) / (1 + e^-a)``.
    generator : torch generator that draws the initial weights.
    dtype : floating type of the weights.

    Examples
    --------
    >>> g = torch.Generator().manual_seed(0)
    >>> net = BatchedMLP(3, 2, 4, 1, generator=g)
    >>> y, _ = net.forward(net.init_params(), torch.zeros(3, 5, 2, dtype=torch.float64))
    >>> tuple(y.shape)
    (3, 5, 1)
    """

    def __init__(self, runs: int, n_in: int, n_hidden: int, n_out: int, *, shortcut: bool = False,
                 bias: bool = True, out: str = "linear", init: float = 0.5, slope: float = 1.0,
                 generator: torch.Generator | None = None, dtype: torch.dtype = torch.float64):
        if out not in ("linear", "tanh"):
            raise ValueError(f"out={out!r} is not an output activation; allowed: linear, tanh")
        if n_hidden < 0 or n_in < 1 or n_out < 1 or runs < 1:
            raise ValueError(f"layer sizes must be positive (n_hidden >= 0); got runs={runs}, "
                             f"n_in={n_in}, n_hidden={n_hidden}, n_out={n_out}")
        if n_hidden == 0 and not shortcut:
            raise ValueError("n_hidden=0 needs shortcut=True (otherwise the output is constant)")
        self.runs, self.n_in, self.n_hidden, self.n_out = runs, n_in, n_hidden, n_out
        self.shortcut, self.bias, self.out, self.init = shortcut, bias, out, init
        self.slope = slope
        self.generator, self.dtype = generator, dtype
        self.n_z = n_hidden + (n_in if shortcut else 0) + int(bias)

    def init_params(self) -> Params:
        """Draw fresh weights ``{"W1": (R, n_in+bias, H), "W2": (R, n_z, n_out)}``.

        Examples
        --------
        >>> BatchedMLP(2, 3, 4, 1, shortcut=True).init_params()["W2"].shape
        torch.Size([2, 8, 1])
        """
        shapes = {"W1": (self.runs, self.n_in + int(self.bias), self.n_hidden),
                  "W2": (self.runs, self.n_z, self.n_out)}
        return {k: (torch.rand(s, generator=self.generator, dtype=self.dtype) * 2 - 1) * self.init
                for k, s in shapes.items()}

    @property
    def n_weights(self) -> int:
        """Weights of one run: ``W1`` then ``W2``.

        Examples
        --------
        >>> BatchedMLP(1, 5, 6, 1, bias=False).n_weights
        36
        """
        return (self.n_in + int(self.bias)) * self.n_hidden + self.n_z * self.n_out

    def flat(self, params: Params) -> torch.Tensor:
        """The weights as one row per run ``(R, 1, N)``: ``W1`` then ``W2``, each row-major.

        Examples
        --------
        >>> net = BatchedMLP(3, 2, 4, 1)
        >>> net.flat(net.init_params()).shape
        torch.Size([3, 1, 17])
        """
        runs = params["W1"].shape[0]
        return torch.cat([params[k].reshape(runs, 1, -1) for k in ("W1", "W2")], -1)

    def unflat(self, rows: torch.Tensor) -> Params:
        """The weights of :meth:`flat`'s rows ``(R, 1, N)`` as ``{"W1", "W2"}`` (copies).

        Examples
        --------
        >>> net = BatchedMLP(2, 2, 4, 1)
        >>> p = net.init_params()
        >>> bool(torch.equal(net.unflat(net.flat(p))["W2"], p["W2"]))
        True
        """
        runs, split = rows.shape[0], (self.n_in + int(self.bias)) * self.n_hidden
        return {"W1": rows[:, 0, :split].reshape(runs, self.n_in + int(self.bias),
                                                 self.n_hidden).clone(),
                "W2": rows[:, 0, split:].reshape(runs, self.n_z, self.n_out).clone()}

    def apply(self, ns: Namespace, w: Any, x: Any) -> Any:
        """Outputs ``(B, n_out)`` for inputs ``(B, n_in)``, the weights a flat row ``(1, N)``.

        The learners' form of :meth:`forward` (``ns``: :mod:`toolbox.xp`; torch adds run axes).

        Examples
        --------
        >>> import casadi as ca
        >>> from toolbox.xp import CASADI
        >>> net = BatchedMLP(1, 2, 0, 1, shortcut=True, bias=False)
        >>> float(net.apply(CASADI, ca.DM([[1.0, 2.0]]), ca.DM([[1.0, 1.0]])))
        3.0
        """
        split = (self.n_in + int(self.bias)) * self.n_hidden
        w1 = ns.reshape(ns.cols(w, 0, split), self.n_in + int(self.bias), self.n_hidden) \
            if self.n_hidden else None
        w2 = ns.reshape(ns.cols(w, split, self.n_weights), self.n_z, self.n_out)
        return mlp_forward(ns, w1, w2, x, n_hidden=self.n_hidden, shortcut=self.shortcut,
                           bias=self.bias, out=self.out, slope=self.slope)

    def forward(self, params: Params, x: torch.Tensor) -> tuple[torch.Tensor, None]:
        """Outputs ``(R, B, n_out)`` for inputs ``(R, B, n_in)`` (and ``None``, the old cache slot).

        Differentiable by :mod:`torch.autograd` in the weights and the inputs.

        Examples
        --------
        >>> net = BatchedMLP(1, 2, 0, 1, shortcut=True, bias=False)
        >>> p = {"W1": torch.zeros(1, 2, 0, dtype=torch.float64),
        ...      "W2": torch.tensor([[[1.0], [2.0]]], dtype=torch.float64)}
        >>> net.forward(p, torch.tensor([[[1.0, 1.0]]], dtype=torch.float64))[0].item()
        3.0
        """
        return mlp_forward(TORCH, params["W1"], params["W2"], x, n_hidden=self.n_hidden,
                           shortcut=self.shortcut, bias=self.bias, out=self.out,
                           slope=self.slope), None


class Quadratic:
    """``R`` independent quadratic forms ``y = [x, 1]' S [x, 1]`` (``S`` from upper-triangle weights).

    The critic of the linear-quadratic check: the exact value ``-x' P x`` (or the exact Q-function
    ``-[x; u]' H [x; u]``) is in the family, so the check tests the algorithm, not the fit.

    Parameters
    ----------
    runs : number of independent forms ``R``.
    n_in : input size.
    linear : also affine terms (a bias and a linear part); otherwise purely quadratic.
    init : weights start uniform in ``[-init, init]``.
    generator : torch generator that draws the initial weights.
    dtype : floating type of the weights.

    Examples
    --------
    >>> q = Quadratic(1, 2)
    >>> p = q.params_from_matrix(torch.eye(2, dtype=torch.float64)[None])
    >>> q.forward(p, torch.tensor([[[1.0, 2.0]]], dtype=torch.float64))[0].item()
    5.0
    """

    def __init__(self, runs: int, n_in: int, *, linear: bool = False, init: float = 0.0,
                 generator: torch.Generator | None = None, dtype: torch.dtype = torch.float64):
        self.runs, self.n_in, self.linear, self.init = runs, n_in, linear, init
        self.generator, self.dtype = generator, dtype
        self.n = n_in + int(linear)
        self._iu = torch.triu_indices(self.n, self.n)

    def init_params(self) -> Params:
        """Draw fresh weights ``{"W": (R, n (n + 1) / 2)}`` (``n = n_in + linear``).

        Examples
        --------
        >>> Quadratic(2, 3).init_params()["W"].shape
        torch.Size([2, 6])
        """
        shape = (self.runs, self._iu.shape[1])
        return {"W": (torch.rand(shape, generator=self.generator, dtype=self.dtype) * 2 - 1)
                * self.init}

    def matrix(self, params: Params) -> torch.Tensor:
        """The symmetric matrices ``S`` ``(R, n, n)`` of the forms.

        Examples
        --------
        >>> q = Quadratic(1, 2)
        >>> q.matrix({"W": torch.tensor([[1.0, 2.0, 3.0]], dtype=torch.float64)})[0, 0, 1].item()
        1.0
        """
        w = params["W"]
        upper = torch.zeros(w.shape[0], self.n, self.n, dtype=w.dtype)
        upper[:, self._iu[0], self._iu[1]] = w
        return (upper + upper.transpose(1, 2)) / 2

    def params_from_matrix(self, s: torch.Tensor) -> Params:
        """Weights whose form is the symmetric ``s`` ``(R, n, n)``.

        Examples
        --------
        >>> q = Quadratic(1, 2)
        >>> q.params_from_matrix(torch.eye(2, dtype=torch.float64)[None])["W"]
        tensor([[1., 0., 1.]], dtype=torch.float64)
        """
        full = s + s.transpose(1, 2) - torch.diag_embed(torch.diagonal(s, dim1=1, dim2=2))
        return {"W": full[:, self._iu[0], self._iu[1]].clone()}

    @property
    def n_weights(self) -> int:
        """Weights of one form, ``n (n + 1) / 2``.

        Examples
        --------
        >>> Quadratic(1, 2, linear=True).n_weights
        6
        """
        return int(self._iu.shape[1])

    def flat(self, params: Params) -> torch.Tensor:
        """The weights as one row per run ``(R, 1, N)``.

        Examples
        --------
        >>> Quadratic(2, 3).flat(Quadratic(2, 3).init_params()).shape
        torch.Size([2, 1, 6])
        """
        return params["W"][:, None, :]

    def unflat(self, rows: torch.Tensor) -> Params:
        """:meth:`flat`'s rows back as ``{"W"}`` (a copy).

        Examples
        --------
        >>> q = Quadratic(1, 1)
        >>> q.unflat(torch.ones(1, 1, 1, dtype=torch.float64))["W"].shape
        torch.Size([1, 1])
        """
        return {"W": rows[:, 0, :].clone()}

    def apply(self, ns: Namespace, w: Any, x: Any) -> Any:
        """Outputs ``(B, 1)`` for inputs ``(B, n_in)``, the weights a row ``(1, N)``.

        Examples
        --------
        >>> import casadi as ca
        >>> from toolbox.xp import CASADI
        >>> float(Quadratic(1, 1).apply(CASADI, ca.DM([[2.0]]), ca.DM([[3.0]])))
        18.0
        """
        return quadratic_forward(ns, w, x, linear=self.linear)

    def forward(self, params: Params, x: torch.Tensor) -> tuple[torch.Tensor, None]:
        """Outputs ``(R, B, 1)`` for inputs ``(R, B, n_in)`` (and ``None``).

        Examples
        --------
        >>> q = Quadratic(1, 1)
        >>> q.forward({"W": torch.tensor([[2.0]], dtype=torch.float64)},
        ...           torch.tensor([[[3.0]]], dtype=torch.float64))[0].item()
        18.0
        """
        return self.apply(TORCH, self.flat(params), x), None
