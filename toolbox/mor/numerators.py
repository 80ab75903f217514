"""Numerators for a fixed reduced denominator: Pade (time moments), least squares, and GA.

All three work on the real modal parameters ``theta`` of :mod:`toolbox.mor.modal` (one
parameter per reduced state and channel), which is a linear, well-scaled change of variables
from the numerator's polynomial coefficients. The fitting target is the original step
response minus the part carried by kept imaginary-axis poles.

* ``pade``: match the first ``r`` Taylor coefficients (time moments) of the original about
  s = 0; the original's feedthrough is kept, so the steady-state gain is kept.
* ``ls``: the exact minimiser of the step-response MSE on the grid. The step response is
  linear in ``theta``, so this is linear least squares with a unique global answer
  (optionally with the feedthrough as one more free parameter).
* ``ga``: scipy's differential evolution (an evolutionary algorithm) minimising the same
  MSE, with a random or a semi-random initial population (seeded around the Pade solution,
  as in the HC-PE paper's mode 2). It can at best approach ``ls``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import differential_evolution

NUMERATORS = ("pade", "ga", "ls")
GA_INITS = ("random", "semi-random")


@dataclass
class FitTarget:
    """What a numerator is fitted to, flattened over channels.

    ``y`` is the original step response minus the kept part, shape ``(N, q)`` with
    ``q = p * m`` channels (output-major); ``d`` the original feedthrough ``(q,)``.
    """

    y: np.ndarray
    d: np.ndarray

    def mse(self, Phi: np.ndarray, theta: np.ndarray, d: np.ndarray) -> float:
        """Step-response MSE averaged over grid points and channels."""
        res = self.y - Phi @ theta - d[None, :]
        return float(np.mean(res * res))


def theta_from_residues(units: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Modal parameters from residues: a real pole's residue, or ``(2 Re, -2 Im)`` of a
    pair's upper residue (the output row of the state pair ``(Re z, Im z)``).

    Examples
    --------
    >>> theta_from_residues(np.array([-1.0, -1 + 2j]), np.array([[3.0], [1 - 1j]])).ravel()
    array([3., 2., 2.])
    """
    pair = np.imag(units) != 0
    start = np.concatenate([[0], np.cumsum(1 + pair)[:-1]])
    theta = np.empty((int(np.sum(1 + pair)),) + rho.shape[1:])
    theta[start[~pair]] = rho[~pair].real
    theta[start[pair]] = 2 * rho[pair].real
    theta[start[pair] + 1] = -2 * rho[pair].imag
    return theta


def pade(taylor_scaled: np.ndarray, moments_scaled: np.ndarray) -> np.ndarray:
    """Moment-matching parameters from the Taylor (moment) equations.

    Solves ``taylor_scaled @ theta = moments_scaled``: row ``k`` holds the coefficient of
    ``s^k`` of each basis column's transfer function and of ``G - G_kept - D``, both scaled
    by ``s0**(k+1)``. Columns are equilibrated first. This is the fallback for repeated or
    nearly defective poles; :func:`pade_residues` is the accurate route.

    Examples
    --------
    >>> float(pade(np.array([[-1.0]]), np.array([[-2.0]]))[0, 0])   # 2/(s+1): G(0) = 2
    2.0
    """
    r = taylor_scaled.shape[1]
    if not (np.all(np.isfinite(moments_scaled[:r])) and np.all(np.isfinite(taylor_scaled[:r]))):
        return np.full((r,) + moments_scaled.shape[1:], np.nan)  # no finite moment equations
    T = taylor_scaled[:r]
    scale = np.linalg.norm(T, axis=0)
    scale[scale == 0] = 1.0
    return _solve_square(T / scale, moments_scaled[:r]) / scale[:, None]


def pade_residues(units: np.ndarray, lam: np.ndarray, R: np.ndarray) -> np.ndarray | None:
    """Residues of the moment-matching reduced model, in closed form.

    For a denominator with roots ``p_1..p_r`` (all of them, conjugates included) and an
    original ``G = sum_j R_j / (s - lambda_j)``, the numerator that matches the first ``r``
    time moments gives the residues

        rho_i = sum_j R_j (p_i / lambda_j)^r prod_{k != i} (lambda_j - p_k) / (p_i - p_k),

    which follows from ``N = [D_r G] mod s^r`` evaluated at the roots of ``D_r``. Every term is
    a product of ratios, so no digits are lost to polynomial coefficients or to the
    ill-conditioned Vandermonde system of the moment equations; a pole the reduction left
    untouched (``p_m == lambda_j``) takes exactly its original residue, and only the
    original poles inside merged clusters need the product. Returns the residues at ``units`` (shape ``(len(units), q)``), or
    ``None`` when two reduced poles coincide (the formula needs distinct poles) or a product
    overflows.

    Examples
    --------
    >>> lam = np.array([-1.0, -2.0]); R = np.array([[1.0], [1.0]])  # 1/(s+1) + 1/(s+2)
    >>> rho = pade_residues(np.array([-1.5]), lam, R)               # one pole at -1.5
    >>> round(float(rho[0, 0].real), 12)                              # keeps G(0) = 1.5
    2.25
    """
    units = np.asarray(units, dtype=complex)
    lam = np.asarray(lam, dtype=complex)
    k = units.size
    P = np.concatenate([units, np.conj(units[units.imag != 0])])
    r = P.size
    s0 = np.exp(np.mean(np.log(np.abs(P))))  # factors scaled by s0: the ratios are unchanged
    dP = (P[:k, None] - P[None, :]) / s0
    dP[np.arange(k), np.arange(k)] = 1.0
    if np.any(dP == 0):
        return None
    with np.errstate(over="ignore", under="ignore"):
        Dp = dP.prod(axis=1)                                  # prod_{k!=i} (p_i - p_k)
    eq = lam[:, None] == P[None, :]
    hit = eq.any(axis=1)
    rho = np.zeros((k,) + R.shape[1:], dtype=complex)
    rows = np.flatnonzero(hit)
    at = eq[rows].argmax(axis=1)
    own = at < k
    np.add.at(rho, at[own], R[rows[own]])
    free = ~hit
    if free.any():
        L = lam[free]
        dL = (L[:, None] - P[None, :]) / s0                    # (n_f, r)
        with np.errstate(over="ignore", invalid="ignore", under="ignore", divide="ignore"):
            num = dL.prod(axis=1)[:, None] / dL[:, :k]          # prod_{k!=i} (lambda - p_k)
            terms = num / Dp[None, :] * (P[None, :k] / L[:, None]) ** r
        if not (np.all(np.isfinite(terms)) and np.all(np.isfinite(Dp)) and np.all(Dp != 0)):
            # wide pole spreads: the same terms in logs
            with np.errstate(divide="ignore", over="ignore", under="ignore"):
                logs = np.log(dL)
                expo = logs.sum(axis=1)[:, None] - logs[:, :k] \
                    - np.log(dP).sum(axis=1)[None, :] \
                    + r * (np.log(P[None, :k]) - np.log(L[:, None]))
                terms = np.exp(expo)
            if not np.all(np.isfinite(terms)):
                return None
        rho += terms.T @ R[free]
    return rho


def _solve_square(M: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve ``M x = rhs``; the minimum-norm least-squares answer if ``M`` is singular.

    Moment matching with many poles is intrinsically ill-conditioned (a confluent
    Vandermonde system); the answer is used as computed and judged by its true step MSE.
    """
    try:
        return np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        return sla.lstsq(M, rhs)[0]


def least_squares(Phi: np.ndarray, target: FitTarget, *, feedthrough: bool = False
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Exact least-squares step-MSE numerator for the given basis.

    With ``feedthrough=True`` the direct term is fitted as well (a proper numerator of
    degree r); otherwise it is the original's.

    Examples
    --------
    >>> t = np.linspace(0, 10, 101)
    >>> Phi = np.expm1(-t)[:, None] / -1.0
    >>> tgt = FitTarget(y=3 * Phi, d=np.zeros(1))
    >>> th, d = least_squares(Phi, tgt)
    >>> round(float(th[0, 0]), 12)
    3.0
    """
    if feedthrough:
        M = np.column_stack([Phi, np.ones(Phi.shape[0])])
        sol = _lstsq(M, target.y)
        return sol[:-1], sol[-1]
    return _lstsq(Phi, target.y - target.d[None, :]), target.d.copy()


def _lstsq(M: np.ndarray, Y: np.ndarray) -> np.ndarray:
    scale = np.linalg.norm(M, axis=0)
    scale[scale == 0] = 1.0
    sol = sla.lstsq(M / scale, Y, lapack_driver="gelsy", check_finite=False)[0]
    return sol / scale[:, None]


@dataclass
class GAResult:
    """Outcome of a GA numerator search: parameters, MSE, and best MSE per generation."""

    theta: np.ndarray
    d: np.ndarray
    mse: float
    history: np.ndarray
    generations: int


def genetic(Phi: np.ndarray, target: FitTarget, theta_start: np.ndarray, *,
            init: str = "semi-random", seed: int = 0, popsize: int = 20,
            maxiter: int = 400, width: float = 2.0) -> GAResult:
    """Evolutionary search (scipy differential evolution) for the step-MSE numerator.

    The search box is ``theta_start +/- width * s`` per parameter, ``s`` the magnitude of
    the start value (at least 5% of the largest). ``init="random"`` draws the initial
    population uniformly in the box (Latin hypercube); ``"semi-random"`` draws it from a
    normal distribution around ``theta_start`` (spread 10% of the box) with the start
    itself as one member. No gradient polishing, so the result is the GA's own.

    Examples
    --------
    >>> t = np.linspace(0, 10, 101)
    >>> Phi = np.expm1(-t)[:, None] / -1.0
    >>> tgt = FitTarget(y=3 * Phi, d=np.zeros(1))
    >>> res = genetic(Phi, tgt, np.array([[2.5]]), seed=1, maxiter=60)
    >>> abs(float(res.theta[0, 0]) - 3.0) < 1e-3
    True
    """
    if init not in GA_INITS:
        raise ValueError(f"ga_init must be one of {GA_INITS}, got {init!r}")
    shape = theta_start.shape
    x0 = theta_start.ravel()
    s = np.maximum(np.abs(x0), 0.05 * max(np.abs(x0).max(), 1e-300))
    lo, hi = x0 - width * s, x0 + width * s
    rng = np.random.default_rng(seed)
    npop = popsize * x0.size
    if init == "random":
        population = "latinhypercube"
    else:
        population = np.clip(x0 + rng.normal(0.0, 0.1 * width * s, size=(npop, x0.size)),
                             lo, hi)
        population[0] = x0
    d = target.d

    N, q = target.y.shape
    y0 = (target.y - d[None, :])[:, :, None]

    def cost(x: np.ndarray) -> np.ndarray:
        X = x.reshape(shape[0], -1)                    # (r, q * S)
        res = y0 - (Phi @ X).reshape(N, q, -1)
        return np.mean(res * res, axis=(0, 1))

    history: list[float] = []

    def record(intermediate_result) -> None:
        history.append(float(intermediate_result.fun))

    out = differential_evolution(cost, list(zip(lo, hi)), popsize=popsize, maxiter=maxiter,
                                 tol=0.0, atol=0.0, init=population, seed=rng, polish=False,
                                 vectorized=True, updating="deferred", callback=record)
    theta = out.x.reshape(shape)
    return GAResult(theta=theta, d=d.copy(), mse=float(out.fun), history=np.array(history),
                    generations=int(out.nit))
