"""``toolbox lqr-check PLANT --order R``: reduced models of a MuJoCo plant checked against LQR.

For ``triple_pendulum``: open- and closed-loop poles, the per-output step MSE of every reduction
method at order ``R``, the MuJoCo tracking error at the set-points 4, 6 and 10 m under the LQR,
and whether the outer-loop servo designed on the ``--method``/``--numerator`` model stabilises
the full linear loop and keeps MuJoCo upright. For ``building``: the same poles and MSEs, and the
LQR vibration suppressor designed on the chosen reduced model against the full-model LQR under
an impulse load (full linear and MuJoCo). See ``toolbox.experiments.reduced_plants``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from toolbox.base import budget, emit_json
from toolbox.experiments import reduced_plants as rp
from toolbox.mor.numerators import NUMERATORS
from toolbox.mor.reduce import BASELINES, CLUSTERING, METHODS
from toolbox.sim import video

PLANTS = ("triple_pendulum", "building")


def row_name(method: str, numerator: str) -> str:
    """The comparison-row name of a ``reduce_model`` method and numerator.

    Examples
    --------
    >>> row_name("hcpe", "ls"), row_name("bt", "pade")
    ('hcpe-ls', 'bt')
    """
    if method not in METHODS:
        raise ValueError(f"--method {method!r} is not one of {', '.join(METHODS)}")
    if numerator not in NUMERATORS:
        raise ValueError(f"--numerator {numerator!r} is not one of {', '.join(NUMERATORS)}")
    if method in BASELINES:
        if numerator != "pade":
            raise ValueError(f"--numerator {numerator!r} applies to the clustering methods "
                             f"({', '.join(CLUSTERING)}), not to --method {method!r}")
        return method
    if method == "euclid" and numerator != "pade":
        raise ValueError("--method euclid is the Pade-numerator baseline; use --numerator pade")
    return f"{method}-{numerator}"


def check(plant: str, order: int, method: str = "hcpe", numerator: str = "pade", *,
          seed: int = 0, fast: bool = False, progress_bar: bool | None = None) -> dict:
    """Run the check and return the JSON-ready report.

    Examples
    --------
    >>> check("cartpole", 3)
    Traceback (most recent call last):
    ...
    ValueError: PLANT 'cartpole' is not one of triple_pendulum, building
    """
    if plant not in PLANTS:
        raise ValueError(f"PLANT {plant!r} is not one of {', '.join(PLANTS)}")
    name = row_name(method, numerator)
    n_states = 8 if plant == "triple_pendulum" else 48
    if not 1 <= order < n_states:
        raise ValueError(f"--order {order} must be in 1..{n_states - 1} for {plant}")
    methods = rp.METHODS if plant == "triple_pendulum" else rp.BUILDING_METHODS
    fun = rp.pendulum_check if plant == "triple_pendulum" else rp.building_check
    return fun(order, name, methods=methods, fast=fast, seed=seed, progress_bar=progress_bar)


def _print(report: dict) -> None:
    fmt = lambda p: f"{p.real:.4f}{p.imag:+.4f}j"
    print(f"{report['plant']}: order {report['order']}, controller on {report['controller_model']}")
    print("open-loop poles:  ", ", ".join(fmt(p) for p in np.sort_complex(
        report["open_loop_poles"])))
    print("closed-loop poles:", ", ".join(fmt(p) for p in np.sort_complex(
        report["closed_loop_poles"])))
    outputs = report["outputs"]
    print("step MSE per output: " + " | ".join(outputs))
    for k, v in report["step_mse_per_output"].items():
        print(f"  {k:16s}" + " ".join(f"{x:10.3e}" for x in v))
    for key in ("mujoco_tracking", "servo_mujoco", "impulse"):
        if key in report:
            print(f"{key}:")
            for k, v in report[key].items():
                print(f"  {k}: {v}")
    for key in ("servo_stabilises_full_linear", "servo_keeps_mujoco_upright",
                "reduced_lqr_stabilises_full_linear", "reduced_lqr_mujoco_decays", "render"):
        if key in report:
            print(f"{key}: {report[key]}")


def servo_watch(order: int, method: str = "hcpe", numerator: str = "pade", *, seed: int = 0,
                fast: bool = False) -> Any:
    """The MuJoCo run ``--render`` shows: the servo designed on the ``method``/``numerator``
    model of order ``order`` moving the triple pendulum's cart to the largest set-point (the
    run of ``servo_mujoco`` in the report), as a :class:`toolbox.sim.watch.Watch` seen by the
    camera that follows the centre of mass.

    Examples
    --------
    >>> w = servo_watch(3, "bt", fast=True)
    >>> w.qpos.shape[1], w.camera, round(float(w.qpos[-1, 0]))
    (4, 'follow', 10)
    """
    from toolbox import lqr
    from toolbox.sim.loading import load_model
    from toolbox.sim.watch import Watch

    name = row_name(method, numerator)
    pl = rp.pendulum_loop()
    model = rp.reduce_all(pl.loop, order, [name], t=rp.PENDULUM_GRID, seed=seed,
                          ga_maxiter=20 if fast else 100, progress_bar=False)[name]
    servo = lqr.servo_controller(model, "x", **rp.SERVO)
    setpoint = max(rp.SETPOINTS)
    run = rp.mujoco_pendulum(pl.gain, pl.prefilter, setpoint=setpoint,
                             seconds=(8.0 if fast else 12.0) + 3, servo=servo)
    return Watch(load_model("triple_pendulum"), run.y, float(run.t[1] - run.t[0]),
                 {"setpoint": setpoint, "upright": run.upright}, camera="follow")


def _run(args: argparse.Namespace) -> int:
    fast = args.fast or budget().fast
    if args.render and args.plant != "triple_pendulum":
        raise ValueError(f"--render applies to triple_pendulum, not {args.plant!r} (the "
                         "building's storey drifts are millimetres on 8 floors: nothing to see)")
    video.check_args(args)
    report = check(args.plant, args.order, args.method, args.numerator, seed=args.seed,
                   fast=fast, progress_bar=False if args.json else None)
    if args.render:
        watched = servo_watch(args.order, args.method, args.numerator, seed=args.seed, fast=fast)
        report["render"] = {**watched.write(args.render, fps=args.fps, width=args.width,
                                            height=args.height), **watched.report}
    if args.json:
        emit_json(report)
    else:
        _print(report)
    return 0


def register(sub) -> None:
    """Add the ``lqr-check`` sub-command."""
    p = sub.add_parser("lqr-check", help="reduce a MuJoCo plant, check the reduced models "
                       "against LQR, the full linear model and MuJoCo")
    p.add_argument("plant", metavar="PLANT", help=f"one of {', '.join(PLANTS)}")
    p.add_argument("--order", type=int, required=True, help="reduced order R")
    p.add_argument("--method", default="hcpe", help=f"model for the controller design: one of "
                   f"{', '.join(METHODS)} (default hcpe)")
    p.add_argument("--numerator", default="pade",
                   help=f"numerator for hcpe: one of {', '.join(NUMERATORS)} (default pade)")
    p.add_argument("--seed", type=int, default=0, help="seed of the GA and IRKA")
    p.add_argument("--fast", action="store_true", help="small budgets (also TOOLBOX_FAST=1)")
    video.add_options(p, "the servo's MuJoCo run to the 10 m set-point (triple_pendulum)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)
