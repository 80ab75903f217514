"""``toolbox train PLANT`` and ``toolbox evaluate DIR``: the HDP family from the command line.

Examples
--------
>>> import argparse
>>> parser = argparse.ArgumentParser()
>>> register(parser.add_subparsers(dest="command"))
>>> args = parser.parse_args(["train", "cartpole", "--algo", "nshdp", "--lambda", "0.9"])
>>> args.algo, args.lam
('nshdp', 0.9)

``train`` is one command for every learner: :func:`family_of` hands maze plants to
:mod:`toolbox.mazes.cli` and value-gradient algorithms to :mod:`toolbox.vgl.cli`, whose
``train_command(args)`` read the same parsed options (refusing, with :func:`refuse_options`,
those they do not use); ``evaluate`` reads the family from the saved folder.
"""

from __future__ import annotations

import argparse
import importlib
import math
from typing import Any

from toolbox.adp import ALGORITHMS, io, make_agent, make_config, runner, tasks
from toolbox.adp.common import check_fraction
from toolbox.adp.noise import Noise

_LAMBDA_ALGOS = ("hdp-lambda", "nshdp")

#: Algorithms of the value-gradient family (:mod:`toolbox.vgl`); ``train`` hands them over.
VGL_ALGOS = ("dhp", "vgl", "nsvgl", "snvgl", "torque")
#: Plants whose ``train`` is the mazes' (:mod:`toolbox.mazes.cli`), whatever the algorithm.
MAZE_PLANTS = ("maze2d", "maze3d")

#: ``train`` options by destination name -> flag, for :func:`refuse_options`.
OPTION_FLAGS = {"lam": "--lambda", "gamma": "--gamma", "lr_critic": "--lr-critic",
                "lr_actor": "--lr-actor", "runs": "--runs", "noise": "--noise",
                "success_steps": "--success-steps", "max_trials": "--max-trials",
                "episodes": "--episodes", "layout": "--layout", "planning_steps": "--planning-steps",
                "net": "--net", "no_theta": "--no-theta", "rho": "--rho",
                "iterations": "--iterations", "save": "--save", "engine": "--engine"}

#: The options the HDP family (this module) reads.
HDP_OPTIONS = ("lam", "gamma", "lr_critic", "lr_actor", "runs", "noise", "success_steps",
               "max_trials", "save", "engine")


def refuse_options(args: argparse.Namespace, allowed: tuple[str, ...], family: str) -> None:
    """Raise ``ValueError`` naming the first ``train`` option given that ``family`` does not read.

    Examples
    --------
    >>> ns = argparse.Namespace(**{k: None for k in OPTION_FLAGS})
    >>> ns.net = "tsrnf"
    >>> refuse_options(ns, HDP_OPTIONS, "the HDP family")
    Traceback (most recent call last):
    ...
    ValueError: --net does not apply to the HDP family; allowed here: --lambda, --gamma, ...
    """
    for dest, flag in OPTION_FLAGS.items():
        value = getattr(args, dest, None)
        if dest not in allowed and value not in (None, False):
            names = [OPTION_FLAGS[a] for a in allowed]
            shown = ", ".join(names[:2]) + (", ..." if len(names) > 2 else "")
            raise ValueError(f"{flag} does not apply to {family}; allowed here: {shown}")


def family_of(plant: str, algo: str) -> str | None:
    """The module that trains ``algo`` on ``plant``: ``None`` for the HDP family (this module).

    Examples
    --------
    >>> family_of("maze2d", "hdp"), family_of("diffdrive", "vgl"), family_of("cartpole", "adhdp")
    ('toolbox.mazes.cli', 'toolbox.vgl.cli', None)
    """
    if plant in MAZE_PLANTS:
        return "toolbox.mazes.cli"
    if algo in VGL_ALGOS:
        return "toolbox.vgl.cli"
    return None


def register(subparsers: Any) -> None:
    """Add ``train``, ``sweep`` and ``evaluate`` to the ``toolbox`` sub-command parsers.

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> register(sub)
    >>> sorted(sub.choices)
    ['evaluate', 'sweep', 'train']
    """
    train = subparsers.add_parser(
        "train", help="train learners batched over runs: HDP family, value-gradient family, mazes")
    train.add_argument("plant", help=f"plant/task; HDP family: {', '.join(tasks.KNOWN)}; "
                       "value-gradient family: diffdrive, mjcf:diffdrive; mazes: maze2d, maze3d")
    train.add_argument("--algo", required=True,
                       help=f"HDP family: {', '.join(ALGORITHMS)}; value-gradient: "
                       f"{', '.join(VGL_ALGOS)}; mazes: also sarsa, sarsa-lambda, q, q-lambda, dyna-q")
    train.add_argument("--lambda", dest="lam", type=float, default=None,
                       help="trace parameter in [0, 1] (default 0.95 where it applies)")
    train.add_argument("--gamma", type=float, default=None, help="discount in (0, 1]")
    train.add_argument("--lr-critic", type=float, default=None)
    train.add_argument("--lr-actor", type=float, default=None)
    train.add_argument("--runs", type=int, default=None, help="independent runs (default 100)")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--noise", default=None,
                       help="e.g. actuator:0.05, sensor:0.1, sensor-gauss:0.1 (comma-separated)")
    train.add_argument("--success-steps", type=int, default=None,
                       help="balance tasks: a trial this long is a success (default 1000)")
    train.add_argument("--max-trials", type=int, default=None,
                       help="balance tasks: most trials; episode tasks: episodes (default 1000)")
    train.add_argument("--episodes", type=int, default=None, help="mazes: episodes per run")
    train.add_argument("--layout", default=None, help="mazes: a text or JSON layout file")
    train.add_argument("--planning-steps", type=int, default=None,
                       help="mazes: model-based planning steps per real step (dyna-q)")
    train.add_argument("--net", default=None,
                       help="value-gradient family: mlp, fnn, rnf, tsrnf (default mlp)")
    train.add_argument("--no-theta", action="store_true",
                       help="value-gradient family: recurrent nets without the feedback theta")
    train.add_argument("--rho", type=float, default=None,
                       help="value-gradient family: friction/disturbance level")
    train.add_argument("--iterations", type=int, default=None,
                       help="value-gradient family: training iterations")
    train.add_argument("--engine", choices=("torch", "casadi"), default=None,
                       help="torch (default) or casadi: value-gradient family, the same "
                       "algorithm as one CasADi function per iteration; adhdp, nshdp, grhdp, "
                       "the internal cycles compiled and run only for the runs that need them")
    train.add_argument("--json", action="store_true", help="print one JSON object")
    train.add_argument("--save", metavar="DIR", default=None, help="save the trained agents")
    train.set_defaults(func=_train)

    sweep = subparsers.add_parser(
        "sweep", help="many HDP-family trainings (algorithms x noise x seeds) on all cores or Dask")
    sweep.add_argument("plant", help=f"plant/task: {', '.join(tasks.KNOWN)}")
    sweep.add_argument("--algos", required=True, help=f"comma-separated: {', '.join(ALGORITHMS)}")
    sweep.add_argument("--noise", action="append", default=None,
                       help="a noise condition; repeat for several (default: none)")
    sweep.add_argument("--seeds", default="0", help="comma-separated seeds (default 0)")
    sweep.add_argument("--lambda", dest="lam", type=float, default=None,
                       help="trace parameter for hdp-lambda and nshdp (default 0.95)")
    sweep.add_argument("--runs", type=int, default=100)
    sweep.add_argument("--success-steps", type=int, default=1000)
    sweep.add_argument("--max-trials", type=int, default=1000)
    sweep.add_argument("--max-steps", type=int, default=None,
                       help="budget of batched steps per cell; runs still learning then count as "
                       "failed (reported as unfinished)")
    sweep.add_argument("--engine", choices=("torch", "casadi"), default=None,
                       help="adhdp, nshdp, grhdp: casadi compiles the internal cycles "
                       "(toolbox.adp.engine_casadi; default torch)")
    sweep.add_argument("--jobs", type=int, default=-1, help="parallel cells (-1: every core)")
    sweep.add_argument("--backend", default="loky", help="loky, threading or dask")
    sweep.add_argument("--scheduler", default=None,
                       help="with --backend dask: the scheduler address (default: a LocalCluster)")
    sweep.add_argument("--out", default=None,
                       help="folder of per-cell results; a rerun resumes from it")
    sweep.add_argument("--json", action="store_true", help="print one JSON object")
    sweep.set_defaults(func=_sweep)

    evaluate = subparsers.add_parser("evaluate", help="replay saved agents without learning")
    evaluate.add_argument("dir", help="folder written by toolbox train --save")
    evaluate.add_argument("--steps", type=int, default=None,
                          help="steps per run (default: the training's success steps)")
    evaluate.add_argument("--seed", type=int, default=0)
    evaluate.add_argument("--json", action="store_true")
    evaluate.set_defaults(func=_evaluate)


def config_options(args: argparse.Namespace) -> dict[str, Any]:
    """Translate the command-line options into config fields of ``args.algo``, checking them.

    Examples
    --------
    >>> ns = argparse.Namespace(algo="adhdp", lam=None, gamma=0.9, lr_critic=None, lr_actor=None)
    >>> config_options(ns)
    {'alpha': 0.9}
    """
    options: dict[str, Any] = {}
    if args.lam is not None:
        check_fraction("--lambda", args.lam)
        if args.algo not in _LAMBDA_ALGOS:
            raise ValueError(f"--lambda does not apply to --algo {args.algo}; allowed with: "
                             f"{', '.join(_LAMBDA_ALGOS)} (adhdp is HDP(0))")
        options["lam"] = args.lam
    if args.gamma is not None:
        check_fraction("--gamma", args.gamma, low_open=True)
        options["alpha" if args.algo in ("adhdp", "grhdp") else "gamma"] = args.gamma
    for flag, name in (("--lr-critic", "lr_critic"), ("--lr-actor", "lr_actor")):
        value = getattr(args, name)
        if value is not None:
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{flag}={value!r} is not allowed; allowed: a finite number > 0")
            options[name] = value
    engine = getattr(args, "engine", None)
    if engine not in (None, "torch"):
        check_engine(args.algo, engine)
        options["engine"] = engine
    return options


def check_engine(algo: str, engine: str) -> None:
    """Refuse ``--engine`` values ``algo`` cannot run.

    Examples
    --------
    >>> check_engine("hdp-lambda", "casadi")
    Traceback (most recent call last):
    ...
    ValueError: --engine casadi does not apply to --algo hdp-lambda; allowed with: adhdp, nshdp, grhdp
    """
    from toolbox.adp.engine_casadi import ALGOS, ENGINES

    if engine not in ENGINES:
        raise ValueError(f"--engine {engine!r} is not known; allowed: {', '.join(ENGINES)}")
    if engine == "casadi" and algo not in ALGOS:
        raise ValueError(f"--engine casadi does not apply to --algo {algo}; allowed with: "
                         f"{', '.join(ALGOS)}")


def _train(args: argparse.Namespace) -> int:
    family = family_of(args.plant, args.algo)
    if family is not None:
        return int(importlib.import_module(family).train_command(args) or 0)
    if args.algo not in ALGORITHMS:
        raise ValueError(f"--algo {args.algo!r} is not known; allowed: "
                         f"{', '.join(ALGORITHMS + VGL_ALGOS)}")
    refuse_options(args, HDP_OPTIONS, "the HDP family")
    args.runs = 100 if args.runs is None else args.runs
    args.success_steps = 1000 if args.success_steps is None else args.success_steps
    args.max_trials = 1000 if args.max_trials is None else args.max_trials
    options = config_options(args)
    noise = Noise.parse(args.noise or "none")
    task = tasks.make(args.plant)
    agent = make_agent(args.algo, task, runs=args.runs, seed=args.seed,
                       config=make_config(args.algo, **options))
    res = runner.train(agent, task, runs=args.runs, seed=args.seed, noise=noise,
                       success_steps=args.success_steps, max_trials=args.max_trials)
    summary = res.summary()
    report = {"plant": args.plant, "algo": args.algo, "noise": noise.label(), **summary}
    if task.mode == "episodes":
        report["episode_returns"] = res.episode_returns
    if args.save:
        io.save(args.save, agent, algo=args.algo, plant=args.plant, plant_options={},
                seed=args.seed, noise=noise,
                summary={**summary, "success_steps": args.success_steps})
    if args.json:
        from toolbox.cli import emit_json

        emit_json(report)
        return 0
    mean = "-" if summary["mean_trials"] is None else f"{summary['mean_trials']:.1f}"
    print(f"{args.algo} on {args.plant} ({noise.label()}): success {summary['success_rate']:.0f}% "
          f"of {summary['runs']} runs, mean trials {mean}, diverged {summary['diverged']}, "
          f"{summary['wall_s']:.1f} s")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    family = io.family(args.dir)
    if family != "hdp":
        return int(importlib.import_module(f"toolbox.{family}.cli").evaluate_command(args) or 0)
    agent, task, meta = io.load(args.dir)
    steps = args.steps or meta["summary"].get("success_steps", 1000)
    out = io.evaluate(agent, task, steps=steps, seed=args.seed, noise=Noise.parse(meta["noise"]))
    report = {"algo": meta["algo"], "plant": meta["plant"], "steps": steps, **out}
    if args.json:
        from toolbox.cli import emit_json

        emit_json(report)
        return 0
    print(f"{meta['algo']} on {meta['plant']}: {out['balanced']} of {out['runs']} runs stayed up "
          f"{steps} steps")
    return 0


def sweep_cells(args: argparse.Namespace) -> list[Any]:
    """The cells of ``toolbox sweep``'s options, every argument checked.

    Examples
    --------
    >>> ns = argparse.Namespace(plant="cartpole", algos="adhdp,nshdp", noise=["none"], seeds="0,1",
    ...                         lam=None, runs=4, success_steps=50, max_trials=5, max_steps=None)
    >>> [(c.algo, c.seed, c.options) for c in sweep_cells(ns)][:3]
    [('adhdp', 0, {}), ('adhdp', 1, {}), ('nshdp', 0, {'lam': 0.95})]
    """
    from toolbox.adp.sweep import Cell

    algos = [a.strip() for a in args.algos.split(",") if a.strip()]
    for algo in algos:
        if algo not in ALGORITHMS:
            raise ValueError(f"--algos: {algo!r} is not known; allowed: {', '.join(ALGORITHMS)}")
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        raise ValueError(f"--seeds {args.seeds!r} is not allowed; allowed: comma-separated "
                         "integers, e.g. 0,1,2") from None
    lam = 0.95 if args.lam is None else args.lam
    check_fraction("--lambda", lam)
    engine = getattr(args, "engine", None)
    if engine not in (None, "torch"):
        for algo in algos:
            check_engine(algo, engine)

    def options(algo: str) -> dict[str, Any]:
        out: dict[str, Any] = {"lam": lam} if algo in _LAMBDA_ALGOS else {}
        return out | ({"engine": engine} if engine not in (None, "torch") else {})

    return [Cell(algo, plant=args.plant, noise=noise, runs=args.runs, seed=seed,
                 success_steps=args.success_steps, max_trials=args.max_trials,
                 options=options(algo), max_steps=args.max_steps)
            for algo in algos for noise in (args.noise or ["none"]) for seed in seeds]


def _sweep(args: argparse.Namespace) -> int:
    import contextlib
    import time

    from toolbox.adp.sweep import BACKENDS, sweep

    if args.backend not in BACKENDS:
        raise ValueError(f"--backend {args.backend!r} is not allowed; allowed: "
                         f"{', '.join(BACKENDS)}")
    cells = sweep_cells(args)
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        if args.backend == "dask":
            from dask.distributed import Client, LocalCluster

            address = args.scheduler or stack.enter_context(
                LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None))
            stack.enter_context(Client(address))  # joblib's dask backend uses this client
        results = sweep(cells, out=args.out, n_jobs=args.jobs, backend=args.backend)
    rows = [{k: r[k] for k in ("algo", "noise", "success_rate", "mean_trials", "std_trials",
                               "runs", "diverged", "unfinished", "steps", "wall_s")} | {"seed": r["cell"]["seed"]}
            for r in results]
    if args.json:
        from toolbox.cli import emit_json

        emit_json({"plant": args.plant, "cells": rows, "wall_s": time.perf_counter() - start})
        return 0
    for r in rows:
        mean = "-" if r["mean_trials"] is None else f"{r['mean_trials']:.1f}"
        print(f"{r['algo']:<11} {r['noise']:<18} seed {r['seed']}: success {r['success_rate']:.0f}% "
              f"of {r['runs']}, mean trials {mean}, diverged {r['diverged']}")
    return 0
