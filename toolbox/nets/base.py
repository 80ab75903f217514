"""The interface every batched approximator offers to the learning algorithms.

A :class:`BatchedNet` holds ``R`` independent networks (``runs``) whose parameters are tensors
with a leading run dimension. The network object holds no parameters itself: ``init_params`` draws
them and ``forward`` takes them, so an algorithm can keep several copies (targets, snapshots) and
differentiate through ``forward`` with :mod:`torch.autograd` with respect to both the parameters
and the inputs.

A recurrent network (``recurrent=True``) carries a state between calls: ``forward`` returns the next
state, which the caller passes to the following call (``initial_state`` gives the first one).

Examples
--------
>>> import torch
>>> from toolbox.nets import BatchedNet, make_net
>>> net = make_net("mlp", 2, 3, 1, n_hidden=4, generator=torch.Generator().manual_seed(0))
>>> isinstance(net, BatchedNet)
True
>>> y, state = net.forward(net.init_params(), torch.zeros(2, 5, 3, dtype=torch.float64))
>>> tuple(y.shape), state is None
((2, 5, 1), True)
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import torch

from toolbox.nets.mlp import BatchedMLP

Params = dict[str, torch.Tensor]


@runtime_checkable
class BatchedNet(Protocol):
    """``R`` independent function approximators evaluated together.

    Attributes
    ----------
    runs : number of independent networks ``R`` (the leading dimension of every parameter).
    n_in, n_out : input and output sizes.
    recurrent : ``True`` when ``forward`` carries a state from one call to the next.
    generator : the torch generator ``init_params`` draws from (``None``: torch's global one).
    dtype : floating type of the parameters.
    """

    runs: int
    n_in: int
    n_out: int
    recurrent: bool

    def init_params(self) -> Params:
        """Fresh parameters; every tensor has the leading dimension ``R``."""
        ...

    def initial_state(self, batch: int) -> torch.Tensor | None:
        """The state before the first call, ``(R, batch, n_state)``; ``None`` if not recurrent."""
        ...

    def forward(self, params: Params, x: torch.Tensor,
                state: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Outputs ``(R, B, n_out)`` for inputs ``(R, B, n_in)``; the next state or ``None``."""
        ...


class MLPNet:
    """:class:`~toolbox.nets.mlp.BatchedMLP` behind the :class:`BatchedNet` interface.

    The forward pass is the MLP's own, written once against :mod:`toolbox.xp`
    (:func:`~toolbox.nets.mlp.mlp_forward`): on torch tensors :mod:`torch.autograd`
    differentiates through it, traced by CasADi its algorithmic differentiation does.

    Parameters
    ----------
    runs, n_in, n_out : number of networks and layer sizes.
    n_hidden : hidden tanh units (0 needs ``shortcut=True``).
    shortcut, bias, slope, init, out : as for :class:`~toolbox.nets.mlp.BatchedMLP`.
    generator : torch generator that draws the initial weights.
    dtype : floating type of the weights.

    Examples
    --------
    >>> import torch
    >>> net = MLPNet(3, 2, 1, n_hidden=4, generator=torch.Generator().manual_seed(1))
    >>> p = net.init_params()
    >>> x = torch.zeros(3, 7, 2, dtype=torch.float64, requires_grad=True)
    >>> y, _ = net.forward(p, x)
    >>> tuple(torch.autograd.grad(y.sum(), x)[0].shape)
    (3, 7, 2)
    """

    recurrent = False

    def __init__(self, runs: int, n_in: int, n_out: int, *, n_hidden: int = 6,
                 shortcut: bool = False, bias: bool = True, slope: float = 1.0,
                 init: float = 0.5, out: str = "linear",
                 generator: torch.Generator | None = None, dtype: torch.dtype = torch.float64):
        self.mlp = BatchedMLP(runs, n_in, n_hidden, n_out, shortcut=shortcut, bias=bias, out=out,
                              init=init, slope=slope, generator=generator, dtype=dtype)
        self.runs, self.n_in, self.n_out = runs, n_in, n_out
        self.generator, self.dtype = generator, dtype

    def init_params(self) -> Params:
        """Draw fresh weights ``{"W1": (R, n_in + bias, H), "W2": (R, n_z, n_out)}``.

        Examples
        --------
        >>> sorted(MLPNet(2, 3, 1).init_params())
        ['W1', 'W2']
        """
        return self.mlp.init_params()

    def initial_state(self, batch: int) -> None:
        """``None``: the MLP carries no state.

        Examples
        --------
        >>> MLPNet(1, 1, 1).initial_state(4) is None
        True
        """

    def apply(self, ns: Any, w: Any, x: Any, state: Any = None) -> tuple[Any, None]:
        """Outputs ``(B, n_out)`` for inputs ``(B, n_in)``, the weights one flat row ``(1, P)``
        (``W1`` then ``W2``), any namespace of :mod:`toolbox.xp` (the MLP's own
        :meth:`~toolbox.nets.mlp.BatchedMLP.apply`); ``state`` is ignored.

        Examples
        --------
        >>> import casadi as ca
        >>> from toolbox.xp import CASADI
        >>> net = MLPNet(1, 2, 1, n_hidden=0, shortcut=True, bias=False)
        >>> float(net.apply(CASADI, ca.DM([[1.0, 2.0]]), ca.DM([[1.0, 1.0]]))[0])
        3.0
        """
        return self.mlp.apply(ns, w, x), None

    def forward(self, params: Params, x: torch.Tensor,
                state: torch.Tensor | None = None) -> tuple[torch.Tensor, None]:
        """Outputs ``(R, B, n_out)`` for inputs ``(R, B, n_in)``; ``state`` is ignored.

        Examples
        --------
        >>> import torch
        >>> net = MLPNet(1, 2, 1, n_hidden=0, shortcut=True, bias=False)
        >>> p = {"W1": torch.zeros(1, 2, 0, dtype=torch.float64),
        ...      "W2": torch.tensor([[[1.0], [2.0]]], dtype=torch.float64)}
        >>> net.forward(p, torch.ones(1, 1, 2, dtype=torch.float64))[0].item()
        3.0
        """
        y, _ = self.mlp.forward(params, x)
        return y, None
