"""Baseline model-reduction methods: BT, SPA, optimal Hankel-norm, IRKA.

The HC-PE clustering of the dissertation is measured against these.  Each
function takes a :class:`control.StateSpace` (a transfer function is accepted
and converted, see :func:`toolbox.mor.system.as_statespace`) and returns a
:class:`control.StateSpace` with the same ``dt`` and the same input and output
labels.

Where python-control / slycot do the job they are used, with their gaps
closed here:

- ``control.balred`` always passes ``dico='C'`` to slycot, even for a
  discrete-time model.  The SLICOT routines ``AB09AD`` (balanced truncation)
  and ``AB09ND`` (singular perturbation) are called directly with the right
  ``dico``.  (slycot 0.7.1's ``ab09bd`` wrapper corrupts the heap, and
  ``ab09nd`` with the balanced square-root option misses ``G(1)`` in discrete
  time, so SPA uses the balancing-free option.)
- Unstable models are split additively, ``G = G_s + G_u``, by an ordered real
  Schur form and a Sylvester equation (Safonov, Jonckheere, Verma & Limebeer
  1987).  ``G_u`` is kept exactly, ``G_s`` is reduced to
  ``order - n_unstable``.  Poles on the stability boundary (imaginary axis,
  unit circle), and poles within a relative ``sqrt(eps)`` of it, count as
  unstable and are kept.
- slycot 0.7.1 does not wrap SLICOT ``AB09CD``, so the optimal Hankel-norm
  approximation is Glover's all-pass construction written out here.
- IRKA falls back on pyMOR's ``IRKAReductor`` where its own iteration fails; large sparse or descriptor models (pyMOR ``LTIModel``,
  see :mod:`toolbox.mor.large`) and stable models above :data:`PYMOR_MIN_N` states get BT
  and SPA on pyMOR's low-rank ADI Gramians (:func:`reduce_baseline`).
"""

from __future__ import annotations

import logging
import numbers
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg as sla
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg
import slycot

from toolbox.mor import large
from toolbox.mor.system import as_statespace, check_order, is_discrete

__all__ = ["PYMOR_MIN_N", "BaselineInfo", "balanced_truncation", "hankel_norm", "irka",
           "reduce_baseline", "singular_perturbation"]

System = control.StateSpace | control.TransferFunction
Realisation = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

# Poles with Re(p) >= -max(_BOUNDARY_TOL * max(1, |p|), 100 eps ||A||) (discrete:
# |p| >= 1 - _BOUNDARY_TOL) are treated as unstable and kept: keeping a stable mode is always safe, reducing a marginal one
# would need Gramians that do not exist.
_BOUNDARY_TOL = float(np.sqrt(np.finfo(float).eps))
# Hankel singular values closer than this (relative) count as one multiple value.
_MULTIPLICITY_RTOL = 1e-8
# pyMOR keeps A sparse when it has at most this fraction of nonzeros (IRKA: and n >= _SPARSE_MIN_N).
_SPARSE_DENSITY = 0.05
_SPARSE_MIN_N = 200


def _prepare(sys: System, order: object) -> tuple[control.StateSpace, int]:
    """Check `sys` and `order` (an int with ``1 <= order < n``)."""
    sys = as_statespace(sys, "sys")
    return sys, check_order(order, sys.nstates)


def _stable_mask(poles: np.ndarray, discrete: bool, scale: float) -> np.ndarray:
    """True for poles safely inside the stability region (see ``_BOUNDARY_TOL``)."""
    if discrete:
        return np.abs(poles) < 1.0 - _BOUNDARY_TOL
    # Relative to each pole's own size, with a floor at the eigenvalue solver's error
    # (~eps ||A||): a stiff model's slow, lightly damped modes stay stable.
    margin = np.maximum(_BOUNDARY_TOL * np.maximum(1.0, np.abs(poles)),
                        100.0 * np.finfo(float).eps * scale)
    return poles.real < -margin


def _split(sys: control.StateSpace) -> tuple[Realisation, tuple[np.ndarray, ...]]:
    """Additive split ``G = G_s + G_u``: stable part with D, unstable part without D.

    Ordered real Schur form ``Q' A Q = [[T11, T12], [0, T22]]`` (stable block
    first), then ``T11 X - X T22 = -T12`` block-diagonalises it.
    """
    a = np.asarray(sys.A, dtype=float)
    b = np.asarray(sys.B, dtype=float)
    c = np.asarray(sys.C, dtype=float)
    d = np.asarray(sys.D, dtype=float)
    discrete = is_discrete(sys)
    scale = float(np.linalg.norm(a, 1))
    if np.all(_stable_mask(np.linalg.eigvals(a), discrete, scale)):
        return (a, b, c, d), (np.zeros((0, 0)), np.zeros((0, b.shape[1])), np.zeros((c.shape[0], 0)))
    t, q, ns = sla.schur(
        a, output="real",
        sort=lambda re, im: bool(_stable_mask(np.array([re + 1j * im]), discrete, scale)[0]),
    )
    bq, cq = q.T @ b, c @ q
    x = sla.solve_sylvester(t[:ns, :ns], -t[ns:, ns:], -t[:ns, ns:])
    stable = (t[:ns, :ns], bq[:ns] - x @ bq[ns:], cq[:, :ns], d)
    unstable = (t[ns:, ns:], bq[ns:], cq[:, :ns] @ x + cq[:, ns:])
    return stable, unstable


def _reduce_split(sys: control.StateSpace, order: int, method: str, reduce_stable) -> control.StateSpace:
    """Split, reduce the stable part with ``reduce_stable(part, order_s, dico)``, reassemble."""
    (a, b, c, d), (au, bu, cu) = _split(sys)
    nu = au.shape[0]
    if order < nu:
        raise ValueError(
            f"order must be at least the number of unstable poles kept exactly ({nu}) "
            f"for {method}, got {order}"
        )
    order_s = order - nu
    ar, br, cr, dr = reduce_stable((a, b, c, d), order_s, "D" if is_discrete(sys) else "C")
    if ar.shape[0] < order_s:
        warnings.warn(
            f"{method}: the stable part has numerical minimal order {ar.shape[0]}, below the "
            f"requested {order_s}; returning a model of order {ar.shape[0] + nu}",
            RuntimeWarning, stacklevel=3,
        )
    return control.ss(
        sla.block_diag(ar, au), np.vstack([br, bu]), np.hstack([cr, cu]), dr, sys.dt,
        inputs=sys.input_labels, outputs=sys.output_labels,
    )


def _bt_stable(part: Realisation, order: int, dico: str) -> Realisation:
    a, b, c, d = part
    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    nr, ar, br, cr, _ = slycot.ab09ad(dico, "B", "N", n, m, p, a, b, c, nr=order, tol=0.0)
    return ar[:nr, :nr], br[:nr], cr[:, :nr], d


def _spa_stable(part: Realisation, order: int, dico: str, with_hsv: bool = False):
    a, b, c, d = part
    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    # Balancing-free "N": see the module docstring.
    nr, ar, br, cr, dr, _, hsv = slycot.ab09nd(
        dico, "N", "N", n, m, p, a, b, c, d,
        alpha=0.0 if dico == "C" else 1.0, nr=order, tol1=0.0, tol2=0.0,
    )
    out = ar[:nr, :nr], br[:nr], cr[:, :nr], dr
    return (out, hsv) if with_hsv else out


def balanced_truncation(sys: System, order: int) -> control.StateSpace:
    """Balanced truncation (square-root method, SLICOT ``AB09AD``).

    Parameters
    ----------
    sys : control.StateSpace
        Continuous or discrete time; unstable poles are kept exactly (module
        docstring).
    order : int
        Reduced order, ``1 <= order < sys.nstates`` and at least the number
        of unstable poles.

    Returns
    -------
    control.StateSpace
        Balanced reduced model with the same ``dt``, labels and ``D``.  For a
        stable `sys`: ``sigma_{r+1} <= ||G - G_r||_inf <= 2 sum_{k>r} sigma_k``
        and the Hankel singular values of ``G_r`` are ``sigma_1..sigma_r``.

    Raises
    ------
    TypeError, ValueError
        For a bad `sys` or `order` (the message names the argument).

    Examples
    --------
    >>> import control
    >>> g = control.ss(control.tf([1, 3], [1, 6, 11, 6]))
    >>> balanced_truncation(g, 1).nstates
    1
    """
    sys, order = _prepare(sys, order)
    return _reduce_split(sys, order, "balanced_truncation", _bt_stable)


def singular_perturbation(sys: System, order: int) -> control.StateSpace:
    """Singular perturbation approximation of the balanced model (SLICOT ``AB09ND``).

    The fast balanced states are set to steady state (Liu & Anderson 1989),
    so the DC gain (``z = 1`` in discrete time) is matched exactly.  The
    balancing-free square-root variant is used (Varga 1991): same transfer
    function, better conditioned; the returned realisation is not balanced.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous or discrete time; unstable poles are kept exactly (module
        docstring).
    order : int
        Reduced order, ``1 <= order < sys.nstates`` and at least the number
        of unstable poles.

    Returns
    -------
    control.StateSpace
        Reduced model with the same ``dt`` and labels; its ``D`` differs from
        ``sys.D``.  Same error bounds as balanced truncation.

    Raises
    ------
    TypeError, ValueError
        For a bad `sys` or `order` (the message names the argument).

    Examples
    --------
    >>> import control
    >>> g = control.ss(control.tf([1, 3], [1, 6, 11, 6]))
    >>> gr = singular_perturbation(g, 1)
    >>> bool(abs(control.dcgain(gr) - 0.5) < 1e-12)
    True
    """
    sys, order = _prepare(sys, order)
    return _reduce_split(sys, order, "singular_perturbation", _spa_stable)


def _balanced_minimal(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, ...]:
    """Balanced minimal realisation (``AB09AD`` with SLICOT's default tolerance) and its HSVs."""
    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    nr, ar, br, cr, hsv = slycot.ab09ad("C", "B", "N", n, m, p, a, b, c, tol=0.0)
    return ar[:nr, :nr], br[:nr], cr[:, :nr], hsv[:nr]


def _glover_step(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, hsv: np.ndarray, order: int
) -> Realisation:
    """All-pass dilation ``G_hat`` of a balanced ``(a, b, c, d)`` with ``||G - G_hat||_inf = sigma``.

    ``sigma = hsv[order]`` with multiplicity ``l``; ``G_hat`` has ``order``
    stable and ``n - order - l`` antistable poles (Glover 1984, Thm 6.3; Zhou,
    Doyle & Glover 1996, Thm 8.6).
    """
    sigma = hsv[order]
    tail = np.abs(hsv - sigma) <= _MULTIPLICITY_RTOL * sigma
    i1, i2 = np.flatnonzero(~tail), np.flatnonzero(tail)
    s1 = hsv[i1]
    a11 = a[np.ix_(i1, i1)]
    b1, b2 = b[i1], b[i2]
    c1, c2 = c[:, i1], c[:, i2]
    u = -np.linalg.lstsq(c2.T, b2, rcond=None)[0]
    gamma = (s1**2 - sigma**2)[:, None]
    a_hat = (sigma**2 * a11.T + s1[:, None] * a11 * s1[None, :] - sigma * c1.T @ u @ b1.T) / gamma
    b_hat = (s1[:, None] * b1 + sigma * c1.T @ u) / gamma
    c_hat = c1 * s1[None, :] + sigma * u @ b1.T
    return a_hat, b_hat, c_hat, d - sigma * u


def _constant_approximation(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """A constant ``D0`` with ``||G - D0||_inf <= sum of the distinct HSVs`` of stable ``G``.

    Repeated one-step Hankel-norm approximations, each removing the smallest
    Hankel singular value at an H-infinity cost equal to it (Glover 1984, Thm 9.7).
    """
    while a.shape[0] > 0:
        a, b, c, hsv = _balanced_minimal(a, b, c)
        if hsv.size == 0:
            break
        multiplicity = int(np.sum(np.abs(hsv - hsv[-1]) <= _MULTIPLICITY_RTOL * hsv[-1]))
        a, b, c, d = _glover_step(a, b, c, d, hsv, hsv.size - multiplicity)
    return d


def _hankel_continuous(part: Realisation, order: int) -> Realisation:
    a, b, c, d = part
    a, b, c, hsv = _balanced_minimal(a, b, c)
    if order >= hsv.size:
        return a, b, c, d
    a_hat, b_hat, c_hat, d_hat = _glover_step(a, b, c, d, hsv, order)
    stable, (au, bu, cu) = _split(control.ss(a_hat, b_hat, c_hat, d_hat))
    # The antistable part F(s) is fitted by a constant: F(-s) is stable.
    d0 = _constant_approximation(-au, bu, -cu, d_hat)
    return stable[0], stable[1], stable[2], d0


def _hankel_stable(part: Realisation, order: int, dico: str) -> Realisation:
    """Hankel-norm approximation; discrete time through the bilinear map ``s = (z-1)/(z+1)``.

    The map preserves Hankel singular values and the H-infinity norm.
    """
    a, b, c, d = part
    if dico == "C":
        return _hankel_continuous(part, order)
    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    ac, bc, cc, dc = slycot.ab04md("D", n, m, p, a, b, c, d)
    ar, br, cr, dr = _hankel_continuous((ac, bc, cc, dc), order)
    if ar.shape[0] == 0:
        return ar, br, cr, dr
    return slycot.ab04md("C", ar.shape[0], m, p, ar, br, cr, dr)


def hankel_norm(sys: System, order: int) -> control.StateSpace:
    """Optimal Hankel-norm approximation (Glover 1984).

    The stable part of the all-pass dilation of the balanced model, with the
    feedthrough chosen by Glover's recursive constant approximation of the
    antistable remainder.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous or discrete time (through the bilinear transform);
        unstable poles are kept exactly (module docstring).
    order : int
        Reduced order, ``1 <= order < sys.nstates`` and at least the number
        of unstable poles.

    Returns
    -------
    control.StateSpace
        Reduced model with the same ``dt`` and labels.  For a stable `sys`,
        the Hankel norm of the error is ``sigma_{r+1}`` (optimal) and
        ``sigma_{r+1} <= ||G - G_r||_inf <= sum of the distinct sigma_k, k > r``.

    Raises
    ------
    TypeError, ValueError
        For a bad `sys` or `order` (the message names the argument).

    Examples
    --------
    >>> import control
    >>> from toolbox.mor.metrics import hankel_singular_values
    >>> g = control.ss(control.tf([1, 3], [1, 6, 11, 6]))
    >>> err = g - hankel_norm(g, 1)
    >>> s = hankel_singular_values(g)
    >>> bool(abs(hankel_singular_values(err)[0] - s[1]) < 1e-9 * s[0])
    True
    """
    sys, order = _prepare(sys, order)
    return _reduce_split(sys, order, "hankel_norm", _hankel_stable)


class _ShiftedSolver:
    """Solves ``(s I - A) x = v`` and ``(s I - A)^T y = w`` with one LU per shift."""

    def __init__(self, a: np.ndarray) -> None:
        n = a.shape[0]
        self._sparse = n >= _SPARSE_MIN_N and np.count_nonzero(a) <= _SPARSE_DENSITY * n * n
        self._a = scipy.sparse.csc_matrix(a) if self._sparse else a
        self._eye = scipy.sparse.identity(n, format="csc") if self._sparse else np.eye(n)

    def solve(self, s: complex, v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = s * self._eye - self._a
        if self._sparse:
            lu = scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(k))
            return lu.solve(v), lu.solve(w, trans="T")
        factor = sla.lu_factor(k)
        return sla.lu_solve(factor, v), sla.lu_solve(factor, w, trans=1)


def _initial_shifts(a: np.ndarray, b: np.ndarray, c: np.ndarray, order: int) -> np.ndarray:
    """Mirrored poles ``-l_i`` of the order-`order` balanced truncation (closed under conjugation).

    Fewer than `order` shifts when the numerical minimal order is lower.
    """
    ar = _bt_stable((a, b, c, np.zeros((c.shape[0], b.shape[1]))), order, "C")[0]
    return -np.linalg.eigvals(ar)


def _direction_change(new: np.ndarray, old: np.ndarray) -> float:
    """Largest angle between matching rows (tangential directions), blind to scale and phase."""
    new = new / np.linalg.norm(new, axis=1, keepdims=True)
    old = old / np.linalg.norm(old, axis=1, keepdims=True)
    inner = np.sum(np.conj(old) * new, axis=1, keepdims=True)
    phase = np.where(np.abs(inner) > 0, inner / np.maximum(np.abs(inner), 1e-300), 1.0)
    return float(np.max(np.linalg.norm(new - phase * old, axis=1)))


def _projection_bases(
    solver: _ShiftedSolver, b: np.ndarray, c: np.ndarray,
    shifts: np.ndarray, bdir: np.ndarray, cdir: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Real orthonormal tangential rational Krylov bases ``V``, ``W``."""
    vcols, wcols = [], []
    for s, bd, cd in zip(shifts, bdir, cdir):
        if s.imag < 0.0:
            continue
        if s.imag == 0.0:
            v, w = solver.solve(s.real, b @ bd.real, c.T @ cd.real)
            vcols.append(v)
            wcols.append(w)
        else:
            v, w = solver.solve(s, b @ bd, c.T @ cd)
            vcols += [v.real, v.imag]
            wcols += [w.real, w.imag]
    return np.linalg.qr(np.column_stack(vcols))[0], np.linalg.qr(np.column_stack(wcols))[0]


def irka(
    sys: System, order: int, *, tol: float = 1e-8, maxiter: int = 200, seed: int = 0
) -> control.StateSpace:
    """Iterative rational Krylov algorithm: a locally H2-optimal reduced model.

    Gugercin, Antoulas & Beattie (2008), tangential (MIMO) version with real bases: each
    conjugate shift pair contributes the real and imaginary parts of one solve; the bases are
    orthonormalised (QR). The fixed point meets the H2 optimality conditions
    ``G(-l_i) b_i = G_r(-l_i) b_i``, ``c_i' G(-l_i) = c_i' G_r(-l_i)`` and
    ``c_i' G'(-l_i) b_i = c_i' G_r'(-l_i) b_i`` at the reduced poles ``l_i``.

    The toolbox's own iteration runs first; where it ends unconverged or unstable, pyMOR's
    ``IRKAReductor`` runs from the same start and its model is kept when it is stable and
    converged (or when the own one is unstable). Measured on the MOR suite (``docs/mor.md``,
    "Large and sparse models"): both reach the same H2 errors on every stable system; the own
    one is 3-10x faster on these small dense models and meets the MIMO tangential conditions
    to 1e-6, where pyMOR's shift-only criterion stops with the directions still moving;
    pyMOR's stays stable on the integrator drive at orders 3 and 5, where the own one
    diverges. A large sparse or descriptor model goes to pyMOR directly
    (:func:`reduce_baseline`).

    Initial shifts: the mirrored poles of the balanced truncation of the same order (a good
    start: on the building model it reaches lower H2 errors than mirrored dominant poles at
    orders 6-8); initial tangential directions: standard normal from `seed`. A reduced pole
    that leaves the left half-plane is reflected (shift ``|Re l| - j Im l``) so every shift
    stays in the right half-plane. Shifted solves use sparse LU when ``A`` has at most 5 %
    nonzeros and ``n >= 200``, dense LU otherwise; one factorisation per shift serves both
    bases. The initial balanced truncation is the O(n^3) part (about 2.5 s of CPU time for
    Penzl's 1006-state example, where the 34 iterations take 0.7 s). Unstable poles of `sys`
    are kept exactly (module docstring).

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time model.
    order : int
        Reduced order, ``1 <= order < sys.nstates`` and at least the number
        of unstable poles.
    tol : float, optional
        Stop when the largest relative change of a shift (shifts matched by
        an assignment) and the largest angle between successive tangential
        directions both fall below `tol` (pyMOR's fallback: the relative change of the
        shifts against the last two iterates).
    maxiter : int, optional
        Iteration limit; reaching it warns (``RuntimeWarning``).
    seed : int, optional
        Seed of the initial tangential directions (MIMO only: for SISO they
        are 1).

    Returns
    -------
    control.StateSpace
        Reduced model with the same labels and ``D``.  A ``RuntimeWarning``
        is issued when it did not converge or is not stable.

    Raises
    ------
    TypeError, ValueError
        For a bad `sys`, `order`, `tol` or `maxiter`, and for a discrete-time
        `sys`.

    Examples
    --------
    >>> import control
    >>> from toolbox.mor.metrics import h2_error
    >>> g = control.ss(control.tf([1, 3], [1, 6, 11, 6]))
    >>> gr = irka(g, 1)
    >>> round(h2_error(g, gr), 4), round(h2_error(g, balanced_truncation(g, 1)), 4)
    (0.1096, 0.1111)
    """
    sys, order = _prepare(sys, order)
    if is_discrete(sys):
        raise ValueError(f"sys must be continuous time for irka, got dt={sys.dt}")
    if not (isinstance(tol, numbers.Real) and np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a positive finite number, got {tol!r}")
    if isinstance(maxiter, bool) or not isinstance(maxiter, numbers.Integral) or maxiter < 1:
        raise ValueError(f"maxiter must be an integer >= 1, got {maxiter!r}")
    rng = np.random.default_rng(seed)

    def reduce_stable(part: Realisation, order_s: int, _dico: str) -> Realisation:
        a, b, c, d = part
        if order_s == 0:
            return np.zeros((0, 0)), np.zeros((0, b.shape[1])), np.zeros((c.shape[0], 0)), d
        return (*_irka_stable(a, b, c, order_s, tol, int(maxiter), rng), d)

    return _reduce_split(sys, order, "irka", reduce_stable)


def _irka_stable(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, order: int, tol: float, maxiter: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The toolbox's IRKA; where it ends unstable or unconverged, pyMOR's from the same start
    (kept when stable and converged, or when the toolbox's model is unstable)."""
    state = rng.bit_generator.state
    with warnings.catch_warnings(record=True) as own_msgs:
        warnings.simplefilter("always")
        own = _irka_own(a, b, c, order, tol, maxiter, rng)
    if own_msgs:
        rng.bit_generator.state = state
        with warnings.catch_warnings(record=True) as pymor_msgs:
            warnings.simplefilter("always")
            other = _irka_pymor(a, b, c, order, tol, maxiter, rng)
        own_unstable = any("unstable" in str(w.message) for w in own_msgs)
        other_unstable = any("unstable" in str(w.message) for w in pymor_msgs)
        if not other_unstable and (own_unstable or not pymor_msgs):
            own, own_msgs = other, pymor_msgs
    for w in own_msgs:
        warnings.warn(w.message, w.category, stacklevel=4)
    return own


def _irka_own(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, order: int, tol: float, maxiter: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m, p = b.shape[1], c.shape[0]
    shifts = _initial_shifts(a, b, c, order)
    order = shifts.size
    bdir = np.ones((order, 1)) if m == 1 else rng.standard_normal((order, m))
    cdir = np.ones((order, 1)) if p == 1 else rng.standard_normal((order, p))
    for i, s in enumerate(shifts):  # conjugate shifts carry conjugate directions
        if s.imag < 0.0:
            bdir[i], cdir[i] = bdir[i - 1], cdir[i - 1]
    solver = _ShiftedSolver(a)
    change = np.inf
    for _ in range(maxiter):
        v, w = _projection_bases(solver, b, c, shifts, bdir, cdir)
        wv = w.T @ v
        ar = np.linalg.solve(wv, w.T @ (a @ v))
        br = np.linalg.solve(wv, w.T @ b)
        cr = c @ v
        poles, x = np.linalg.eig(ar)
        new = np.where(poles.real < 0, -poles, np.abs(poles.real) - 1j * poles.imag)
        new_bdir, new_cdir = np.linalg.solve(x, br), (cr @ x).T
        rows, cols = scipy.optimize.linear_sum_assignment(np.abs(new[:, None] - shifts[None, :]))
        change = max(
            float(np.max(np.abs(new[rows] - shifts[cols]) / np.abs(shifts[cols]))),
            _direction_change(new_bdir[rows], bdir[cols]),
            _direction_change(new_cdir[rows], cdir[cols]),
        )
        shifts, bdir, cdir = new, new_bdir, new_cdir
        if change < tol:
            break
    else:
        warnings.warn(
            f"irka did not converge in {maxiter} iterations (last change of shifts and "
            f"directions {change:.2e} > tol={tol:.1e}); returning the last iterate",
            RuntimeWarning, stacklevel=4,
        )
    if np.any(np.linalg.eigvals(ar).real >= 0.0):
        warnings.warn(
            "irka returned an unstable reduced model (a reduced pole has Re >= 0)",
            RuntimeWarning, stacklevel=4,
        )
    return ar, br, cr


def _irka_pymor(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, order: int, tol: float, maxiter: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    shifts = _initial_shifts(a, b, c, order)
    m, p = b.shape[1], c.shape[0]
    bdir = np.ones((shifts.size, 1)) if m == 1 else rng.standard_normal((shifts.size, m))
    cdir = np.ones((shifts.size, 1)) if p == 1 else rng.standard_normal((shifts.size, p))
    for i, s in enumerate(shifts):  # conjugate shifts carry conjugate (here: equal) directions
        if s.imag < 0.0:
            bdir[i], cdir[i] = bdir[i - 1], cdir[i - 1]
    sparse = a.shape[0] >= _SPARSE_MIN_N
    lti = _lti(_sparse_if_sparse(a) if sparse else a, b, c)
    start = {"sigma": shifts, "b": bdir.astype(complex), "c": cdir.astype(complex)}
    with _pymor_quiet():
        rom, msgs = _pymor_irka(lti, start, tol, maxiter)
    for msg in msgs:
        warnings.warn(msg, RuntimeWarning, stacklevel=4)
    red = lti_statespace(rom)
    if np.any(np.linalg.eigvals(red.A).real >= 0.0):
        warnings.warn(
            "irka returned an unstable reduced model (a reduced pole has Re >= 0)",
            RuntimeWarning, stacklevel=4,
        )
    return np.asarray(red.A), np.asarray(red.B), np.asarray(red.C)


# pyMOR: low-rank Gramians for large sparse and descriptor models ------------------------------

#: Above this many states a stable ``StateSpace`` with a sparse ``A`` gets ``bt`` and ``spa``
#: on pyMOR (low-rank ADI Gramians, sparse LU); at or below it slycot's dense routines.
#: Measured (CPU s, BT to order 10, ``docs/mor.md`` section 10): the 1-D heat equation at
#: 250 / 500 / 1000 / 1500 states takes 0.10 / 0.59 / 4.1 / 14.0 s on slycot and 0.12 / 0.15
#: / 0.16 / 0.18 s on pyMOR (crossover about 270 states); on the lightly damped mass-spring
#: chain ADI does not converge in 500 steps, so bt and spa fall back on slycot there.
PYMOR_MIN_N = 500


@dataclass
class BaselineInfo:
    """How a baseline model was computed.

    Attributes
    ----------
    engine : str
        ``"slycot"`` (dense SLICOT routines), ``"pymor"`` (low-rank Gramians or pyMOR's IRKA
        on the sparse or descriptor model) or ``"toolbox"`` (the Hankel-norm construction, and
        the dense :func:`irka` with its pyMOR fallback).
    error_bound : float or None
        A priori H-infinity bound of BT and SPA, ``2 sum_{k>r} sigma_k`` over the stable
        part's Hankel singular values (on pyMOR, over those of the low-rank Gramians: an
        estimate, exact when the ADI iteration converged). None for ``hankel`` and ``irka``.
    hsv : np.ndarray or None
        The Hankel singular values the bound was summed over.
    warnings : list of str
        Messages of the solvers (ADI or IRKA not converged, order above the numerical rank).
    adi_converged : bool or None
        pyMOR's BT and SPA: whether both low-rank ADI iterations reached their tolerance.
    """

    engine: str
    error_bound: float | None = None
    hsv: np.ndarray | None = None
    warnings: list[str] = field(default_factory=list)
    adi_converged: bool | None = None


#: IRKA compares the shifts with this many previous iterates (a 2-cycle counts as converged).
IRKA_NUM_PREV = 2
#: pyMOR's convergence criterion: the relative change of the shifts.
IRKA_CRITERION = "sigma"
#: ADI steps (a complex shift pair counts two) before pyMOR's low-rank solver gives up.
ADI_MAXITER = 500


@contextmanager
def _pymor_quiet():
    """pyMOR's log (INFO progress, WARNING notes) off for the call, restored afterwards;
    convergence is checked from the results instead (:func:`_adi_converged`)."""
    logger = logging.getLogger("pymor")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def _bound(hsv: np.ndarray, order: int) -> float:
    return float(2.0 * np.sum(hsv[order:]))


def _lti(a: Any, b: Any, c: Any, d: Any = None, e: Any = None) -> Any:
    """A pyMOR LTIModel whose Lyapunov equations are solved by low-rank ADI at any size."""
    from pymor.models.iosys import LTIModel
    from pymor.solvers.matrix_equations.adi import ADILyapunovSolver
    from pymor.solvers.matrix_equations.default import MatrixEquationSolvers

    return LTIModel.from_matrices(a, b, c, d, e, matrix_equation_solvers=MatrixEquationSolvers(
        lyapunov_lr=ADILyapunovSolver(adi_maxiter=ADI_MAXITER)))


def _adi_converged(lti: Any) -> list[str]:
    """Messages for Gramian factors whose ADI iteration ran all :data:`ADI_MAXITER` steps."""
    out = []
    for typ, width, name in (("c_lr", lti.dim_input, "controllability"),
                             ("o_lr", lti.dim_output, "observability")):
        if len(lti.gramian(typ)) >= ADI_MAXITER * width:
            out.append(f"the low-rank ADI iteration of the {name} Gramian stopped after "
                       f"{ADI_MAXITER} steps without reaching its tolerance (typical of lightly "
                       "damped models): the Hankel singular values and the error bound are "
                       "estimates, the BT/SPA model may be poor; try irka")
    return out


def _sparse_if_sparse(a: np.ndarray) -> Any:
    return scipy.sparse.csc_array(a) if np.count_nonzero(a) <= _SPARSE_DENSITY * a.size else a


def _with_adi(lti: Any) -> Any:
    mats = lti.to_abcde_matrices()
    return _lti(*mats)


def _pymor_bt(lti: Any, order: int, spa: bool) -> tuple[control.StateSpace, np.ndarray,
                                                      list[str]]:
    """Balanced truncation on low-rank Gramians; SPA as BT to the factors' numerical rank,
    then dense singular perturbation (SLICOT ``AB09ND``) of that balanced model. Above that
    rank the model of the rank's order is returned, with a message (as the dense path does)."""
    from pymor.reductors.bt import BTReductor

    reductor = BTReductor(lti)
    hsv = lti.hsv()
    rank = min(int(np.sum(hsv > hsv[0] * np.finfo(float).eps * lti.order)), lti.order - 1)
    msgs = []
    if order > rank:
        msgs.append(f"{'spa' if spa else 'bt'}: the low-rank Gramians have numerical rank "
                    f"{rank}, below the requested order {order} (the Hankel singular values "
                    f"beyond are under the ADI tolerance); returning a model of order {rank}")
        order = rank
    if not spa:
        return lti_statespace(reductor.reduce(order, projection="bfsr")), hsv, msgs
    balanced = lti_statespace(reductor.reduce(rank, projection="sr"))
    if order == rank:
        return balanced, hsv, msgs
    part = tuple(np.asarray(getattr(balanced, k), float) for k in "ABCD")
    return control.ss(*_spa_stable(part, order, "C")), hsv, msgs


def lti_statespace(lti: Any) -> control.StateSpace:
    """The dense ``control.StateSpace`` of a (reduced) pyMOR model."""
    return large.lti_to_statespace(lti)


def _irka_start(lti: Any, order: int, rng: np.random.Generator) -> dict:
    """Mirrored poles of smallest magnitude (``eigs`` of ``A^-1 E``) as initial shifts, with
    unit (SISO) or seeded standard-normal (MIMO) tangential directions."""
    a, _, _, _, e = lti.to_abcde_matrices()
    n = a.shape[0]
    lu = scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(a))
    e_op = (lambda x: x) if e is None else (lambda x: e @ x)
    op = scipy.sparse.linalg.LinearOperator((n, n), matvec=lambda x: lu.solve(e_op(x)),
                                            dtype=float)
    k = min(order, n - 2)
    mu = scipy.sparse.linalg.eigs(op, k=k, which="LM", return_eigenvectors=False,
                                  v0=rng.standard_normal(n), maxiter=50 * n)
    poles = 1.0 / mu
    if order > k:
        poles = np.concatenate([poles, poles[: order - k].real * 2])
    sigma = np.abs(poles.real) - 1j * poles.imag
    sigma = _conjugate_closed(sigma)
    m, p = lti.dim_input, lti.dim_output
    bdir = np.ones((order, 1)) if m == 1 else rng.standard_normal((order, m))
    cdir = np.ones((order, 1)) if p == 1 else rng.standard_normal((order, p))
    for i in range(1, order):
        if sigma[i].imag != 0 and np.isclose(sigma[i], np.conj(sigma[i - 1])):
            bdir[i], cdir[i] = bdir[i - 1], cdir[i - 1]
    return {"sigma": sigma, "b": bdir.astype(complex), "c": cdir.astype(complex)}


def _conjugate_closed(sigma: np.ndarray) -> np.ndarray:
    """Each complex shift followed by its conjugate; an unpaired last one made real."""
    out: list[complex] = []
    for s in sorted(sigma, key=lambda z: (abs(z), -z.imag)):
        if len(out) == sigma.size:
            break
        if abs(s.imag) <= 1e-12 * abs(s):
            out.append(complex(s.real))
        elif s.imag > 0:
            if len(out) + 2 <= sigma.size:
                out += [s, np.conj(s)]
            else:
                out.append(complex(abs(s)))
    while len(out) < sigma.size:
        out.append(complex(abs(out[-1]) * 2 if out else 1.0))
    return np.array(out[: sigma.size])


def _pymor_irka(lti: Any, start: Any, tol: float, maxiter: int) -> tuple[Any, list[str]]:
    from pymor.reductors.h2 import IRKAReductor

    reductor = IRKAReductor(lti)
    rom = reductor.reduce(start, tol=tol, maxit=maxiter, num_prev=IRKA_NUM_PREV,
                          conv_crit=IRKA_CRITERION)
    msgs = []
    if reductor.conv_crit[-1] >= tol:
        msgs.append(f"irka did not converge in {maxiter} iterations (last relative change of "
                    f"the shifts {reductor.conv_crit[-1]:.2e} > tol={tol:.1e}); returning the "
                    "last iterate")
    return rom, msgs


def reduce_baseline(sys: Any, order: int, method: str, *, tol: float = 1e-8,
                    maxiter: int = 200, seed: int = 0) -> tuple[control.StateSpace, BaselineInfo]:
    """A baseline model with :class:`BaselineInfo` (engine, a priori error bound), choosing
    the engine by size.

    A pyMOR ``LTIModel`` (a large sparse or descriptor model from
    :func:`toolbox.mor.large.as_system`) is reduced by pyMOR: ``bt`` and ``spa`` on low-rank
    ADI Gramians (SPA: BT to the Gramians' numerical rank, then SLICOT's dense singular
    perturbation of that balanced model), ``irka`` by pyMOR's ``IRKAReductor`` started from
    the mirrored poles of smallest magnitude. Such a model must be asymptotically stable
    (the low-rank Gramians assume it). A ``control.StateSpace`` of more than
    :data:`PYMOR_MIN_N` states whose ``A`` has at most 5 % nonzeros and no unstable poles
    gets ``bt`` and ``spa`` on the same pyMOR path (with the dense routines again where ADI
    does not converge, as on lightly damped models); smaller or dense ones, or any with
    unstable poles, the dense slycot routines of :func:`balanced_truncation` and
    :func:`singular_perturbation`; ``irka`` of a ``StateSpace`` is :func:`irka`.

    Parameters
    ----------
    sys : control.StateSpace or pymor.models.iosys.LTIModel
    order : int
        Reduced order.
    method : {"bt", "spa", "hankel", "irka"}
        ``hankel`` is dense only.
    tol, maxiter, seed
        IRKA's options (see :func:`irka`).

    Returns
    -------
    control.StateSpace, BaselineInfo

    Examples
    --------
    >>> import scipy.sparse as sps, numpy as np
    >>> from toolbox.mor.large import as_lti
    >>> n = 400
    >>> a = sps.diags([np.ones(n - 1), -2.0 * np.ones(n), np.ones(n - 1)], [-1, 0, 1]) * n * n
    >>> lti = as_lti((a, np.eye(n, 1) * n, np.eye(1, n, n // 2)))
    >>> red, info = reduce_baseline(lti, 6, "bt")
    >>> red.nstates, info.engine, bool(info.error_bound < 1e-3 * info.hsv[0])
    (6, 'pymor', True)
    """
    if large.is_matrix_input(sys):
        order = check_order(order, sys.order)
        red, info = _pymor_baseline(sys, order, method, tol, int(maxiter), seed)
    else:
        ss, order = _prepare(sys, order)
        a = np.asarray(ss.A, dtype=float)
        big = (ss.nstates > PYMOR_MIN_N and method in ("bt", "spa")
               and not is_discrete(ss) and np.count_nonzero(a) <= _SPARSE_DENSITY * a.size)
        if not big or not np.all(_stable_mask(np.linalg.eigvals(a), False,
                                               float(np.linalg.norm(a, 1)))):
            return _dense_baseline(ss, order, method, tol=tol, maxiter=maxiter, seed=seed)
        lti = _lti(scipy.sparse.csc_array(a), np.asarray(ss.B, float), np.asarray(ss.C, float),
                   np.asarray(ss.D, float))
        red, info = _pymor_baseline(lti, order, method, tol, int(maxiter), seed)
        if not info.adi_converged:  # lightly damped: slycot's routines instead
            return _dense_baseline(ss, order, method)
        red = control.ss(red.A, red.B, red.C, red.D, inputs=ss.input_labels,
                         outputs=ss.output_labels)
    for msg in info.warnings:
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    return red, info


def _pymor_baseline(lti: Any, order: int, method: str, tol: float, maxiter: int, seed: int
                    ) -> tuple[control.StateSpace, BaselineInfo]:
    if method not in ("bt", "spa", "irka"):
        raise ValueError(f"method={method!r} needs a dense model of at most "
                         f"{large.DENSE_MAX} states; for a large sparse or descriptor model "
                         "the allowed methods are 'bt', 'spa' and 'irka'")
    lti = _with_adi(lti)
    with _pymor_quiet():
        if method == "irka":
            rng = np.random.default_rng(seed)
            rom, msgs = _pymor_irka(lti, _irka_start(lti, order, rng), tol, maxiter)
            red, hsv = lti_statespace(rom), None
        else:
            red, hsv, msgs = _pymor_bt(lti, order, spa=method == "spa")
            adi = _adi_converged(lti)
            msgs = adi + msgs
    return red, BaselineInfo(engine="pymor", hsv=hsv, warnings=msgs,
                             error_bound=None if hsv is None else _bound(hsv, red.nstates),
                             adi_converged=None if hsv is None else not adi)


def _dense_baseline(ss: control.StateSpace, order: int, method: str, **irka_options: Any
                    ) -> tuple[control.StateSpace, BaselineInfo]:
    """The slycot path with the stable part's Hankel singular values kept for the bound."""
    if method == "hankel":
        return hankel_norm(ss, order), BaselineInfo(engine="toolbox")
    if method == "irka":
        return irka(ss, order, **irka_options), BaselineInfo(engine="toolbox")
    kept: dict = {}

    def reduce_stable(part: Realisation, order_s: int, dico: str) -> Realisation:
        a, b, c, d = part
        n, m, p = a.shape[0], b.shape[1], c.shape[0]
        if method == "bt":
            nr, ar, br, cr, hsv = slycot.ab09ad(dico, "B", "N", n, m, p, a, b, c, nr=order_s,
                                                tol=0.0)
            out = ar[:nr, :nr], br[:nr], cr[:, :nr], d
        else:
            out, hsv = _spa_stable(part, order_s, dico, with_hsv=True)
        kept.update(hsv=np.asarray(hsv), order=order_s)
        return out

    name = "balanced_truncation" if method == "bt" else "singular_perturbation"
    red = _reduce_split(ss, order, name, reduce_stable)
    hsv = kept.get("hsv", np.zeros(0))
    return red, BaselineInfo(engine="slycot", hsv=hsv,
                             error_bound=_bound(hsv, kept.get("order", order)))
