"""Large sparse linear systems built from physics, for model reduction at scale.

Every builder returns a :class:`LargeModel`: ``E x' = A x + B u``, ``y = C x + D u`` with
scipy.sparse ``A`` and ``E`` (``E`` is ``None`` for the identity), dense ``B``, ``C``, ``D``,
and the physical data a test needs to check the model against a closed form.

* :func:`heat_plate`: 2-D heat equation on a rectangle, Dirichlet edges, five-point finite
  differences; a heater patch in, the mean temperature of a sensor patch out.
* :func:`kirchhoff_plate`: a simply supported Kirchhoff plate, the biharmonic operator as the
  square of the five-point Laplacian (mass and stiffness matrices of a second-order model),
  light Rayleigh damping, first-order form; a point force in, a displacement out.
* :func:`spring_network`: a 2-D lattice of random masses joined by random springs, the edge
  masses tied to the ground, Rayleigh damping; a force in, a displacement out.
* :func:`fe_heat`: the 2-D heat equation by bilinear finite elements on a rectangular mesh,
  a descriptor system with the consistent mass matrix as ``E``.

:func:`suite` lists the systems of ``benchmarks/mor_large.py`` (``fast=True``: small sizes).

Examples
--------
>>> from toolbox.models import mor_large
>>> m = mor_large.heat_plate(20, 20)
>>> m.n, m.B.shape, m.C.shape, m.E is None
(400, (400, 1), (1, 400), True)
>>> [x.name for x in mor_large.suite(fast=True)]
['heat2d_1e4', 'heat2d_1e5', 'plate', 'springs', 'fe_heat']
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

__all__ = ["LargeModel", "fe_heat", "heat_plate", "kirchhoff_plate", "spring_network", "suite"]


@dataclass
class LargeModel:
    """A sparse descriptor system ``E x' = A x + B u``, ``y = C x + D u``.

    Attributes
    ----------
    name : str
        Short name (the report's row label).
    A, E : scipy.sparse.csr_array
        System and descriptor matrices (``E`` is ``None`` for the identity).
    B, C, D : np.ndarray
        Input ``(n, m)``, output ``(p, n)`` and feedthrough ``(p, m)`` matrices.
    description : str
        One line for the report.
    physics : dict
        Parameters of the physical model (for the checks against closed forms).
    """

    name: str
    A: sp.csr_array
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: sp.csr_array | None = None
    description: str = ""
    physics: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def dense(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(E^-1 A, E^-1 B, C, D)`` as dense arrays (small models only).

        Examples
        --------
        >>> A, B, C, D = fe_heat(6, 5).dense()
        >>> A.shape, B.shape
        ((30, 30), (30, 1))
        """
        A, B = self.A.toarray(), self.B
        if self.E is not None:
            E = self.E.toarray()
            A, B = np.linalg.solve(E, A), np.linalg.solve(E, B)
        return A, B, self.C.copy(), self.D.copy()


def _check(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _laplacian_1d(n: int, h: float) -> sp.csr_array:
    """Second difference with Dirichlet ends, ``(n, n)``, divided by ``h**2``."""
    return sp.diags_array([np.ones(n - 1), -2.0 * np.ones(n), np.ones(n - 1)],
                          offsets=[-1, 0, 1], format="csr") / h ** 2


def _laplacian_2d(nx: int, ny: int, hx: float, hy: float) -> sp.csr_array:
    """Five-point Laplacian on an ``nx`` by ``ny`` interior grid (x fastest)."""
    return sp.csr_array(sp.kronsum(_laplacian_1d(nx, hx), _laplacian_1d(ny, hy), format="csr"))


def _patch(x: np.ndarray, y: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Indicator (x fastest) of the grid nodes inside ``box = (x0, x1, y0, y1)``."""
    X, Y = np.meshgrid(x, y)  # rows: y, columns: x, so ravel() runs x fastest
    inside = (X >= box[0]) & (X <= box[1]) & (Y >= box[2]) & (Y <= box[3])
    return inside.ravel().astype(float)


def _nearest(x: np.ndarray, y: np.ndarray, at: tuple[float, float]) -> int:
    return int(np.argmin(np.abs(y - at[1]))) * x.size + int(np.argmin(np.abs(x - at[0])))


def heat_plate(nx: int = 100, ny: int = 100, *, alpha: float = 1.0, lx: float = 1.0,
               ly: float = 1.0) -> LargeModel:
    """2-D heat plate ``T_t = alpha (T_xx + T_yy) + q u`` by five-point finite differences.

    Dirichlet edges (``T = 0``), ``nx * ny`` interior nodes; the input heats the patch
    ``[0.1, 0.3] lx x [0.1, 0.3] ly`` at unit rate per unit area, the output is the mean
    temperature of the patch ``[0.6, 0.8] lx x [0.6, 0.8] ly``. The slowest pole tends to
    ``-alpha pi^2 (1/lx^2 + 1/ly^2)`` as the grid is refined.

    Examples
    --------
    >>> m = heat_plate(30, 30)
    >>> bool(abs(m.physics["slowest"] / -(2 * np.pi ** 2) - 1) < 1e-2)
    True
    """
    nx, ny = _check("nx", nx, 3), _check("ny", ny, 3)
    hx, hy = lx / (nx + 1), ly / (ny + 1)
    x, y = hx * np.arange(1, nx + 1), hy * np.arange(1, ny + 1)
    A = sp.csr_array(alpha * _laplacian_2d(nx, ny, hx, hy))
    b = _patch(x, y, (0.1 * lx, 0.3 * lx, 0.1 * ly, 0.3 * ly))
    c = _patch(x, y, (0.6 * lx, 0.8 * lx, 0.6 * ly, 0.8 * ly))
    slowest = -alpha * ((2 / hx * np.sin(np.pi * hx / (2 * lx))) ** 2
                        + (2 / hy * np.sin(np.pi * hy / (2 * ly))) ** 2)
    return LargeModel(
        name=f"heat2d_{nx}x{ny}", A=A, B=b[:, None], C=(c / c.sum())[None, :],
        D=np.zeros((1, 1)),
        description=f"2-D heat plate, finite differences {nx}x{ny} ({nx * ny} states)",
        physics={"alpha": alpha, "lx": lx, "ly": ly, "slowest": float(slowest)})


def kirchhoff_plate(nx: int = 70, ny: int = 70, *, lx: float = 1.0, ly: float = 1.0,
                    rigidity: float = 1.0, mass: float = 1.0, zeta: float = 0.02
                    ) -> LargeModel:
    """Simply supported Kirchhoff plate ``m w_tt + c w_t + D lap(lap(w)) = f u``.

    The biharmonic operator is the square of the five-point Dirichlet Laplacian, which is
    exactly the simply supported plate on the grid (its eigenvectors are the plate's sine
    modes). Mass ``M = mass * h_x h_y I``, stiffness ``K = rigidity * h_x h_y L^2``, Rayleigh
    damping ``C = a M + b K`` with damping ratio ``zeta`` at the first two distinct
    frequencies; first-order form ``x = [w; w_t]``, ``E = blkdiag(I, M)``. A unit point force
    at ``(0.3 lx, 0.4 ly)``, the displacement at ``(0.7 lx, 0.6 ly)`` out. The first natural
    frequency tends to ``pi^2 (1/lx^2 + 1/ly^2) sqrt(rigidity / mass)``.

    Examples
    --------
    >>> m = kirchhoff_plate(12, 10)
    >>> m.n, m.E is not None
    (240, True)
    """
    nx, ny = _check("nx", nx, 3), _check("ny", ny, 3)
    hx, hy = lx / (nx + 1), ly / (ny + 1)
    x, y = hx * np.arange(1, nx + 1), hy * np.arange(1, ny + 1)
    N = nx * ny
    L = _laplacian_2d(nx, ny, hx, hy)
    area = hx * hy
    K = sp.csr_array(rigidity * area * (L @ L))
    lam1 = ((2 / hx * np.sin(np.pi * hx / (2 * lx))) ** 2
            + (2 / hy * np.sin(np.pi * hy / (2 * ly))) ** 2)
    lam2 = min((2 / hx * np.sin(np.pi * hx / lx)) ** 2
               + (2 / hy * np.sin(np.pi * hy / (2 * ly))) ** 2,
               (2 / hx * np.sin(np.pi * hx / (2 * lx))) ** 2
               + (2 / hy * np.sin(np.pi * hy / ly)) ** 2)
    w1, w2 = (np.sqrt(rigidity / mass) * lam for lam in (lam1, lam2))
    a, b = 2 * zeta * w1 * w2 / (w1 + w2), 2 * zeta / (w1 + w2)
    eye = sp.eye_array(N, format="csr")
    A = sp.block_array([[None, eye], [-K, -(a * mass * area * eye + b * K)]], format="csr")
    E = sp.block_array([[eye, None], [None, mass * area * eye]], format="csr")
    B = np.zeros((2 * N, 1))
    B[N + _nearest(x, y, (0.3 * lx, 0.4 * ly)), 0] = 1.0
    C = np.zeros((1, 2 * N))
    C[0, _nearest(x, y, (0.7 * lx, 0.6 * ly))] = 1.0
    return LargeModel(
        name=f"plate_{nx}x{ny}", A=sp.csr_array(A), B=B, C=C, D=np.zeros((1, 1)),
        E=sp.csr_array(E),
        description=f"Kirchhoff plate, simply supported, {nx}x{ny} nodes, zeta {zeta} "
                    f"({2 * N} states)",
        physics={"lx": lx, "ly": ly, "rigidity": rigidity, "mass": mass, "zeta": zeta,
                 "omega1": float(w1)})


def spring_network(nx: int = 50, ny: int = 50, *, zeta: float = 0.01, seed: int = 0,
                   uniform: bool = False) -> LargeModel:
    """A lattice of ``nx * ny`` masses joined by springs to their four neighbours.

    Masses are drawn from U(1, 2) and spring stiffnesses from U(0.5, 1.5) (seeded; all 1 with
    ``uniform=True``); the masses on the lattice's edge are tied to the ground by springs of
    the same law, so the network is grounded. Rayleigh damping ``C = a M + b K`` with damping
    ratio ``zeta`` at the lowest and the highest natural frequency estimate. First-order form
    with ``E = I`` (``M`` is diagonal). A unit force on the mass nearest ``(0.2, 0.3)``, the
    displacement of the mass nearest ``(0.8, 0.7)`` (lattice fractions) out.

    Examples
    --------
    >>> m = spring_network(5, 4)
    >>> m.n
    40
    """
    nx, ny = _check("nx", nx, 1), _check("ny", ny, 1)
    rng = np.random.default_rng(seed)
    N = nx * ny
    idx = np.arange(N).reshape(ny, nx)
    pairs = np.vstack([np.column_stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()]),
                       np.column_stack([idx[:-1, :].ravel(), idx[1:, :].ravel()])])
    m = np.ones(N) if uniform else rng.uniform(1.0, 2.0, N)
    k = np.ones(len(pairs)) if uniform else rng.uniform(0.5, 1.5, len(pairs))
    edge = np.zeros((ny, nx), dtype=int)  # ground springs per mass: one per missing neighbour
    edge[0, :] += 1
    edge[-1, :] += 1
    edge[:, 0] += 1
    edge[:, -1] += 1
    kg = np.ones(N) if uniform else rng.uniform(0.5, 1.5, N)
    i, j = pairs[:, 0], pairs[:, 1]
    K = sp.coo_array((np.concatenate([-k, -k]), (np.concatenate([i, j]), np.concatenate([j, i]))),
                     shape=(N, N)).tocsr()
    diag = np.bincount(i, k, N) + np.bincount(j, k, N) + kg * edge.ravel()
    K = sp.csr_array(K + sp.diags_array(diag))
    # lowest frequency of a uniform grounded lattice, highest from Gershgorin
    w_low = 2 * np.sqrt(k.min() / m.max()) * np.hypot(np.sin(np.pi / (2 * (nx + 1))),
                                                    np.sin(np.pi / (2 * (ny + 1))))
    w_high = np.sqrt(2 * diag.max() / m.min())
    a, b = 2 * zeta * w_low * w_high / (w_low + w_high), 2 * zeta / (w_low + w_high)
    minv = sp.diags_array(1.0 / m)
    eye = sp.eye_array(N, format="csr")
    A = sp.block_array([[None, eye], [-(minv @ K), -(a * eye + b * (minv @ K))]], format="csr")
    pos = lambda fx, fy: int(idx[round(fy * (ny - 1)), round(fx * (nx - 1))])
    B = np.zeros((2 * N, 1))
    B[N + pos(0.2, 0.3), 0] = 1.0 / m[pos(0.2, 0.3)]
    C = np.zeros((1, 2 * N))
    C[0, pos(0.8, 0.7)] = 1.0
    return LargeModel(
        name=f"springs_{nx}x{ny}", A=sp.csr_array(A), B=B, C=C, D=np.zeros((1, 1)),
        description=f"mass-spring-damper lattice {nx}x{ny}, random masses and springs "
                    f"(seed {seed}), zeta {zeta} ({2 * N} states)",
        physics={"masses": m, "K": K, "zeta": zeta, "rayleigh": (a, b)})


def fe_heat(nx: int = 100, ny: int = 100, *, alpha: float = 1.0, lx: float = 1.0,
            ly: float = 1.0) -> LargeModel:
    """2-D heat equation by bilinear (Q1) finite elements: ``M T' = -alpha K T + f u``.

    A uniform mesh of ``(nx + 1) x (ny + 1)`` rectangles with Dirichlet edges leaves
    ``nx * ny`` interior nodes. On a tensor mesh the Q1 matrices are Kronecker products of
    the 1-D linear-element ones, ``M = Mx (x) My`` and ``K = Kx (x) My + Mx (x) Ky``, so
    ``E = M`` is the consistent mass matrix (not diagonal). The input is a unit heat source
    on the patch ``[0.1, 0.3] lx x [0.1, 0.3] ly`` (load vector ``M 1_patch``), the output
    the mean nodal temperature of ``[0.6, 0.8] lx x [0.6, 0.8] ly``. The slowest pole tends
    to ``-alpha pi^2 (1/lx^2 + 1/ly^2)``.

    Examples
    --------
    >>> m = fe_heat(8, 6)
    >>> m.n, m.E.nnz > m.n
    (48, True)
    """
    nx, ny = _check("nx", nx, 3), _check("ny", ny, 3)
    hx, hy = lx / (nx + 1), ly / (ny + 1)
    x, y = hx * np.arange(1, nx + 1), hy * np.arange(1, ny + 1)

    def one_d(n: int, h: float) -> tuple[sp.csr_array, sp.csr_array]:
        e = np.ones(n - 1)
        M1 = sp.diags_array([e, 4 * np.ones(n), e], offsets=[-1, 0, 1], format="csr") * h / 6
        K1 = sp.diags_array([-e, 2 * np.ones(n), -e], offsets=[-1, 0, 1], format="csr") / h
        return M1, K1

    Mx, Kx = one_d(nx, hx)
    My, Ky = one_d(ny, hy)
    M = sp.csr_array(sp.kron(My, Mx, format="csr"))  # x fastest
    K = sp.csr_array(sp.kron(My, Kx, format="csr") + sp.kron(Ky, Mx, format="csr"))
    b = M @ _patch(x, y, (0.1 * lx, 0.3 * lx, 0.1 * ly, 0.3 * ly))
    c = _patch(x, y, (0.6 * lx, 0.8 * lx, 0.6 * ly, 0.8 * ly))
    return LargeModel(
        name=f"feheat_{nx}x{ny}", A=sp.csr_array(-alpha * K), B=b[:, None],
        C=(c / c.sum())[None, :], D=np.zeros((1, 1)), E=M,
        description=f"2-D heat, bilinear finite elements {nx}x{ny}, mass matrix as E "
                    f"({nx * ny} states)",
        physics={"alpha": alpha, "lx": lx, "ly": ly})


def suite(fast: bool = False, *, seed: int = 0) -> list[LargeModel]:
    """The systems of ``benchmarks/mor_large.py``; ``fast=True`` gives small sizes (still
    above the 1000 states where ``reduce_model`` keeps matrix inputs sparse).

    Full sizes: heat plates of 10^4 and 10^5 states (100 x 100 and 317 x 316), a 70 x 70
    Kirchhoff plate (9800 states), a 50 x 50 spring lattice (5000 states) and a 100 x 100
    finite-element heat plate (10^4 states).
    """
    if fast:
        shapes = {"heat2d_1e4": (34, 34), "heat2d_1e5": (45, 45), "plate": (24, 24),
                  "springs": (24, 24), "fe_heat": (34, 34)}
    else:
        shapes = {"heat2d_1e4": (100, 100), "heat2d_1e5": (317, 316), "plate": (70, 70),
                  "springs": (50, 50), "fe_heat": (100, 100)}
    out = [heat_plate(*shapes["heat2d_1e4"]), heat_plate(*shapes["heat2d_1e5"]),
           kirchhoff_plate(*shapes["plate"]), spring_network(*shapes["springs"], seed=seed),
           fe_heat(*shapes["fe_heat"])]
    for model, name in zip(out, shapes):
        model.name = name
    return out
