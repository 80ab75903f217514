"""Iterations per second of the value-gradient learners on the robot: torch engine vs CasADi engine.

For MLP, RNF and TSRNF networks (RNF and TSRNF with and without theta), VGL(0.9) and SNVGL(0.9)
on the circle-tracking task (rho = 0.001, 100 steps per iteration), ``R = 5`` runs, in the same
process: the torch engine (:func:`toolbox.vgl.common.train`, runs batched) and the CasADi engine
(:func:`toolbox.vgl.engine_casadi.train`, one function call per iteration, runs mapped), each
after one warm-up iteration; the CasADi function's build time is reported apart. Reported:
run-iterations per second (runs x iterations / wall time) and their ratio, and from the CasADi
rates the estimated wall time of paper VII's table for one noise level (8 configurations x 5 runs
x 12000 iterations on 2 worker processes). Writes ``reports/vgl_engine_speed.md``.

Run: ``OMP_NUM_THREADS=1 python benchmarks/vgl_engine_speed.py`` (``TOOLBOX_FAST=1``: fewer
iterations).
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import torch

from toolbox.base import budget
from toolbox.vgl import engine_casadi, make_agent, tasks
from toolbox.vgl.common import train

ROOT = Path(__file__).resolve().parents[1]
FAST = budget().fast
TORCH_ITERATIONS = 2 if FAST else 6
CASADI_ITERATIONS = 5 if FAST else 60
RUNS = 5
CONFIGS = (("mlp", None), ("rnf", True), ("rnf", False), ("tsrnf", True), ("tsrnf", False))


def _agent(algo: str, net: str, theta: bool | None):
    options = {} if theta is None else {"net_options": {"theta": theta}}
    return make_agent(algo, tasks.make("diffdrive", rho=0.001), runs=RUNS, seed=0, net=net,
                      lam=0.9, **options)


def torch_rate(algo: str, net: str, theta: bool | None) -> float:
    """Run-iterations per second of the torch engine."""
    agent = _agent(algo, net, theta)
    train(agent, 1, seed=0, show=False)  # warm-up
    start = time.perf_counter()
    train(agent, TORCH_ITERATIONS, seed=1, show=False)
    return RUNS * TORCH_ITERATIONS / (time.perf_counter() - start)


def casadi_rate(algo: str, net: str, theta: bool | None) -> tuple[float, float, int]:
    """Run-iterations per second of the CasADi engine, its build seconds, its instructions."""
    agent = _agent(algo, net, theta)
    start = time.perf_counter()
    engine = engine_casadi.CasadiEngine(agent)
    build = time.perf_counter() - start
    engine_casadi.train(agent, 1, seed=0, show=False, engine=engine)  # warm-up
    start = time.perf_counter()
    engine_casadi.train(agent, CASADI_ITERATIONS, seed=1, show=False, engine=engine)
    return (RUNS * CASADI_ITERATIONS / (time.perf_counter() - start), build,
            engine.one.n_instructions())


def _cpu_times() -> list[int] | None:
    """The machine's ``cpu`` line of ``/proc/stat`` (``None`` where there is none)."""
    try:
        with open("/proc/stat") as f:
            return [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None


def main() -> None:
    """Measure, print the table, write ``reports/vgl_engine_speed.md``."""
    torch.set_num_threads(1)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    cpu_start = _cpu_times()
    rows = []
    for net, theta in CONFIGS:
        for algo in ("vgl", "snvgl"):
            t = torch_rate(algo, net, theta)
            c, build, instructions = casadi_rate(algo, net, theta)
            rows.append((net, theta, algo, t, c, c / t, build, instructions))
            print(f"{net:6s} theta={theta!s:5s} {algo:6s} torch {t:7.1f} run-it/s, casadi "
                  f"{c:8.1f} run-it/s, ratio {c / t:6.1f}, build {build:4.1f} s, "
                  f"{instructions} instructions", flush=True)
    # paper VII table, one noise level: the 8 RNF/TSRNF configurations, 5 x 12000 run-iterations
    # each, on 2 worker processes (perfect balance assumed), builds included
    table = [(c, b) for net, theta, _, _, c, _, b, _ in rows if net != "mlp"]
    table_s = sum(5 * 12000 / c + b for c, b in table) / 2
    torch_s = sum(5 * 12000 / t for net, _, _, t, *_ in rows if net != "mlp") / 2
    ratios = [r[5] for r in rows]
    cpu_end = _cpu_times()
    steal = ""
    if cpu_start and cpu_end and len(cpu_end) > 7:
        delta = [b - a for a, b in zip(cpu_start, cpu_end, strict=False)]
        steal = (f"; the hypervisor took {100 * delta[7] / max(sum(delta[:8]), 1):.0f} % of the "
                 "vCPUs' time as steal while it ran")
    lines = [
        "# Value-gradient learners: torch engine vs CasADi engine", "",
        (f"`OMP_NUM_THREADS=1 python benchmarks/vgl_engine_speed.py`, one thread, "
         f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores shared "
         f"with other jobs (load average {load:.1f} when it started{steal}). Robot circle "
         "tracking "
         f"(rho = 0.001), lambda = 0.9, R = {RUNS} runs, 100 steps per iteration; torch "
         f"{TORCH_ITERATIONS} iterations, CasADi {CASADI_ITERATIONS} iterations, each after one "
         "warm-up iteration, both in the same process; run-iterations per second = runs x "
         "iterations / wall time. The CasADi engine computes the same numbers as the torch "
         "engine (`tests/test_vgl_engine.py`: weights and curves to 1e-9 relative); its "
         "function is built once per configuration (build column, not in the rates)."), "",
        ("| network | theta | algorithm | torch run-it/s | CasADi run-it/s | CasADi / torch | "
         "build s | instructions |"), "|---|---|---|---|---|---|---|---|",
    ]
    for net, theta, algo, t, c, ratio, build, instructions in rows:
        th = "-" if theta is None else ("with" if theta else "without")
        lines.append(f"| {net.upper()} | {th} | {algo.upper()}(0.9) | {t:.1f} | {c:.1f} | "
                     f"{ratio:.1f} | {build:.1f} | {instructions} |")
    lines += ["", (f"Speed-up {min(ratios):.0f}x to {max(ratios):.0f}x. Estimated wall time of "
                   f"paper VII's table for one noise level (8 configurations x 5 runs x 12000 "
                   f"iterations, 2 worker processes, builds included) from these rates: "
                   f"{table_s / 60:.1f} minutes with the CasADi engine, {torch_s / 60:.0f} "
                   "minutes with the torch engine. The measured run of the table is in "
                   "`reports/vgl_paper7_rho0.001.md`."), ""]
    out = ROOT / "reports" / "vgl_engine_speed.md"
    out.write_text("\n".join(lines) + "\n")
    print(out)


if __name__ == "__main__":
    main()
