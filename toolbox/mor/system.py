"""Checking and preparing the linear system that a reduction method is given.

Everything the reduction methods need from the original model is gathered here once:
a validated continuous-time state-space realisation, its poles split into clustering
units (real poles and complex-conjugate pairs) and kept poles (on the imaginary axis),
an optional stabilising state feedback, and the exact step response on the time grid.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg as sla

from toolbox.mor.timedomain import AXIS_TOL, check_time_grid, default_time_grid, step_response
from toolbox.mor.timedomain import is_axis as _is_axis

#: Above this eigenvector condition number the pole-residue form is not used.
MODAL_COND_MAX = 1e10


def as_statespace(sys: object, name: str = "sys") -> control.StateSpace:
    """Return a validated ``control.StateSpace`` for a TransferFunction or StateSpace.

    ``name`` is the argument name used in messages. A transfer function is realised with
    :func:`control.ss` (slycot ``td04ad``, a minimal realisation): polynomial coefficients of
    high-order models carry few correct digits, so pass those as StateSpace. Raises
    ``TypeError`` for other types and ``ValueError`` for NaN/Inf coefficients and improper
    transfer functions.

    Examples
    --------
    >>> import control
    >>> as_statespace(control.tf([1], [1, 2])).nstates
    1
    """
    if isinstance(sys, control.TransferFunction):
        for i in range(sys.noutputs):
            for j in range(sys.ninputs):
                num = np.atleast_1d(sys.num[i][j])
                den = np.atleast_1d(sys.den[i][j])
                if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
                    raise ValueError(f"{name}: transfer function ({i},{j}) has NaN or Inf "
                                     "coefficients; all coefficients must be finite")
                if np.trim_zeros(num, "f").size > np.trim_zeros(den, "f").size:
                    raise ValueError(f"{name}: transfer function ({i},{j}) is improper "
                                     "(numerator degree above denominator degree); only proper "
                                     "systems can be realised in state space")
        ss = control.ss(sys)
    elif isinstance(sys, control.StateSpace):
        ss = sys
        for mat in "ABCD":
            value = np.asarray(getattr(ss, mat))
            if np.iscomplexobj(value) and np.any(value.imag != 0):
                raise ValueError(f"{name}: matrix {mat} is complex; only real systems can be "
                                 "reduced")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name}: matrix {mat} has NaN or Inf entries; "
                                 "all entries must be finite")
    else:
        raise TypeError(f"{name} must be a control.TransferFunction or control.StateSpace, "
                        f"got {type(sys).__name__}")
    return ss


def from_arrays(A: object, B: object, C: object, D: object = None, E: object = None, *,
                name: str = "sys") -> control.StateSpace:
    """A validated dense ``control.StateSpace`` from matrices, descriptor form
    ``E x' = A x + B u`` included.

    Every matrix (a NumPy array or a ``scipy.sparse`` matrix) must be real and finite (complex
    entries are refused, not cast), with consistent shapes. An invertible ``E`` gives the
    equivalent standard system ``(E^-1 A, E^-1 B, C, D)``, which has the same transfer function
    ``C (sE - A)^-1 B + D``. A singular ``E`` (algebraic equations, infinite or impulsive
    modes) is refused: eliminate the algebraic states first so that ``E`` is invertible. The
    checks are :func:`toolbox.mor.large.as_system`'s; that function also keeps large or
    ill-conditioned models sparse and in descriptor form.

    Examples
    --------
    >>> import numpy as np
    >>> ss = from_arrays([[-2.0]], [[2.0]], [[1.0]], E=[[2.0]])   # 2 x' = -2 x + 2 u
    >>> ss.A.tolist(), ss.B.tolist()
    ([[-1.0]], [[1.0]])
    """
    from toolbox.mor import large

    mats = {k: v for k, v in zip("ABCDE", (A, B, C, D, E)) if v is not None}
    return large.as_system(mats, name=name, dense_max=np.inf, e_cond_max=np.inf)


def d2c(sys: control.StateSpace) -> control.StateSpace:
    """Continuous-time model whose zero-order-hold sampling is ``sys``.

    The inverse of ``control.sample_system(..., method="zoh")``, through the matrix
    logarithm of ``[[Ad, Bd], [0, I]]``; refused when ``Ad`` has a pole on the negative
    real axis or at 0 (no real continuous-time model samples to it).

    Examples
    --------
    >>> import control
    >>> g = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> gc = d2c(control.sample_system(g, 0.1))
    >>> round(float(gc.A[0, 0]), 10), gc.dt
    (-1.0, 0)
    """
    sys = as_statespace(sys)
    if not is_discrete(sys) or sys.dt is True:
        raise ValueError(f"sys must be discrete-time with a numeric sampling time, got "
                         f"dt={sys.dt!r}")
    lam = np.linalg.eigvals(sys.A)
    if np.any((np.abs(lam.imag) <= 1e-12) & (lam.real <= 0)):
        raise ValueError("sys has a pole on the negative real axis or at 0: no real "
                         "continuous-time model samples to it (zero-order hold)")
    n, m = sys.B.shape
    M = np.block([[sys.A, sys.B], [np.zeros((m, n)), np.eye(m)]])
    L = np.real(sla.logm(M)) / sys.dt
    return control.ss(L[:n, :n], L[:n, n:], sys.C, sys.D, inputs=sys.input_labels,
                      outputs=sys.output_labels)


def check_order(order: object, n: int) -> int:
    """Validate a reduced order against the full order ``n``; return it as ``int``.

    Examples
    --------
    >>> check_order(3, 8)
    3
    """
    if n < 2:
        raise ValueError(f"sys has {n} state(s): nothing to reduce")
    if isinstance(order, bool) or not isinstance(order, numbers.Integral):
        raise TypeError(f"order must be an integer with 1 <= order < {n}, "
                        f"got {order!r} ({type(order).__name__})")
    order = int(order)
    if not 1 <= order < n:
        raise ValueError(f"order must satisfy 1 <= order < {n} (the system's order), "
                         f"got {order}")
    return order


def is_discrete(sys: control.StateSpace | control.TransferFunction) -> bool:
    """True for a discrete-time system (``dt`` not 0 or None)."""
    return sys.dt not in (0, None)


@dataclass
class PreparedSystem:
    """The original model as the clustering methods see it.

    Attributes
    ----------
    ss : control.StateSpace
        The (possibly stabilised) continuous-time realisation being reduced.
    units : np.ndarray
        One pole per clustering unit: real poles, and complex pairs by their member with
        positive imaginary part.
    kept : np.ndarray
        Poles kept exactly (never clustered): on the imaginary axis or unstable, full list
        with conjugates.
    kept_ss : control.StateSpace or None
        The additive part of the model that carries the kept poles (retained exactly; the
        stable/unstable decomposition of SLICOT's ``AB09MD``).
    t, y : np.ndarray
        Time grid and exact step responses ``(len(t), p, m)`` of ``ss``.
    y_kept : np.ndarray
        Step response of ``kept_ss`` (zeros when nothing is kept).
    stabilizing_gain : np.ndarray or None
        State feedback ``u = -K x + v`` applied first, only when asked for
        (``stabilize_with``).
    """

    ss: control.StateSpace
    units: np.ndarray
    kept: np.ndarray
    kept_ss: control.StateSpace | None
    t: np.ndarray
    y: np.ndarray
    y_kept: np.ndarray
    stabilizing_gain: np.ndarray | None = None
    rest_matrices: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(default=None,
                                                                             repr=False)

    @property
    def n(self) -> int:
        return self.ss.nstates

    @property
    def n_kept(self) -> int:
        return self.kept.size

    def moments(self, count: int) -> np.ndarray:
        """Taylor coefficients of (G - G_kept - D) about s = 0, shape ``(count, p, m)``.

        ``G(s) - D = C (sI - A)^-1 B = -sum_k C A^-(k+1) B s^k``, evaluated with repeated
        LU solves (never through polynomial coefficients).
        """
        A, B, C = self.rest_matrices or (self.ss.A, self.ss.B, self.ss.C)
        lu = sla.lu_factor(A)
        out = np.empty((count, C.shape[0], B.shape[1]))
        x = B
        for k in range(count):
            x = sla.lu_solve(lu, x)
            out[k] = -C @ x
        return out

    def modal(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Poles and residues of (G - G_kept - D): ``G = sum_j R_j / (s - lambda_j)``.

        Returns ``(lambda (n,), R (n, p*m))`` (complex, conjugates included), or ``None``
        when the eigenvector matrix is too ill-conditioned (nearly defective ``A``) for
        residues to be trusted.
        """
        A, B, C = self.rest_matrices or (self.ss.A, self.ss.B, self.ss.C)
        lam, V = np.linalg.eig(A)
        if np.linalg.cond(V) > MODAL_COND_MAX:
            return None
        W = np.linalg.solve(V, B.astype(complex))  # rows: w_j' B
        CV = C @ V
        R = np.einsum("pj,jm->jpm", CV, W).reshape(lam.size, -1)
        return lam, R


def stabilize(ss: control.StateSpace, gain: object = "lqr") -> tuple[control.StateSpace,
                                                                     np.ndarray]:
    """Close ``u = -K x + v`` around an unstable plant; return the loop and ``K``.

    ``gain`` is ``"lqr"`` (Q = I, R = I, python-control's ``lqr``) or a gain matrix
    ``K`` of shape ``(m, n)``.

    Examples
    --------
    >>> import control
    >>> cl, K = stabilize(control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]]))
    >>> bool(cl.poles().real.max() < 0)
    True
    """
    n, m = ss.nstates, ss.ninputs
    if isinstance(gain, str):
        if gain != "lqr":
            raise ValueError(f"stabilize must be 'lqr' or a gain matrix of shape ({m}, {n}), "
                             f"got {gain!r}")
        K, _, _ = control.lqr(ss.A, ss.B, np.eye(n), np.eye(m))
    else:
        K = np.asarray(gain, dtype=float)
        if K.shape != (m, n) or not np.all(np.isfinite(K)):
            raise ValueError(f"stabilize gain must be a finite ({m}, {n}) matrix, "
                             f"got shape {K.shape}")
    K = np.asarray(K)
    cl = control.ss(ss.A - ss.B @ K, ss.B, ss.C - ss.D @ K, ss.D,
                    inputs=ss.input_labels, outputs=ss.output_labels)
    if np.any(np.real(cl.poles()) > 0):
        raise ValueError("stabilize: the given gain leaves the closed loop unstable")
    return cl, K


def kept_mask(poles: np.ndarray) -> np.ndarray:
    """True for poles kept exactly by the clustering methods: unstable or on the imaginary
    axis (within the relative ``AXIS_TOL``).

    Examples
    --------
    >>> kept_mask(np.array([1.0, 0.0, -2.0, 3j])).tolist()
    [True, True, False, True]
    """
    poles = np.asarray(poles, dtype=complex)
    return (np.real(poles) > 0) | _is_axis(poles)


def prepare(sys: control.StateSpace, *, t: object = None, stabilize_with: object = None,
            n_points: int = 2001) -> PreparedSystem:
    """Validate, split off the kept (unstable and imaginary-axis) poles, and simulate.

    By default an unstable plant is decomposed additively, ``G = G_stable + G_kept``
    (ordered Schur form and a Sylvester equation, as SLICOT's ``AB09MD``); ``G_kept`` is
    retained exactly and only ``G_stable`` is clustered, so the reduced model approximates
    the plant itself. With ``stabilize_with`` (``"lqr"`` or a gain ``K``) an unstable plant
    is first closed by ``u = -K x + v`` and the closed loop is reduced instead.

    Examples
    --------
    >>> import control
    >>> p = prepare(control.ss(control.tf([1], [1, 3, 2])))
    >>> sorted(p.units.real.tolist())
    [-2.0, -1.0]
    >>> prepare(control.ss(control.tf([1], [1, 1, -2]))).kept.real.tolist()   # (s-1)(s+2)
    [1.0]
    """
    if is_discrete(sys):
        raise ValueError("sys is discrete-time; pole clustering is defined here for "
                         "continuous-time models. Use method='bt', 'spa' or 'hankel' "
                         "(which reduce discrete models in discrete time), or convert it to "
                         "continuous time first with toolbox.mor.system.d2c (the inverse of "
                         "control.sample_system's zero-order hold)")
    gain = None
    poles = np.linalg.eigvals(sys.A)
    if stabilize_with is not None and np.any((np.real(poles) > 0) & ~_is_axis(poles)):
        sys, gain = stabilize(sys, stabilize_with)
        poles = np.linalg.eigvals(sys.A)
    keep = kept_mask(poles)
    kept = poles[keep]
    rest = poles[~keep]
    if rest.size == 0:
        raise ValueError(f"sys: all {poles.size} poles are unstable or on the imaginary axis, "
                         "and those are kept exactly: nothing is left to reduce "
                         "(stabilize='lqr' reduces the closed loop under LQR state feedback "
                         "instead)")
    units = np.concatenate([np.real(rest[np.imag(rest) == 0]), rest[np.imag(rest) > 0]])
    t = default_time_grid(rest, n_points) if t is None else check_time_grid(t)
    A, B, C, D = (np.asarray(getattr(sys, k), dtype=float) for k in "ABCD")
    if not kept.size:
        y = step_response(A, B, C, D, t)
        return PreparedSystem(ss=sys, units=units, kept=kept, kept_ss=None, t=t, y=y,
                              y_kept=np.zeros_like(y), stabilizing_gain=gain)
    kept_ss, rest_m = _split_kept(A, B, C)
    y_kept = step_response(kept_ss.A, kept_ss.B, kept_ss.C, np.zeros_like(D), t)
    y = step_response(*rest_m, D, t) + y_kept
    return PreparedSystem(ss=sys, units=units, kept=kept, kept_ss=kept_ss, t=t, y=y,
                          y_kept=y_kept, stabilizing_gain=gain, rest_matrices=rest_m)


def _split_kept(A: np.ndarray, B: np.ndarray, C: np.ndarray):
    """Additive split G = G_kept + G_rest by an ordered Schur form and a Sylvester solve."""
    T, Z, sdim = sla.schur(A, output="real", sort=lambda re, im: re >= -AXIS_TOL *
                           max(1.0, np.hypot(re, im)))
    k = sdim
    T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
    X = sla.solve_sylvester(T11, -T22, -T12)  # T11 X - X T22 + T12 = 0
    # With W = [[I, X], [0, I]], W^-1 T W = blkdiag(T11, T22).
    Bt, Ct = Z.T @ B, C @ Z
    B1 = Bt[:k] - X @ Bt[k:]
    B2 = Bt[k:]
    C1 = Ct[:, :k]
    C2 = Ct[:, :k] @ X + Ct[:, k:]
    kept_ss = control.ss(T11, B1, C1, np.zeros((C.shape[0], B.shape[1])))
    return kept_ss, (T22, B2, C2)
