"""Time-domain responses and errors on a uniform grid: step and impulse MSE, ISE.

Responses are exact at the samples: a unit step is constant between samples, so the
zero-order-hold discretisation reproduces it exactly, and an impulse response is
``C exp(A t_k) B``. Errors are averaged over grid points and over all input-output channels.
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg as sla

#: Poles with |Re p| <= AXIS_TOL * max(1, |p|) count as on the imaginary axis.
AXIS_TOL = 1e-9


def is_axis(p: np.ndarray) -> np.ndarray:
    """Mask of poles on the imaginary axis (within ``AXIS_TOL``)."""
    return np.abs(np.real(p)) <= AXIS_TOL * np.maximum(1.0, np.abs(p))


def default_time_grid(poles: np.ndarray, n_points: int = 2001) -> np.ndarray:
    """Uniform grid from 0 to five time constants of the slowest decaying pole.

    Poles on the imaginary axis are ignored; without a decaying pole the horizon is 10 s.

    Examples
    --------
    >>> float(default_time_grid(np.array([-1.0, -4.0]), 11)[-1])
    5.0
    """
    decay = -np.real(poles)
    decay = decay[(decay > 0) & ~is_axis(poles)]
    horizon = 5.0 / decay.min() if decay.size else 10.0
    return np.linspace(0.0, horizon, n_points)


def check_time_grid(t: object) -> np.ndarray:
    """Validate a step-response grid: finite, uniform, starting at 0, at least 2 points."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)):
        raise ValueError("t must be a finite 1-D array of at least 2 time points")
    h = t[1] - t[0]
    if t[0] != 0.0 or h <= 0 or not np.allclose(np.diff(t), h, rtol=1e-9, atol=0):
        raise ValueError("t must be uniformly spaced, increasing and start at 0 "
                         "(e.g. numpy.linspace(0, 20, 2001))")
    return t


def step_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                  t: np.ndarray) -> np.ndarray:
    """Exact unit-step responses of every channel on a uniform grid, ``(len(t), p, m)``.

    For a well-conditioned eigenbasis the modal closed form
    ``y(t) = D + C V diag((exp(lambda t) - 1) / lambda) V^-1 B`` is evaluated at once;
    otherwise (nearly defective ``A``) the zero-order-hold recursion is used, which is exact
    for a step because the input is constant between samples.

    Examples
    --------
    >>> y = step_response(np.array([[-1.0]]), np.ones((1, 1)), np.ones((1, 1)),
    ...                   np.zeros((1, 1)), np.linspace(0, 1, 3))
    >>> np.allclose(y[:, 0, 0], 1 - np.exp(-np.linspace(0, 1, 3)))
    True
    """
    lam, V = np.linalg.eig(A)
    try:
        Vinv = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        Vinv = None
    # 1-norm condition number from the inverse that is needed anyway (an SVD costs ~5x more)
    if Vinv is not None and np.linalg.norm(V, 1) * np.linalg.norm(Vinv, 1) < 1e8:
        W = Vinv @ B.astype(complex)
        CV = C @ V
        lt = np.outer(t, lam)
        with np.errstate(divide="ignore", invalid="ignore"):
            phi = np.where(lam == 0, t[:, None], np.expm1(lt) / np.where(lam == 0, 1, lam))
        y = np.einsum("pn,kn,nm->kpm", CV, phi, W, optimize=True)
        return y.real + D[None, :, :]
    n, m = B.shape
    h = t[1] - t[0]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A * h
    aug[:n, n:] = B * h
    E = sla.expm(aug)
    Phi, Gam = E[:n, :n], E[:n, n:]
    X = np.zeros((t.size, n, m))
    x = np.zeros((n, m))
    for k in range(1, t.size):
        x = Phi @ x + Gam
        X[k] = x
    return np.einsum("pn,knm->kpm", C, X) + D[None, :, :]


def impulse_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Exact impulse responses ``C exp(A t_k) B`` (feedthrough impulse left out),
    shape ``(len(t), p, m)``.

    Examples
    --------
    >>> y = impulse_response(np.array([[-2.0]]), np.ones((1, 1)), np.ones((1, 1)),
    ...                      np.array([0.0, 1.0]))
    >>> np.allclose(y[:, 0, 0], np.exp(-2 * np.array([0.0, 1.0])))
    True
    """
    Phi = sla.expm(A * (t[1] - t[0]))
    X = np.empty((t.size,) + B.shape)
    X[0] = B
    for k in range(1, t.size):
        X[k] = Phi @ X[k - 1]
    return np.einsum("pn,knm->kpm", C, X)


def _matrices(sys: control.StateSpace | control.TransferFunction):
    ss = control.ss(sys) if isinstance(sys, control.TransferFunction) else sys
    if ss.dt not in (0, None):
        raise ValueError("time-domain errors here are for continuous-time systems; "
                         f"got dt={ss.dt}")
    return tuple(np.asarray(getattr(ss, k), dtype=float) for k in "ABCD")


def _grid(sys, t):
    if t is None:
        A = _matrices(sys)[0]
        return default_time_grid(np.linalg.eigvals(A))
    return check_time_grid(t)


def _check_shapes(sys, sysr) -> None:
    if (sys.noutputs, sys.ninputs) != (sysr.noutputs, sysr.ninputs):
        raise ValueError(f"sysr has {sysr.noutputs} outputs and {sysr.ninputs} inputs; it must "
                         f"match sys ({sys.noutputs} outputs, {sys.ninputs} inputs)")


def step_mse(sys, sysr, t: object = None) -> float:
    """Mean squared difference of the unit-step responses, over the grid and all channels.

    ``t`` defaults to 2001 points over five time constants of ``sys``'s slowest pole.

    Examples
    --------
    >>> g = control.tf([1], [1, 1]); gr = control.tf([1.1], [1, 1])
    >>> t = np.linspace(0, 10, 2001)
    >>> bool(abs(step_mse(g, gr, t) - 0.01 * np.mean((1 - np.exp(-t)) ** 2)) < 1e-12)
    True
    """
    _check_shapes(sys, sysr)
    t = _grid(sys, t)
    return float(np.mean((step_response(*_matrices(sys), t)
                          - step_response(*_matrices(sysr), t)) ** 2))


def step_ise(sys, sysr, t: object = None) -> float:
    """Integral of the squared step-response error (trapezoid rule), summed over channels."""
    _check_shapes(sys, sysr)
    t = _grid(sys, t)
    e2 = (step_response(*_matrices(sys), t) - step_response(*_matrices(sysr), t)) ** 2
    return float(np.sum(np.trapezoid(e2, t, axis=0)))


def impulse_mse(sys, sysr, t: object = None) -> float:
    """Mean squared difference of the impulse responses, over the grid and all channels."""
    _check_shapes(sys, sysr)
    t = _grid(sys, t)
    A, B, C, _ = _matrices(sys)
    Ar, Br, Cr, _ = _matrices(sysr)
    return float(np.mean((impulse_response(A, B, C, t) - impulse_response(Ar, Br, Cr, t)) ** 2))
