"""``python -m toolbox.experiments.vgl_robot``: write the report, or run a table at the full budget.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from toolbox.experiments.vgl_robot.report import (
    paper7_summary,
    write_exp1,
    write_paper7,
    write_report,
)
from toolbox.experiments.vgl_robot.runs import exp1_full, paper7_full
from toolbox.vgl import tasks


def main(argv: list[str] | None = None) -> None:
    """Write the report and print where it is; with ``--paper7``, run paper VII's full table for
    one ``--rho`` instead (:func:`paper7_full`) and write ``reports/vgl_paper7_rho*.md`` (and
    the side-by-side ``reports/vgl_paper7.md``); with ``--exp1``, experiment 1 at the full
    budget (:func:`exp1_full`, ``reports/vgl_exp1_full.md``); ``--paper7-summary`` only rewrites
    ``reports/vgl_paper7.md`` from the JSON files.

    Examples
    --------
    >>> callable(main)
    True
    """
    parser = argparse.ArgumentParser(prog="python -m toolbox.experiments.vgl_robot")
    parser.add_argument("--paper7", action="store_true",
                        help="paper VII's table at the full budget for one rho")
    parser.add_argument("--exp1", action="store_true",
                        help="experiment 1 (circle tracking, MLP) at the full budget")
    parser.add_argument("--paper7-summary", action="store_true",
                        help="only rewrite reports/vgl_paper7.md from the paper7 JSON files")
    parser.add_argument("--engine", choices=("torch", "casadi"), default="casadi")
    parser.add_argument("--iterations", type=int, default=12000)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--rho", type=float, default=0.001)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--note", default="", help="a sentence added to the report's timing")
    parser.add_argument("--raw", default="", help="with --exp1: also pickle the results there "
                        "(to rewrite the report with write_exp1 without training again)")
    args = parser.parse_args(argv)
    if args.paper7_summary:
        print(paper7_summary())
        return
    if not (args.paper7 or args.exp1):
        print(write_report())
        return
    tasks.check_rho(args.rho)
    for flag, value in (("--iterations", args.iterations), ("--runs", args.runs),
                        ("--jobs", args.jobs)):
        if value < 1:
            parser.error(f"{flag}={value} is not allowed; allowed: an integer >= 1")
    if args.exp1:
        out = exp1_full(args.rho, runs=args.runs, iterations=args.iterations, seed=args.seed,
                        engine=args.engine, jobs=args.jobs)
        if args.raw:
            import pickle

            Path(args.raw).write_bytes(pickle.dumps(out))
        md, data = write_exp1(out, note=args.note)
        print(f"{md} ({out['wall_s']:.0f} s); data: {data}")
        return
    out = paper7_full(args.rho, runs=args.runs, iterations=args.iterations, seed=args.seed,
                      engine=args.engine, jobs=args.jobs)
    md, data = write_paper7(out, note=args.note)
    print(f"{md} ({out['wall_s']:.0f} s); data: {data}; summary: {paper7_summary()}")


if __name__ == "__main__":
    main()
