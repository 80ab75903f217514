"""``toolbox reduce`` and ``toolbox compare``: model reduction from the command line."""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from toolbox.mor import large, metrics
from toolbox.mor.centres import CENTRES
from toolbox.mor.compare import ROWS, as_dicts, compare, table
from toolbox.mor.numerators import GA_INITS, NUMERATORS
from toolbox.mor.reduce import ALIASES, METHODS, reduce_model
from toolbox.mor.system import as_statespace
from toolbox.mor.timedomain import step_mse


def load_model(name: str):
    """A named benchmark (``building``, ``g8``, ``g10``) or a ``.mat``/``.npz``/``.json`` file.

    A ``.mat`` or ``.npz`` holds A, B, C (D optional, and E for a descriptor model
    ``E x' = A x + B u`` with invertible E), dense or sparse, read by
    :func:`toolbox.mor.large.as_system`: a dense ``control.StateSpace`` up to
    ``large.DENSE_MAX`` states, a pyMOR ``LTIModel`` (sparse, descriptor kept) above.
    """
    from toolbox.models import lti_benchmarks

    if name.endswith((".mat", ".npz")):
        return large.as_system(name, name=f"MODEL file {name!r}")
    if name.endswith(".json"):
        if not os.path.exists(name):
            raise FileNotFoundError(f"MODEL file {name!r} does not exist")
        return lti_benchmarks.load_file(name)
    if name not in lti_benchmarks.NAMES:
        raise ValueError(f"MODEL must be one of {lti_benchmarks.NAMES} or a .mat/.npz/.json "
                         f"file, got {name!r}")
    return lti_benchmarks.load(name)


def parse_orders(text: str) -> list[int]:
    """``"2..12"`` or ``"2,3,6"`` to a list of ints.

    Examples
    --------
    >>> parse_orders("2..4"), parse_orders("2,6")
    ([2, 3, 4], [2, 6])
    """
    try:
        if ".." in text:
            lo, hi = (int(x) for x in text.split(".."))
            orders = list(range(lo, hi + 1))
        else:
            orders = [int(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"--orders must look like 2..12 or 2,3,6, got {text!r}") from None
    if not orders or min(orders) < 1:
        raise ValueError(f"--orders must be positive integers, got {text!r}")
    return orders


def _grid(args) -> np.ndarray | None:
    if args.t_final is None:
        return None
    if not args.t_final > 0 or args.points < 2:
        raise ValueError("--t-final must be > 0 and --points >= 2")
    from toolbox.base import check_memory

    check_memory("--points", args.points, 3 * 8 * args.points)  # the grid, two step responses
    return np.linspace(0.0, args.t_final, args.points)


def _reduce(args) -> int:
    sys = load_model(args.model)
    if large.is_matrix_input(sys):
        return _reduce_large(args, sys)
    ss = as_statespace(sys, "MODEL")
    ss.name = str(sys.name).split("$")[0]
    method = ALIASES.get(args.method, args.method)
    _refuse_unused(args, method)
    options: dict = {}
    if method in ("hcpe", "euclid"):
        options = {"center": args.center or "improved", "seed": args.seed,
                   "ga_init": args.ga_init or "semi-random", "refine": args.refine,
                   "feedthrough": args.feedthrough, "max_units": args.max_units or 40}
        if args.numerator == "ga":
            options.update(popsize=args.popsize or 20,
                           maxiter=400 if args.maxiter is None else args.maxiter)
        if args.stabilize:
            options["stabilize"] = "lqr"
        if args.t_final is not None:
            options["t"] = _grid(args)
    elif method == "irka":
        options = {"seed": args.seed}
    t0 = time.perf_counter()
    red, info = reduce_model(ss, args.order, method=method, numerator=args.numerator,
                             full_output=True, **options)
    wall = time.perf_counter() - t0
    grid = info.hierarchy.prep.t if info.hierarchy is not None else _grid(args)
    reference = info.hierarchy.original if info.hierarchy is not None else ss
    out = {
        "model": args.model, "order": red.nstates, "method": method,
        "numerator": info.numerator, "name": red.name,
        "poles": [[p.real, p.imag] for p in red.poles()],
        "kept_poles": [[p.real, p.imag] for p in info.kept_poles],
        "A": red.A, "B": red.B, "C": red.C, "D": red.D,
        "step_mse": step_mse(reference, red, grid),
        "rel_step_mse": info.rel_step_mse,
        "hinf": metrics.hinf_error(reference, red) if metrics.is_stable(reference) else None,
        "stable": metrics.is_stable(red),
        "stabilizing_gain": info.stabilizing_gain, "warnings": info.warnings, "wall_s": wall,
    }
    if info.refine_mse is not None:
        out["refine_mse"] = list(info.refine_mse)
    if args.plot:
        _plot(args.plot, reference, red, grid)
        out["plot"] = args.plot
    if args.json:
        from toolbox.base import emit_json

        emit_json(out)
        return 0
    print(f"{args.model}: {ss.nstates} states -> {red.nstates} states ({red.name}) with "
          f"{method}" + (f", {info.numerator} numerator" if info.numerator else ""))
    if info.stabilizing_gain is not None:
        print("  the plant was unstable: the closed loop under u = -Kx + v was reduced")
    elif info.kept_poles.size:
        print(f"  {info.kept_poles.size} unstable or imaginary-axis pole(s) kept exactly: "
              + ", ".join(f"{p:.4g}" for p in info.kept_poles))
    print(f"  step MSE {out['step_mse']:.4e}   H-inf error "
          f"{out['hinf'] if out['hinf'] is None else format(out['hinf'], '.4e')}   "
          f"stable {out['stable']}   {wall:.2f} s")
    print(f"  poles ({red.nstates}): " + ", ".join(f"{p:.4g}" for p in red.poles()))
    if args.plot:
        print(f"  plot written to {args.plot}")
    return 0


def _reduce_large(args, lti) -> int:
    """A large sparse or descriptor model: pyMOR's baselines, errors from the bound only."""
    method = ALIASES.get(args.method, args.method)
    _refuse_unused(args, method)
    t0 = time.perf_counter()
    red, info = reduce_model(lti, args.order, method=method, full_output=True,
                             **({"seed": args.seed} if method == "irka" else {}))
    wall = time.perf_counter() - t0
    out = {"model": args.model, "states": lti.order, "order": red.nstates, "method": method,
           "engine": info.engine, "error_bound": info.error_bound, "name": red.name,
           "poles": [[p.real, p.imag] for p in red.poles()],
           "A": red.A, "B": red.B, "C": red.C, "D": red.D, "stable": metrics.is_stable(red),
           "warnings": info.warnings, "wall_s": wall}
    if args.json:
        from toolbox.base import emit_json

        emit_json(out)
        return 0
    bound = "none" if info.error_bound is None else format(info.error_bound, ".4e")
    print(f"{args.model}: {lti.order} states -> {red.nstates} states ({red.name}) with "
          f"{method} on {info.engine}")
    print(f"  a priori H-inf error bound {bound}   stable {out['stable']}   {wall:.2f} s")
    print(f"  poles ({red.nstates}): " + ", ".join(f"{p:.4g}" for p in red.poles()))
    return 0


def _refuse_unused(args, method: str) -> None:
    """Options that would have no effect with this method or numerator are refused."""
    clustering = method in ("hcpe", "euclid")
    for flag, value, applies in (
            ("--center", args.center, clustering), ("--max-units", args.max_units, clustering),
            ("--stabilize", args.stabilize or None, clustering),
            ("--popsize", args.popsize, clustering and args.numerator == "ga"),
            ("--maxiter", args.maxiter, clustering and args.numerator == "ga"),
            ("--ga-init", args.ga_init, clustering and args.numerator == "ga")):
        if value is not None and not applies:
            raise ValueError(f"{flag} applies to --method hcpe/euclid"
                             + (" with --numerator ga" if flag in ("--popsize", "--maxiter",
                                                                   "--ga-init") else "")
                             + f", not to --method {method} --numerator {args.numerator}")


def _plot(path: str, sys, sysr, grid) -> None:
    from toolbox.mor.plots import step_comparison

    t = grid if grid is not None else np.linspace(0, 10, 2001)
    step_comparison(sys, [sysr], t).savefig(path, dpi=120)


def _compare(args) -> int:
    sys = load_model(args.model)
    if large.is_matrix_input(sys):
        raise ValueError(f"MODEL {args.model!r} has {sys.order} states: compare needs a dense "
                         f"model of at most {large.DENSE_MAX} states; use reduce --method "
                         "bt/spa/irka for it")
    orders = parse_orders(args.orders)
    methods = args.methods.split(",") if args.methods else list(ROWS)
    rows = compare(sys, orders, methods=methods, t=_grid(args), center=args.center or "improved",
                   seed=args.seed)
    if args.json:
        from toolbox.base import emit_json

        emit_json({"model": args.model, "orders": orders, "rows": as_dicts(rows)})
        return 0
    for value in ("step_mse", "step_ise", "h2", "hinf", "stable", "wall_s"):
        print(f"\n{value} ({args.model})\n" + table(rows, value))
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", metavar="MODEL",
                   help="building, g8, g10, or a .mat/.npz (A, B, C, optional D and "
                        "invertible descriptor E; dense or sparse) / .json (num, den) file")
    p.add_argument("--center", choices=CENTRES, default=None,
                   help="cluster-centre rule of the clustering methods (default: improved)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the GA and of IRKA (default: %(default)s)")
    p.add_argument("--t-final", type=float, default=None,
                   help="step-response horizon in s (default: 5 time constants of the "
                        "slowest stable pole)")
    p.add_argument("--points", type=int, default=2001,
                   help="step-response grid points (default: %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object (default: off)")


def register(sub) -> None:
    """Add the ``reduce`` and ``compare`` sub-commands."""
    p = sub.add_parser("reduce", help="reduce a linear model to ORDER states")
    _common(p)
    p.add_argument("--order", type=int, required=True,
                   help="number of states of the reduced model, MIMO too; kept unstable and "
                        "imaginary-axis poles count (required)")
    p.add_argument("--method", choices=METHODS + tuple(ALIASES), default="hcpe",
                   help="reduction method; truncate = bt and matchdc = spa, as in "
                        "control.balred (default: %(default)s)")
    p.add_argument("--numerator", choices=NUMERATORS, default="pade",
                   help="numerator of the clustering methods (default: %(default)s)")
    p.add_argument("--ga-init", choices=GA_INITS, default=None,
                   help="GA initial population (with --numerator ga; default: semi-random)")
    p.add_argument("--popsize", type=int, default=None,
                   help="GA population per parameter (with --numerator ga; default: 20)")
    p.add_argument("--maxiter", type=int, default=None,
                   help="GA generations (with --numerator ga; default: 400)")
    p.add_argument("--max-units", type=int, default=None,
                   help="above this many clustering units a pre-clustering stage runs "
                        "(clustering methods; default: 40)")
    p.add_argument("--refine", action="store_true",
                   help="refine poles (with --numerator ls; default: off)")
    p.add_argument("--feedthrough", action="store_true",
                   help="fit a direct term (with --numerator ls; default: off)")
    p.add_argument("--stabilize", action="store_true",
                   help="reduce the LQR closed loop of an unstable plant instead of keeping "
                        "its unstable poles (default: off)")
    p.add_argument("--plot", metavar="FILE",
                   help="write a step-response comparison figure (default: none)")
    p.set_defaults(func=_reduce)

    p = sub.add_parser("compare", help="every reduction method side by side")
    _common(p)
    p.add_argument("--orders", default="2..12",
                   help="orders (states), e.g. 2..12 or 2,3,6 (default: %(default)s)")
    p.add_argument("--methods", default=None,
                   help=f"comma list from {','.join(ROWS)} (default: all)")
    p.set_defaults(func=_compare)
