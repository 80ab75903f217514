"""Seconds per learning iteration of the value-gradient learners on the robot: the compiled
program (the default), the same program run eagerly in torch, and the engines before the
learners were written once.

For each learner (VGL(0.9), DHP, SNVGL(0.9), optimal torque, NSVGL(0.98)) and network (MLP, FNN,
RNF, TSRNF), ``R = 5`` runs of 100-step iterations on the circle-tracking task (rho = 0.001), in
the same run: the compiled program (flattened, as :func:`toolbox.vgl.common.train` builds it for
long runs; build apart, then ``COMPILED`` iterations), the eager torch
runner (``EAGER`` iterations) and the previous code (``--old-rev``, exported from git into a
temporary folder and run in a subprocess: its CasADi engine for VGL, DHP, SNVGL and optimal
torque, its torch engine for NSVGL, which had no compiled path). Each after one warm-up
iteration, one thread. Writes ``reports/vgl_engine_speed.md``.

Run: ``OMP_NUM_THREADS=1 nice python benchmarks/vgl_engine_speed.py`` (``TOOLBOX_FAST=1``: fewer
iterations and networks).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

import torch

from toolbox.base import budget
from toolbox.vgl import make_agent, tasks
from toolbox.vgl.common import train

ROOT = Path(__file__).resolve().parents[1]
FAST = budget().fast
COMPILED = 3 if FAST else 20
EAGER = 1 if FAST else 2
OLD = 1 if FAST else 3
RUNS = 5
#: the last commit before the learners were written once against toolbox.xp
OLD_REV = "2965a97"
LEARNERS = (("vgl", 0.9), ("dhp", None), ("snvgl", 0.9), ("torque", 0.9), ("nsvgl", 0.98))
NETS = ("mlp", "tsrnf") if FAST else ("mlp", "fnn", "rnf", "tsrnf")

_OLD_SNIPPET = """
import json, sys, time, torch
torch.set_num_threads(1)
from toolbox.vgl import make_agent, tasks
from toolbox.vgl.common import train
algo, net, lam, runs, iterations = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), \\
    int(sys.argv[5])
opts = {} if lam == "None" else {"lam": float(lam)}
agent = make_agent(algo, tasks.make("diffdrive", rho=0.001), runs=runs, seed=0, net=net, **opts)
if algo == "nsvgl":
    run, build = train, 0.0
else:
    from toolbox.vgl import engine_casadi
    start = time.perf_counter()
    eng = engine_casadi.CasadiEngine(agent)
    build = time.perf_counter() - start
    def run(a, n, seed, show):
        return engine_casadi.train(a, n, seed=seed, show=show, engine=eng)
run(agent, 1, seed=0, show=False)
start = time.perf_counter()
run(agent, iterations, seed=1, show=False)
print(json.dumps({"s": (time.perf_counter() - start) / iterations, "build_s": build,
                  "engine": "torch" if algo == "nsvgl" else "casadi"}))
"""


def export_old(rev: str, folder: Path) -> bool:
    """The previous code (``toolbox``, ``models``, ``mjcf`` at ``rev``) into ``folder``; False
    where git or the revision is not available."""
    try:
        blob = subprocess.run(["git", "archive", rev, "toolbox", "models", "mjcf"], cwd=ROOT,
                              capture_output=True, check=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return False
    with tarfile.open(fileobj=BytesIO(blob)) as tar:
        tar.extractall(folder, filter="data")
    return True


def old_seconds(folder: Path, algo: str, net: str, lam: float | None, runs: int,
                iterations: int) -> dict | None:
    """Seconds per iteration of the previous code (``None`` where it could not run)."""
    env = {**os.environ, "PYTHONPATH": str(folder), "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", _OLD_SNIPPET, algo, net, str(lam), str(runs),
                          str(iterations)], cwd=folder, env=env, capture_output=True, text=True,
                         timeout=3600, check=False)
    if out.returncode != 0:
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def _agent(algo: str, net: str, lam: float | None, runs: int):
    options = {} if lam is None else {"lam": lam}
    return make_agent(algo, tasks.make("diffdrive", rho=0.001), runs=runs, seed=0, net=net,
                      **options)


def new_seconds(algo: str, net: str, lam: float | None, runs: int, iterations: int,
                engine: str, threads: int = 1) -> tuple[float, float]:
    """Seconds per iteration of the current code on ``engine``, and the build seconds."""
    agent = _agent(algo, net, lam, runs)
    build = agent.compile("thread" if threads > 1 else "serial", threads, expand=True) \
        if engine == "casadi" else 0.0
    train(agent, 1, seed=0, show=False, engine=engine)
    start = time.perf_counter()
    train(agent, iterations, seed=1, show=False, engine=engine)
    return (time.perf_counter() - start) / iterations, build


def load_line() -> str:
    """The load averages, for the report."""
    one, five, _ = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return f"load average {one:.1f} (1 min), {five:.1f} (5 min)"


def main() -> None:
    """Measure, print the table, write ``reports/vgl_engine_speed.md``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old-rev", default=OLD_REV)
    parser.add_argument("--nets", default=",".join(NETS), help="comma-separated networks")
    parser.add_argument("--learners", default=",".join(a for a, _ in LEARNERS),
                        help="comma-separated learners")
    args = parser.parse_args()
    nets, chosen = args.nets.split(","), args.learners.split(",")
    torch.set_num_threads(1)
    start_load = load_line()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        have_old = export_old(args.old_rev, Path(tmp))
        for algo, lam in [(a, lam) for a, lam in LEARNERS if a in chosen]:
            for net in nets:
                comp, build = new_seconds(algo, net, lam, RUNS, COMPILED, "casadi")
                eager, _ = new_seconds(algo, net, lam, RUNS, EAGER, "torch")
                old = old_seconds(Path(tmp), algo, net, lam, RUNS, OLD) if have_old else None
                rows.append((algo, lam, net, comp, build, eager, old))
                old_txt = "-" if old is None else f"{old['s']:.4f} s ({old['engine']})"
                print(f"{algo:6s} {net:5s} compiled {comp:.4f} s/it (build {build:.2f} s), "
                      f"eager {eager:.3f} s/it, old {old_txt}", flush=True)
    lines = [
        "# Value-gradient learners: the compiled program, the eager runner, the previous code",
        "",
        (f"Command: `{'TOOLBOX_FAST=1 ' if FAST else ''}OMP_NUM_THREADS=1 nice python "
         f"benchmarks/vgl_engine_speed.py --old-rev {args.old_rev} --nets {args.nets} "
         f"--learners {args.learners}`."), "",
        (f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores shared "
         f"with other jobs ({start_load} at the start, {load_line()} at the end), one thread. "
         f"Robot circle tracking (rho = 0.001), R = {RUNS} runs, 100 steps per iteration; "
         f"seconds per iteration of all runs after one warm-up iteration: the compiled program "
         f"({COMPILED} iterations; the build apart), the same program eagerly in torch ({EAGER}), "
         f"the previous code at `{args.old_rev}` ({OLD}; its CasADi engine, or its torch engine "
         "for NSVGL, which had none). Default settings of each learner; lambda as shown."), "",
        ("| learner | net | compiled s/it | build s | eager s/it | previous s/it (engine) | "
         "previous / compiled | eager / compiled |"),
        "|---|---|---|---|---|---|---|---|",
    ]
    for algo, lam, net, comp, build, eager, old in rows:
        name = algo.upper() + ("" if lam is None else f"({lam})")
        prev = "-" if old is None else f"{old['s']:.4f} ({old['engine']})"
        ratio = "-" if old is None else f"{old['s'] / comp:.1f}"
        lines.append(f"| {name} | {net.upper()} | {comp:.4f} | {build:.2f} | {eager:.3f} | "
                     f"{prev} | {ratio} | {eager / comp:.0f} |")
    out = ROOT / "reports" / "vgl_engine_speed.md"
    out.write_text("\n".join(lines) + "\n")
    print(out)


if __name__ == "__main__":
    main()
