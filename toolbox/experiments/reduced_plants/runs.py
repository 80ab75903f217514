"""Reduced models of the MuJoCo plants, checked against LQR and the full models (paper I, Figs. 14-21).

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

:func:`run` does both and returns tables (Markdown), numbers and figure paths.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import control
import matplotlib.pyplot as plt
import mujoco
import numpy as np
import scipy.linalg as sla

from toolbox import lqr
from toolbox.models import building as building_twin
from toolbox.models import triple_pendulum as tp
from toolbox.mor import metrics, plots
from toolbox.mor.compare import Row, as_dicts, table
from toolbox.mor.hcpe import hcpe
from toolbox.mor.reduce import reduce_model
from toolbox.mor.refine import refined_model
from toolbox.mor.timedomain import impulse_response, step_ise, step_mse, step_response
from toolbox.progress import progress
from toolbox.sim.linearize import linearize
from toolbox.sim.loading import load_model

#: Step-response grid of the pendulum loop: 8 s (six time constants of the slowest
#: closed-loop pole, -1.30 +/- 0.97j) at 10 ms.
PENDULUM_GRID = np.linspace(0.0, 8.0, 801)
#: Reduced order of the pendulum (the seed's).
ORDER = 3
#: Rows of the pendulum comparison, as in ``toolbox.mor.compare.ROWS``.
METHODS = ("hcpe-pade", "hcpe-ga", "hcpe-ls", "hcpe-ls-refine", "euclid-pade", "bt", "spa",
           "hankel", "irka")
#: Cart set-points of Fig. 21, m (the rail is +/-12 m).
SETPOINTS = (4.0, 6.0, 10.0)
#: Force impulse on the cart, N s (0.5 N s is 100 N for one 5 ms MuJoCo step).
IMPULSE = 0.5
#: Factor on the three link masses for the robustness check (Fig. 17).
MASS_SCALE = 1.3
#: Reduced models whose predictions of the MuJoCo runs are tabulated and drawn (the seed's, and
#: the best HC-PE variant).
PREDICTORS = ("hcpe-pade", "hcpe-ls-refine")
#: Time constant of the shaped reference, s.
SHAPING_TAU = 0.7
#: Outer-loop servo weights (``toolbox.lqr.servo_controller``): integral action four times the
#: cart-position weight, unit weight on the inner loop's reference, observer noise 1e-2 m^2.
SERVO = {"q_output": 1.0, "q_integral": 4.0, "r_input": 1.0, "noise": 1e-2}
#: A link more than 90 degrees from the vertical (absolute angle) counts as fallen.
FALLEN_DEG = 90.0

#: Building: reduced orders, grid, the order of the vibration suppressor, impulse load (N s).
BUILDING_ORDERS = tuple(range(2, 13))
#: The building orders of ``toolbox demo`` (the whole 2..12 sweep is about 115 s of CPU, most of
#: it the Hankel-norm baseline at about 6.6 s an order; ``report`` runs all of them).
DEMO_BUILDING_ORDERS = (4, 6, 8)
BUILDING_GRID = np.linspace(0.0, 20.0, 2001)
BUILDING_LQR_ORDER = 6
BUILDING_IMPULSE = 2.0e5
#: Building LQR cost ``int v_x^2 / V^2 + u^2 / U^2 dt`` (Bryson's rule) with V = 0.3 m/s, about
#: the velocity the impulse gives floor 1, and U = the actuator bound, so that the full-state
#: design stays inside the bound; Kalman observer for force noise of 1e5 N and velocity noise
#: of 1e-4 m/s (intensities).
BUILDING_WEIGHTS = {"v_ref": 0.3, "force_noise": 1.0e5, "sensor_noise": 1.0e-4}
BUILDING_METHODS = ("hcpe-pade", "hcpe-ls", "hcpe-ls-refine", "euclid-pade", "bt", "spa",
                    "hankel", "irka")
#: The cheap ones, for ``fast`` (the LS hierarchy and the Hankel-norm approximation of the
#: 48-state model take several seconds each).
FAST_BUILDING_METHODS = ("hcpe-pade", "bt", "spa")


@dataclass
class Result:
    """What a pipeline produced: Markdown tables, JSON-ready numbers, figure paths, run time."""

    tables: dict[str, str] = field(default_factory=dict)
    numbers: dict[str, object] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)
    wall_s: float = 0.0


@dataclass
class PendulumLoop:
    """The linearised pendulum, its state feedback and the closed loop from the cart reference.

    Attributes
    ----------
    plant : control.StateSpace
        MJCF linearisation (8 states, force in, 4 outputs).
    gain, prefilter : np.ndarray, float
        ``K`` and ``N`` of ``u = -K x + N r``.
    loop : control.StateSpace
        ``r -> [x, theta1, theta2, theta3]``.
    design : toolbox.lqr.LQRDesign or None
        The LQR design, when ``K`` was designed for this plant.
    """

    plant: control.StateSpace
    gain: np.ndarray
    prefilter: float
    loop: control.StateSpace
    design: lqr.LQRDesign | None = None


@dataclass
class Run:
    """A MuJoCo closed-loop run: times, outputs ``(len(t), 4)`` (cart, joint angles), force."""

    t: np.ndarray
    y: np.ndarray
    u: np.ndarray

    @property
    def max_link_deg(self) -> float:
        """Largest absolute link angle from the vertical over the run, degrees."""
        return float(np.degrees(np.abs(np.cumsum(self.y[:, 1:4], axis=1)).max()))

    @property
    def upright(self) -> bool:
        """No link ever beyond :data:`FALLEN_DEG` and the run stayed finite."""
        return bool(np.all(np.isfinite(self.y)) and self.max_link_deg < FALLEN_DEG)


def _save(fig: plt.Figure, out_dir: str, name: str, res: Result) -> None:
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    res.figures.append(path)


def _matrices(sys: control.StateSpace) -> tuple[np.ndarray, ...]:
    return tuple(np.asarray(getattr(sys, k), float) for k in "ABCD")


def pendulum_loop(gain: np.ndarray | None = None, prefilter: float | None = None,
                  **params: float) -> PendulumLoop:
    """Linearise the MJCF triple pendulum and close ``u = -K x + N r``.

    With ``gain`` and ``prefilter`` omitted they are designed here (LQR with
    ``triple_pendulum.lqr_weights()``, pre-filter for unit DC gain on the cart); given, the
    plant with ``params`` (e.g. other masses) is closed with that controller.

    Examples
    --------
    >>> pl = pendulum_loop()
    >>> pl.loop.nstates, pl.loop.ninputs, pl.loop.output_labels
    (8, 1, ['x', 'theta1', 'theta2', 'theta3'])
    >>> round(float(np.asarray(control.dcgain(pl.loop)).ravel()[0]), 9)
    1.0
    """
    plant = linearize("triple_pendulum", **params)
    design = None
    if gain is None:
        design = lqr.design(plant, *tp.lqr_weights(tp.params(**params)))
        gain = design.gain
    gain = np.asarray(gain, float)
    n = lqr.prefilter(plant, gain, "x") if prefilter is None else float(prefilter)
    loop = lqr.reference_loop(plant, gain, "x", n=n)
    return PendulumLoop(plant=plant, gain=gain, prefilter=n, loop=loop, design=design)


def reduce_all(sys: control.StateSpace, order: int, methods: Sequence[str] = METHODS, *,
               t: np.ndarray, seed: int = 0, ga_maxiter: int = 100,
               hierarchies: dict | None = None,
               progress_bar: bool | None = None) -> dict[str, control.StateSpace]:
    """Reduce ``sys`` to ``order`` with each named method (``toolbox.mor.compare`` row names).

    The HC-PE hierarchies are built once per numerator and kept in ``hierarchies`` (pass the
    same dict to reuse them for other orders: they are built down to order 2); the GA
    numerator starts from the Pade hierarchy's denominator, as in ``reduce_model``.

    Examples
    --------
    >>> g = control.ss(control.tf([1, 3], [1, 6, 11, 6]))
    >>> sorted(reduce_all(g, 1, ["hcpe-pade", "bt"], t=np.linspace(0, 8, 401)))
    ['bt', 'hcpe-pade']
    """
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        raise ValueError(f"methods {unknown} unknown; choose from {METHODS}")
    hier = {} if hierarchies is None else hierarchies

    def hierarchy(method: str, numerator: str):
        if (method, numerator) not in hier:
            hier[method, numerator] = hcpe(sys, method=method, numerator=numerator, t=t,
                                           min_order=min(order, 2))
        return hier[method, numerator]

    out = {}
    for name in progress(methods, desc="reduce", unit="method", enabled=progress_bar):
        if name in ("bt", "spa", "hankel", "irka"):
            red = reduce_model(sys, order, method=name,
                               **({"seed": seed} if name == "irka" else {}))
        elif name == "euclid-pade":
            red = hierarchy("euclid", "pade").model(order)
        elif name == "hcpe-ga":
            red = hierarchy("hcpe", "pade").ga(order, seed=seed, maxiter=ga_maxiter)[0]
        elif name == "hcpe-pade":
            red = hierarchy("hcpe", "pade").model(order)
        elif name == "hcpe-ls":
            red = hierarchy("hcpe", "ls").model(order)
        else:
            red = refined_model(hierarchy("hcpe", "ls"), order)[0]
        out[name] = control.ss(*_matrices(red), inputs=list(sys.input_labels),
                               outputs=list(sys.output_labels), name=name)
    return out


def sweep(sys: control.StateSpace, orders: Sequence[int], methods: Sequence[str], *,
          t: np.ndarray, seed: int = 0, progress_bar: bool | None = None
          ) -> tuple[list[Row], dict[int, dict[str, control.StateSpace]]]:
    """Every method at every order: ``toolbox.mor.compare`` rows and the models themselves.

    Unlike ``compare`` it keeps the models (for the controllers and figures); ``wall_s`` is the
    time of the order's reduction given the shared hierarchies.

    Examples
    --------
    >>> g = control.ss(control.tf([1], [1, 10, 35, 50, 24]))
    >>> rows, models = sweep(g, [1, 2], ["bt"], t=np.linspace(0, 8, 401))
    >>> [(r.method, r.order) for r in rows], sorted(models)
    ([('bt', 1), ('bt', 2)], [1, 2])
    """
    hsv = metrics.hankel_singular_values(sys)
    hier: dict = {}
    rows, models = [], {}
    for order in progress(list(orders), desc="orders", unit="order", enabled=progress_bar):
        models[order] = {}
        for name in methods:
            t0 = time.perf_counter()
            red = reduce_all(sys, order, [name], t=t, seed=seed, hierarchies=hier,
                             progress_bar=False)[name]
            wall = time.perf_counter() - t0
            models[order][name] = red
            rows.append(Row(method=name, order=order, step_mse=step_mse(sys, red, t),
                            step_ise=step_ise(sys, red, t), h2=metrics.h2_error(sys, red),
                            hinf=metrics.hinf_error(sys, red),
                            sigma_next=float(hsv[order]) if order < hsv.size else 0.0,
                            stable=metrics.is_stable(red), wall_s=wall))
    return rows, models


def per_output_mse(full: control.StateSpace, models: dict[str, control.StateSpace],
                   t: np.ndarray, *, kind: str = "step") -> dict[str, np.ndarray]:
    """Mean squared error per output of each model's step (or impulse) response.

    Examples
    --------
    >>> g = control.ss([[-1.0]], [[1.0]], [[1.0], [2.0]], [[0.0], [0.0]])
    >>> per_output_mse(g, {"same": g}, np.linspace(0, 5, 51))["same"].tolist()
    [0.0, 0.0]
    """
    def resp(sys):
        a, b, c, d = _matrices(sys)
        return step_response(a, b, c, d, t) if kind == "step" else impulse_response(a, b, c, t)

    y0 = resp(full)[:, :, 0]
    return {k: np.mean((resp(m)[:, :, 0] - y0) ** 2, axis=0) for k, m in models.items()}


def mse_table(values: dict[str, np.ndarray], outputs: Sequence[str],
              reference: np.ndarray | None = None) -> str:
    """Markdown table of per-output MSEs (rows: methods; columns: ``outputs``).

    Parameters
    ----------
    values : ``{method: (q,) MSE per output}``, e.g. from :func:`per_output_mse`.
    outputs : the ``q`` output names.
    reference : the mean square of the full model's response per output, shown as a first row.

    Examples
    --------
    >>> print(mse_table({"bt": np.array([1e-3, 2e-4])}, ["x", "theta"]))
    | method | x | theta |
    |---|---|---|
    | bt | 1.000e-03 | 2.000e-04 |
    """
    head = "| method | " + " | ".join(outputs) + " |"
    lines = [head, "|---|" + "---|" * len(outputs)]
    if reference is not None:
        lines.append("| (mean square of the full response) | "
                     + " | ".join(f"{v:.3e}" for v in reference) + " |")
    lines += [f"| {k} | " + " | ".join(f"{x:.3e}" for x in v) + " |" for k, v in values.items()]
    return "\n".join(lines)


def poles_table(open_poles: np.ndarray, closed_poles: np.ndarray) -> str:
    """Markdown table of the open- and closed-loop poles side by side, each sorted.

    Examples
    --------
    >>> print(poles_table(np.array([1.0, -2.0]), np.array([-1.0 + 1j, -1.0 - 1j])))
    | # | open loop | closed loop (LQR) |
    |---|---|---|
    | 1 | -2.0000 | -1.0000 - 1.0000j |
    | 2 | 1.0000 | -1.0000 + 1.0000j |
    """
    o, c = np.sort_complex(open_poles), np.sort_complex(closed_poles)
    lines = ["| # | open loop | closed loop (LQR) |", "|---|---|---|"]
    fmt = lambda p: f"{p.real:.4f}" + (f" {'+' if p.imag > 0 else '-'} {abs(p.imag):.4f}j"
                                       if abs(p.imag) > 1e-9 else "")
    lines += [f"| {i + 1} | {fmt(a)} | {fmt(b)} |" for i, (a, b) in enumerate(zip(o, c))]
    return "\n".join(lines)


def shaped_reference(t: np.ndarray, setpoint: float, tau: float = SHAPING_TAU) -> np.ndarray:
    """``s (1 - (1 + t/tau) exp(-t/tau))``: a unit step through ``1 / (tau s + 1)^2``.

    Examples
    --------
    >>> float(shaped_reference(np.array([0.0]), 4.0)[0])
    0.0
    """
    return setpoint * (1.0 - (1.0 + t / tau) * np.exp(-t / tau))


def _shaping_filter(tau: float) -> control.StateSpace:
    return control.ss(control.tf([1.0], [tau * tau, 2 * tau, 1.0]))


def linear_response(sys: control.StateSpace, t: np.ndarray, setpoint: float,
                    shaped: bool = False) -> np.ndarray:
    """Outputs ``(len(t), p)`` of ``sys`` for a step of ``setpoint`` (or the shaped reference),
    exact on the uniform grid ``t``.

    Examples
    --------
    >>> g = control.ss([[-1.0]], [[1.0]], [[1.0]], 0)
    >>> round(float(linear_response(g, np.linspace(0, 50, 501), 2.0)[-1, 0]), 6)
    2.0
    """
    if shaped:
        sys = control.series(_shaping_filter(SHAPING_TAU), sys)
    return setpoint * step_response(*_matrices(sys), t)[:, :, 0]


def mujoco_pendulum(gain: np.ndarray, prefilter: float, *, setpoint: float = 0.0,
                    seconds: float = 10.0, shaped: bool = False, impulse: float = 0.0,
                    servo: control.StateSpace | None = None, **params: float) -> Run:
    """Run the MJCF triple pendulum under ``u = -K x + N r`` (zero-order hold at MuJoCo's step).

    ``r`` is ``setpoint`` (a step, or the shaped reference), or, with ``servo`` (from
    ``toolbox.lqr.servo_controller``), the servo's command for the set-point, the servo
    discretised by zero-order hold and fed the measured cart position. ``impulse`` (N s) is
    applied to the cart as a generalised force during the first step. ``params`` change the
    plant (e.g. masses). A run stops early once a link is beyond :data:`FALLEN_DEG`.

    Examples
    --------
    >>> pl = pendulum_loop()
    >>> run = mujoco_pendulum(pl.gain, pl.prefilter, setpoint=1.0, seconds=6.0)
    >>> run.upright, abs(float(run.y[-1, 0]) - 1.0) < 1e-3
    (True, True)
    """
    model = load_model("triple_pendulum", **params)
    data = mujoco.MjData(model)
    h = float(model.opt.timestep)
    steps = round(seconds / h)
    t = np.arange(steps + 1) * h
    ref = shaped_reference(t, setpoint) if shaped else np.full(t.size, setpoint)
    if servo is not None:
        sd = control.c2d(servo, h, method="zoh")
        ad, bd, cd = (np.asarray(m, float) for m in (sd.A, sd.B, sd.C))
        xc = np.zeros(ad.shape[0])
    k_q, k_v = np.asarray(gain, float)[0, :model.nq], np.asarray(gain, float)[0, model.nq:]
    fallen = np.radians(FALLEN_DEG)
    y = np.full((steps + 1, model.nq), np.nan)
    u = np.zeros(steps)
    y[0] = data.qpos
    for k in range(steps):
        if servo is not None:
            r = float(cd[0] @ xc)
            xc = ad @ xc + bd[:, 0] * setpoint + bd[:, 1] * data.qpos[0]
        else:
            r = ref[k]
        u[k] = prefilter * r - k_q @ data.qpos - k_v @ data.qvel
        data.ctrl[0] = u[k]
        data.qfrc_applied[0] = impulse / h if k == 0 else 0.0
        mujoco.mj_step(model, data)
        y[k + 1] = data.qpos
        if k % 20 == 0 and not np.all(np.abs(np.cumsum(data.qpos[1:4])) < fallen):
            return Run(t=t[:k + 2], y=y[:k + 2], u=u[:k + 1])  # fallen: stop here
    return Run(t=t, y=y, u=u)


def _outputs_figure(curves: dict[str, tuple[np.ndarray, np.ndarray]], names: Sequence[str],
                    title: str) -> plt.Figure:
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.3 * len(names) + 0.6), sharex=True)
    styles = ["-", "--", "-.", ":"] * 4
    for i, ax in enumerate(np.atleast_1d(axes)):
        for (label, (t, y)), ls in zip(curves.items(), styles):
            ax.plot(t, y[:, i], ls, lw=2.5 if ls == "-" else 1.4, label=label)
        ax.set_ylabel(names[i])
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=7, ncol=2)
    np.atleast_1d(axes)[0].set_title(title)
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return fig


def _metrics_dict(m: lqr.StepMetrics) -> dict[str, float]:
    return {"rise_time": m.rise_time, "overshoot": m.overshoot, "settling_time": m.settling_time,
            "undershoot": m.undershoot, "final_error": m.final_error}


def pendulum_check(order: int = ORDER, controller_model: str = "hcpe-pade", *,
                   methods: Sequence[str] = METHODS, fast: bool = False, seed: int = 0,
                   progress_bar: bool | None = None) -> dict[str, object]:
    """The numbers of ``toolbox lqr-check triple_pendulum``: poles, per-output step MSE of every
    method, MuJoCo tracking errors, and the servo designed on ``controller_model`` checked on
    the full linear loop and in MuJoCo.

    Examples
    --------
    >>> out = pendulum_check(3, "bt", methods=["bt"], fast=True)  # doctest: +SKIP
    """
    if controller_model not in methods:
        methods = [*methods, controller_model]
    pl = pendulum_loop()
    t = PENDULUM_GRID
    models = reduce_all(pl.loop, order, methods, t=t, seed=seed,
                        ga_maxiter=20 if fast else 100, progress_bar=progress_bar)
    mse = per_output_mse(pl.loop, models, t)
    seconds = 8.0 if fast else 12.0
    tracking = {}
    for s in SETPOINTS:
        run = mujoco_pendulum(pl.gain, pl.prefilter, setpoint=s, seconds=seconds)
        tracking[str(s)] = {"final_error": float(abs(run.y[-1, 0] - s)) if run.upright
                            else float("nan"), "upright": run.upright,
                            "max_link_deg": run.max_link_deg}
    servo = lqr.servo_controller(models[controller_model], "x", **SERVO)
    full = lqr.close_servo(pl.loop, servo)
    mj = {}
    for s in SETPOINTS:
        run = mujoco_pendulum(pl.gain, pl.prefilter, setpoint=s, seconds=seconds + 3,
                              servo=servo)
        mj[str(s)] = {"upright": run.upright, "final_error": float(abs(run.y[-1, 0] - s))
                      if run.upright else float("nan"), "max_link_deg": run.max_link_deg}
    return {"plant": "triple_pendulum", "order": order, "controller_model": controller_model,
            "open_loop_poles": pl.plant.poles(), "closed_loop_poles": pl.design.poles,
            "lqr_gain": pl.gain, "prefilter": pl.prefilter,
            "outputs": list(pl.loop.output_labels),
            "step_mse_per_output": {k: v for k, v in mse.items()},
            "mujoco_tracking": tracking,
            "servo_stabilises_full_linear": lqr.is_stable(full),
            "servo_full_linear_max_real_pole": float(full.poles().real.max()),
            "servo_mujoco": mj,
            "servo_keeps_mujoco_upright": all(v["upright"] for v in mj.values())}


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


def building_plant() -> control.StateSpace:
    """The MJCF building linearised, its input scaled to units of the actuator bound.

    Examples
    --------
    >>> g = building_plant()
    >>> g.nstates, g.input_labels
    (48, ['force'])
    """
    g = linearize("building")
    u = building_twin.DEFAULT.force_max
    return control.ss(g.A, g.B * u, g.C, g.D * u, inputs=list(g.input_labels),
                      outputs=list(g.output_labels), states=list(g.state_labels),
                      name="building")


@dataclass
class Suppressor:
    """A vibration suppressor in units of the actuator bound: ``u = C x_c`` with
    ``x_c' = A x_c + B v_x`` (output feedback), or ``u = C x`` (``full_state``)."""

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    full_state: bool = False


def suppressor(model: control.StateSpace, name: str, *, observer: bool = True) -> Suppressor:
    """LQR vibration suppressor designed on ``model`` with :data:`BUILDING_WEIGHTS`.

    The cost is ``int (v_x / V)^2 + u^2 dt`` (``u`` in units of the actuator bound). With
    ``observer`` the state is estimated by a steady-state Kalman filter of ``model`` from the
    measured velocity (a reduced model's state is not measurable); without, it is full state
    feedback ``u = -K x``.

    Examples
    --------
    >>> s = suppressor(control.ss([[-1.0]], [[1.0]], [[1.0]], 0), "toy")
    >>> s.A.shape
    (1, 1)
    """
    a, b, c, d = _matrices(model)
    w = BUILDING_WEIGHTS
    gain = lqr.design(model, c.T @ c / w["v_ref"] ** 2, [[1.0]]).gain
    if not observer:
        return Suppressor(name, np.zeros((0, 0)), np.zeros((0, 1)), -gain, full_state=True)
    noise = (w["force_noise"] / building_twin.DEFAULT.force_max) ** 2
    obs = np.asarray(control.lqe(a, b, c, [[noise]], [[w["sensor_noise"] ** 2]])[0])
    # x_hat' = A x_hat + B u + L (y - C x_hat - D u), u = -K x_hat
    bd = b - obs @ d
    return Suppressor(name, a - obs @ c - bd @ gain, obs, -gain)


def _building_closed(plant: control.StateSpace, s: Suppressor) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop ``A`` and the map from the state to ``u``, states ``[plant, controller]``."""
    a, b, c, d = _matrices(plant)
    if s.full_state:
        return a + b @ s.C, s.C
    a_cl = np.block([[a, b @ s.C], [s.B @ c, s.A + s.B @ d @ s.C]])
    return a_cl, np.hstack([np.zeros((1, a.shape[0])), s.C])


def building_impulse_linear(plant: control.StateSpace, s: Suppressor | None, t: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity ``v_x``, force (N) and floor-1 drift under :data:`BUILDING_IMPULSE` on the
    actuated floor (the velocity jump ``B J``), full linear model, exact on the uniform ``t``.

    Examples
    --------
    >>> t = np.linspace(0, 1, 101)
    >>> v, u, drift = building_impulse_linear(building_plant(), None, t)
    >>> float(u.max()), v.shape
    (0.0, (101,))
    """
    a, b, c, d = _matrices(plant)
    u_max = building_twin.DEFAULT.force_max
    a_cl, k_u = (a, np.zeros((1, a.shape[0]))) if s is None else _building_closed(plant, s)
    n = a.shape[0]
    x0 = np.zeros(a_cl.shape[0])
    x0[:n] = b[:, 0] / u_max * BUILDING_IMPULSE
    phi = sla.expm(a_cl * (t[1] - t[0]))
    xs = np.empty((t.size, x0.size))
    xs[0] = x0
    for k in range(1, t.size):
        xs[k] = phi @ xs[k - 1]
    u = xs @ k_u[0]
    return xs[:, :n] @ c[0] + d[0, 0] * u, u * u_max, xs[:, 0]


def building_impulse_mujoco(s: Suppressor | None, seconds: float
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Times, ``v_x``, applied force (N, after MuJoCo's clamping to the actuator range) and
    floor-1 drift of the MuJoCo building under the impulse load (a generalised force at floor
    1 for one step) with the suppressor discretised by zero-order hold at MuJoCo's step.

    ``v_x`` is read through the linearised sensor row (``C x``): ``sensordata`` after
    ``mj_step`` belongs to the state before the step.

    Examples
    --------
    >>> t, v, u, drift = building_impulse_mujoco(None, 0.1)
    >>> t.size == v.size == 101
    True
    """
    model = load_model("building")
    data = mujoco.MjData(model)
    h = float(model.opt.timestep)
    u_max = building_twin.DEFAULT.force_max
    steps = round(seconds / h)
    if s is not None and not s.full_state:
        sd = control.c2d(control.ss(s.A, s.B, s.C, 0), h, method="zoh")
        ad, bd, cd = (np.asarray(m, float) for m in (sd.A, sd.B, sd.C))
        xc = np.zeros(ad.shape[0])
    c_v = building_plant().C[0]
    nq = model.nq
    v, u, drift = np.zeros(steps + 1), np.zeros(steps + 1), np.zeros(steps + 1)
    for k in range(steps + 1):
        v[k] = c_v[:nq] @ data.qpos + c_v[nq:] @ data.qvel
        drift[k] = data.qpos[0]
        if s is None:
            cmd = 0.0
        elif s.full_state:
            cmd = s.C[0, :nq] @ data.qpos + s.C[0, nq:] @ data.qvel
        else:
            cmd = cd[0] @ xc
            xc = ad @ xc + bd[:, 0] * v[k]
        if k == steps:
            break
        data.ctrl[0] = cmd * u_max
        data.qfrc_applied[0] = BUILDING_IMPULSE / h if k == 0 else 0.0
        mujoco.mj_step(model, data)
        u[k] = data.actuator_force[0]
    return np.arange(steps + 1) * h, v, u, drift


def vibration_metrics(t: np.ndarray, v: np.ndarray, u: np.ndarray,
                      drift: np.ndarray) -> dict[str, float]:
    """Peak drift, RMS velocity, 5 % settling of ``|v_x|``, peak force and ``int u^2 dt``.

    ``settling_5pct`` is the last time ``|v_x|`` exceeds 5 % of its peak (``nan`` if that is
    the end of the run: not settled).

    Examples
    --------
    >>> t = np.linspace(0, 10, 1001)
    >>> m = vibration_metrics(t, np.exp(-t), 0 * t, 0 * t)
    >>> round(m["settling_5pct"], 2)
    2.99
    """
    peak = float(np.abs(v).max())
    above = np.flatnonzero(np.abs(v) > 0.05 * peak)
    settle = float(t[above[-1]]) if above.size and above[-1] < t.size - 1 else float("nan")
    return {"peak_drift": float(np.abs(drift).max()),
            "rms_velocity": float(np.sqrt(np.mean(v * v))), "settling_5pct": settle,
            "peak_force": float(np.abs(u).max()), "effort": float(np.trapezoid(u * u, t))}


def _suppressor_entry(g: control.StateSpace, s: Suppressor | None, seconds: float,
                      mujoco_run: bool = True) -> tuple[dict, tuple | None]:
    stable = True if s is None else lqr.is_stable(_building_closed(g, s)[0])
    tt = np.arange(round(seconds / 1e-3) + 1) * 1e-3
    entry: dict[str, object] = {"stable_full_linear": stable,
                                "full_linear": vibration_metrics(
                                    tt, *building_impulse_linear(g, s, tt))}
    run = None
    if mujoco_run:
        run = building_impulse_mujoco(s, seconds)
        entry["mujoco"] = vibration_metrics(*run)
        entry["mujoco_decays"] = bool(np.isfinite(entry["mujoco"]["settling_5pct"]))
    return entry, run


def building_check(order: int = BUILDING_LQR_ORDER, controller_model: str = "hcpe-pade", *,
                   methods: Sequence[str] = BUILDING_METHODS, fast: bool = False, seed: int = 0,
                   progress_bar: bool | None = None) -> dict[str, object]:
    """The numbers of ``toolbox lqr-check building``: poles, step MSE of every method at
    ``order``, and the suppressor designed on ``controller_model`` against the full-model LQR.

    ``fast`` keeps :data:`FAST_BUILDING_METHODS` (and ``controller_model``) and 5 s runs.

    Examples
    --------
    >>> out = building_check(6, "bt", methods=["bt"], fast=True)  # doctest: +SKIP
    """
    if fast:
        methods = [m for m in methods if m in FAST_BUILDING_METHODS]
    if controller_model not in methods:
        methods = [*methods, controller_model]
    g = building_plant()
    models = reduce_all(g, order, methods, t=BUILDING_GRID, seed=seed,
                        ga_maxiter=20 if fast else 100, progress_bar=progress_bar)
    full = suppressor(g, "full LQR", observer=False)
    red = suppressor(models[controller_model], controller_model)
    seconds = 5.0 if fast else 20.0
    impulse = {"open loop": _suppressor_entry(g, None, seconds)[0],
               "full LQR": _suppressor_entry(g, full, seconds)[0],
               controller_model: _suppressor_entry(g, red, seconds)[0]}
    a_red = _building_closed(g, red)[0]
    return {"plant": "building", "order": order, "controller_model": controller_model,
            "open_loop_poles": g.poles(),
            "closed_loop_poles": np.linalg.eigvals(_building_closed(g, full)[0]),
            "outputs": list(g.output_labels),
            "step_mse_per_output": per_output_mse(g, models, BUILDING_GRID),
            "impulse": impulse,
            "reduced_lqr_stabilises_full_linear": lqr.is_stable(a_red),
            "reduced_lqr_full_linear_max_real_pole": float(np.linalg.eigvals(a_red).real.max()),
            "reduced_lqr_mujoco_decays": impulse[controller_model]["mujoco_decays"]}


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


_SECTIONS = (
    ("Triple pendulum: poles (Table 2)", "pendulum_poles"),
    ("Triple pendulum: 3rd-order reductions of the closed loop", "pendulum_reduced"),
    ("Triple pendulum: step MSE per output (Figs. 15, 16)", "pendulum_step_mse"),
    (f"Triple pendulum: impulse {IMPULSE} N s on the cart, MSE per output (Figs. 19, 20)",
     "pendulum_impulse_mse"),
    ((f"Triple pendulum: link masses x{MASS_SCALE}, same controller, old reduced models "
     "(Fig. 17)"), "pendulum_mass_change_mse"),
    ("Triple pendulum: MuJoCo to the set-points under the LQR (Fig. 21)",
     "pendulum_mujoco_tracking"),
    ("Triple pendulum: outer-loop servo designed on each 3rd-order model",
     "pendulum_servo_verdict"),
    (("Triple pendulum: servo step metrics, reduced vs full linear vs MuJoCo "
     "(normalised by the set-point)"), "pendulum_servo_step_metrics"),
    ("MJCF building: step MSE (input in units of the 2 MN actuator bound)",
     "building_sweep_step_mse"),
    ("MJCF building: H-infinity error", "building_sweep_hinf"),
    ("MJCF building: stable", "building_sweep_stable"),
    (f"MJCF building: LQR vibration suppressors, impulse {BUILDING_IMPULSE:.0e} N s on floor 1",
     "building_lqr"),
)


def write_report(res: Result, path: str, *, command: str) -> None:
    """Write the tables and figures of :func:`run` as Markdown to ``path``.

    Examples
    --------
    >>> import tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "r.md")
    >>> write_report(Result(tables={"pendulum_poles": "| a |"}), p, command="x")
    >>> "| a |" in open(p).read()
    True
    """
    here = os.path.dirname(os.path.abspath(path))
    lines = ["# Reduced models of the MuJoCo plants, checked against LQR and the full models", "",
             (f"Made by `{command}` in {res.wall_s:.1f} s. Definitions, weights and choices: "
             "the docstring of `toolbox/experiments/reduced_plants.py`."), ""]
    for title, key in _SECTIONS:
        if key in res.tables:
            lines += [f"## {title}", "", res.tables[key], ""]
    lines += ["## Figures", ""]
    lines += [f"- ![{os.path.basename(f)}]({os.path.relpath(f, here)})" for f in res.figures]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def report(out: str = "reports", *, fast: bool = False, seed: int = 0,
           progress_bar: bool | None = None) -> Result:
    """Run :func:`run` with figures under ``out/figures`` and write ``out/reduced_plants.md``.

    Examples
    --------
    >>> res = report("reports")  # doctest: +SKIP
    """
    res = run(os.path.join(out, "figures"), fast=fast, seed=seed, progress_bar=progress_bar)
    write_report(res, os.path.join(out, "reduced_plants.md"),
                 command=f'python -c "from toolbox.experiments import reduced_plants as rp; '
                         f'rp.report({out!r}{", fast=True" if fast else ""})"')
    return res
