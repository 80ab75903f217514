"""Neuro-fuzzy approximators in torch, batched over runs: FNN (Sugeno), RNF and TSRNF.

Every parameter tensor has a leading *run* dimension ``R`` (as in :mod:`toolbox.nets.mlp`); inputs
are ``(R, B, n_in)``, outputs ``(R, B, n_out)``. Gradients come from :mod:`torch.autograd`.

Premise (layer 1). Input ``i`` has ``M`` Gaussian membership functions with centres ``c[i, j]``
and widths ``sigma[i, j]``::

    mu_ij(t) = exp(-(x_i(t) + theta_ij mu_ij(t-1) - c_ij)^2 / sigma_ij^2)

where the recurrent term ``theta_ij mu_ij(t-1)`` (paper VII, RNF and TSRNF) feeds the membership's
own previous value back into its input. Without ``theta`` (the FNN, or ``theta=False``) it is
absent and the network is static.

Rules (layer 2): rule ``k`` fires ``w_k = prod_i mu_{i, alpha[k, i]}``. Two layouts:

* ``"grid"`` (``n_rules=None``; the seed's RNF/TSRNF, paper VII Figs. 3-4 and Table 1):
  ``M = n_sets`` sets per input and one rule for every combination, ``K = n_sets ** n_in`` rules,
  the last input's index changing fastest (``alpha`` is ``itertools.product``); the premise
  parameters are ``n_in x n_sets``.
* ``"rules"`` (``n_rules=K``; the seed's FNN, paper III Fig. 1, whose premise parameters
  ``m^l_i, sigma^l_i`` carry the rule index ``l``): every rule has its own membership on every
  input, ``M = K`` and ``alpha[k, i] = k``. This layout grows linearly with ``n_in``.

Normalisation (TSRNF layer 3, FNN): ``wbar_k = w_k / sum_l w_l``, computed as a softmax of
``log w_k`` (the same number, but it never divides 0 by 0 when every rule has underflowed).

Consequents and output: FNN and TSRNF (first-order Takagi-Sugeno)
``y_j = sum_k wbar_k (a_kj . x + b_kj)`` (paper VII Fig. 4's ``a`` of size ``m^n p x (n + 1)``);
RNF ``y_j = sum_k omega_kj w_k`` (paper VII Fig. 3: three layers, premise, rule and
consequent/output with ``omega`` of size ``p x m^n``; no normalisation layer, which is what the
seed's TSRNF adds).

State of a recurrent network: the previous memberships ``mu(t-1)``, flattened to
``(R, B, n_in * M)``; :meth:`initial_state` is zeros, so the first step of a sequence equals the
static network.

Initialisation (deterministic for a seeded generator): per input, centres evenly spread over
``input_range`` and widths ``sigma = s / (2 sqrt(ln 2))`` from the spacing ``s`` (neighbours
cross at 0.5). In the ``"rules"`` layout the ``K`` centres of input 0 are in order and those of
the other inputs are a random permutation per run (a Latin hypercube), and the spacing is that of
a grid with the same number of rules, ``s = width / (K ** (1 / n_in) - 1)``. Consequents are
uniform in ``[-init, init]``; ``theta`` uniform in ``[-theta_init, theta_init]``.

Seed assumptions: the seed gives the structure (layers, parameter sizes) only in figure captions;
the equation of the recurrent membership above, the zero initial state, the unnormalised RNF
output, the width and theta initialisation are our reading, not the paper's text.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import torch

from toolbox.xp import TORCH, Namespace

Params = dict[str, torch.Tensor]

_MAX_GRID_RULES = 4096


def flat(params: Params, names: Sequence[str] | None = None) -> torch.Tensor:
    """The runs' parameters as one flat weight row per run, ``(R, 1, P)``: the tensors in the
    order ``names`` (default: dict order), each in C order (what :func:`views` reads back).
    Differentiable.

    Examples
    --------
    >>> flat({"a": torch.ones(2, 2, 3), "b": torch.zeros(2, 1)}).shape
    torch.Size([2, 1, 7])
    """
    names = list(params) if names is None else names
    runs = params[names[0]].shape[0]
    return torch.cat([params[k].reshape(runs, 1, -1) for k in names], -1)


def views(ns: Namespace, w: Any, layout: Sequence[tuple[str, tuple[int, ...]]]) -> dict[str, Any]:
    """The named matrices of a flat weight row ``w`` ``(1, P)``: a parameter of per-run shape
    ``(d0, ..., dk)`` comes back as the row-major ``(d0 ... d(k-1), dk)`` matrix (a vector as a
    row ``(1, d0)``).

    Examples
    --------
    >>> from toolbox.xp import TORCH
    >>> v = views(TORCH, torch.arange(7.0).reshape(1, 1, 7), [("a", (2, 3)), ("b", (1,))])
    >>> v["a"].tolist(), v["b"].tolist()
    ([[[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]]], [[[6.0]]])
    """
    out, offset = {}, 0
    for name, shape in layout:
        size = math.prod(shape)
        rows = 1 if len(shape) == 1 else math.prod(shape[:-1])
        out[name] = ns.reshape(ns.cols(w, offset, offset + size), rows, shape[-1])
        offset += size
    return out


def rows_like(ns: Namespace, row: Any, like: Any) -> Any:
    """The row ``(1, n)`` repeated for every row of ``like`` ``(B, .)``: ``(B, n)``.

    Examples
    --------
    >>> from toolbox.xp import TORCH
    >>> rows_like(TORCH, torch.ones(1, 2), torch.zeros(3, 5)).shape
    torch.Size([3, 2])
    """
    return ns.matmul(ns.ones(like, 1), row)


class _FuzzyNet:
    """Shared premise and rule layers of :class:`FNN`, :class:`RNF` and :class:`TSRNF`."""

    normalized: bool = True
    linear_consequents: bool = True

    def _setup(self, runs: int, n_in: int, n_out: int, n_sets: int | None, n_rules: int | None,
               input_range: Sequence[float] | Sequence[Sequence[float]], init: float,
               theta: bool, theta_init: float, generator: torch.Generator | None,
               dtype: torch.dtype) -> None:
        for name, value in (("runs", runs), ("n_in", n_in), ("n_out", n_out)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}={value!r} is not allowed; it must be a positive integer")
        if n_rules is not None and n_sets is not None:
            raise ValueError(f"n_sets={n_sets!r} and n_rules={n_rules!r} are both given; allowed: "
                             "n_sets (grid layout) or n_rules (one set per input per rule)")
        if n_rules is not None:
            if isinstance(n_rules, bool) or not isinstance(n_rules, int) or n_rules < 1:
                raise ValueError(f"n_rules={n_rules!r} is not allowed; it must be a positive "
                                 "integer")
            self.layout, self.n_mf, self.n_rules = "rules", n_rules, n_rules
            alpha = torch.arange(n_rules)[:, None].expand(n_rules, n_in)
        else:
            n_sets = 3 if n_sets is None else n_sets
            if isinstance(n_sets, bool) or not isinstance(n_sets, int) or n_sets < 1:
                raise ValueError(f"n_sets={n_sets!r} is not allowed; it must be a positive integer")
            if n_sets ** n_in > _MAX_GRID_RULES:
                raise ValueError(f"n_sets={n_sets} with n_in={n_in} gives {n_sets ** n_in} grid "
                                 f"rules; allowed: at most {_MAX_GRID_RULES} (use n_rules instead)")
            self.layout, self.n_mf, self.n_rules = "grid", n_sets, n_sets ** n_in
            alpha = torch.tensor(list(itertools.product(range(n_sets), repeat=n_in)),
                                 dtype=torch.long).reshape(self.n_rules, n_in)
        self.alpha = alpha.contiguous()
        self.input_range = self._ranges(input_range, n_in)
        for name, value in (("init", init), ("theta_init", theta_init)):
            if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
                raise ValueError(f"{name}={value!r} is not allowed; it must be a number >= 0")
        if theta is not True and theta is not False:
            raise ValueError(f"theta={theta!r} is not allowed; it must be True or False")
        self.runs, self.n_in, self.n_out = runs, n_in, n_out
        self.init, self.theta, self.theta_init = float(init), bool(theta), float(theta_init)
        self.recurrent = self.theta
        self.n_state = n_in * self.n_mf
        self.generator, self.dtype = generator, dtype

    @staticmethod
    def _ranges(input_range, n_in: int) -> list[tuple[float, float]]:
        try:
            rows = [tuple(float(v) for v in r) for r in input_range]  # type: ignore[union-attr]
        except TypeError:
            rows = [tuple(float(v) for v in input_range)] * n_in  # type: ignore[union-attr]
        if len(rows) == 1:
            rows = rows * n_in
        if len(rows) != n_in or any(len(r) != 2 or not r[0] < r[1] for r in rows):
            raise ValueError(f"input_range={input_range!r} is not allowed; it must be (low, high) "
                             f"with low < high, or {n_in} such pairs (one per input)")
        return rows  # type: ignore[return-value]

    def _uniform(self, shape: tuple[int, ...], scale: float) -> torch.Tensor:
        return (torch.rand(shape, generator=self.generator, dtype=self.dtype) * 2 - 1) * scale

    def _premise_init(self) -> Params:
        R, n, M = self.runs, self.n_in, self.n_mf
        c = torch.empty(R, n, M, dtype=self.dtype)
        sigma = torch.empty(R, n, M, dtype=self.dtype)
        per_axis = M if self.layout == "grid" else M ** (1.0 / n)
        for i, (lo, hi) in enumerate(self.input_range):
            if M == 1:
                centres = torch.full((1,), (lo + hi) / 2, dtype=self.dtype)
            else:
                centres = torch.linspace(lo, hi, M, dtype=self.dtype)
            spacing = (hi - lo) / (per_axis - 1) if per_axis > 1 + 1e-9 else (hi - lo)
            sigma[:, i] = spacing / (2 * math.sqrt(math.log(2)))
            if self.layout == "rules" and i > 0:
                for r in range(R):
                    c[r, i] = centres[torch.randperm(M, generator=self.generator)]
            else:
                c[:, i] = centres
        params = {"c": c, "sigma": sigma}
        if self.theta:
            params["theta"] = self._uniform((R, n, M), self.theta_init)
        return params

    def _consequent_init(self) -> Params:
        R, K, n, p = self.runs, self.n_rules, self.n_in, self.n_out
        if self.linear_consequents:
            return {"a": self._uniform((R, K, n, p), self.init),
                    "b": self._uniform((R, K, p), self.init)}
        return {"omega": self._uniform((R, K, p), self.init)}

    def init_params(self) -> Params:
        """Fresh parameters: premise ``c``, ``sigma`` (and ``theta``) ``(R, n_in, M)``, consequents.

        Consequents: ``a`` ``(R, K, n_in, n_out)`` and ``b`` ``(R, K, n_out)`` (FNN, TSRNF) or
        ``omega`` ``(R, K, n_out)`` (RNF).
        """
        return {**self._premise_init(), **self._consequent_init()}

    def initial_state(self, batch: int) -> torch.Tensor | None:
        """Zero previous memberships ``(R, batch, n_in * M)``, or ``None`` without ``theta``."""
        if not self.recurrent:
            return None
        return torch.zeros(self.runs, batch, self.n_state, dtype=self.dtype)

    # --- the forward pass, written once against an array namespace ---------------------------
    def weight_layout(self) -> list[tuple[str, tuple[int, ...]]]:
        """``(name, per-run shape)`` of each parameter, in the order of :meth:`init_params`: the
        order of a run's flat weight row (each tensor in C order), see :func:`flat`.

        Examples
        --------
        >>> TSRNF(1, 2, 1, n_sets=2).weight_layout()[:2]
        [('c', (2, 2)), ('sigma', (2, 2))]
        """
        n, M, K, p = self.n_in, self.n_mf, self.n_rules, self.n_out
        out = [("c", (n, M)), ("sigma", (n, M))]
        if self.theta:
            out.append(("theta", (n, M)))
        if self.linear_consequents:
            return out + [("a", (K, n, p)), ("b", (K, p))]
        return out + [("omega", (K, p))]

    def flat(self, params: Params) -> torch.Tensor:
        """``params`` as the runs' flat weight rows ``(R, 1, P)`` (:meth:`weight_layout`).

        Examples
        --------
        >>> net = RNF(2, 2, 1)
        >>> net.flat(net.init_params()).shape
        torch.Size([2, 1, 27])
        """
        return flat(params, [name for name, _ in self.weight_layout()])

    def _premise(self, ns: Namespace, w: Any, x: Any, state: Any) -> tuple[Any, Any]:
        """``arg_ij = -(x_i + theta_ij mu_ij(t-1) - c_ij)^2 / sigma_ij^2`` ``(B, n_in M)`` (column
        ``i M + j``) and the rules' ``log w_k = sum_i arg_{i, alpha[k, i]}`` ``(B, K)``."""
        n, M = self.n_in, self.n_mf
        v = views(ns, w, self.weight_layout())
        u = ns.take(x, [i for i in range(n) for _ in range(M)])
        if self.recurrent and state is not None:
            u = u + rows_like(ns, ns.reshape(v["theta"], 1, n * M), x) * state
        d = (u - rows_like(ns, ns.reshape(v["c"], 1, n * M), x)) \
            / rows_like(ns, ns.reshape(v["sigma"], 1, n * M), x)
        arg = -d * d
        alpha = self.alpha.tolist()
        log_w = ns.take(arg, [alpha[k][0] for k in range(self.n_rules)])
        for i in range(1, n):
            log_w = log_w + ns.take(arg, [i * M + alpha[k][i] for k in range(self.n_rules)])
        return arg, log_w

    def apply(self, ns: Namespace, w: Any, x: Any, state: Any = None) -> tuple[Any, Any]:
        """The forward pass of one flat weight row ``w`` ``(1, P)`` (:func:`flat`) on inputs
        ``x`` ``(B, n_in)``: outputs ``(B, n_out)`` and the next state ``(B, n_in M)`` (``None``
        if static); ``state`` ``None`` is the zero initial state. Written against ``ns``
        (:mod:`toolbox.xp`): torch tensors with run axes, or one run's CasADi symbols.

        Examples
        --------
        >>> import casadi as ca
        >>> from toolbox.xp import CASADI
        >>> net = TSRNF(1, 2, 1, n_sets=2)
        >>> w = ca.SX.sym("w", 1, sum(math.prod(s) for _, s in net.weight_layout()))
        >>> net.apply(CASADI, w, ca.SX.sym("x", 1, 2))[0].shape
        (1, 1)
        """
        arg, log_w = self._premise(ns, w, x, state)
        v = views(ns, w, self.weight_layout())
        firing = ns.softmax(log_w) if self.normalized else ns.exp(log_w)
        n, K = self.n_in, self.n_rules
        if self.linear_consequents:
            # y_j = sum_k wbar_k (x . a_kj + b_kj): the products wbar_k x_i, column k n + i
            pairs = ns.take(firing, [k for k in range(K) for _ in range(n)]) \
                * ns.take(x, [i for _ in range(K) for i in range(n)])
            y = ns.matmul(pairs, ns.reshape(v["a"], K * n, self.n_out)) \
                + ns.matmul(firing, v["b"])
        else:
            y = ns.matmul(firing, v["omega"])
        return y, (ns.exp(arg) if self.recurrent else None)

    def _check_x(self, x: torch.Tensor) -> None:
        if x.dim() != 3 or x.shape[0] != self.runs or x.shape[2] != self.n_in:
            raise ValueError(f"x of shape {tuple(x.shape)} is not allowed; it must be "
                             f"(runs={self.runs}, batch, n_in={self.n_in})")

    def rule_strengths(self, params: Params, x: torch.Tensor, state: torch.Tensor | None = None,
                       normalized: bool | None = None) -> torch.Tensor:
        """Firing strengths ``(R, B, K)`` of the rules (by default normalised for FNN and TSRNF).

        Parameters
        ----------
        params : the network's parameters.
        x : inputs ``(R, B, n_in)``.
        state : previous memberships (recurrent networks; ``None``: the initial state).
        normalized : ``wbar`` (``True``) or ``w`` (``False``); default: what the output layer uses.
        """
        self._check_x(x)
        log_w = self._premise(TORCH, self.flat(params), x, state)[1]
        norm = self.normalized if normalized is None else normalized
        return torch.softmax(log_w, dim=-1) if norm else torch.exp(log_w)

    def forward(self, params: Params, x: torch.Tensor,
                state: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Outputs ``(R, B, n_out)`` for inputs ``(R, B, n_in)``, and the next state (or ``None``):
        :meth:`apply` on torch.

        ``state`` is the previous memberships ``(R, B, n_in * M)`` of a recurrent network
        (``None``: :meth:`initial_state`); a static network ignores it and returns ``None``.
        """
        self._check_x(x)
        return self.apply(TORCH, self.flat(params), x, state)

    def memberships(self, params: Params, grid: torch.Tensor) -> torch.Tensor:
        """Membership values on a grid, without recurrent feedback: ``(R, n_in, M, G)``.

        Parameters
        ----------
        params : the network's parameters.
        grid : ``(G,)`` points used for every input, or ``(n_in, G)`` one row per input.
        """
        g = torch.as_tensor(grid, dtype=params["c"].dtype)
        if g.dim() == 1:
            g = g.expand(self.n_in, g.shape[0])
        if g.dim() != 2 or g.shape[0] != self.n_in:
            raise ValueError(f"grid of shape {tuple(g.shape)} is not allowed; it must be (G,) or "
                             f"(n_in={self.n_in}, G)")
        d = (g[None, :, None, :] - params["c"][..., None]) / params["sigma"][..., None]
        return torch.exp(-d * d)


class FNN(_FuzzyNet):
    """First-order Sugeno fuzzy neural network (paper III Fig. 1), ``R`` independent copies.

    ``y_j = sum_k wbar_k (a_kj . x + b_kj)``, ``wbar_k = w_k / sum_l w_l``,
    ``w_k = prod_i exp(-(x_i - c_{i, alpha[k,i]})^2 / sigma_{i, alpha[k,i]}^2)``.

    Parameters
    ----------
    runs : number of independent networks ``R``.
    n_in, n_out : input and output sizes.
    n_rules : rules with one Gaussian set per input each (the seed's FNN layout); default 9.
    n_sets : instead, ``n_sets`` sets per input and the full grid of ``n_sets ** n_in`` rules.
    input_range : ``(low, high)`` for every input, or one pair per input: where the centres start.
    init : consequents start uniform in ``[-init, init]``.
    generator : torch generator that draws the initial parameters.
    dtype : floating type of the parameters.

    Examples
    --------
    >>> import torch
    >>> net = FNN(2, 2, 1, n_rules=4, generator=torch.Generator().manual_seed(0))
    >>> p = net.init_params()
    >>> p["c"].shape, p["a"].shape
    (torch.Size([2, 2, 4]), torch.Size([2, 4, 2, 1]))
    >>> y, state = net.forward(p, torch.zeros(2, 5, 2, dtype=torch.float64))
    >>> tuple(y.shape), state is None
    ((2, 5, 1), True)
    >>> wbar = net.rule_strengths(p, torch.zeros(2, 5, 2, dtype=torch.float64))
    >>> round(wbar.sum(-1)[0, 0].item(), 12)
    1.0
    """

    normalized = True
    linear_consequents = True

    def __init__(self, runs: int, n_in: int, n_out: int, *, n_rules: int | None = None,
                 n_sets: int | None = None,
                 input_range: Sequence[float] | Sequence[Sequence[float]] = (-1.0, 1.0),
                 init: float = 0.1, generator: torch.Generator | None = None,
                 dtype: torch.dtype = torch.float64):
        if n_rules is None and n_sets is None:
            n_rules = 9
        self._setup(runs, n_in, n_out, n_sets, n_rules, input_range, init, False, 0.0,
                    generator, dtype)


class RNF(_FuzzyNet):
    """Recurrent neuro-fuzzy network (paper VII Fig. 3), ``R`` independent copies.

    Three layers: recurrent Gaussian premise
    ``mu_ij(t) = exp(-(x_i(t) + theta_ij mu_ij(t-1) - c_ij)^2 / sigma_ij^2)``, product rules
    ``w_k = prod_i mu_{i, alpha[k,i]}`` (grid of ``n_sets ** n_in`` rules), and the weighted output
    ``y_j = sum_k omega_kj w_k`` (not normalised). The state is ``mu(t)``, flattened.

    Parameters
    ----------
    runs : number of independent networks ``R``.
    n_in, n_out : input and output sizes.
    n_sets : Gaussian sets per input (grid layout, the seed's); default 3.
    n_rules : instead, one set per input per rule, ``n_rules`` rules.
    theta : recurrent feedback parameters; ``False`` gives the static network (no state).
    theta_init : ``theta`` starts uniform in ``[-theta_init, theta_init]``.
    input_range : ``(low, high)`` for every input, or one pair per input: where the centres start.
    init : ``omega`` starts uniform in ``[-init, init]``.
    generator : torch generator that draws the initial parameters.
    dtype : floating type of the parameters.

    Examples
    --------
    >>> import torch
    >>> net = RNF(3, 2, 2, generator=torch.Generator().manual_seed(0))
    >>> p = net.init_params()
    >>> p["theta"].shape, p["omega"].shape
    (torch.Size([3, 2, 3]), torch.Size([3, 9, 2]))
    >>> x = torch.zeros(3, 4, 2, dtype=torch.float64)
    >>> y, s = net.forward(p, x, net.initial_state(4))
    >>> tuple(y.shape), tuple(s.shape)
    ((3, 4, 2), (3, 4, 6))
    >>> y2, s2 = net.forward(p, x, s)   # the state carries mu(t-1) into the next call
    """

    normalized = False
    linear_consequents = False

    def __init__(self, runs: int, n_in: int, n_out: int, *, n_sets: int | None = None,
                 n_rules: int | None = None, theta: bool = True, theta_init: float = 0.1,
                 input_range: Sequence[float] | Sequence[Sequence[float]] = (-1.0, 1.0),
                 init: float = 0.1, generator: torch.Generator | None = None,
                 dtype: torch.dtype = torch.float64):
        self._setup(runs, n_in, n_out, n_sets, n_rules, input_range, init, theta, theta_init,
                    generator, dtype)


class TSRNF(_FuzzyNet):
    """Takagi-Sugeno recurrent neuro-fuzzy network (paper VII Fig. 4), ``R`` independent copies.

    Five layers: (1) recurrent Gaussian premise
    ``mu_ij(t) = exp(-(x_i(t) + theta_ij mu_ij(t-1) - c_ij)^2 / sigma_ij^2)``; (2) rules
    ``w_k = prod_i mu_{i, alpha[k,i]}`` (grid of ``n_sets ** n_in``); (3) normalisation
    ``wbar_k = w_k / sum_l w_l``; (4) linear consequents ``f_kj = a_kj . x + b_kj``;
    (5) output ``y_j = sum_k wbar_k f_kj``. The state is ``mu(t)``, flattened.

    Parameters
    ----------
    runs : number of independent networks ``R``.
    n_in, n_out : input and output sizes.
    n_sets : Gaussian sets per input (grid layout, the seed's); default 3.
    n_rules : instead, one set per input per rule, ``n_rules`` rules.
    theta : recurrent feedback parameters; ``False`` gives the static network (no state).
    theta_init : ``theta`` starts uniform in ``[-theta_init, theta_init]``.
    input_range : ``(low, high)`` for every input, or one pair per input: where the centres start.
    init : consequents ``a``, ``b`` start uniform in ``[-init, init]``.
    generator : torch generator that draws the initial parameters.
    dtype : floating type of the parameters.

    Examples
    --------
    >>> import torch
    >>> net = TSRNF(2, 2, 1, n_sets=2, generator=torch.Generator().manual_seed(0))
    >>> p = net.init_params()
    >>> p["a"].shape, net.recurrent
    (torch.Size([2, 4, 2, 1]), True)
    >>> y, s = net.forward(p, torch.zeros(2, 3, 2, dtype=torch.float64))
    >>> tuple(y.shape), tuple(s.shape)
    ((2, 3, 1), (2, 3, 4))
    >>> TSRNF(2, 2, 1, theta=False).recurrent
    False
    """

    normalized = True
    linear_consequents = True

    def __init__(self, runs: int, n_in: int, n_out: int, *, n_sets: int | None = None,
                 n_rules: int | None = None, theta: bool = True, theta_init: float = 0.1,
                 input_range: Sequence[float] | Sequence[Sequence[float]] = (-1.0, 1.0),
                 init: float = 0.1, generator: torch.Generator | None = None,
                 dtype: torch.dtype = torch.float64):
        self._setup(runs, n_in, n_out, n_sets, n_rules, input_range, init, theta, theta_init,
                    generator, dtype)
