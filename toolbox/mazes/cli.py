"""``toolbox train {maze2d,maze3d} --algo ...``: every maze learner from the command line.

:mod:`toolbox.train_cli` parses ``train``, refuses the options the mazes do not read
(:data:`TRAIN_OPTIONS`) and hands maze plants to :func:`train_command`.

Examples
--------
>>> import argparse
>>> ns = argparse.Namespace(algo="q", lam=0.9, gamma=None, lr_critic=None, lr_actor=None,
...                         planning_steps=None)
>>> config_from(ns)
Traceback (most recent call last):
...
ValueError: --lambda does not apply to --algo q; allowed with: sarsa-lambda, q-lambda, ...
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from toolbox.base import emit_json
from toolbox.mazes.grid import Maze
from toolbox.mazes.tabular import TabularConfig
from toolbox.mazes.training import ALGORITHMS, train

#: the ``train`` options (destination names) the mazes read
TRAIN_OPTIONS = ("lam", "gamma", "lr_critic", "lr_actor", "runs", "episodes", "layout",
                "planning_steps")
_DIMENSIONS = {"maze2d": 2, "maze3d": 3}
_LAMBDA = ("sarsa-lambda", "q-lambda", "hdp-lambda", "nshdp")
_ACTOR = ("adhdp", "nshdp")


def load_layout(path: str | Path, plant: str) -> Maze:
    """The maze in the text or JSON layout file ``path``; ``plant`` gives its dimension.

    A file whose name ends in ``.json`` or whose text starts with ``{`` is JSON, any other a
    character layout (see :mod:`toolbox.mazes.grid`).

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "m.txt")
    >>> _ = open(path, "w").write("S.#\\n..G\\n")
    >>> load_layout(path, "maze2d").shortest_path()
    3
    >>> load_layout(path, "maze3d")
    Traceback (most recent call last):
    ...
    ValueError: --layout ... has 2 dimensions; maze3d needs 3 (wrong dimensions)
    """
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"--layout {str(file)!r}: no such file")
    text = file.read_text()
    maze = (Maze.from_json(text) if file.suffix == ".json" or text.lstrip().startswith("{")
            else Maze.from_text(text))
    if maze.ndim != _DIMENSIONS[plant]:
        raise ValueError(f"--layout {str(file)!r} has {maze.ndim} dimensions; {plant} needs "
                         f"{_DIMENSIONS[plant]} (wrong dimensions)")
    return maze


def config_from(args: argparse.Namespace) -> TabularConfig:
    """The :class:`TabularConfig` of the parsed options, refusing those ``args.algo`` ignores.

    Examples
    --------
    >>> ns = argparse.Namespace(algo="nshdp", lam=0.9, gamma=None, lr_critic=0.2, lr_actor=None,
    ...                         planning_steps=None)
    >>> c = config_from(ns)
    >>> c.lam, c.alpha
    (0.9, 0.2)
    """
    options: dict[str, Any] = {}
    for flag, dest, field, algos in (("--lambda", "lam", "lam", _LAMBDA),
                                     ("--planning-steps", "planning_steps", "planning_steps",
                                      ("dyna-q",)),
                                     ("--lr-actor", "lr_actor", "lr_actor", _ACTOR),
                                     ("--gamma", "gamma", "gamma", ALGORITHMS),
                                     ("--lr-critic", "lr_critic", "alpha", ALGORITHMS)):
        value = getattr(args, dest, None)
        if value is None:
            continue
        if args.algo not in algos:
            raise ValueError(f"{flag} does not apply to --algo {args.algo}; allowed with: "
                             f"{', '.join(algos)}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{flag}={value!r} is not allowed; allowed: a finite number")
        options[field] = value
    try:
        return TabularConfig(**options)
    except ValueError as exc:  # name the flag, not the field
        flags = {"lam": "--lambda", "alpha": "--lr-critic", "gamma": "--gamma",
                 "lr_actor": "--lr-actor", "planning_steps": "--planning-steps"}
        message = str(exc)
        field = message.split("=", 1)[0]
        raise ValueError(message.replace(field, flags.get(field, field), 1)) from None


def train_command(args: argparse.Namespace) -> int:
    """``toolbox train maze2d|maze3d``: train, print a line or one JSON object; return 0."""
    if args.algo not in ALGORITHMS:
        raise ValueError(f"--algo {args.algo!r} is not known for the mazes; allowed: "
                         f"{', '.join(ALGORITHMS)}")
    runs = 20 if args.runs is None else args.runs
    episodes = 100 if args.episodes is None else args.episodes
    for flag, value in (("--runs", runs), ("--episodes", episodes)):
        if value < 1:
            raise ValueError(f"{flag}={value} is not allowed; allowed: an integer >= 1")
    config = config_from(args)
    maze = load_layout(args.layout, args.plant) if args.layout else Maze.builtin(args.plant)
    res = train(maze, args.algo, runs=runs, episodes=episodes, seed=args.seed, config=config)
    report = {"maze": args.plant, "layout": args.layout, "seed": args.seed, **res.summary()}
    if args.json:
        emit_json(report)
        return 0
    print(f"{args.algo} on {args.plant}: final steps per episode "
          f"{report['final_steps_per_episode']:.2f} (shortest path {report['shortest_path']}), "
          f"greedy path reaches the goal in {report['success_rate']:.0f}% of {report['runs']} "
          f"runs, shortest in {report['optimal_rate']:.0f}%, {report['wall_s']:.1f} s")
    return 0
