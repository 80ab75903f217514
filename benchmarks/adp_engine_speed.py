"""The two engines of the on-line HDP learners' one source, in the same process.

Each algorithm trains the table's 100-run cell (analytic cart-pole, Si & Wang's protocol: 1000
steps to succeed, internal cycles 50/100) for ``--steps`` batched steps with the compiled engine
(the default, ``engine="casadi"``) and the eager torch engine, from the same seed. Both run the same
cycle functions (``tests/test_adp_engine.py``), so the runs take the same course until rounding
differences grow, and the ratio of times is the speed-up. Wall and CPU seconds are both reported
(on a shared machine the CPU time of the process is the steadier figure). The compiled engine's
cost falls as runs finish (it cycles only the runs that need it), so the ratio grows with
``--steps``; the first steps, with every run learning, are its worst case.

Usage: ``OMP_NUM_THREADS=1 python benchmarks/adp_engine_speed.py [--steps 500] [--algos
adhdp,hdp,hdp-lambda,nshdp,grhdp] [--json]``. Writes ``reports/adp_engine_speed.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import torch

from toolbox.adp import make_agent, runner, tasks
from toolbox.experiments.adp_cartpole import ALGOS


def run_cell(algo: str, engine: str, steps: int, seed: int) -> dict[str, float]:
    """Wall seconds (agent construction included) and how many runs were still learning."""
    task = tasks.make("cartpole")
    start, cpu = time.perf_counter(), time.process_time()
    agent = make_agent(algo, task, runs=100, seed=seed, engine=engine, **ALGOS.get(algo, {}))
    res = runner.train(agent, task, runs=100, seed=seed, max_steps=steps, progress_bar=False)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    return {"wall_s": wall, "ms_per_step": 1e3 * wall / res.steps, "cpu_s": cpu,
            "cpu_ms_per_step": 1e3 * cpu / res.steps, "steps": res.steps,
            "learning_at_end": int(res.unfinished.sum()), "succeeded": int(res.success.sum())}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--algos", default="adhdp,hdp,hdp-lambda,nshdp,grhdp")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rows = {}
    for algo in args.algos.split(","):
        cas = run_cell(algo, "casadi", args.steps, args.seed)
        tor = run_cell(algo, "torch", args.steps, args.seed)
        rows[algo] = {"torch": tor, "casadi": cas, "speedup": tor["cpu_s"] / cas["cpu_s"]}
        if not args.json:
            print(f"{algo}: torch {tor['cpu_ms_per_step']:.1f} CPU ms/step, casadi "
                  f"{cas['cpu_ms_per_step']:.1f} CPU ms/step, speed-up "
                  f"{rows[algo]['speedup']:.1f}x", file=sys.stderr)
    load = os.getloadavg()[0]
    lines = [(f"# On-line HDP learners: compiled vs eager engine of the one source ({args.steps} "
             "batched steps of the 100-run cart-pole cell, 1 thread)"), "",
             (f"Command: `OMP_NUM_THREADS=1 python benchmarks/adp_engine_speed.py --steps "
             f"{args.steps} --algos {args.algos}`. Both engines in one process, one after the "
             f"other (the compiled one first, its compilation included); load average at the end "
             f"{load:.1f} on {os.cpu_count()} cores. CPU ms/step is the process's CPU time, the "
             "steadier figure on a shared machine; the ratio is the measure."), "",
             ("| algorithm | torch CPU ms/step (wall) | casadi CPU ms/step (wall) | speed-up (CPU) "
             "| runs still learning (torch / casadi) |"), "|---|---|---|---|---|"]
    for algo, r in rows.items():
        lines.append(f"| {algo} | {r['torch']['cpu_ms_per_step']:.1f} "
                     f"({r['torch']['ms_per_step']:.1f}) | {r['casadi']['cpu_ms_per_step']:.1f} "
                     f"({r['casadi']['ms_per_step']:.1f}) | {r['speedup']:.1f}x | "
                     f"{r['torch']['learning_at_end']} / {r['casadi']['learning_at_end']} |")
    lines += ["", ("Over a whole table cell (10,000 steps, most runs finished early) the compiled "
              "engine's cost per step falls further: `benchmarks/adp_fast_path.py`."), ""]
    text = "\n".join(lines)
    out = Path(__file__).resolve().parents[1] / "reports" / "adp_engine_speed.md"
    out.write_text(text)
    if args.json:
        print(json.dumps({"steps": args.steps, "results": rows, "report": str(out)}))
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
