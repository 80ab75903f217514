"""A suite of linear systems to hold every model-reduction method to.

Each builder returns a named continuous-time :class:`control.StateSpace` with input and output
labels, built from physics (finite differences, finite elements, lumped masses), from a
definition in the literature, or from a seeded random construction. None of them is read from a
published benchmark file; the one shipped benchmark used (``building``) is the project's own data
file. :func:`suite` lists them with three reduced orders each; ``fast=True`` gives smaller sizes
for tests.

Examples
--------
>>> from toolbox.models import mor_suite
>>> g = mor_suite.heat_equation(40)
>>> g.nstates, g.input_labels, g.output_labels
(40, ['q0'], ['T_mid'])
>>> [(e.name, e.orders) for e in mor_suite.suite(fast=True, names=["heat1d", "beam"])]
[('heat1d', (2, 4, 8)), ('beam', (4, 8, 12))]
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla
from toolbox.models import building as twin
from toolbox.models import lti_benchmarks
from toolbox.models import triple_pendulum as tp

from toolbox import lqr
from toolbox.sim.linearize import linearize

__all__ = [
    "SuiteEntry",
    "building",
    "cantilever_beam",
    "delay_pade",
    "heat_equation",
    "integrator_drive",
    "mass_spring_chain",
    "mjcf_building",
    "pendulum_loop",
    "random_stable",
    "resonant_real",
    "string_3x3",
    "suite",
    "unstable_plant",
]


def _second_order(M: np.ndarray, K: np.ndarray, C: np.ndarray, F: np.ndarray, S: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M q'' + C q' + K q = F u``, ``y = S q`` as ``x = [q; q']``: (A, B, C)."""
    n = M.shape[0]
    Minv_K = np.linalg.solve(M, K)
    Minv_C = np.linalg.solve(M, C)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_C]])
    B = np.vstack([np.zeros_like(F), np.linalg.solve(M, F)])
    Cout = np.hstack([S, np.zeros_like(S)])
    return A, B, Cout


def _rayleigh(w1: float, w2: float, zeta: float) -> tuple[float, float]:
    """Coefficients ``(a, b)`` of ``C = a M + b K`` with damping ratio ``zeta`` at ``w1`` and ``w2``.

    The modal damping ratio of ``C = a M + b K`` is ``a / (2 w) + b w / 2`` (Chopra,
    *Dynamics of Structures*, sec. 11.4).
    """
    return 2.0 * zeta * w1 * w2 / (w1 + w2), 2.0 * zeta / (w1 + w2)


def _check_size(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def building() -> control.StateSpace:
    """The 48-state building model the project ships (``lti_benchmarks.load("building")``).

    Eight floors with three degrees of freedom each, force in, velocity out (SLICOT's
    "build" data, kept with its provenance in ``models/data/PROVENANCE.md``).

    Examples
    --------
    >>> building().nstates
    48
    """
    return lti_benchmarks.load("building")


def heat_equation(n: int = 200, *, x_out: float = 0.5) -> control.StateSpace:
    """1-D heat equation on ``[0, 1]`` by finite differences, heat flux in at ``x = 0``.

    ``T_t = T_xx`` (unit diffusivity and conductivity) with the flux ``-T_x(0, t) = q(t)``
    (the input) at the left end, ``T(1, t) = 0`` at the right end, and the temperature at
    ``x_out`` as output. Nodes ``x_i = i h``, ``i = 0..n-1``, ``h = 1/n``; the flux boundary by
    a ghost node (second-order accurate), the standard three-point Laplacian inside. The steady
    state is ``T(x) = q (1 - x)``, reproduced exactly by the scheme, so the DC gain is
    ``1 - x_out``; the slowest pole tends to ``-(pi/2)^2``.

    Examples
    --------
    >>> g = heat_equation(40)
    >>> round(float(control.dcgain(g)), 10)
    0.5
    """
    n = _check_size("n", n, 4)
    h = 1.0 / n
    i_out = round(x_out / h)
    if not 0 <= i_out < n or not np.isclose(i_out * h, x_out):
        raise ValueError(f"x_out must be a grid node i/{n} in [0, 1), got {x_out!r}")
    A = (np.diag(-2.0 * np.ones(n)) + np.diag(np.ones(n - 1), 1) + np.diag(np.ones(n - 1), -1))
    A[0, 1] = 2.0
    A /= h * h
    B = np.zeros((n, 1))
    B[0, 0] = 2.0 / h
    C = np.zeros((1, n))
    C[0, i_out] = 1.0
    return control.ss(A, B, C, 0, inputs=["q0"], outputs=["T_mid"], name="heat1d")


def cantilever_beam(n_elements: int = 50, *, zeta: float = 0.005) -> control.StateSpace:
    """Clamped-free Euler-Bernoulli beam by cubic Hermite finite elements, Rayleigh damping.

    Unit length, bending stiffness ``EI`` and mass per length; ``n_elements`` equal elements
    with the consistent mass matrix, two degrees of freedom (deflection, rotation) per node,
    the root clamped: ``4 n_elements`` states. Rayleigh damping ``C = a M + b K`` with ratio
    ``zeta`` at the first two modes. Input: transverse force at the tip; output: tip
    deflection. Closed forms to hold it to: static tip compliance ``L^3 / (3 EI) = 1/3``
    (exact for these elements) and the first natural frequency ``1.8751^2 sqrt(EI/(m L^4))``.

    Examples
    --------
    >>> g = cantilever_beam(8)
    >>> g.nstates, round(float(control.dcgain(g)), 8)
    (32, 0.33333333)
    """
    ne = _check_size("n_elements", n_elements, 2)
    le = 1.0 / ne
    ke = np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                   [-12, -6 * le, 12, -6 * le], [6 * le, 2 * le**2, -6 * le, 4 * le**2]]) / le**3
    me = le / 420 * np.array([[156, 22 * le, 54, -13 * le], [22 * le, 4 * le**2, 13 * le, -3 * le**2],
                              [54, 13 * le, 156, -22 * le], [-13 * le, -3 * le**2, -22 * le, 4 * le**2]])
    nd = 2 * (ne + 1)
    K, M = np.zeros((nd, nd)), np.zeros((nd, nd))
    for e in range(ne):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    K, M = K[2:, 2:], M[2:, 2:]
    w = np.sqrt(sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 1]))
    a, b = _rayleigh(w[0], w[1], zeta)
    F = np.zeros((nd - 2, 1))
    F[-2, 0] = 1.0
    A, B, C = _second_order(M, K, a * M + b * K, F, F.T)
    return control.ss(A, B, C, 0, inputs=["F_tip"], outputs=["w_tip"], name="beam")


def mass_spring_chain(n_masses: int = 100, *, zeta: float = 0.005) -> control.StateSpace:
    """A chain of unit masses and unit springs, fixed to a wall at one end, free at the other.

    ``n_masses`` masses, spring ``j`` between mass ``j-1`` (the wall for ``j = 1``) and mass
    ``j``; Rayleigh damping with ratio ``zeta`` at the lowest and highest modes (so every mode
    has a ratio of at most ``zeta``). Input: force on the free end; output: displacement of
    the middle mass ``j = n_masses // 2``. Closed forms: natural frequencies
    ``2 sin((2k - 1) pi / (2 (2 n + 1)))``, ``k = 1..n``, and DC gain ``j`` (the springs up to
    mass ``j`` in series).

    Examples
    --------
    >>> g = mass_spring_chain(20)
    >>> g.nstates, round(float(control.dcgain(g)), 8)
    (40, 10.0)
    """
    n = _check_size("n_masses", n_masses, 2)
    K = 2.0 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    K[-1, -1] = 1.0
    M = np.eye(n)
    w = 2.0 * np.sin((2 * np.array([1, n]) - 1) * np.pi / (2 * (2 * n + 1)))
    a, b = _rayleigh(w[0], w[1], zeta)
    F = np.zeros((n, 1))
    F[-1, 0] = 1.0
    S = np.zeros((1, n))
    S[0, n // 2 - 1] = 1.0
    A, B, C = _second_order(M, K, a * M + b * K, F, S)
    return control.ss(A, B, C, 0, inputs=["F_end"], outputs=["x_mid"], name="chain")


def resonant_real(n_real: int = 1000) -> control.StateSpace:
    """Three lightly damped resonant pairs on top of ``n_real`` real poles (SISO, modal form).

    In the spirit of Penzl's test model (Penzl 2006, "Algorithms for model reduction of large
    dynamical systems"): pairs ``-sigma +/- j omega`` at ``(0.5, 30)``, ``(1, 100)`` and
    ``(2, 300)`` rad/s with input and output weights 8 each, and real poles spread
    geometrically from -0.5 to -2000 with unit weights (our spacing and weights, not Penzl's).
    ``6 + n_real`` states.

    Examples
    --------
    >>> g = resonant_real(60)
    >>> g.nstates, int(sum(abs(g.poles().imag) > 0))
    (66, 6)
    """
    n_real = _check_size("n_real", n_real, 1)
    blocks = [np.array([[-s, w], [-w, -s]]) for s, w in ((0.5, 30.0), (1.0, 100.0), (2.0, 300.0))]
    A = sla.block_diag(*blocks, np.diag(-np.geomspace(0.5, 2000.0, n_real)))
    b = np.concatenate([8.0 * np.ones(6), np.ones(n_real)])
    return control.ss(A, b[:, None], b[None, :], 0, inputs=["u"], outputs=["y"],
                      name="resonant_real")


def random_stable(n: int = 30, inputs: int = 1, outputs: int = 1, *, seed: int = 0
                  ) -> control.StateSpace:
    """A seeded random stable system: random poles, random residue directions, dense ``A``.

    About a third of the states (``max(n // 6, 1)`` pairs) are complex pairs with decay rates drawn
    log-uniformly in ``[0.05, 5]`` and frequencies log-uniformly in ``[0.3, 30]`` rad/s, the
    rest real poles log-uniform in ``[-20, -0.05]``; ``B`` and ``C`` standard normal; the modal
    form is hidden by a random orthogonal change of basis. All randomness from
    ``numpy.random.default_rng(seed)``.

    Examples
    --------
    >>> g = random_stable(12, 2, 2, seed=1)
    >>> g.nstates, g.ninputs, bool(max(g.poles().real) < 0)
    (12, 2, True)
    """
    n = _check_size("n", n, 2)
    m = _check_size("inputs", inputs, 1)
    p = _check_size("outputs", outputs, 1)
    rng = np.random.default_rng(seed)
    n_pairs = max(n // 6, 1)
    n_real = n - 2 * n_pairs
    sigma = 10.0 ** rng.uniform(np.log10(0.05), np.log10(5.0), n_pairs)
    omega = 10.0 ** rng.uniform(np.log10(0.3), np.log10(30.0), n_pairs)
    real = -(10.0 ** rng.uniform(np.log10(0.05), np.log10(20.0), n_real))
    blocks = [np.array([[-s, w], [-w, -s]]) for s, w in zip(sigma, omega, strict=True)]
    A = sla.block_diag(*blocks, np.diag(real))
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    kind = "siso" if (m, p) == (1, 1) else f"mimo{p}x{m}"
    return control.ss(Q @ A @ Q.T, Q @ B, C @ Q.T, 0,
                      inputs=[f"u{i + 1}" for i in range(m)],
                      outputs=[f"y{i + 1}" for i in range(p)], name=f"random_{kind}")


def string_3x3(n_elements: int = 101, *, zeta: float = 0.005) -> control.StateSpace:
    """A taut string clamped at both ends, linear finite elements, three forces, three sensors.

    Unit length, tension and mass per length (wave speed 1); ``n_elements`` equal elements with
    the consistent mass matrix, ``2 (n_elements - 1)`` states; Rayleigh damping with ratio
    ``zeta`` at the first and third modes. Point forces at ``x = 1/4, 1/2, 3/4`` (inputs
    ``F1..F3``, on the nearest nodes) and deflection sensors at ``x = 1/6, 1/2, 5/6`` (outputs
    ``w1..w3``): a 3-input 3-output flexible structure, non-collocated except at the middle.
    Closed form: natural frequencies ``k pi`` (the elements converge to them from above).

    Examples
    --------
    >>> g = string_3x3(30)
    >>> g.nstates, g.ninputs, g.noutputs
    (58, 3, 3)
    """
    ne = _check_size("n_elements", n_elements, 6)
    le = 1.0 / ne
    nd = ne - 1
    K = (2.0 * np.eye(nd) - np.eye(nd, k=1) - np.eye(nd, k=-1)) / le
    M = (4.0 * np.eye(nd) + np.eye(nd, k=1) + np.eye(nd, k=-1)) * le / 6.0
    w = np.sqrt(sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 2]))
    a, b = _rayleigh(w[0], w[2], zeta)

    def node(x: float) -> int:
        return min(max(round(x * ne), 1), ne - 1) - 1

    F = np.zeros((nd, 3))
    S = np.zeros((3, nd))
    for k, (xf, xs) in enumerate(((0.25, 1 / 6), (0.5, 0.5), (0.75, 5 / 6))):
        F[node(xf), k] = 1.0
        S[k, node(xs)] = 1.0
    A, B, C = _second_order(M, K, a * M + b * K, F, S)
    return control.ss(A, B, C, 0, inputs=["F1", "F2", "F3"], outputs=["w1", "w2", "w3"],
                      name="string3x3")


def pendulum_loop() -> control.StateSpace:
    """The MJCF triple pendulum under LQR: cart reference in, cart position and angles out.

    The MuJoCo linearisation at the upright (``toolbox.linearize("triple_pendulum")``), the LQR
    gain of the twin's weights (``triple_pendulum.lqr_weights``) and the pre-filter of unit DC
    gain on the cart (``toolbox.lqr``), as in ``toolbox.experiments.reduced_plants``: 8 states,
    1 input, 4 outputs.

    Examples
    --------
    >>> g = pendulum_loop()
    >>> g.nstates, g.output_labels
    (8, ['x', 'theta1', 'theta2', 'theta3'])
    """
    plant = linearize("triple_pendulum")
    gain = lqr.design(plant, *tp.lqr_weights()).gain
    loop = lqr.reference_loop(plant, gain, "x", n=lqr.prefilter(plant, gain, "x"))
    return control.ss(loop.A, loop.B, loop.C, loop.D, inputs=["r"],
                      outputs=list(loop.output_labels), name="pendulum_lqr")


def mjcf_building() -> control.StateSpace:
    """The MJCF building linearised by MuJoCo, force in units of the actuator bound.

    ``toolbox.linearize("building")`` (48 states, force on floor 1, its x velocity out), the
    input scaled by ``building.DEFAULT.force_max`` as in ``toolbox.experiments.reduced_plants``.

    Examples
    --------
    >>> mjcf_building().nstates
    48
    """
    g = linearize("building")
    u = twin.DEFAULT.force_max
    return control.ss(g.A, g.B * u, g.C, g.D * u, inputs=list(g.input_labels),
                      outputs=list(g.output_labels), name="mjcf_building")


def integrator_drive() -> control.StateSpace:
    """A two-inertia servo drive with an integrator: motor torque in, load angle out.

    Motor inertia ``J1 = 1``, load ``J2 = 0.5`` kg m^2, shaft stiffness 200 N m/rad and damping
    0.2 N m s/rad, viscous motor friction 0.5 N m s/rad (the classical two-mass drive of
    e.g. Ellis, *Control System Design Guide*, ch. 16, our values); the torque follows its
    command through a first-order current loop of 50 rad/s and the angle is read through a
    second-order Butterworth filter of 30 rad/s. 7 states, one pole at the origin (the angle),
    a resonance near 24 rad/s.

    Examples
    --------
    >>> g = integrator_drive()
    >>> g.nstates, int(sum(abs(g.poles()) < 1e-9))
    (7, 1)
    """
    J1, J2, k, c, b = 1.0, 0.5, 200.0, 0.2, 0.5
    mech = control.ss(
        [[0, 1, 0, 0], [-k / J1, -(c + b) / J1, k / J1, c / J1],
         [0, 0, 0, 1], [k / J2, c / J2, -k / J2, -c / J2]],
        [[0], [1 / J1], [0], [0]], [[0, 0, 1, 0]], 0)
    current = control.ss(control.tf([50.0], [1, 50.0]))
    wf = 30.0
    sensor = control.ss(control.tf([wf**2], [1, np.sqrt(2) * wf, wf**2]))
    g = sensor * mech * current
    return control.ss(g.A, g.B, g.C, g.D, inputs=["torque_cmd"], outputs=["angle"],
                      name="integrator_drive")


def unstable_plant() -> control.StateSpace:
    """``1/((s - 1)(s + 2)(s + 3))`` behind an actuator and a sensor: one unstable pole.

    The plant of the issue, ``1/((s-1)(s+2)(s+3))``, driven through a second-order actuator
    (20 rad/s, damping ratio 0.7) and read through a first-order sensor lag of 50 rad/s, so
    that three reduced orders exist: 6 states, one pole at ``+1``, DC gain ``-1/6``.

    Examples
    --------
    >>> g = unstable_plant()
    >>> g.nstates, round(float(control.dcgain(g)), 10)
    (6, -0.1666666667)
    """
    plant = control.tf([1.0], np.poly([1.0, -2.0, -3.0]))
    actuator = control.tf([400.0], [1, 28.0, 400.0])
    sensor = control.tf([50.0], [1, 50.0])
    g = control.ss(sensor) * control.ss(plant) * control.ss(actuator)
    return control.ss(g.A, g.B, g.C, g.D, inputs=["u"], outputs=["y"], name="unstable")


def delay_pade(delay: float = 1.0, pade_order: int = 5) -> control.StateSpace:
    """The textbook dead-time process ``e^{-T s} / ((s + 1)(0.5 s + 1))``, delay by Pade.

    A second-order lag with a dead time of ``delay`` seconds (the standard example of process
    control texts, e.g. Seborg, Edgar & Mellichamp, *Process Dynamics and Control*, ch. 6),
    the delay replaced by its ``pade_order`` Pade approximant (``control.pade``):
    ``2 + pade_order`` states, right-half-plane zeros, DC gain 1.

    Examples
    --------
    >>> g = delay_pade()
    >>> g.nstates, round(float(control.dcgain(g)), 10)
    (7, 1.0)
    """
    num, den = control.pade(delay, _check_size("pade_order", pade_order, 1))
    lag = control.tf([1.0], [0.5, 1.5, 1.0])
    g = control.ss(lag) * control.ss(control.tf(num, den))
    return control.ss(g.A, g.B, g.C, g.D, inputs=["u"], outputs=["y"], name="delay_pade")


@dataclass(frozen=True)
class SuiteEntry:
    """One suite system: its name, the model, three reduced orders, where it comes from."""

    name: str
    system: control.StateSpace
    orders: tuple[int, int, int]
    source: str


_Spec = tuple[str, Callable[[], control.StateSpace], Callable[[], control.StateSpace],
              tuple[int, int, int], str]


def _specs(seed: int) -> list[_Spec]:
    """(name, full builder, fast builder, orders, source) of every suite system."""
    return [
        ("building", building, building, (4, 6, 10), "shipped building model (48 states)"),
        ("heat1d", heat_equation, lambda: heat_equation(12), (2, 4, 8),
         "1-D heat equation, finite differences"),
        ("beam", cantilever_beam, lambda: cantilever_beam(4), (4, 8, 12),
         "cantilever Euler-Bernoulli beam, Hermite elements, Rayleigh damping"),
        ("chain", mass_spring_chain, lambda: mass_spring_chain(8), (4, 8, 12),
         "mass-spring chain, Rayleigh damping"),
        ("resonant_real", resonant_real, lambda: resonant_real(10), (4, 6, 10),
         "three resonant pairs on many real poles"),
        ("random_siso", lambda: random_stable(30, seed=seed),
         lambda: random_stable(10, seed=seed), (2, 4, 8), f"seeded random SISO (seed {seed})"),
        ("random_mimo2x2", lambda: random_stable(30, 2, 2, seed=seed + 1),
         lambda: random_stable(10, 2, 2, seed=seed + 1), (2, 4, 8),
         f"seeded random 2x2 (seed {seed + 1})"),
        ("string3x3", string_3x3, lambda: string_3x3(9), (4, 8, 12),
         "3-input 3-output clamped string, linear elements"),
        ("pendulum_lqr", pendulum_loop, pendulum_loop, (2, 3, 4),
         "MJCF triple pendulum under LQR"),
        ("mjcf_building", mjcf_building, mjcf_building, (4, 6, 10),
         "MJCF building, MuJoCo linearisation"),
        ("integrator_drive", integrator_drive, integrator_drive, (2, 3, 5),
         "two-inertia drive with an integrator"),
        ("unstable", unstable_plant, unstable_plant, (2, 3, 4),
         "1/((s-1)(s+2)(s+3)) with actuator and sensor"),
        ("delay_pade", delay_pade, delay_pade, (1, 2, 3),
         "second-order lag with a Pade dead time"),
    ]


def suite(fast: bool = False, *, seed: int = 0, names: list[str] | None = None
          ) -> list[SuiteEntry]:
    """Every suite system with its three reduced orders.

    Parameters
    ----------
    fast : bool
        Smaller sizes (heat 12 nodes, beam 4 elements, chain 8 masses, 10 real poles, random
        systems of 10 states, string 9 elements), for tests.
    seed : int
        Seed of the random systems (the 2x2 one uses ``seed + 1``).
    names : list of str, optional
        Build only these systems.

    Returns
    -------
    list of SuiteEntry

    Examples
    --------
    >>> [(e.name, e.system.nstates) for e in suite(fast=True, names=["heat1d", "chain"])]
    [('heat1d', 12), ('chain', 16)]
    """
    specs = _specs(seed)
    known = [s[0] for s in specs]
    if names is not None:
        unknown = sorted(set(names) - set(known))
        if unknown:
            raise ValueError(f"names {unknown} are not suite systems; choose from {known}")
        specs = [s for s in specs if s[0] in names]
    out = []
    for name, full, small, orders, source in specs:
        sys = (small if fast else full)()
        out.append(SuiteEntry(name=name, system=sys, orders=orders, source=source))
    return out
