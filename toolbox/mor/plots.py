"""Figures of the HC-PE paper: dendrogram with MSE per level, pole clusters, step and Bode.

Each function draws on a new figure and returns the matplotlib Figure (in a notebook, assign
it or end the line with ``;`` so that it is drawn once; ``HCPEResult.plot()`` returns its axes
for that reason). The functions take an HC-PE result by what it has (``linkage``, ``units``,
``levels``...), so this module does not import :mod:`toolbox.mor.hcpe`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import control
import matplotlib.pyplot as plt
import numpy as np
import scipy.cluster.hierarchy as sch
from matplotlib.ticker import MaxNLocator

from toolbox.mor.timedomain import step_response

Models = Mapping[str, Any] | Sequence[Any]


def _label(p: complex) -> str:
    return f"{p.real:.3g}" if p.imag == 0 else f"{p.real:.3g}±{p.imag:.3g}j"


def _name(sys: Any, default: str) -> str:
    """A readable name: the system's own, unless it is python-control's ``sys[N]``."""
    name = str(getattr(sys, "name", "") or "").split("$")[0]
    return default if not name or (name.startswith("sys[") and name.endswith("]")) else name


def _states(sys: Any) -> int:
    return control.ss(sys).nstates


def _labelled(models: Models) -> dict[str, Any]:
    """``{label: system}``: a mapping as given, a sequence labelled by name and state count."""
    if isinstance(models, Mapping):
        return dict(models)
    return {f"{_name(m, f'model {k + 1}')} ({_states(m)} states)": m
            for k, m in enumerate(models)}


def _orders_text(models: dict[str, Any]) -> str:
    orders = sorted({_states(m) for m in models.values()})
    if not orders:
        return ""
    return f", order {orders[0]}" if len(orders) == 1 else \
        ", orders " + ", ".join(str(o) for o in orders)


def dendrogram(result: Any, *, title: str | None = None) -> plt.Figure:
    """Dendrogram of the pole hierarchy above a semilog plot of the step MSE per level.

    ``result`` is an :class:`~toolbox.mor.hcpe.HCPEResult`. The tree's heights are the
    largest MSE reached up to each merge (a monotone height, as in ``result.linkage``); the
    lower panel shows the MSE of every level's model against its order (number of states).

    Examples
    --------
    >>> import control
    >>> from toolbox.mor.hcpe import hcpe
    >>> fig = dendrogram(hcpe(control.ss(control.tf([1, 3], [1, 6, 11, 6]))))
    >>> len(fig.axes), fig.axes[1].get_xlabel()
    (2, 'reduced order (states)')
    """
    fig, (ax_tree, ax_mse) = plt.subplots(2, 1, figsize=(8, 6.5),
                                          gridspec_kw={"height_ratios": [3, 2]})
    Z = result.linkage.copy()
    positive = Z[:, 2][Z[:, 2] > 0]
    floor = positive.min() / 10 if positive.size else 1.0
    Z[:, 2] = np.log10(np.maximum(Z[:, 2], floor)) - np.log10(floor)
    sch.dendrogram(Z, ax=ax_tree, labels=[_label(p) for p in result.units],
                   leaf_rotation=90, color_threshold=0)
    ticks = ax_tree.get_yticks()
    ax_tree.set_yticks(ticks, [f"{10 ** (v + np.log10(floor)):.0e}" for v in ticks])
    ax_tree.set_ylabel("largest step MSE up to the merge")
    ax_tree.set_xlabel("poles of the original (pairs by their upper member), 1/s")
    name = _name(result.original, "model")
    ax_tree.set_title(title or f"{result.method.upper()}-{result.numerator} dendrogram of "
                      f"{name} (order {result.original.nstates}, {result.center} centres)")
    orders = np.array(result.orders[1:])
    mse = np.array([result.mse[o] for o in orders])
    ax_mse.semilogy(orders, np.maximum(mse, np.finfo(float).tiny), "o-",
                    label=f"{result.method}-{result.numerator}")
    ax_mse.set_xlabel("reduced order (states)")
    ax_mse.set_ylabel("step MSE")
    ax_mse.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_mse.invert_xaxis()
    ax_mse.grid(True, which="both", alpha=0.3)
    ax_mse.legend(fontsize=8)
    fig.tight_layout()
    return fig


def pole_clusters(result: Any, order: int) -> plt.Figure:
    """The original poles coloured by cluster at ``order``, with the cluster centres.

    Examples
    --------
    >>> import control
    >>> from toolbox.mor.hcpe import hcpe
    >>> fig = pole_clusters(hcpe(control.ss(control.tf([1, 3], [1, 6, 11, 6]))), 1)
    >>> fig.axes[0].get_title()
    'Pole clusters of model at order 1 (large symbols: centres)'
    """
    lv = result.level(order)
    fig, ax = plt.subplots(figsize=(7, 5))
    markers = "*oD^vs<>ph"
    for k, (members, c) in enumerate(zip(lv.clusters, lv.centres)):
        p = result.units[list(members)]
        pts = np.concatenate([p, np.conj(p[p.imag != 0])])
        mk = markers[k % len(markers)]
        line, = ax.plot(pts.real, pts.imag, mk, ms=6, alpha=0.8)
        cc = np.array([c, np.conj(c)]) if c.imag != 0 else np.array([c])
        ax.plot(cc.real, cc.imag, mk, ms=16, color=line.get_color(), mec="k")
    if result.kept_poles.size:
        ax.plot(result.kept_poles.real, result.kept_poles.imag, "kx", ms=9,
                label="kept (unstable or on the imaginary axis)")
        ax.legend(fontsize=8)
    ax.axvline(0, color="k", lw=0.5)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("Re s (1/s)")
    ax.set_ylabel("Im s (rad/s)")
    ax.set_title(f"Pole clusters of {_name(result.original, 'model')} at order {order} "
                 "(large symbols: centres)")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def step_comparison(original: Any, models: Models, t: np.ndarray, *,
                    output_names: list[str] | None = None, input_index: int = 0,
                    title: str | None = None) -> plt.Figure:
    """Step responses (a unit step on input ``input_index``) of the original and reduced
    models, one panel per output.

    ``models`` is ``{label: system}`` or a list of systems (labelled by their names and state
    counts, e.g. ``reduce_model``'s ``"g8_bt_r3 (3 states)"``). ``output_names`` label the
    panels, with units where known (``["x (m)", "theta (rad)"]``).

    Examples
    --------
    >>> import control
    >>> g = control.ss(control.tf([1], [1, 1]), name="lag")
    >>> fig = step_comparison(g, [g], np.linspace(0, 5, 51))
    >>> fig.axes[0].get_legend().get_texts()[0].get_text()
    'lag (original, 1 states)'
    """
    def resp(sys):
        s = control.ss(sys)
        return step_response(*(np.asarray(getattr(s, k), float) for k in "ABCD"), t)

    models = _labelled(models)
    y0 = resp(original)
    p = y0.shape[1]
    fig, axes = plt.subplots(p, 1, figsize=(8, 2.6 * p + 0.9), squeeze=False, sharex=True)
    names = output_names or [f"{o} (output)" for o in original.output_labels]
    name = _name(original, "original")
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(t, y0[:, i, input_index], "k", lw=2.5,
                label=f"{name} (original, {_states(original)} states)")
        for (label, sysr), ls in zip(models.items(), ["--", "-.", ":", "--", "-."] * 4):
            ax.plot(t, resp(sysr)[:, i, input_index], ls, lw=1.5, label=label)
        ax.set_ylabel(names[i])
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    step_on = f" on {original.input_labels[input_index]}" if original.ninputs > 1 else ""
    axes[0, 0].set_title(title or f"Step responses{step_on}: {name} and reduced models"
                         f"{_orders_text(models)}")
    fig.tight_layout()
    return fig


def bode_comparison(original: Any, models: Models, omega: np.ndarray | None = None, *,
                    channel: tuple[int, int] = (0, 0), title: str | None = None
                    ) -> plt.Figure:
    """Bode magnitude and phase of the original and reduced models (one channel,
    ``(output, input)``).

    Examples
    --------
    >>> import control
    >>> g = control.ss(control.tf([1], [1, 1]))
    >>> fig = bode_comparison(g, {"same": g})
    >>> len(fig.axes)
    2
    """
    models = _labelled(models)
    if omega is None:
        mags = np.abs(np.linalg.eigvals(control.ss(original).A))
        mags = mags[mags > 0]
        lo, hi = (mags.min(), mags.max()) if mags.size else (1.0, 1.0)
        omega = np.logspace(np.log10(lo) - 2, np.log10(hi) + 1, 800)
    name = _name(original, "original")
    curves = {f"{name} (original, {_states(original)} states)": original, **models}
    fig, (am, ap) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, ((label, sys), ls) in enumerate(zip(curves.items(),
                                               ["-", "--", "-.", ":", "--", "-."] * 4)):
        resp = control.frequency_response(sys, omega)
        h = np.asarray(resp.complex).reshape(sys.noutputs, sys.ninputs, -1)[channel]
        lw = 2.5 if k == 0 else 1.5
        am.semilogx(omega, 20 * np.log10(np.abs(h)), ls, lw=lw, label=label,
                    color="k" if k == 0 else None)
        ap.semilogx(omega, np.degrees(np.unwrap(np.angle(h))), ls, lw=lw,
                    color="k" if k == 0 else None)
    am.set_ylabel("magnitude (dB)")
    ap.set_ylabel("phase (deg)")
    ap.set_xlabel("frequency (rad/s)")
    am.legend(fontsize=8)
    which = (f" from {original.input_labels[channel[1]]} to "
             f"{original.output_labels[channel[0]]}"
             if original.ninputs > 1 or original.noutputs > 1 else "")
    am.set_title(title or f"Bode diagram{which}: {name} and reduced models"
                 f"{_orders_text(models)}")
    for ax in (am, ap):
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig
