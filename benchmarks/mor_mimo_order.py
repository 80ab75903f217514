"""MIMO HC-PE at exactly ``order`` states against BT and SPA at the same number of states.

A seeded random stable 2x2 system (``control.rss``, 20 states); for each order the step MSE
(mean over the clustering grid and the four channels) of HC-PE with the least-squares
numerator, with refinement, with Pade, and of balanced truncation and singular perturbation,
each model with exactly ``order`` states.

Usage: ``python benchmarks/mor_mimo_order.py [--seed 3] [--states 20] [--orders 2,4,6]``
"""

from __future__ import annotations

import argparse
import time
import warnings

import control
import numpy as np

from toolbox import reduce_model
from toolbox.mor.timedomain import step_mse

ROWS = {"hcpe-ls": {"numerator": "ls"}, "hcpe-ls-refine": {"numerator": "ls", "refine": True},
        "hcpe-pade": {}, "bt": {"method": "bt"}, "spa": {"method": "spa"}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=3, help="numpy seed of control.rss (default 3)")
    ap.add_argument("--states", type=int, default=20, help="states of the system (default 20)")
    ap.add_argument("--orders", default="2,4,6", help="reduced orders (default 2,4,6)")
    args = ap.parse_args()
    np.random.seed(args.seed)
    sys = control.rss(args.states, 2, 2)
    assert np.all(sys.poles().real < 0)
    orders = [int(o) for o in args.orders.split(",")]
    t = reduce_model(sys, orders[0], numerator="ls", full_output=True)[1].hierarchy.prep.t
    ms = float(np.mean(np.square(control.step_response(sys, t).outputs)))
    print(f"2x2 control.rss({args.states}) with np.random.seed({args.seed}); grid 0..{t[-1]:.3g} s, "
          f"{t.size} points; mean square of the step response {ms:.4g}\n")
    print("| method | " + " | ".join(f"order {o}: states, step MSE" for o in orders) + " | wall s |")
    print("|---|" + "---|" * (len(orders) + 1))
    for name, kw in ROWS.items():
        cells, t0 = [], time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            models = reduce_model(sys, orders, **kw)
        wall = time.perf_counter() - t0
        for m in models:
            cells.append(f"{m.nstates}, {step_mse(sys, m, t):.4e}")
        print(f"| {name} | " + " | ".join(cells) + f" | {wall:.1f} |")


if __name__ == "__main__":
    main()
