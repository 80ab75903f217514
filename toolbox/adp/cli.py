"""The HDP family on the command line: ``toolbox sweep``, and what ``toolbox train`` and
``toolbox evaluate`` (:mod:`toolbox.train_cli`) hand to it.

:mod:`toolbox.train_cli` parses ``train`` for every family, refuses the options this family does
not read (:data:`TRAIN_OPTIONS`) and calls :func:`train_command`; ``evaluate`` calls
:func:`evaluate_command` for a folder the HDP family saved.

Examples
--------
>>> import argparse
>>> parser = argparse.ArgumentParser()
>>> register(parser.add_subparsers(dest="command"))
>>> args = parser.parse_args(["sweep", "cartpole", "--algos", "adhdp,nshdp", "--runs", "4"])
>>> [(c.algo, c.runs, c.options) for c in sweep_cells(args)]
[('adhdp', 4, {}), ('nshdp', 4, {'lam': 0.95})]
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

from toolbox.adp import ALGORITHMS, io, make_agent, make_config, runner, tasks
from toolbox.adp.common import check_fraction
from toolbox.adp.noise import Noise
from toolbox.base import Interrupted, attempt_write, count, emit_json

_LAMBDA_ALGOS = ("hdp-lambda", "nshdp")

#: The ``train`` options (destination names) the HDP family reads.
TRAIN_OPTIONS = ("lam", "gamma", "lr_critic", "lr_actor", "runs", "noise", "success_steps",
                 "max_trials", "save", "overwrite", "engine")


def register(subparsers: Any) -> None:
    """Add ``sweep`` to the ``toolbox`` sub-command parsers.

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> register(sub)
    >>> sorted(sub.choices)
    ['sweep']
    """
    sweep = subparsers.add_parser(
        "sweep", help="many HDP-family trainings (algorithms x noise x seeds) on all cores or Dask")
    sweep.add_argument("plant", help=f"plant/task: {', '.join(tasks.KNOWN)}")
    sweep.add_argument("--algos", required=True, help=f"comma-separated: {', '.join(ALGORITHMS)}")
    sweep.add_argument("--noise", action="append", default=None,
                       help="a noise condition, e.g. sensor:0.1; repeat for several "
                       "(default: none)")
    sweep.add_argument("--seeds", default="0", help="comma-separated seeds")
    sweep.add_argument("--lambda", dest="lam", type=float, default=None,
                       help="trace parameter for hdp-lambda and nshdp (default: 0.95)")
    sweep.add_argument("--runs", type=count, default=100, help="independent runs per cell, >= 1")
    sweep.add_argument("--success-steps", type=count, default=1000,
                       help="a trial this long is a success")
    sweep.add_argument("--max-trials", type=count, default=1000, help="most trials per run")
    sweep.add_argument("--max-steps", type=count, default=None,
                       help="budget of batched steps per cell; runs still learning then count as "
                       "failed, reported as unfinished (default: no budget)")
    sweep.add_argument("--engine", choices=("casadi", "torch"), default=None,
                       help="casadi: the internal cycles compiled (toolbox.adp.engine_casadi, the "
                       "default); torch: the same source run eagerly (reading, debugging)")
    sweep.add_argument("--jobs", type=int, default=-1, help="parallel cells (-1: every core)")
    sweep.add_argument("--backend", default="loky", help="loky, threading or dask")
    sweep.add_argument("--scheduler", default=None,
                       help="with --backend dask: the scheduler address (default: a local "
                       "cluster)")
    sweep.add_argument("--out", default=None,
                       help="folder of per-cell results; a rerun resumes from it "
                       "(default: nothing written)")
    sweep.add_argument("--json", action="store_true", help="print one JSON object")
    sweep.set_defaults(func=_sweep)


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
    if engine is not None:
        check_engine(args.algo, engine)
        options["engine"] = engine
    return options


def check_engine(algo: str, engine: str) -> None:
    """Refuse ``--engine`` values ``algo`` cannot run.

    Examples
    --------
    >>> check_engine("hdp-lambda", "cuda")
    Traceback (most recent call last):
    ...
    ValueError: --engine 'cuda' is not known; allowed: casadi, torch
    """
    from toolbox.adp.engine_casadi import ALGOS, ENGINES

    if engine not in ENGINES:
        raise ValueError(f"--engine {engine!r} is not known; allowed: {', '.join(ENGINES)}")
    if algo not in ALGOS:
        raise ValueError(f"--engine does not apply to --algo {algo}; allowed with: "
                         f"{', '.join(ALGOS)}")


def train_command(args: argparse.Namespace) -> int:
    """Train the HDP-family learner the parsed ``train`` options describe; print the summary.

    Ctrl-C stops the training: what was done is printed, the partial agent saved (marked
    ``interrupted``) where ``--save`` is given, and :class:`toolbox.base.Interrupted` raised.

    Examples
    --------
    >>> ns = argparse.Namespace(plant="cartpole", algo="adhdp", lam=None, gamma=None,
    ...     lr_critic=None, lr_actor=None, runs=2, seed=0, noise=None, success_steps=30,
    ...     max_trials=3, engine=None, save=None, overwrite=False, json=False)
    >>> train_command(ns)  # doctest: +ELLIPSIS
    adhdp on cartpole (none): success ...% of 2 runs, mean trials ..., diverged 0, ... s
    0
    """
    args.runs = 100 if args.runs is None else args.runs
    args.success_steps = 1000 if args.success_steps is None else args.success_steps
    args.max_trials = 1000 if args.max_trials is None else args.max_trials
    options = config_options(args)
    noise = Noise.parse(args.noise or "none")
    task = tasks.make(args.plant)
    agent = make_agent(args.algo, task, runs=args.runs, seed=args.seed,
                       config=make_config(args.algo, **options))
    done = {"steps": 0, "trials_ended": 0}

    def seen(step: int, _agent: Any, ended: Any) -> None:
        done["steps"] = step
        done["trials_ended"] += int(ended.sum())

    start = time.perf_counter()
    try:
        res = runner.train(agent, task, runs=args.runs, seed=args.seed, noise=noise,
                           success_steps=args.success_steps, max_trials=args.max_trials,
                           callback=seen)
    except KeyboardInterrupt:
        return _interrupted(args, agent, noise, done, time.perf_counter() - start)
    summary = res.summary()
    report = {"plant": args.plant, "algo": args.algo, "noise": noise.label(), **summary}
    if task.mode == "episodes":
        report["episode_returns"] = res.episode_returns
    failure = None
    if args.save:
        failure = attempt_write(lambda: io.save(
            args.save, agent, algo=args.algo, plant=args.plant, plant_options={}, seed=args.seed,
            noise=noise, summary={**summary, "success_steps": args.success_steps},
            overwrite=_overwrite(args)),
            f"--save {args.save}")
    if args.json:
        emit_json(report | {"saved": None if failure or not args.save else args.save})
    else:
        mean = "-" if summary["mean_trials"] is None else f"{summary['mean_trials']:.1f}"
        print(f"{args.algo} on {args.plant} ({noise.label()}): success "
              f"{summary['success_rate']:.0f}% of {summary['runs']} runs, mean trials {mean}, "
              f"diverged {summary['diverged']}, {summary['wall_s']:.1f} s")
    if failure is not None:
        raise failure
    return 0


def _interrupted(args: argparse.Namespace, agent: Any, noise: Noise, done: dict[str, int],
                 wall_s: float) -> int:
    """Print what an interrupted training did, save the partial agent, raise ``Interrupted``."""
    summary = {"interrupted": True, "runs": args.runs, "steps": done["steps"],
               "trials_ended": done["trials_ended"], "wall_s": wall_s,
               "success_steps": args.success_steps}
    failure = None
    if args.save:
        failure = attempt_write(lambda: io.save(
            args.save, agent, algo=args.algo, plant=args.plant, plant_options={}, seed=args.seed,
            noise=noise, summary=summary, overwrite=_overwrite(args)),
            f"--save {args.save}")
    kept = ("the partial agent was not saved (no --save)" if not args.save
            else f"the partial agent is saved in {args.save}, marked interrupted" if not failure
            else f"the partial agent was not saved: {failure}")
    if args.json:
        emit_json({"plant": args.plant, "algo": args.algo, "noise": noise.label(), **summary,
                   "saved": args.save if args.save and not failure else None})
    else:
        print(f"{args.algo} on {args.plant} ({noise.label()}): interrupted after "
              f"{done['steps']} batched steps ({done['trials_ended']} trials ended over "
              f"{args.runs} runs), {wall_s:.1f} s")
    raise Interrupted(f"training stopped after {done['steps']} batched steps; {kept}")


def evaluate_command(args: argparse.Namespace) -> int:
    """Replay a saved HDP-family agent without learning; print how many runs stayed up.

    The replay starts every run from new initial states drawn from ``--seed``, under the
    training's noise but without exploration or learning, so it can differ from the training's
    success rate (each run succeeded there from its own starts, while it was still learning);
    both are printed.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> ns = argparse.Namespace(plant="cartpole", algo="adhdp", lam=None, gamma=None,
    ...     lr_critic=None, lr_actor=None, runs=2, seed=0, noise=None, success_steps=30,
    ...     max_trials=3, engine=None, save=d, overwrite=False, json=True)
    >>> train_command(ns)  # doctest: +ELLIPSIS
    {...}
    0
    >>> evaluate_command(argparse.Namespace(dir=d, steps=None, seed=0, json=False))
    ... # doctest: +ELLIPSIS
    adhdp on cartpole: ... of 2 runs stayed up 30 steps in this replay (...); in training ...
    0
    """
    agent, task, meta = io.load(args.dir)
    trained = meta["summary"]
    steps = trained.get("success_steps", 1000) if args.steps is None else args.steps
    out = io.evaluate(agent, task, steps=steps, seed=args.seed, noise=Noise.parse(meta["noise"]))
    report = {"algo": meta["algo"], "plant": meta["plant"], "steps": steps, **out,
              "training": {k: trained.get(k) for k in ("success_rate", "runs", "diverged",
                                                       "success_steps", "interrupted")}}
    if args.json:
        emit_json(report)
        return 0
    if trained.get("interrupted"):
        training = f"training was interrupted after {trained.get('steps')} batched steps"
    elif trained.get("success_rate") is not None:
        training = (f"in training {trained['success_rate']:.0f}% of {trained.get('runs')} runs "
                    f"reached {trained.get('success_steps')} steps from their own starts while "
                    f"learning, {trained.get('diverged', 0)} diverged")
    else:
        training = "no training summary saved"
    print(f"{meta['algo']} on {meta['plant']}: {out['balanced']} of {out['runs']} runs stayed up "
          f"{steps} steps in this replay (new initial states from seed {args.seed}, "
          f"noise {meta['noise']}, no exploration or learning); {training}")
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
    if not algos:
        raise ValueError(f"--algos {args.algos!r} names no algorithm; allowed: comma-separated "
                         f"names from {', '.join(ALGORITHMS)}")
    for algo in algos:
        if algo not in ALGORITHMS:
            raise ValueError(f"--algos: {algo!r} is not known; allowed: {', '.join(ALGORITHMS)}")
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        raise ValueError(f"--seeds {args.seeds!r} is not allowed; allowed: comma-separated "
                         "integers, e.g. 0,1,2") from None
    if args.lam is not None and not set(algos) & set(_LAMBDA_ALGOS):
        raise ValueError(f"--lambda does not apply to --algos {','.join(algos)}; allowed with: "
                         f"{', '.join(_LAMBDA_ALGOS)} (adhdp is HDP(0))")
    lam = 0.95 if args.lam is None else args.lam
    check_fraction("--lambda", lam)
    for flag, value in (("--runs", args.runs), ("--success-steps", args.success_steps),
                        ("--max-trials", args.max_trials), ("--max-steps", args.max_steps)):
        if value is not None and value < 1:
            raise ValueError(f"{flag}={value} is not allowed; allowed: an integer >= 1")
    engine = getattr(args, "engine", None)
    if engine is not None:
        for algo in algos:
            check_engine(algo, engine)

    def options(algo: str) -> dict[str, Any]:
        out: dict[str, Any] = {"lam": lam} if algo in _LAMBDA_ALGOS else {}
        return out | ({"engine": engine} if engine is not None else {})

    return [Cell(algo, plant=args.plant, noise=noise, runs=args.runs, seed=seed,
                 success_steps=args.success_steps, max_trials=args.max_trials,
                 options=options(algo), max_steps=args.max_steps)
            for algo in algos for noise in (args.noise or ["none"]) for seed in seeds]


def _sweep(args: argparse.Namespace) -> int:
    import contextlib

    from toolbox.adp.sweep import BACKENDS, sweep

    if args.backend not in BACKENDS:
        raise ValueError(f"--backend {args.backend!r} is not allowed; allowed: "
                         f"{', '.join(BACKENDS)}")
    if args.scheduler is not None and args.backend != "dask":
        raise ValueError(f"--scheduler applies only with --backend dask (got --backend "
                         f"{args.backend}); add --backend dask or leave --scheduler out")
    cells = sweep_cells(args)
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        if args.backend == "dask" and args.scheduler is None:
            from dask.distributed import Client, LocalCluster

            cluster = stack.enter_context(
                LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None))
            stack.enter_context(Client(cluster))  # joblib's dask backend uses this client
        try:
            # sweep connects to --scheduler itself, with a timeout (ConnectionError naming it)
            results = sweep(cells, out=args.out, n_jobs=args.jobs, backend=args.backend,
                            scheduler=args.scheduler)
        except KeyboardInterrupt:
            kept = (f"the finished cells are in --out {args.out}; the same command resumes from "
                    "them" if args.out else "without --out the finished cells were not kept")
            raise Interrupted(f"sweep of {len(cells)} cells stopped; {kept}") from None
    rows = [{k: r[k] for k in ("algo", "noise", "success_rate", "mean_trials", "std_trials",
                               "runs", "diverged", "unfinished", "steps", "wall_s")}
            | {"seed": r["cell"]["seed"]} for r in results]
    if args.json:
        emit_json({"plant": args.plant, "cells": rows, "wall_s": time.perf_counter() - start})
        return 0
    for r in rows:
        mean = "-" if r["mean_trials"] is None else f"{r['mean_trials']:.1f}"
        print(f"{r['algo']:<11} {r['noise']:<18} seed {r['seed']}: success "
              f"{r['success_rate']:.0f}% of {r['runs']}, mean trials {mean}, diverged "
              f"{r['diverged']}, unfinished {r['unfinished']}")
    unfinished = sum(r["unfinished"] for r in rows)
    if unfinished:
        print(f"{unfinished} runs were still learning when --max-steps {args.max_steps} ran out "
              "(counted as failures); raise --max-steps to let them finish")
    return 0


def _overwrite(args: argparse.Namespace) -> bool:
    """``--overwrite`` (absent from namespaces built by hand, e.g. in examples)."""
    return bool(getattr(args, "overwrite", False))
