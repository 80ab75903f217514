"""HC-PE at scale (issue 13 item 4): large models, every numerator, against BT in the same run.

Systems (``toolbox.models.mor_suite``, built from physics and seeded definitions):

* ``chain270``: 135 unit masses and springs, light Rayleigh damping (zeta 0.005), 270 states,
  135 clustering units, reduced to order 10 (target: <= 30 s on 2 cores);
* ``mixed1006``: three resonant pairs on top of 1000 real poles, 1006 states, reduced to order
  10 (target: <= 10 s on 2 cores).

For each: balanced truncation and singular perturbation, then ``reduce_model`` with
``numerator="pade"``, ``"ga"``, ``"ls"`` and ``"ls"`` with ``refine=True``; the CPU and wall
seconds of each, the ratio of CPU time to BT's, the relative step MSE (step MSE over the mean
square of the original's step response, on the clustering grid) and the process's peak memory.
BLAS runs single-threaded, so CPU seconds are what one quiet core would take (an upper bound
for two).

Quality of the lazy search: on systems small enough for the exhaustive search, the relative
step MSE of the lazy, near-neighbour search (``max_units=4``: lazy from the first level)
against the exhaustive one (``max_units`` above the number of units), Pade and LS, at three
orders; the worst ratio is printed.

Fidelity (issue 13 item 7): the building model at order 6 (t = 0..20 s, 2001 points, the
seed's grid) with HC-PE-PA and HC-PE-GA for each cluster-centre rule, beside the seed's
published 1.758e-09 and 6.807e-10; and the triple-pendulum LQR loop at order 3, relative step
MSE per output for HC-PE-PA (IDM and improved centres), BT, SPA and HC-PE-LS (+ refine).

Writes ``reports/mor_scale.md`` (the command at its top); ``--json`` prints one JSON object.

Run: ``.venv/bin/python benchmarks/mor_scale.py``
"""

from __future__ import annotations

import argparse
import json
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import resource
import time
import warnings

import numpy as np
from toolbox.models import lti_benchmarks, mor_suite

from toolbox import reduce_model
from toolbox.mor.centres import CENTRES
from toolbox.mor.hcpe import hcpe
from toolbox.mor.timedomain import default_time_grid, step_response
from toolbox.progress import progress

RUNS = (("bt", {"method": "bt"}), ("spa", {"method": "spa"}),
        ("hcpe-pade", {"numerator": "pade"}), ("hcpe-ga", {"numerator": "ga"}),
        ("hcpe-ls", {"numerator": "ls"}), ("hcpe-ls-refine", {"numerator": "ls", "refine": True}))


def _response(sys, t):
    return step_response(*(np.asarray(getattr(sys, k), dtype=float) for k in "ABCD"), t)


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def scale_rows(seed: int) -> list[dict]:
    systems = [("chain270", mor_suite.mass_spring_chain(135), 10, 30.0),
               ("mixed1006", mor_suite.resonant_real(1000), 10, 10.0)]
    rows = []
    for name, model, order, target in systems:
        t = default_time_grid(model.poles())
        y = _response(model, t)
        scale = float(np.mean(y ** 2))
        bt_cpu = None
        for label, kw in progress(RUNS, desc=name, unit="run"):
            extra = {"seed": seed} if label == "hcpe-ga" else {}
            c0, w0 = time.process_time(), time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                red = reduce_model(model, order, **kw, **extra)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            bt_cpu = cpu if label == "bt" else bt_cpu
            rel = float(np.mean((_response(red, t) - y) ** 2)) / scale
            rows.append({"system": name, "n": model.nstates, "order": order, "method": label,
                         "cpu_s": cpu, "wall_s": wall, "ratio_to_bt": cpu / bt_cpu,
                         "target_s": target, "rel_step_mse": rel, "states": red.nstates,
                         "peak_mib": _peak_mib()})
    return rows


def lazy_rows() -> list[dict]:
    systems = [("building", lti_benchmarks.load("building"), (4, 6, 10)),
               ("chain40", mor_suite.mass_spring_chain(20), (4, 6, 10)),
               ("random30", mor_suite.random_stable(30, seed=0), (2, 4, 6)),
               ("mixed66", mor_suite.resonant_real(60), (4, 6, 10))]
    rows = []
    for name, model, orders in progress(systems, desc="lazy vs exhaustive", unit="system"):
        for num in ("pade", "ls"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                c0 = time.process_time()
                full = hcpe(model, numerator=num, min_order=min(orders), max_units=10 ** 6)
                c1 = time.process_time()
                lazy = hcpe(model, numerator=num, min_order=min(orders), max_units=4)
                c2 = time.process_time()
            scale = float(np.mean(full.prep.y ** 2))
            for r in orders:
                rows.append({"system": name, "units": full.units.size, "numerator": num,
                             "order": r, "exhaustive": full.level(r).mse / scale,
                             "lazy": lazy.level(r).mse / scale,
                             "ratio": lazy.level(r).mse / full.level(r).mse,
                             "exhaustive_cpu_s": c1 - c0, "lazy_cpu_s": c2 - c1})
    return rows


def fidelity(seed: int) -> dict:
    building = lti_benchmarks.load("building")
    t = np.linspace(0.0, 20.0, 2001)
    out: dict = {"building": [], "pendulum": {}}
    for center in progress(CENTRES, desc="fidelity", unit="centre"):
        res = hcpe(building, t=t, center=center, min_order=6)
        _, ga = res.ga(6, seed=seed)
        out["building"].append({"center": center, "pa": res.mse[6], "ga": ga.mse})
    loop = mor_suite.pendulum_loop()
    tp = default_time_grid(loop.poles())
    y = _response(loop, tp)
    ms = np.mean(y ** 2, axis=0).ravel()
    runs = {"hcpe-pade (idm)": {"center": "idm"}, "hcpe-pade (improved)": {},
            "bt": {"method": "bt"}, "spa": {"method": "spa"}, "hcpe-ls": {"numerator": "ls"},
            "hcpe-ls-refine": {"numerator": "ls", "refine": True}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for label, kw in runs.items():
            red = reduce_model(loop, 3, **kw)
            err = np.mean((_response(red, tp) - y) ** 2, axis=0).ravel() / ms
            out["pendulum"][label] = err.tolist()
    out["pendulum_outputs"] = list(loop.output_labels)
    return out


def report(scale: list[dict], lazy: list[dict], fid: dict, command: str) -> str:
    lines = [f"<!-- generated by: {command} -->", "# HC-PE at scale", "",
             f"Command: `{command}`", "",
             ("Single-threaded BLAS; CPU seconds of this process (what one quiet core takes) and "
             "wall seconds on this machine (shared, so wall time includes waiting). Ratio: CPU "
             "time over balanced truncation's in the same run. Relative step MSE: step MSE over "
             "the mean square of the original's step response, on the clustering grid (2001 "
             "points, five time constants of the slowest pole). Peak: the process's resident "
             "memory so far."), "",
             ("| system | n | order | method | CPU s | wall s | ratio to BT | target s | "
              "rel. step MSE | states | peak MiB |"),
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in scale:
        lines.append(f"| {r['system']} | {r['n']} | {r['order']} | {r['method']} | "
                     f"{r['cpu_s']:.2f} | {r['wall_s']:.2f} | {r['ratio_to_bt']:.2f} | "
                     f"{r['target_s']:.0f} | {r['rel_step_mse']:.3e} | {r['states']} | "
                     f"{r['peak_mib']:.0f} |")
    worst = max(lazy, key=lambda r: r["ratio"])
    lines += ["", "## Lazy near-neighbour search against the exhaustive search", "",
              ("`max_units=4` runs the lazy search from the first level; the exhaustive search "
               "scores every admissible merge at every level. Ratio: lazy over exhaustive "
               "relative step MSE (< 1: the lazy search found a better model)."), "",
              ("| system | units | numerator | order | exhaustive | lazy | ratio | "
               "exhaustive CPU s | lazy CPU s |"), "|---|---|---|---|---|---|---|---|---|"]
    for r in lazy:
        lines.append(f"| {r['system']} | {r['units']} | {r['numerator']} | {r['order']} | "
                     f"{r['exhaustive']:.3e} | {r['lazy']:.3e} | {r['ratio']:.3f} | "
                     f"{r['exhaustive_cpu_s']:.2f} | {r['lazy_cpu_s']:.2f} |")
    lines += ["", (f"Worst ratio: {worst['ratio']:.3f} ({worst['system']}, "
                   f"{worst['numerator']}, order {worst['order']}).")]
    lines += ["", "## Fidelity: the building model at order 6", "",
              ("Step MSE on t = 0..20 s, 2001 points. The seed: HC-PE-PA 1.758e-09, "
               "HC-PE-GA 6.807e-10 (GA: scipy differential evolution, semi-random start, "
               "defaults of `HCPEResult.ga`)."), "",
              "| centre | HC-PE-PA | PA / seed | HC-PE-GA | GA / seed |", "|---|---|---|---|---|"]
    for r in fid["building"]:
        lines.append(f"| {r['center']} | {r['pa']:.4e} | {r['pa'] / 1.758e-9:.3f} | "
                     f"{r['ga']:.4e} | {r['ga'] / 6.807e-10:.3f} |")
    outs = fid["pendulum_outputs"]
    lines += ["", "## Fidelity: the triple-pendulum LQR loop at order 3", "",
              ("Relative step MSE per output (step MSE over the output's mean square; 1 is the "
               "zero model), default grid."), "",
              "| method | " + " | ".join(outs) + " |", "|---" * (len(outs) + 1) + "|"]
    for label, err in fid["pendulum"].items():
        lines.append(f"| {label} | " + " | ".join(f"{e:.3g}" for e in err) + " |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the GA numerator")
    ap.add_argument("--json", action="store_true", help="print one JSON object, no report")
    ap.add_argument("--out", default="reports/mor_scale.md")
    args = ap.parse_args()
    fid = fidelity(args.seed)
    lazy = lazy_rows()
    scale = scale_rows(args.seed)
    if args.json:
        print(json.dumps({"scale": scale, "lazy_vs_exhaustive": lazy, "fidelity": fid}))
        return 0
    command = "python " + " ".join(["benchmarks/mor_scale.py", *sys.argv[1:]])
    text = report(scale, lazy, fid, command)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as f:
        f.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
