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
>>> b = robot_budget(fast=True)
>>> b.runs, b.iterations
(2, 3)

The package: :mod:`.runs` (budgets, training, references), :mod:`.figures`, :mod:`.report`
(the Markdown reports and their data) and ``__main__`` (the command line); every public name
is re-exported here.
"""

from __future__ import annotations

from toolbox.experiments.vgl_robot.figures import (
    figure_gradients,
    figure_mse,
    figure_torques,
    figure_xy,
)
from toolbox.experiments.vgl_robot.report import (
    EARLY,
    FULL_BUDGET_NOTE,
    ROOT,
    SPEED_NOTE,
    paper7_summary,
    write_exp1,
    write_paper7,
    write_report,
)
from toolbox.experiments.vgl_robot.runs import (
    CURVE_EVERY,
    EXP1_ORDER,
    LEARNERS,
    PAPER7_CONFIGS,
    RobotBudget,
    curve,
    exp1_full,
    fit,
    iterations_to,
    lambda_experiment,
    long_runs,
    mjcf_experiment,
    nonlinear_experiment,
    paper7_cell,
    paper7_full,
    paper7_table,
    references,
    robot_budget,
)

__all__ = [
    "CURVE_EVERY",
    "EARLY",
    "EXP1_ORDER",
    "FULL_BUDGET_NOTE",
    "LEARNERS",
    "PAPER7_CONFIGS",
    "ROOT",
    "SPEED_NOTE",
    "RobotBudget",
    "curve",
    "exp1_full",
    "figure_gradients",
    "figure_mse",
    "figure_torques",
    "figure_xy",
    "fit",
    "iterations_to",
    "lambda_experiment",
    "long_runs",
    "mjcf_experiment",
    "nonlinear_experiment",
    "paper7_cell",
    "paper7_full",
    "paper7_summary",
    "paper7_table",
    "references",
    "robot_budget",
    "write_exp1",
    "write_paper7",
    "write_report",
]
