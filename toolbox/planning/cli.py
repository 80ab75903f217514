"""``toolbox plan arena --robots {1,2,5}``: Dyna-HDP planning and the fuzzy-driven MJCF robot.

Examples
--------
>>> import argparse
>>> parser = argparse.ArgumentParser()
>>> register(parser.add_subparsers(dest="command"))
>>> args = parser.parse_args(["plan", "arena", "--robots", "2", "--episodes", "10"])
>>> args.robots, args.episodes, args.seed
(2, 10, 0)
"""

from __future__ import annotations

import argparse
from typing import Any

ROBOTS = (1, 2, 5)


def register(subparsers: Any) -> None:
    """Add ``plan`` to the ``toolbox`` sub-command parsers.

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> register(sub)
    >>> sorted(sub.choices)
    ['plan']
    """
    cmd = subparsers.add_parser("plan", help="Dyna-HDP path planning with robots sharing one "
                                "model; the fuzzy controller drives the MJCF robot")
    cmd.add_argument("world", choices=["arena"], help="the MuJoCo arena (mjcf/arena.xml)")
    cmd.add_argument("--robots", type=int, choices=ROBOTS, default=1,
                     help="robots sharing one model (default 1)")
    cmd.add_argument("--episodes", type=int, default=40,
                     help="planner episodes per robot (default 40)")
    cmd.add_argument("--seed", type=int, default=0)
    cmd.add_argument("--no-new-obstacle", action="store_true",
                     help="do not add the obstacle mid-run")
    cmd.add_argument("--time-limit", type=float, default=120.0,
                     help="simulated seconds per robot (default 120)")
    cmd.add_argument("--json", action="store_true", help="print one JSON object")
    cmd.set_defaults(func=_plan)


def _plan(args: argparse.Namespace) -> int:
    from toolbox.planning.arena import plan_arena

    if args.episodes < 1:
        raise ValueError(f"--episodes={args.episodes} is not allowed; allowed: an integer >= 1")
    if not args.time_limit > 0:
        raise ValueError(f"--time-limit={args.time_limit} is not allowed; allowed: > 0 seconds")
    res = plan_arena(args.robots, seed=args.seed, episodes=args.episodes,
                     new_obstacle=not args.no_new_obstacle, time_limit=args.time_limit)
    report = {"world": args.world, "seed": args.seed, **res.summary()}
    if args.json:
        from toolbox.base import emit_json

        emit_json(report)
        return 0
    conv = report["episodes_to_converge"]
    length = report["path_length"]
    print(f"{args.robots} robot(s) sharing one model: episodes to converge "
          f"{'-' if conv is None else f'{conv:.1f}'} (per robot "
          f"{report['episodes_to_converge_per_robot']}), collisions {report['collisions']}, "
          f"path length {'-' if length is None else f'{length:.2f}'} m, reached "
          f"{sum(report['reached'])}/{len(report['reached'])}, {report['wall_s']:.1f} s")
    return 0
