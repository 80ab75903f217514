"""Local refinement of reduced poles with the least-squares numerator (variable projection).

For fixed poles the step-MSE-optimal numerator is a linear least-squares problem
(:func:`toolbox.mor.numerators.least_squares`), so the MSE is a function of the poles alone.
This module minimises that function over the poles with scipy's bounded trust-region least
squares, under three safeguards:

* **Stable, with a margin.** A real pole is ``-exp(a)``, a complex pair ``-exp(a) +/- j exp(b)``,
  and ``a`` is bounded below so that no pole decays slower than ``MARGIN`` times the
  original's slowest stable pole. A pole cannot drift towards the origin, where on a finite
  grid it would act as an integrator and buy a small MSE with a wild DC gain.
* **DC gain kept.** The numerator is fitted with the steady-state gain of the original fixed
  (an equality constraint, eliminated exactly), so every refined model has the original's
  ``G(0)``; a start returned as it is reports its own DC change.
* **Monotone, never worse than BT or SPA.** Refinement runs from several starts, the HC-PE
  level's poles and the poles of balanced truncation and singular perturbation of the same
  order; the starts themselves (the HC-PE least-squares model, the BT and SPA models) stay in
  the running, and the candidate with the smallest step MSE on the clustering grid is
  returned. So the result is never worse than its HC-PE start, BT or SPA, by construction.

The kinds of poles (real or pair) stay as each start has them, and kept imaginary-axis poles
are not touched.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
from scipy.optimize import least_squares as _trust_region

from toolbox.mor import baselines
from toolbox.mor import numerators as nums
from toolbox.mor.modal import PoleSet, model_from
from toolbox.mor.timedomain import is_axis, step_response

#: No refined pole decays slower than MARGIN times the original's slowest stable pole.
MARGIN = 0.2
#: Starts tried by :func:`refine_best`, in order (ties keep the earlier one).
STARTS = ("hcpe", "bt", "spa")


def _to_params(units: np.ndarray) -> np.ndarray:
    out = []
    for p in units:
        out.append(np.log(-p.real))
        if p.imag != 0:
            out.append(np.log(p.imag))
    return np.array(out)


def _from_params(x: np.ndarray, is_pair: np.ndarray) -> np.ndarray:
    units, k = [], 0
    for pair in is_pair:
        if pair:
            units.append(complex(-np.exp(x[k]), np.exp(x[k + 1])))
            k += 2
        else:
            units.append(complex(-np.exp(x[k]), 0.0))
            k += 1
    return np.array(units)


def _basis(units: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Step-response columns of distinct poles and each column's DC gain (``-1/p``).

    The step response of ``1/(s-p)`` is ``(exp(p t) - 1) / p``, evaluated in real
    arithmetic (``exp``, ``cos``, ``sin`` of real arguments).
    """
    cols, dc = [], []
    for p in units:
        a, b = p.real, p.imag
        if b == 0:
            cols.append((np.expm1(a * t) / a)[:, None])
            dc.append([-1.0 / a])
            continue
        e = np.exp(a * t)
        re, im = e * np.cos(b * t) - 1.0, e * np.sin(b * t)
        inv = 1.0 / p  # (re + j im) * inv
        cols.append(np.column_stack([re * inv.real - im * inv.imag,
                                     re * inv.imag + im * inv.real]))
        dc.append([-inv.real, -inv.imag])
    return np.hstack(cols), np.concatenate(dc)


def _project(M: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least squares ``M x = Y`` with equilibrated columns; also an orthonormal basis of
    ``range(M)`` (Householder QR, SVD where ``M`` is numerically rank-deficient)."""
    if M.shape[1] == 0:
        return np.zeros((0, Y.shape[1])), np.zeros((M.shape[0], 0))
    scale = np.linalg.norm(M, axis=0)
    scale[scale == 0] = 1.0
    Ms = M / scale
    Q, R = np.linalg.qr(Ms)
    diag = np.abs(np.diag(R))
    if diag.min() > 1e-12 * diag.max():
        return np.linalg.solve(R, Q.T @ Y) / scale[:, None], Q
    U, sv, Vh = np.linalg.svd(Ms, full_matrices=False)
    keep = sv > 1e-12 * sv[0]
    x = Vh[keep].T @ ((U[:, keep].T @ Y) / sv[keep, None])
    return x / scale[:, None], U[:, keep]


def _fit(Phi: np.ndarray, a: np.ndarray, target: nums.FitTarget, feedthrough: bool,
         dc: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """``(theta, d, Q, w)``: the numerator, an orthonormal basis ``Q`` of the reduced
    least-squares problem's columns, and the column ``w`` through which the DC row enters
    the residual's derivative (``None`` without a DC constraint); see :func:`refine_poles`."""
    y, d = target.y, target.d
    N = y.shape[0]
    if dc is None:
        if feedthrough:
            sol, Q = _project(np.column_stack([Phi, np.ones(N)]), y)
            return sol[:-1], sol[-1], Q, None
        theta, Q = _project(Phi, y - d[None, :])
        return theta, d.copy(), Q, None
    if feedthrough:
        theta, Q = _project(Phi - a[None, :], y - dc[None, :])
        return theta, dc - a @ theta, Q, np.ones(N)
    rhs = dc - d
    k = int(np.argmax(np.abs(a)))
    rest = np.delete(np.arange(a.size), k)
    y0 = y - d[None, :] - np.outer(Phi[:, k], rhs / a[k])
    theta = np.empty((a.size, y.shape[1]))
    theta[rest], Q = _project(Phi[:, rest] - np.outer(Phi[:, k], a[rest] / a[k]), y0)
    theta[k] = (rhs - a[rest] @ theta[rest]) / a[k]
    return theta, d.copy(), Q, Phi[:, k] / a[k]


def constrained_fit(Phi: np.ndarray, a: np.ndarray, target: nums.FitTarget, *,
                    feedthrough: bool = False, dc: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares numerator ``(theta, d)``, with the DC gain fixed when ``dc`` is given.

    The step response is ``Phi @ theta + d``; its steady state is ``a @ theta + d``. With
    ``dc`` (shape ``(q,)``), ``a @ theta + d = dc`` is imposed exactly by eliminating one
    unknown: ``d`` when the feedthrough is free, else the parameter with the largest ``|a_k|``.

    Examples
    --------
    >>> t = np.linspace(0, 5, 51)
    >>> Phi, a = _basis(np.array([-1.0 + 0j]), t)
    >>> tgt = nums.FitTarget(y=2 * Phi + 0.01, d=np.zeros(1))
    >>> th, d = constrained_fit(Phi, a, tgt, dc=np.array([2.0]))
    >>> round(float(a @ th[:, 0]), 12)
    2.0
    """
    theta, d, _, _ = _fit(Phi, a, target, feedthrough, dc)
    return theta, d


def refine_poles(units: np.ndarray, t: np.ndarray, target: nums.FitTarget, *,
                 feedthrough: bool = False, max_nfev: int = 150, dc: np.ndarray | None = None,
                 slowest: float | None = None, fastest: float | None = None,
                 margin: float = MARGIN) -> tuple[np.ndarray, float, float]:
    """Minimise the LS step MSE over the reduced poles, starting at ``units``.

    Variable projection: the residual is that of the (DC-constrained) least-squares
    numerator for the current poles, and its Jacobian is Kaufman's approximation
    ``J_k = -(I - Q Q') (dPhi/dx_k theta - w (da/dx_k . theta))``, ``a`` the columns' DC
    gains and ``w`` the column through which the eliminated unknown enters.

    Parameters
    ----------
    units : np.ndarray
        Starting poles (reals, and pairs by their upper member), all with Re < 0.
    t : np.ndarray
        Time grid of ``target``.
    target : FitTarget
        What the step response is fitted to.
    feedthrough : bool
        Fit the direct term as well.
    max_nfev : int
        Budget of function evaluations for the trust-region solver.
    dc : np.ndarray, optional
        Steady-state value of the target per channel; when given, every fit keeps it.
    slowest, fastest : float, optional
        Decay rates ``-Re p`` of the original's slowest and fastest stable poles. No pole
        may decay slower than ``margin * slowest`` nor faster than ``10 * fastest``
        (default: three decades around the start).
    margin : float
        See ``slowest``; in (0, 1].

    Returns
    -------
    units, mse_start, mse_end : np.ndarray, float, float
        The refined poles (or the start, if nothing better was found) and both MSEs
        (the start's MSE with the same constraint).

    Examples
    --------
    >>> t = np.linspace(0, 10, 201)
    >>> y = (np.expm1(-2.0 * t) / -2.0)[:, None]          # step response of 1/(s+2)
    >>> tgt = nums.FitTarget(y=y, d=np.zeros(1))
    >>> u, m0, m1 = refine_poles(np.array([-1.0 + 0j]), t, tgt)
    >>> round(float(u[0].real), 6), bool(m1 < 1e-20 < m0)
    (-2.0, True)
    """
    if not 0 < margin <= 1:
        raise ValueError(f"margin must be in (0, 1], got {margin!r}")
    units = np.asarray(units, dtype=complex)
    is_pair = units.imag != 0
    is_rate = np.concatenate([[True, False] if pr else [True] for pr in is_pair])
    cache: dict[bytes, tuple] = {}

    def solve(x: np.ndarray) -> tuple:
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            poles = _from_params(x, is_pair)
            Phi, a = _basis(poles, t)
            theta, d, Q, w = _fit(Phi, a, target, feedthrough, dc)
            res = (target.y - Phi @ theta - d[None, :]).ravel()
            if not np.all(np.isfinite(res)):
                res = np.full(res.size, 1e150)
            cache[key] = (poles, theta, Q, w, res)
        return cache[key]

    def residual(x: np.ndarray) -> np.ndarray:
        return solve(x)[4]

    def jacobian(x: np.ndarray) -> np.ndarray:
        poles, theta, Q, w, _ = solve(x)
        cols = []
        col = 0
        for p in poles:
            ept = np.exp(p * t)
            dphi = (t * ept - (ept - 1.0) / p) / p        # d/dp of (exp(p t) - 1) / p
            width = 1 if p.imag == 0 else 2
            th = theta[col:col + width]
            for dp in ((p.real,) if width == 1 else (p.real, 1j * p.imag)):
                g, ga = dphi * dp, dp / p ** 2           # d column, d DC gain (-1/p)
                if width == 1:
                    v = np.outer(g.real, th[0])
                    dd = ga.real * th[0]
                else:
                    v = np.outer(g.real, th[0]) + np.outer(g.imag, th[1])
                    dd = ga.real * th[0] + ga.imag * th[1]
                if w is not None:
                    v = v - np.outer(w, dd)
                cols.append(-(v - Q @ (Q.T @ v)).ravel())
            col += width
        J = np.column_stack(cols)
        return J if np.all(np.isfinite(J)) else np.nan_to_num(J, posinf=0.0, neginf=0.0)

    x0 = _to_params(units)
    span = np.log(1e3)
    lo, hi = np.full_like(x0, x0.min() - span), np.full_like(x0, x0.max() + span)
    if slowest is not None:
        lo[is_rate] = np.log(margin * slowest)
    if fastest is not None:
        hi[is_rate] = max(np.log(10.0 * fastest), lo[is_rate].max() + 1.0)
    x0 = np.clip(x0, lo + 1e-12 * np.abs(lo), hi - 1e-12 * np.abs(hi))
    r0 = residual(x0)
    mse0 = float(np.mean(r0 * r0))
    sol = _trust_region(residual, x0, jac=jacobian, bounds=(lo, hi), method="trf",
                        x_scale="jac", max_nfev=max_nfev, xtol=1e-12, ftol=1e-12,
                        gtol=1e-12)
    mse1 = float(np.mean(sol.fun * sol.fun))
    if np.isfinite(mse1) and mse1 < mse0:
        return _from_params(sol.x, is_pair), mse0, mse1
    return _from_params(x0, is_pair), mse0, mse0


@dataclass
class Refinement:
    """Outcome of :func:`refine_best`.

    Attributes
    ----------
    model : control.StateSpace
        The chosen reduced model.
    mse_start, mse : float
        Step MSE of the HC-PE least-squares level (the start) and of ``model``.
    start : str
        Which start won: ``"hcpe"``, ``"bt"`` or ``"spa"``.
    refined : bool
        ``False`` when a start's own model beat every refinement and was returned as it is.
    dc_change : float
        Largest relative change of the DC gain over channels (0 when kept; ``nan`` when
        the original's DC gain is infinite).
    candidates : dict
        Step MSE of every candidate, e.g. ``{"hcpe": ..., "hcpe+refine": ..., "bt": ...}``.
    """

    model: control.StateSpace
    mse_start: float
    mse: float
    start: str
    refined: bool
    dc_change: float
    candidates: dict[str, float] = field(default_factory=dict)


def _stable_units(poles: np.ndarray) -> np.ndarray:
    """Clustering units (reals, upper members of pairs) of the stable poles off the
    imaginary axis (the others are the kept ones)."""
    poles = np.asarray(poles, dtype=complex)
    poles = poles[~is_axis(poles) & (poles.real < 0)]
    tol = 1e-10 * np.maximum(1.0, np.abs(poles))
    real = poles[np.abs(poles.imag) <= tol].real.astype(complex)
    return np.concatenate([real, poles[poles.imag > tol]])


def _full_mse(model: control.StateSpace, prep) -> float:
    y = step_response(*(np.asarray(getattr(model, k), dtype=float) for k in "ABCD"), prep.t)
    mse = float(np.mean((y - prep.y) ** 2))
    return mse if np.isfinite(mse) else np.inf


def _dc_change(model: control.StateSpace, prep) -> float:
    """Relative change of the DC gain; NaN where either model has a pole at the origin."""
    scale_a = max(1.0, float(np.max(np.abs(prep.ss.A), initial=0.0)))
    if prep.n_kept and np.any(np.abs(prep.kept) <= 1e-9 * scale_a):
        return float("nan")
    try:
        g0 = np.atleast_1d(np.asarray(prep.ss.D - prep.ss.C @ np.linalg.solve(prep.ss.A,
                                                                              prep.ss.B)))
        gr = np.atleast_1d(np.asarray(model.D - model.C @ np.linalg.solve(model.A, model.B)))
    except np.linalg.LinAlgError:
        return float("nan")
    scale = max(float(np.max(np.abs(g0))), np.finfo(float).tiny)
    return float(np.max(np.abs(gr - g0)) / scale)


def refine_best(result, order: int, *, feedthrough: bool = False,
                starts: tuple[str, ...] = STARTS, margin: float = MARGIN,
                max_nfev: int = 150) -> Refinement:
    """Refine the poles of level ``order`` and of BT and SPA; return the best model.

    ``result`` is an :class:`~toolbox.mor.hcpe.HCPEResult` built with ``numerator="ls"``.
    See the module docstring for the safeguards. Every MSE is the step-response MSE on the
    clustering grid (``result.prep.t``), averaged over channels.

    Examples
    --------
    >>> import control
    >>> from toolbox.mor.hcpe import hcpe
    >>> g = control.ss(control.tf([1, 3], [1, 6, 11, 6]))
    >>> out = refine_best(hcpe(g, numerator="ls"), 1)
    >>> bool(out.mse <= min(out.candidates["hcpe"], out.candidates["bt"], out.candidates["spa"]))
    True
    """
    unknown = set(starts) - set(STARTS)
    if unknown:
        raise ValueError(f"starts must be drawn from {STARTS}, got {sorted(unknown)}")
    prep, target = result.prep, result._ev.target
    p, m = prep.y.shape[1:]
    rates = -prep.units.real
    rest_dc = prep.moments(1).reshape(-1) + target.d
    lv = result.level(order)
    raw: dict[str, tuple[control.StateSpace, np.ndarray]] = {
        "hcpe": (result.model_of(lv), np.asarray(lv.centres, dtype=complex))}
    for name, fn in (("bt", baselines.balanced_truncation),
                     ("spa", baselines.singular_perturbation)):
        if name not in starts:
            continue
        try:
            red = fn(prep.ss, order)
        except ValueError:
            continue
        units = _stable_units(red.poles())
        if units.size and PoleSet.from_units(units).n_params == order - prep.n_kept:
            raw[name] = (red, units)
    found: list[tuple[float, int, str, bool, control.StateSpace]] = []
    cands: dict[str, float] = {}
    for rank, (name, (model, units)) in enumerate(raw.items()):
        mse = _full_mse(model, prep)
        cands[name] = mse
        found.append((mse, 2 * rank + 1, name, False, model))
        if name not in starts:
            continue
        u, _, _ = refine_poles(units, prep.t, target, feedthrough=feedthrough, dc=rest_dc,
                               slowest=float(rates.min()), fastest=float(rates.max()),
                               margin=margin, max_nfev=max_nfev)
        poles = PoleSet.from_units(u)
        theta, d = constrained_fit(poles.basis(prep.t), poles.taylor(1)[0], target,
                                   feedthrough=feedthrough, dc=rest_dc)
        model = model_from(poles, theta.reshape(-1, p, m), d, prep.kept_ss, prep.ss)
        mse = _full_mse(model, prep)
        cands[name + "+refine"] = mse
        found.append((mse, 2 * rank, name, True, model))
    mse, _, name, refined, model = min(found, key=lambda f: (f[0], f[1]))
    return Refinement(model=model, mse_start=cands["hcpe"], mse=mse, start=name,
                      refined=refined, dc_change=_dc_change(model, prep), candidates=cands)


def refined_model(result, order: int, *, feedthrough: bool = False):
    """Refine the level of ``order`` of an HC-PE result (built with ``numerator="ls"``).

    Returns ``(model, mse_start, mse_end)`` of :func:`refine_best`; the model is a
    ``control.StateSpace`` with the kept imaginary-axis part of the original included.

    Examples
    --------
    >>> import control
    >>> from toolbox.mor.hcpe import hcpe
    >>> res = hcpe(control.ss(control.tf([1, 3], [1, 6, 11, 6])), numerator="ls")
    >>> model, before, after = refined_model(res, 1)
    >>> bool(after <= before)
    True
    """
    out = refine_best(result, order, feedthrough=feedthrough)
    return out.model, out.mse_start, out.mse
