"""The reports of the value-gradient experiments: ``reports/vgl_robot.md``, ``vgl_exp1_full.md``,
``vgl_paper7_rho*.md`` and ``vgl_paper7.md``, with their JSON data and figures.
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch

from toolbox.experiments.vgl_robot.figures import (
    figure_gradients,
    figure_mse,
    figure_torques,
    figure_xy,
)
from toolbox.experiments.vgl_robot.runs import (
    CURVE_EVERY,
    RobotBudget,
    curve,
    iterations_to,
    lambda_experiment,
    long_runs,
    mjcf_experiment,
    nonlinear_experiment,
    paper7_table,
    robot_budget,
)
from toolbox.vgl.common import TrainResult

ROOT = Path(__file__).resolve().parents[3]


def write_paper7(out: dict[str, Any], folder: Path | None = None,
                 note: str = "") -> tuple[Path, Path]:
    """Write :func:`paper7_full`'s result as ``reports/vgl_paper7_rho{rho}.md`` (the columns of
    ``reports/vgl_robot.md`` section 2) and ``reports/data/vgl_paper7_rho{rho}.json``.

    Examples
    --------
    >>> import tempfile
    >>> from toolbox.experiments.vgl_robot.runs import paper7_full
    >>> out = paper7_full(runs=1, iterations=2, jobs=1)
    >>> md, data = write_paper7(out, Path(tempfile.mkdtemp()))
    >>> md.name, data.name
    ('vgl_paper7_rho0.001.md', 'vgl_paper7_rho0.001.json')
    """
    folder = folder or ROOT / "reports"
    (folder / "data").mkdir(parents=True, exist_ok=True)
    name = f"vgl_paper7_rho{out['rho']:g}"
    data = folder / "data" / f"{name}.json"
    data.write_text(json.dumps(out, indent=1))
    rows = out["rows"]
    train_s = sum(r["wall_s"] for r in rows)
    build_s = sum(r["build_s"] for r in rows)
    cmd = (f"python -m toolbox.experiments.vgl_robot --paper7 --engine {out['engine']} "
           f"--iterations {out['iterations']} --runs {out['runs']} --rho {out['rho']:g} "
           f"--jobs {out['jobs']}")
    lines = [
        f"# Paper VII's table at the seed's budget, rho = {out['rho']:g}", "",
        (f"`{cmd}` ({out['engine']} engine, {out['jobs']} worker process(es), one thread each, "
         f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores). "
         f"Wall time of the whole table: **{out['wall_s']:.0f} s "
         f"({out['wall_s'] / 60:.1f} min)**, worker start-up and function building included; "
         f"the configurations' own times add up to {train_s:.0f} s of training and "
         f"{build_s:.0f} s of building the CasADi functions." + (f" {note}" if note else "")), "",
        (f"{out['runs']} runs per configuration, {out['iterations']} iterations of 100 steps "
         "(1 s) each, seed 0 (weights, initial states and disturbances as the torch engine "
         "draws them); lambda = 0.9, gamma = 0.99, learning rates 0.05, fuzzy networks with 3 "
         "Gaussian sets per input (9 rules); the task and columns are those of "
         "`reports/vgl_robot.md` section 2 (MSE of the velocity errors of each iteration's "
         "trajectory; 'all iterations': mean over the iterations, then over the runs that did "
         "not diverge; 'last iteration': the final trajectory's; s: training seconds of the "
         "configuration)."), "",
        ("| rho | net | algorithm | theta | MSE all iterations | MSE last iteration | diverged |"
         " s |"), "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['rho']:g} | {r['net'].upper()} | {r['algo'].upper()}(0.9) | "
                     f"{'with' if r['theta'] else 'without'} | {_f(r['mse_all_iter'])} | "
                     f"{_f(r['mse_final_iter'])} | {r['diverged']} | {r['wall_s']:.0f} |")
    lines += ["", *_table_statements(rows), "",
              ("Per run (MSE all iterations / last iteration): " + "; ".join(
                  f"{r['net'].upper()} {r['algo'].upper()} {'with' if r['theta'] else 'without'}"
                  " theta: " + ", ".join(f"{_f(a)}/{_f(b)}" for a, b in zip(
                      r["mse_all_iter_per_run"], r["mse_final_iter_per_run"], strict=True))
                  for r in rows) + "."), "",
              (f"Data (per-run summaries and curves every {rows[0]['curve_every']} "
               f"iterations): `reports/data/{name}.json`."), ""]
    md = folder / f"{name}.md"
    md.write_text("\n".join(lines) + "\n")
    return md, data


def paper7_summary(folder: Path | None = None) -> Path | None:
    """Write ``reports/vgl_paper7.md``: every ``reports/data/vgl_paper7_rho*.json`` found (the
    seed's budget, :func:`write_paper7`) side by side, one column pair per rho, with the counted
    statements of :func:`_table_statements` per rho and over all of them (``None``: no data).

    Examples
    --------
    >>> import tempfile
    >>> from toolbox.experiments.vgl_robot.runs import paper7_full
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = write_paper7(paper7_full(runs=1, iterations=2, jobs=1), folder)
    >>> paper7_summary(folder).name
    'vgl_paper7.md'
    """
    folder = folder or ROOT / "reports"
    outs = [json.loads(f.read_text()) for f in (folder / "data").glob("vgl_paper7_rho*.json")]
    if not outs:
        return None
    outs.sort(key=lambda o: o["rho"])
    rhos = [o["rho"] for o in outs]
    cell = {(r["rho"], r["net"], r["algo"], r["theta"]): r for o in outs for r in o["rows"]}
    configs = [(n, a, t) for n in ("rnf", "tsrnf") for a in ("vgl", "snvgl") for t in (True, False)]
    budgets = sorted({(o["runs"], o["iterations"], o["engine"]) for o in outs})
    lines = [
        "# Paper VII's table at the seed's budget: the rho levels side by side", "",
        ("Generated by `python -m toolbox.experiments.vgl_robot --paper7-summary` (also after "
         "each `--paper7` run) from " + ", ".join(
             f"`reports/data/vgl_paper7_rho{rho:g}.json`" for rho in rhos)
         + " (one report each: " + ", ".join(f"`reports/vgl_paper7_rho{rho:g}.md`" for rho in rhos)
         + "). RobotBudget (runs, iterations, engine): " + "; ".join(
             f"{r} runs x {i} iterations, {e}" for r, i, e in budgets)
         + ". Whole-table wall times: " + ", ".join(
             f"rho = {o['rho']:g}: {o['wall_s']:.0f} s" for o in outs)
         + " (2 shared cores; see each report for the machine's state)."), "",
        ("Cells: MSE over all iterations / MSE at the last iteration (mean over the runs that did "
         "not diverge; diverged runs in parentheses when any)."), "",
        "| net | algorithm | theta | " + " | ".join(f"rho = {rho:g}" for rho in rhos) + " |",
        "|---|---|---|" + "---|" * len(rhos),
    ]
    for net, algo, theta in configs:
        row = f"| {net.upper()} | {algo.upper()}(0.9) | {'with' if theta else 'without'} |"
        for rho in rhos:
            r = cell.get((rho, net, algo, theta))
            row += " - |" if r is None else (
                f" {_f(r['mse_all_iter'])} / {_f(r['mse_final_iter'])}"
                + (f" ({r['diverged']} diverged)" if r["diverged"] else "") + " |")
        lines.append(row)
    rows = [r for o in outs for r in o["rows"]]
    lines += ["", "Counted over all the rho levels together:", "", *_table_statements(rows)]
    for o in outs:
        lines += ["", f"rho = {o['rho']:g} alone:", "", *_table_statements(o["rows"])[:2]]
    path = folder / "vgl_paper7.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _exp1_statements(s: dict[str, dict[str, Any]], hits: dict[str, int | None], iterations: int,
                     ct_mse: float, lqr_mse: float) -> list[str]:
    """Experiment 1's statements (lambda, SNVGL, references) from the learners' summaries and
    their first iterations within 10 % of the LQR MSE (``hits``)."""
    dhp, v9, v98, sn = "DHP = VGL(0)", "VGL(0.9)", "VGL(0.98)", "SNVGL(0.9)"

    def first(label: str) -> str:
        return f"{hits[label]} iterations" if hits[label] else f"never in {iterations} iterations"

    def below(a: str, b: str, field: str = "mse_all_iter") -> bool:
        return (s[a][field] or 1e9) < (s[b][field] or 1e9)

    return [
        f"- lambda > 0 vs lambda = 0: mean MSE over all iterations {_f(s[v9]['mse_all_iter'])} "
        f"(VGL(0.9)) and {_f(s[v98]['mse_all_iter'])} (VGL(0.98)) against "
        f"{_f(s[dhp]['mse_all_iter'])} (DHP); at the last iteration {_f(s[v9]['mse_final_iter'])}"
        f", {_f(s[v98]['mse_final_iter'])} against {_f(s[dhp]['mse_final_iter'])}; iterations to "
        f"come within 10 % of the LQR MSE: {first(v9)}, {first(v98)} against {first(dhp)}. "
        + ("By the MSE over all iterations, lambda > 0 learns faster here, as the seed claims."
           if below(v9, dhp) else "By the MSE over all iterations, lambda > 0 does not learn "
           "faster here, against the seed's claim."),
        f"- SNVGL vs VGL: SNVGL(0.9) mean MSE over all iterations {_f(s[sn]['mse_all_iter'])}, "
        f"last {_f(s[sn]['mse_final_iter'])}, within 10 % of LQR: {first(sn)}; "
        f"VGL(0.9): {_f(s[v9]['mse_all_iter'])}, {_f(s[v9]['mse_final_iter'])}, {first(v9)}. "
        + ("By the MSE over all iterations, SNVGL learns faster per iteration, as the seed claims"
           if below(sn, v9)
           else "By the MSE over all iterations, SNVGL does not learn faster per iteration here, "
           "against the seed's claim")
        + f" (per second it is slower: {s[sn]['wall_s']:.0f} s against {s[v9]['wall_s']:.0f} s, "
        "because every step solves for the control through the model).",
        "- Distance to the references (last iteration, mean of the runs; CT = computed torque): "
        + ", ".join(f"{k} {_f(s[k]['mse_final_iter'])} "
                    f"({100 * ((s[k]['mse_final_iter'] or np.nan) / ct_mse - 1):+.1f} % vs CT, "
                    f"{100 * ((s[k]['mse_final_iter'] or np.nan) / lqr_mse - 1):+.1f} % vs "
                    "LQR)" for k in s) + ". The computed-torque tracker (gain 10 1/s, "
        "direction-keeping saturation) is not MSE-optimal under the 20 N m bounds: the "
        "discounted LQR, which saturates each wheel on its own, tracks better in this measure. "
        "Neither reference minimises the MSE itself (LQR is optimal for the linearised "
        "discounted cost with its torque penalty, unbounded), so a learner may end below them.",
    ]


#: the early window of :func:`write_exp1` (the iterations of ``reports/vgl_robot.md`` section 1)
EARLY = 400


def _verdicts(s: dict[str, dict[str, Any]], hits: dict[str, int | None],
              early: dict[str, float | None] | None = None) -> list[str]:
    """The two claims of experiment 1, each judged on three measures from the data (four with
    ``early``: label -> MSE over the first :data:`EARLY` iterations)."""
    def lower(a: str, b: str, field: str) -> bool:
        return (s[a][field] or np.inf) < (s[b][field] or np.inf)

    def lower_early(a: str, b: str) -> bool:
        return ((early or {})[a] or np.inf) < ((early or {})[b] or np.inf)

    def sooner(a: str, b: str) -> bool | None:  # None: neither reaches the level
        if hits[a] is None and hits[b] is None:
            return None
        return (hits[a] or np.inf) < (hits[b] or np.inf)

    def judge(claim: str, pairs: list[tuple[str, str]]) -> str:
        tests = [(f"{a} vs {b}, {name}", fn(a, b)) for a, b in pairs for name, fn in (
            ("MSE over all iterations", lambda a, b: lower(a, b, "mse_all_iter")),
            ("MSE at the last iteration", lambda a, b: lower(a, b, "mse_final_iter")),
            ("iterations to within 10 % of LQR", sooner),
            *([(f"MSE over the first {EARLY} iterations", lower_early)] if early else []))]
        decided = [ok for _, ok in tests if ok is not None]
        k = sum(decided)
        word = ("holds" if k == len(decided) else "does not hold" if k == 0
                else "holds in part")
        return (f"- \"{claim}\": **{word}** ({k} of {len(decided)} comparisons"
                + ("" if len(decided) == len(tests) else
                   f", {len(tests) - len(decided)} undecided: neither reaches the level")
                + "; " + "; ".join(f"{t}: {'neither' if ok is None else 'yes' if ok else 'no'}"
                                   for t, ok in tests) + ").")

    return [judge("lambda > 0 learns faster than lambda = 0",
                  [("VGL(0.9)", "DHP = VGL(0)"), ("VGL(0.98)", "DHP = VGL(0)")]),
            judge("SNVGL learns faster than VGL", [("SNVGL(0.9)", "VGL(0.9)")])]


def write_exp1(out: dict[str, Any], folder: Path | None = None,
               note: str = "") -> tuple[Path, Path]:
    """Write :func:`exp1_full`'s result: ``reports/vgl_exp1_full.md``, its data
    ``reports/data/vgl_exp1_full.json`` (summaries, iterations to the LQR level, each run's
    curve every :data:`CURVE_EVERY` iterations) and ``reports/figures/vgl_exp1_full_mse.png``
    (:func:`figure_mse` on the full-resolution curves, log iteration axis; ``_zoom``: the MSE
    axis cut to the references' neighbourhood).

    Examples
    --------
    >>> import tempfile
    >>> from toolbox.experiments.vgl_robot.runs import exp1_full
    >>> out = exp1_full(runs=1, iterations=2, jobs=1)
    >>> md, data = write_exp1(out, Path(tempfile.mkdtemp()))
    >>> md.name, data.name
    ('vgl_exp1_full.md', 'vgl_exp1_full.json')
    """
    folder = folder or ROOT / "reports"
    for sub in ("data", "figures"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    res, ref = out["results"], out["references"]
    lqr_mse, ct_mse = ref["lqr"]["mse"], ref["computed torque"]["mse"]
    level = 1.1 * lqr_mse
    s = {k: v.summary() for k, v in res.items()}
    hits = {k: iterations_to(curve(v), level) for k, v in res.items()}
    early = {k: (float(np.mean(curve(v)[:EARLY])) if (v.diverged_at < 0).any() else None)
             for k, v in res.items()}
    fig = figure_mse(res, ref, f"circle tracking, rho = {out['rho']:g}, {out['net'].upper()}, "
                     f"{out['runs']} runs x {out['iterations']} iterations")
    fig.axes[0].set_xscale("log")
    fig.savefig(folder / "figures" / "vgl_exp1_full_mse.png", dpi=110)
    low = np.nanmin([np.nanmin(v.mse) for v in res.values()] + [lqr_mse])
    fig.axes[0].set_ylim(0.95 * low, 1.5 * lqr_mse)
    fig.axes[0].set_title(fig.axes[0].get_title() + " (zoom)")
    fig.savefig(folder / "figures" / "vgl_exp1_full_mse_zoom.png", dpi=110)
    plt.close(fig)
    iters = out["iterations"]
    step = CURVE_EVERY if iters >= 10 * CURVE_EVERY else 1
    data = folder / "data" / "vgl_exp1_full.json"
    data.write_text(json.dumps({
        **{k: out[k] for k in ("rho", "runs", "iterations", "seed", "engine", "jobs", "net",
                               "wall_s", "cpu_s")},
        "references": {k: float(v["mse"]) for k, v in ref.items()}, "lqr_level": level,
        "early_iterations": EARLY,
        "learners": {k: {**s[k], "iterations_to_lqr_level": hits[k],
                         "mse_early_iter": early[k], "curve_every": step,
                         "curves": [[None if not np.isfinite(v) else float(v)
                                     for v in row[step - 1::step]] for row in res[k].mse]}
                     for k in res}}, indent=1))
    cmd = (f"python -m toolbox.experiments.vgl_robot --exp1 --engine {out['engine']} "
           f"--iterations {iters} --runs {out['runs']} --rho {out['rho']:g} --jobs {out['jobs']}")
    train_s = sum(v["wall_s"] for v in s.values())
    lines = [
        (f"# Experiment 1 at the seed's budget: circle tracking, {out['net'].upper()}, "
         f"rho = {out['rho']:g}"), "",
        (f"`{cmd}` ({out['engine']} engine, {out['jobs']} worker process(es), one thread each, "
         f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical cores). "
         f"Wall time: **{out['wall_s']:.0f} s ({out['wall_s'] / 60:.1f} min)**, worker start-up "
         f"and function building included; the learners' own times (building included) add up "
         f"to {train_s:.0f} s, their CPU time to {sum(out['cpu_s'].values()):.0f} s (a "
         "measure of the work that sharing the cores does not inflate)."
         + (f" {note}" if note else "")), "",
        (f"The learners and settings of `reports/vgl_robot.md` section 1 (`lambda_experiment`), "
         f"there with 400 iterations: {out['runs']} runs per learner, {iters} iterations of 100 "
         f"steps (1 s) each, seed {out['seed']}; computed-torque reference MSE {ct_mse:.4f}, LQR "
         f"reference MSE {lqr_mse:.4f} (same initial state, horizon and disturbances). "
         "'All iterations': mean over the iterations, then over the runs that did not diverge; "
         "'first iteration with mean MSE <= level': first iteration at which the mean of the runs "
         "comes within 10 % of the LQR MSE; s: training seconds of the learner."), "",
        *_learning_table(res, level), "",
        "![MSE over iterations](figures/vgl_exp1_full_mse.png)", "",
        "![MSE over iterations, zoom](figures/vgl_exp1_full_mse_zoom.png)", "",
        ("Figures: MSE per iteration, mean of the runs (line) and their range (band), raw values "
         "(nothing rescaled or smoothed), iteration axis logarithmic; references dashed; the "
         "second is the first with the MSE axis cut to the references' neighbourhood."), "",
        "### What the numbers say", "",
        *_exp1_statements(s, hits, iters, ct_mse, lqr_mse),
        (f"- MSE over the first {min(EARLY, iters)} iterations (the budget of "
         "`reports/vgl_robot.md` section 1; mean of the runs that did not diverge): "
         + ", ".join(f"{k} {_f(v)}" for k, v in early.items()) + "."), "",
        "### The two claims, evaluated", "",
        ("Each claim is judged on every measure (a learner 'faster' when its value is lower, or "
         "it reaches the LQR level sooner); over 12000 iterations the mean over all iterations "
         "is dominated by where the curves settle, so the iterations to the LQR level and the "
         "early window measure the speed, the other two the end point."
         if iters > EARLY else "Each claim is judged on every measure."), "",
        *_verdicts(s, hits, early), "",
        (f"Data (summaries, per-run values, curves every {step} iterations): "
         "`reports/data/vgl_exp1_full.json`."), "",
    ]
    md = folder / "vgl_exp1_full.md"
    md.write_text("\n".join(lines) + "\n")
    return md, data


#: section 5's note on the budget: which engine reaches the seed's 12000 iterations
SPEED_NOTE = (
    "Every learner runs on the compiled path by default (`toolbox.vgl.engine_casadi`: the "
    "learner's one program traced by CasADi; `--engine torch` runs the same program eagerly; "
    "speed in `reports/vgl_engine_speed.md` and `reports/nsvgl_speed.md`), which runs paper "
    "VII's full table for one rho in minutes: "
    "`python -m toolbox.experiments.vgl_robot --paper7 --engine casadi --iterations 12000 "
    "--runs 5 --rho 0.001 --jobs 2` writes `reports/vgl_paper7_rho0.001.md`; `toolbox train "
    "diffdrive --algo vgl --net tsrnf --iterations 12000` runs one configuration.")


#: the pointer of ``reports/vgl_robot.md`` to the seed-budget runs of experiments 1 and 2
FULL_BUDGET_NOTE = (
    "Full-budget runs (the seed's 5 runs x 12000 iterations, CasADi engine): experiment 1 in "
    "`reports/vgl_exp1_full.md` (`python -m toolbox.experiments.vgl_robot --exp1`; MSE "
    "figure `figures/vgl_exp1_full_mse.png`), paper VII's table per rho in "
    "`reports/vgl_paper7_rho0.001.md`, `reports/vgl_paper7_rho0.1.md`, "
    "`reports/vgl_paper7_rho1.md` (`--paper7 --rho R`) and side by side in "
    "`reports/vgl_paper7.md` (`--paper7-summary`); data in `reports/data/vgl_*.json`. The "
    "tables below use the reduced budget stated here.")


# --- the report -----------------------------------------------------------------------------------
def _f(v: float | None, digits: int = 4) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def _learning_table(results: dict[str, TrainResult], level: float | None) -> list[str]:
    head = "| learner | MSE all iterations | MSE last iteration | "
    head += "" if level is None else f"first iteration with mean MSE <= {level:.4f} | "
    lines = [head + "diverged | s |", "|---|---|---|" + ("" if level is None else "---|")
             + "---|---|"]
    for label, res in results.items():
        s = res.summary()
        row = f"| {label} | {_f(s['mse_all_iter'])} | {_f(s['mse_final_iter'])} | "
        if level is not None:
            hit = iterations_to(curve(res), level)
            row += f"{hit if hit else 'not reached'} | "
        lines.append(row + f"{s['diverged']}/{s['runs']} | {s['wall_s']:.0f} |")
    return lines


def _table_statements(table: list[dict[str, Any]]) -> list[str]:
    """Counted comparisons over the cells of :func:`paper7_table`."""
    cell = {(r["rho"], r["net"], r["algo"], r["theta"]): r for r in table}
    keys = sorted({(r["rho"], r["net"], r["theta"]) for r in table})

    def wins(pairs: list[tuple[dict, dict]], field: str) -> int:
        return sum((a[field] or np.inf) < (b[field] or np.inf) for a, b in pairs)

    sn_vs_vgl = [(cell[(rho, net, "snvgl", th)], cell[(rho, net, "vgl", th)])
                 for rho, net, th in keys]
    th_keys = sorted({(r["rho"], r["net"], r["algo"]) for r in table})
    with_vs_without = [(cell[(rho, net, algo, True)], cell[(rho, net, algo, False)])
                       for rho, net, algo in th_keys]
    by_rho = {rho: np.mean([r["mse_final_iter"] or np.nan for r in table if r["rho"] == rho])
              for rho in sorted({r["rho"] for r in table})}
    n, m = len(sn_vs_vgl), len(with_vs_without)
    return [
        (f"- SNVGL(0.9) below VGL(0.9) (same rho, network, theta): over all iterations in "
        f"{wins(sn_vs_vgl, 'mse_all_iter')} of {n} cells, at the last iteration in "
        f"{wins(sn_vs_vgl, 'mse_final_iter')} of {n}."),
        (f"- With theta below without theta (same rho, network, algorithm): over all iterations "
        f"in {wins(with_vs_without, 'mse_all_iter')} of {m} cells, at the last iteration in "
        f"{wins(with_vs_without, 'mse_final_iter')} of {m}."),
        "- Mean last-iteration MSE over the cells, by rho: "
        + ", ".join(f"rho = {rho:g}: {v:.4f}" for rho, v in by_rho.items()) + ".",
    ]


def write_report(path: Path | None = None, b: RobotBudget | None = None) -> Path:
    """Run experiments 1-5 and write ``reports/vgl_robot.md`` with its figures.

    Examples
    --------
    >>> import tempfile
    >>> out = write_report(Path(tempfile.mkdtemp()) / "r.md", robot_budget(fast=True))  # doctest: +SKIP
    """
    torch.set_num_threads(1)
    b = b or robot_budget()
    path = path or ROOT / "reports" / "vgl_robot.md"
    figs = path.parent / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    exp1 = lambda_experiment(b)
    res1, ref1 = exp1["results"], exp1["references"]
    for name, fig in (("vgl_mse", figure_mse(res1, ref1, "circle tracking, rho = 0.001, MLP")),
                      ("vgl_xy", figure_xy(paths := long_runs(exp1["agents"]))),
                      ("vgl_torques", figure_torques(res1)),
                      ("vgl_gradients", figure_gradients(res1))):
        fig.savefig(figs / f"{name}.png", dpi=110)
        plt.close(fig)
    t1 = time.perf_counter() - start
    table = paper7_table(b)
    t2 = time.perf_counter() - start - t1
    nl = nonlinear_experiment(b)
    fig = figure_mse(nl, None, "nonlinear 2-state system (Zhang, Wei & Luo 2008)")
    fig.axes[0].set_xlabel("iteration (one trajectory of 30 steps)")
    fig.axes[0].set_ylabel("MSE of the states")
    fig.savefig(figs / "vgl_nonlinear.png", dpi=110)
    plt.close(fig)
    mj = mjcf_experiment(b)
    fig = figure_mse(mj["results"], None, "VGL(0.9): analytic twin vs MJCF robot")
    fig.savefig(figs / "vgl_mjcf.png", dpi=110)
    plt.close(fig)
    total = time.perf_counter() - start

    lqr_mse, ct_mse = ref1["lqr"]["mse"], ref1["computed torque"]["mse"]
    level = 1.1 * lqr_mse
    c = {k: curve(v) for k, v in res1.items()}
    s = {k: v.summary() for k, v in res1.items()}
    fast_note = ", TOOLBOX_FAST=1" if b.iterations < 10 else ""
    lines = [
        "# Value-gradient learning on the differential-drive robot (papers III, VI, VII)", "",
        (f"Generated by `python -m toolbox.experiments.vgl_robot` ({total:.0f} s on this "
        f"machine, 2 shared cores, one torch thread{fast_note}"
        f"). RobotBudget: {b}."), "",
        FULL_BUDGET_NOTE, "",
        ("Task (`toolbox.vgl.tasks.RobotTracking`): the Fierro & Lewis robot of "
        "`models/diffdrive.py` in torch (held to it at 1e-12 in `tests/test_vgl.py`), RK4 at "
        "0.01 s, tracking the constant reference v_r = 0.5 m/s, omega_r = 1.101 rad/s (the centre "
        "of mass draws a 0.93 m circle) from rest; state = the velocity error e, utility "
        "e'Qe + tau'R tau with Q = I, R = 1e-3 I (with R = I the optimal gains are so small "
        "that nothing tracks within an iteration), gamma = 0.99, torques bounded at 20 N m. "
        "rho scales the wheel friction (F_v = 0.5 rho, F_d = 0.8 rho) and a constant wheel-torque "
        "disturbance drawn per run and trajectory in [-0.8 rho, 0.8 rho] N m, not in the "
        "learner's model. An iteration is one trajectory of 100 steps (1 s); its MSE is the mean "
        "of e_v^2 and e_omega^2 over the steps. Curves are raw (no offsets, no running sums)."), "",
        "## 1. Circle tracking: lambda, SNVGL, optimal torque (MLP, rho = 0.001)", "",
        (f"{b.runs} runs per learner, all batched; computed-torque reference MSE {ct_mse:.4f}, "
        f"LQR reference MSE {lqr_mse:.4f} (same initial state, horizon and disturbances)."), "",
        *_learning_table(res1, level), "",
        "![MSE](figures/vgl_mse.png)", "",
        "![X-Y](figures/vgl_xy.png)", "",
        "![torques](figures/vgl_torques.png)", "",
        "![value gradients](figures/vgl_gradients.png)", "",
        ("Beyond the training horizon: each final controller driven for 7 s from rest (the "
         "X-Y figure); mean over the runs of |e_v| and |e_omega| in the last 2 s. Trained only "
         "on the first second from rest, the learners do not hold the reference afterwards; "
         "'3 exploring starts' adds, per run and iteration, three trajectories from errors "
         "uniform in [-1.1, 1.1]^2 (its curve counts only the trajectory from rest):"), "",
        "| controller | mean abs e_v (m/s), 5-7 s | mean abs e_omega (rad/s), 5-7 s |",
        "|---|---|---|",
        *[f"| {k} | {np.abs(v['error'][:, -200:, 0]).mean():.4f} | "
          f"{np.abs(v['error'][:, -200:, 1]).mean():.4f} |" for k, v in paths.items()], "",
        "### What the numbers say", "",
    ]
    hits = {k: iterations_to(v, level) for k, v in c.items()}
    lines += [
        *_exp1_statements(s, hits, b.iterations, ct_mse, lqr_mse),
        "",
        "## 2. Paper VII's table: RNF/TSRNF x VGL(0.9)/SNVGL(0.9) x theta", "",
        (f"{b.table_runs} runs, {b.table_iterations} iterations of 100 steps (the seed's tables "
        f"use 5 runs and 12000 iterations; see the budget note below); lambda = 0.9, gamma = 0.99, "
        f"fuzzy networks with 3 Gaussian sets per input (9 rules). Time: {t2:.0f} s."), "",
        ("| rho | net | algorithm | theta | MSE all iterations | MSE last iteration | diverged |"
        " s |"), "|---|---|---|---|---|---|---|---|",
    ]
    for r in table:
        lines.append(f"| {r['rho']:g} | {r['net'].upper()} | {r['algo'].upper()}(0.9) | "
                     f"{'with' if r['theta'] else 'without'} | {_f(r['mse_all_iter'])} | "
                     f"{_f(r['mse_final_iter'])} | {r['diverged']} | {r['wall_s']:.0f} |")
    lines += ["", *_table_statements(table)]
    lines += [
        "", "## 3. Paper VI's nonlinear case: NSVGL(0.99), NSVGL(0.5), DHP", "",
        ("The exact system of paper VI is not in the seed; the stand-in is the control-affine "
         "benchmark `zhang2008` of `models/nonlinear2.py` (Zhang, Wei & Luo, IEEE TSMC-B 2008): "
         "x1' = -0.8 x2, x2' = sin(0.8 x1 - x2) + 1.8 x2 - x2 u, U = x'x + u'u, gamma = 0.95, "
         f"trajectories of 30 steps from x0 = (0.6, 0.6) (open loop: MSE 0.053), {b.nl_runs} "
         "runs, MLP networks with initial weights in [-0.1, 0.1] (with the default [-0.5, 0.5], "
         "5 to 7 of 10 runs diverged, almost all on their first trajectory: the random initial "
         "actor destabilises the plant). NSVGL learns online at every step (n-step window 10); "
         "DHP once per trajectory, so per iteration NSVGL makes 30 times as many updates."), "",
        *_learning_table(nl, None), "",
        "![nonlinear](figures/vgl_nonlinear.png)", "",
        "## 4. The MJCF robot beside the analytic twin (VGL(0.9), MLP)", "",
        "On `mjcf:diffdrive` the plant is MuJoCo (soft wheel contacts, 2 ms steps) and the "
        "learner's model is the linear map from MuJoCo central finite differences at the "
        "reference. References (LQR from the analytic model) on each plant: " + ", ".join(
            f"{k}: LQR {mj['references'][k]['lqr']['mse']:.4f}, computed torque "
            f"{mj['references'][k]['computed torque']['mse']:.4f}" for k in mj["references"])
        + ".", "",
        *_learning_table(mj["results"], 1.1 * mj["references"]["analytic twin"]["lqr"]["mse"]),
        "", "![mjcf](figures/vgl_mjcf.png)", "",
        "## 5. RobotBudget and speed", "",
        (f"Experiment 1 took {t1:.0f} s. {SPEED_NOTE}"), "",
    ]
    path.write_text("\n".join(lines) + "\n")
    return path
