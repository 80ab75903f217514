"""Model reduction at scale (issue 19): sparse physics models of 10^4 to 10^5 states.

Systems (``toolbox.models.mor_large.suite``): 2-D heat plates of 10^4 and 10^5 states, a
Kirchhoff plate (second-order, Rayleigh damping zeta 0.02, first-order form, 9800 states), a
random mass-spring-damper lattice (5000 states, seeded) and a finite-element heat plate with
its mass matrix as ``E`` (descriptor, 10^4 states). Each to orders 10 and 20 by:

* ``bt``, ``spa``, ``irka``: pyMOR through ``toolbox.mor.baselines.reduce_baseline`` (low-rank
  ADI Gramians; SPA = BT to the Gramians' rank, then dense SPA; pyMOR's IRKA, tol 1e-4 on the
  relative change of the shifts, at most 30 iterations, run only up to ``IRKA_MAX_N``
  states);
* ``hcpe-ls``, ``hcpe-ls-refine``: ``reduce_model`` on the sparse matrices, which clusters
  the dominant poles (``toolbox.mor.dominant``).

Measured per cell: the relative step MSE (step MSE over the mean square of the original's step
response) on the HC-PE grid (uniform, 2001 points over five time constants of the slowest
dominant pole) against the original's step response by sparse time stepping; the relative H2
and H-infinity errors against a reference ROM (pyMOR BT of the Gramians' full numerical rank,
at most 80 states, whose own H-infinity error bound is printed); wall seconds of a cold call
(``reduce_baseline`` builds its own pyMOR model, so each BT and SPA call computes the
Gramians again: a cold call) and the
process's peak resident memory during the cell (psutil, sampled every 20 ms). The 10^5-state
row is the issue's target: order 20 in <= 60 s and <= 8 GiB by BT and by HC-PE ls + refine.

Writes ``reports/mor_large.md`` (the command at its top, with ``uptime``'s load); ``--json``
prints one JSON object; ``--fast`` runs small sizes (above 1000 states) as a smoke test.

Run: ``nice .venv/bin/python benchmarks/mor_large.py``
"""

from __future__ import annotations

import argparse
import json
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import threading
import time
import warnings
from functools import partial
from pathlib import Path

import control
import numpy as np
import psutil
from toolbox.models import mor_large

from toolbox import reduce_model
from toolbox.mor import baselines, large
from toolbox.mor.timedomain import step_response
from toolbox.progress import progress

ORDERS = (10, 20)
BASELINES = ("bt", "spa", "irka")
HCPE = (("hcpe-ls", {"numerator": "ls"}), ("hcpe-ls-refine", {"numerator": "ls", "refine": True}))
IRKA_MAX_N = 20000
IRKA_TOL = 1e-4
IRKA_MAXITER = 30
REF_MAX = 80


class _PeakRSS:
    """Peak resident memory of this process while the block runs (psutil, every 20 ms)."""

    def __enter__(self):
        self._proc = psutil.Process()
        self.peak = self._proc.memory_info().rss
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)
        self._thread.start()
        return self

    def _watch(self):
        while not self._stop.wait(0.02):
            self.peak = max(self.peak, self._proc.memory_info().rss)

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, self._proc.memory_info().rss)
        return False


VERBOSE = [False]


def _timed(fn):
    with _PeakRSS() as mem:
        start, cpu = time.perf_counter(), time.process_time()
        out = fn()
        seconds = time.perf_counter() - start
        cpu = time.process_time() - cpu
    if VERBOSE[0]:
        print(f"  {getattr(fn, 'func', fn).__name__} {getattr(fn, 'args', ())[1:3]}: "
              f"{seconds:.1f} s wall, {cpu:.1f} s CPU", file=sys.stderr, flush=True)
    return out, (seconds, cpu), mem.peak / 2 ** 20


def _dense(model: control.StateSpace) -> tuple[np.ndarray, ...]:
    return tuple(np.asarray(getattr(model, k), dtype=float) for k in "ABCD")


def _errors(red: control.StateSpace, t: np.ndarray, y: np.ndarray, ref: control.StateSpace,
            yref: np.ndarray) -> dict:
    yr = step_response(*_dense(red), t)
    with np.errstate(over="ignore", invalid="ignore"):
        rel = float(np.mean((yr - y) ** 2) / np.mean(y ** 2))
        rel_ref = float(np.mean((yr - yref) ** 2) / np.mean(yref ** 2))
    diff = control.ss(ref.A, ref.B, ref.C, ref.D) - control.ss(red.A, red.B, red.C, red.D)
    out = {"rel_step_mse": rel if np.isfinite(rel) else float("inf"),
           "rel_step_mse_ref": rel_ref if np.isfinite(rel_ref) else float("inf")}
    try:
        out["rel_h2"] = float(control.norm(diff, 2) / control.norm(ref, 2))
        out["rel_hinf"] = float(control.norm(diff, "inf") / control.norm(ref, "inf"))
    except Exception as exc:  # noqa: BLE001 -- an unstable ROM has no H2 norm: reported
        out["norm_error"] = f"{type(exc).__name__}: {exc}"
    return out


def _bt_cell(lti_w, r: int, method: str):
    """BT or SPA of pyMOR on the Gramians cached in ``lti_w`` (``baselines._pymor_bt``)."""
    out = baselines._pymor_bt(lti_w, r, spa=method == "spa")
    return out[0], list(out[2]) if len(out) > 2 else []


def run_system(model: mor_large.LargeModel, seed: int, target: bool = False) -> dict:
    """Every method at both orders on one system (``target``: also the cold order-20 calls)."""
    mats = (model.A, model.B, model.C, model.D, model.E)
    row: dict = {"name": model.name, "n": model.n, "description": model.description,
                 "cells": []}
    prep = None
    for name, opts in HCPE:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out, sec, mib = _timed(partial(reduce_model, mats, list(ORDERS), full_output=True,
                                           **opts))
        for red, info in out:
            prep = info.hierarchy.prep
            row["cells"].append({"method": name, "order": info.order, "seconds": sec[0],
                                 "cpu": sec[1], "peak_mib": mib, "model": red, "shared": True,
                                 "refine_start": info.refine_start})
    dom = prep.dominant
    row["dominant"] = {"poles": dom.poles_considered, "step_share": dom.step_share,
                       "dc_share": dom.dc_share, "stepper": dom.stepper,
                       "stepper_error": dom.stepper_error, "seconds": dom.seconds}
    lti = large.as_lti(mats)
    lti_w = baselines._with_adi(lti)
    with baselines._pymor_quiet():
        hsv, t_gram, mib_gram = _timed(lti_w.hsv)
        adi = baselines._adi_converged(lti_w)
    row["gramian_seconds"], row["gramian_cpu"] = t_gram
    rank = int(np.sum(hsv > hsv[0] * np.finfo(float).eps * lti.order))
    k_ref = min(rank, REF_MAX, lti.order - 1)
    from pymor.reductors.bt import BTReductor

    with baselines._pymor_quiet():
        ref = baselines.lti_statespace(BTReductor(lti_w).reduce(k_ref, projection="sr"))
    row["reference"] = {"order": k_ref, "hinf_bound": float(2 * np.sum(hsv[k_ref:])),
                        "hsv0": float(hsv[0]), "adi": adi}
    yref = step_response(*_dense(ref), prep.t)
    row["stepper_vs_reference"] = float(np.mean((yref - prep.y) ** 2) / np.mean(prep.y ** 2))
    for r in ORDERS:
        for method in BASELINES:
            if method == "irka" and model.n > IRKA_MAX_N:
                row["cells"].append({"method": method, "order": r, "skipped":
                                     f"not run: n > {IRKA_MAX_N} (each iteration factors 2r "
                                     "shifted systems)"})
                continue
            try:
                with baselines._pymor_quiet(), warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    if method == "irka":
                        (red, binfo), sec, mib = _timed(partial(
                            baselines.reduce_baseline, lti, r, method, tol=IRKA_TOL,
                            maxiter=IRKA_MAXITER, seed=seed))
                        msgs = list(binfo.warnings)
                    else:
                        (red, msgs), sec, mib = _timed(partial(_bt_cell, lti_w, r, method))
                        sec = (sec[0] + t_gram[0], sec[1] + t_gram[1])
                        mib = max(mib, mib_gram)
                        msgs = adi + msgs
            except ValueError as exc:
                row["cells"].append({"method": method, "order": r, "skipped": str(exc)})
                continue
            row["cells"].append({"method": method, "order": r, "seconds": sec[0],
                                 "cpu": sec[1], "peak_mib": mib, "model": red,
                                 "warnings": msgs})
    if target:
        row["target"] = {}
        with baselines._pymor_quiet(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _, sec, mib = _timed(partial(baselines.reduce_baseline, lti, 20, "bt"))
            row["target"]["bt"] = {"seconds": sec[0], "cpu": sec[1], "peak_mib": mib}
            (red, info), sec, mib = _timed(partial(reduce_model, mats, 20, numerator="ls",
                                                   refine=True, full_output=True))
            row["target"]["hcpe-ls-refine"] = {"seconds": sec[0], "cpu": sec[1],
                                               "peak_mib": mib,
                                               "rel_step_mse": info.rel_step_mse}
    for cell in row["cells"]:
        red = cell.pop("model", None)
        if red is not None:
            cell.update(_errors(red, prep.t, prep.y, ref, yref))
    row["grid"] = {"points": int(prep.t.size), "end": float(prep.t[-1])}
    return row


def ratios(rows: list[dict], key: str = "rel_step_mse") -> list[dict]:
    """HC-PE ls + refine over the best baseline in relative step MSE (``key``: against the
    stepped response, or ``"rel_step_mse_ref"`` against the reference ROM's exact one)."""
    out = []
    for row in rows:
        for r in ORDERS:
            cells = {c["method"]: c for c in row["cells"] if c["order"] == r and key in c}
            base = {m: cells[m][key] for m in BASELINES if m in cells}
            if "hcpe-ls-refine" not in cells or not base:
                continue
            best = min(base, key=base.get)
            out.append({"system": row["name"], "order": r, "best": best,
                        "best_mse": base[best], "hcpe": cells["hcpe-ls-refine"][key],
                        "ratio": cells["hcpe-ls-refine"][key] / base[best]
                        if base[best] > 0 else float("inf")})
    return out


def _load(row: dict, key: str) -> str:
    text = row.get("load", {}).get(key, "")
    return text.split("load average:")[-1].strip() if text else "-"


def _f(x, spec=".2e") -> str:
    return "-" if x is None else format(x, spec)


def markdown(res: dict, command: str) -> str:
    lines = [
        "# Model reduction at scale: sparse models of 10^4 to 10^5 states",
        "",
        f"Generated by `{command}` (seed {res['seed']})."
        + ("" if res.get("complete", True) else " PARTIAL: the run had not finished every "
           "system when this was written."),
        ("Load: `uptime`'s averages before and after each system, in the system table. 2 "
         "cores shared with other work: wall seconds are that machine's, CPU seconds what one "
         "core did."),
        "",
        ("Step MSE: relative (over the mean square of the original's step response), on the "
        "HC-PE grid (2001 points from 0 to five time constants of the slowest dominant pole), "
        "against the original's step response by sparse implicit time stepping "
        "(`toolbox.mor.dominant.step_response_sparse`). H2 and H-infinity: relative errors "
        "against the reference ROM (pyMOR BT of the Gramians' numerical rank, at most 80 "
        "states; its own a priori H-infinity bound in the system table). Time: wall seconds of "
        "a cold call (each BT and SPA call computes its Gramians) and the process's CPU seconds "
         "(BLAS single-threaded: what one quiet core takes). Memory: "
         "peak resident set of the process during the cell (psutil, sampled every 20 ms)."),
        "",
        "## Systems",
        "",
        ("| system | states | dominant poles | step share | stepper | stepper est. error | "
         "stepper vs reference (rel. MSE) | reference order | reference H-inf bound / sigma_1 | "
         "Gramians s | load (`uptime`) before / after |"),
        "| --- | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for row in res["rows"]:
        d = row["dominant"]
        lines.append(f"| {row['name']} ({row['description']}) | {row['n']} | {d['poles']} | "
                     f"{d['step_share']:.6f} | {d['stepper']} | {_f(d['stepper_error'])} | "
                     f"{_f(row['stepper_vs_reference'])} | {row['reference']['order']} | "
                     f"{_f(row['reference']['hinf_bound'] / row['reference']['hsv0'])} | "
                     f"{row['gramian_seconds']:.1f} | {_load(row, 'before')} / "
                     f"{_load(row, 'after')} |")
    lines += ["", "## Results", "",
              ("| system | order | method | rel. step MSE | vs reference ROM | rel. H2 | "
               "rel. H-inf | wall s | CPU s | peak MiB | note |"),
              "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
    for row in res["rows"]:
        for c in sorted(row["cells"], key=lambda c: (c["order"], c["method"])):
            note = c.get("skipped") or "; ".join(c.get("warnings", [])) or \
                (f"refine start: {c['refine_start']}" if c.get("refine_start") else "")
            if "norm_error" in c:
                note = (note + "; " if note else "") + c["norm_error"]
            lines.append(f"| {row['name']} | {c['order']} | {c['method']} | "
                         f"{_f(c.get('rel_step_mse'))} | {_f(c.get('rel_step_mse_ref'))} | "
                         f"{_f(c.get('rel_h2'))} | "
                         f"{_f(c.get('rel_hinf'))} | {_f(c.get('seconds'), '.1f')} | "
                         f"{_f(c.get('cpu'), '.1f')} | "
                         f"{_f(c.get('peak_mib'), '.0f')} | {note} |")
    lines += ["", "## HC-PE ls + refine against the best baseline (relative step MSE)", "",
              ("Against the stepped response (what HC-PE fits) and against the reference ROM's "
               "exact step response (independent of the stepper; below the stepper's own error, "
               "'stepper vs reference' in the system table, the first column is not "
               "meaningful)."),
              "",
              ("| system | order | best baseline | its MSE | HC-PE ls+refine | ratio | "
               "best vs reference | its MSE | HC-PE vs reference | ratio |"),
              "| --- | ---: | --- | ---: | ---: | ---: | --- | ---: | ---: | ---: |"]
    for q, g in zip(res["ratios"], res["ratios_ref"]):
        lines.append(f"| {q['system']} | {q['order']} | {q['best']} | {_f(q['best_mse'])} | "
                     f"{_f(q['hcpe'])} | {q['ratio']:.3g} | {g['best']} | "
                     f"{_f(g['best_mse'])} | {_f(g['hcpe'])} | {g['ratio']:.3g} |")
    tgt = res.get("target")
    if tgt:
        lines += ["", "## Closing note", "",
                  (f"The {tgt['n']}-state heat plate to order 20: BT {tgt['bt_s']:.1f} s wall, "
                   f"{tgt['bt_cpu']:.1f} s CPU (peak {tgt['bt_mib']:.0f} MiB), HC-PE ls + refine "
                   f"{tgt['hcpe_s']:.1f} s wall, {tgt['hcpe_cpu']:.1f} s CPU (peak "
                   f"{tgt['hcpe_mib']:.0f} MiB); targets 60 s and 8192 MiB. "
                   f"Worst ratio of HC-PE ls + refine to the best baseline over all rows: "
                   f"{max(q['ratio'] for q in res['ratios']):.3g} against the stepped response "
                   f"(<= 1: never worse); against the reference ROM "
                   f"{max(q['ratio'] for q in res['ratios_ref']):.3g}.")]
    bad = [row["name"] for row in res["rows"]
           if row["reference"]["hinf_bound"] > 1e-3 * row["reference"]["hsv0"]]
    lines += ["", "Reading the tables:", "",
              "- SPA keeps a feedthrough term, so its H2 error is infinite (`inf`).",
              ("- On the heat models (real poles, smooth patches) BT and SPA are exact to about "
               "1e-18 at order 10 and equal the reference ROM at order 20 (the Gramians' rank is "
               "below 20); every model's error against the stepped response is then the "
               "stepper's own error. HC-PE fits the stepped response, stepper error included, "
               "so it wins against it (ratio < 1) but carries that error (about 2e-14) against "
               "the "
               "exact reference, where BT and SPA are better."),
              ("- HC-PE fits the step response, not the frequency response: its H2 and "
               "H-infinity errors are larger than those of BT, SPA and IRKA on the heat models "
               "and the plate.")]
    if bad:
        lines.append(f"- {', '.join(bad)}: ADI did not converge (lightly damped), so the "
                     "reference ROM is poor (its bound in the system table) and the columns "
                     "against it, H2 and H-infinity included, are not meaningful; the stepped "
                     "response is the reference there.")
    return "\n".join(lines) + "\n"


def _result(rows: list[dict], args, load_before: str, complete: bool) -> dict:
    res = {"seed": args.seed, "fast": args.fast, "rows": rows, "ratios": ratios(rows),
           "ratios_ref": ratios(rows, "rel_step_mse_ref"),
           "load_before": load_before, "load_after": os.popen("uptime").read().strip(),
           "complete": complete}
    for row in rows:
        if "target" in row:
            t = row["target"]
            res["target"] = {"n": row["n"], "bt_s": t["bt"]["seconds"], "bt_cpu": t["bt"]["cpu"],
                             "bt_mib": t["bt"]["peak_mib"],
                             "hcpe_s": t["hcpe-ls-refine"]["seconds"],
                             "hcpe_cpu": t["hcpe-ls-refine"]["cpu"],
                             "hcpe_mib": t["hcpe-ls-refine"]["peak_mib"]}
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fast", action="store_true", help="small sizes (smoke test)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--out", default="reports/mor_large.md")
    ap.add_argument("--verbose", action="store_true", help="each call's time on stderr")
    ap.add_argument("--systems", nargs="*", default=None,
                    help="only these systems, in this order (names of mor_large.suite); the "
                         "others' rows are taken from --cache")
    ap.add_argument("--from-cache", action="store_true",
                    help="only rewrite the report from --cache (no computation)")
    ap.add_argument("--cache", default="reports/data/mor_large.json",
                    help="rows of finished systems (JSON), merged into the report")
    args = ap.parse_args(argv)
    VERBOSE[0] = args.verbose
    load_before = os.popen("uptime").read().strip()
    models = mor_large.suite(fast=args.fast, seed=args.seed)
    names = [m.name for m in models]
    big = max(m.n for m in models)
    if args.systems:
        unknown = sorted(set(args.systems) - set(names))
        if unknown:
            ap.error(f"--systems: unknown {unknown}; allowed: {names}")
        models = [next(m for m in models if m.name == name) for name in args.systems]
    command = "nice .venv/bin/python benchmarks/mor_large.py" + (" --fast" if args.fast else "") \
        + (f" --seed {args.seed}" if args.seed else "") \
        + (f" --systems {' '.join(args.systems)}" if args.systems else "")
    cache = {} if args.fast or not os.path.exists(args.cache) else \
        {r["name"]: r for r in json.loads(Path(args.cache).read_text())["rows"]}
    if args.from_cache:
        rows = [cache[name] for name in names if name in cache]
        res = _result(rows, args, load_before, complete=len(rows) == len(names))
        command = "nice .venv/bin/python benchmarks/mor_large.py --systems " + " ".join(
            name for name in names if name in cache)
        with open(args.out, "w") as fh:
            fh.write(markdown(res, command))
        models = []
    for m in progress(models, desc="mor_large", unit="system"):
        before = os.popen("uptime").read().strip()
        row = run_system(m, args.seed, target=m.n == big)
        row["load"] = {"before": before, "after": os.popen("uptime").read().strip()}
        cache[m.name] = row
        rows = [cache[name] for name in names if name in cache]
        res = _result(rows, args, load_before, complete=len(rows) == len(names))
        if not args.fast:  # written after every system: a partial report says so
            os.makedirs(os.path.dirname(args.cache), exist_ok=True)
            with open(args.cache, "w") as fh:
                json.dump({"rows": rows}, fh, default=float)
            with open(args.out, "w") as fh:
                fh.write(markdown(res, command))
    if args.json:
        print(json.dumps(res, default=float))
    else:
        print(markdown(res, command))
    return 0


if __name__ == "__main__":
    sys.exit(main())
