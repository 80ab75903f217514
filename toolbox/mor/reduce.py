"""``reduce_model``: one entry point for HC-PE and the classical reduction baselines."""

from __future__ import annotations

import numbers
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from toolbox.mor import baselines, dominant, large
from toolbox.mor import numerators as nums
from toolbox.mor.dominant import DominantInfo
from toolbox.mor.hcpe import HCPEResult, hcpe
from toolbox.mor.refine import refine_best
from toolbox.mor.system import as_statespace, check_order, is_discrete, kept_mask
from toolbox.mor.timedomain import step_response

CLUSTERING = ("hcpe", "euclid")
BASELINES = ("bt", "spa", "hankel", "irka")
METHODS = CLUSTERING + BASELINES
#: python-control's names (``control.balred(..., method=...)``) for two of the baselines.
ALIASES = {"truncate": "bt", "matchdc": "spa"}

_CLUSTER_OPTIONS = {"center", "t", "refine", "feedthrough", "ga_init", "seed", "stabilize",
                    "max_units", "popsize", "maxiter", "progress_bar"}
_BASELINE_OPTIONS = {"bt": set(), "spa": set(), "hankel": set(),
                     "irka": {"tol", "maxiter", "seed"}}
_DEFAULT_NAME = re.compile(r"sys\[\d+\]")
#: A Pade/GA model warns when its step MSE exceeds this multiple of the model one order lower.
LOWER_ORDER_MARGIN = 1.1


class ReductionQualityWarning(UserWarning):
    """A reduced model that is unstable, worse than the zero model, or worse than the model
    one order lower (Pade and GA numerators)."""


@dataclass
class ReductionInfo:
    """What ``reduce_model(..., full_output=True)`` reports besides the model.

    The order of a reduced model is its number of states, for SISO and MIMO models alike;
    the kept poles (unstable and imaginary-axis ones) are counted in it.

    Attributes
    ----------
    method, numerator : str
        What was run (``numerator`` is ``None`` for the baselines).
    order : int
        Number of states of the reduced model.
    kept_poles : np.ndarray
        Poles of the original kept exactly (unstable and imaginary-axis poles; the
        baselines keep unstable ones).
    stabilizing_gain : np.ndarray or None
        State feedback ``u = -K x + v`` applied first because ``stabilize`` was given and
        the plant was unstable; the returned model is then a reduction of that closed loop.
    hierarchy : HCPEResult or None
        The whole dendrogram for the clustering methods.
    refine_mse : tuple of float or None
        Step MSE before and after pole refinement (``refine=True``).
    refine_start : str or None
        Which start won the refinement: ``"hcpe"``, ``"bt"`` or ``"spa"`` (see
        :func:`toolbox.mor.refine.refine_best`).
    refine_dc_change : float or None
        Relative change of the DC gain by the refined model (0 when kept).
    ga : GAResult or None
        The GA run (``numerator="ga"``), with its fitness history.
    step_mse, rel_step_mse : float or None
        Step-response MSE of the returned model against the original on the clustering grid,
        and the same divided by the mean square of the original's step response (1 is the
        error of the zero model). Clustering methods only.
    warnings : list of str
        The :class:`ReductionQualityWarning` messages issued for this model.
    engine : str or None
        Baselines: ``"slycot"`` (dense BT/SPA), ``"pymor"`` (low-rank Gramians, pyMOR's
        IRKA) or ``"toolbox"`` (Hankel norm, dense IRKA); see
        :func:`toolbox.mor.baselines.reduce_baseline`.
    error_bound : float or None
        BT and SPA: the a priori H-infinity error bound ``2 sum_{k>r} sigma_k``.
    dominant : DominantInfo or None
        Clustering methods on a large model (more than ``dominant.LARGE_STATES`` states, or
        sparse above ``large.DENSE_MAX``): how many dominant poles were clustered and how much
        of the step response they carry (:mod:`toolbox.mor.dominant`).
    """

    method: str
    numerator: str | None
    order: int = 0
    kept_poles: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=complex))
    stabilizing_gain: np.ndarray | None = None
    hierarchy: HCPEResult | None = None
    refine_mse: tuple[float, float] | None = None
    refine_start: str | None = None
    refine_dc_change: float | None = None
    ga: nums.GAResult | None = None
    step_mse: float | None = None
    rel_step_mse: float | None = None
    warnings: list[str] = field(default_factory=list)
    engine: str | None = None
    error_bound: float | None = None
    dominant: DominantInfo | None = None


def reduce_model(sys: control.TransferFunction | control.StateSpace,
                 order: int | Sequence[int], *, method: str = "hcpe", numerator: str = "pade",
                 full_output: bool = False, **options: Any):
    """Reduce a linear model to ``order`` states.

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace, pyMOR LTIModel, tuple, dict or path
        Continuous-time model, SISO or MIMO. ``bt``, ``spa`` and ``hankel`` also reduce
        discrete-time models, in discrete time (or convert first with
        :func:`toolbox.mor.system.d2c`). Matrices ``E x' = A x + B u``, ``y = C x + D u``
        (dense or ``scipy.sparse``) are taken as a pyMOR ``LTIModel``, a tuple
        ``(A, B, C[, D[, E]])``, a dict with those keys or a ``.mat``/``.npz`` file path
        (:func:`toolbox.mor.large.as_system`): up to 1000 states as the dense ``E^-1 A``
        form, above with ``E`` kept: ``bt``, ``spa`` and ``irka`` on pyMOR, the clustering
        methods on the dominant poles (:mod:`toolbox.mor.dominant`).
    order : int or sequence of int (list, tuple or 1-D array)
        Number of states of the reduced model, ``1 <= order < n``, for every method and for
        MIMO models too (unstable and imaginary-axis poles kept exactly count in it). A list
        or tuple of orders returns a list of models, as ``control.balred`` does; the
        clustering hierarchy is then built once.
    method : {"hcpe", "euclid", "bt", "spa", "hankel", "irka", "truncate", "matchdc"}
        HC-PE pole clustering (step-MSE similarity), the same hierarchy with Euclidean
        distance, balanced truncation, singular perturbation (DC-matching balanced
        residualisation), optimal Hankel-norm approximation, or IRKA (H2-optimal).
        ``"truncate"`` and ``"matchdc"`` are python-control's names for ``bt`` and ``spa``.
    numerator : {"pade", "ga", "ls"}
        Numerator for the clustering methods: time-moment matching, a genetic algorithm
        (scipy differential evolution), or the exact least-squares step-MSE numerator. For
        MIMO models the poles of the level are kept and the input and output weights of each
        pole (rank-one residues) are fitted by alternating least squares on the step MSE,
        started from the chosen numerator, so the model has exactly ``order`` states.
    full_output : bool
        Also return a :class:`ReductionInfo` (a list of ``(model, info)`` for several orders).
    **options
        Clustering methods: ``center`` ("improved" | "idm" | "modified"), ``t`` (uniform
        grid from 0),
        ``refine`` (bool, with ``numerator="ls"``), ``feedthrough`` (bool, with "ls"),
        ``ga_init`` ("semi-random" | "random"), ``seed``, ``popsize`` (>= 1), ``maxiter``
        (>= 1, GA), ``stabilize`` (None: keep unstable poles and reduce the stable part;
        "lqr" or a gain K: reduce the closed loop under ``u = -K x + v``), ``max_units``
        (>= 2), ``progress_bar``. ``irka``: ``tol``, ``maxiter``, ``seed``.

    Returns
    -------
    control.TransferFunction or control.StateSpace, or a list of them
        The reduced model, of the type given, with the same input and output labels and the
        original's name plus a suffix (``"g8_hcpe-pade_r2"``), and the
        :class:`ReductionInfo` if ``full_output``.

    Raises
    ------
    TypeError, ValueError
        For a bad argument; the message names it and what is allowed.

    Warns
    -----
    ReductionQualityWarning
        A Pade or GA model that is unstable, has a relative step MSE >= 1 or a step MSE
        more than 10 % above the Pade model one order lower; ``numerator="ls"`` is the
        remedy.

    Examples
    --------
    >>> import control
    >>> g8 = control.tf([18, 514, 5982, 36380, 122664, 222088, 185760, 40320],
    ...                 [1, 36, 546, 4536, 22449, 67284, 118124, 109584, 40320], name="g8")
    >>> g2 = reduce_model(g8, 2)
    >>> round(float(control.dcgain(g2)), 10), g2.name
    (1.0, 'g8_hcpe-pade_r2')
    >>> [m.nstates for m in reduce_model(control.ss(g8), [2, 3], method="truncate")]
    [2, 3]
    """
    method = ALIASES.get(method, method) if isinstance(method, str) else method
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS + tuple(ALIASES)}, got {method!r}")
    if numerator not in nums.NUMERATORS:
        raise ValueError(f"numerator must be one of {nums.NUMERATORS}, got {numerator!r}")
    allowed = _CLUSTER_OPTIONS if method in CLUSTERING else _BASELINE_OPTIONS[method]
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise TypeError(f"option(s) {unknown} not accepted by method={method!r}; "
                        f"allowed: {sorted(allowed) or 'none'}")
    if method in BASELINES and numerator != "pade":
        raise ValueError(f"numerator={numerator!r} applies to the clustering methods "
                         f"{CLUSTERING} only, not to method={method!r}")
    _check_counts(options, method)
    if large.is_matrix_input(sys):
        sys = large.as_system(sys)
        if not isinstance(sys, control.StateSpace):
            if method in CLUSTERING:
                return _cluster_large(sys, order, method, numerator, full_output, options)
            return _reduce_large(sys, order, method, full_output, options)
    ss = as_statespace(sys)
    if method in CLUSTERING and ss.nstates > dominant.LARGE_STATES and not is_discrete(ss):
        return _cluster_large(ss, order, method, numerator, full_output, options)
    several = isinstance(order, (list, tuple, np.ndarray))
    if several:
        order = [o.item() if isinstance(o, np.generic) else o for o in np.ravel(order)
                 ] if isinstance(order, np.ndarray) else list(order)
    if several and not order:
        raise ValueError("order: an empty list; give an int or a non-empty list of ints")
    orders = [check_order(o, ss.nstates) for o in (order if several else [order])]

    if method in BASELINES:
        if method == "irka" and is_discrete(ss):
            raise ValueError("sys is discrete-time; method='irka' is continuous-time only "
                             "(use 'bt', 'spa' or 'hankel' for discrete models)")
        kept = np.linalg.eigvals(ss.A)
        kept = kept[kept_mask(kept)] if not is_discrete(ss) else kept[np.abs(kept) >= 1]
        out = []
        for r in orders:
            red, binfo = baselines.reduce_baseline(ss, r, method, **options)
            out.append((red, ReductionInfo(method=method, numerator=None, order=red.nstates,
                                           kept_poles=kept, engine=binfo.engine,
                                           error_bound=binfo.error_bound)))
    else:
        out = _cluster(ss, orders, method, numerator, **options)
    out = [(_like(red, sys, _tag(method, numerator, options), info.order), info)
           for red, info in out]
    if not full_output:
        out = [red for red, _ in out]
    return out if several else out[0]


def _cluster_large(sys: Any, order: int | Sequence[int], method: str, numerator: str,
                   full_output: bool, options: dict):
    """HC-PE of a large model on its dominant poles (:mod:`toolbox.mor.dominant`)."""
    options = dict(options)
    if options.pop("stabilize", None) is not None:
        raise ValueError("stabilize applies to dense models only; a large model must be "
                         "asymptotically stable for the dominant-pole path")
    prep = dominant.prepare_large(sys, t=options.pop("t", None))
    several = isinstance(order, (list, tuple, np.ndarray))
    orders = [check_order(o, prep.n) for o in (np.ravel(order).tolist() if several
                                               else [order])]
    if not orders:
        raise ValueError("order: an empty list; give an int or a non-empty list of ints")
    if max(orders) > prep.units.size + np.sum(prep.units.imag != 0):
        raise ValueError(f"order must be at most the {prep.ss.nstates} states of the "
                         f"{prep.dominant.poles_considered} dominant poles found; got "
                         f"{max(orders)}")
    base = prep.sparse.name if prep.sparse.name not in ("sys", "LTIModel", "None") else ""
    tag = _tag(method, numerator, options)
    out = []
    for red, info in _cluster(prep, orders, method, numerator, **options):
        info.dominant = prep.dominant
        red = control.ss(red.A, red.B, red.C, red.D,
                         name=f"{base}_{tag}_r{info.order}" if base else f"{tag}_r{info.order}")
        out.append((red, info) if full_output else red)
    return out if several else out[0]


def _reduce_large(lti: Any, order: int | Sequence[int], method: str, full_output: bool,
                  options: dict):
    """A large sparse or descriptor model (a pyMOR ``LTIModel``): the pyMOR baselines."""
    if method not in ("bt", "spa", "irka"):
        raise ValueError(f"method={method!r} needs a dense model of at most {large.DENSE_MAX} "
                         "states; for a larger sparse or descriptor model the allowed methods "
                         "are 'bt', 'spa', 'irka', 'hcpe' and 'euclid'")
    several = isinstance(order, (list, tuple, np.ndarray))
    orders = [check_order(o, lti.order) for o in (np.ravel(order).tolist() if several
                                                  else [order])]
    if not orders:
        raise ValueError("order: an empty list; give an int or a non-empty list of ints")
    base = "" if lti.name in (None, "LTIModel") else str(lti.name)
    out = []
    for r in orders:
        red, binfo = baselines.reduce_baseline(lti, r, method, **options)
        red.name = f"{base}_{method}_r{r}" if base else f"{method}_r{r}"
        info = ReductionInfo(method=method, numerator=None, order=red.nstates,
                             engine=binfo.engine, error_bound=binfo.error_bound,
                             warnings=list(binfo.warnings))
        out.append((red, info) if full_output else red)
    return out if several else out[0]


def _check_counts(options: dict, method: str) -> None:
    """``popsize``, ``maxiter`` >= 1 and ``max_units`` >= 2, as integers."""
    for key, low in (("popsize", 1), ("maxiter", 1), ("max_units", 2)):
        if key not in options:
            continue
        value = options[key]
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{key} must be an integer >= {low}, got {value!r} "
                            f"({type(value).__name__})")
        if value < low:
            raise ValueError(f"{key} must be an integer >= {low}, got {value}")


def _tag(method: str, numerator: str, options: dict) -> str:
    if method in BASELINES:
        return method
    tag = f"{method}-{numerator}"
    if options.get("refine"):
        tag += "-refine"
    if options.get("feedthrough"):
        tag += "+d"
    return tag


def _cluster(ss: control.StateSpace, orders: list[int], method: str, numerator: str, *,
             refine: bool = False, ga_init: str = "semi-random", seed: int = 0,
             popsize: int = 20, maxiter: int = 400, feedthrough: bool = False,
             **hc_options: Any) -> list[tuple[control.StateSpace, ReductionInfo]]:
    if refine and numerator != "ls":
        raise ValueError("refine=True needs numerator='ls' (the pole refinement optimises "
                         "the least-squares numerator's MSE)")
    if ga_init not in nums.GA_INITS:
        raise ValueError(f"ga_init must be one of {nums.GA_INITS}, got {ga_init!r}")
    res = hcpe(ss, numerator=numerator, method=method, feedthrough=feedthrough,
               min_order=min(orders), **hc_options)
    n_kept = res.prep.n_kept
    out = []
    for order in orders:
        if n_kept >= order:
            raise ValueError(f"order must exceed the {n_kept} unstable or imaginary-axis "
                             f"poles, which are always kept; got {order}")
        info = ReductionInfo(method=method, numerator=numerator, order=order,
                             kept_poles=res.kept_poles, stabilizing_gain=res.stabilizing_gain,
                             hierarchy=res)
        if numerator == "ga":
            n_par = res.level(order).theta.size
            if popsize * n_par < 5:
                raise ValueError(f"popsize={popsize} gives a GA population of "
                                 f"{popsize * n_par} for {n_par} numerator parameter(s); "
                                 f"scipy's differential evolution needs at least 5, so "
                                 f"popsize >= {-(-5 // n_par)}")
            model, info.ga = res.ga(order, init=ga_init, seed=seed, popsize=popsize,
                                    maxiter=maxiter)
        elif refine:
            ref = refine_best(res, order, feedthrough=feedthrough)
            model, info.refine_mse = ref.model, (ref.mse_start, ref.mse)
            info.refine_start, info.refine_dc_change = ref.start, ref.dc_change
            if model.nstates > order:
                # MIMO: the refinement is scored with a numerator per channel; realised with
                # exactly `order` states it must still beat the level's model, BT and SPA.
                start = res.model(order)
                cands = {"refined": res.exact_order(model, order), "hcpe": start}
                for name, fn in (("bt", baselines.balanced_truncation),
                                 ("spa", baselines.singular_perturbation)):
                    try:
                        cands.setdefault(name, fn(res.prep.ss, order))
                    except ValueError:
                        continue
                best = min(cands, key=lambda k: _errors(res, cands[k])[0])
                model = cands[best]
                info.refine_start = ref.start if best == "refined" else best
                info.refine_mse = (_errors(res, start)[0], _errors(res, model)[0])
        else:
            model = res.model(order)
        model = res.exact_order(model, order)
        info.step_mse, info.rel_step_mse = _errors(res, model)
        if numerator in ("pade", "ga"):
            _check_quality(res, model, order, numerator, info, method)
        out.append((model, info))
    return out


def _errors(res: HCPEResult, model: control.StateSpace) -> tuple[float, float]:
    """Step MSE of ``model`` against the original on the clustering grid, and relative."""
    prep = res.prep
    y = step_response(*(np.asarray(getattr(model, k), dtype=float) for k in "ABCD"), prep.t)
    with np.errstate(over="ignore", invalid="ignore"):
        mse = float(np.mean((y - prep.y) ** 2))
    scale = float(np.mean(prep.y ** 2))
    mse = mse if np.isfinite(mse) else np.inf
    return mse, (mse / scale if scale > 0 else np.inf)


def _check_quality(res: HCPEResult, model: control.StateSpace, order: int, numerator: str,
                   info: ReductionInfo, method: str) -> None:
    problems = []
    n_new = int(np.sum(kept_mask(np.linalg.eigvals(model.A)))) - res.prep.n_kept
    if n_new > 0:
        problems.append(f"it has {n_new} unstable pole(s) the original does not have")
    if info.rel_step_mse >= 1:
        problems.append(f"its relative step MSE is {info.rel_step_mse:.3g} (>= 1: worse than "
                        "the zero model)")
    if order - 1 > res.prep.n_kept:
        try:
            lower = _errors(res, res.exact_order(res.model(order - 1), order - 1))[0]
        except ValueError:
            lower = None
        if lower is not None and info.step_mse > LOWER_ORDER_MARGIN * lower:
            problems.append(f"its step MSE {info.step_mse:.3e} is above the {lower:.3e} of the "
                            f"Pade model of order {order - 1}")
    if not problems:
        return
    text = (f"{method}-{numerator} at order {order}: " + "; ".join(problems)
            + ". Use numerator='ls' (optionally with refine=True) for the least-squares "
            "step-MSE numerator")
    info.warnings.append(text)
    warnings.warn(text, ReductionQualityWarning, stacklevel=4)


def _name(sys: control.StateSpace | control.TransferFunction, tag: str, order: int) -> str:
    base = str(sys.name).split("$")[0]
    suffix = f"{tag}_r{order}"
    return suffix if not base or _DEFAULT_NAME.fullmatch(base) else f"{base}_{suffix}"


def _like(red: control.StateSpace, sys: control.StateSpace | control.TransferFunction,
          tag: str, order: int):
    """Return ``red`` as the type of ``sys`` with ``sys``'s labels, sampling time and name."""
    name = _name(sys, tag, order)
    red = control.ss(red.A, red.B, red.C, red.D, sys.dt, inputs=sys.input_labels,
                     outputs=sys.output_labels, name=name)
    if isinstance(sys, control.TransferFunction):
        red = control.tf(red)
        red.name = name
    return red
