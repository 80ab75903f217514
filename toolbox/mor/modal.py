"""Reduced models in real modal form: a fixed set of poles, a numerator linear in parameters.

A reduced model with poles ``p_1..p_r`` is realised block-diagonally: a real pole is the
scalar state ``z' = p z + u``; a complex pair ``a +/- jb`` is the complex state
``z' = p z + u`` written as the real pair ``(Re z, Im z)``; a pole repeated ``k`` times is a
Jordan chain ``z_1' = p z_1 + u, z_j' = p z_j + z_(j-1)``. The states' unit-step responses
form the basis ``Phi`` (one column per real parameter), so a numerator is the output row
``theta`` and the step response is ``Phi @ theta``: linear in the numerator. Nothing goes
through polynomial coefficients, which is what keeps a 48-state model in floating point.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb, factorial

import control
import numpy as np

#: Two poles closer than this (relative) are treated as one repeated pole.
REPEAT_RTOL = 1e-10


def unit_columns(p: complex, t: np.ndarray) -> np.ndarray:
    """Step-response basis columns of one unit: ``(len(t), 1)`` for a real pole, 2 for a pair.

    Examples
    --------
    >>> unit_columns(-1.0, np.array([0.0, np.log(2)])).ravel()
    array([0. , 0.5])
    """
    if np.imag(p) == 0:
        p = float(np.real(p))
        col = t.copy() if p == 0 else np.expm1(p * t) / p
        return col[:, None]
    phi = np.expm1(p * t) / p
    return np.column_stack([phi.real, phi.imag])


def _chain_columns(p: complex, mult: int, t: np.ndarray) -> list[np.ndarray]:
    """Step responses of 1/(s-p)^j, j = 1..mult (complex), by integration by parts."""
    cols = []
    if p == 0:
        return [t ** j / factorial(j) for j in range(1, mult + 1)]
    ept = np.exp(p * t)
    prev = np.expm1(p * t) / p
    cols.append(prev)
    for j in range(2, mult + 1):
        prev = (t ** (j - 1) / factorial(j - 1) * ept - prev) / p
        cols.append(prev)
    return cols


@dataclass(frozen=True)
class PoleSet:
    """Poles of a reduced model (units: reals, and pairs by their upper member).

    ``groups`` lists ``(pole, multiplicity)``; ``n_params`` is the number of real numerator
    parameters per channel (the model order contributed by these poles).
    """

    groups: tuple[tuple[complex, int], ...]

    @classmethod
    def from_units(cls, units: np.ndarray) -> PoleSet:
        groups: list[list] = []
        for p in sorted(np.asarray(units, dtype=complex), key=lambda z: (z.real, z.imag)):
            if groups and abs(p - groups[-1][0]) <= REPEAT_RTOL * max(1.0, abs(p)):
                groups[-1][1] += 1
            else:
                groups.append([p if p.imag != 0 else complex(p.real, 0.0), 1])
        return cls(tuple((complex(p), m) for p, m in groups))

    @property
    def n_params(self) -> int:
        return sum(m * (1 if p.imag == 0 else 2) for p, m in self.groups)

    @property
    def has_repeats(self) -> bool:
        return any(m > 1 for _, m in self.groups)

    def poles(self) -> np.ndarray:
        """All poles, conjugates included."""
        out = []
        for p, m in self.groups:
            out += [p] * m if p.imag == 0 else [p, p.conjugate()] * m
        return np.array(out)

    def basis(self, t: np.ndarray) -> np.ndarray:
        """The step-response basis ``Phi``, shape ``(len(t), n_params)``."""
        cols = []
        for p, m in self.groups:
            for c in (_chain_columns(p, m, t) if m > 1 else [np.expm1(p * t) / p if p != 0
                                                               else t.astype(complex)]):
                cols += [c.real] if p.imag == 0 else [c.real, c.imag]
        return np.column_stack(cols)

    def taylor(self, count: int) -> np.ndarray:
        """Taylor coefficients about s = 0 of each basis column's transfer function.

        Shape ``(count, n_params)``; column order as in :meth:`basis`. The coefficient of
        ``s^k`` in ``1/(s-p)^j`` is ``(-p)^-j C(k+j-1, k) p^-k``.
        """
        out = np.empty((count, self.n_params))
        k = np.arange(count)
        col = 0
        for p, m in self.groups:
            for j in range(1, m + 1):
                coef = np.array([(-p) ** (-j) * comb(int(kk) + j - 1, int(kk)) * p ** (-kk)
                                 for kk in k], dtype=complex)
                if p.imag == 0:
                    out[:, col] = coef.real
                    col += 1
                else:
                    out[:, col], out[:, col + 1] = coef.real, coef.imag
                    col += 2
        return out

    def blocks(self) -> tuple[np.ndarray, np.ndarray]:
        """The real modal matrix ``A`` (``n_params`` square) and the input vector ``b``.

        Each state's unit-step response under ``(A, b)`` is the matching column of
        :meth:`basis`.
        """
        r = self.n_params
        Ab = np.zeros((r, r))
        bb = np.zeros(r)
        i = 0
        for p, m in self.groups:
            w = 1 if p.imag == 0 else 2
            for j in range(m):
                blk = slice(i, i + w)
                if w == 1:
                    Ab[i, i] = p.real
                else:
                    Ab[blk, blk] = [[p.real, -p.imag], [p.imag, p.real]]
                if j == 0:
                    bb[i] = 1.0
                else:
                    Ab[blk, slice(i - w, i)] = np.eye(w)
                i += w
        return Ab, bb

    def realise(self, theta: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, ...]:
        """State-space matrices for numerators ``theta`` (``(n_params, p, m)``) and ``d``.

        One input (``m == 1``) or one output (``p == 1``): ``n_params`` states, exactly (the
        second through the transposed realisation). Otherwise one copy of the modal block
        per input, so each channel has its own numerator over the common denominator
        (``n_params * m`` states); :func:`rank_one_fit` gives ``n_params`` states instead.
        """
        Ab, bb = self.blocks()
        n_out, n_in = theta.shape[1], theta.shape[2]
        D = np.asarray(d, dtype=float).reshape(n_out, n_in)
        if n_out == 1 and n_in > 1:
            return Ab.T, theta[:, 0, :].copy(), bb[None, :], D
        A = np.kron(np.eye(n_in), Ab)
        B = np.kron(np.eye(n_in), bb[:, None])
        C = np.hstack([theta[:, :, j].T for j in range(n_in)])
        return A, B, C, D


@dataclass(frozen=True)
class FitData:
    """What a MIMO realisation with rank-one residues is fitted to.

    ``t`` is the uniform grid from 0 and ``y`` the original's step response minus the part
    carried by kept poles, shape ``(len(t), p, m)`` (feedthrough included).
    ``feedthrough`` fits the direct term as well.
    """

    t: np.ndarray
    y: np.ndarray
    feedthrough: bool = False


#: Alternating least squares stops when the relative MSE decrease falls below this (or after
#: ``ALS_MAXITER`` sweeps); a joint Levenberg-Marquardt polish of at most ``POLISH_ITERS``
#: steps follows.
ALS_RTOL = 1e-6
ALS_MAXITER = 100
POLISH_ITERS = 20


def _lstsq(M: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Least squares through the equilibrated normal equations (the designs are tall and
    narrow, so this is far cheaper than an orthogonal factorisation; the MSE of every step
    is checked by the caller)."""
    scale = np.linalg.norm(M, axis=0)
    scale[scale == 0] = 1.0
    Ms = M / scale
    G = Ms.T @ Ms
    G[np.diag_indices_from(G)] += 1e-13
    try:
        sol = np.linalg.solve(G, Ms.T @ Y)
    except np.linalg.LinAlgError:
        sol = np.linalg.lstsq(Ms, Y, rcond=None)[0]
    return sol / scale[:, None]


def _rank_one_start(poles: PoleSet, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(B, C)`` of the best rank-one approximation of each pole's residue matrix.

    A simple real pole: residue ``R`` (``p x m``) ~ ``s u v'``, so ``c = sqrt(s) u`` and
    ``b = sqrt(s) v'``. A simple pair: the complex residue ``rho = (theta_re - j theta_im)/2``
    ~ ``gamma beta`` (complex SVD), giving the block's input rows ``(Re beta, Im beta)`` and
    output columns ``(2 Re gamma, -2 Im gamma)``. A repeated pole keeps its chain and the
    dominant input direction of the stacked chain parameters.
    """
    r, p, m = theta.shape
    B, C = np.zeros((r, m)), np.zeros((p, r))
    i = 0
    for pole, mult in poles.groups:
        w = 1 if pole.imag == 0 else 2
        k = w * mult
        blk = theta[i:i + k]
        if mult == 1 and w == 1:
            U, s, Vh = np.linalg.svd(blk[0])
            C[:, i], B[i] = np.sqrt(s[0]) * U[:, 0], np.sqrt(s[0]) * Vh[0]
        elif mult == 1:
            rho = (blk[0] - 1j * blk[1]) / 2
            U, s, Vh = np.linalg.svd(rho)
            gamma, beta = np.sqrt(s[0]) * U[:, 0], np.sqrt(s[0]) * Vh[0]
            B[i], B[i + 1] = beta.real, beta.imag
            C[:, i], C[:, i + 1] = 2 * gamma.real, -2 * gamma.imag
        else:
            v = np.linalg.svd(blk.reshape(k * p, m))[2][0]
            B[i:i + w] = 0.0
            B[i] = v  # the chain's head, as in :meth:`PoleSet.blocks`
            C[:, i:i + k] = (blk @ v).T
        i += k
    return B, C


def rank_one_fit(poles: PoleSet, thetas: list[np.ndarray], d: np.ndarray, fit: FitData
                 ) -> tuple[tuple[np.ndarray, ...], float]:
    """A realisation with exactly ``n_params`` states for a multi-input multi-output model.

    The poles stay as given (the real modal matrix of :meth:`PoleSet.blocks`); ``B`` and
    ``C`` (and ``D`` with ``fit.feedthrough``) are found by alternating least squares on
    the step-response MSE over ``fit.t``: for fixed ``B`` the step response is linear in
    ``C``, for fixed ``C`` in ``B``, so each half-step is an exact least-squares solve and
    the MSE never increases; a joint Levenberg-Marquardt polish over ``(B, C)`` follows, kept only
    if it lowers the MSE. Each start in ``thetas`` (per-channel numerators over the common
    denominator, ``(n_params, p, m)``) is replaced by its best rank-one residues
    (:func:`_rank_one_start`); the best end point is returned.

    Returns
    -------
    (A, B, C, D), mse
        The matrices and the step MSE averaged over grid and channels.

    Examples
    --------
    >>> ps = PoleSet.from_units(np.array([-2.0, -1.0]))          # sorted: -2, then -1
    >>> t = np.linspace(0, 8, 401)
    >>> A = np.diag([-2.0, -1.0]); B = np.array([[1.0, 2.0], [1.0, -1.0]]); C = B.T
    >>> from toolbox.mor.timedomain import step_response
    >>> y = step_response(A, B, C, np.zeros((2, 2)), t)
    >>> theta = np.stack([np.outer(C[:, k], B[k]) for k in range(2)])  # exact residues
    >>> (Ar, Br, Cr, Dr), mse = rank_one_fit(ps, [theta], np.zeros((2, 2)), FitData(t, y))
    >>> Ar.shape, bool(mse < 1e-20)
    ((2, 2), True)
    """
    from toolbox.mor.timedomain import step_response

    Ab, _ = poles.blocks()
    n = Ab.shape[0]
    N, p, m = fit.y.shape
    X = step_response(Ab, np.eye(n), np.eye(n), np.zeros((n, n)), fit.t)  # (N, n, n)
    D0 = np.asarray(d, dtype=float).reshape(p, m)
    indicator = np.tile(np.eye(m), (N, 1))  # (N*m, m): the direct term of each input
    # X(t) is block diagonal (1x1 real, 2x2 pair blocks): each state couples to at most one
    # partner, so X B and C X are elementwise products (no large matrix products, which
    # are slow with threaded BLAS on a busy machine). Jordan chains use the dense X.
    if not poles.has_repeats:
        partner = np.arange(n)
        i = 0
        for pole, _ in poles.groups:
            if pole.imag != 0:
                partner[i], partner[i + 1] = i + 1, i
                i += 2
            else:
                i += 1
        Xd = np.diagonal(X, axis1=1, axis2=2).copy()                     # X[k, a, a]
        Xo = np.where(partner == np.arange(n), 0.0, X[:, np.arange(n), partner])

        def xb(B: np.ndarray) -> np.ndarray:
            """``X(t) B``, shape (N, n, m)."""
            return Xd[:, :, None] * B[None] + Xo[:, :, None] * B[partner][None]

        def cx(C: np.ndarray) -> np.ndarray:
            """``C X(t)``, shape (N, p, n)."""
            return C[None] * Xd[:, None, :] + C[:, partner][None] * Xo[:, partner][:, None, :]
    else:
        def xb(B: np.ndarray) -> np.ndarray:
            return np.einsum("kab,bj->kaj", X, B)

        def cx(C: np.ndarray) -> np.ndarray:
            return np.einsum("ia,kab->kib", C, X)

    def response(C: np.ndarray, XB: np.ndarray) -> np.ndarray:
        """``C X(t) B`` from ``X(t) B``, shape (N, p, m)."""
        return (XB.transpose(0, 2, 1).reshape(N * m, n) @ C.T).reshape(N, m, p) \
            .transpose(0, 2, 1)

    def c_step(B: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        M = xb(B).transpose(0, 2, 1).reshape(N * m, n)
        if fit.feedthrough:
            sol = _lstsq(np.hstack([M, indicator]), fit.y.transpose(0, 2, 1).reshape(N * m, p))
            return sol[:n].T, sol[n:].T
        rhs = (fit.y - D[None]).transpose(0, 2, 1).reshape(N * m, p)
        return _lstsq(M, rhs).T, D

    def b_step(C: np.ndarray, D: np.ndarray) -> np.ndarray:
        return _lstsq(cx(C).reshape(N * p, n), (fit.y - D[None]).reshape(N * p, m))

    def mse(B: np.ndarray, C: np.ndarray, D: np.ndarray) -> float:
        res = fit.y - D[None] - response(C, xb(B))
        return float(np.mean(res * res))

    def polish(B: np.ndarray, C: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, ...]:
        """Levenberg-Marquardt on (B, C) jointly (ALS alone converges slowly near the optimum)."""
        nb = n * m

        def split(x):
            return x[:nb].reshape(n, m), x[nb:].reshape(p, n)

        def residual(x):
            Bx, Cx = split(x)
            return response(Cx, xb(Bx)) - (fit.y - D[None])

        def normal_equations(x, r):
            """``J'J`` and ``J'r`` from their blocks, without forming ``J``: the B-B block
            is ``G_B (x) I_m``, the C-C block ``I_p (x) G_C``."""
            Bx, Cx = split(x)
            CX = cx(Cx).reshape(N * p, n)                          # d y_kij / d B_bj
            XB = xb(Bx)                                            # d y_kij / d C_ia
            XBt = XB.transpose(0, 2, 1).reshape(N * m, n)
            GB, GC = CX.T @ CX, XBt.T @ XBt
            GBC = np.einsum("kib,kaj->bjia", CX.reshape(N, p, n), XB).reshape(nb, p * n)
            G = np.block([[np.kron(GB, np.eye(m)), GBC], [GBC.T, np.kron(np.eye(p), GC)]])
            g = np.concatenate([(CX.T @ r.reshape(N * p, m)).ravel(),
                                (r.transpose(0, 2, 1).reshape(N * m, p).T @ XBt).ravel()])
            return G, g

        x = np.concatenate([B.ravel(), C.ravel()])
        r = residual(x)
        cost, damping = float(np.sum(r * r)), 1e-3
        for _ in range(POLISH_ITERS):
            G, g = normal_equations(x, r)
            diag = np.diag(G).copy()
            diag[diag == 0] = 1.0
            while damping < 1e10:
                try:
                    step = np.linalg.solve(G + damping * np.diag(diag), -g)
                except np.linalg.LinAlgError:
                    damping *= 10
                    continue
                r_new = residual(x + step)
                new = float(np.sum(r_new * r_new))
                if np.isfinite(new) and new < cost:
                    break
                damping *= 10
            else:
                break
            x, r, done = x + step, r_new, cost - new <= 1e-12 * cost
            cost, damping = new, max(damping / 10, 1e-12)
            if done:
                break
        return split(x)

    best = None
    for theta in thetas:
        B, C = _rank_one_start(poles, theta.reshape(n, p, m))
        D = D0.copy()
        err = mse(B, C, D)
        for _ in range(ALS_MAXITER):
            C, D = c_step(B, D)
            B = b_step(C, D)
            new = mse(B, C, D)
            if not np.isfinite(new) or err - new <= ALS_RTOL * err:
                err = min(err, new) if np.isfinite(new) else err
                break
            err = new
        if best is None or err < best[0]:
            best = (err, B, C, D)
    err, B, C, D = best
    Bp, Cp = polish(B, C, D)
    if mse(Bp, Cp, D) < err:
        B, C = Bp, Cp
        err = mse(B, C, D)
    # Balance each pole's input and output weights (any scalar moves between them freely).
    i = 0
    for pole, mult in poles.groups:
        k = (1 if pole.imag == 0 else 2) * mult
        nb, nc = np.linalg.norm(B[i:i + k]), np.linalg.norm(C[:, i:i + k])
        if nb > 0 and nc > 0:
            s = np.sqrt(nc / nb)
            B[i:i + k] *= s
            C[:, i:i + k] /= s
        i += k
    return (Ab.copy(), B, C, D), err


def model_from(poles: PoleSet, theta: np.ndarray, d: np.ndarray,
               kept_ss: control.StateSpace | None, like: control.StateSpace,
               fit: FitData | None = None, extra_starts: tuple[np.ndarray, ...] = ()
               ) -> control.StateSpace:
    """Assemble the reduced ``StateSpace`` (modal part plus the kept part).

    With ``fit`` given and more than one input and output, the modal part has exactly
    ``poles.n_params`` states (:func:`rank_one_fit`, started from ``theta`` and from each of
    ``extra_starts``); otherwise :meth:`PoleSet.realise`.
    """
    if fit is not None and theta.shape[1] > 1 and theta.shape[2] > 1:
        (A, B, C, D), _ = rank_one_fit(poles, [theta, *extra_starts], d, fit)
    else:
        A, B, C, D = poles.realise(theta, d)
    if kept_ss is not None:
        k = kept_ss.nstates
        A = np.block([[A, np.zeros((A.shape[0], k))], [np.zeros((k, A.shape[0])), kept_ss.A]])
        B = np.vstack([B, kept_ss.B])
        C = np.hstack([C, kept_ss.C])
    return control.ss(A, B, C, D, inputs=like.input_labels, outputs=like.output_labels)


def units_of(model: control.StateSpace, kept: np.ndarray, copies: int) -> np.ndarray:
    """The clustering units of a reduced model realised by :meth:`PoleSet.realise`.

    The model's poles less the ``kept`` ones; each distinct pole appears ``copies`` times
    (once per input copy of the modal block) and is returned once per copy group, pairs by
    their upper member.

    Examples
    --------
    >>> m = control.ss(np.diag([-1.0, -2.0, -1.0, -2.0]), np.ones((4, 2)),
    ...                np.ones((2, 4)), np.zeros((2, 2)))
    >>> units_of(m, np.array([]), 2).real.tolist()
    [-2.0, -1.0]
    """
    lam = list(np.linalg.eigvals(np.asarray(model.A, dtype=float)))
    for p in np.asarray(kept, dtype=complex):
        lam.pop(int(np.argmin(np.abs(np.array(lam) - p))))
    lam = np.array(lam, dtype=complex)
    real = np.abs(lam.imag) <= 1e-9 * np.maximum(1.0, np.abs(lam))
    units = np.concatenate([lam[real].real + 0j, lam[~real & (lam.imag > 0)]])
    units = units[np.lexsort((units.imag, units.real))]
    return units[::copies]
