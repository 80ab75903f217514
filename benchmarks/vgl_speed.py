"""Iterations per second of the value-gradient learners on the robot: batched runs vs a loop.

For the MLP and TSRNF networks, VGL(0.9) and SNVGL(0.9) on the circle-tracking task train
``R = 10`` runs batched (one agent, leading run dimension) and, in the same process, ten agents of
one run each in a Python loop, for the same number of iterations (100 steps each). Reported:
run-iterations per second (runs x iterations / wall time) and the ratio; and, from the batched
rate at ``R = 5``, the estimated time of the seed's paper VII table for one noise level (RNF and
TSRNF x VGL and SNVGL x theta on/off, 5 runs, 12000 iterations each). Writes
``reports/vgl_speed.md``.

Run: ``OMP_NUM_THREADS=1 python benchmarks/vgl_speed.py`` (``TOOLBOX_FAST=1``: fewer iterations).
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import torch

from toolbox.base import budget
from toolbox.vgl import make_agent, tasks
from toolbox.vgl.common import train

ROOT = Path(__file__).resolve().parents[1]
ITERATIONS = budget().pick(full=6, fast=2)
RUNS = 10


def rate(algo: str, net: str, runs: int, copies: int, iterations: int, **options) -> float:
    """Run-iterations per second of ``copies`` agents of ``runs`` runs, trained one after another."""
    task = tasks.make("diffdrive", rho=0.001)
    agents = [make_agent(algo, task, runs=runs, seed=k, net=net, lam=0.9, **options)
              for k in range(copies)]
    train(agents[0], 1, seed=0)  # warm-up (allocations, first calls)
    start = time.perf_counter()
    for k, agent in enumerate(agents):
        train(agent, iterations, seed=k)
    return runs * copies * iterations / (time.perf_counter() - start)


def main() -> None:
    """Measure, print the table, write ``reports/vgl_speed.md``."""
    torch.set_num_threads(1)
    rows = []
    for net in ("mlp", "tsrnf"):
        for algo in ("vgl", "snvgl"):
            batched = rate(algo, net, RUNS, 1, ITERATIONS)
            looped = rate(algo, net, 1, RUNS, ITERATIONS)
            five = rate(algo, net, 5, 1, ITERATIONS)
            rows.append((net, algo, batched, looped, batched / looped, five))
            print(f"{net:6s} {algo:6s} batched {batched:7.1f} run-it/s, looped {looped:7.1f} "
                  f"run-it/s, ratio {batched / looped:5.2f}", flush=True)
    # paper VII table, one noise level: RNF and TSRNF alike (TSRNF timed), VGL and SNVGL,
    # theta on and off, 5 runs x 12000 iterations each, batched at R = 5
    per_config = {algo: 5 * 12000 / r[5] for r in rows for algo in (r[1],) if r[0] == "tsrnf"}
    table_s = 2 * 2 * sum(per_config.values())
    lines = [
        "# Value-gradient learners: batched runs vs a loop of single runs", "",
        (f"`OMP_NUM_THREADS=1 python benchmarks/vgl_speed.py`, one torch thread, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores shared "
        f"with other jobs. Robot circle tracking (rho = 0.001), lambda = 0.9, {ITERATIONS} "
        f"iterations of 100 steps after one warm-up iteration; run-iterations per second = "
        f"runs x iterations / wall time."), "",
        ("| network | algorithm | batched R = 10 | loop of 10 x R = 1 | batched / looped | "
        "batched R = 5 |"), "|---|---|---|---|---|---|",
    ]
    for net, algo, batched, looped, ratio, five in rows:
        lines.append(f"| {net.upper()} | {algo.upper()}(0.9) | {batched:.1f} | {looped:.1f} | "
                     f"{ratio:.2f} | {five:.1f} |")
    lines += ["", f"Estimated time of the seed's paper VII table for one noise level (8 "
              f"configurations x 5 runs x 12000 iterations, TSRNF rates, batched R = 5): "
              f"{table_s / 60:.0f} minutes on one core "
              f"({table_s / 120:.0f} minutes with the configurations split over 2 cores). "
              "The issue's target is under 15 minutes on 2 cores: "
              + ("met." if table_s / 2 < 900 else "not met; the per-step cost is Python and "
                 "torch-dispatch overhead on tensors of a few elements (100 sequential steps per "
                 "iteration), which batching over runs amortises but cannot remove.")
              + " The CasADi engine (`toolbox/vgl/engine_casadi.py`, same numbers) removes "
              "that overhead: `reports/vgl_engine_speed.md`, `reports/vgl_paper7_rho0.001.md`.",
              ""]
    out = ROOT / "reports" / "vgl_speed.md"
    out.write_text("\n".join(lines) + "\n")
    print(out)


if __name__ == "__main__":
    main()
