"""Figures of the neuro-fuzzy networks: learned memberships and the drift of ``theta`` (paper VII
Figs. 6-13).

Examples
--------
>>> import torch
>>> from toolbox.nets import make_net
>>> from toolbox.nets.plots import plot_memberships, plot_theta
>>> net = make_net("rnf", 1, 2, 1, generator=torch.Generator().manual_seed(0))
>>> p0 = net.init_params()
>>> p1 = {k: v + 0.1 for k, v in p0.items()}
>>> len(plot_memberships(net, p0, p1, input_names=["v", "w"]).axes)
2
>>> len(plot_theta([p0["theta"], p1["theta"]]).axes)
2
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import torch
from matplotlib.figure import Figure

Params = dict[str, torch.Tensor]


def _names(input_names: Sequence[str] | None, n_in: int) -> list[str]:
    if input_names is None:
        return [f"x{i + 1}" for i in range(n_in)]
    names = list(input_names)
    if len(names) != n_in:
        raise ValueError(f"input_names={input_names!r} is not allowed; it must name the "
                         f"{n_in} inputs")
    return names


def plot_memberships(net, params_before: Params, params_after: Params, run: int = 0,
                     input_names: Sequence[str] | None = None, points: int = 401) -> Figure:
    """Initial (dashed) and learned (solid) Gaussian memberships of one run, one axes per input.

    Parameters
    ----------
    net : a fuzzy network (:class:`~toolbox.nets.fuzzy.FNN`, ``RNF`` or ``TSRNF``).
    params_before, params_after : its parameters before and after learning.
    run : which of the ``R`` runs to draw.
    input_names : axis labels, one per input (default ``x1, x2, ...``).
    points : grid points per input.

    Returns
    -------
    matplotlib Figure with ``n_in`` axes; the memberships are drawn without recurrent feedback.
    """
    if not hasattr(net, "memberships"):
        raise ValueError(f"net={type(net).__name__} is not allowed; it must be a fuzzy network "
                         "(FNN, RNF or TSRNF)")
    if not 0 <= run < net.runs:
        raise ValueError(f"run={run!r} is not allowed; it must be in 0..{net.runs - 1}")
    names = _names(input_names, net.n_in)
    rows = []
    for i, (lo, hi) in enumerate(net.input_range):
        c = torch.cat([params_before["c"][run, i], params_after["c"][run, i]])
        s = torch.cat([params_before["sigma"][run, i], params_after["sigma"][run, i]]).abs()
        span = hi - lo
        lo = min(lo - 0.1 * span, float((c - 2 * s).min()))
        hi = max(hi + 0.1 * span, float((c + 2 * s).max()))
        rows.append(torch.linspace(lo, hi, points, dtype=params_before["c"].dtype))
    grid = torch.stack(rows)
    with torch.no_grad():
        before = net.memberships(params_before, grid)[run].numpy()
        after = net.memberships(params_after, grid)[run].numpy()
    fig, axes = plt.subplots(1, net.n_in, figsize=(4.5 * net.n_in, 3.2), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    g = grid.numpy()
    for i, ax in enumerate(axes[0]):
        for j in range(before.shape[1]):
            col = colours[j % len(colours)]
            ax.plot(g[i], before[i, j], "--", color=col, lw=1.0)
            ax.plot(g[i], after[i, j], "-", color=col, lw=1.5)
        ax.set_xlabel(names[i])
        ax.set_ylabel("membership")
        ax.set_ylim(-0.02, 1.05)
        ax.set_title(f"{names[i]}: initial (dashed), learned (solid)", fontsize=9)
    fig.tight_layout()
    return fig


def plot_theta(history: Sequence[torch.Tensor | Mapping[str, torch.Tensor]] | torch.Tensor,
               run: int = 0, input_names: Sequence[str] | None = None) -> Figure:
    """Deviation of the recurrent parameters from their initial values, ``theta(t) - theta(0)``.

    Parameters
    ----------
    history : ``theta`` at successive iterations: a sequence of ``(R, n_in, M)`` tensors (or of
        parameter dicts holding ``"theta"``), or one tensor ``(T, R, n_in, M)`` or ``(T, n_in, M)``.
    run : which run to draw when there is a run dimension.
    input_names : titles, one per input.

    Returns
    -------
    matplotlib Figure, one axes per input, one line per membership function.
    """
    if isinstance(history, torch.Tensor):
        th = history.detach()
    else:
        items = [h["theta"] if isinstance(h, Mapping) else h for h in history]
        if not items:
            raise ValueError("history=[] is not allowed; it must hold at least one theta")
        th = torch.stack([torch.as_tensor(t).detach() for t in items])
    if th.dim() == 4:
        th = th[:, run]
    if th.dim() != 3:
        raise ValueError(f"history of shape {tuple(th.shape)} is not allowed; it must be "
                         "(T, R, n_in, M) or (T, n_in, M)")
    dev = (th - th[:1]).cpu().numpy()
    n_in = dev.shape[1]
    names = _names(input_names, n_in)
    fig, axes = plt.subplots(1, n_in, figsize=(4.5 * n_in, 3.2), squeeze=False)
    steps = np.arange(dev.shape[0])
    for i, ax in enumerate(axes[0]):
        for j in range(dev.shape[2]):
            ax.plot(steps, dev[:, i, j], lw=1.0, label=f"theta_{i + 1},{j + 1}")
        ax.set_xlabel("iteration")
        ax.set_ylabel("theta - theta(0)")
        ax.set_title(names[i], fontsize=9)
        if dev.shape[2] <= 10:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
