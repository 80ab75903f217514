"""Every model-reduction method on the MOR suite: accuracy, stability, states and time per cell.

For each system of ``toolbox.models.mor_suite.suite`` (13 systems, from physics, literature
definitions or seeded random constructions), each method and the system's three orders, one
``toolbox.reduce_model`` call is timed (in a forked child process, so that a cell over its
budget can be stopped) and the result measured:

* relative step MSE: mean over the grid and channels of the squared step-response error,
  divided by the mean square of the original's step response; the grid is 2001 points from 0
  to five time constants of the original's slowest decaying pole (``default_time_grid``);
* relative H2 and H-infinity errors: ``||G - G_r|| / ||G||``. For a plant with unstable or
  imaginary-axis poles both norms are taken between the *stable parts* of ``G`` and ``G_r``
  (additive decomposition), and the table says so;
* ``sigma_{r+1}``, the Hankel singular value that bounds every order-``r`` model's H-infinity
  error from below (of the stable part, at its order ``r - n_unstable``);
* stability (or, for an unstable plant, the number of poles kept in the closed right
  half-plane), the number of states, the wall and CPU time of the call, its warnings.

Methods: ``hcpe`` with the Pade, GA (differential evolution, population :data:`GA_POPSIZE`,
:data:`GA_MAXITER` generations), least-squares and least-squares + refinement numerators;
``bt``, ``spa``, ``hankel``, ``irka``. A cell that raises is recorded as a failure with its
message; a cell over its time budget is stopped and recorded as such, and the same method's
higher orders on that system are then skipped (recorded too).

The summary gives, per system and order, the ratio of ``hcpe-ls-refine``'s step MSE to the
best of the baselines (bt, spa, hankel, irka), the worst ratio, and whether the Pade model is
within 10x of BT's step MSE or warned.

Writes ``reports/mor_suite.md``; ``--json`` prints one object instead.

Run: ``nice .venv/bin/python benchmarks/mor_suite.py`` (``--fast`` for the small sizes).
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json
import multiprocessing as mp
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import control
import numpy as np
import scipy.optimize
from toolbox.models import mor_suite

import toolbox
from toolbox.mor import metrics
from toolbox.mor.timedomain import default_time_grid, step_response
from toolbox.progress import progress

GA_POPSIZE = 10
GA_MAXITER = 60
#: Wall-clock budget of one reduce_model call, seconds.
CELL_BUDGET_S = 60.0
#: Rows: name, method, numerator, extra options of reduce_model.
ROWS = (
    ("hcpe-pade", "hcpe", "pade", {}),
    ("hcpe-ga", "hcpe", "ga", {"popsize": GA_POPSIZE, "maxiter": GA_MAXITER}),
    ("hcpe-ls", "hcpe", "ls", {}),
    ("hcpe-ls-refine", "hcpe", "ls", {"refine": True}),
    ("bt", "bt", "pade", {}),
    ("spa", "spa", "pade", {}),
    ("hankel", "hankel", "pade", {}),
    ("irka", "irka", "pade", {}),
)
BASELINES = ("bt", "spa", "hankel", "irka")
#: Above this many states the H-infinity norms are sampled (see :func:`_sampled_hinf`).
LARGE_N = 300
HINF_SAMPLES = 4000
MODAL_COND = 1e10
#: Pade is acceptable within this factor of BT's step MSE (or with a warning).
PADE_FACTOR = 10.0


@dataclass
class Cell:
    """One system x method x order."""

    system: str
    method: str
    order: int
    status: str = "ok"
    message: str = ""
    states: int | None = None
    step_mse: float | None = None
    h2: float | None = None
    hinf: float | None = None
    stable: bool | None = None
    n_unstable: int | None = None
    wall_s: float | None = None
    cpu_s: float | None = None
    warnings: list[str] = field(default_factory=list)


def _child(conn, sys: control.StateSpace, order: int, method: str, numerator: str,
           options: dict) -> None:
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            t0, c0 = time.perf_counter(), time.process_time()
            red = toolbox.reduce_model(sys, order, method=method, numerator=numerator,
                                       **options)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        red = control.ss(red)
        conn.send({"ok": True, "wall": wall, "cpu": cpu,
                   "abcd": [np.asarray(getattr(red, k), float) for k in "ABCD"],
                   "warnings": sorted({f"{w.category.__name__}: {w.message}" for w in caught})})
    except Exception as exc:  # noqa: BLE001 - every failure of a method is a cell's result
        conn.send({"ok": False, "message": f"{type(exc).__name__}: {exc}"})
    finally:
        conn.close()


def _run_cell(sys: control.StateSpace, order: int, method: str, numerator: str,
              options: dict, budget: float) -> dict:
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, sys, order, method, numerator, options))
    proc.start()
    child.close()
    try:
        if parent.poll(budget):
            out = parent.recv()
        else:
            out = {"ok": False, "timeout": True,
                   "message": f"stopped after the {budget:.0f} s budget"}
    except EOFError:
        out = {"ok": False, "message": "the child process died (exit code "
                                       f"{proc.exitcode}) without a result"}
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join()
        parent.close()
    return out


def _warm_up() -> None:
    """Call every row once on a small system, so that the forked cells do not pay for lazy
    imports and first-call set-up inside their timing."""
    g = mor_suite.delay_pade()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _, method, numerator, options in ROWS:
            opts = {**options, "popsize": 5, "maxiter": 2} if numerator == "ga" else options
            toolbox.reduce_model(g, 2, method=method, numerator=numerator, **opts)


def _unstable_mask(poles: np.ndarray) -> np.ndarray:
    return poles.real >= -1e-9 * np.maximum(1.0, np.abs(poles))


@dataclass
class _Reference:
    """What every cell of one system is measured against."""

    sys: control.StateSpace
    t: np.ndarray
    y: np.ndarray
    mean_square: float
    n_unstable: int
    stable_part: control.StateSpace
    h2: float
    hinf: float
    hsv: np.ndarray
    modal: _Modal | None = None


@dataclass
class _Modal:
    """A large stable model in diagonal form, ``G(s) = D + CV diag(1/(s - lam)) WB``, for a
    sampled H-infinity norm (SLICOT ``AB13DD`` costs O(n^3) per iteration: about 30 s of CPU
    for a 1000-state error system)."""

    lam: np.ndarray
    cv: np.ndarray
    wb: np.ndarray
    d: np.ndarray

    @classmethod
    def of(cls, sys: control.StateSpace) -> _Modal | None:
        lam, v = np.linalg.eig(np.asarray(sys.A, float))
        if np.linalg.cond(v) > MODAL_COND:
            return None
        return cls(lam, np.asarray(sys.C) @ v, np.linalg.solve(v, np.asarray(sys.B, complex)),
                   np.asarray(sys.D, float))

    def response(self, w: np.ndarray) -> np.ndarray:
        """``G(jw)`` for each frequency, shape ``(len(w), p, m)``."""
        return self.d[None] + np.einsum("pn,kn,nm->kpm", self.cv,
                                        1.0 / (1j * w[:, None] - self.lam[None, :]), self.wb,
                                        optimize=True)


def _sampled_hinf(full: _Modal, red: control.StateSpace | None) -> float:
    """``max_w sigma_max(G(jw) - G_r(jw))`` on a log grid refined around its peaks.

    The grid has :data:`HINF_SAMPLES` points over three decades beyond the pole magnitudes of
    both models, plus every pole's imaginary part (the resonance peaks); the five largest
    samples are refined by a bounded scalar search between their neighbours. A lower bound
    of the norm, equal to it to the search's tolerance when the peak is bracketed.
    """
    red_modal = None if red is None or red.nstates == 0 else _Modal.of(red)
    lam = full.lam if red_modal is None else np.concatenate([full.lam, red_modal.lam])
    mag = np.abs(lam[np.abs(lam) > 0])
    w = np.unique(np.concatenate([[0.0], np.geomspace(mag.min() / 1e3, mag.max() * 1e3,
                                                      HINF_SAMPLES), np.abs(lam.imag)]))

    def sigma(ws: np.ndarray) -> np.ndarray:
        e = full.response(ws)
        if red is not None:
            e = e - (red_modal.response(ws) if red_modal is not None else _freqresp(red, ws))
        return np.linalg.svd(e, compute_uv=False)[:, 0]

    values = sigma(w)
    best = float(values.max())
    for k in np.argsort(values)[-5:]:
        lo, hi = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
        if hi > lo:
            opt = scipy.optimize.minimize_scalar(lambda x: -sigma(np.array([x]))[0],
                                                 bounds=(lo, hi), method="bounded",
                                                 options={"xatol": 1e-10 * hi})
            best = max(best, -float(opt.fun))
    return best


def _freqresp(sys: control.StateSpace, w: np.ndarray) -> np.ndarray:
    a, b, c, d = (np.asarray(getattr(sys, k), float) for k in "ABCD")
    eye = np.eye(a.shape[0])
    return np.stack([c @ np.linalg.solve(1j * x * eye - a, b) + d for x in w])


def _reference(sys: control.StateSpace) -> _Reference:
    poles = np.linalg.eigvals(sys.A)
    t = default_time_grid(poles)
    y = _step(sys, t)
    n_unstable = int(np.sum(_unstable_mask(poles)))
    part = metrics.stable_part(sys) if n_unstable else sys
    zero = control.ss([], [], [], np.zeros((sys.noutputs, sys.ninputs)))
    modal = _Modal.of(part) if part.nstates > LARGE_N else None
    hinf = metrics.hinf_error(part, zero) if modal is None else _sampled_hinf(modal, None)
    return _Reference(sys=sys, t=t, y=y, mean_square=float(np.mean(y ** 2)),
                      n_unstable=n_unstable, stable_part=part,
                      h2=metrics.h2_error(part, zero), hinf=hinf,
                      hsv=metrics.hankel_singular_values(part), modal=modal)


def _step(sys: control.StateSpace, t: np.ndarray) -> np.ndarray:
    return step_response(*(np.asarray(getattr(sys, k), float) for k in "ABCD"), t)


def _measure(cell: Cell, ref: _Reference, red: control.StateSpace) -> None:
    cell.states = red.nstates
    yr = _step(red, ref.t)
    with np.errstate(over="ignore", invalid="ignore"):
        cell.step_mse = float(np.mean((ref.y - yr) ** 2) / ref.mean_square)
    poles = np.linalg.eigvals(red.A) if red.nstates else np.zeros(0)
    cell.n_unstable = int(np.sum(_unstable_mask(poles)))
    cell.stable = cell.n_unstable == 0
    part = red
    if ref.n_unstable:
        part = metrics.stable_part(red) if cell.n_unstable else red
    if not metrics.is_stable(part):
        return
    cell.h2 = metrics.h2_error(ref.stable_part, part) / ref.h2
    hinf = (metrics.hinf_error(ref.stable_part, part) if ref.modal is None
            else _sampled_hinf(ref.modal, part))
    cell.hinf = hinf / ref.hinf


def run(fast: bool, seed: int, budget: float, names: list[str] | None = None,
        progress_bar: bool | None = None,
        on_system: Callable[[dict], None] | None = None) -> dict:
    """Run the suite; return the JSON-ready result (systems, cells, summary).

    ``on_system`` is called with the result so far (``"complete": False``) each time a
    system is done.
    """
    t_start = time.perf_counter()
    # smallest first, so that a report written part-way has the most systems in it
    entries = sorted(mor_suite.suite(fast, seed=seed, names=names),
                     key=lambda e: e.system.nstates)
    _warm_up()
    jobs = [(e, r, row) for e in entries for r in e.orders for row in ROWS]
    cells: list[Cell] = []
    systems = []
    refs: dict[str, _Reference] = {}
    timed_out: set[tuple[str, str]] = set()
    def result(complete: bool) -> dict:
        return {"fast": fast, "seed": seed, "budget_s": budget, "complete": complete,
                "ga": {"popsize": GA_POPSIZE, "maxiter": GA_MAXITER}, "systems": systems,
                "cells": [asdict(c) for c in cells], "summary": summarise(cells),
                "wall_s": time.perf_counter() - t_start}

    for entry, order, (row, method, numerator, options) in progress(
            jobs, desc="mor suite", enabled=progress_bar):
        if entry.name not in refs:
            if refs and on_system is not None:
                on_system(result(False))
            refs[entry.name] = ref = _reference(entry.system)
            systems.append({"name": entry.name, "source": entry.source,
                            "states": entry.system.nstates, "inputs": entry.system.ninputs,
                            "outputs": entry.system.noutputs, "orders": list(entry.orders),
                            "n_unstable": ref.n_unstable, "horizon_s": float(ref.t[-1]),
                            "sigma_next": {str(r): _sigma(ref, r) for r in entry.orders}})
        ref = refs[entry.name]
        cell = Cell(system=entry.name, method=row, order=order)
        cells.append(cell)
        if (entry.name, row) in timed_out:
            cell.status, cell.message = "skipped", "a lower order ran over the budget"
            continue
        opts = dict(options)
        if method == "irka" or numerator == "ga":
            opts["seed"] = seed
        out = _run_cell(entry.system, order, method, numerator, opts, budget)
        if not out["ok"]:
            cell.status = "timeout" if out.get("timeout") else "failed"
            cell.message = out["message"]
            if out.get("timeout"):
                timed_out.add((entry.name, row))
            continue
        cell.wall_s, cell.cpu_s, cell.warnings = out["wall"], out["cpu"], out["warnings"]
        try:
            _measure(cell, ref, control.ss(*out["abcd"]))
        except Exception as exc:  # noqa: BLE001 - a model the metrics cannot handle fails
            cell.status, cell.message = "failed", f"measuring: {type(exc).__name__}: {exc}"
    return result(True)


def _sigma(ref: _Reference, order: int) -> dict:
    k = order - ref.n_unstable
    s = float(ref.hsv[k]) if 0 <= k < ref.hsv.size else 0.0
    return {"sigma": s, "relative": s / ref.hinf}


def _measured(cell: Cell | None, finite: bool = True) -> bool:
    """A cell with a step MSE (finite, unless ``finite=False``; never NaN)."""
    if cell is None or cell.step_mse is None or np.isnan(cell.step_mse):
        return False
    return bool(np.isfinite(cell.step_mse)) or not finite


def summarise(cells: list[Cell]) -> dict:
    """Per system and order: hcpe-ls-refine / best baseline (step MSE); Pade against BT."""
    by = {(c.system, c.method, c.order): c for c in cells}
    rows, worst = [], None
    for system, order in dict.fromkeys((c.system, c.order) for c in cells):
        base = [(by[(system, m, order)].step_mse, m) for m in BASELINES
                if _measured(by.get((system, m, order)))]
        best_mse, best = min(base) if base else (None, None)
        ref = by.get((system, "hcpe-ls-refine", order))
        ratio = None
        if _measured(ref, finite=False) and best_mse is not None:
            ratio = ref.step_mse / best_mse if best_mse > 0 else (
                1.0 if ref.step_mse == 0 else float("inf"))
            if worst is None or ratio > worst["ratio"]:
                worst = {"system": system, "order": order, "ratio": ratio}
        pade, bt = by.get((system, "hcpe-pade", order)), by.get((system, "bt", order))
        pade_ratio, pade_ok = None, None
        if _measured(pade, finite=False) and _measured(bt) and bt.step_mse > 0:
            pade_ratio = pade.step_mse / bt.step_mse
            pade_ok = "within" if pade_ratio <= PADE_FACTOR else (
                "warned" if pade.warnings else "NOT warned")
        rows.append({"system": system, "order": order, "best_baseline": best,
                     "best_baseline_mse": best_mse,
                     "refine_mse": None if ref is None else ref.step_mse,
                     "refine_status": None if ref is None else ref.status,
                     "ratio": ratio, "pade_over_bt": pade_ratio, "pade_check": pade_ok})
    failures = [{"system": c.system, "method": c.method, "order": c.order,
                 "status": c.status, "message": c.message}
                for c in cells if c.status != "ok"]
    wrong_order = [{"system": c.system, "method": c.method, "order": c.order,
                    "states": c.states}
                   for c in cells if c.states is not None and c.states != c.order]
    return {"rows": rows, "worst_ratio": worst, "failures": failures,
            "wrong_order": wrong_order}


def _fmt(x: float | None, spec: str = ".2e") -> str:
    if x is None:
        return "-"
    if not np.isfinite(x):
        return "inf"
    return format(x, spec)


def markdown(res: dict, command: str) -> str:
    """The report: the command, one table per system, the summary."""
    out = [f"# MOR suite: every method on {len(res['systems'])} systems", "",
           (f"Generated by `{command}` ({'fast' if res['fast'] else 'full'} sizes, seed "
           f"{res['seed']}, total wall time {res['wall_s']:.0f} s)."
           + ("" if res["complete"] else
              f" **Incomplete: written after {len(res['systems']) - 1} of the systems; the run "
              "was still going.**")), "",
           ("Each cell is one `toolbox.reduce_model(sys, r, method=..., numerator=...)` call "
           f"in a child process with a {res['budget_s']:.0f} s wall-clock budget (single-"
           "threaded BLAS, `nice`, on a shared 2-core machine: times are indicative). "
           "Step MSE is relative to the mean square of the original's step response, on 2001 "
           "points from 0 to five time constants of the original's slowest decaying pole; H2 "
           "and H-infinity errors are relative to the original's norms (stable parts for "
           "plants with unstable or imaginary-axis poles). "
           f"GA: differential evolution, population {res['ga']['popsize']}, "
           f"{res['ga']['maxiter']} generations. `sigma_{{r+1}}/||G||inf` is the lower bound "
           "on any order-r model's relative H-infinity error (Glover)."), ""]
    cells = res["cells"]
    for s in res["systems"]:
        out += [f"## {s['name']}: {s['source']}", "",
                f"{s['states']} states, {s['inputs']} input(s), {s['outputs']} output(s), "
                f"grid 0..{s['horizon_s']:.4g} s"
                + (f", {s['n_unstable']} pole(s) in the closed right half-plane (H2/Hinf of "
                   "stable parts; the `stable` column gives the unstable poles kept)"
                   if s["n_unstable"] else "") + ". "
                + "; ".join(f"r={r}: sigma_{{r+1}} {_fmt(v['sigma'])}, /||G||inf "
                            f"{_fmt(v['relative'])}" for r, v in s["sigma_next"].items())
                + ".", "",
                "| method | r | states | stable | step MSE | H2 | Hinf | wall s | CPU s | note |",
                "|---|---|---|---|---|---|---|---|---|---|"]
        for c in (c for c in cells if c["system"] == s["name"]):
            if c["status"] != "ok":
                note = f"**{c['status'].upper()}**: {c['message'][:160]}"
                out.append(f"| {c['method']} | {c['order']} | - | - | - | - | - | - | - | {note} |")
                continue
            stable = ("yes" if c["stable"] else "NO") if not s["n_unstable"] else (
                f"{c['n_unstable']} unst")
            states = str(c["states"]) + ("" if c["states"] == c["order"] else " (!)")
            note = "; ".join(w[:140] for w in c["warnings"]).replace("|", "/").replace("\n", " ")
            out.append(f"| {c['method']} | {c['order']} | {states} | {stable} | "
                       f"{_fmt(c['step_mse'])} | {_fmt(c['h2'])} | {_fmt(c['hinf'])} | "
                       f"{_fmt(c['wall_s'], '.2f')} | {_fmt(c['cpu_s'], '.2f')} | {note} |")
        out.append("")
    summ = res["summary"]
    out += ["## Summary", "",
            ("Ratio = step MSE of `hcpe-ls-refine` / the best baseline's (bt, spa, hankel, "
            f"irka); Pade check: `hcpe-pade` within {PADE_FACTOR:g}x of BT's step MSE, else "
            "whether it warned."), "",
            ("| system | r | best baseline | its step MSE | hcpe-ls-refine | ratio | "
            "Pade / BT | Pade check |"), "|---|---|---|---|---|---|---|---|"]
    for r in summ["rows"]:
        refine = _fmt(r["refine_mse"]) if r["refine_status"] == "ok" else (
            r["refine_status"] or "-")
        out.append(f"| {r['system']} | {r['order']} | {r['best_baseline'] or '-'} | "
                   f"{_fmt(r['best_baseline_mse'])} | {refine} | {_fmt(r['ratio'], '.3g')} | "
                   f"{_fmt(r['pade_over_bt'], '.3g')} | {r['pade_check'] or '-'} |")
    w = summ["worst_ratio"]
    out += ["", ("Worst ratio: " + (f"{w['ratio']:.3g} ({w['system']}, r={w['order']})"
                                    if w else "none measured")) + ".", ""]
    out += [f"Failures (errors, timeouts, skipped): {len(summ['failures'])}."
            + (" Timed-out cells are measured by the longer command "
               "`nice .venv/bin/python benchmarks/mor_suite.py --budget 600` (hours on a "
               "shared machine)." if any(f["status"] == "timeout" for f in summ["failures"])
               else "")]
    out += [f"- {f['system']} {f['method']} r={f['order']}: {f['status']}: "
            f"{f['message'][:200]}" for f in summ["failures"]]
    out += ["", (f"Cells whose model has a number of states other than r: "
                f"{len(summ['wrong_order'])}.")]
    out += [f"- {f['system']} {f['method']} r={f['order']}: {f['states']} states"
            for f in summ["wrong_order"]]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="small system sizes")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random systems, GA, IRKA")
    ap.add_argument("--json", action="store_true", help="print one JSON object, write nothing")
    ap.add_argument("--budget", type=float, default=CELL_BUDGET_S,
                    help="wall-clock seconds allowed per reduce_model call")
    ap.add_argument("--systems", default=None, help="comma-separated subset of the systems")
    ap.add_argument("--out", default="reports/mor_suite.md")
    args = ap.parse_args(argv)
    if args.budget <= 0:
        print(f"mor_suite: --budget must be > 0, got {args.budget}", file=sys.stderr)
        return 2
    names = args.systems.split(",") if args.systems else None
    command = "nice .venv/bin/python benchmarks/mor_suite.py " + " ".join(
        a for a in (argv if argv is not None else sys.argv[1:]))

    def write(res: dict) -> None:
        with open(args.out, "w") as f:
            f.write(markdown(res, command.strip()))

    try:
        res = run(args.fast, args.seed, args.budget, names,
                  on_system=None if args.json else write)
    except ValueError as exc:
        print(f"mor_suite: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(_clean(res), allow_nan=False))
        return 0
    write(res)
    print(f"wrote {args.out} ({res['wall_s']:.0f} s)")
    return 0


def _clean(x):
    """``x`` with non-finite floats replaced by ``None`` (strict JSON)."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


if __name__ == "__main__":
    raise SystemExit(main())
