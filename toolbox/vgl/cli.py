"""``toolbox train PLANT --algo {dhp,vgl,nsvgl,snvgl,torque}`` and ``toolbox evaluate DIR`` for the
value-gradient family (called from :mod:`toolbox.train_cli`, which parses the options and
refuses those this family does not read, :data:`TRAIN_OPTIONS`).

Training runs on the compiled path (:mod:`toolbox.vgl.engine_casadi`) wherever the plant is
traceable (``diffdrive``, ``lq``) and eagerly in torch elsewhere; ``--engine torch`` runs the same
program eagerly anyway (for debugging), ``--engine casadi`` insists on the compiled one. The saved
weights are the same kind either way, so ``toolbox evaluate`` replays any of them.

Examples
--------
>>> import argparse
>>> from toolbox.train_cli import register
>>> parser = argparse.ArgumentParser()
>>> register(parser.add_subparsers(dest="command"))
>>> args = parser.parse_args(["train", "diffdrive", "--algo", "vgl", "--net", "tsrnf"])
>>> settings(args)["config"]["net"], settings(args)["config"]["lam"]
('tsrnf', 0.9)
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from toolbox.adp.common import check_fraction
from toolbox.base import Interrupted, NotWritten, attempt_write, emit_json
from toolbox.vgl import ALGORITHMS, io, make_agent, make_config, tasks
from toolbox.vgl.common import ENGINES, evaluate, train
from toolbox.vgl.tasks import check_rho

#: the ``train`` options (destination names) this family reads
TRAIN_OPTIONS = ("lam", "gamma", "lr_critic", "lr_actor", "runs", "net", "no_theta", "rho",
                 "iterations", "save", "overwrite", "engine")
#: defaults: five runs (paper VII's tables), the seed's 12000 iterations of 100 steps
DEFAULT_RUNS = 5
DEFAULT_ITERATIONS = 12000
DEFAULT_RHO = 0.001
_ROBOTS = ("diffdrive", "mjcf:diffdrive")
_RECURRENT = ("rnf", "tsrnf")


def settings(args: argparse.Namespace) -> dict[str, Any]:
    """Check the parsed ``train`` options; return the plant, rho, config fields and budget.

    Examples
    --------
    >>> ns = argparse.Namespace(plant="diffdrive", algo="dhp", lam=0.5, gamma=None,
    ...     lr_critic=None, lr_actor=None, runs=None, net=None, no_theta=False, rho=None,
    ...     iterations=None, save=None)
    >>> settings(ns)
    Traceback (most recent call last):
    ...
    ValueError: --lambda does not apply to --algo dhp (DHP is VGL(0)); allowed with: vgl, ...
    >>> ns.plant, ns.algo, ns.lam, ns.engine = "nonlinear2", "nsvgl", None, "casadi"
    >>> settings(ns)
    Traceback (most recent call last):
    ...
    ValueError: --engine casadi does not apply to plant nonlinear2; allowed with: diffdrive, lq ...
    """
    if args.algo not in ALGORITHMS:
        raise ValueError(f"--algo {args.algo!r} is not known; allowed: {', '.join(ALGORITHMS)}")
    if args.plant not in tasks.PLANTS:
        raise ValueError(f"plant {args.plant!r} is not a value-gradient task; allowed: "
                         f"{', '.join(tasks.PLANTS)}")
    fields = {f for f in ALGORITHMS[args.algo][1].__dataclass_fields__}
    config: dict[str, Any] = {"net": args.net or "mlp"}
    if config["net"] not in ("mlp", "fnn", "rnf", "tsrnf"):
        raise ValueError(f"--net {config['net']!r} is not known; allowed: mlp, fnn, rnf, tsrnf")
    if args.no_theta:
        if config["net"] not in _RECURRENT:
            raise ValueError(f"--no-theta does not apply to --net {config['net']}; allowed with: "
                             f"{', '.join(_RECURRENT)}")
        config["net_options"] = {"theta": False}
    if args.lam is not None:
        if "lam" not in fields:
            with_lam = [a for a, (_, c) in ALGORITHMS.items() if "lam" in c.__dataclass_fields__]
            raise ValueError(f"--lambda does not apply to --algo {args.algo} (DHP is VGL(0)); "
                             f"allowed with: {', '.join(with_lam)}")
        check_fraction("--lambda", args.lam)
        config["lam"] = args.lam
    if args.gamma is not None:
        check_fraction("--gamma", args.gamma, low_open=True)
        config["gamma"] = args.gamma
    for flag, name in (("--lr-critic", "lr_critic"), ("--lr-actor", "lr_actor")):
        value = getattr(args, name)
        if value is None:
            continue
        if name not in fields:
            raise ValueError(f"{flag} does not apply to --algo {args.algo} (it has no actor)")
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{flag}={value!r} is not allowed; allowed: a finite number > 0")
        config[name] = value
    if args.rho is not None and args.plant not in _ROBOTS:
        raise ValueError(f"--rho does not apply to plant {args.plant}; allowed with: "
                         f"{', '.join(_ROBOTS)}")
    rho = check_rho(DEFAULT_RHO if args.rho is None else args.rho) if args.plant in _ROBOTS \
        else None
    runs = DEFAULT_RUNS if args.runs is None else args.runs
    iterations = DEFAULT_ITERATIONS if args.iterations is None else args.iterations
    for flag, value in (("--runs", runs), ("--iterations", iterations)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{flag}={value!r} is not allowed; allowed: an integer >= 1")
    make_config(args.algo, **config)
    engine = getattr(args, "engine", None)
    if engine is not None and engine not in ENGINES:
        raise ValueError(f"--engine {engine!r} is not known; allowed: {', '.join(ENGINES)}")
    if engine == "casadi" and args.plant not in tasks.TRACEABLE:
        raise ValueError(f"--engine casadi does not apply to plant {args.plant}; allowed with: "
                         f"{', '.join(tasks.TRACEABLE)} (leave --engine out for the default)")
    return {"plant": args.plant, "rho": rho, "config": make_config(args.algo, **config).__dict__,
            "runs": runs, "iterations": iterations, "engine": engine}


def train_command(args: argparse.Namespace) -> int:
    """Train the value-gradient learner the options describe; print (or emit JSON) the MSEs.

    Examples
    --------
    >>> ns = argparse.Namespace(plant="lq", algo="vgl", lam=None, gamma=None, lr_critic=None,
    ...     lr_actor=None, runs=2, net=None, no_theta=False, rho=None, iterations=2, save=None,
    ...     seed=0, json=False)
    >>> train_command(ns)  # doctest: +ELLIPSIS
    vgl (mlp) [casadi] on lq: MSE all iterations ..., last iteration ..., 2 runs, diverged 0, ... s
    0
    """
    s = settings(args)
    task = tasks.make(s["plant"], **({} if s["rho"] is None else {"rho": s["rho"]}))
    config = make_config(args.algo, **s["config"])
    agent = make_agent(args.algo, task, runs=s["runs"], seed=args.seed, config=config)
    try:
        result = train(agent, s["iterations"], seed=args.seed, engine=s["engine"])
    except KeyboardInterrupt:
        return _interrupted(args, s, agent)
    summary = result.summary()
    report = {"plant": s["plant"], "algo": args.algo, "net": config.net, "engine": agent.engine,
              "theta": config.net_options.get("theta", True) if config.net in _RECURRENT else None,
              "lambda": getattr(config, "lam", 0.0), "gamma": config.gamma, "rho": s["rho"],
              "seed": args.seed, **summary}
    failure = _save(args, s, agent, summary)
    if args.json:
        emit_json(report | {"saved": None if failure or not args.save else args.save})
    else:
        engine_note = f" [{agent.engine}]"
        print(f"{args.algo} ({config.net}){engine_note} on {s['plant']}: MSE all iterations "
              f"{_fmt(summary['mse_all_iter'])}, last iteration "
              f"{_fmt(summary['mse_final_iter'])}, {summary['runs']} runs, diverged "
              f"{summary['diverged']}, {summary['wall_s']:.1f} s")
    if failure is not None:
        raise failure
    return 0


def _save(args: argparse.Namespace, s: dict[str, Any], agent: Any,
          summary: dict[str, Any]) -> NotWritten | None:
    """Write ``agent`` to ``--save`` if given; the failure to report, or ``None``."""
    if not args.save:
        return None
    return attempt_write(lambda: io.save(args.save, agent, algo=args.algo, plant=s["plant"],
                                         rho=s["rho"], seed=args.seed, summary=summary,
                                         overwrite=_overwrite(args)),
                         f"--save {args.save}")


def _interrupted(args: argparse.Namespace, s: dict[str, Any], agent: Any) -> int:
    """Save the partially trained agent (marked interrupted) and raise ``Interrupted``."""
    summary = {"interrupted": True, "runs": s["runs"], "iterations": s["iterations"],
               "diverged": int((agent.diverged_at >= 0).sum())}
    failure = _save(args, s, agent, summary)
    kept = ("the partial agent was not saved (no --save)" if not args.save
            else f"the partial agent is saved in {args.save}, marked interrupted" if not failure
            else f"the partial agent was not saved: {failure}")
    if args.json:
        emit_json({"plant": s["plant"], "algo": args.algo, **summary,
                   "saved": args.save if args.save and not failure else None})
    else:
        print(f"{args.algo} on {s['plant']}: interrupted before its {s['iterations']} iterations "
              f"ended, {s['runs']} runs, diverged {summary['diverged']}")
    raise Interrupted(f"training stopped before its {s['iterations']} iterations ended; {kept}")


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.4g}"


def evaluate_command(args: argparse.Namespace) -> int:
    """Replay a saved value-gradient agent without learning; print (or emit JSON) its MSE.

    ``args.steps`` defaults to the training horizon.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> ns = argparse.Namespace(plant="lq", algo="dhp", lam=None, gamma=None, lr_critic=None,
    ...     lr_actor=None, runs=1, net=None, no_theta=False, rho=None, iterations=1, save=d,
    ...     seed=0, json=True)
    >>> train_command(ns)  # doctest: +ELLIPSIS
    {...}
    0
    >>> evaluate_command(argparse.Namespace(dir=d, steps=5, seed=0, json=False))
    ... # doctest: +ELLIPSIS
    dhp (mlp) on lq: MSE ... over 5 steps, 1 runs (0 diverged in training)
    0
    """
    agent, meta = io.load(args.dir)
    steps = args.steps or agent.config.horizon
    out = evaluate(agent, steps, seed=args.seed)
    diverged = int((agent.diverged_at >= 0).sum())
    report = {"algo": meta["algo"], "plant": meta["plant"], "net": agent.config.net,
              "rho": meta["rho"], "diverged_in_training": diverged, **out}
    if args.json:
        emit_json(report)
        return 0
    print(f"{meta['algo']} ({agent.config.net}) on {meta['plant']}: MSE {_fmt(out['mse'])} over "
          f"{steps} steps, {out['runs']} runs ({diverged} diverged in training)")
    return 0


def _overwrite(args: argparse.Namespace) -> bool:
    """``--overwrite`` (absent from namespaces built by hand, e.g. in examples)."""
    return bool(getattr(args, "overwrite", False))
