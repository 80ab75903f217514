"""Linearise a MuJoCo model to a ``control.StateSpace`` by finite differences of its dynamics.

State ``x = [dq, qvel, act]``: ``dq`` is the position in MuJoCo's tangent space (one entry per
degree of freedom, named after its joint; ``qpos`` for hinge and slide joints), then the velocities
(``<joint>_dot``), then actuator activations. Inputs are the actuators (``ctrl``, so actuator gear
is inside ``B``), outputs the model's sensors (a 3-vector sensor ``s`` gives ``s_x, s_y, s_z``).

The continuous linearisation differentiates ``x_dot = [qvel, qacc, act_dot]`` from ``mj_forward``
by central differences, so it holds whatever the integrator (RK4 included). The discrete one uses
``mujoco.mjd_transitionFD``, or central differences of ``mj_step`` for RK4, which that refuses.

While differentiating, three MuJoCo features are switched off, each for a stated reason:
warm-starting (so every evaluation solves the constraints from scratch and the differences are
deterministic), joint friction loss (Coulomb friction has no derivative at rest; the analytic twins
linearise ``sgn`` to zero too) and control clamping (a point at a force bound is differentiated as
the unclamped actuator; points outside the bound are refused).
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable, Sequence

import control
import mujoco
import numpy as np

from toolbox.sim.loading import check_physical, load_model

_NOT_SMOOTH = {mujoco.mjtSensor.mjSENS_RANGEFINDER, mujoco.mjtSensor.mjSENS_TOUCH}
_DISABLED = (mujoco.mjtDisableBit.mjDSBL_WARMSTART | mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
             | mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)


def state_names(model: mujoco.MjModel) -> list[str]:
    """Names of the linearisation states: each dof's joint name, then ``_dot``, then activations.

    Examples
    --------
    >>> state_names(load_model("cartpole"))
    ['x', 'theta', 'x_dot', 'theta_dot']
    """
    dof = []
    for j in range(model.njnt):
        name = model.joint(j).name or f"joint{j}"
        width = {0: 6, 1: 3}.get(int(model.jnt_type[j]), 1)
        dof += [name] if width == 1 else [f"{name}_{k}" for k in range(width)]
    acts = [f"{model.actuator(a).name or a}_act" for a in range(model.nu)
            if model.actuator_actadr[a] >= 0]
    return dof + [f"{n}_dot" for n in dof] + acts


def input_names(model: mujoco.MjModel) -> list[str]:
    """Names of the actuators (``actuator<i>`` for unnamed ones).

    Examples
    --------
    >>> input_names(load_model("cartpole"))
    ['force']
    """
    return [model.actuator(a).name or f"actuator{a}" for a in range(model.nu)]


def sensor_names(model: mujoco.MjModel) -> list[str]:
    """One name per entry of ``sensordata``: the sensor name, suffixed for vector sensors.

    Examples
    --------
    >>> sensor_names(load_model("cartpole"))
    ['x', 'theta']
    """
    out = []
    for s in range(model.nsensor):
        name, dim = model.sensor(s).name or f"sensor{s}", int(model.sensor_dim[s])
        suffix = {1: [""], 3: ["_x", "_y", "_z"], 4: ["_w", "_x", "_y", "_z"]}.get(
            dim, [f"_{k}" for k in range(dim)])
        out += [name + k for k in suffix]
    return out


def default_outputs(model: mujoco.MjModel) -> list[str]:
    """The outputs used when none are asked for.

    The model's custom text ``outputs`` (space-separated names) when it has one, otherwise every
    smooth sensor (rangefinders and touch sensors excluded), otherwise the whole state.

    Examples
    --------
    >>> default_outputs(load_model("building"))
    ['v_x']
    """
    t = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, "outputs")
    if t >= 0:
        start = model.text_adr[t]
        return bytes(model.text_data[start:start + model.text_size[t] - 1]).decode().split()
    names = sensor_names(model)
    smooth = [names[i] for s in range(model.nsensor) if model.sensor_type[s] not in _NOT_SMOOTH
              for i in range(model.sensor_adr[s], model.sensor_adr[s] + model.sensor_dim[s])]
    return smooth or state_names(model)


def _vector(name: str, value: Sequence[float] | None, default: np.ndarray) -> np.ndarray:
    if value is None:
        return default.copy()
    arr = np.asarray(value, dtype=float).ravel()
    if arr.shape != default.shape:
        raise ValueError(f"{name} has {arr.size} entries; the model needs {default.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}={arr.tolist()} is not finite; a linearisation point must be")
    return arr


def _check_limits(model: mujoco.MjModel, qpos: np.ndarray, ctrl: np.ndarray) -> None:
    for j in range(model.njnt):
        if model.jnt_limited[j] and model.jnt_type[j] in (2, 3):
            lo, hi = model.jnt_range[j]
            value = qpos[model.jnt_qposadr[j]]
            if not lo <= value <= hi:
                raise ValueError(f"qpos of joint {model.joint(j).name!r} = {value:g} is outside "
                                 f"its range [{lo:g}, {hi:g}]")
    for a in range(model.nu):
        if model.actuator_ctrllimited[a]:
            lo, hi = model.actuator_ctrlrange[a]
            if not lo <= ctrl[a] <= hi:
                raise ValueError(f"ctrl of actuator {input_names(model)[a]!r} = {ctrl[a]:g} is "
                                 f"outside its range [{lo:g}, {hi:g}]")


def _output_rows(model: mujoco.MjModel, outputs: Sequence[str] | None) -> tuple[list[str], list]:
    wanted = default_outputs(model) if outputs is None else list(outputs)
    sensors, states = sensor_names(model), state_names(model)
    rows = []
    for name in wanted:
        if name in sensors:
            rows.append(("sensor", sensors.index(name)))
        elif name in states:
            rows.append(("state", states.index(name)))
        else:
            raise ValueError(f"outputs entry {name!r} is neither a sensor nor a state; allowed: "
                             f"{', '.join(dict.fromkeys(sensors + states))}")
    return wanted, rows


def _central(fun: Callable[[np.ndarray], np.ndarray], n: int, eps: float) -> np.ndarray:
    cols = []
    for i in range(n):
        step = np.zeros(n)
        step[i] = eps
        cols.append((fun(step) - fun(-step)) / (2 * eps))
    return np.array(cols).T


class _Point:
    """A model with its linearisation point; evaluates derivative, step and sensors nearby."""

    def __init__(self, model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray,
                 act: np.ndarray, ctrl: np.ndarray) -> None:
        self.model, self.data = model, mujoco.MjData(model)
        self.qpos, self.qvel, self.act, self.ctrl = qpos, qvel, act, ctrl
        self.nv, self.na, self.nu = model.nv, model.na, model.nu

    def set(self, dz: np.ndarray) -> None:
        nv, na = self.nv, self.na
        qpos = self.qpos.copy()
        mujoco.mj_integratePos(self.model, qpos, dz[:nv], 1.0)
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[:], d.qvel[:] = qpos, self.qvel + dz[nv:2 * nv]
        d.act[:] = self.act + dz[2 * nv:2 * nv + na]
        d.ctrl[:] = self.ctrl + dz[2 * nv + na:]

    def derivative(self, dz: np.ndarray) -> np.ndarray:
        self.set(dz)
        mujoco.mj_forward(self.model, self.data)
        d = self.data
        return np.concatenate([d.qvel, d.qacc, d.act_dot, d.sensordata])

    def step(self, dz: np.ndarray) -> np.ndarray:
        self.set(dz)
        mujoco.mj_step(self.model, self.data)
        dq = np.zeros(self.nv)
        mujoco.mj_differentiatePos(self.model, dq, 1.0, self.qpos, self.data.qpos)
        return np.concatenate([dq, self.data.qvel, self.data.act])


def _prepare(plant: str | os.PathLike | mujoco.MjModel, qpos, qvel, ctrl, params,
             dt: float | None = None) -> _Point:
    if isinstance(plant, mujoco.MjModel):
        if params:
            raise TypeError(f"parameters {sorted(params)} need a plant name, not an MjModel")
        model = plant
        check_physical(model, _name(plant))
    else:
        model = load_model(plant, **params)
    qpos = _vector("qpos", qpos, model.qpos0)
    qvel = _vector("qvel", qvel, np.zeros(model.nv))
    ctrl = _vector("ctrl", ctrl, np.zeros(model.nu))
    _check_limits(model, qpos, ctrl)
    model = _copy_with_flags(model)
    if dt is not None:
        ok = isinstance(dt, (int, float)) and not isinstance(dt, bool) and math.isfinite(dt)
        if not (ok and dt > 0):
            raise ValueError(f"dt={dt!r} is not allowed; allowed: a finite number > 0 (s)")
        model.opt.timestep = float(dt)
    return _Point(model, qpos, qvel, np.zeros(model.na), ctrl)


def _copy_with_flags(model: mujoco.MjModel) -> mujoco.MjModel:
    clone = copy.deepcopy(model)
    clone.opt.disableflags = int(clone.opt.disableflags) | int(_DISABLED)
    return clone


def _assemble(point: _Point, jac_x: np.ndarray, jac_u: np.ndarray, sens_x: np.ndarray,
              sens_u: np.ndarray, outputs: Sequence[str] | None, dt: float | None,
              name: str) -> control.StateSpace:
    model = point.model
    labels, rows = _output_rows(model, outputs)
    nx = jac_x.shape[0]
    c = np.zeros((len(rows), nx))
    d = np.zeros((len(rows), point.nu))
    for r, (kind, i) in enumerate(rows):
        if kind == "sensor":
            c[r], d[r] = sens_x[i], sens_u[i]
        else:
            c[r, i] = 1.0
    sys = control.ss(jac_x, jac_u, c, d, dt if dt is not None else 0,
                     states=state_names(model), inputs=input_names(model), outputs=labels,
                     name=name)
    if not (np.all(np.isfinite(sys.A)) and np.all(np.isfinite(sys.B))):
        raise ValueError(f"the linearisation of {name!r} is not finite at this point")
    return sys


def _name(plant: str | os.PathLike | mujoco.MjModel) -> str:
    if isinstance(plant, mujoco.MjModel):
        return "mujoco"
    return os.path.splitext(os.path.basename(os.fspath(plant)))[0]


def linearize(plant: str | os.PathLike | mujoco.MjModel, *, qpos: Sequence[float] | None = None,
              qvel: Sequence[float] | None = None, ctrl: Sequence[float] | None = None,
              outputs: Sequence[str] | None = None, eps: float = 1e-6,
              **params: float) -> control.StateSpace:
    """Continuous-time linearisation of a MuJoCo model at ``(qpos, qvel, ctrl)``.

    Parameters
    ----------
    plant : a known plant name (``toolbox.sim.known_plants()``), an MJCF file path, or an
        ``mujoco.MjModel``.
    qpos, qvel, ctrl : the point; default ``qpos0``, zero velocity, zero control. Non-finite
        values and values outside joint or control ranges raise ``ValueError``.
    outputs : sensor or state names; default :func:`default_outputs`.
    eps : central-difference step.
    **params : the plant's parameters, as in its analytic twin ``toolbox.models.<plant>``.

    Returns
    -------
    control.StateSpace
        Continuous time, states from :func:`state_names`, inputs the actuators.

    Examples
    --------
    >>> import toolbox
    >>> sys = toolbox.linearize("cartpole")
    >>> sys.state_labels, sys.output_labels
    (['x', 'theta', 'x_dot', 'theta_dot'], ['x', 'theta'])
    >>> round(float(max(sys.poles().real)), 3)
    3.972
    """
    if "dt" in params:
        raise ValueError(f"dt={params['dt']!r} does not apply to the continuous linearisation; "
                         "allowed: linearize_discrete(..., dt=...) (toolbox linearize --discrete)")
    point = _prepare(plant, qpos, qvel, ctrl, params)
    nx = 2 * point.nv + point.na
    full = _central(point.derivative, nx + point.nu, eps)
    return _assemble(point, full[:nx, :nx], full[:nx, nx:], full[nx:, :nx], full[nx:, nx:],
                     outputs, None, _name(plant))


def linearize_discrete(plant: str | os.PathLike | mujoco.MjModel, *,
                       qpos: Sequence[float] | None = None, qvel: Sequence[float] | None = None,
                       ctrl: Sequence[float] | None = None, outputs: Sequence[str] | None = None,
                       eps: float = 1e-6, dt: float | None = None,
                       **params: float) -> control.StateSpace:
    """Discrete-time linearisation of one ``mj_step`` of ``dt`` seconds.

    Uses ``mujoco.mjd_transitionFD`` (centred); for the RK4 integrator, which it refuses, central
    differences of ``mj_step``. ``dt`` is the sampling time (default: the model's
    ``opt.timestep``); other arguments as in :func:`linearize`.

    Examples
    --------
    >>> sys = linearize_discrete("cartpole")
    >>> sys.dt
    0.01
    >>> linearize_discrete("cartpole", dt=0.05).dt
    0.05
    """
    point = _prepare(plant, qpos, qvel, ctrl, params, dt)
    model, nv, na, nu = point.model, point.nv, point.na, point.nu
    nx = 2 * nv + na
    if model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
        step = _central(point.step, nx + nu, eps)
        a, b = step[:, :nx], step[:, nx:]
        sens = _central(point.derivative, nx + nu, eps)[nx:]
        c, d = sens[:, :nx], sens[:, nx:]
    else:
        a, b = np.zeros((nx, nx)), np.zeros((nx, nu))
        c, d = np.zeros((model.nsensordata, nx)), np.zeros((model.nsensordata, nu))
        point.set(np.zeros(nx + nu))
        mujoco.mjd_transitionFD(model, point.data, eps, True, a, b, c, d)
    return _assemble(point, a, b, c, d, outputs, float(model.opt.timestep), _name(plant))
