"""Multi-storey shear building, three degrees of freedom per floor: the analytic twin.

Twin of ``mjcf/building.xml``. Floor ``k`` is a rigid slab that moves relative to the floor below
by the storey drifts ``floor{k}_x``, ``floor{k}_y`` (m) and the storey twist ``floor{k}_rz`` (rad);
these are MuJoCo's joints, nested floor on floor. The storeys are springs and dampers on those
drifts (a shear building: Chopra, *Dynamics of Structures*, ch. 9), the slab's centre of mass sits
off the rotation axis by an eccentricity, which couples translation and torsion as in real
buildings. State: the ``3 n`` drifts, then their rates (48 states for 8 floors). Input: a force
along x at the origin of floor ``actuator_floor`` (an active mass driver, N). Output: the absolute
x velocity of floor ``sensor_floor`` (``v_x``, m/s). Actuator and sensor are both on floor 1 by
default, collocated like the SLICOT "build" benchmark, whose B and C touch the same coordinate.

Equations (small drifts, exact for the linearised MuJoCo model): absolute floor coordinates are
``X = T q`` with ``T = kron(lower-triangular ones, I_3)``; kinetic energy
``sum_k m/2 |(X_k - e_y Phi_k, Y_k + e_x Phi_k)'|^2 + I_c/2 Phi_k'^2``, so
``M = T' blockdiag(M_floor) T``, stiffness ``K = diag(k_x, k_y, k_theta)`` per storey and damping
``C = beta K`` (stiffness-proportional Rayleigh damping, modal damping ratio ``beta omega / 2``).

Values (chosen to put the modes where the SLICOT "build" model has them, |lambda| about 5.2 to
89.7 rad/s): 30 m x 30 m floors of 6e5 kg (about 670 kg/m^2 of slab), 4 m storeys, storey
stiffness 4.8e8 N/m (x), 6.9e8 N/m (y), 1.8e11 N m/rad (torsion), eccentricity (1.5, 0.9) m
(5 % and 3 % of the width), beta = 1e-3 s (damping ratios 0.3 % to 4.4 %).

Examples
--------
>>> from toolbox.models import building
>>> sys = building.linearize()
>>> sys.nstates, sys.input_labels, sys.output_labels
(48, ['force'], ['v_x'])
>>> round(float(min(abs(sys.poles()))), 2), round(float(max(abs(sys.poles()))), 2)
(5.21, 88.94)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import control
import mujoco
import numpy as np
from toolbox.models import _twin

INPUTS = ("force",)
OUTPUTS = ("v_x",)
_DOFS = ("x", "y", "rz")


@dataclass(frozen=True)
class BuildingParams:
    """Building parameters (chosen; see the module docstring).

    Attributes
    ----------
    n_floors : number of floors (states ``6 n_floors``).
    floor_mass : slab mass, kg.
    width : side of the square slab, m (sets the torsional inertia ``m width^2 / 6``).
    storey_height : m.
    k_x, k_y : storey shear stiffness, N/m.
    k_theta : storey torsional stiffness, N m/rad.
    beta : stiffness-proportional damping coefficient, s.
    e_x, e_y : centre-of-mass offset from the rotation axis, m.
    actuator_floor, sensor_floor : floors (1 = lowest) of the force and of the velocity sensor.
    force_max : actuator bound, N (2e6, about 0.3 g on one floor's mass; chosen).
    """

    n_floors: int = 8
    floor_mass: float = 6.0e5
    width: float = 30.0
    storey_height: float = 4.0
    k_x: float = 4.8e8
    k_y: float = 6.9e8
    k_theta: float = 1.8e11
    beta: float = 1.0e-3
    e_x: float = 1.5
    e_y: float = 0.9
    actuator_floor: int = 1
    sensor_floor: int = 1
    force_max: float = 2.0e6

    def __post_init__(self) -> None:
        _twin.check_ranges(self, positive=("floor_mass", "width", "storey_height", "force_max"),
                           nonnegative=("k_x", "k_y", "k_theta", "beta"))


DEFAULT = BuildingParams()


def params(**overrides: float) -> BuildingParams:
    """Return the default parameters with ``overrides``; floor numbers must exist.

    Examples
    --------
    >>> params(n_floors=3, sensor_floor=3).sensor_floor
    3
    """
    p = _twin.with_overrides(DEFAULT, overrides)
    for name in ("n_floors", "actuator_floor", "sensor_floor"):
        value = getattr(p, name)
        if value != int(value) or not 1 <= value <= (p.n_floors if name != "n_floors" else 100):
            raise ValueError(f"parameter {name}={value!r} must be an integer floor number in "
                             f"[1, {p.n_floors if name != 'n_floors' else 100}]")
    return p


def state_names(p: BuildingParams = DEFAULT) -> tuple[str, ...]:
    """Drifts ``floor{k}_{x,y,rz}`` floor by floor, then their rates ``..._dot``.

    Examples
    --------
    >>> state_names(params(n_floors=1))
    ('floor1_x', 'floor1_y', 'floor1_rz', 'floor1_x_dot', 'floor1_y_dot', 'floor1_rz_dot')
    """
    q = tuple(f"floor{k}_{d}" for k in range(1, int(p.n_floors) + 1) for d in _DOFS)
    return q + tuple(f"{n}_dot" for n in q)


def matrices(p: BuildingParams = DEFAULT) -> tuple[np.ndarray, ...]:
    """Mass, damping and stiffness matrices in the drift coordinates, and the input vector.

    Examples
    --------
    >>> m, c, k, b = matrices(params(n_floors=2))
    >>> m.shape, float(b[0]), float(b[3])  # the floor-1 force loads storey 1 only
    ((6, 6), 1.0, 0.0)
    """
    n, m = int(p.n_floors), p.floor_mass
    inertia = m * p.width**2 / 6 + m * (p.e_x**2 + p.e_y**2)
    floor = np.array([[m, 0.0, -m * p.e_y], [0.0, m, m * p.e_x],
                      [-m * p.e_y, m * p.e_x, inertia]])
    t = np.kron(np.tril(np.ones((n, n))), np.eye(3))
    mass = t.T @ np.kron(np.eye(n), floor) @ t
    stiffness = np.kron(np.eye(n), np.diag([p.k_x, p.k_y, p.k_theta]))
    force = np.zeros(3 * n)
    force[3 * (int(p.actuator_floor) - 1)] = 1.0
    return mass, p.beta * stiffness, stiffness, t.T @ force


def _first_order(p: BuildingParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    mass, damping, stiffness, force = matrices(p)
    n = mass.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(mass, stiffness), -np.linalg.solve(mass, damping)]])
    b = np.concatenate([np.zeros(n), np.linalg.solve(mass, force)])[:, None]
    c = np.zeros((1, 2 * n))
    c[0, n:n + 3 * int(p.sensor_floor):3] = 1.0  # v_x = sum of the x drift rates below the sensor
    return a, b, c


def dynamics(x: Any, u: Any, p: BuildingParams = DEFAULT) -> Any:
    """Continuous dynamics ``x_dot = A x + B u`` (linear); numpy or casadi.

    Examples
    --------
    >>> dynamics(np.zeros(48), np.ones(1))[24] > 0
    np.True_
    """
    a, b, _ = _first_order(p)
    o = _twin.ops(x, u)
    xdot = o.matmul(a, x) + o.matmul(b, u)
    return xdot if isinstance(xdot, ca.SX) else np.asarray(xdot).ravel()


def output(x: Any, u: Any, p: BuildingParams = DEFAULT) -> Any:
    """The absolute x velocity of the sensor floor.

    Examples
    --------
    >>> float(output(np.r_[np.zeros(24), np.ones(24)], np.zeros(1))[0])
    1.0
    """
    _, _, c = _first_order(p)
    y = _twin.ops(x, u).matmul(c, x)
    return y if isinstance(y, ca.SX) else np.asarray(y).ravel()


def casadi_dynamics(p: BuildingParams = DEFAULT) -> ca.Function:
    """The dynamics as a casadi ``Function`` ``(x, u) -> x_dot``.

    Examples
    --------
    >>> casadi_dynamics(params(n_floors=2)).size1_out(0)
    12
    """
    return _twin.casadi_function("building", dynamics, 6 * int(p.n_floors), 1, p)


def equilibrium(p: BuildingParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """At rest, undeformed, no force.

    Examples
    --------
    >>> equilibrium(params(n_floors=2))[0].shape
    (12,)
    """
    return np.zeros(6 * int(p.n_floors)), np.zeros(1)


def rk4_step(x: np.ndarray, u: np.ndarray, dt: float, p: BuildingParams = DEFAULT) -> np.ndarray:
    """One RK4 step of length ``dt``.

    Examples
    --------
    >>> rk4_step(np.zeros(48), np.ones(1), 0.001).shape
    (48,)
    """
    return _twin.rk4_step(dynamics, x, u, dt, p)


def lqr_weights(p: BuildingParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """LQR weights ``(Q, R)``: ``x'Qx`` is twice the mechanical energy, force 1e-7 per N^2.

    Examples
    --------
    >>> lqr_weights(params(n_floors=2))[0].shape
    (12, 12)
    """
    mass, _, stiffness, _ = matrices(p)
    zero = np.zeros_like(mass)
    return np.block([[stiffness, zero], [zero, mass]]), np.array([[1e-7]])


def linearize(x: np.ndarray | None = None, u: np.ndarray | None = None,
              **overrides: float) -> control.StateSpace:
    """The (already linear) model as a ``control.StateSpace`` with named signals.

    Examples
    --------
    >>> linearize(n_floors=2).nstates
    12
    """
    p = params(**overrides)
    x0, u0 = equilibrium(p)
    return _twin.jacobian_ss(dynamics, output, x0 if x is None else x, u0 if u is None else u, p,
                             state_names(p), INPUTS, OUTPUTS, "building")


def _floor_body(parent: Any, k: int, p: BuildingParams) -> Any:
    body = parent.add_body(name=f"floor{k}", pos=[0.0, 0.0, p.storey_height])
    for dof, axis, kind in (("x", [1, 0, 0], mujoco.mjtJoint.mjJNT_SLIDE),
                            ("y", [0, 1, 0], mujoco.mjtJoint.mjJNT_SLIDE),
                            ("rz", [0, 0, 1], mujoco.mjtJoint.mjJNT_HINGE)):
        body.add_joint(name=f"floor{k}_{dof}", type=kind, axis=axis)
    half = p.width / 2
    body.add_geom(name=f"floor{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, half, 0.15],
                  material="glass", contype=0, conaffinity=0)
    return body


def apply_to_spec(spec: Any, p: BuildingParams) -> None:
    """Write ``p`` into the MJCF spec of ``mjcf/building.xml``, adding or removing floors.

    Examples
    --------
    >>> from toolbox.mjcf import load_spec
    >>> spec = load_spec("building")
    >>> apply_to_spec(spec, params(n_floors=10))
    >>> spec.compile().nv
    30
    """
    n = int(p.n_floors)
    k = 1
    while spec.body(f"floor{k + 1}") is not None:
        k += 1
    if k > n:
        spec.delete(spec.body(f"floor{n + 1}"))
    for j in range(k + 1, n + 1):
        _floor_body(spec.body(f"floor{j - 1}"), j, p)
    inertia = p.floor_mass * p.width**2 / 12
    for j in range(1, n + 1):
        body = spec.body(f"floor{j}")
        body.mass, body.ipos = p.floor_mass, [p.e_x, p.e_y, 0.0]
        body.inertia = [inertia, inertia, 2 * inertia]
        body.pos = [0.0, 0.0, p.storey_height]
        for dof, k_dof in zip(_DOFS, (p.k_x, p.k_y, p.k_theta)):
            joint = spec.joint(f"floor{j}_{dof}")
            joint.stiffness, joint.damping = [k_dof, 0.0, 0.0], [p.beta * k_dof, 0.0, 0.0]
    spec.actuator("force").ctrlrange = [-p.force_max, p.force_max]
    for site, floor in (("actuator", p.actuator_floor), ("sensor", p.sensor_floor)):
        spec.delete(spec.site(site))
        spec.body(f"floor{int(floor)}").add_site(name=site, pos=[0.0, 0.0, 0.0], size=[0.5, 0, 0])
