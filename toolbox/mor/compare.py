"""Every reduction method side by side: step MSE and ISE, H2, H-infinity, sigma_{r+1}, stability.

The HC-PE hierarchies are built once per numerator and reused for every order; their
``wall_s`` is the time of the whole dendrogram plus the order's own GA or refinement time
(what one ``reduce_model`` call would cost at most). The baselines are timed per order.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import control
import numpy as np

from toolbox.mor import baselines, metrics
from toolbox.mor.hcpe import hcpe
from toolbox.mor.refine import refined_model
from toolbox.mor.system import as_statespace
from toolbox.mor.timedomain import default_time_grid, step_response
from toolbox.progress import progress

ROWS = ("hcpe-pade", "hcpe-ga", "hcpe-ls", "hcpe-ls-refine", "hcpe-ls-refine+d",
        "euclid-pade", "bt", "spa", "hankel", "irka")
_BASE = {"bt": baselines.balanced_truncation, "spa": baselines.singular_perturbation,
         "hankel": baselines.hankel_norm, "irka": baselines.irka}


@dataclass
class Row:
    """One method at one order."""

    method: str
    order: int
    step_mse: float
    step_ise: float
    h2: float
    hinf: float
    sigma_next: float
    stable: bool
    wall_s: float


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def compare(sys: control.StateSpace | control.TransferFunction, orders: Sequence[int], *,
            methods: Sequence[str] = ROWS, t: object = None, center: str = "improved",
            seed: int = 0, ga_maxiter: int = 400, progress_bar: bool | None = None,
            hierarchies: dict | None = None) -> list[Row]:
    """Reduce ``sys`` to each order with each method and measure every model.

    The step MSE is averaged over the grid and the channels; the ISE (trapezoid rule) is
    summed over the channels.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Stable continuous-time model.
    orders : sequence of int
        Reduced orders.
    methods : sequence of str
        Rows to compute, from :data:`ROWS`. ``hcpe-ls-refine+d`` fits a feedthrough term
        as singular perturbation has one.
    t : array_like, optional
        Step-response grid (uniform, from 0); default from the slowest pole.
    center : {"improved", "idm", "modified"}
        Cluster centre rule for the HC-PE rows (:mod:`toolbox.mor.centres`).
    seed : int
        Seed of the GA and of IRKA.
    ga_maxiter : int
        Generations of the GA.
    hierarchies : dict, optional
        A dict to keep the HC-PE results in (keys ``(numerator, feedthrough)`` and
        ``"euclid"``, values ``(HCPEResult, seconds)``); pass the same dict to several calls on
        the same system and grid to build each hierarchy once.

    Returns
    -------
    list of Row
        ``h2`` is ``inf`` when a continuous model's feedthrough differs from the original's.

    Examples
    --------
    >>> import control
    >>> g = control.tf([1, 3], [1, 6, 11, 6])
    >>> rows = compare(g, [1], methods=["hcpe-pade", "bt"])
    >>> [r.method for r in rows]
    ['hcpe-pade', 'bt']
    """
    unknown = sorted(set(methods) - set(ROWS))
    if unknown:
        raise ValueError(f"methods {unknown} unknown; choose from {ROWS}")
    ss = as_statespace(sys)
    grid = default_time_grid(np.linalg.eigvals(ss.A)) if t is None else np.asarray(t, float)
    hsv = metrics.hankel_singular_values(ss)
    rows: list[Row] = []
    hier = {} if hierarchies is None else hierarchies
    y0 = _step(ss, grid)

    def hierarchy(numerator: str, feedthrough: bool = False):
        key = (numerator, feedthrough)
        if key not in hier:
            t0 = time.perf_counter()
            res = hcpe(ss, numerator=numerator, center=center, t=grid,
                       feedthrough=feedthrough, min_order=min(orders))
            hier[key] = (res, time.perf_counter() - t0)
        return hier[key]

    def euclid():
        if "euclid" not in hier:
            t0 = time.perf_counter()
            hier["euclid"] = (hcpe(ss, method="euclid", center=center, t=grid,
                                   min_order=min(orders)), time.perf_counter() - t0)
        return hier["euclid"]

    jobs = [(m, r) for r in orders for m in methods]
    for method, order in progress(jobs, desc="compare", unit="reduction", enabled=progress_bar):
        t0 = time.perf_counter()
        if method in _BASE:
            kwargs = {"seed": seed} if method == "irka" else {}
            red = _BASE[method](ss, order, **kwargs)
            base_time = 0.0
        elif method == "euclid-pade":
            res, base_time = euclid()
            t0 = time.perf_counter()
            red = res.model(order)
        else:
            numerator = {"hcpe-pade": "pade", "hcpe-ga": "ga"}.get(method, "ls")
            ft = method.endswith("+d")
            res, base_time = hierarchy(numerator, ft)
            t0 = time.perf_counter()
            if method == "hcpe-ga":
                red, _ = res.ga(order, seed=seed, maxiter=ga_maxiter)
            elif "refine" in method:
                red = refined_model(res, order, feedthrough=ft)[0]
            else:
                red = res.model(order)
            red = res.exact_order(red, order)
        wall = time.perf_counter() - t0 + base_time
        e2 = (y0 - _step(red, grid)) ** 2
        rows.append(Row(method=method, order=order, step_mse=float(np.mean(e2)),
                        step_ise=float(np.sum(np.trapezoid(e2, grid, axis=0))),
                        h2=metrics.h2_error(ss, red),
                        hinf=metrics.hinf_error(ss, red),
                        sigma_next=float(hsv[order]) if order < hsv.size else 0.0,
                        stable=metrics.is_stable(red), wall_s=wall))
    return rows


def _step(sys: control.StateSpace, t: np.ndarray) -> np.ndarray:
    return step_response(*(np.asarray(getattr(sys, k), dtype=float) for k in "ABCD"), t)


def as_dicts(rows: list[Row]) -> list[dict]:
    """Rows as JSON-ready dicts (non-finite numbers become ``None``)."""
    out = []
    for r in rows:
        d = asdict(r)
        for k in ("h2", "hinf", "step_mse", "step_ise"):
            d[k] = _finite_or_none(d[k])
        out.append(d)
    return out


def table(rows: list[Row], value: str = "step_mse") -> str:
    """A Markdown table of one measure: methods as rows, orders as columns.

    Examples
    --------
    >>> print(table([Row("bt", 2, 1e-3, 0, 0, 0, 0, True, 0)]).splitlines()[0])
    | method | 2 |
    """
    orders = sorted({r.order for r in rows})
    methods = list(dict.fromkeys(r.method for r in rows))
    cell = {(r.method, r.order): getattr(r, value) for r in rows}
    lines = ["| method | " + " | ".join(str(o) for o in orders) + " |",
             "|---|" + "---|" * len(orders)]
    for m in methods:
        vals = [cell.get((m, o)) for o in orders]
        lines.append(f"| {m} | " + " | ".join(_fmt(v) for v in vals) + " |")
    return "\n".join(lines)


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "NO"
    return f"{v:.3e}" if np.isfinite(v) else "inf"
