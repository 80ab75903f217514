"""The computations of the reduced-plants experiments: settings, loops, reductions, simulations.

The closed loops of the triple pendulum and of the building, their reductions with every
method, linear and MuJoCo responses, and the checks that :mod:`.experiment` assembles into
tables and figures. Settings (grids, orders, set-points, weights) are the module constants.

Examples
--------
>>> pendulum_loop().loop.nstates
8
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import control
import mujoco
import numpy as np
import scipy.linalg as sla

from toolbox import lqr
from toolbox.models import building as building_twin
from toolbox.models import triple_pendulum as tp
from toolbox.mor import metrics
from toolbox.mor.compare import Row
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
