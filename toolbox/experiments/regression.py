"""Same numbers? A regenerated experiment cell against its saved copy.

Two kinds of cell are compared:

- a *balance* cell (the 100-run cart-pole cells of ``reports/data/adp_cartpole*/``): per run,
  whether it learned to balance (``success``) and on which trial (``trials``);
- a *tracking* cell (paper VII's cells, ``reports/data/vgl_paper7_rho*.json``): per run, the
  MSE at the last iteration (``None`` for a diverged run) and where it diverged
  (``diverged_at``, ``-1`` when it did not).

A cell is *identical* when every run's numbers are equal (the same arithmetic in the same order).
Otherwise the two cells are tested for equality in distribution, each test two-sided at a level
fixed before the runs (:data:`LEVEL`, not adjusted for the number of tests or cells): Fisher's
exact test on the success counts (tracking: the diverged counts) and the Mann-Whitney U test on
the trials of the successful runs (tracking: the final MSE of the runs that did not diverge),
both from :mod:`scipy.stats`. The verdict is ``"identical"``, ``"same"`` (no test rejects) or
``"different"`` (some test rejects).

Examples
--------
>>> a = {"success": [True, True, False], "trials": [3, 5, 1000]}
>>> compare_balance(a, a)["verdict"]
'identical'
>>> compare_balance(a, {"success": [True, True, False], "trials": [4, 5, 1000]})["verdict"]
'same'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

#: the level of every test (two-sided), fixed in advance
LEVEL = 0.01


def fisher_p(hits_a: int, n_a: int, hits_b: int, n_b: int) -> float:
    """Two-sided p-value of Fisher's exact test that two counts share one rate.

    Examples
    --------
    >>> fisher_p(96, 100, 96, 100)
    1.0
    >>> round(fisher_p(10, 10, 0, 10), 6)
    1.1e-05
    """
    for name, hits, n in (("hits_a", hits_a, n_a), ("hits_b", hits_b, n_b)):
        if not 0 <= hits <= n:
            raise ValueError(f"{name}={hits} is not allowed; allowed: 0 <= {name} <= {n}")
    table = [[hits_a, n_a - hits_a], [hits_b, n_b - hits_b]]
    return float(stats.fisher_exact(table, alternative="two-sided").pvalue)


def mann_whitney_p(a: Sequence[float], b: Sequence[float]) -> float | None:
    """Two-sided p-value of the Mann-Whitney U test (``None`` when a sample is empty).

    Two samples of one repeated value (every value tied) give 1.

    Examples
    --------
    >>> round(mann_whitney_p([1, 2, 3, 4, 5], [6, 7, 8, 9, 10]), 5)  # exact: 2 / C(10, 5)
    0.00794
    >>> mann_whitney_p([], [1.0]) is None
    True
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size == 0 or y.size == 0:
        return None
    pooled = np.concatenate([x, y])
    if np.all(pooled == pooled[0]):
        return 1.0
    return float(stats.mannwhitneyu(x, y, alternative="two-sided").pvalue)


def _verdict(identical: bool, pvalues: Mapping[str, float | None], level: float) -> str:
    if identical:
        return "identical"
    return "different" if any(p is not None and p < level for p in pvalues.values()) else "same"


def _check_level(level: float) -> None:
    if not (isinstance(level, (int, float)) and 0 < level < 1):
        raise ValueError(f"level={level!r} is not allowed; allowed: a number in (0, 1)")


def compare_balance(saved: Mapping[str, Any], new: Mapping[str, Any], *,
                    level: float = LEVEL) -> dict[str, Any]:
    """Compare two balance cells (``success`` and ``trials`` per run).

    Returns
    -------
    dict: ``identical`` (every run's success and trials equal), ``runs_equal`` (how many runs
    have the same outcome and trials), ``p_fisher`` (success counts), ``p_mannwhitney`` (trials
    of the successful runs; ``None`` when a cell has none), ``level``, ``verdict``, ``same``
    (the verdict is not ``"different"``), and each cell's ``success`` count, ``runs`` and median
    trials (``median_trials``, over its successful runs).

    Examples
    --------
    >>> a = {"success": [True] * 5, "trials": [1, 2, 3, 4, 5]}
    >>> b = {"success": [True] * 5, "trials": [6, 7, 8, 9, 10]}
    >>> compare_balance(a, b)["verdict"]
    'different'
    """
    _check_level(level)
    cells = []
    for name, cell in (("saved", saved), ("new", new)):
        ok = np.asarray(cell["success"], dtype=bool)
        trials = np.asarray(cell["trials"], dtype=int)
        if ok.shape != trials.shape or ok.ndim != 1:
            raise ValueError(f"{name}: success ({ok.shape}) and trials ({trials.shape}) must be "
                             "one value per run; allowed: two lists of equal length")
        cells.append((ok, trials))
    (ok_a, tr_a), (ok_b, tr_b) = cells
    same_shape = ok_a.shape == ok_b.shape
    equal = (ok_a == ok_b) & (tr_a == tr_b) if same_shape else np.zeros(0, dtype=bool)
    identical = bool(same_shape and equal.all())
    pvalues = {"p_fisher": fisher_p(int(ok_a.sum()), ok_a.size, int(ok_b.sum()), ok_b.size),
               "p_mannwhitney": mann_whitney_p(tr_a[ok_a], tr_b[ok_b])}
    verdict = _verdict(identical, pvalues, level)

    def median(ok: np.ndarray, trials: np.ndarray) -> float | None:
        return float(np.median(trials[ok])) if ok.any() else None

    return {"identical": identical, "runs_equal": int(equal.sum()), **pvalues, "level": level,
            "verdict": verdict, "same": verdict != "different",
            "saved": {"runs": ok_a.size, "success": int(ok_a.sum()),
                      "median_trials": median(ok_a, tr_a)},
            "new": {"runs": ok_b.size, "success": int(ok_b.sum()),
                    "median_trials": median(ok_b, tr_b)}}


def compare_tracking(saved: Mapping[str, Any], new: Mapping[str, Any], *,
                     level: float = LEVEL) -> dict[str, Any]:
    """Compare two tracking cells (``mse_final_iter_per_run`` and ``diverged_at`` per run).

    Returns
    -------
    dict: ``identical`` (every run's final MSE and divergence equal, exactly), ``max_rel_diff``
    (largest relative difference of a run's final MSE, over the runs healthy in both),
    ``p_fisher`` (diverged counts), ``p_mannwhitney`` (final MSE of the healthy runs), ``level``,
    ``verdict``, ``same``, and each cell's ``runs``, ``diverged`` and ``median_mse``.

    Examples
    --------
    >>> a = {"mse_final_iter_per_run": [0.21, 0.22, None], "diverged_at": [-1, -1, 7]}
    >>> out = compare_tracking(a, a)
    >>> out["verdict"], out["p_fisher"]
    ('identical', 1.0)
    """
    _check_level(level)
    cells = []
    for name, cell in (("saved", saved), ("new", new)):
        final = np.array([np.nan if v is None else v for v in cell["mse_final_iter_per_run"]],
                         dtype=float)
        div = np.asarray(cell["diverged_at"], dtype=int)
        if final.shape != div.shape or final.ndim != 1:
            raise ValueError(f"{name}: mse_final_iter_per_run ({final.shape}) and diverged_at "
                             f"({div.shape}) must be one value per run; allowed: two lists of "
                             "equal length")
        cells.append((final, div))
    (f_a, d_a), (f_b, d_b) = cells
    ok_a, ok_b = d_a < 0, d_b < 0
    same_shape = f_a.shape == f_b.shape
    identical = bool(same_shape and np.array_equal(d_a, d_b)
                     and np.array_equal(f_a, f_b, equal_nan=True))
    rel = None
    if same_shape and (ok_a & ok_b).any():
        both = ok_a & ok_b
        rel = float(np.max(np.abs(f_a[both] - f_b[both]) / np.abs(f_a[both])))
    pvalues = {"p_fisher": fisher_p(int((~ok_a).sum()), d_a.size, int((~ok_b).sum()), d_b.size),
               "p_mannwhitney": mann_whitney_p(f_a[ok_a], f_b[ok_b])}
    verdict = _verdict(identical, pvalues, level)

    def median(final: np.ndarray, ok: np.ndarray) -> float | None:
        return float(np.median(final[ok])) if ok.any() else None

    return {"identical": identical, "max_rel_diff": rel, **pvalues, "level": level,
            "verdict": verdict, "same": verdict != "different",
            "saved": {"runs": d_a.size, "diverged": int((~ok_a).sum()),
                      "median_mse": median(f_a, ok_a)},
            "new": {"runs": d_b.size, "diverged": int((~ok_b).sum()),
                    "median_mse": median(f_b, ok_b)}}


def tracking_prefix(cell: Mapping[str, Any], iterations: int) -> dict[str, Any]:
    """A saved tracking cell as it stood after its first ``iterations`` iterations.

    Uses the per-run curves (one MSE every ``curve_every`` iterations): a run's final MSE is its
    curve at ``iterations``, and it counts as diverged when it diverged before then. So a
    shorter regeneration can be compared with a long saved cell.

    Examples
    --------
    >>> cell = {"iterations": 4, "curve_every": 2, "curves": [[0.3, 0.2], [0.5, None]],
    ...         "diverged_at": [-1, 3]}
    >>> tracking_prefix(cell, 2)
    {'mse_final_iter_per_run': [0.3, 0.5], 'diverged_at': [-1, -1], 'iterations': 2}
    """
    every, total = int(cell["curve_every"]), int(cell["iterations"])
    if not (isinstance(iterations, int) and 0 < iterations <= total and iterations % every == 0):
        raise ValueError(f"iterations={iterations!r} is not allowed; allowed: a multiple of "
                         f"{every} in [{every}, {total}]")
    k = iterations // every - 1
    diverged = [d if 0 <= d < iterations else -1 for d in cell["diverged_at"]]
    finals = [None if d >= 0 else curve[k] for curve, d in zip(cell["curves"], diverged)]
    return {"mse_final_iter_per_run": finals, "diverged_at": diverged, "iterations": iterations}

