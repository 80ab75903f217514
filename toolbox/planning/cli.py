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

from toolbox.sim import video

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
    cmd.add_argument("--seed", type=int, default=0, help="seed of the planner and the robots")
    cmd.add_argument("--no-new-obstacle", action="store_true",
                     help="do not add the obstacle mid-run")
    cmd.add_argument("--time-limit", type=float, default=120.0,
                     help="simulated seconds per robot (default 120)")
    video.add_options(cmd, "every robot's drive, one after the other")
    cmd.add_argument("--json", action="store_true", help="print one JSON object")
    cmd.set_defaults(func=_plan)


def _plan(args: argparse.Namespace) -> int:
    from toolbox.planning.arena import plan_arena

    if args.episodes < 1:
        raise ValueError(f"--episodes={args.episodes} is not allowed; allowed: an integer >= 1")
    if not args.time_limit > 0:
        raise ValueError(f"--time-limit={args.time_limit} is not allowed; allowed: > 0 seconds")
    video.check_args(args)
    res = plan_arena(args.robots, seed=args.seed, episodes=args.episodes,
                     new_obstacle=not args.no_new_obstacle, time_limit=args.time_limit)
    report = {"world": args.world, "seed": args.seed, **res.summary()}
    if args.render and res.drives:
        from toolbox.sim.watch import arena_watch

        report["render"] = arena_watch(res.drives).write(
            args.render, fps=args.fps, width=args.width, height=args.height)
    elif args.render:
        import sys

        report["render"] = None
        sys.stderr.write(f"toolbox plan: --render {args.render}: no robot was driven (no greedy "
                         "path reached the goal), no file written\n")
    if args.json:
        from toolbox.base import emit_json

        emit_json(report)
        return 0
    print(describe(report, args.episodes))
    return 0


def describe(report: dict[str, Any], episodes: int) -> str:
    """The one-line text summary of ``toolbox plan arena``, saying plainly what did not happen.

    Examples
    --------
    >>> describe({"robots": 2, "episodes_to_converge": None,
    ...           "episodes_to_converge_per_robot": [None, None], "reached": [],
    ...           "collisions": 0, "path_length": None, "wall_s": 1.0}, 5)
    '2 robot(s) sharing one model: no robot converged within 5 episodes (raise --episodes, \
e.g. to 40), so no robot was driven, 1.0 s'
    """
    robots = report["robots"]
    per = report["episodes_to_converge_per_robot"]
    done = [c for c in per if c is not None]
    if not done:
        plan = f"no robot converged within {episodes} episodes (raise --episodes, e.g. to 40)"
    else:
        each = ", ".join("not converged" if c is None else f"{c}" for c in per)
        plan = (f"episodes to converge {report['episodes_to_converge']:.1f} (per robot {each})"
                if len(done) == robots else
                f"{len(done)} of {robots} robots converged within {episodes} episodes "
                f"(per robot {each})")
    driven = len(report["reached"])
    if driven == 0:
        drive = "so no robot was driven"
    else:
        length = report["path_length"]
        drive = (f"{driven} of {robots} driven: reached the goal {sum(report['reached'])}/"
                 f"{driven}, collisions {report['collisions']}, path length "
                 f"{'-' if length is None else f'{length:.2f}'} m")
    return f"{robots} robot(s) sharing one model: {plan}, {drive}, {report['wall_s']:.1f} s"
