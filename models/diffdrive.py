"""Differential-drive mobile robot, Fierro & Lewis dynamic model: the analytic twin.

Twin of ``mjcf/diffdrive.xml`` (robot in ``mjcf/common/diffdrive_robot.xml``, also driven in
``mjcf/arena.xml``). State ``[x, y, theta, v, omega]``: position of the centre of mass (m), which
lies ``d`` ahead of the axle centre, heading (rad), forward speed of the axle centre (m/s) and yaw
rate (rad/s). Inputs: wheel torques ``[tau_R, tau_L]`` (N m). Outputs: ``v`` and ``omega``.

Equations (``docs/plants.md`` section 4; R. Fierro & F. L. Lewis, "Control of a nonholonomic mobile
robot: backstepping kinematics into dynamics", J. Robotic Systems 14 (1997); values from the
dissertation author's public MATLAB code)::

    M v_dot + V(v) v + F(v) = B (tau + tau_d)
    M = diag(m_T + 2 I_w / r^2, m_T d^2 + I_T + 2 I_w b^2 / r^2 - 4 m_w d^2)
    V = [[0, -d omega (m_T - 2 m_w)], [d omega (m_T - 2 m_w), 0]],  B = [[1/r, 1/r], [b/r, -b/r]]
    x_dot = v cos(theta) - d omega sin(theta),  y_dot = v sin(theta) + d omega cos(theta)

Friction acts on the wheel rates ``w = B' [v, omega]``: ``F = B (F_v w + F_d sgn w)``, which is
what MuJoCo's joint ``damping`` and ``frictionloss`` on the wheel hinges do; ``tau_d`` is a
constant wheel-torque disturbance (an affine actuator bias in MuJoCo). The MJCF twin realises the
same inertia: chassis 6 kg at ``d``, wheels 2 kg with spin inertia ``I_w``, and a chassis yaw
inertia chosen so the yaw inertia about the axle is ``m_T d^2 + I_T - 4 m_w d^2``. Its wheels
roll on soft contacts, so it is a twin up to contact slip (see the tests' tolerances).

Examples
--------
>>> from toolbox.models import diffdrive
>>> sys = diffdrive.linearize(F_d=0.0)
>>> sys.state_labels, sys.output_labels
(['v', 'omega'], ['v', 'omega'])
>>> round(float(diffdrive.mass_matrix()[0, 0]), 1)
810.0
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import control
import numpy as np
from toolbox.models import _twin

STATES = ("x", "y", "theta", "v", "omega")
INPUTS = ("tau_R", "tau_L")
OUTPUTS = ("v", "omega")
RANGEFINDERS = tuple(f"range{k}" for k in range(9))
RANGE_ANGLES_DEG = tuple(-90.0 + 22.5 * k for k in range(9))


@dataclass(frozen=True)
class DiffDriveParams:
    """Robot parameters; defaults from ``docs/plants.md`` section 4 (the author's MATLAB code).

    Attributes
    ----------
    m_T : total mass, kg (10).    m_w : wheel mass, kg (2).
    r : wheel radius, m (0.05).   b : half axle length, m (0.4).
    d : centre-of-mass offset ahead of the axle, m (0.1).
    I_w : wheel spin inertia, kg m^2 (1).   I_T : total yaw inertia term, kg m^2 (5).
    F_v : viscous wheel friction, N m s (0.5).   F_d : Coulomb wheel friction, N m (0.8).
    tau_d_R, tau_d_L : constant wheel-torque disturbance, N m (0).
    torque_max : actuator bound, N m (20; chosen, about 1 m/s in 3 s from rest).
    sensor_range : rangefinder reach, m (0.2, "about 0.2 m" in paper II).
    dt : RK4 step of the plant's own scheme, s (0.01).
    """

    m_T: float = 10.0
    m_w: float = 2.0
    r: float = 0.05
    b: float = 0.4
    d: float = 0.1
    I_w: float = 1.0
    I_T: float = 5.0
    F_v: float = 0.5
    F_d: float = 0.8
    tau_d_R: float = 0.0
    tau_d_L: float = 0.0
    torque_max: float = 20.0
    sensor_range: float = 0.2
    dt: float = 0.01

    def __post_init__(self) -> None:
        _twin.check_ranges(self, positive=("m_T", "m_w", "r", "b", "I_w", "I_T", "torque_max",
                                           "sensor_range", "dt"), nonnegative=("F_v", "F_d"))


DEFAULT = DiffDriveParams()


def params(**overrides: float) -> DiffDriveParams:
    """Return the default parameters with ``overrides``.

    Examples
    --------
    >>> params(F_v=0.0, F_d=0.0).F_v
    0.0
    """
    return _twin.with_overrides(DEFAULT, overrides)


def mass_matrix(p: DiffDriveParams = DEFAULT) -> np.ndarray:
    """Fierro & Lewis's ``M``.

    Examples
    --------
    >>> mass_matrix().shape
    (2, 2)
    """
    return np.diag([p.m_T + 2 * p.I_w / p.r**2,
                    p.m_T * p.d**2 + p.I_T + 2 * p.I_w * p.b**2 / p.r**2 - 4 * p.m_w * p.d**2])


def _input_matrix(p: DiffDriveParams) -> np.ndarray:
    return np.array([[1 / p.r, 1 / p.r], [p.b / p.r, -p.b / p.r]])


def _accelerations(lin: Any, ang: Any, tau_r: Any, tau_l: Any, p: DiffDriveParams,
                   sign: Callable[[Any], Any]) -> tuple[Any, Any]:
    """``(v_dot, omega_dot)`` from ``M v_dot = B tau_w - V(v) v``, the wheel torques
    ``tau_w = tau - F_v w - F_d sgn(w)`` at the wheel rates ``w = B' v``: the robot's equations,
    on components (numbers, arrays, torch tensors or casadi symbols alike)."""
    mass, b = mass_matrix(p), _input_matrix(p)
    coriolis = p.d * (p.m_T - 2 * p.m_w) * ang
    wheel_r, wheel_l = (lin + p.b * ang) / p.r, (lin - p.b * ang) / p.r
    tau_r = tau_r - p.F_v * wheel_r - p.F_d * sign(wheel_r)
    tau_l = tau_l - p.F_v * wheel_l - p.F_d * sign(wheel_l)
    force = b[0, 0] * tau_r + b[0, 1] * tau_l + coriolis * ang
    torque = b[1, 0] * tau_r + b[1, 1] * tau_l - coriolis * lin
    return force / mass[0, 0], torque / mass[1, 1]


def velocity_dynamics(v: Any, u: Any, p: DiffDriveParams = DEFAULT) -> Any:
    """``[v_dot, omega_dot]`` from ``M v_dot = B (tau + tau_d) - V(v) v - F(v)``.

    Examples
    --------
    >>> round(float(velocity_dynamics(np.zeros(2), np.array([1.0, 1.0]), params(F_d=0.0))[0]), 5)
    0.04938
    """
    o = _twin.ops(v, u)
    return o.vector(list(_accelerations(v[0], v[1], u[0] + p.tau_d_R, u[1] + p.tau_d_L, p,
                                        o.sign)))


def tracking_step(ns: Any, x: Any, u: Any, reference: tuple[float, float],
                  p: DiffDriveParams = DEFAULT, disturbance: Any = None) -> Any:
    """One RK4 step (``p.dt``) of the velocity tracking error ``x = [v - v_r, omega - omega_r]``
    under the wheel torques ``u``: the velocity dynamics of :func:`velocity_dynamics` (without
    ``p``'s own disturbance), for ``(B, 2)`` arrays of the namespace ``ns`` of :mod:`toolbox.xp`
    (torch tensors with run axes, or casadi symbols, so the Jacobians come by automatic
    differentiation).

    Parameters
    ----------
    ns : :data:`toolbox.xp.TORCH` or :data:`toolbox.xp.CASADI`.
    x, u : errors and torques ``(B, 2)``.
    reference : ``(v_r, omega_r)``.
    p : the robot (its ``tau_d_*`` are ignored: ``disturbance`` is the per-run one).
    disturbance : wheel-torque disturbance ``(1, 2)`` (or with run axes), or ``None``.

    Examples
    --------
    >>> import torch
    >>> from toolbox.xp import TORCH
    >>> z = torch.zeros(1, 2, dtype=torch.float64)
    >>> y = tracking_step(TORCH, z, z + 1.0, (0.0, 0.0), params(F_d=0.0))
    >>> bool(abs(y[0, 0].item() - rk4_step(np.zeros(5), np.ones(2), p=params(F_d=0.0))[3]) < 1e-15)
    True
    """
    tau_r, tau_l = ns.cols(u, 0), ns.cols(u, 1)
    if disturbance is not None:
        tau_r, tau_l = tau_r + ns.cols(disturbance, 0), tau_l + ns.cols(disturbance, 1)

    def sign(z: Any) -> Any:
        return ns.step(z) - ns.step(-z)

    def f(lin: Any, ang: Any) -> tuple[Any, Any]:
        return _accelerations(lin, ang, tau_r, tau_l, p, sign)

    dt = p.dt
    lin, ang = ns.cols(x, 0) + reference[0], ns.cols(x, 1) + reference[1]
    k1 = f(lin, ang)
    k2 = f(lin + dt / 2 * k1[0], ang + dt / 2 * k1[1])
    k3 = f(lin + dt / 2 * k2[0], ang + dt / 2 * k2[1])
    k4 = f(lin + dt * k3[0], ang + dt * k3[1])
    return ns.cat([lin + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]) - reference[0],
                   ang + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]) - reference[1]])


def holding_torque(v: np.ndarray, acc: np.ndarray, p: DiffDriveParams = DEFAULT,
                   disturbance: np.ndarray | None = None) -> np.ndarray:
    """The wheel torques that give the acceleration ``acc`` at the velocity ``v`` (both
    ``(..., 2)``): :func:`velocity_dynamics` solved for ``u``, the inverse dynamics of a
    computed-torque controller (``disturbance`` ``(..., 2)``: the one to cancel).

    Examples
    --------
    >>> v, u = np.array([0.3, -0.2]), np.array([1.5, -0.5])
    >>> acc = velocity_dynamics(v, u)
    >>> bool(np.allclose(holding_torque(v, acc), u))
    True
    """
    v, acc = np.asarray(v, dtype=float), np.asarray(acc, dtype=float)
    mass, b = mass_matrix(p), _input_matrix(p)
    lin, ang = v[..., 0], v[..., 1]
    coriolis = p.d * (p.m_T - 2 * p.m_w) * ang
    rhs = np.stack([mass[0, 0] * acc[..., 0] - coriolis * ang,
                    mass[1, 1] * acc[..., 1] + coriolis * lin], -1)
    tau_w = rhs @ np.linalg.inv(b).T
    wheel = np.stack([(lin + p.b * ang) / p.r, (lin - p.b * ang) / p.r], -1)
    u = tau_w + p.F_v * wheel + p.F_d * np.sign(wheel) - np.array([p.tau_d_R, p.tau_d_L])
    return u if disturbance is None else u - disturbance


def dynamics(x: Any, u: Any, p: DiffDriveParams = DEFAULT) -> Any:
    """Full continuous dynamics (kinematics and velocity dynamics); numpy or casadi.

    Examples
    --------
    >>> dynamics(np.array([0, 0, 0, 1.0, 0]), np.zeros(2), params(F_v=0.0, F_d=0.0))[0]
    np.float64(1.0)
    """
    o = _twin.ops(x, u)
    th, lin, ang = x[2], x[3], x[4]
    acc = velocity_dynamics(o.vector([lin, ang]), u, p)
    return o.vector([lin * o.cos(th) - p.d * ang * o.sin(th),
                     lin * o.sin(th) + p.d * ang * o.cos(th), ang, acc[0], acc[1]])


def output(x: Any, u: Any, p: DiffDriveParams = DEFAULT) -> Any:
    """Measured outputs ``[v, omega]``.

    Examples
    --------
    >>> output(np.arange(5.0), np.zeros(2))
    array([3., 4.])
    """
    return _twin.ops(x, u).vector([x[3], x[4]])


def casadi_dynamics(p: DiffDriveParams = DEFAULT) -> ca.Function:
    """The dynamics as a casadi ``Function`` ``(x, u) -> x_dot``.

    Examples
    --------
    >>> casadi_dynamics().size1_out(0)
    5
    """
    return _twin.casadi_function("diffdrive", dynamics, len(STATES), len(INPUTS), p)


def equilibrium(p: DiffDriveParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """At rest at the origin, heading +x, no torque.

    Examples
    --------
    >>> equilibrium()[1]
    array([0., 0.])
    """
    return np.zeros(len(STATES)), np.zeros(len(INPUTS))


def rk4_step(x: np.ndarray, u: np.ndarray, dt: float | None = None,
             p: DiffDriveParams = DEFAULT) -> np.ndarray:
    """One RK4 step (the plant's own scheme, ``p.dt`` = 0.01 s by default).

    Examples
    --------
    >>> rk4_step(np.zeros(5), np.array([10.0, 10.0]))[3] > 0
    np.True_
    """
    return _twin.rk4_step(dynamics, x, u, p.dt if dt is None else dt, p)


def linearize(x: np.ndarray | None = None, u: np.ndarray | None = None,
              **overrides: float) -> control.StateSpace:
    """Exact linearisation of the velocity dynamics (states ``v``, ``omega``).

    The pose does not feed back into the velocities, so the velocity subsystem is the part that
    a velocity controller sees. ``x`` and ``u`` are the velocity and torque of the point.

    Examples
    --------
    >>> round(float(linearize(F_d=0.0).A[0, 0]), 4)  # -2 F_v / (r^2 M_11)
    -0.4938
    """
    p = params(**overrides)
    return _twin.jacobian_ss(velocity_dynamics, lambda v, w, q: v,
                             np.zeros(2) if x is None else x, np.zeros(2) if u is None else u,
                             p, OUTPUTS, INPUTS, OUTPUTS, "diffdrive")


def apply_to_spec(spec: Any, p: DiffDriveParams) -> None:
    """Write ``p`` into the MJCF spec of ``mjcf/diffdrive.xml`` or ``mjcf/arena.xml``, in place.

    Examples
    --------
    >>> from toolbox.mjcf import load_spec
    >>> spec = load_spec("diffdrive")
    >>> apply_to_spec(spec, params(F_v=0.0))
    >>> float(spec.joint("wheel_R").damping[0])
    0.0
    """
    chassis_mass = p.m_T - 2 * p.m_w
    wheel_diametral = p.I_w / 2
    yaw_axle = p.m_T * p.d**2 + p.I_T - 4 * p.m_w * p.d**2
    yaw = yaw_axle - chassis_mass * p.d**2 - 2 * (p.m_w * p.b**2 + wheel_diametral)
    if yaw <= 0:
        raise ValueError(f"parameters give a chassis yaw inertia of {yaw:g} kg m^2; it must be "
                         "positive (raise I_T or lower m_w, b, d)")
    robot = spec.body("robot")
    robot.mass, robot.ipos = chassis_mass, [p.d, 0.0, 0.0]
    robot.inertia = [yaw / 2 + 1e-3, yaw / 2 + 1e-3, yaw]  # no roll/pitch dof: A + B >= C only
    robot.pos = [0.0, 0.0, p.r]
    for side, sign, disturbance in (("R", -1.0, p.tau_d_R), ("L", 1.0, p.tau_d_L)):
        wheel = spec.body(f"wheel_{side}")
        wheel.pos, wheel.mass = [0.0, sign * p.b, 0.0], p.m_w
        wheel.inertia = [wheel_diametral, p.I_w, wheel_diametral]
        spec.geom(f"wheel_{side}").size = [p.r, 0.0, 0.0]
        joint = spec.joint(f"wheel_{side}")
        joint.damping, joint.frictionloss = [p.F_v, 0.0, 0.0], p.F_d
        actuator = spec.actuator(f"tau_{side}")
        actuator.ctrlrange = [-p.torque_max, p.torque_max]
        actuator.biasprm[0] = disturbance
    for name in RANGEFINDERS:
        spec.sensor(name).cutoff = p.sensor_range
