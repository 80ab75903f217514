"""NSVGL(0.98) with TSRNF networks on the robot at the seed's budget (paper VI): 12,000
iterations x 5 runs on the compiled program, against the previous torch engine and today's eager
runner on a few iterations in the same run.

The task is circle tracking (rho = 0.001, 100 steps per iteration, ``n_steps = 10``), five runs
batched in one agent, the runs mapped over ``--threads`` threads. The baselines, measured first:
the same program run eagerly in torch (``--baseline-iterations``) and the code before the
learners were written once (``--old-rev``, exported from git and run in a subprocess: its torch
NSVGL, the only engine it had). Reported: wall time of the full run (build included), seconds per
iteration, the ratios, the learning outcome (final MSE, divergences) and the machine's load.
Writes ``reports/nsvgl_speed.md``.

Run: ``OMP_NUM_THREADS=1 nice python benchmarks/nsvgl_speed.py`` (``--iterations N`` for a
shorter run; ``TOOLBOX_FAST=1``: 20 iterations).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from vgl_engine_speed import OLD_REV, export_old, load_line, old_seconds

from toolbox.base import budget
from toolbox.vgl import make_agent, tasks
from toolbox.vgl.common import train

ROOT = Path(__file__).resolve().parents[1]
RUNS, LAM = 5, 0.98
TARGET_S = 600.0


def _agent():
    return make_agent("nsvgl", tasks.make("diffdrive", rho=0.001), runs=RUNS, seed=0,
                      net="tsrnf", lam=LAM)


def main() -> None:
    """Measure, print, write ``reports/nsvgl_speed.md``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=20 if budget().fast else 12000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--baseline-iterations", type=int, default=2)
    parser.add_argument("--old-rev", default=OLD_REV)
    args = parser.parse_args()
    torch.set_num_threads(1)
    load_start = load_line()

    agent = _agent()
    train(agent, 1, seed=0, show=False, engine="torch")
    start = time.perf_counter()
    train(agent, args.baseline_iterations, seed=1, show=False, engine="torch")
    eager = (time.perf_counter() - start) / args.baseline_iterations
    print(f"eager torch runner: {eager:.3f} s/iteration", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        old = old_seconds(Path(tmp), "nsvgl", "tsrnf", LAM, RUNS, args.baseline_iterations) \
            if export_old(args.old_rev, Path(tmp)) else None
    if old is not None:
        print(f"previous torch engine ({args.old_rev}): {old['s']:.3f} s/iteration", flush=True)

    agent = _agent()
    start, cpu_start = time.perf_counter(), time.process_time()
    build = agent.compile("thread" if args.threads > 1 else "serial", args.threads, expand=True)
    res = train(agent, args.iterations, seed=0, show=None)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    per_it = res.wall_s / args.iterations
    s = res.summary()
    print(f"compiled: {args.iterations} iterations x {RUNS} runs in {wall:.1f} s "
          f"(build {build:.2f} s), {per_it:.4f} s/iteration", flush=True)
    full_est = build + 12000 * per_it
    # on two cores of its own the run would take its CPU seconds over the threads it used
    cpu_est = cpu * 12000 / args.iterations / max(args.threads, 1)
    lines = [
        "# NSVGL(0.98) with TSRNF on the robot: 12,000 iterations x 5 runs", "",
        (f"Command: `OMP_NUM_THREADS=1 nice python benchmarks/nsvgl_speed.py --iterations "
         f"{args.iterations} --threads {args.threads}`."), "",
        (f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores shared "
         f"with other jobs ({load_start} at the start, {load_line()} at the end). Circle "
         f"tracking, rho = 0.001, 100 steps per iteration, n_steps = 10, {RUNS} runs batched, "
         f"mapped over {args.threads} thread(s)."), "",
        "| engine | iterations | seconds per iteration | ratio to the compiled program |",
        "|---|---|---|---|",
        f"| compiled program (default) | {args.iterations} | {per_it:.4f} | 1 |",
        (f"| same program, eager torch | {args.baseline_iterations} | {eager:.3f} | "
         f"{eager / per_it:.0f} |"),
    ]
    if old is not None:
        lines.append(f"| previous torch engine (`{args.old_rev}`) | {args.baseline_iterations} | "
                     f"{old['s']:.3f} | {old['s'] / per_it:.0f} |")
    final = np.array(s["mse_final_iter_per_run"], dtype=float)
    lines += [
        "",
        (f"Wall time of the compiled run: {wall:.1f} s ({wall / 60:.1f} min; build "
         f"{build:.2f} s); for 12,000 iterations: {full_est / 60:.1f} min of wall time "
         f"{'measured' if args.iterations == 12000 else 'estimated from this rate'} on the "
         f"shared machine, against the target of {TARGET_S / 60:.0f} min "
         f"({'met' if full_est <= TARGET_S else 'not met'}). CPU time of the run: {cpu:.0f} s "
         f"over {args.threads} thread(s), so {cpu_est / 60:.1f} min of wall time for 12,000 "
         f"iterations on {args.threads} core(s) of its own "
         f"({'met' if cpu_est <= TARGET_S else 'not met'})."),
        "",
        (f"Outcome: MSE over all iterations {s['mse_all_iter']}, at the last iteration "
         f"{s['mse_final_iter']} (per run: "
         f"{', '.join('-' if not np.isfinite(v) else f'{v:.4g}' for v in final)}), "
         f"{s['diverged']} of {RUNS} runs diverged."), "",
    ]
    out = ROOT / "reports" / "nsvgl_speed.md"
    out.write_text("\n".join(lines) + "\n")
    print(out)


if __name__ == "__main__":
    main()
