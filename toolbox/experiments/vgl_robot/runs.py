"""The value-gradient experiments on the robot: budgets, training and the reference trackers.

Each function trains (all runs batched) and returns the results the figures and the report use:
:func:`lambda_experiment` (experiment 1), :func:`paper7_table`, :func:`paper7_cell` and
:func:`paper7_full` (paper VII's table), :func:`exp1_full` (experiment 1 at the seed's budget),
:func:`nonlinear_experiment` (paper VI's nonlinear case), :func:`mjcf_experiment` (the MJCF twin)
and :func:`references` (computed torque and LQR on the same trajectories).

Examples
--------
>>> b = robot_budget(fast=True)
>>> b.runs, b.iterations
(2, 3)
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from toolbox import base
from toolbox.vgl import make_agent, tasks
from toolbox.vgl import references as refs
from toolbox.vgl.common import EXPAND_FROM, TrainResult, train


@dataclass(frozen=True)
class RobotBudget:
    """How much each experiment trains (runs and iterations of 100 steps).

    Examples
    --------
    >>> RobotBudget(5, 300, 3, 100, (0.001,), 10, 30, 3, 100).table_rhos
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


def robot_budget(fast: bool | None = None) -> RobotBudget:
    """The full budget, or the tiny one when ``fast`` (default: ``TOOLBOX_FAST=1``).

    Examples
    --------
    >>> robot_budget(fast=False).runs
    5
    """
    if fast is None:
        fast = base.budget().fast
    if fast:
        return RobotBudget(2, 3, 2, 2, (0.001,), 3, 2, 2, 2)
    return RobotBudget(5, 400, 3, 80, (0.001, 0.1, 1.0), 10, 30, 3, 100)


def fit(algo: str, *, runs: int, iterations: int, plant: str = "diffdrive", rho: float = 0.001,
        seed: int = 0, engine: str | None = None, **options: Any) -> tuple[Any, TrainResult]:
    """Train ``algo`` on ``plant`` (all runs batched); return the agent and its result.

    ``spread`` among ``options`` goes to the robot task (exploring starts with ``batch > 1``).
    ``engine`` (:func:`toolbox.vgl.common.train`): ``None`` the agent's default (compiled where
    the plant is traceable), ``"torch"`` the same program eagerly.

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
    return agent, train(agent, iterations, seed=seed, show=False, engine=engine)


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


def lambda_experiment(b: RobotBudget | None = None, rho: float = 0.001, net: str = "mlp",
                      seed: int = 0) -> dict[str, Any]:
    """Experiment 1: every learner of :data:`LEARNERS` on the circle, ``b.runs`` runs each.

    Returns
    -------
    dict: ``results`` (label -> :class:`~toolbox.vgl.common.TrainResult`), ``agents``,
    ``references`` (:func:`references`), ``rho``.

    Examples
    --------
    >>> out = lambda_experiment(robot_budget(fast=True))
    >>> sorted(out["results"])[0]
    'DHP = VGL(0)'
    """
    b = b or robot_budget()
    results, agents = {}, {}
    for label, algo, options in LEARNERS:
        agents[label], results[label] = fit(algo, runs=b.runs, iterations=b.iterations, rho=rho,
                                            seed=seed, net=net, **dict(options))
    return {"results": results, "agents": agents, "rho": rho,
            "references": references(rho, b.runs, seed=seed)}


def long_runs(agents: dict[str, Any], rho: float = 0.001, steps: int = 700,
              seed: int = 0) -> dict[str, dict[str, np.ndarray]]:
    """Each final controller (and the LQR and computed-torque trackers) driven for ``steps``
    steps from rest: the mean of the runs' X-Y paths (analytic twin's pose) and the errors.

    Returns
    -------
    label -> ``{"pose": (steps + 1, 3), "error": (R, steps + 1, 2)}``.

    Examples
    --------
    >>> out = lambda_experiment(robot_budget(fast=True))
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


# --- experiment 2: paper VII's table -------------------------------------------------------------
def paper7_table(b: RobotBudget | None = None, seed: int = 0,
                 engine: str | None = None) -> list[dict[str, Any]]:
    """RNF/TSRNF x VGL(0.9)/SNVGL(0.9) x theta on/off x rho: MSE over all iterations and at the
    last one (mean over the runs), divergences, seconds (the reduced budget of the report; the
    full protocol for one rho is :func:`paper7_full`).

    Examples
    --------
    >>> rows = paper7_table(robot_budget(fast=True))
    >>> len(rows), sorted(rows[0])[:3]
    (8, ['algo', 'diverged', 'mse_all_iter'])
    """
    b = b or robot_budget()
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
    >>> cell = paper7_cell("rnf", "snvgl", False, runs=2, iterations=3)
    >>> cell["net"], len(cell["curves"]), cell["diverged"]
    ('rnf', 2, 0)
    """
    torch.set_num_threads(1)
    task = tasks.make("diffdrive", rho=rho)
    agent = make_agent(algo, task, runs=runs, seed=seed, net=net, lam=lam,
                       net_options={"theta": theta})
    build_s = agent.compile(expand=iterations >= EXPAND_FROM) if engine == "casadi" else 0.0
    res = train(agent, iterations, seed=seed, show=False, engine=engine)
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
    >>> out = paper7_full(runs=1, iterations=2, jobs=1)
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
    >>> out = exp1_full(runs=1, iterations=2, jobs=1)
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


# --- experiment 3: paper VI's nonlinear case -----------------------------------------------------
def nonlinear_experiment(b: RobotBudget | None = None, seed: int = 0) -> dict[str, TrainResult]:
    """NSVGL(0.99), NSVGL(0.5) and DHP on :class:`~toolbox.vgl.tasks.Nonlinear2` (the
    ``zhang2008`` system of :mod:`toolbox.models.nonlinear2`, 10 runs), trajectories of 30 steps
    from ``x0 = (0.6, 0.6)`` (open loop the MSE over 30 steps is 0.053), MLP networks with
    initial weights in ``[-0.1, 0.1]`` (with the default 0.5 the random initial actor makes half
    the runs diverge on their first trajectory).

    Examples
    --------
    >>> sorted(nonlinear_experiment(robot_budget(fast=True)))
    ['DHP', 'NSVGL(0.5)', 'NSVGL(0.99)']
    """
    b = b or robot_budget()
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
def mjcf_experiment(b: RobotBudget | None = None, rho: float = 0.001,
                    seed: int = 0) -> dict[str, Any]:
    """VGL(0.9) with MLP networks on the analytic twin and on the MJCF robot (model Jacobians
    from MuJoCo finite differences), same seeds; references on each.

    Examples
    --------
    >>> out = mjcf_experiment(robot_budget(fast=True))
    >>> sorted(out["results"])
    ['analytic twin', 'mjcf:diffdrive']
    """
    b = b or robot_budget()
    results, ref = {}, {}
    for label, plant in (("analytic twin", "diffdrive"), ("mjcf:diffdrive", "mjcf:diffdrive")):
        results[label] = fit("vgl", runs=b.mjcf_runs, iterations=b.mjcf_iterations, plant=plant,
                             rho=rho, seed=seed, lam=0.9)[1]
        ref[label] = references(rho, b.mjcf_runs, seed=seed, plant=plant)
    return {"results": results, "references": ref}
