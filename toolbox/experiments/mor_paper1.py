"""Paper I of the dissertation: HC-PE on the G10, G8 and building models (Figs. 4-13).

:func:`run` reproduces the comparisons and writes the figures; it returns the tables as
Markdown and the measured numbers as a dict, so the demo, the notebook and the benchmark
reports all show the same thing.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import matplotlib.pyplot as plt
import numpy as np

from toolbox.models import lti_benchmarks
from toolbox.mor import plots
from toolbox.mor.compare import as_dicts, compare, table
from toolbox.mor.hcpe import hcpe
from toolbox.mor.reduce import reduce_model
from toolbox.mor.refine import refined_model

#: The seed's published step MSEs at order 6 on the building model (Fig. 12 caption).
SEED_BUILDING_ORDER6 = {"hcpe-pade": 1.758e-09, "hcpe-ga": 6.807e-10, "hankel": 3.089e-07,
                        "bt": 2.827e-08}


@dataclass
class Paper1Result:
    """Tables (Markdown), numbers, and the figure files written."""

    tables: dict[str, str] = field(default_factory=dict)
    numbers: dict[str, object] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)
    wall_s: float = 0.0


def _save(fig, out_dir: str, name: str, res: Paper1Result) -> None:
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    res.figures.append(path)


def run(out_dir: str = "reports/figures", *, fast: bool = False, seed: int = 0,
        progress_bar: bool | None = None) -> Paper1Result:
    """Run the paper-I comparisons and write the figures into ``out_dir``.

    ``fast`` keeps orders 2, 6 and 10 of the building sweep and a short GA, for tests.
    Each HC-PE hierarchy of the building is built once and shared by all orders and figures.

    Examples
    --------
    >>> import tempfile
    >>> res = run(tempfile.mkdtemp(), fast=True)  # doctest: +SKIP
    """
    t_start = time.perf_counter()
    os.makedirs(out_dir, exist_ok=True)
    res = Paper1Result()
    building = lti_benchmarks.load("building")
    t_b = np.linspace(0.0, 20.0, 2001)
    ga_iter = 60 if fast else 400

    # Orders 2..12 on the building, every method, on the seed's grid; the hierarchies are
    # built once and shared by everything below.
    hier: dict = {}
    orders = [2, 6, 10] if fast else list(range(2, 13))
    sweep = compare(building, orders, t=t_b, seed=seed, ga_maxiter=ga_iter,
                    progress_bar=progress_bar, hierarchies=hier)
    res.tables["building_sweep_step_mse"] = table(sweep, "step_mse")
    res.tables["building_sweep_hinf"] = table(sweep, "hinf")
    res.tables["building_sweep_stable"] = table(sweep, "stable")
    res.numbers["building_sweep"] = as_dicts(sweep)
    rows6 = [r for r in sweep if r.order == 6]
    res.tables["building_order6"] = table(rows6, "step_mse")
    res.numbers["building_order6"] = {r.method: r.step_mse for r in rows6}
    modified = hcpe(building, t=t_b, center="modified", min_order=6)
    res.numbers["building_order6"]["hcpe-pade (modified centre)"] = modified.mse[6]

    # Figs. 10, 12, 13 at order 6.
    idm = hier[("pade", False)][0]
    _save(plots.dendrogram(idm, title="HC-PE-PA dendrogram, building (IDM centres)"),
          out_dir, "building_dendrogram.png", res)
    _save(plots.pole_clusters(idm, 6), out_dir, "building_pole_clusters.png", res)
    models6 = {"HC-PE-PA": idm.model(6),
               "HC-PE-LS+refine": refined_model(hier[("ls", False)][0], 6)[0],
               "BT": reduce_model(building, 6, method="bt"),
               "Hankel": reduce_model(building, 6, method="hankel")}
    _save(plots.step_comparison(building, models6, t_b), out_dir, "building_step_order6.png",
          res)
    _save(plots.bode_comparison(building, models6), out_dir, "building_bode_order6.png", res)

    # GA initial populations (Fig. 11): random vs semi-random, three runs each.
    fig, ax = plt.subplots(figsize=(7, 4))
    ga_best = {}
    for init, colour in (("random", "tab:blue"), ("semi-random", "tab:red")):
        runs = [idm.ga(6, init=init, seed=seed + k, maxiter=ga_iter)[1] for k in range(3)]
        ga_best[init] = [r.mse for r in runs]
        n = min(len(r.history) for r in runs)
        h = np.array([r.history[:n] for r in runs])
        ax.semilogy(h.mean(axis=0), color=colour, lw=2, label=f"{init} (mean of 3)")
        ax.fill_between(np.arange(n), h.min(axis=0), h.max(axis=0), color=colour, alpha=0.2)
    ax.set_xlabel("generation")
    ax.set_ylabel("best step MSE")
    ax.set_title("GA numerator, building order 6: initial population")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    _save(fig, out_dir, "building_ga_fitness.png", res)
    res.numbers["ga_final_mse"] = ga_best

    # G8 and G10 at orders 2 and 3, every method (Figs. 4-9).
    t_lit = np.linspace(0.0, 20.0, 4001)
    for name in ("g8", "g10"):
        g = lti_benchmarks.load(name)
        rows = compare(g, [2, 3], t=t_lit, seed=seed, ga_maxiter=ga_iter,
                       progress_bar=progress_bar)
        res.tables[f"{name}_step_mse"] = table(rows, "step_mse")
        res.tables[f"{name}_ise"] = table(rows, "step_ise")
        res.numbers[name] = as_dicts(rows)
    g10 = lti_benchmarks.load("g10")
    _save(plots.dendrogram(hcpe(g10, method="euclid", t=t_lit),
                           title="Euclidean-distance dendrogram, G10 (Fig. 4)"),
          out_dir, "g10_dendrogram_euclid.png", res)
    _save(plots.dendrogram(hcpe(g10, t=t_lit), title="HC-PE-PA dendrogram, G10 (Fig. 5)"),
          out_dir, "g10_dendrogram_hcpe.png", res)
    g8 = lti_benchmarks.load("g8")
    g8_res = hcpe(g8, t=t_lit)
    _save(plots.dendrogram(g8_res, title="HC-PE-PA dendrogram, G8 (Fig. 7)"), out_dir,
          "g8_dendrogram_hcpe.png", res)
    g8_models = {"HC-PE-PA": g8_res.model(3),
                 "HC-PE-LS+refine": reduce_model(g8, 3, numerator="ls", refine=True, t=t_lit),
                 "BT": reduce_model(g8, 3, method="bt")}
    _save(plots.step_comparison(g8, g8_models, t_lit[:1001]), out_dir, "g8_step_order3.png",
          res)
    _save(plots.bode_comparison(g8, g8_models), out_dir, "g8_bode_order3.png", res)
    res.wall_s = time.perf_counter() - t_start
    return res
