"""Value-gradient learning on the differential-drive robot: the seed's experiments (papers III,
VI, VII) as functions that return tables and figures, and the report ``reports/vgl_robot.md``.

1. :func:`lambda_experiment`: circle-reference velocity tracking, DHP (VGL(0)), VGL(0.9),
   VGL(0.98), SNVGL(0.9) and paper III's optimal-torque critic, MLP networks; MSE over iterations
   (mean of the runs, min-max band), X-Y trajectories, torques, value gradients (raw curves).
2. :func:`paper7_table`: MSE over all iterations and at the last one for RNF/TSRNF x
   VGL(lambda)/SNVGL(lambda) x with/without theta x friction/disturbance levels rho.
3. :func:`nonlinear_experiment`: paper VI's nonlinear case: NSVGL(0.99), NSVGL(0.5), DHP.
4. :func:`mjcf_experiment`: VGL(0.9) on the MJCF robot beside the analytic twin.
5. :func:`references`: computed-torque (true model) and LQR trackers on the same trajectories.

``TOOLBOX_FAST=1`` lowers every budget (the tests and the notebook use it). ``python -m
toolbox.experiments.vgl_robot`` writes the report and ``reports/figures/vgl_*.png``; at the
seed's budget (CasADi engine), ``--exp1`` writes ``reports/vgl_exp1_full.md`` (:func:`exp1_full`),
``--paper7 --rho R`` writes ``reports/vgl_paper7_rho{R}.md`` (:func:`paper7_full`) and
``--paper7-summary`` the rho levels side by side, ``reports/vgl_paper7.md``
(:func:`paper7_summary`).

Examples
--------
>>> b = budget(fast=True)
>>> b.runs, b.iterations
(2, 3)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch
from matplotlib.figure import Figure

from toolbox import base
from toolbox.models import diffdrive
from toolbox.vgl import engine_casadi, make_agent, tasks
from toolbox.vgl import references as refs
from toolbox.vgl.common import TrainResult, train

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Budget:
    """How much each experiment trains (runs and iterations of 100 steps).

    Examples
    --------
    >>> Budget(5, 300, 3, 100, (0.001,), 10, 30, 3, 100).table_rhos
    (0.001,)
    """

    runs: int
    iterations: int
    table_runs: int
    table_iterations: int
    table_rhos: tuple[float, ...]
    nl_runs: int
    nl_iterations: int
    mjcf_runs: int
    mjcf_iterations: int


def budget(fast: bool | None = None) -> Budget:
    """The full budget, or the tiny one when ``fast`` (default: ``TOOLBOX_FAST=1``).

    Examples
    --------
    >>> budget(fast=False).runs
    5
    """
    if fast is None:
        fast = base.budget().fast
    if fast:
        return Budget(2, 3, 2, 2, (0.001,), 3, 2, 2, 2)
    return Budget(5, 400, 3, 80, (0.001, 0.1, 1.0), 10, 30, 3, 100)


def fit(algo: str, *, runs: int, iterations: int, plant: str = "diffdrive", rho: float = 0.001,
        seed: int = 0, engine: str = "torch", **options: Any) -> tuple[Any, TrainResult]:
    """Train ``algo`` on ``plant`` (all runs batched); return the agent and its result.

    ``spread`` among ``options`` goes to the robot task (exploring starts with ``batch > 1``).
    ``engine="casadi"`` trains with :mod:`toolbox.vgl.engine_casadi` (same numbers, faster).

    Examples
    --------
    >>> agent, res = fit("vgl", runs=2, iterations=2, horizon=10)
    >>> res.mse.shape
    (2, 2)
    """
    task = tasks.make(plant, rho=rho)
    if "spread" in options:
        task.spread = options.pop("spread")
    agent = make_agent(algo, task, runs=runs, seed=seed, **options)
    if engine == "casadi":
        return agent, engine_casadi.train(agent, iterations, seed=seed, show=False)
    if engine != "torch":
        raise ValueError(f"engine={engine!r} is not known; allowed: torch, casadi")
    return agent, train(agent, iterations, seed=seed)


def iterations_to(curve: np.ndarray, level: float) -> int | None:
    """First iteration (1-based) at which ``curve`` is at or below ``level`` (``None``: never).

    Examples
    --------
    >>> iterations_to(np.array([3.0, 2.0, 1.0]), 2.0)
    2
    """
    hit = np.nonzero(curve <= level)[0]
    return int(hit[0]) + 1 if hit.size else None


def curve(res: TrainResult) -> np.ndarray:
    """Mean over the healthy runs of the MSE per iteration (raw, never rescaled).

    Examples
    --------
    >>> r = TrainResult(np.array([[1.0, 2.0], [3.0, 4.0]]), np.zeros((2, 2, 1)),
    ...                 np.array([-1, -1]), {}, {}, 0.0)
    >>> curve(r).tolist()
    [2.0, 3.0]
    """
    ok = res.diverged_at < 0
    return res.mse[ok].mean(0) if ok.any() else np.full(res.mse.shape[1], np.nan)


# --- experiment 5: references -------------------------------------------------------------------
def references(rho: float = 0.001, runs: int = 5, steps: int = 100, seed: int = 0,
               plant: str = "diffdrive") -> dict[str, dict[str, Any]]:
    """Computed-torque (true model, gain 10 1/s) and LQR (gamma 0.99) on the learners' task.

    Examples
    --------
    >>> out = references(runs=2)
    >>> sorted(out), out["lqr"]["mse"] < out["computed torque"]["mse"]
    (['computed torque', 'lqr'], True)
    """
    task = tasks.make(plant, rho=rho)
    model = tasks.make("diffdrive", rho=rho)  # the true model's equations, for the controllers
    model.disturbance = None
    ct_task = task if plant == "diffdrive" else model
    return {"computed torque": refs.rollout(task, refs.computed_torque(
        ct_task, compensate_disturbance=plant == "diffdrive"), runs=runs, steps=steps, seed=seed),
        "lqr": refs.rollout(task, refs.lqr(model), runs=runs, steps=steps, seed=seed)}


# --- experiment 1: lambda, SNVGL and the optimal torque -----------------------------------------
LEARNERS = (("DHP = VGL(0)", "dhp", {}), ("VGL(0.9)", "vgl", {"lam": 0.9}),
            ("VGL(0.98)", "vgl", {"lam": 0.98}), ("SNVGL(0.9)", "snvgl", {"lam": 0.9}),
            ("optimal torque (0.9)", "torque", {"lam": 0.9}),
            ("VGL(0.9), 3 exploring starts", "vgl", {"lam": 0.9, "batch": 4, "spread": 1.1}))


def lambda_experiment(b: Budget | None = None, rho: float = 0.001, net: str = "mlp",
                      seed: int = 0) -> dict[str, Any]:
    """Experiment 1: every learner of :data:`LEARNERS` on the circle, ``b.runs`` runs each.

    Returns
    -------
    dict: ``results`` (label -> :class:`~toolbox.vgl.common.TrainResult`), ``agents``,
    ``references`` (:func:`references`), ``rho``.

    Examples
    --------
    >>> out = lambda_experiment(budget(fast=True))
    >>> sorted(out["results"])[0]
    'DHP = VGL(0)'
    """
    b = b or budget()
    results, agents = {}, {}
    for label, algo, options in LEARNERS:
        agents[label], results[label] = fit(algo, runs=b.runs, iterations=b.iterations, rho=rho,
                                            seed=seed, net=net, **dict(options))
    return {"results": results, "agents": agents, "rho": rho,
            "references": references(rho, b.runs, seed=seed)}


def _band(ax: Any, x: np.ndarray, ys: np.ndarray, label: str) -> None:
    ok = np.isfinite(ys).all(axis=-1) if ys.ndim > 1 else np.ones(1, bool)
    ys = ys[ok] if ys.ndim > 1 else ys[None]
    line = ax.plot(x, ys.mean(0), label=label)[0]
    ax.fill_between(x, ys.min(0), ys.max(0), color=line.get_color(), alpha=0.2, lw=0)


def figure_mse(results: dict[str, TrainResult], ref: dict[str, dict[str, Any]] | None = None,
               title: str = "") -> Figure:
    """MSE per iteration: mean of the runs (line) and their range (band); references dashed.

    Examples
    --------
    >>> out = lambda_experiment(budget(fast=True))
    >>> len(figure_mse(out["results"], out["references"]).axes)
    1
    """
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, res in results.items():
        _band(ax, np.arange(1, res.mse.shape[1] + 1), res.mse, label)
    for label, out in (ref or {}).items():
        ax.axhline(out["mse"], ls="--", lw=1, color="k" if label == "lqr" else "grey",
                   label=f"{label} ({out['mse']:.4f})")
    ax.set_xlabel("iteration (100 steps of 0.01 s)")
    ax.set_ylabel("MSE of the velocity errors")
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def long_runs(agents: dict[str, Any], rho: float = 0.001, steps: int = 700,
              seed: int = 0) -> dict[str, dict[str, np.ndarray]]:
    """Each final controller (and the LQR and computed-torque trackers) driven for ``steps``
    steps from rest: the mean of the runs' X-Y paths (analytic twin's pose) and the errors.

    Returns
    -------
    label -> ``{"pose": (steps + 1, 3), "error": (R, steps + 1, 2)}``.

    Examples
    --------
    >>> out = lambda_experiment(budget(fast=True))
    >>> long_runs(out["agents"], steps=20)["LQR"]["pose"].shape
    (21, 3)
    """
    out = {}
    for label, agent in agents.items():
        gen = torch.Generator().manual_seed(seed + 7919)
        traj = agent.rollout(agent.task.reset(agent.runs, 1, gen), steps)
        pose = np.mean([agent.task.pose_trajectory(traj.u[r, 0].numpy(), run=r)
                        for r in range(agent.runs)], axis=0)
        out[label] = {"pose": pose, "error": traj.x[:, 0].numpy()}
    task = tasks.make("diffdrive", rho=rho)
    runs = next(iter(agents.values())).runs if agents else 1
    for label, law in (("LQR", refs.lqr), ("computed torque", refs.computed_torque)):
        res = refs.rollout(task, law(task), runs=runs, steps=steps, seed=seed)
        traj = res["trajectory"]
        pose = np.mean([task.pose_trajectory(traj.u[r, 0].numpy(), run=r) for r in range(runs)],
                       axis=0)
        out[label] = {"pose": pose, "error": traj.x[:, 0].numpy()}
    return out


def figure_xy(paths: dict[str, dict[str, np.ndarray]]) -> Figure:
    """X-Y paths of the centre of mass from :func:`long_runs` (mean of the runs), with the
    reference path: the 0.93 m circle the robot would draw at the reference velocities from the
    start.

    Examples
    --------
    >>> out = lambda_experiment(budget(fast=True))
    >>> len(figure_xy(long_runs(out["agents"], steps=50)).axes)
    1
    """
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    for label, path in paths.items():
        ls = "--" if label in ("LQR", "computed torque") else "-"
        ax.plot(path["pose"][:, 0], path["pose"][:, 1], ls, lw=1, label=label)
    radius = tasks.CIRCLE_DIAMETER / 2  # the centre of mass circles the axle's centre of turn
    centre = np.array([-diffdrive.DEFAULT.d, tasks.REFERENCE_SPEED / tasks.REFERENCE_RATE])
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t), ":", c="k",
            label="reference path (0.93 m circle)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def figure_torques(results: dict[str, TrainResult]) -> Figure:
    """Right and left wheel torques along the last iteration: mean of the runs and their range.

    Examples
    --------
    >>> out = lambda_experiment(budget(fast=True))
    >>> len(figure_torques(out["results"]).axes)
    2
    """
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharey=True)
    for label, res in results.items():
        u = res.last["u"][:, 0]  # (R, T, 2)
        t = np.arange(u.shape[1]) * 0.01
        for k, ax in enumerate(axes):
            _band(ax, t, u[..., k], label)
    for ax, name in zip(axes, ("tau_R", "tau_L"), strict=True):
        ax.set_xlabel("time in the last iteration (s)")
        ax.set_title(f"{name} (N m)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def figure_gradients(results: dict[str, TrainResult]) -> Figure:
    """The critics' value gradient (mean along each iteration's trajectory) over iterations, per
    state component: raw curves (mean of the runs, band over the runs).

    Examples
    --------
    >>> out = lambda_experiment(budget(fast=True))
    >>> len(figure_gradients(out["results"]).axes)
    2
    """
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    for label, res in results.items():
        it = np.arange(1, res.gradient.shape[0] + 1)
        for k, ax in enumerate(axes):
            _band(ax, it, res.gradient[:, :, k].T, label)
    for ax, name in zip(axes, ("dJ/de_v", "dJ/de_omega"), strict=True):
        ax.set_xlabel("iteration")
        ax.set_title(name)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


# --- experiment 2: paper VII's table -------------------------------------------------------------
def paper7_table(b: Budget | None = None, seed: int = 0,
                 engine: str = "torch") -> list[dict[str, Any]]:
    """RNF/TSRNF x VGL(0.9)/SNVGL(0.9) x theta on/off x rho: MSE over all iterations and at the
    last one (mean over the runs), divergences, seconds (the reduced budget of the report; the
    full protocol for one rho is :func:`paper7_full`).

    Examples
    --------
    >>> rows = paper7_table(budget(fast=True))
    >>> len(rows), sorted(rows[0])[:3]
    (8, ['algo', 'diverged', 'mse_all_iter'])
    """
    b = b or budget()
    rows = []
    for rho in b.table_rhos:
        for net in ("rnf", "tsrnf"):
            for algo in ("vgl", "snvgl"):
                for theta in (True, False):
                    _, res = fit(algo, runs=b.table_runs, iterations=b.table_iterations, rho=rho,
                                 seed=seed, net=net, lam=0.9, net_options={"theta": theta},
                                 engine=engine)
                    s = res.summary()
                    rows.append({"rho": rho, "net": net, "algo": algo, "theta": theta,
                                 "mse_all_iter": s["mse_all_iter"],
                                 "mse_final_iter": s["mse_final_iter"],
                                 "diverged": s["diverged"], "wall_s": s["wall_s"]})
    return rows


#: paper VII's configurations (network, algorithm, theta), the costliest first (so that two
#: workers taking them in order finish close together)
PAPER7_CONFIGS = (("tsrnf", "vgl", True), ("tsrnf", "vgl", False), ("tsrnf", "snvgl", True),
                  ("rnf", "vgl", True), ("tsrnf", "snvgl", False), ("rnf", "vgl", False),
                  ("rnf", "snvgl", True), ("rnf", "snvgl", False))
#: every how many iterations :func:`paper7_cell` keeps a point of each run's curve
CURVE_EVERY = 20


def paper7_cell(net: str, algo: str, theta: bool, *, rho: float = 0.001, runs: int = 5,
                iterations: int = 12000, seed: int = 0, engine: str = "casadi",
                lam: float = 0.9) -> dict[str, Any]:
    """One configuration of paper VII's table: ``runs`` runs of ``algo`` (lambda 0.9) with the
    ``net`` networks (``theta`` on or off), ``iterations`` iterations of 100 steps.

    Returns
    -------
    dict: the table's fields (``mse_all_iter``, ``mse_final_iter``, ``diverged``, ``wall_s``:
    training seconds), ``build_s`` (building the CasADi function), per-run values, and each run's
    MSE curve every :data:`CURVE_EVERY` iterations (``curves``; ``None`` for ``NaN``).

    Examples
    --------
    >>> cell = paper7_cell("rnf", "snvgl", False, runs=2, iterations=3, engine="torch")
    >>> cell["net"], len(cell["curves"]), cell["diverged"]
    ('rnf', 2, 0)
    """
    torch.set_num_threads(1)
    task = tasks.make("diffdrive", rho=rho)
    agent = make_agent(algo, task, runs=runs, seed=seed, net=net, lam=lam,
                       net_options={"theta": theta})
    start = time.perf_counter()
    if engine == "casadi":
        eng = engine_casadi.CasadiEngine(agent)
        build_s = time.perf_counter() - start
        res = engine_casadi.train(agent, iterations, seed=seed, show=False, engine=eng)
    elif engine == "torch":
        build_s = 0.0
        res = train(agent, iterations, seed=seed, show=False)
    else:
        raise ValueError(f"engine={engine!r} is not known; allowed: torch, casadi")
    s = res.summary()
    step = CURVE_EVERY if iterations >= 10 * CURVE_EVERY else 1
    curves = [[None if not np.isfinite(v) else float(v) for v in row[step - 1::step]]
              for row in res.mse]
    return {"rho": rho, "net": net, "algo": algo, "theta": theta, "lambda": lam,
            "engine": engine, "runs": runs, "iterations": iterations, "seed": seed,
            "mse_all_iter": s["mse_all_iter"], "mse_final_iter": s["mse_final_iter"],
            "mse_all_iter_per_run": s["mse_all_iter_per_run"],
            "mse_final_iter_per_run": s["mse_final_iter_per_run"],
            "diverged": s["diverged"], "diverged_at": s["diverged_at"],
            "wall_s": float(res.wall_s), "build_s": float(build_s),
            "curve_every": step, "curves": curves}


def paper7_full(rho: float = 0.001, *, runs: int = 5, iterations: int = 12000, seed: int = 0,
                engine: str = "casadi", jobs: int = 2) -> dict[str, Any]:
    """Paper VII's table for one ``rho`` at the seed's budget: the eight configurations of
    :data:`PAPER7_CONFIGS`, split over ``jobs`` processes (:mod:`joblib`, one configuration per
    task, costliest first).

    Returns
    -------
    dict: ``rows`` (:func:`paper7_cell` per configuration, in the table's order), ``wall_s``
    (the whole table, worker start-up included), ``jobs``, ``engine``, the budget.

    Examples
    --------
    >>> out = paper7_full(runs=1, iterations=2, jobs=1, engine="torch")
    >>> len(out["rows"]), out["rows"][0]["net"]
    (8, 'rnf')
    """
    from joblib import Parallel, delayed

    start = time.perf_counter()
    cells = Parallel(n_jobs=jobs, batch_size=1)(
        delayed(paper7_cell)(net, algo, theta, rho=rho, runs=runs, iterations=iterations,
                             seed=seed, engine=engine) for net, algo, theta in PAPER7_CONFIGS)
    wall = time.perf_counter() - start
    order = {(net, algo, theta): k for k, (net, algo, theta) in enumerate(
        (n, a, t) for n in ("rnf", "tsrnf") for a in ("vgl", "snvgl") for t in (True, False))}
    rows = sorted(cells, key=lambda r: order[(r["net"], r["algo"], r["theta"])])
    return {"rho": rho, "runs": runs, "iterations": iterations, "seed": seed, "engine": engine,
            "jobs": jobs, "wall_s": wall, "rows": rows}


def write_paper7(out: dict[str, Any], folder: Path | None = None,
                 note: str = "") -> tuple[Path, Path]:
    """Write :func:`paper7_full`'s result as ``reports/vgl_paper7_rho{rho}.md`` (the columns of
    ``reports/vgl_robot.md`` section 2) and ``reports/data/vgl_paper7_rho{rho}.json``.

    Examples
    --------
    >>> import tempfile
    >>> out = paper7_full(runs=1, iterations=2, jobs=1, engine="torch")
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
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = write_paper7(paper7_full(runs=1, iterations=2, jobs=1, engine="torch"), folder)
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
         + "). Budget (runs, iterations, engine): " + "; ".join(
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


#: experiment 1's learners, the costliest first (for :func:`exp1_full`'s workers)
EXP1_ORDER = ("SNVGL(0.9)", "optimal torque (0.9)", "VGL(0.9), 3 exploring starts", "VGL(0.98)",
              "VGL(0.9)", "DHP = VGL(0)")


def _exp1_cell(label: str, *, rho: float, runs: int, iterations: int, seed: int, net: str,
               engine: str) -> tuple[str, TrainResult, float]:
    torch.set_num_threads(1)
    cpu = time.process_time()
    algo, options = next((a, dict(o)) for k, a, o in LEARNERS if k == label)
    res = fit(algo, runs=runs, iterations=iterations, rho=rho, seed=seed, net=net,
              engine=engine, **options)[1]
    return label, res, time.process_time() - cpu


def exp1_full(rho: float = 0.001, *, runs: int = 5, iterations: int = 12000, seed: int = 0,
              engine: str = "casadi", jobs: int = 2, net: str = "mlp") -> dict[str, Any]:
    """Experiment 1 (:func:`lambda_experiment`'s learners and settings) at the seed's budget:
    every learner of :data:`LEARNERS`, ``runs`` runs of ``iterations`` iterations, one learner
    per :mod:`joblib` task over ``jobs`` processes (costliest first, :data:`EXP1_ORDER`).

    Returns
    -------
    dict: ``results`` (label -> :class:`~toolbox.vgl.common.TrainResult`, in
    :data:`LEARNERS`' order), ``references`` (:func:`references`), ``wall_s`` (all of it,
    worker start-up included), ``cpu_s`` (label -> CPU seconds of its worker), the budget.

    Examples
    --------
    >>> out = exp1_full(runs=1, iterations=2, jobs=1, engine="torch")
    >>> list(out["results"]) == [label for label, _, _ in LEARNERS]
    True
    """
    from joblib import Parallel, delayed

    start = time.perf_counter()
    cells = {label: (res, cpu) for label, res, cpu in Parallel(n_jobs=jobs, batch_size=1)(
        delayed(_exp1_cell)(label, rho=rho, runs=runs, iterations=iterations, seed=seed,
                            net=net, engine=engine) for label in EXP1_ORDER)}
    results = {label: cells[label][0] for label, _, _ in LEARNERS}
    ref = references(rho, runs, seed=seed)
    return {"results": results, "references": ref, "rho": rho, "runs": runs,
            "cpu_s": {label: cells[label][1] for label in results},
            "iterations": iterations, "seed": seed, "engine": engine, "jobs": jobs, "net": net,
            "wall_s": time.perf_counter() - start}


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
    >>> out = exp1_full(runs=1, iterations=2, jobs=1, engine="torch")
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


# --- experiment 3: paper VI's nonlinear case -----------------------------------------------------
def nonlinear_experiment(b: Budget | None = None, seed: int = 0) -> dict[str, TrainResult]:
    """NSVGL(0.99), NSVGL(0.5) and DHP on :class:`~toolbox.vgl.tasks.Nonlinear2` (the
    ``zhang2008`` system of :mod:`toolbox.models.nonlinear2`, 10 runs), trajectories of 30 steps
    from ``x0 = (0.6, 0.6)`` (open loop the MSE over 30 steps is 0.053), MLP networks with
    initial weights in ``[-0.1, 0.1]`` (with the default 0.5 the random initial actor makes half
    the runs diverge on their first trajectory).

    Examples
    --------
    >>> sorted(nonlinear_experiment(budget(fast=True)))
    ['DHP', 'NSVGL(0.5)', 'NSVGL(0.99)']
    """
    b = b or budget()
    common = {"horizon": 30, "gamma": 0.95, "lr_critic": 0.05, "lr_actor": 0.05,
              "net_options": {"init": 0.1}}
    out = {}
    for label, algo, extra in (("NSVGL(0.99)", "nsvgl", {"lam": 0.99}),
                               ("NSVGL(0.5)", "nsvgl", {"lam": 0.5}), ("DHP", "dhp", {})):
        agent = make_agent(algo, tasks.Nonlinear2(x0=(0.6, 0.6)), runs=b.nl_runs, seed=seed,
                           **common, **extra)
        out[label] = train(agent, b.nl_iterations, seed=seed)
    return out


# --- experiment 4: the MJCF twin ------------------------------------------------------------------
def mjcf_experiment(b: Budget | None = None, rho: float = 0.001,
                    seed: int = 0) -> dict[str, Any]:
    """VGL(0.9) with MLP networks on the analytic twin and on the MJCF robot (model Jacobians
    from MuJoCo finite differences), same seeds; references on each.

    Examples
    --------
    >>> out = mjcf_experiment(budget(fast=True))
    >>> sorted(out["results"])
    ['analytic twin', 'mjcf:diffdrive']
    """
    b = b or budget()
    results, ref = {}, {}
    for label, plant in (("analytic twin", "diffdrive"), ("mjcf:diffdrive", "mjcf:diffdrive")):
        results[label] = fit("vgl", runs=b.mjcf_runs, iterations=b.mjcf_iterations, plant=plant,
                             rho=rho, seed=seed, lam=0.9)[1]
        ref[label] = references(rho, b.mjcf_runs, seed=seed, plant=plant)
    return {"results": results, "references": ref}


#: section 5's note on the budget: which engine reaches the seed's 12000 iterations
SPEED_NOTE = (
    "With the torch engine the seed's 12000 iterations per configuration are out of reach on "
    "these shared cores (`reports/vgl_speed.md`, `python benchmarks/vgl_speed.py`: iterations "
    "per second, batched against looped). The CasADi engine (`toolbox.vgl.engine_casadi`: the "
    "same algorithm and, to 1e-9, the same numbers, `tests/test_vgl_engine.py`; speed in "
    "`reports/vgl_engine_speed.md`) runs paper VII's full table for one rho in minutes: "
    "`python -m toolbox.experiments.vgl_robot --paper7 --engine casadi --iterations 12000 "
    "--runs 5 --rho 0.001 --jobs 2` writes `reports/vgl_paper7_rho0.001.md`; `toolbox train "
    "diffdrive --algo vgl --net tsrnf --iterations 12000 --engine casadi` runs one "
    "configuration.")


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


def write_report(path: Path | None = None, b: Budget | None = None) -> Path:
    """Run experiments 1-5 and write ``reports/vgl_robot.md`` with its figures.

    Examples
    --------
    >>> import tempfile
    >>> out = write_report(Path(tempfile.mkdtemp()) / "r.md", budget(fast=True))  # doctest: +SKIP
    """
    torch.set_num_threads(1)
    b = b or budget()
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
    fig = figure_mse(nl, None, "nonlinear 2-state system (Dierks et al. 2009)")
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
        f"). Budget: {b}."), "",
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
        "## 5. Budget and speed", "",
        (f"Experiment 1 took {t1:.0f} s. {SPEED_NOTE}"), "",
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv: list[str] | None = None) -> None:
    """Write the report and print where it is; with ``--paper7``, run paper VII's full table for
    one ``--rho`` instead (:func:`paper7_full`) and write ``reports/vgl_paper7_rho*.md`` (and
    the side-by-side ``reports/vgl_paper7.md``); with ``--exp1``, experiment 1 at the full
    budget (:func:`exp1_full`, ``reports/vgl_exp1_full.md``); ``--paper7-summary`` only rewrites
    ``reports/vgl_paper7.md`` from the JSON files.

    Examples
    --------
    >>> callable(main)
    True
    """
    parser = argparse.ArgumentParser(prog="python -m toolbox.experiments.vgl_robot")
    parser.add_argument("--paper7", action="store_true",
                        help="paper VII's table at the full budget for one rho")
    parser.add_argument("--exp1", action="store_true",
                        help="experiment 1 (circle tracking, MLP) at the full budget")
    parser.add_argument("--paper7-summary", action="store_true",
                        help="only rewrite reports/vgl_paper7.md from the paper7 JSON files")
    parser.add_argument("--engine", choices=("torch", "casadi"), default="casadi")
    parser.add_argument("--iterations", type=int, default=12000)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--rho", type=float, default=0.001)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--note", default="", help="a sentence added to the report's timing")
    parser.add_argument("--raw", default="", help="with --exp1: also pickle the results there "
                        "(to rewrite the report with write_exp1 without training again)")
    args = parser.parse_args(argv)
    if args.paper7_summary:
        print(paper7_summary())
        return
    if not (args.paper7 or args.exp1):
        print(write_report())
        return
    tasks.check_rho(args.rho)
    for flag, value in (("--iterations", args.iterations), ("--runs", args.runs),
                        ("--jobs", args.jobs)):
        if value < 1:
            parser.error(f"{flag}={value} is not allowed; allowed: an integer >= 1")
    if args.exp1:
        out = exp1_full(args.rho, runs=args.runs, iterations=args.iterations, seed=args.seed,
                        engine=args.engine, jobs=args.jobs)
        if args.raw:
            import pickle

            Path(args.raw).write_bytes(pickle.dumps(out))
        md, data = write_exp1(out, note=args.note)
        print(f"{md} ({out['wall_s']:.0f} s); data: {data}")
        return
    out = paper7_full(args.rho, runs=args.runs, iterations=args.iterations, seed=args.seed,
                      engine=args.engine, jobs=args.jobs)
    md, data = write_paper7(out, note=args.note)
    print(f"{md} ({out['wall_s']:.0f} s); data: {data}; summary: {paper7_summary()}")


if __name__ == "__main__":
    main()
