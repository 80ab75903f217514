"""``python -m toolbox.experiments.reduced_plants``: both pipelines, then the report.

Writes ``OUT/reduced_plants.md`` and its figures under ``OUT/figures`` (:func:`.report.report`)
and prints where the report is. ``--fast`` (or ``TOOLBOX_FAST=1``) keeps fewer methods and
shorter runs.
"""

from __future__ import annotations

import argparse
import os

from toolbox.base import budget
from toolbox.experiments.reduced_plants.report import report


def main(argv: list[str] | None = None) -> None:
    """Run :func:`~toolbox.experiments.reduced_plants.report.report` from the command line.

    Examples
    --------
    >>> callable(main)
    True
    """
    parser = argparse.ArgumentParser(prog="python -m toolbox.experiments.reduced_plants",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="reports", help="folder of the report (default: reports)")
    parser.add_argument("--fast", action="store_true", help="small budgets (also TOOLBOX_FAST=1)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    res = report(args.out, fast=args.fast or budget().fast, seed=args.seed)
    print(f"{os.path.join(args.out, 'reduced_plants.md')} ({res.wall_s:.0f} s)")


if __name__ == "__main__":
    main()
