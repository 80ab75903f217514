"""HC-PE at scale: cluster the dominant poles of a large sparse model.

For a model of 10^4 to 10^5 states neither every pole nor the dense step response can be had,
so the clustering methods are given instead (``docs/mor.md``, "Large sparse models"):

* **Dominant poles and residues.** The ``k`` poles nearest ``sigma`` (default the origin: the
  slow, low-frequency poles that carry a step response) by ARPACK in shift-invert mode on one
  sparse LU factorisation of ``A - sigma E`` (:func:`scipy.sparse.linalg.eigs`), right and left
  eigenvectors (the left ones from the transposed solves of the same factors; for symmetric
  ``A`` and ``E`` they are the right ones), and the residues
  ``R_j = (C v_j)(w_j' B) / (w_j' E v_j)``. They are ranked by dominance ``|R_j| / |Re p_j|``.
* **The original's step response** on the clustering grid by sparse implicit time stepping
  (the scheme chosen by :func:`choose_scheme`, its closed-form error on the dominant modes,
  :func:`stepper_error`, subtracted):
  ``x = x_ss + z`` with the steady state ``A x_ss = -B u`` and ``E z' = A z``: Crank-Nicolson
  (its first interval in backward-Euler substeps, Rannacher's start, which damps the stiff
  modes a unit step excites) or, for lightly damped models, the L-stable (3, 4) Pade
  approximant of the matrix exponential in partial fractions; ``t`` is the dense path's grid:
  uniform, 2001 points over five time constants of the slowest dominant pole.
* **Clustering and numerators as for dense models** (:func:`toolbox.mor.hcpe.hcpe` on a
  :class:`LargePrepared` system): the units are the dominant poles, the least-squares and GA
  numerators are fitted to the true response, Pade numerators match the modal sum's moments,
  and pole refinement keeps the true DC gain (from the sparse LU of ``A``). Its BT and SPA
  starts are those of the dominant-pole modal model (dense, ``k`` states).

:class:`DominantInfo` reports how many poles were considered and how much of the response
their modal sum carries.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from toolbox.mor.system import PreparedSystem
from toolbox.mor.timedomain import check_time_grid, default_time_grid

#: Models with more states than this go the dominant-pole way in ``reduce_model``.
LARGE_STATES = 2000
#: Dominant poles considered by default (capped at ``n - 2``).
N_POLES = 60
#: Backward-Euler substeps of the first grid interval before Crank-Nicolson (they damp the
#: stiff modes a unit step excites, by ``(1 + h |p| / START_STEPS)^-START_STEPS``).
START_STEPS = 8
#: Fill-reducing orderings of the sparse LUs: minimum degree on A' + A for symmetric
#: matrices (a third less fill than COLAMD on the five-point Laplacian), COLAMD otherwise (on
#: the first-order form of a second-order model minimum degree on A' + A ignores the pivoting
#: that the zero block forces: 23x the fill, 200x the factorisation time on the 70 x 70 plate).
PERMC_SYMMETRIC, PERMC_GENERAL = "MMD_AT_PLUS_A", "COLAMD"


@dataclass
class SparseSystem:
    """``E x' = A x + B u``, ``y = C x + D u`` with sparse ``A``, ``E`` (``None``: identity).

    Examples
    --------
    >>> import scipy.sparse as sp
    >>> s = as_sparse((sp.diags_array([-1.0, -2.0]), np.ones((2, 1)), np.ones((1, 2))))
    >>> s.n, s.D.tolist()
    (2, [[0.0]])
    """

    A: sp.csc_array
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: sp.csc_array | None = None
    name: str = "sys"
    _lu: object = field(default=None, repr=False)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def symmetric(self) -> bool:
        """``A`` and ``E`` symmetric (then left and right eigenvectors coincide)."""
        def sym(M):
            return M is None or abs(M - M.T).max() <= 1e-14 * abs(M).max()
        return sym(self.A) and sym(self.E)

    def E_times(self, X: np.ndarray) -> np.ndarray:
        return X if self.E is None else self.E @ X

    @property
    def permc(self) -> str:
        """SuperLU's column ordering for this model's matrices (:data:`PERMC_SYMMETRIC`)."""
        return PERMC_SYMMETRIC if self.symmetric else PERMC_GENERAL

    def lu(self):
        """Sparse LU of ``A`` (kept: the steady state, moments and eigensolves reuse it)."""
        if self._lu is None:
            self._lu = spla.splu(self.A, permc_spec=self.permc)
        return self._lu

    def dcgain(self) -> np.ndarray:
        """``G(0) = D - C A^-1 B``, shape ``(p, m)``."""
        return self.D - self.C @ self.lu().solve(self.B)


def as_sparse(sys: object, name: str = "sys") -> SparseSystem:
    """A :class:`SparseSystem` from ``(A, B, C[, D[, E]])``, an object with those attributes
    (:class:`toolbox.models.mor_large.LargeModel`), a pyMOR ``LTIModel`` or a
    ``control.StateSpace``.

    Raises
    ------
    TypeError, ValueError
        For another type, or matrices of inconsistent shapes or with NaN/Inf entries.
    """
    if isinstance(sys, control.StateSpace):
        mats = (sp.csc_array(np.asarray(sys.A, dtype=float)), sys.B, sys.C, sys.D, None)
        name = sys.name or name
    elif isinstance(sys, tuple):
        if not 3 <= len(sys) <= 5:
            raise ValueError(f"{name}: a tuple must be (A, B, C), (A, B, C, D) or "
                             f"(A, B, C, D, E), got {len(sys)} items")
        mats = tuple(sys) + (None,) * (5 - len(sys))
    elif type(sys).__name__ == "LTIModel" and hasattr(sys, "to_matrices"):
        A, B, C, D, E = sys.to_matrices()
        mats = (A, B, C, D, E)
        name = getattr(sys, "name", name) or name
    elif all(hasattr(sys, k) for k in ("A", "B", "C")):
        mats = tuple(getattr(sys, k, None) for k in ("A", "B", "C", "D", "E"))
        name = getattr(sys, "name", name) or name
    else:
        raise TypeError(f"{name} must be a (A, B, C[, D[, E]]) tuple, a pyMOR LTIModel, a "
                        f"control.StateSpace or have A, B, C attributes; got "
                        f"{type(sys).__name__}")
    A, B, C, D, E = mats
    A = sp.csc_array(A, dtype=float)
    n = A.shape[0]
    dense = [np.atleast_2d(np.asarray(M.toarray() if sp.issparse(M) else M, dtype=float))
             for M in (B, C)]
    B, C = dense
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else np.atleast_2d(
        np.asarray(D.toarray() if sp.issparse(D) else D, dtype=float))
    if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n or \
            D.shape != (C.shape[0], B.shape[1]):
        raise ValueError(f"{name}: inconsistent shapes A {A.shape}, B {B.shape}, C {C.shape}, "
                         f"D {D.shape}; need A (n, n), B (n, m), C (p, n), D (p, m)")
    if E is not None:
        E = sp.csc_array(E, dtype=float)
        if E.shape != (n, n):
            raise ValueError(f"{name}: E has shape {E.shape}, need {(n, n)} like A")
        if sp.issparse(E) and (E != sp.eye_array(n)).nnz == 0:
            E = None
    for key, M in (("A", A.data), ("B", B), ("C", C), ("D", D),
                   ("E", None if E is None else E.data)):
        if M is not None and not np.all(np.isfinite(M)):
            raise ValueError(f"{name}: matrix {key} has NaN or Inf entries; all entries must "
                             "be finite")
    return SparseSystem(A=A, B=B, C=C, D=D, E=E, name=str(name))


def dominant_poles(s: SparseSystem, k: int = N_POLES, *, sigma: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` poles nearest ``sigma`` and their residues, most dominant first.

    Returns ``(poles, R)``: one entry per real pole and per complex pair (its member with
    positive imaginary part), ``R`` of shape ``(len(poles), p, m)``; ranked by
    ``|R_j| / |Re p_j|`` (Frobenius norm).

    Examples
    --------
    >>> import scipy.sparse as sp
    >>> s = as_sparse((sp.diags_array(-np.arange(1.0, 11.0)), np.ones((10, 1)),
    ...                np.ones((1, 10))))
    >>> p, R = dominant_poles(s, 3)
    >>> sorted(p.real.round(8).tolist()), np.round(R[:, 0, 0].real, 8).tolist()
    ([-3.0, -2.0, -1.0], [1.0, 1.0, 1.0])
    """
    n = s.n
    k = int(min(k, n - 2))
    if k < 1:
        raise ValueError(f"sys has {n} states: too few for the sparse eigensolver (>= 3)")
    lu = s.lu() if sigma == 0 else spla.splu(
        sp.csc_array(s.A - sigma * (sp.eye_array(n) if s.E is None else s.E)), permc_spec=s.permc)
    ncv = min(n, max(2 * k + 1, 20))

    def eig(trans: str):
        if trans == "N":
            op = spla.LinearOperator((n, n), matvec=lambda x: lu.solve(s.E_times(x)),
                                     dtype=float)
        else:
            Et = None if s.E is None else s.E.T
            op = spla.LinearOperator(
                (n, n), matvec=lambda x: lu.solve(x if Et is None else Et @ x, trans="T"),
                dtype=float)
        nu, V = spla.eigs(op, k=k, which="LM", ncv=ncv, v0=np.ones(n), tol=1e-12)
        return sigma + 1.0 / nu, V

    lam, V = eig("N")
    lw, W = (lam, V) if s.symmetric else eig("T")
    lam, V = _upper(lam, V)
    lw, W = _upper(lw, W)
    poles, res = [], []
    done = np.zeros(lam.size, dtype=bool)
    for j in range(lam.size):
        if done[j]:
            continue
        tol = 1e-7 * max(1.0, abs(lam[j]))
        S = np.flatnonzero(~done & (np.abs(lam - lam[j]) <= tol))
        T = np.flatnonzero(np.abs(lw - lam[j]) <= tol)
        done[S] = True
        if T.size != S.size:
            continue  # the left eigensolve did not converge to the same eigenspace
        VS, WT = V[:, S], W[:, T]
        M = WT.T @ s.E_times(VS)
        try:
            R_j = (s.C @ VS) @ np.linalg.solve(M, WT.T @ s.B)
        except np.linalg.LinAlgError:
            continue
        p = complex(np.mean(lam[S]))
        if abs(p.imag) <= 1e-10 * max(1.0, abs(p)):
            p, R_j = complex(p.real, 0.0), R_j.real
        poles.append(p)
        res.append(R_j)
    poles = np.array(poles, dtype=complex)
    R = np.array(res, dtype=complex).reshape(len(res), *s.D.shape)
    dom = np.linalg.norm(R.reshape(len(R), -1), axis=1) / np.abs(poles.real)
    order = np.argsort(-dom, kind="stable")
    return poles[order], R[order]


def _upper(lam: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real eigenvalues and the upper members of pairs (a pair seen only by its lower member
    is conjugated), with their eigenvectors."""
    tol = 1e-10 * np.maximum(1.0, np.abs(lam))
    keep, out_l, out_v = [], [], []
    for j in range(lam.size):
        if lam[j].imag >= -tol[j]:
            keep.append(j)
        elif not np.any(np.abs(lam - np.conj(lam[j])) <= 1e-7 * max(1.0, abs(lam[j]))):
            out_l.append(np.conj(lam[j]))
            out_v.append(np.conj(V[:, j]))
    lam_u = np.concatenate([lam[keep], np.array(out_l, dtype=complex)])
    V_u = np.column_stack([V[:, keep]] + ([np.array(out_v).T] if out_v else []))
    return lam_u, V_u


def _pade34() -> tuple[np.ndarray, np.ndarray]:
    """Poles ``q`` and residues ``r`` of the (3, 4) Pade approximant of ``exp(z)``,
    ``R(z) = sum_i r_i / (z - q_i)``: order 7, L-stable (``R(-inf) = 0``)."""
    from math import factorial as f

    num = [f(7 - j) * f(3) / (f(7) * f(j) * f(3 - j)) for j in range(4)]
    den = [f(7 - j) * f(4) / (f(7) * f(j) * f(4 - j)) * (-1) ** j for j in range(5)]
    q = np.roots(den[::-1])
    r = np.polyval(num[::-1], q) / np.polyval(np.polyder(den[::-1]), q)
    return q, r


#: Schemes tried, cheapest first: (name, substeps per grid interval, cost in real solves).
SCHEMES = (("cn", 1, 1), ("cn", 2, 2), ("pade34", 1, 6), ("cn", 4, 4), ("pade34", 2, 12),
           ("pade34", 4, 24), ("pade34", 8, 48))
#: The stepper's estimated relative RMS error on the dominant modes must be below this.
STEP_RTOL = 1e-6


def _amplification(scheme: str, sub: int, hp: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Scalar propagation ``z_k / z_0`` of a mode ``exp(p t)`` by a scheme, ``(len(k), .)``."""
    k = k[:, None]
    with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
        if scheme == "cn":
            z = hp / sub
            g = (1 + z / 2) / (1 - z / 2)
            first = (1 - hp / START_STEPS) ** -START_STEPS
            out = np.where(k == 0, 1.0, first * g[None, :] ** (sub * np.maximum(k - 1, 0)))
        else:
            q, r = _pade34()
            z = hp / sub
            g = np.sum(r[:, None] / (z[None, :] - q[:, None]), axis=0) ** sub
            out = g[None, :] ** k
    return out


def stepper_error(poles: np.ndarray, R: np.ndarray, t: np.ndarray, scheme: str,
                  sub: int) -> np.ndarray:
    """The error a scheme makes on the modal sum of ``poles`` (units, residues ``R``),
    ``(len(t), p, m)``: each mode ``(R_j / p_j) exp(p_j t)`` of the step response propagated by
    the scheme's amplification factor instead of ``exp(p_j h)``, minus the exact mode.

    Examples
    --------
    >>> t = np.linspace(0, 5, 11)
    >>> e = stepper_error(np.array([-1.0 + 0j]), np.ones((1, 1, 1)), t, "cn", 1)
    >>> e.shape, bool(np.abs(e).max() < 1e-2)
    ((11, 1, 1), True)
    """
    h = t[1] - t[0]
    w = np.where(poles.imag != 0, 2.0, 1.0)
    c = R.reshape(len(poles), -1) / poles[:, None] * w[:, None]        # (j, q)
    G = _amplification(scheme, sub, h * poles, np.arange(t.size))
    err = np.real(np.einsum("kj,jq->kq", G - np.exp(np.outer(t, poles)), c))
    return err.reshape((t.size,) + R.shape[1:])


def step_error_estimate(poles: np.ndarray, R: np.ndarray, t: np.ndarray, scheme: str,
                        sub: int) -> float:
    """Relative RMS error of a scheme on the modal sum of ``poles`` (units, residues ``R``).

    Each mode ``(R_j / p_j) exp(p_j t)`` of the step response is propagated by the scheme's
    amplification factor instead of ``exp(p_j h)``; the coherent sum of the differences is
    compared with the modal sum's step response.

    Examples
    --------
    >>> t = np.linspace(0, 5, 2001)
    >>> e = step_error_estimate(np.array([-1.0 + 0j]), np.ones((1, 1, 1)), t, "cn", 1)
    >>> bool(e < 1e-5)
    True
    """
    h = t[1] - t[0]
    k = np.arange(t.size)
    w = np.where(poles.imag != 0, 2.0, 1.0)
    c = R.reshape(len(poles), -1) / poles[:, None] * w[:, None]        # (j, q)
    exact = np.exp(np.outer(t, poles))
    G = _amplification(scheme, sub, h * poles, k)
    err = np.real(np.einsum("kj,jq->kq", G - exact, c))
    y = np.real(np.einsum("kj,jq->kq", exact - 1.0, c))
    scale = np.sqrt(np.mean(y ** 2))
    e = np.sqrt(np.mean(err ** 2)) / scale if scale > 0 else np.inf
    return float(e) if np.isfinite(e) else np.inf


def choose_scheme(poles: np.ndarray, R: np.ndarray, t: np.ndarray,
                  rtol: float = STEP_RTOL) -> tuple[str, int, float]:
    """The cheapest of :data:`SCHEMES` whose :func:`step_error_estimate` is below ``rtol``
    (else the most accurate), with its estimate."""
    best = None
    for name, sub, _ in SCHEMES:
        e = step_error_estimate(poles, R, t, name, sub)
        if e <= rtol:
            return name, sub, e
        if best is None or e < best[2]:
            best = (name, sub, e)
    return best


def step_response_sparse(s: SparseSystem, t: np.ndarray, *, scheme: str = "cn",
                         substeps: int = 1) -> np.ndarray:
    """Unit-step responses ``(len(t), p, m)`` by sparse implicit time stepping.

    ``x = x_ss + z``, ``A x_ss = -B``, ``E z' = A z``, ``z(0) = -x_ss``, with ``substeps``
    steps per grid interval ``h = t_1 - t_0``:

    * ``"cn"``: Crank-Nicolson (second order) on one sparse LU of ``E - (h / 2s) A``, the
      first grid interval in :data:`START_STEPS` backward-Euler substeps instead (on the LU of
      ``E - (h / START_STEPS) A``; they damp the stiff modes a step excites, as in
      Rannacher's start);
    * ``"pade34"``: the (3, 4) Pade approximant of ``exp(h E^-1 A / s)`` (order 7,
      L-stable) in partial fractions, ``sum_i r_i (h A / s - q_i E)^-1 E z``: one complex
      sparse LU per conjugate pair of poles (two), for lightly damped oscillatory models.

    Examples
    --------
    >>> import scipy.sparse as sp
    >>> s = as_sparse((sp.diags_array([-1.0, -3.0]), np.ones((2, 1)), np.ones((1, 2))))
    >>> t = np.linspace(0, 5, 2001)
    >>> exact = (1 - np.exp(-t)) + (1 - np.exp(-3 * t)) / 3
    >>> bool(np.max(np.abs(step_response_sparse(s, t)[:, 0, 0] - exact)) < 5e-6)
    True
    >>> y = step_response_sparse(s, t, scheme="pade34")[:, 0, 0]
    >>> bool(np.max(np.abs(y - exact)) < 1e-10)
    True
    """
    t = check_time_grid(t)
    if scheme not in ("cn", "pade34"):
        raise ValueError(f"scheme must be 'cn' or 'pade34', got {scheme!r}")
    h = (t[1] - t[0]) / substeps
    n = s.n
    Eh = sp.eye_array(n, format="csc") if s.E is None else s.E
    x_ss = -s.lu().solve(s.B)
    z = -x_ss
    y = np.empty((t.size,) + s.D.shape)
    y0 = s.C @ x_ss + s.D
    y[0] = s.C @ z + y0
    if scheme == "cn":
        lu = spla.splu(sp.csc_array(Eh - (h / 2) * s.A), permc_spec=s.permc)
        rhs_op = Eh + (h / 2) * s.A

        def step(z):
            return lu.solve(rhs_op @ z)
        if t.size > 1:
            hs = (t[1] - t[0]) / START_STEPS
            start = spla.splu(sp.csc_array(Eh - hs * s.A), permc_spec=s.permc)
            for _ in range(START_STEPS):
                z = start.solve(s.E_times(z))
            y[1] = s.C @ z + y0
        k = 2
    else:
        q, r = _pade34()
        terms = []
        for qi, ri in zip(q, r):
            if qi.imag < -1e-12:
                continue
            lu_i = spla.splu(sp.csc_array(h * s.A - qi * Eh, dtype=complex), permc_spec=s.permc)
            terms.append((lu_i, ri, 2.0 if qi.imag > 1e-12 else 1.0))

        def step(z):
            Ez = s.E_times(z).astype(complex)
            return sum(w * (ri * lu_i.solve(Ez)).real for lu_i, ri, w in terms)
        k = 1
    while k < t.size:
        for _ in range(substeps):
            z = step(z)
        y[k] = s.C @ z + y0
        k += 1
    return y


def modal_model(poles: np.ndarray, R: np.ndarray, D: np.ndarray) -> control.StateSpace:
    """Real block-diagonal realisation of ``D + sum_j R_j / (s - p_j)`` (+ conjugates).

    ``R`` of shape ``(len(poles), p, m)``; each residue is split ``R = c b`` by its SVD, so
    a pole takes ``rank(R_j)`` copies of its real (1x1) or pair (2x2) block.

    Examples
    --------
    >>> g = modal_model(np.array([-1.0 + 0j, -1 + 2j]), np.array([[[2.0]], [[1 - 1j]]]),
    ...                 np.zeros((1, 1)))
    >>> g.nstates, round(float(control.dcgain(g)), 10)
    (3, 3.2)
    """
    blocks_A, blocks_B, blocks_C = [], [], []
    for p, Rj in zip(poles, R):
        U, sv, Vh = np.linalg.svd(Rj)
        for r in range(int(np.sum(sv > 1e-14 * max(sv.max(), 1e-300)))):
            c, b = U[:, r] * sv[r], Vh[r]
            if p.imag == 0:
                blocks_A.append(np.array([[p.real]]))
                blocks_B.append(b.real[None, :])
                blocks_C.append(c.real[:, None])
            else:
                # c b / (s - p) + conj: states (Re z, Im z) of z' = p z + b u, y = 2 Re(c z)
                blocks_A.append(np.array([[p.real, -p.imag], [p.imag, p.real]]))
                blocks_B.append(np.vstack([b.real, b.imag]))
                blocks_C.append(np.column_stack([2 * c.real, -2 * c.imag]))
    from scipy.linalg import block_diag

    A = block_diag(*blocks_A) if blocks_A else np.zeros((0, 0))
    B = np.vstack(blocks_B) if blocks_B else np.zeros((0, D.shape[1]))
    C = np.hstack(blocks_C) if blocks_C else np.zeros((D.shape[0], 0))
    return control.ss(A, B, C, D)


@dataclass
class DominantInfo:
    """What the dominant-pole path found and did.

    Attributes
    ----------
    n_states : int
        States of the original.
    poles_considered : int
        Dominant poles (real ones and complex pairs, pairs once) given to the clustering.
    step_share : float
        ``1 - ||y - y_dom||^2 / ||y||^2`` on the grid: how much of the original's step
        response the modal sum of the dominant poles carries (1: all of it).
    dc_share : float
        ``G_dom(0) / G(0)`` (largest relative deviation over channels, reported as the ratio
        ``1 - max |G_dom(0) - G(0)| / max |G(0)|``).
    slowest : complex
        The slowest dominant pole (it sets the grid).
    seconds : dict
        Wall seconds of the eigensolve, the time stepping and everything.
    stepper : str
        How the original's step response was computed: the scheme of
        :func:`step_response_sparse` and its substeps per grid interval.
    stepper_error : float
        :func:`step_error_estimate` of that scheme on the dominant modes (an upper estimate:
        that part of the error is then removed, :func:`stepper_error`).
    """

    n_states: int
    poles_considered: int
    step_share: float
    dc_share: float
    slowest: complex
    seconds: dict = field(default_factory=dict)
    stepper: str = ""
    stepper_error: float = float("nan")


@dataclass
class LargePrepared(PreparedSystem):
    """A :class:`~toolbox.mor.system.PreparedSystem` for a large sparse model.

    ``ss`` is the dense modal model of the dominant poles (BT and SPA starts of the
    refinement), ``y`` the original's step response by sparse time stepping; the moments
    (DC gain) are the original's, from its sparse LU.
    """

    sparse: SparseSystem | None = field(default=None, repr=False)
    dominant: DominantInfo | None = None
    _modal: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        return self.sparse.n

    def moments(self, count: int) -> np.ndarray:
        """Taylor coefficients of ``G - D`` about 0: ``-C A^-1 (E A^-1)^k B``."""
        s = self.sparse
        out = np.empty((count,) + s.D.shape)
        x = s.B
        for k in range(count):
            x = s.lu().solve(x)
            out[k] = -s.C @ x
            x = s.E_times(x)
        return out

    def modal(self) -> tuple[np.ndarray, np.ndarray]:
        """Dominant poles (conjugates included) and residues, ``(lambda, R (., p*m))``."""
        return self._modal


def prepare_large(sys: object, *, t: object = None, n_poles: int = N_POLES,
                  sigma: float = 0.0, n_points: int = 2001) -> LargePrepared:
    """Dominant poles, the sparse step response and the modal model of a large model.

    Parameters
    ----------
    sys : see :func:`as_sparse`
        Asymptotically stable model (sparse ``A``, optional ``E``).
    t : array_like, optional
        Uniform grid from 0; default ``n_points`` points over five time constants of the
        slowest dominant pole (the dense path's rule).
    n_poles : int
        Poles to compute (nearest ``sigma``); pairs count twice.
    sigma : float
        Shift of the eigensolver.

    Examples
    --------
    >>> from toolbox.models import mor_large
    >>> prep = prepare_large(mor_large.heat_plate(12, 12), n_poles=20)
    >>> prep.n, prep.dominant.poles_considered, bool(prep.dominant.step_share > 0.99)
    (144, 12, True)
    """
    start = time.perf_counter()
    s = as_sparse(sys)
    poles, R = dominant_poles(s, n_poles, sigma=sigma)
    if np.any(poles.real >= 0):
        raise ValueError("sys has a dominant pole with Re >= 0; the dominant-pole path is for "
                         "asymptotically stable large models")
    t_eig = time.perf_counter() - start
    t = default_time_grid(poles, n_points) if t is None else check_time_grid(t)
    scheme, sub, est = choose_scheme(poles, R, t)
    # the scheme's error on the dominant modes is known in closed form: removed
    y = step_response_sparse(s, t, scheme=scheme, substeps=sub) \
        - stepper_error(poles, R, t, scheme, sub)
    t_step = time.perf_counter() - start - t_eig
    q = s.D.size
    units = np.concatenate([poles[poles.imag == 0], poles[poles.imag > 0]])
    R_units = np.concatenate([R[poles.imag == 0], R[poles.imag > 0]])
    dom = modal_model(units, R_units, s.D)
    pair = units.imag != 0
    lam = np.concatenate([units, np.conj(units[pair])])
    Rl = np.concatenate([R_units, np.conj(R_units[pair])]).reshape(lam.size, q)
    from toolbox.mor.timedomain import step_response

    y_dom = step_response(*(np.asarray(getattr(dom, k), dtype=float) for k in "ABCD"), t)
    share = 1.0 - float(np.sum((y - y_dom) ** 2) / max(np.sum(y ** 2), 1e-300))
    g0 = s.dcgain()
    g0_dom = s.D - np.einsum("jpm,j->pm", R_units, 1.0 / units).real \
        - np.einsum("jpm,j->pm", np.conj(R_units[pair]), 1.0 / np.conj(units[pair])).real
    dc_share = 1.0 - float(np.max(np.abs(g0_dom - g0)) / max(np.max(np.abs(g0)), 1e-300))
    info = DominantInfo(n_states=s.n, poles_considered=int(units.size), step_share=share,
                        dc_share=dc_share,
                        slowest=complex(units[np.argmin(-units.real)]),
                        seconds={"eigs": t_eig, "step": t_step,
                                 "total": time.perf_counter() - start},
                        stepper=f"{scheme} x{sub}, dominant-mode error removed",
                        stepper_error=est)
    return LargePrepared(ss=dom, units=units, kept=np.zeros(0, dtype=complex), kept_ss=None,
                         t=t, y=y, y_kept=np.zeros_like(y), sparse=s, dominant=info,
                         _modal=(lam, Rl))
