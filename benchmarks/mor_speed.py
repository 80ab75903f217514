"""Speed of HC-PE, against balanced truncation measured in the same run.

Measures, with single-threaded BLAS (the targets are "on one core"), process CPU time and
wall time of:

* the whole building dendrogram (48 states down to 1) with the Pade and LS numerators
  (targets: under 2 s and under 5 s);
* HC-PE to order 10 on seeded ``control.rss`` systems of order 50, 100 and 200 and on
  Penzl's 1006-state FOM (target: under 60 s each), with the growth of time against n.

Balanced truncation of the same system is timed alongside and the ratio printed. Writes
``reports/mor_speed.md``; ``--json`` prints one object instead of the table.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/mor_speed.py``
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time

import control
import numpy as np
import scipy.linalg as sla
from toolbox.models import lti_benchmarks

from toolbox.mor.baselines import balanced_truncation
from toolbox.mor.hcpe import hcpe
from toolbox.mor.timedomain import step_mse


def penzl() -> control.StateSpace:
    """Penzl's FOM: 6 lightly damped and 1000 real poles (Penzl 2006)."""
    A = sla.block_diag([[-1, 100], [-100, -1]], [[-1, 200], [-200, -1]],
                       [[-1, 400], [-400, -1]], -np.diag(np.arange(1, 1001.0)))
    B = np.concatenate([10 * np.ones(6), np.ones(1000)])[:, None]
    return control.ss(A, B, B.T, 0)


def stable_rss(n: int, seed: int) -> control.StateSpace:
    """A seeded random SISO system with all poles at Re <= -1e-2 (control.rss, shifted)."""
    np.random.seed(seed)
    sys = control.rss(n, 1, 1)
    shift = max(0.0, sys.poles().real.max() + 1e-2)
    return control.ss(sys.A - shift * np.eye(n), sys.B, sys.C, sys.D)


def timed(fn, repeat: int = 1):
    best_cpu, best_wall, out = np.inf, np.inf, None
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        best_cpu = min(best_cpu, time.process_time() - c0)
        best_wall = min(best_wall, time.perf_counter() - w0)
    return out, best_cpu, best_wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="reports/mor_speed.md")
    args = ap.parse_args()
    rows = []
    building = lti_benchmarks.load("building")
    t_b = np.linspace(0.0, 20.0, 2001)
    bt, bt_cpu, _ = timed(lambda: balanced_truncation(building, 6), repeat=3)
    for num, target in (("pade", 2.0), ("ls", 5.0)):
        res, cpu, wall = timed(lambda num=num: hcpe(building, numerator=num, t=t_b), repeat=3)
        rows.append({"case": f"building dendrogram 48->1, {num}", "n": 48, "cpu_s": cpu,
                     "wall_s": wall, "target_s": target, "bt_cpu_s": bt_cpu,
                     "ratio_to_bt": cpu / bt_cpu, "mse_order6": res.mse[6],
                     "bt_mse_order6": step_mse(building, bt, t_b)})
    systems = [(f"rss n={n} (seed {args.seed + n})", stable_rss(n, args.seed + n))
               for n in (50, 100, 200)] + [("Penzl FOM n=1006", penzl())]
    for name, sys in systems:
        bt, bt_cpu, _ = timed(lambda sys=sys: balanced_truncation(sys, 10))
        for num in ("ls", "pade"):
            res, cpu, wall = timed(lambda sys=sys, num=num: hcpe(sys, numerator=num,
                                                                  min_order=10))
            lv = res.level(10)
            rows.append({"case": f"{name} -> 10, {num}", "n": sys.nstates, "cpu_s": cpu,
                         "wall_s": wall, "target_s": 60.0, "bt_cpu_s": bt_cpu,
                         "ratio_to_bt": cpu / bt_cpu, "mse_order10": lv.mse,
                         "bt_mse_order10": step_mse(sys, bt, res.prep.t),
                         "prestage": res.prestage})
    ls_rows = [r for r in rows if r["case"].endswith(", ls") and r["n"] >= 50]
    slope = np.polyfit(np.log([r["n"] for r in ls_rows]), np.log([r["cpu_s"] for r in ls_rows]),
                       1)[0]
    summary = {"rows": rows, "ls_time_growth_exponent": float(slope)}
    if args.json:
        print(json.dumps(summary, default=float))
        return 0
    lines = ["# HC-PE speed (single-threaded BLAS; CPU seconds, best of runs)", "",
             f"Written by `OMP_NUM_THREADS=1 python benchmarks/mor_speed.py --seed {args.seed}`.",
             "",
             "| case | n | CPU s | wall s | target s | BT CPU s | ratio to BT | HC-PE MSE | BT MSE |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mse = r.get("mse_order6", r.get("mse_order10"))
        bmse = r.get("bt_mse_order6", r.get("bt_mse_order10"))
        lines.append(f"| {r['case']} | {r['n']} | {r['cpu_s']:.2f} | {r['wall_s']:.2f} | "
                     f"{r['target_s']:.0f} | {r['bt_cpu_s']:.2f} | {r['ratio_to_bt']:.1f} | "
                     f"{mse:.3e} | {bmse:.3e} |")
    lines += ["", f"LS time grows as n^{slope:.2f} over n = 50..1006 (log-log fit).", "",
              ("MSE columns: step-response MSE at the reported order (building: order 6 on "
               "t = 0..20 s, 2001 points; others: order 10 on the default grid).")]
    text = "\n".join(lines)
    print(text)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as f:
        f.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
