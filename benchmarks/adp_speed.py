"""Batching speed-up of the HDP family: steps/s for 1 and 100 batched runs vs a loop of single runs.

Each measurement trains for a fixed number of batched steps on the analytic cart-pole (every run
counts as one run-step per batched step); the loop runs single-run agents one after the other.
All in one process, so the ratio is fair. Writes ``reports/adp_speed.md``.

Usage: ``python benchmarks/adp_speed.py [--algo adhdp] [--steps 200] [--loop 5]``
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from toolbox.adp import make_agent, runner, tasks


def run_steps(algo: str, runs: int, steps: int, seed: int) -> float:
    """Seconds for ``steps`` batched steps of ``runs`` runs (trials capped so no run stops)."""
    task = tasks.make("cartpole")
    agent = make_agent(algo, task, runs=runs, seed=seed)
    start = time.perf_counter()
    res = runner.train(agent, task, runs=runs, seed=seed, success_steps=steps,
                       max_trials=10**6, progress_bar=False, max_steps=steps)
    assert res.steps == steps
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="adhdp")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--loop", type=int, default=5, help="single runs timed in the loop")
    args = parser.parse_args()
    torch.set_num_threads(1)
    one = run_steps(args.algo, 1, args.steps, 0)
    batch = run_steps(args.algo, 100, args.steps, 0)
    singles = [run_steps(args.algo, 1, args.steps, s) for s in range(args.loop)]
    loop = sum(singles)
    rate1, rate100 = args.steps / one, 100 * args.steps / batch
    rate_loop = args.loop * args.steps / loop
    lines = [f"# ADP batching speed ({args.algo}, cart-pole, {args.steps} steps, 1 thread)", "",
             (f"Written by `python benchmarks/adp_speed.py --algo {args.algo} --steps "
              f"{args.steps} --loop {args.loop}`."), "",
             "| setting | run-steps/s |", "|---|---|",
             f"| 1 run | {rate1:.0f} |", f"| 100 runs batched | {rate100:.0f} |",
             f"| loop of {args.loop} single runs | {rate_loop:.0f} |", "",
             f"Speed-up of the batch over the loop: {rate100 / rate_loop:.1f}x", "",
             "A step's cost depends on how many of Si & Wang's internal cycles run (they stop once "
             "a run's errors fall below the tolerances; a batch runs a cycle while any of its runs "
             "needs it), so single runs differ by seed: "
             + ", ".join(f"seed {i} {args.steps / t:.0f}" for i, t in enumerate(singles))
             + " run-steps/s. Measured on a shared 2-core machine: compare ratios, not rates.", ""]
    text = "\n".join(lines)
    print(text)
    out = Path(__file__).resolve().parents[1] / "reports" / "adp_speed.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)


if __name__ == "__main__":
    main()
