"""HC-PE: agglomerative hierarchical clustering of poles with performance evaluation.

The method of the dissertation's paper I (``docs/mor.md`` sections 1-4):

1. Every pole is its own cluster; real poles and complex-conjugate pairs are separate kinds
   (a pair is one unit and merges only with pairs). Poles on the imaginary axis are kept.
2. Unstable poles are kept exactly with the imaginary-axis ones (additive stable/unstable
   decomposition) and the stable part is clustered; ``stabilize="lqr"`` (or a gain) instead
   reduces the closed loop under state feedback, the seed's route, and reports the gain.
3. At each level every admissible merge of two clusters is tried; each candidate's poles are
   the cluster centres (IDM or modified IDM), its numerator comes from ``pade``, ``ls`` or
   (after the Pade-evaluated hierarchy) ``ga``, and the candidate with the smallest
   step-response MSE against the ORIGINAL model becomes the base of the next level.
4. Down to order 2 (order 1 where the poles allow). Every level is recorded.

``method="euclid"`` builds the same hierarchy with Euclidean distance between cluster centres
as the similarity (the paper's Fig. 4 baseline); the MSE is then only reported, not used.

Design for speed: a candidate differs from its base level only in the merged cluster, so the
basis columns and Taylor coefficients of every cluster centre are computed once and cached;
a least-squares candidate costs one small linear solve, a Pade candidate a correction of the
level's cached logarithms (:class:`_PadeLevel`). Up to ``max_units`` clustering units (the
building model has 24) the search is exactly the paper's: every admissible merge is scored at
every level. Above it the search is lazy, with every merge still chosen by its step MSE:

* while more than ``max_units`` clusters remain, a cluster may merge only with its
  ``NEIGHBOURS`` nearest clusters of its kind in (log-magnitude, log-decay-rate) (if the
  neighbours allow no merge, every pair is a candidate);
* a candidate scored at an earlier level keeps its score as an MSE change against that level,
  and only new pairs and the ``RESCORE`` best stale ones are scored again (lazy greedy).

Only above ``PRESTAGE_ABOVE`` units (e.g. a thousand real poles) does a pre-clustering stage
(scipy's Ward linkage on the same features) first group them to ``PRESTAGE_UNITS``. What ran
is recorded in the result (``prestage``); ``benchmarks/mor_scale.py`` measures it against the
exhaustive search.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import control
import numpy as np
import scipy.cluster.hierarchy as sch
from scipy.spatial import cKDTree

from toolbox.mor import numerators as nums
from toolbox.mor.centres import CENTRES, cluster_centre
from toolbox.mor.modal import REPEAT_RTOL, FitData, PoleSet, model_from, units_of
from toolbox.mor.system import PreparedSystem, as_statespace, prepare
from toolbox.progress import progress

METHODS = ("hcpe", "euclid")

#: Relative ridge on the equilibrated Gram matrix used to rank least-squares candidates.
RIDGE = 1e-12
#: Above ``max_units`` clusters a cluster merges only with its NEIGHBOURS nearest clusters.
NEIGHBOURS = 4
#: Lazy search (more than ``max_units`` units): the RESCORE best stale scores are rescored.
RESCORE = 6
#: Above PRESTAGE_ABOVE units a Ward pre-stage groups them to PRESTAGE_UNITS first.
PRESTAGE_ABOVE = 300
PRESTAGE_UNITS = 60


@dataclass
class Level:
    """One level of the dendrogram: the reduced model after a merge.

    Attributes
    ----------
    order : int
        Order of the reduced model (kept poles included).
    clusters : list of tuple of int
        Unit indices (into ``HCPEResult.units``) of each cluster.
    centres : np.ndarray
        One centre per cluster (pairs by their upper member).
    mse : float
        Step-response MSE against the original, averaged over channels.
    theta, d : np.ndarray
        Modal numerator parameters ``(n_params, q)`` and feedthrough ``(q,)``.
    merged : tuple of int
        Linkage ids of the two clusters merged to reach this level (``()`` for a
        demotion of a pair to a real pole, used only to reach orders off the path).
    candidates : int
        Number of candidate merges evaluated at this level.
    """

    order: int
    clusters: list[tuple[int, ...]]
    centres: np.ndarray
    mse: float
    theta: np.ndarray
    d: np.ndarray
    merged: tuple[int, ...]
    candidates: int

    def poles(self) -> np.ndarray:
        """All poles of the clustered part, conjugates included."""
        return PoleSet.from_units(self.centres).poles()


class _Evaluator:
    """Builds and scores candidate reduced models, caching per-centre columns."""

    def __init__(self, prep: PreparedSystem, numerator: str, feedthrough: bool,
                 n_params: int) -> None:
        self.prep = prep
        self.numerator = numerator
        self.feedthrough = feedthrough
        p, m = prep.y.shape[1:]
        self.q = p * m
        y = (prep.y - prep.y_kept).reshape(prep.t.size, self.q)
        d = np.asarray(prep.ss.D, dtype=float).reshape(self.q)
        units = prep.units
        self.s0 = float(np.exp(np.mean(np.log(np.abs(units))))) if units.size else 1.0
        self.n_mom = max(1, n_params)  # the most numerator parameters any level has
        self.target = nums.FitTarget(y=y, d=d)
        self.modal = prep.modal() if numerator != "ls" else None
        self._moments: np.ndarray | None = None
        self._cols: dict[complex, np.ndarray] = {}
        self._tay: dict[complex, np.ndarray] = {}

    @property
    def moments(self) -> np.ndarray:
        """Scaled time moments of the original (only for the Taylor-equation fallback)."""
        if self._moments is None:
            try:
                mom = self.prep.moments(self.n_mom).reshape(self.n_mom, self.q)
                self._moments = mom * (self.s0 ** np.arange(1, self.n_mom + 1))[:, None]
            except ValueError:  # the moments overflow: no Pade numerator from them
                self._moments = np.full((self.n_mom, self.q), np.nan)
        return self._moments

    def pade_theta(self, units: np.ndarray, taylor) -> np.ndarray:
        """Pade parameters for units in column order: closed-form residues when the
        original has a trustworthy pole-residue form, else the Taylor equations
        (``taylor`` is a callable returning the scaled Taylor matrix)."""
        if self.modal is not None:
            rho = nums.pade_residues(units, *self.modal)
            if rho is not None and np.all(np.isfinite(rho)):
                return nums.theta_from_residues(units, rho)
        return nums.pade(taylor(), self.moments)

    def _columns(self, p: complex) -> tuple[np.ndarray, np.ndarray]:
        if p not in self._cols:
            t = self.prep.t
            k = np.arange(1, self.n_mom + 1)
            ratio = self.s0 / p
            tay = -(ratio ** k)  # coefficient of s^(k-1) in 1/(s-p), times s0^k
            if p.imag == 0:
                self._cols[p] = (np.expm1(p.real * t) / p.real)[:, None]
                self._tay[p] = tay.real[:, None]
            else:
                phi = np.expm1(p * t) / p
                self._cols[p] = np.column_stack([phi.real, phi.imag])
                self._tay[p] = np.column_stack([tay.real, tay.imag])
        return self._cols[p], self._tay[p]

    def basis(self, poles: PoleSet) -> tuple[np.ndarray, np.ndarray]:
        """Step basis ``Phi`` and scaled Taylor matrix for a pole set."""
        if poles.has_repeats or any(p == 0 for p, _ in poles.groups):
            k = np.arange(1, self.n_mom + 1)
            return poles.basis(self.prep.t), poles.taylor(self.n_mom) * \
                (self.s0 ** k)[:, None]
        cols, tays = zip(*(self._columns(p) for p, _ in poles.groups))
        return np.hstack(cols), np.vstack([np.hstack(tays)])

    def fit(self, poles: PoleSet) -> tuple[float, np.ndarray, np.ndarray]:
        """Numerator and exact MSE for a pole set (``numerator='ga'`` is scored with Pade)."""
        Phi, T = self.basis(poles)
        if self.numerator == "ls":
            theta, d = nums.least_squares(Phi, self.target, feedthrough=self.feedthrough)
        else:
            theta = nums.pade(T, self.moments) if poles.has_repeats else \
                self.pade_theta(np.array([p for p, _ in poles.groups]), lambda: T)
            d = self.target.d.copy()
        mse = self.target.mse(Phi, theta, d)
        return (mse if np.isfinite(mse) else np.inf), theta, d

    def level(self, centres: list[complex]) -> _LevelScorer:
        """A scorer for all merges of one level (shares the level's Gram matrix)."""
        return _LevelScorer(self, centres)


class _LevelScorer:
    """Scores the candidates of one level through the Gram matrix of the level's basis.

    A candidate keeps all columns but those of the two merged clusters and adds the new
    centre's, so its Gram matrix is a sub-block of the level's plus one new row block. The
    least-squares parameters come from that Gram matrix (equilibrated, with a ridge of
    ``RIDGE`` so that near-collinear columns of clustered fast poles cannot blow up), and
    every candidate is scored by its explicit residual. The chosen candidate is then refitted
    by QR least squares and its MSE recomputed (:meth:`_Evaluator.fit`).
    """

    def __init__(self, ev: _Evaluator, centres: list[complex]) -> None:
        self.ev = ev
        self.centres = np.array(centres)
        cols, tays, owner = [], [], []
        for k, c in enumerate(centres):
            phi, tay = ev._columns(c)
            cols.append(phi)
            tays.append(tay)
            owner += [k] * phi.shape[1]
        self.extra = ev.numerator == "ls" and ev.feedthrough
        if self.extra:
            cols.append(np.ones((ev.prep.t.size, 1)))
            owner.append(-1)
        self.owner = np.array(owner)
        self.Phi = np.hstack(cols)
        self.T = np.hstack(tays)
        y = ev.target.y if self.extra else ev.target.y - ev.target.d[None, :]
        self.y = y
        if ev.numerator == "ls":
            self.G = self.Phi.T @ self.Phi
            self.g = self.Phi.T @ y
        self._pade: _PadeLevel | None = None

    def score(self, i: int, j: int, c: complex) -> float:
        ev = self.ev
        mask = (self.owner != i) & (self.owner != j)
        keep = np.flatnonzero(mask)
        phi_c, tay_c = ev._columns(c)
        if ev.numerator != "ls":
            units = np.append(np.delete(self.centres, [i, j]), c)
            theta = None
            if ev.modal is not None:
                if self._pade is None:
                    self._pade = _PadeLevel(self.centres, *ev.modal)
                rho = self._pade.residues(i, j, c)
                if rho is not None and not np.all(np.isfinite(rho)):
                    return np.inf  # the moment-matching residues overflow
                if rho is not None:
                    theta = nums.theta_from_residues(units, rho)
            if theta is None:
                theta = ev.pade_theta(units, lambda: np.hstack([self.T[:, keep], tay_c]))
            full = np.zeros((self.Phi.shape[1],) + theta.shape[1:])
            full[keep] = theta[:keep.size]
            res = self.y - self.Phi @ full - phi_c @ theta[keep.size:]
            mse = float(np.mean(res * res))
            return mse if np.isfinite(mse) else np.inf
        cross = (self.Phi.T @ phi_c)[keep]
        G = np.block([[self.G[np.ix_(keep, keep)], cross], [cross.T, phi_c.T @ phi_c]])
        g = np.vstack([self.g[keep], phi_c.T @ self.y])
        scale = np.sqrt(np.diag(G))
        scale[scale == 0] = 1.0
        Gs = G / scale[:, None] / scale[None, :] + RIDGE * np.eye(G.shape[0])
        theta = nums._solve_square(Gs, g / scale[:, None]) / scale[:, None]
        full = np.zeros((self.Phi.shape[1],) + theta.shape[1:])
        full[keep] = theta[:keep.size]
        res = self.y - self.Phi @ full - phi_c @ theta[keep.size:]
        mse = float(np.mean(res * res))
        return mse if np.isfinite(mse) else np.inf


class _PadeLevel:
    """Moment-matching residues of every merge of one level, from cached logarithms.

    :func:`toolbox.mor.numerators.pade_residues` in log form: the residue at a reduced pole
    ``p_i`` gathers, over the original poles ``lambda`` that no reduced pole equals,
    ``R exp(sum_m log(lambda - p_m) - log(lambda - p_i) - sum_{m != i} log(p_i - p_m)
    + r log(p_i / lambda))``. A merge swaps two clusters' poles for the new centre's, so the
    sums of the level are kept and corrected by a few columns: ``O(n k)`` per candidate
    without a logarithm of the ``n x k`` table.
    """

    def __init__(self, centres: np.ndarray, lam: np.ndarray, R: np.ndarray) -> None:
        self.units = np.asarray(centres, dtype=complex)
        self.lam, self.R = np.asarray(lam, dtype=complex), R
        pair = self.units.imag != 0
        self.P = np.concatenate([self.units, np.conj(self.units[pair])])
        # column(s) of P that belong to each unit: itself and, for a pair, its conjugate
        conj_at = self.units.size + np.cumsum(pair) - 1
        self.cols = [(k, int(conj_at[k])) if pair[k] else (k,) for k in range(self.units.size)]
        eq = self.lam[:, None] == self.P[None, :]
        self.hit_col = np.where(eq.any(axis=1), eq.argmax(axis=1), -1)
        with np.errstate(divide="ignore"):
            self.A = np.log(self.lam[:, None] - self.P[None, :])       # (n, r)
            B = np.log(self.units[:, None] - self.P[None, :])          # (k, r)
        B[np.arange(self.units.size), np.arange(self.units.size)] = 0.0
        self.B = B
        self.rowA = np.where(np.isfinite(self.A), self.A, 0.0).sum(axis=1)
        self.rowB = B.sum(axis=1)
        self.logP = np.log(self.units)
        self.logL = np.log(self.lam)

    def residues(self, i: int, j: int, c: complex) -> np.ndarray | None:
        """Residues at the candidate's units (the level's without ``i``, ``j``, then ``c``);
        ``None`` where two poles coincide (the closed form needs distinct poles), and an
        array of ``inf`` where the residues overflow."""
        X = list(self.cols[i] + self.cols[j])
        Y = np.array([c, np.conj(c)]) if c.imag != 0 else np.array([c])
        rest = np.array([k for k in range(self.units.size) if k not in (i, j)], dtype=int)
        P_c = np.concatenate([np.delete(self.P, X), Y])
        r = P_c.size
        hit_c = self.hit_col.copy()
        hit_c[np.isin(hit_c, X)] = -1                 # hits on removed poles become free
        free = hit_c < 0
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            L = self.lam[free]
            logsum = self.rowA[free] - self.A[np.ix_(free, X)].sum(axis=1) \
                + np.log(L[:, None] - Y[None, :]).sum(axis=1)
            # rows freed by the merge had a -inf (their own pole) left out of rowA: redo them
            fresh = np.isin(self.hit_col[free], X)
            if fresh.any():
                logsum[fresh] = np.log(L[fresh, None] - P_c[None, :]).sum(axis=1)
            logDp = np.empty(rest.size + 1, dtype=complex)
            logDp[:rest.size] = self.rowB[rest] - self.B[np.ix_(rest, X)].sum(axis=1) \
                + np.log(self.units[rest, None] - Y[None, :]).sum(axis=1)
            dc = c - P_c[:-Y.size]
            if c.imag != 0:
                dc = np.append(dc, c - np.conj(c))
            if np.any(dc == 0) or not np.all(np.isfinite(logDp[:rest.size])):
                return None
            logDp[-1] = np.log(dc).sum()
            own = np.empty((L.size, rest.size + 1), dtype=complex)
            own[:, :rest.size] = self.A[np.ix_(free, rest)]
            own[:, -1] = np.log(L - c)
            logp = np.append(self.logP[rest], np.log(c))
            expo = logsum[:, None] - own - logDp[None, :] \
                + r * (logp[None, :] - self.logL[free, None])
            terms = np.exp(expo)
        if not np.all(np.isfinite(terms)):
            return np.full((rest.size + 1,) + self.R.shape[1:], np.inf, dtype=complex)
        rho = terms.T @ self.R[free]
        # original poles equal to a kept reduced pole carry their own residue
        k_of = np.full(self.P.size, -1)
        k_of[rest] = np.arange(rest.size)
        hits = np.flatnonzero(~free)
        at = k_of[hit_c[hits]]
        ok = at >= 0
        np.add.at(rho, at[ok], self.R[hits[ok]])
        return rho


def _near_pairs(centres: np.ndarray, k: int) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, ``i < j``, where ``j`` is among the ``k`` nearest clusters of ``i``'s
    kind or the other way round, in ``(log|c|, log(-Re c))`` (magnitude and decay rate)."""
    feats = np.column_stack([np.log(np.abs(centres)), np.log(-centres.real)])
    allowed: set[tuple[int, int]] = set()
    for kind in (True, False):
        idx = np.flatnonzero((centres.imag == 0) == kind)
        if idx.size < 2:
            continue
        _, nb = cKDTree(feats[idx]).query(feats[idx], k=min(k + 1, idx.size))
        for a, row in zip(idx, nb):
            allowed.update((int(min(a, b)), int(max(a, b))) for b in idx[row[1:]] if b != a)
    return sorted(allowed)


@dataclass
class _Cluster:
    members: tuple[int, ...]
    centre: complex
    id: int

    @property
    def width(self) -> int:
        return 1 if self.centre.imag == 0 else 2


class HCPEResult:
    """The whole HC-PE dendrogram of a model: every level's reduced model and MSE.

    Use :meth:`model` for the reduced model of a given order, :attr:`linkage` for a
    scipy-compatible linkage matrix, and :meth:`plot` (or the functions in
    :mod:`toolbox.mor.plots`) for the figures.
    """

    def __init__(self, prep: PreparedSystem, evaluator: _Evaluator, levels: list[Level],
                 method: str, numerator: str, center: str, prestage: dict | None,
                 linkage: np.ndarray) -> None:
        self.prep = prep
        self._ev = evaluator
        self.levels = levels
        self.method = method
        self.numerator = numerator
        self.center = center
        self.prestage = prestage
        self._linkage = linkage

    # -- data -----------------------------------------------------------------------
    @property
    def original(self) -> control.StateSpace:
        """The model that was reduced (the closed loop with ``stabilize``)."""
        return self.prep.ss

    @property
    def units(self) -> np.ndarray:
        """Clustering units: real poles, and complex pairs by their upper member."""
        return self.prep.units

    @property
    def kept_poles(self) -> np.ndarray:
        """Unstable and imaginary-axis poles, retained in every reduced model."""
        return self.prep.kept

    @property
    def stabilizing_gain(self) -> np.ndarray | None:
        """State feedback applied before reduction (``None`` unless ``stabilize`` was
        given and the plant was unstable)."""
        return self.prep.stabilizing_gain

    @property
    def orders(self) -> list[int]:
        """Orders of the recorded levels, highest first."""
        return [lv.order for lv in self.levels]

    @property
    def mse(self) -> dict[int, float]:
        """Step-response MSE per recorded order."""
        return {lv.order: lv.mse for lv in self.levels}

    def level(self, order: int) -> Level:
        """The level of the given order; orders skipped by a pair merge are reached by one
        more step from the level above (a real merge or a pair demoted to a real pole at
        ``-|centre|``), choosing the smallest MSE."""
        for lv in self.levels:
            if lv.order == order:
                return lv
        above = [lv for lv in self.levels if lv.order > order]
        if not above:
            raise ValueError(f"order {order} is above the highest level available, "
                             f"{self.levels[0].order}" + (" (after the pre-clustering stage; "
                                                         "raise max_units)"
                                                         if self.prestage else ""))
        return self._descend(min(above, key=lambda lv: lv.order), order)

    def model(self, order: int) -> control.StateSpace:
        """Reduced ``StateSpace`` of the given order: exactly ``order`` states.

        With several inputs and outputs the level's poles are kept and the model is
        realised with rank-one residues (:func:`toolbox.mor.modal.rank_one_fit`), so its
        state count is the level's order; :attr:`mse` is the search's score, a numerator
        per channel over the common denominator (a lower bound for that model's MSE).

        Examples
        --------
        >>> import control
        >>> res = hcpe(control.ss(control.tf([1, 3], [1, 6, 11, 6])))
        >>> res.model(1).nstates
        1
        """
        return self.model_of(self.level(order))

    def model_of(self, lv: Level) -> control.StateSpace:
        """Reduced ``StateSpace`` of a recorded level (``lv.order`` states)."""
        p, m = self.prep.y.shape[1:]
        return self._realise(PoleSet.from_units(lv.centres), lv.theta.reshape(-1, p, m), lv.d)

    def exact_order(self, model: control.StateSpace, order: int) -> control.StateSpace:
        """``model`` with exactly ``order`` states, as :meth:`model` realises a level.

        A multi-input multi-output model of :meth:`PoleSet.realise` (one modal block per
        input, as pole refinement builds it) keeps its poles and is re-realised with
        rank-one residues; a model that already has ``order`` states is returned as it is.
        """
        p, m = self.prep.y.shape[1:]
        if model.nstates <= order or p == 1 or m == 1:
            return model
        copies = (model.nstates - self.prep.n_kept) // max(1, order - self.prep.n_kept)
        poles = PoleSet.from_units(units_of(model, self.kept_poles, copies))
        theta, d = nums.least_squares(poles.basis(self.prep.t), self._ev.target,
                                      feedthrough=self._ev.feedthrough)
        return self._realise(poles, theta.reshape(-1, p, m), d, with_ls=False)

    def _realise(self, poles: PoleSet, theta: np.ndarray, d: np.ndarray, *,
                 with_ls: bool = True) -> control.StateSpace:
        p, m = theta.shape[1:]
        fit = extra = None
        if p > 1 and m > 1:
            fit = FitData(self.prep.t, self._ev.target.y.reshape(-1, p, m),
                          self._ev.feedthrough)
            extra = ()
            if with_ls and self._ev.numerator != "ls":
                ls, _ = nums.least_squares(poles.basis(self.prep.t), self._ev.target)
                extra = (ls.reshape(-1, p, m),)
        return model_from(poles, theta, d, self.prep.kept_ss, self.prep.ss, fit=fit,
                          extra_starts=extra or ())

    @property
    def linkage(self) -> np.ndarray:
        """scipy-compatible linkage matrix over the units (see :func:`scipy.cluster.hierarchy`).

        Row ``k`` merges clusters ``Z[k,0]`` and ``Z[k,1]`` (ids below ``len(units)`` are
        units, id ``len(units)+k`` is the cluster formed by row ``k``); ``Z[k,2]`` is the
        largest step MSE reached on the path up to that merge (so heights never decrease),
        ``Z[k,3]`` the cluster size. Pre-stage merges come first with height 0; clusters of
        different kinds (real vs complex), which HC-PE never merges, are joined at the end at
        the top height so that the tree is complete.
        """
        return self._linkage

    # -- plots ----------------------------------------------------------------------
    def plot(self, **kwargs) -> np.ndarray:
        """Dendrogram with the step MSE per level (see :func:`toolbox.mor.plots.dendrogram`).

        Returns the figure's axes (``axes[0].figure`` is the Figure), not the Figure, so that
        ``res.plot()`` as the last line of a notebook cell draws the figure once.
        """
        from toolbox.mor.plots import dendrogram

        return np.array(dendrogram(self, **kwargs).axes)

    # -- GA -------------------------------------------------------------------------
    def ga(self, order: int, *, init: str = "semi-random", seed: int = 0,
           **options) -> tuple[control.StateSpace, nums.GAResult]:
        """GA numerator for the denominator of level ``order`` (Pade-evaluated hierarchy).

        Returns the reduced model and the :class:`~toolbox.mor.numerators.GAResult` (its
        ``history`` is the best MSE per generation, the paper's Fig. 11 curve).
        """
        lv = self.level(order)
        poles = PoleSet.from_units(lv.centres)
        Phi, _ = self._ev.basis(poles)
        res = nums.genetic(Phi, self._ev.target, lv.theta, init=init, seed=seed, **options)
        p, m = self.prep.y.shape[1:]
        return self._realise(poles, res.theta.reshape(-1, p, m), res.d), res

    # -- internals ------------------------------------------------------------------
    def _descend(self, lv: Level, order: int) -> Level:
        while lv.order > order:
            cands: list[tuple[list[complex], list[tuple[int, ...]]]] = []
            width = [1 if c.imag == 0 else 2 for c in lv.centres]
            if lv.order - 1 >= order:
                cands += [(cen, mem) for cen, mem, _ in
                          _exhausted_moves(list(lv.centres), list(lv.clusters), self.units,
                                           self.center)]
            for i in range(len(lv.centres)):
                for j in range(i + 1, len(lv.centres)):
                    if width[i] == width[j] and lv.order - width[i] >= order:
                        mem = lv.clusters[i] + lv.clusters[j]
                        rest = [k for k in range(len(lv.centres)) if k not in (i, j)]
                        cen = [lv.centres[k] for k in rest] + \
                            [cluster_centre(self.units[list(mem)], self.center)]
                        cands.append((cen, [lv.clusters[k] for k in rest] + [mem]))
            if not cands:
                raise ValueError(f"order {order} cannot be reached: the kept imaginary-axis "
                                 f"poles alone give order {self.prep.n_kept}")
            scored = [(self._ev.fit(PoleSet.from_units(np.array(cen))), cen, cl)
                      for cen, cl in cands]
            (mse, theta, d), cen, cl = min(scored, key=lambda s: s[0][0])
            centres = np.array(cen)
            lv = Level(order=self.prep.n_kept + sum(1 if c.imag == 0 else 2 for c in centres),
                       clusters=cl, centres=centres, mse=mse, theta=theta, d=d, merged=(),
                       candidates=len(cands))
        return lv


def _exhausted_moves(centres: list[complex], members: list[tuple[int, ...]],
                     units: np.ndarray, center: str):
    """Order-lowering moves across kinds: demote a complex cluster to a real pole at
    ``-|centre|``, or absorb a real cluster into a complex one (centre: the rule over all
    members' real parts and the complex members' imaginary parts). Yields
    ``(centres, members, indices)``; an absorbed pair of clusters goes last."""
    for i, c in enumerate(centres):
        if c.imag != 0:
            cen = list(centres)
            cen[i] = complex(-abs(c), 0.0)
            yield cen, list(members), (i,)
    for i, ci in enumerate(centres):
        for j, cj in enumerate(centres):
            if ci.imag == 0 and cj.imag != 0:
                mem = members[i] + members[j]
                p = units[list(mem)]
                re = cluster_centre(p.real.astype(complex), center).real
                im = cluster_centre(p[p.imag != 0], center).imag
                rest = [k for k in range(len(centres)) if k not in (i, j)]
                yield ([centres[k] for k in rest] + [complex(re, im)],
                       [members[k] for k in rest] + [mem], (i, j))


def _prestage(units: np.ndarray, max_units: int, center: str
              ) -> tuple[list[tuple[int, ...]], dict | None]:
    """Group units into at most ``max_units`` clusters by Ward linkage on pole features."""
    n = units.size
    if n <= max_units:
        return [(i,) for i in range(n)], None
    groups: list[tuple[int, ...]] = []
    is_real = units.imag == 0
    sizes = {True: int(is_real.sum()), False: int((~is_real).sum())}
    budget, remaining = {}, max_units
    for left, kind in enumerate(sorted(sizes, key=sizes.get)):  # water-filling: a small
        budget[kind] = min(sizes[kind], remaining // (2 - left))  # kind keeps all its units
        remaining -= budget[kind]
    for kind in (True, False):
        idx = np.flatnonzero(is_real == kind)
        if idx.size == 0:
            continue
        k = min(budget[kind], idx.size)
        if k >= idx.size:
            groups += [(int(i),) for i in idx]
            continue
        p = units[idx]
        feats = np.column_stack([np.log(np.abs(p)), np.log(-p.real)])
        labels = sch.fcluster(sch.linkage(feats, method="ward"), k, criterion="maxclust")
        for lab in np.unique(labels):
            groups.append(tuple(int(i) for i in idx[labels == lab]))
    info = {"units_in": n, "units_out": len(groups), "method": "ward on (log|p|, log(-Re p))",
            "center": center}
    return groups, info


def hcpe(sys: control.StateSpace, *, numerator: str = "pade", center: str = "improved",
         method: str = "hcpe", t: object = None, feedthrough: bool = False,
         stabilize: object = None, min_order: int = 1, max_units: int = 40,
         progress_bar: bool | None = None) -> HCPEResult:
    """Build the whole HC-PE (or Euclidean) dendrogram of a continuous-time model.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction or PreparedSystem
        Continuous-time model (a transfer function is realised in state space first), or a
        system prepared already (:func:`toolbox.mor.dominant.prepare_large` for a large
        sparse model; ``t`` and ``stabilize`` are then its own).
    numerator : {"pade", "ls", "ga"}
        Numerator used to score candidates. ``"ga"`` scores with Pade; run the GA on a
        chosen level with :meth:`HCPEResult.ga`.
    center : {"improved", "idm", "modified"}
        Cluster-centre rule (:mod:`toolbox.mor.centres`); ``"improved"`` is the seed's.
    method : {"hcpe", "euclid"}
        Similarity: step-response MSE (HC-PE) or Euclidean distance between centres.
    t : array_like, optional
        Uniform time grid from 0 for the step MSE; default 2001 points over five time
        constants of the slowest pole.
    feedthrough : bool
        With ``numerator="ls"``, fit the direct term too.
    stabilize : None, "lqr" or array_like
        ``None``: keep unstable poles exactly and cluster the stable part. ``"lqr"`` or a
        gain ``K``: reduce the closed loop under ``u = -K x + v`` of an unstable plant.
    min_order : int
        Stop merging below this order.
    max_units : int
        Up to this many clustering units the search is exhaustive; above it, lazy and
        restricted to near neighbours until ``max_units`` clusters remain (module docstring).

    Returns
    -------
    HCPEResult

    Examples
    --------
    >>> import control
    >>> g8 = control.ss(control.tf([18, 514, 5982, 36380, 122664, 222088, 185760, 40320],
    ...                 [1, 36, 546, 4536, 22449, 67284, 118124, 109584, 40320]))
    >>> res = hcpe(g8)
    >>> res.orders[0], res.orders[-1], bool(res.mse[2] < res.mse[1])
    (8, 1, True)
    """
    if numerator not in nums.NUMERATORS:
        raise ValueError(f"numerator must be one of {nums.NUMERATORS}, got {numerator!r}")
    if center not in CENTRES:
        raise ValueError(f"center must be one of {CENTRES}, got {center!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS} for clustering, got {method!r}")
    if feedthrough and numerator != "ls":
        raise ValueError("feedthrough=True needs numerator='ls' (Pade and GA keep the "
                         "original feedthrough)")
    prep = sys if isinstance(sys, PreparedSystem) else \
        prepare(as_statespace(sys), t=t, stabilize_with=stabilize)
    units = prep.units
    n_units = units.size
    groups, pre = _prestage(units, max(PRESTAGE_UNITS, max_units), center) \
        if n_units > max(PRESTAGE_ABOVE, max_units) else _prestage(units, n_units, center)
    if len(groups) > max_units:
        pre = dict(pre or {}, neighbours=NEIGHBOURS, exhaustive_below=max_units)
    n_params = sum(1 if units[g[0]].imag == 0 else 2 for g in groups)
    ev = _Evaluator(prep, "pade" if numerator == "ga" else numerator, feedthrough, n_params)

    leaves = [_Cluster((i,), complex(units[i]), i) for i in range(n_units)]
    rows: list[list[float]] = []
    next_id = n_units
    clusters: list[_Cluster] = []
    for g in groups:
        if len(g) == 1:
            clusters.append(leaves[g[0]])
            continue
        cur = leaves[g[0]]
        for i in g[1:]:
            rows.append([cur.id, i, 0.0, len(cur.members) + 1])
            cur = _Cluster(cur.members + (i,), 0j, next_id)
            next_id += 1
        cur.centre = cluster_centre(units[list(g)], center)
        clusters.append(cur)

    def order_of(cl: list[_Cluster]) -> int:
        return prep.n_kept + sum(c.width for c in cl)

    # Level 0 is the start: the original poles (after the pre-stage, if one ran).
    mse, theta, d = ev.fit(PoleSet.from_units(np.array([c.centre for c in clusters])))
    levels: list[Level] = [Level(order_of(clusters), [c.members for c in clusters],
                                 np.array([c.centre for c in clusters]), mse, theta, d, (), 0)]
    top = 0.0
    centre_cache: dict[tuple[int, int], complex] = {}
    lazy = len(clusters) > max_units
    stale: dict[tuple[int, int], float] = {}
    for _ in progress(range(2 * len(clusters)), desc=f"{method}-{numerator}", unit="order",
                      total=levels[0].order - min_order,
                      count=lambda: levels[0].order - levels[-1].order,
                      postfix=lambda: f"{sum(v.candidates for v in levels)} candidate merges",
                      enabled=progress_bar):
        order = order_of(clusters)
        here = np.array([x.centre for x in clusters])
        near = len(clusters) > max_units and method == "hcpe"
        pairs = [(i, j) for i, j in (_near_pairs(here, NEIGHBOURS) if near else
                                     itertools.combinations(range(len(clusters)), 2))
                 if clusters[i].width == clusters[j].width
                 and order - clusters[i].width >= min_order]
        if near and not pairs:  # the neighbours allow no merge: every pair is a candidate
            pairs = [(i, j) for i, j in itertools.combinations(range(len(clusters)), 2)
                     if clusters[i].width == clusters[j].width
                     and order - clusters[i].width >= min_order]
        if not pairs:
            # Same-kind merges are exhausted (one real cluster beside complex ones). To go
            # lower, a complex cluster may become one real pole at -|centre| (demotion), or
            # the real cluster may be absorbed into a complex one; the smaller MSE wins.
            moves = _exhausted_moves([x.centre for x in clusters],
                                     [x.members for x in clusters], units, center)
            moves = [mv for mv in moves if order - 1 >= min_order]
            if not moves:
                break
            scored = [(ev.fit(PoleSet.from_units(np.array(cen))), cen, mem, ij)
                      for cen, mem, ij in moves]
            (mse, theta, d), cen, _, ij = min(scored, key=lambda x: x[0][0])
            if len(ij) == 1:  # demotion: same members, a real centre
                i = ij[0]
                clusters = list(clusters)
                clusters[i] = _Cluster(clusters[i].members, cen[i], clusters[i].id)
                merged_ids: tuple[int, ...] = ()
            else:
                i, j = ij
                merged = _Cluster(clusters[i].members + clusters[j].members, cen[-1], next_id)
                if np.isfinite(mse):
                    top = max(top, mse)
                rows.append([clusters[i].id, clusters[j].id, top, len(merged.members)])
                merged_ids = (clusters[i].id, clusters[j].id)
                next_id += 1
                clusters = [x for k, x in enumerate(clusters) if k not in (i, j)] + [merged]
            levels.append(Level(order_of(clusters), [x.members for x in clusters],
                                np.array([x.centre for x in clusters]), mse, theta, d,
                                merged_ids, len(scored)))
            continue
        if method == "euclid":
            choice = [min(pairs, key=lambda ij: abs(clusters[ij[0]].centre -
                                                    clusters[ij[1]].centre))]
        else:
            choice = pairs
        scorer = ev.level([x.centre for x in clusters]) if len(choice) > 1 else None
        cands, exact = [], []
        for i, j in choice:
            key = (clusters[i].id, clusters[j].id)
            if key not in centre_cache:
                mem = clusters[i].members + clusters[j].members
                centre_cache[key] = cluster_centre(units[list(mem)], center)
            c = centre_cache[key]
            clash = np.abs(np.delete(here, [i, j]) - c) <= REPEAT_RTOL * max(1.0, abs(c))
            (exact if scorer is None or clash.any() else cands).append((i, j, c))
        if lazy and method == "hcpe":
            # Candidates scored at an earlier level keep their stale score (as an MSE
            # change against their level); only new pairs and the RESCORE best stale ones
            # are scored again.
            key_of = {(i, j): (clusters[i].id, clusters[j].id) for i, j, _ in exact + cands}
            fresh = [x for x in exact + cands if key_of[x[:2]] not in stale]
            old = sorted((x for x in exact + cands if key_of[x[:2]] in stale),
                         key=lambda x: stale[key_of[x[:2]]])
            todo = {x[:2] for x in fresh + old[:RESCORE]}
            exact = [x for x in exact if x[:2] in todo]
            cands = [x for x in cands if x[:2] in todo]
        best = None
        for (i, j, c), is_exact in [(x, True) for x in exact] + [(x, False) for x in cands]:
            if is_exact:
                score = ev.fit(PoleSet.from_units(np.append(np.delete(here, [i, j]), c)))[0]
            else:
                score = scorer.score(i, j, c)
            if lazy:
                stale[(clusters[i].id, clusters[j].id)] = score - levels[-1].mse
            if best is None or score < best[0]:
                best = (score, i, j, c)
        n_scored = len(exact) + len(cands)
        _, i, j, c = best
        mem = clusters[i].members + clusters[j].members
        mse, theta, d = ev.fit(PoleSet.from_units(np.append(np.delete(here, [i, j]), c)))
        if np.isfinite(mse):
            top = max(top, mse)
        rows.append([clusters[i].id, clusters[j].id, top, len(mem)])
        merged = _Cluster(mem, c, next_id)
        next_id += 1
        clusters = [x for k, x in enumerate(clusters) if k not in (i, j)] + [merged]
        levels.append(Level(order_of(clusters), [x.members for x in clusters],
                            np.array([x.centre for x in clusters]), mse, theta, d,
                            (int(rows[-1][0]), int(rows[-1][1])), n_scored))
    while len(clusters) > 1:  # complete the tree across kinds for scipy
        a, b = clusters[0], clusters[1]
        rows.append([a.id, b.id, top, len(a.members) + len(b.members)])
        clusters = [_Cluster(a.members + b.members, 0j, next_id)] + clusters[2:]
        next_id += 1
    return HCPEResult(prep, ev, levels, method, numerator, center, pre,
                      np.array(rows, dtype=float).reshape(-1, 4))
