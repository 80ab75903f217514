"""Reduced MuJoCo plants, checked against LQR and the full models (paper I, Figs. 14-21).

Triple-link inverted pendulum (:func:`run_pendulum`, the issue's steps 1-6):

1. Linearise the MJCF model at the upright (``toolbox.linearize``): Table 2's unstable poles.
2. Stabilise it with the LQR of the twin's documented weights
   (``toolbox.models.triple_pendulum.lqr_weights``: ``Q = diag(1, 10, 10, 10, 0.1, 0.1, 0.1, 0.1)``,
   ``R = 0.01``) and the pre-filter ``N`` of unit DC gain on the cart: ``u = -K x + N r``. The
   closed loop from ``r`` to ``[x, theta1, theta2, theta3]`` has 8 states, 1 input, 4 outputs.
3. Reduce it to 3rd order with every method of ``toolbox.reduce_model`` (MIMO, one common
   denominator), on :data:`PENDULUM_GRID`.
4. Per output: step responses (Figs. 15, 16), the response to a force impulse
   :data:`IMPULSE` on the cart (Figs. 19, 20; it enters through the actuator's column ``B``, so
   the reduced model predicts it as ``IMPULSE / N`` times its impulse response), and after
   scaling the three link masses by :data:`MASS_SCALE` (Fig. 17: the MJCF is re-linearised with
   the new masses and closed with the *old* ``K`` and ``N``; the old reduced model predicts it).
5. MuJoCo under the same (continuous-design) LQR, sampled at MuJoCo's step (zero-order hold),
   moved to the set-points :data:`SETPOINTS` (Fig. 21), with a step reference and with a
   shaped reference ``s (1 - (1 + t/tau) exp(-t/tau))``, ``tau = SHAPING_TAU``; the reduced
   model's prediction is its response to the same reference.
6. An outer-loop servo (``toolbox.lqr.servo_controller``: LQ integral action plus a Kalman
   observer of the cart position, weights :data:`SERVO`) designed on each 3rd-order model only,
   closed around the full linear loop and around MuJoCo at the three set-points.

Building (:func:`run_building`): the MJCF building (48 states) is reduced with every method to
orders 2..12 as the SLICOT building is in ``mor_paper1`` (input scaled to units of the actuator
bound, t = 0..20 s, 2001 points), and an LQR vibration suppressor is designed on a reduced model
(state feedback on the reduced states through a Kalman observer of the measured velocity) and
compared with LQR designs on the full model, under an impulse load on the actuated floor, on the
full linear model and in MuJoCo.

:func:`run` does both and returns tables (Markdown), numbers and figure paths; :func:`report`
writes ``reports/reduced_plants.md``.

The package: :mod:`.runs` (settings, loops, reductions, simulations, checks), :mod:`.figures`,
:mod:`.tables`, :mod:`.experiment` (the two pipelines and :func:`run`), :mod:`.report` and
``__main__`` (``python -m toolbox.experiments.reduced_plants``); every public name is re-exported
here.
"""

from __future__ import annotations

from toolbox.experiments.reduced_plants.experiment import run, run_building, run_pendulum
from toolbox.experiments.reduced_plants.report import report, write_report
from toolbox.experiments.reduced_plants.runs import (
    BUILDING_GRID,
    BUILDING_IMPULSE,
    BUILDING_LQR_ORDER,
    BUILDING_METHODS,
    BUILDING_ORDERS,
    BUILDING_WEIGHTS,
    DEMO_BUILDING_ORDERS,
    FALLEN_DEG,
    FAST_BUILDING_METHODS,
    IMPULSE,
    MASS_SCALE,
    METHODS,
    ORDER,
    PENDULUM_GRID,
    PREDICTORS,
    SERVO,
    SETPOINTS,
    SHAPING_TAU,
    PendulumLoop,
    Result,
    Run,
    Suppressor,
    building_check,
    building_impulse_linear,
    building_impulse_mujoco,
    building_plant,
    linear_response,
    mujoco_pendulum,
    pendulum_check,
    pendulum_loop,
    per_output_mse,
    reduce_all,
    shaped_reference,
    suppressor,
    sweep,
    vibration_metrics,
)
from toolbox.experiments.reduced_plants.tables import mse_table, poles_table

__all__ = ["BUILDING_GRID", "BUILDING_IMPULSE", "BUILDING_LQR_ORDER", "BUILDING_METHODS",
           "BUILDING_ORDERS", "BUILDING_WEIGHTS", "DEMO_BUILDING_ORDERS", "FALLEN_DEG",
           "FAST_BUILDING_METHODS", "IMPULSE", "MASS_SCALE", "METHODS", "ORDER", "PENDULUM_GRID",
           "PREDICTORS", "SERVO", "SETPOINTS", "SHAPING_TAU", "PendulumLoop", "Result", "Run",
           "Suppressor", "building_check", "building_impulse_linear", "building_impulse_mujoco",
           "building_plant", "linear_response", "mse_table", "mujoco_pendulum", "pendulum_check",
           "pendulum_loop", "per_output_mse", "poles_table", "reduce_all", "report", "run",
           "run_building", "run_pendulum", "shaped_reference", "suppressor", "sweep",
           "vibration_metrics", "write_report"]
