"""``toolbox linearize`` and ``toolbox simulate``: MuJoCo plants from the command line.

MuJoCo is imported only inside the commands, after ``--render`` has chosen the OpenGL backend
(:func:`toolbox.sim.video.gl_backend`), because MuJoCo reads ``MUJOCO_GL`` when it is imported.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from toolbox.base import emit_json
from toolbox.sim import video


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"--param {text!r} must look like NAME=VALUE")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--param {text!r}: {value!r} is not a number") from None
    return name, int(number) if number.is_integer() and name.endswith(("floors", "floor")) \
        else number


def twin_agreement(plant: str, sys: Any) -> dict[str, float] | None:
    """Max relative A and B errors and the unstable-eigenvalue error against the analytic twin.

    Examples
    --------
    >>> from toolbox.sim.linearize import linearize
    >>> twin_agreement("cartpole", linearize("cartpole"))["max_rel_error_A"] < 1e-6
    True
    """
    from toolbox.sim.loading import twin

    module = twin(plant)
    if module is None:
        return None
    ref = module.linearize()
    if ref.state_labels != sys.state_labels:
        return None
    rel = {m: float(np.abs(getattr(sys, m) - getattr(ref, m)).max()
                    / np.abs(getattr(ref, m)).max()) for m in "AB"}
    unstable = np.sort(ref.poles().real[ref.poles().real > 1e-6])
    mine = np.sort(sys.poles().real)[len(sys.poles()) - len(unstable):]
    eig = float(np.max(np.abs(mine - unstable) / unstable)) if unstable.size else 0.0
    return {"max_rel_error_A": rel["A"], "max_rel_error_B": rel["B"],
            "unstable_eig_rel_error": eig}


def _linearize(args: argparse.Namespace) -> int:
    from toolbox.sim.linearize import linearize, linearize_discrete

    params = dict(args.param or [])
    fun = linearize_discrete if args.discrete else linearize
    sys = fun(args.plant, **params)
    agreement = None if args.discrete or params else twin_agreement(args.plant, sys)
    poles = sys.poles()
    report = {"plant": args.plant, "dt": float(sys.dt), "states": sys.state_labels,
              "inputs": sys.input_labels, "outputs": sys.output_labels, "A": sys.A, "B": sys.B,
              "C": sys.C, "D": sys.D, "poles_real": poles.real, "poles_imag": poles.imag,
              "twin_agreement": agreement}
    if args.json:
        emit_json(report)
        return 0
    with np.printoptions(precision=4, suppress=False, linewidth=120):
        print(sys)
        print("poles:", np.sort_complex(poles))
    if agreement:
        print("agreement with the analytic twin:",
              ", ".join(f"{k} {v:.2e}" for k, v in agreement.items()))
    return 0


def _watch(args: argparse.Namespace) -> Any:
    """Run ``args.controller`` on ``args.plant`` (see :mod:`toolbox.sim.watch`)."""
    from toolbox.sim import watch

    allowed = watch.CONTROLLERS.get(args.plant)
    if allowed is None:
        raise ValueError(f"plant {args.plant!r} cannot be simulated; allowed: "
                         f"{', '.join(watch.CONTROLLERS)}")
    controller = args.controller or allowed[0]
    kind, _, folder = controller.partition(":")
    if controller not in allowed and not (kind == "agent" and folder and "agent:DIR" in allowed):
        raise ValueError(f"--controller {controller!r} is not allowed for {args.plant}; "
                         f"allowed: {', '.join(allowed)}")
    seconds = args.seconds if args.seconds is not None else (120.0 if args.plant == "arena"
                                                             else 10.0)
    if args.theta0 is not None and args.plant not in ("cartpole", "triple_pendulum"):
        raise ValueError(f"--theta0 does not apply to {args.plant} (it has no pole); allowed "
                         "with: cartpole, triple_pendulum")
    if args.plant == "diffdrive":
        return controller, watch.robot("agent" if kind == "agent" else controller,
                                       seconds=seconds, seed=args.seed, folder=folder or None)
    if args.plant == "arena":
        return controller, watch.arena(seconds=seconds, seed=args.seed)
    if kind == "agent":
        return controller, watch.hdp_agent(folder, seconds=seconds, seed=args.seed,
                                           theta0_deg=args.theta0)
    return controller, watch.lqr(args.plant, seconds=seconds, seed=args.seed,
                                 theta0_deg=args.theta0)


def _simulate(args: argparse.Namespace) -> int:
    video.check_args(args)
    controller, run = _watch(args)
    rendered = None
    if args.render:
        rendered = run.write(args.render, fps=args.fps, width=args.width, height=args.height)
    seconds = (len(run.qpos) - 1) * run.dt
    report = {"plant": args.plant, "controller": controller, "seconds": seconds,
              "seed": args.seed, **run.report, "render": rendered}
    if args.json:
        emit_json(report)
    else:
        for key, value in report.items():
            print(f"{key:18s} {value}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``linearize`` and ``simulate`` sub-commands.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> register(parser.add_subparsers(dest="command"))
    >>> parser.parse_args(["linearize", "cartpole", "--json"]).json
    True
    """
    lin = subparsers.add_parser("linearize", help="linearise a MuJoCo plant (name or MJCF file)")
    lin.add_argument("plant", help="a known plant name or an MJCF file path")
    lin.add_argument("--param", action="append", type=_param, metavar="NAME=VALUE",
                     help="a parameter of the plant's analytic twin (repeatable; default: none)")
    lin.add_argument("--discrete", action="store_true", help="discrete, one MuJoCo step")
    lin.add_argument("--json", action="store_true", help="print one JSON object")
    lin.set_defaults(func=_linearize)
    sim = subparsers.add_parser("simulate", help="run a MuJoCo closed loop (and watch it)")
    sim.add_argument("plant", help="cartpole, triple_pendulum, building, diffdrive or arena")
    sim.add_argument("--controller", default=None,
                     help="cartpole: lqr or agent:DIR (an HDP-family agent of toolbox train "
                     "cartpole --save DIR); triple_pendulum, building: lqr; diffdrive: "
                     "computed-torque, lqr or agent:DIR (a value-gradient agent of toolbox "
                     "train diffdrive --save DIR); arena: fuzzy (default: the first named)")
    sim.add_argument("--seconds", type=float, default=None,
                     help="simulated seconds (default 10; arena 120, ending at the goal)")
    sim.add_argument("--seed", type=int, default=0,
                     help="seed of the initial tilt's sign, the robot's disturbance or the "
                     "arena's start heading (default 0)")
    sim.add_argument("--theta0", type=float, default=None, metavar="DEG",
                     help="cartpole, triple_pendulum: initial tilt of the (first) pole in "
                     "degrees, signed (default: 5 degrees, sign drawn from --seed)")
    video.add_options(sim)
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.set_defaults(func=_simulate)
