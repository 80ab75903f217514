"""The two pipelines, triple pendulum and building, and :func:`run`, which does both.

Each returns a :class:`~toolbox.experiments.reduced_plants.runs.Result` with the Markdown tables,
the numbers and the paths of the figures it wrote.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

from toolbox import lqr
from toolbox.experiments.reduced_plants.figures import _outputs_figure, _save
from toolbox.experiments.reduced_plants.runs import (
    BUILDING_GRID,
    BUILDING_IMPULSE,
    BUILDING_LQR_ORDER,
    BUILDING_METHODS,
    BUILDING_ORDERS,
    FAST_BUILDING_METHODS,
    IMPULSE,
    MASS_SCALE,
    ORDER,
    PENDULUM_GRID,
    PREDICTORS,
    SERVO,
    SETPOINTS,
    Result,
    Suppressor,
    _matrices,
    _suppressor_entry,
    building_plant,
    linear_response,
    mujoco_pendulum,
    pendulum_loop,
    per_output_mse,
    reduce_all,
    suppressor,
    sweep,
)
from toolbox.experiments.reduced_plants.tables import _metrics_dict, mse_table, poles_table
from toolbox.models import triple_pendulum as tp
from toolbox.mor import metrics, plots
from toolbox.mor.compare import as_dicts, table
from toolbox.mor.hcpe import hcpe
from toolbox.mor.timedomain import impulse_response, step_response
from toolbox.progress import progress


def run_pendulum(out_dir: str = "reports/figures", *, fast: bool = False, seed: int = 0,
                 progress_bar: bool | None = None) -> Result:
    """The triple-pendulum pipeline (steps 1-6 of the module docstring), figures to ``out_dir``.

    ``fast`` shortens the GA (20 generations) and the MuJoCo runs, for tests.

    Examples
    --------
    >>> import tempfile
    >>> res = run_pendulum(tempfile.mkdtemp(), fast=True)  # doctest: +SKIP
    """
    t_start = time.perf_counter()
    os.makedirs(out_dir, exist_ok=True)
    res = Result()
    t = PENDULUM_GRID
    names = ["x (m)", "theta1 (rad)", "theta2 (rad)", "theta3 (rad)"]

    # 1-2: poles and the closed loop.
    pl = pendulum_loop()
    outputs = list(pl.loop.output_labels)
    res.tables["pendulum_poles"] = poles_table(pl.plant.poles(), pl.design.poles)
    res.numbers["pendulum_open_loop_poles"] = np.sort_complex(pl.plant.poles())
    res.numbers["pendulum_closed_loop_poles"] = np.sort_complex(pl.design.poles)
    res.numbers["pendulum_lqr_gain"] = pl.gain
    res.numbers["pendulum_prefilter"] = pl.prefilter

    # 3: reductions, whole-model metrics.
    t0 = time.perf_counter()
    models = reduce_all(pl.loop, ORDER, t=t, seed=seed, ga_maxiter=20 if fast else 100,
                        progress_bar=progress_bar)
    res.numbers["pendulum_reduce_s"] = time.perf_counter() - t0
    hsv = metrics.hankel_singular_values(pl.loop)
    res.numbers["pendulum_hankel_singular_values"] = hsv
    summary = ["| method | step MSE (mean of outputs) | H-inf error | stable | poles |",
               "|---|---|---|---|---|"]
    mse = per_output_mse(pl.loop, models, t)
    for k, m in models.items():
        poles = ", ".join(f"{p.real:.3f}{p.imag:+.3f}j" if p.imag else f"{p.real:.3f}"
                          for p in np.sort_complex(m.poles()) if p.imag >= 0)
        summary.append(f"| {k} | {mse[k].mean():.3e} | {metrics.hinf_error(pl.loop, m):.3e} | "
                       f"{'yes' if metrics.is_stable(m) else 'NO'} | {poles} |")
    summary.append(f"| (sigma_4, the H-inf lower bound) | | {hsv[ORDER]:.3e} | | |")
    res.tables["pendulum_reduced"] = "\n".join(summary)

    # 4: per-output step, impulse and mass-change comparisons.
    y_full = step_response(*_matrices(pl.loop), t)[:, :, 0]
    res.numbers["pendulum_step_mse_per_output"] = mse
    res.numbers["pendulum_step_mean_square"] = np.mean(y_full ** 2, axis=0)
    res.tables["pendulum_step_mse"] = mse_table(mse, outputs, np.mean(y_full ** 2, axis=0))
    shown = {k: models[k] for k in ("hcpe-pade", "hcpe-ga", "hcpe-ls-refine", "bt", "spa")
             if k in models}
    _save(plots.step_comparison(pl.loop, shown, t, output_names=names), out_dir,
          "pendulum_step_order3.png", res)
    _save(plots.dendrogram(hcpe(pl.loop, t=t), title="HC-PE-PA dendrogram, triple pendulum "
                           "closed loop"), out_dir, "pendulum_dendrogram.png", res)

    scale = IMPULSE / pl.prefilter
    imp = {k: v * scale ** 2 for k, v in per_output_mse(pl.loop, models, t,
                                                       kind="impulse").items()}
    kick = mujoco_pendulum(pl.gain, pl.prefilter, impulse=IMPULSE, seconds=t[-1])
    y_kick = scale * impulse_response(*_matrices(pl.loop)[:3], kick.t)[:, :, 0]
    imp["MuJoCo (nonlinear)"] = np.mean((kick.y - y_kick) ** 2, axis=0)
    res.numbers["pendulum_impulse_mse_per_output"] = imp
    y_imp = scale * impulse_response(*_matrices(pl.loop)[:3], t)[:, :, 0]
    res.numbers["pendulum_impulse_mean_square"] = np.mean(y_imp ** 2, axis=0)
    res.tables["pendulum_impulse_mse"] = mse_table(imp, outputs, np.mean(y_imp ** 2, axis=0))
    curves = {"full (8)": (t, y_imp), "MuJoCo": (kick.t, kick.y)}
    curves.update({k: (t, scale * impulse_response(*_matrices(m)[:3], t)[:, :, 0])
                   for k, m in shown.items()})
    _save(_outputs_figure(curves, names, f"Impulse {IMPULSE} N s on the cart"), out_dir,
          "pendulum_impulse_order3.png", res)

    heavy = {f"m{i}": MASS_SCALE * getattr(tp.DEFAULT, f"m{i}") for i in (1, 2, 3)}
    pl_heavy = pendulum_loop(pl.gain, pl.prefilter, **heavy)
    mass = per_output_mse(pl_heavy.loop, models, t)
    mass["old full model (8)"] = per_output_mse(pl_heavy.loop, {"x": pl.loop}, t)["x"]
    res.numbers["pendulum_mass_change"] = {"masses": heavy,
                                           "closed_loop_poles": np.sort_complex(
                                               pl_heavy.loop.poles()),
                                           "stable": lqr.is_stable(pl_heavy.loop),
                                           "step_mse_per_output": mass}
    y_heavy = step_response(*_matrices(pl_heavy.loop), t)[:, :, 0]
    res.tables["pendulum_mass_change_mse"] = mse_table(mass, outputs,
                                                        np.mean(y_heavy ** 2, axis=0))
    _save(plots.step_comparison(pl_heavy.loop, {"old full (8)": pl.loop, **shown}, t,
                                output_names=names), out_dir, "pendulum_mass_change.png", res)

    # 5: MuJoCo to the set-points, step and shaped reference, against the reduced prediction.
    seconds = 8.0 if fast else 12.0
    predictors = [k for k in PREDICTORS if k in models] or [next(iter(models))]
    lines = ["| set-point (m) | reference | upright | max link angle (deg) | max force (N) | "
             "final cart error (m) | RMS cart error vs full linear (m) | "
             + " | ".join(f"RMS cart error vs {k} (m)" for k in predictors) + " |",
             "|---|---|---|---|---|---|---|" + "---|" * len(predictors)]
    track = {}
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    for col, shaped in enumerate((False, True)):
        kind = "shaped" if shaped else "step"
        for s in SETPOINTS:
            run = mujoco_pendulum(pl.gain, pl.prefilter, setpoint=s, seconds=seconds,
                                  shaped=shaped)
            n = run.y.shape[0]
            rms = {k: float(np.sqrt(np.mean(
                (run.y[:, 0] - linear_response(m, run.t, s, shaped)[:n, 0]) ** 2)))
                for k, m in [("full linear", pl.loop)] + [(k, models[k]) for k in predictors]}
            err = float(abs(run.y[-1, 0] - s)) if run.upright else float("nan")
            track[f"{kind} {s:g}"] = {"upright": run.upright, "max_link_deg": run.max_link_deg,
                                      "max_force": float(np.abs(run.u).max()),
                                      "final_error": err, "rms_cart_error": rms}
            lines.append(f"| {s:g} | {kind} | {'yes' if run.upright else 'NO (fell)'} | "
                         f"{run.max_link_deg:.1f} | {np.abs(run.u).max():.1f} | {err:.2e} | "
                         + " | ".join(f"{v:.3e}" for v in rms.values()) + " |")
            line, = axes[0, col].plot(run.t, np.clip(run.y[:, 0], -13, 13), lw=2,
                                      label=f"MuJoCo, s={s:g}")
            axes[1, col].plot(run.t, np.degrees(np.clip(run.y[:, 1], -2, 2)), lw=2,
                              color=line.get_color())
            for k, style in zip(predictors, ("--", ":")):
                y_red = linear_response(models[k], run.t, s, shaped)
                axes[0, col].plot(run.t, y_red[:, 0], style, color=line.get_color(),
                                  label=f"{k} prediction")
                axes[1, col].plot(run.t, np.degrees(y_red[:, 1]), style,
                                  color=line.get_color())
        axes[0, col].set_title(f"{kind} reference")
        axes[0, col].set_ylabel("cart x (m)")
        axes[1, col].set_ylabel("theta1 (deg, clipped)")
        axes[1, col].set_xlabel("time (s)")
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    _save(fig, out_dir, "pendulum_mujoco_setpoints.png", res)
    res.numbers["pendulum_mujoco_tracking"] = track
    res.tables["pendulum_mujoco_tracking"] = "\n".join(lines)

    # 6: outer-loop servo designed on each reduced model only.
    t_long = np.linspace(0.0, 15.0, 1501)
    verdict = ["| designed on | full linear stable | max Re pole (full) | MuJoCo upright at "
               + ", ".join(f"{s:g}" for s in SETPOINTS) + " m | max link angle (deg) |",
               "|---|---|---|---|---|"]
    steps = [("| designed on | model | rise time (s) | overshoot (%) | settling 2 % (s) | "
             "final error |"), "|---|---|---|---|---|---|"]
    servo_numbers = {}
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, m in models.items():
        servo = lqr.servo_controller(m, "x", **SERVO)
        on_red, on_full = lqr.close_servo(m, servo), lqr.close_servo(pl.loop, servo)
        stable = lqr.is_stable(on_full)
        entry: dict[str, object] = {"reduced_stable": lqr.is_stable(on_red),
                                    "full_linear_stable": stable,
                                    "full_linear_max_real_pole": float(
                                        on_full.poles().real.max())}
        rows = {"reduced": linear_response(on_red, t_long, 1.0)[:, 0]}
        if stable:
            rows["full linear"] = linear_response(on_full, t_long, 1.0)[:, 0]
        mj = {}
        for s in SETPOINTS:
            run = mujoco_pendulum(pl.gain, pl.prefilter, setpoint=s,
                                  seconds=t_long[-1] if not fast else 10.0, servo=servo)
            mj[s] = run
            if run.upright:
                rows[f"MuJoCo {s:g}"] = (run.t, run.y[:, 0] / s)
        entry["mujoco"] = {f"{s:g}": {"upright": r.upright, "max_link_deg": r.max_link_deg,
                                      "final_error": float(abs(r.y[-1, 0] - s))}
                           for s, r in mj.items()}
        entry["keeps_mujoco_upright"] = all(r.upright for r in mj.values())
        entry["step_metrics"] = {}
        for label, y in rows.items():
            tt, yy = (t_long, y) if not isinstance(y, tuple) else y
            sm = lqr.step_metrics(tt, yy)
            entry["step_metrics"][label] = _metrics_dict(sm)
            steps.append(f"| {k} | {label} | {sm.rise_time:.2f} | {sm.overshoot:.1f} | "
                         f"{sm.settling_time:.2f} | {sm.final_error:.1e} |")
        verdict.append(f"| {k} | {'yes' if stable else 'NO'} | "
                       f"{entry['full_linear_max_real_pole']:.3f} | "
                       + ", ".join("yes" if r.upright else "NO" for r in mj.values())
                       + f" | {max(r.max_link_deg for r in mj.values()):.1f} |")
        servo_numbers[k] = entry
        if k in ("hcpe-pade", "hcpe-ls-refine", "bt"):
            line, = ax.plot(t_long, rows["reduced"], "--", label=f"{k}: reduced")
            if "full linear" in rows:
                ax.plot(t_long, rows["full linear"], "-", color=line.get_color(), lw=1,
                        label=f"{k}: full linear")
            run = mj[SETPOINTS[0]]
            ax.plot(run.t, run.y[:, 0] / SETPOINTS[0], ":", color=line.get_color(), lw=2,
                    label=f"{k}: MuJoCo s={SETPOINTS[0]:g}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cart x / set-point")
    ax.set_title("Outer-loop servo designed on the 3rd-order model")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, out_dir, "pendulum_servo.png", res)
    res.numbers["pendulum_servo"] = servo_numbers
    res.tables["pendulum_servo_verdict"] = "\n".join(verdict)
    res.tables["pendulum_servo_step_metrics"] = "\n".join(steps)
    res.wall_s = time.perf_counter() - t_start
    return res


def run_building(out_dir: str = "reports/figures", *, fast: bool = False, seed: int = 0,
                 orders: Sequence[int] = BUILDING_ORDERS,
                 progress_bar: bool | None = None) -> Result:
    """The building pipeline: reductions at ``orders`` (2..12) and the vibration suppressors.

    ``fast`` keeps order 6, :data:`FAST_BUILDING_METHODS` and 3 s impulse runs, for tests.
    The order of the suppressors (:data:`BUILDING_LQR_ORDER`) is always reduced.

    Examples
    --------
    >>> import tempfile
    >>> res = run_building(tempfile.mkdtemp(), fast=True)  # doctest: +SKIP
    """
    t_start = time.perf_counter()
    os.makedirs(out_dir, exist_ok=True)
    res = Result()
    g = building_plant()
    t = BUILDING_GRID
    r = BUILDING_LQR_ORDER
    orders = [r] if fast else sorted(set(orders) | {r})
    methods = list(FAST_BUILDING_METHODS if fast else BUILDING_METHODS)
    t0 = time.perf_counter()
    rows, models = sweep(g, orders, methods, t=t, seed=seed, progress_bar=progress_bar)
    res.numbers["building_sweep_s"] = time.perf_counter() - t0
    y_full = step_response(*_matrices(g), t)[:, 0, 0]
    res.numbers["building_step_mean_square"] = float(np.mean(y_full ** 2))
    res.numbers["building_sweep"] = as_dicts(rows)
    res.numbers["building_hankel_singular_values"] = metrics.hankel_singular_values(g)
    for value in ("step_mse", "hinf", "stable"):
        res.tables[f"building_sweep_{value}"] = table(rows, value)
    shown = {k: models[r][k] for k in ("hcpe-pade", "hcpe-ls-refine", "bt", "spa")
             if k in models[r]}
    _save(plots.step_comparison(g, shown, t, output_names=["v_x (m/s per 2 MN step)"]),
          out_dir, "mjcf_building_step_order6.png", res)
    _save(plots.bode_comparison(g, shown), out_dir, "mjcf_building_bode_order6.png", res)

    seconds = 3.0 if fast else 20.0
    designs: list[Suppressor | None] = [
        None, suppressor(g, "full LQR (state feedback)", observer=False),
        suppressor(g, "full LQG (48-state observer)")]
    designs += [suppressor(m, f"{k} order-{r} LQG") for k, m in shown.items()]
    lines = [("| controller | model | stable | peak drift (m) | RMS v_x (m/s) | "
             "settling 5 % (s) | peak force (N) | effort int u^2 dt (N^2 s) |"),
             "|---|---|---|---|---|---|---|---|"]
    numbers = {}
    fig, (av, au) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for s in progress(designs, desc="building LQR", unit="design", enabled=progress_bar):
        label = "open loop" if s is None else s.name
        entry, run = _suppressor_entry(g, s, seconds)
        for where in ("full_linear", "mujoco"):
            m = entry[where]
            ok = entry["stable_full_linear"] if where == "full_linear" else entry["mujoco_decays"]
            lines.append(f"| {label} | {where.replace('_', ' ')} | {'yes' if ok else 'NO'} | "
                         f"{m['peak_drift']:.3e} | {m['rms_velocity']:.3e} | "
                         f"{m['settling_5pct']:.2f} | {m['peak_force']:.3e} | "
                         f"{m['effort']:.3e} |")
        line, = av.plot(run[0], run[1], lw=1.2, label=label)
        au.plot(run[0], run[2], lw=1.2, color=line.get_color())
        numbers[label] = entry
    av.set_ylabel("v_x floor 1 (m/s)")
    au.set_ylabel("applied force (N)")
    au.set_xlabel("time (s)")
    av.set_title(f"Impulse {BUILDING_IMPULSE:.0e} N s on floor 1, MuJoCo building")
    av.legend(fontsize=7)
    for ax in (av, au):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    _save(fig, out_dir, "mjcf_building_lqr_impulse.png", res)
    res.numbers["building_lqr"] = numbers
    res.tables["building_lqr"] = "\n".join(lines)
    res.wall_s = time.perf_counter() - t_start
    return res


def run(out_dir: str = "reports/figures", *, fast: bool = False, seed: int = 0,
        building_orders: Sequence[int] = BUILDING_ORDERS,
        progress_bar: bool | None = None) -> Result:
    """Both pipelines; the tables, numbers and figures of :func:`run_pendulum` and
    :func:`run_building` (at ``building_orders``) merged, ``wall_s`` the total.

    Examples
    --------
    >>> import tempfile
    >>> res = run(tempfile.mkdtemp(), fast=True)  # doctest: +SKIP
    >>> sorted(res.tables)[:2]  # doctest: +SKIP
    ['building_lqr', 'building_sweep_hinf']
    """
    t0 = time.perf_counter()
    res = Result()
    parts = {"pendulum": run_pendulum(out_dir, fast=fast, seed=seed, progress_bar=progress_bar),
             "building": run_building(out_dir, fast=fast, seed=seed, orders=building_orders,
                                      progress_bar=progress_bar)}
    for name, r in parts.items():
        res.tables.update(r.tables)
        res.numbers.update(r.numbers)
        res.figures += r.figures
        res.numbers[f"{name}_s"] = r.wall_s
    res.wall_s = time.perf_counter() - t0
    return res
