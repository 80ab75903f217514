"""``toolbox train PLANT --algo ALGO`` and ``toolbox evaluate DIR``: one command for every family.

``train`` parses every family's options, finds the family that trains ``--algo`` on ``PLANT``
(:func:`family_of`), refuses the options that family does not read and hands the parsed options
to its ``train_command`` (:mod:`toolbox.adp.cli` for the HDP family, :mod:`toolbox.vgl.cli` for
the value-gradient family, :mod:`toolbox.mazes.cli` for the mazes). ``evaluate`` reads the family
from the saved folder and hands it to that family's ``evaluate_command``.

Examples
--------
>>> import argparse
>>> parser = argparse.ArgumentParser()
>>> register(parser.add_subparsers(dest="command"))
>>> args = parser.parse_args(["train", "cartpole", "--algo", "nshdp", "--lambda", "0.9"])
>>> args.algo, args.lam
('nshdp', 0.9)
>>> family_of("diffdrive", "nshdp")
Traceback (most recent call last):
...
ValueError: --algo nshdp does not train plant 'diffdrive'; diffdrive is trained by the \
value-gradient family: --algo dhp, vgl, nsvgl, snvgl, torque
"""

from __future__ import annotations

import argparse
from types import ModuleType
from typing import Any

from toolbox.base import check_memory, count, refuse_options, tensor_bytes
from toolbox.sim import video

#: ``train`` options by destination name -> flag (for :func:`toolbox.base.refuse_options`).
OPTION_FLAGS = {"lam": "--lambda", "gamma": "--gamma", "lr_critic": "--lr-critic",
                "lr_actor": "--lr-actor", "runs": "--runs", "noise": "--noise",
                "success_steps": "--success-steps", "max_trials": "--max-trials",
                "episodes": "--episodes", "layout": "--layout",
                "planning_steps": "--planning-steps", "net": "--net", "no_theta": "--no-theta", "rho": "--rho",
                "iterations": "--iterations", "save": "--save", "overwrite": "--overwrite",
                "engine": "--engine"}

#: family -> what it is called in messages
FAMILIES = {"hdp": "the HDP family", "vgl": "the value-gradient family", "mazes": "the mazes"}
#: Plants whose ``train`` is the mazes', whatever the algorithm.
MAZE_PLANTS = ("maze2d", "maze3d")
#: above this many runs the memory a training needs is estimated before it starts
_ESTIMATE_FROM = 10_000


def _algorithms() -> dict[str, tuple[str, ...]]:
    from toolbox.adp import ALGORITHMS as HDP
    from toolbox.mazes.training import ALGORITHMS as MAZES
    from toolbox.vgl import ALGORITHMS as VGL

    return {"hdp": tuple(HDP), "vgl": tuple(VGL), "mazes": tuple(MAZES)}


def _plants() -> dict[str, tuple[str, ...]]:
    from toolbox.adp.tasks import KNOWN
    from toolbox.vgl.tasks import PLANTS

    return {"hdp": KNOWN, "vgl": PLANTS, "mazes": MAZE_PLANTS}


def family_of(plant: str, algo: str) -> str:
    """The family (``"hdp"``, ``"vgl"`` or ``"mazes"``) that trains ``algo`` on ``plant``.

    A maze plant belongs to the mazes whatever the algorithm; otherwise the algorithm decides.
    An algorithm that does not train the plant is refused with the algorithms that do.

    Examples
    --------
    >>> family_of("maze2d", "hdp"), family_of("diffdrive", "vgl"), family_of("cartpole", "adhdp")
    ('mazes', 'vgl', 'hdp')
    >>> family_of("cartpole", "foo")
    Traceback (most recent call last):
    ...
    ValueError: --algo 'foo' is not known for plant 'cartpole'; allowed: adhdp, hdp, \
hdp-lambda, nshdp, grhdp
    """
    algorithms, plants = _algorithms(), _plants()
    if plant in MAZE_PLANTS:
        if algo not in algorithms["mazes"]:
            raise ValueError(f"--algo {algo!r} is not known for the mazes; allowed: "
                             f"{', '.join(algorithms['mazes'])}")
        return "mazes"
    takers = [f for f in ("hdp", "vgl") if plant in plants[f] or (f == "hdp" and ":" in plant)]
    family = "vgl" if algo in algorithms["vgl"] else "hdp" if algo in algorithms["hdp"] else None
    if family is None:
        allowed = [a for f in takers or ("hdp", "vgl") for a in algorithms[f]]
        raise ValueError(f"--algo {algo!r} is not known for plant {plant!r}; allowed: "
                         f"{', '.join(allowed)}")
    if takers and family not in takers:
        other = takers[0]
        raise ValueError(f"--algo {algo} does not train plant {plant!r}; {plant} is trained by "
                         f"{FAMILIES[other]}: --algo {', '.join(algorithms[other])}")
    return family


def _module(family: str) -> ModuleType:
    if family == "hdp":
        from toolbox.adp import cli
    elif family == "vgl":
        from toolbox.vgl import cli
    else:
        from toolbox.mazes import cli
    return cli


def register(subparsers: Any) -> None:
    """Add ``train`` and ``evaluate`` to the ``toolbox`` sub-command parsers.

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> register(sub)
    >>> sorted(sub.choices)
    ['evaluate', 'train']
    """
    algorithms, plants = _algorithms(), _plants()
    train = subparsers.add_parser(
        "train", help="train learners batched over runs: HDP family, value-gradient family, mazes",
        description="Train independent runs of one learner together; Ctrl-C stops it, prints "
        "what was done and saves the partial agent where --save is given.")
    train.add_argument("plant", help=f"plant/task; HDP family: {', '.join(plants['hdp'])}; "
                       f"value-gradient family: {', '.join(plants['vgl'])}; mazes: "
                       f"{', '.join(MAZE_PLANTS)}")
    train.add_argument("--algo", required=True,
                       help=f"HDP family: {', '.join(algorithms['hdp'])}; value-gradient: "
                       f"{', '.join(algorithms['vgl'])}; mazes: also sarsa, sarsa-lambda, q, "
                       "q-lambda, dyna-q")
    train.add_argument("--lambda", dest="lam", type=float, default=None,
                       help="trace parameter in [0, 1] (default: 0.95 for hdp-lambda and nshdp, "
                       "0.9 for vgl, nsvgl and snvgl; refused where it does not apply)")
    train.add_argument("--gamma", type=float, default=None,
                       help="discount in (0, 1] (default: the algorithm's)")
    train.add_argument("--lr-critic", type=float, default=None,
                       help="critic learning rate > 0 (default: the algorithm's)")
    train.add_argument("--lr-actor", type=float, default=None,
                       help="actor learning rate > 0 (default: the algorithm's)")
    train.add_argument("--runs", type=count, default=None,
                       help="independent runs, >= 1 (default: 100 HDP family, 5 value-gradient, "
                       "20 mazes)")
    train.add_argument("--seed", type=int, default=0, help="seed of every random number")
    train.add_argument("--noise", default=None,
                       help="HDP family: e.g. actuator:0.05, sensor:0.1, sensor-gauss:0.1 "
                       "(comma-separated; default: none)")
    train.add_argument("--success-steps", type=count, default=None,
                       help="HDP balance tasks: a trial this long is a success (default: 1000)")
    train.add_argument("--max-trials", type=count, default=None,
                       help="HDP family: most trials (balance tasks) or episodes (episode tasks) "
                       "(default: 1000)")
    train.add_argument("--episodes", type=count, default=None,
                       help="mazes: episodes per run (default: 100)")
    train.add_argument("--layout", default=None,
                       help="mazes: a text or JSON layout file (default: the built-in maze)")
    train.add_argument("--planning-steps", type=count, default=None,
                       help="mazes: model-based planning steps per real step, dyna-q only "
                       "(default: the algorithm's)")
    train.add_argument("--net", default=None,
                       help="value-gradient family: mlp, fnn, rnf, tsrnf (default: mlp)")
    train.add_argument("--no-theta", action="store_true",
                       help="value-gradient family: recurrent nets without the feedback theta")
    train.add_argument("--rho", type=float, default=None,
                       help="value-gradient robot: friction/disturbance level (default: 0.001)")
    train.add_argument("--iterations", type=count, default=None,
                       help="value-gradient family: training iterations (default: 12000)")
    train.add_argument("--engine", choices=("torch", "casadi"), default=None,
                       help="torch or casadi: value-gradient family, the same program eagerly in "
                       "torch or compiled by CasADi (default: casadi where the plant is traceable); "
                       "HDP family, the same cycle functions compiled (default: casadi) or run "
                       "eagerly in torch")
    train.add_argument("--json", action="store_true", help="print one JSON object")
    train.add_argument("--save", metavar="DIR", default=None,
                       help="save the trained agents into this folder (default: not saved)")
    train.add_argument("--overwrite", action="store_true",
                       help="replace a saved agent already in --save DIR")
    train.set_defaults(func=_train)

    evaluate = subparsers.add_parser("evaluate", help="replay saved agents without learning")
    evaluate.add_argument("dir", help="folder written by toolbox train --save")
    evaluate.add_argument("--steps", type=count, default=None,
                          help="steps per run, >= 1 (default: the training's success steps, or "
                          "the value-gradient horizon)")
    evaluate.add_argument("--seed", type=int, default=0,
                          help="seed of the replay's initial states and noise")
    evaluate.add_argument("--json", action="store_true", help="print one JSON object")
    video.add_options(evaluate, "the agents on their MJCF plant for --steps steps (default 10 s)")
    evaluate.set_defaults(func=_evaluate)


def _estimate_bytes(family: str, args: argparse.Namespace, runs: int) -> float:
    """Rough bytes a training of ``runs`` runs holds: four copies of one run's tensors (weights,
    traces, gradients, optimiser state) plus what is recorded per run."""
    if family == "mazes":
        from toolbox.mazes.grid import Maze

        maze = Maze.builtin(args.plant)  # a --layout is sized when it is read
        return runs * 8.0 * 3 * maze.n_states * maze.n_actions
    if family == "hdp":
        from toolbox.adp import make_agent, tasks

        one = make_agent(args.algo, tasks.make(args.plant), runs=1, seed=0).state_dict()
        recorded = 2 * 32 * (args.max_trials or 1000)
    else:
        from toolbox.vgl import make_agent, tasks

        task = tasks.make(args.plant)
        one = make_agent(args.algo, task, runs=1, seed=0).state_dict()
        recorded = 8 * (1 + task.n) * (args.iterations or 12000)
    return runs * (4.0 * tensor_bytes(one) + recorded)


def _train(args: argparse.Namespace) -> int:
    family = family_of(args.plant, args.algo)
    module = _module(family)
    refuse_options(args, OPTION_FLAGS, module.TRAIN_OPTIONS, FAMILIES[family])
    if args.runs is not None:
        if args.runs < 1:
            raise ValueError(f"--runs={args.runs} is not allowed; allowed: an integer >= 1")
        if args.runs > _ESTIMATE_FROM:
            check_memory("--runs", args.runs, _estimate_bytes(family, args, args.runs))
    if args.save:
        from toolbox.saves import check_target

        check_target(args.save, overwrite=args.overwrite)
    return int(module.train_command(args) or 0)


def _saved_family(folder: str) -> str:
    import json
    from pathlib import Path

    meta_file = Path(folder) / "agent.json"
    if not meta_file.is_file():
        raise FileNotFoundError(f"{folder} holds no saved agent (no agent.json); save one with: "
                                f"toolbox train ... --save {folder}")
    try:
        meta = json.loads(meta_file.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{meta_file} is not valid JSON ({exc}); save the agent again") from None
    if not isinstance(meta, dict):
        raise TypeError(f"{meta_file} holds a {type(meta).__name__}, not a saved agent's "
                         "object; save the agent again")
    family = meta.get("family", "hdp")
    if family not in ("hdp", "vgl"):
        raise ValueError(f"{meta_file} names the family {family!r}, which toolbox evaluate does "
                         "not know; allowed: hdp, vgl")
    return str(family)


def _evaluate(args: argparse.Namespace) -> int:
    if args.steps is not None and args.steps < 1:
        raise ValueError(f"--steps={args.steps} is not allowed; allowed: an integer >= 1 "
                         "(leave it out for the training's steps)")
    if args.render:
        from toolbox.sim.watch import check_saved

        check_saved(args.dir)
    video.check_args(args)
    status = int(_module(_saved_family(args.dir)).evaluate_command(args) or 0)
    if args.render:
        import sys

        from toolbox.sim.watch import saved_agent

        shown = saved_agent(args.dir, steps=args.steps, seed=args.seed)
        out = shown.write(args.render, fps=args.fps, width=args.width, height=args.height)
        sys.stderr.write(f"toolbox evaluate: --render {args.render}: {out['frames']} frames at "
                         f"{out['fps']:g} fps, {out['width']}x{out['height']}, run "
                         f"{shown.report['shown_run']} of {shown.report['runs']} on the MJCF "
                         "plant\n")
    return status
