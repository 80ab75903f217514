"""Error measures and invariants for model order reduction.

Hankel singular values by the square-root method, H2 and H-infinity norms of
the error system ``sys - sysr``, stability tests and the classical a-priori
bounds of balanced truncation.

Every function takes a :class:`control.StateSpace` or a
:class:`control.TransferFunction`, continuous or discrete time, SISO or MIMO.
A transfer function is converted with :func:`control.ss`, which (through
slycot ``td04ad``) returns a minimal realisation.  That conversion goes
through polynomial coefficients, which are badly conditioned beyond roughly
order 15: pass high-order models (the 48-state building, say) as state space.

Numerical choices (and their sources):

- Gramians are never formed.  Their Cholesky factors come straight from
  Hammarling's method (SLICOT ``SB03OD``), and the Hankel singular values are
  the singular values of ``Lo' Lc`` (Laub, Heath, Paige & Ward 1987;
  Tombs & Postlethwaite 1987).  ``control.hsvd`` takes square roots of the
  eigenvalues of ``Wc Wo``, which loses about half the digits of the small
  singular values.
- The H2 norm is ``||C_e Lc_e||_F`` with ``Lc_e`` the Cholesky factor of the
  controllability Gramian of the error system (same solver).
- The H-infinity norm is SLICOT ``AB13DD`` (Bruinsma-Steinbuch / Boyd-
  Balakrishnan level-set method), relative tolerance ``1e-10``.
"""

from __future__ import annotations

import numbers

import control
import numpy as np
import slycot

from toolbox.mor.baselines import _split
from toolbox.mor.system import as_statespace, is_discrete

__all__ = [
    "as_statespace",
    "bt_error_bound",
    "h2_error",
    "hankel_lower_bound",
    "hankel_singular_values",
    "hinf_error",
    "is_stable",
    "stable_part",
]

System = control.StateSpace | control.TransferFunction

_HINF_TOL = 1e-10


def _dico(sys: control.StateSpace) -> str:
    """SLICOT's ``dico`` flag: ``'D'`` for discrete time, ``'C'`` otherwise."""
    return "D" if is_discrete(sys) else "C"


def _check_order(order: object, name: str = "order") -> int:
    """Return `order` as an int >= 0, or raise naming the argument."""
    if isinstance(order, bool) or not isinstance(order, numbers.Integral):
        raise TypeError(f"{name} must be an integer >= 0, got {order!r}")
    if order < 0:
        raise ValueError(f"{name} must be an integer >= 0, got {order}")
    return int(order)


def is_stable(sys: System) -> bool:
    """Tell whether a model is asymptotically stable.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous or discrete time.

    Returns
    -------
    bool
        Continuous time: every eigenvalue of ``A`` has a negative real part.
        Discrete time: every eigenvalue lies strictly inside the unit circle.
        Poles exactly on the boundary count as unstable.  A model without
        states is stable.

    Examples
    --------
    >>> import control
    >>> is_stable(control.tf([1], [1, 1])), is_stable(control.tf([1], [1, 0]))
    (True, False)
    >>> is_stable(control.tf([1], [1, -0.5], 0.1))
    True
    """
    sys = as_statespace(sys)
    if sys.nstates == 0:
        return True
    poles = np.linalg.eigvals(sys.A)
    if is_discrete(sys):
        return bool(np.all(np.abs(poles) < 1.0))
    return bool(np.all(poles.real < 0.0))


def _cholesky_factors(sys: control.StateSpace) -> tuple[np.ndarray, np.ndarray]:
    """Upper-triangular ``Uc``, ``Uo`` with ``Wc = Uc' Uc`` and ``Wo = Uo' Uo``.

    Hammarling's method (SLICOT ``SB03OD``) on ``A Wc + Wc A' = -B B'`` and
    ``A' Wo + Wo A = -C' C`` (discrete: ``A Wc A' - Wc = -B B'`` and
    ``A' Wo A - Wo = -C' C``).  The caller has checked stability.
    """
    a = np.asarray(sys.A, dtype=float)
    return (
        _lyap_factor(a.T, np.asarray(sys.B, dtype=float).T, _dico(sys)),
        _lyap_factor(a, np.asarray(sys.C, dtype=float), _dico(sys)),
    )


def _lyap_factor(a: np.ndarray, r: np.ndarray, dico: str) -> np.ndarray:
    """Upper-triangular ``U`` with ``a' X + X a = -r' r`` (or its discrete twin), ``X = U' U``."""
    n, k = a.shape[0], r.shape[0]
    rhs = np.zeros((max(n, k), n))
    rhs[:k] = r
    u, scale, _ = slycot.sb03od(n, k, a.copy(), np.zeros((n, n)), rhs, dico, fact="N", trans="N")
    return np.triu(u[:n, :n]) / scale


def _require_stable(sys: control.StateSpace, name: str) -> None:
    if not is_stable(sys):
        region = "inside the unit circle" if is_discrete(sys) else "in the open left half-plane"
        raise ValueError(
            f"{name} must be stable (all poles {region}) for Hankel singular values; "
            "split off the unstable part first"
        )


def hankel_singular_values(sys: System) -> np.ndarray:
    """Hankel singular values by the square-root method.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        A stable model, continuous or discrete time (``sys.dt``).

    Returns
    -------
    numpy.ndarray
        The ``n`` Hankel singular values, largest first: the singular values of
        ``Uo Uc'``, where ``Wc = Uc' Uc`` and ``Wo = Uo' Uo`` are the Cholesky
        factorisations of the controllability and observability Gramians,
        computed directly by Hammarling's method (SLICOT ``SB03OD``).

    Raises
    ------
    ValueError
        If `sys` is not stable (the Gramians do not exist).

    Examples
    --------
    A first-order lag ``1/(s + a)`` has the single value ``1/(2a)``:

    >>> import control
    >>> hankel_singular_values(control.tf([1], [1, 4]))
    array([0.125])
    """
    sys = as_statespace(sys)
    _require_stable(sys, "sys")
    if sys.nstates == 0:
        return np.zeros(0)
    uc, uo = _cholesky_factors(sys)
    return np.linalg.svd(uo @ uc.T, compute_uv=False)


def _error_system(sys: System, sysr: System) -> control.StateSpace:
    """The parallel connection ``sys - sysr`` (block-diagonal, no labels)."""
    sys = as_statespace(sys, "sys")
    sysr = as_statespace(sysr, "sysr")
    if (sys.noutputs, sys.ninputs) != (sysr.noutputs, sysr.ninputs):
        raise ValueError(
            f"sysr must have the shape of sys ({sys.noutputs} outputs x {sys.ninputs} inputs), "
            f"got {sysr.noutputs} x {sysr.ninputs}"
        )
    try:
        dt = control.common_timebase(sys.dt, sysr.dt)
    except ValueError:
        raise ValueError(
            f"sysr must have the time base of sys (dt={sys.dt}), got dt={sysr.dt}"
        ) from None
    n, nr = sys.nstates, sysr.nstates
    a = np.zeros((n + nr, n + nr))
    a[:n, :n] = sys.A
    a[n:, n:] = sysr.A
    b = np.vstack([sys.B, sysr.B])
    c = np.hstack([sys.C, -np.asarray(sysr.C)])
    return control.ss(a, b, c, np.asarray(sys.D) - np.asarray(sysr.D), dt)


def h2_error(sys: System, sysr: System) -> float:
    """H2 norm of the error system ``sys - sysr``.

    Parameters
    ----------
    sys, sysr : control.StateSpace or control.TransferFunction
        Models with the same inputs, outputs and time base.

    Returns
    -------
    float
        ``sqrt(trace(C_e Wc_e C_e' + D_e D_e'))`` in discrete time and
        ``sqrt(trace(C_e Wc_e C_e'))`` in continuous time, with ``Wc_e`` the
        controllability Gramian of the error system (through its Cholesky
        factor).  ``inf`` when the error system is unstable, or, in
        continuous time, when the feedthroughs differ (the error is then not
        strictly proper).  Unstable modes that cancel between `sys` and
        `sysr` still count as unstable: use :func:`hinf_error` (an
        L-infinity norm) for such pairs.

    Examples
    --------
    The H2 norm of ``1/(s + a)`` is ``1/sqrt(2a)``:

    >>> import control
    >>> g = control.tf([1], [1, 2])
    >>> round(h2_error(g, control.ss([], [], [], [[0]])), 12)
    0.5
    """
    err = _error_system(sys, sysr)
    d = np.asarray(err.D)
    if not is_discrete(err) and np.any(d != 0.0):
        return float("inf")
    if not is_stable(err):
        return float("inf")
    if err.nstates == 0:
        return float(np.linalg.norm(d))
    uc = _lyap_factor(np.asarray(err.A).T, np.asarray(err.B).T, _dico(err))
    return float(np.sqrt(np.linalg.norm(np.asarray(err.C) @ uc.T) ** 2 + np.linalg.norm(d) ** 2))


def hinf_error(sys: System, sysr: System) -> float:
    """L-infinity (for stable errors: H-infinity) norm of ``sys - sysr``.

    Parameters
    ----------
    sys, sysr : control.StateSpace or control.TransferFunction
        Models with the same inputs, outputs and time base.

    Returns
    -------
    float
        ``max_w sigma_max(E(jw))`` (discrete time: on the unit circle) by
        SLICOT ``AB13DD`` with relative tolerance ``1e-10``.  For a stable
        error system this is its H-infinity norm.  Unstable modes that
        cancel exactly between `sys` and `sysr` do not matter; ``inf`` when
        the error has a pole on the imaginary axis (or the unit circle).

    Examples
    --------
    >>> import control
    >>> g = control.tf([1], [1, 2])
    >>> round(hinf_error(g, control.ss([], [], [], [[0]])), 9)
    0.5
    """
    err = _error_system(sys, sysr)
    d = np.asarray(err.D, dtype=float)
    if err.nstates == 0:
        return float(np.linalg.norm(d, 2))
    poles = np.linalg.eigvals(err.A)
    on_boundary = (
        np.isclose(np.abs(poles), 1.0, rtol=0.0, atol=1e-12)
        if is_discrete(err)
        else np.abs(poles.real) <= 1e-12 * np.maximum(1.0, np.abs(poles))
    )
    if np.any(on_boundary):
        return float("inf")
    n, m, p = err.nstates, err.ninputs, err.noutputs
    gpeak, _ = slycot.ab13dd(
        _dico(err), "I", "N", "D", n, m, p,
        np.asarray(err.A, dtype=float), np.eye(n), np.asarray(err.B, dtype=float),
        np.asarray(err.C, dtype=float), d, _HINF_TOL,
    )
    return float(gpeak)


def hankel_lower_bound(sys: System, order: int) -> float:
    """Lower bound on the H-infinity error of any reduced model of order `order`.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        A stable model.
    order : int
        The reduced order ``r >= 0``.

    Returns
    -------
    float
        ``sigma_{r+1}``, the (r+1)-th Hankel singular value (Glover 1984):
        ``||G - G_r||_inf >= sigma_{r+1}`` for every stable ``G_r`` of order
        ``r``.  Zero when ``r >= n``.

    Examples
    --------
    >>> import control
    >>> g = control.tf([1], [1, 4])
    >>> round(hankel_lower_bound(g, 0), 12), hankel_lower_bound(g, 1)
    (0.125, 0.0)
    """
    order = _check_order(order)
    hsv = hankel_singular_values(sys)
    return float(hsv[order]) if order < hsv.size else 0.0


def bt_error_bound(sys: System, order: int) -> float:
    """A-priori H-infinity error bound of balanced truncation and SPA.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        A stable model.
    order : int
        The reduced order ``r >= 0``.

    Returns
    -------
    float
        ``2 * sum_{k > r} sigma_k`` (Enns 1984, Glover 1984).  It holds for
        balanced truncation and singular perturbation approximation alike.

    Examples
    --------
    >>> import control
    >>> g = control.tf([1], [1, 4])
    >>> round(bt_error_bound(g, 0), 12)
    0.25
    """
    order = _check_order(order)
    return float(2.0 * np.sum(hankel_singular_values(sys)[order:]))


def stable_part(sys: System) -> control.StateSpace:
    """The stable part ``G_s`` of the additive decomposition ``G = G_s + G_u``.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous or discrete time.

    Returns
    -------
    control.StateSpace
        ``G_s`` with the feedthrough of `sys`, the same time base and labels: the modes
        strictly inside the stability region, split from the rest (unstable, and on or within
        a relative ``sqrt(eps)`` of the boundary) by an ordered real Schur form and a
        Sylvester equation, as balanced truncation of unstable plants does
        (:mod:`toolbox.mor.baselines`). Errors of the stable parts compare plants whose
        unstable parts make the H2 or H-infinity error infinite.

    Examples
    --------
    >>> import control
    >>> g = control.tf([1], [1, -1]) + control.tf([2], [1, 3])
    >>> gs = stable_part(g)
    >>> gs.nstates, round(float(control.dcgain(gs)), 12)
    (1, 0.666666666667)
    """
    sys = as_statespace(sys)
    (a, b, c, d), _ = _split(sys)
    return control.ss(a, b, c, d, sys.dt, inputs=sys.input_labels, outputs=sys.output_labels)
