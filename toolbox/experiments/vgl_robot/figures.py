"""Figures of the value-gradient experiments: MSE over iterations, X-Y paths, torques, gradients.

Each function draws raw curves (mean of the runs with the min-max band) on a new figure and
returns the matplotlib Figure.
"""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from toolbox.models import diffdrive
from toolbox.vgl import tasks
from toolbox.vgl.common import TrainResult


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
    >>> from toolbox.experiments.vgl_robot.runs import robot_budget, lambda_experiment
    >>> out = lambda_experiment(robot_budget(fast=True))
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


def figure_xy(paths: dict[str, dict[str, np.ndarray]]) -> Figure:
    """X-Y paths of the centre of mass from :func:`long_runs` (mean of the runs), with the
    reference path: the 0.93 m circle the robot would draw at the reference velocities from the
    start.

    Examples
    --------
    >>> from toolbox.experiments.vgl_robot.runs import robot_budget, lambda_experiment, long_runs
    >>> out = lambda_experiment(robot_budget(fast=True))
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
    >>> from toolbox.experiments.vgl_robot.runs import robot_budget, lambda_experiment
    >>> out = lambda_experiment(robot_budget(fast=True))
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
    >>> from toolbox.experiments.vgl_robot.runs import robot_budget, lambda_experiment
    >>> out = lambda_experiment(robot_budget(fast=True))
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
