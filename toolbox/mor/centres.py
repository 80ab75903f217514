"""Cluster centres for a group of poles: inverse distance measure (IDM) and two modified forms.

For real poles ``p_1..p_k`` (one sign, ordered by ``|p|`` from the most dominant, the slowest,
``p_1``) the IDM centre is the harmonic mean ``k / sum(1/p_i)``. The two other rules lean toward
the dominant pole:

* ``"modified"`` (after Vishwakarma, 2011): start from the least dominant pole and repeatedly
  take the two-point IDM of the next more dominant pole and the running centre. ``p_1`` ends
  with weight 1/2 in ``1/c``, ``p_2`` with 1/4, and so on.
* ``"improved"`` (the dissertation's "improved modified" centre, the default): start from the
  IDM of the whole cluster and take the two-point IDM of ``p_1`` and the running centre
  ``k - 1`` times, so ``p_1`` ends with weight ``1 - (1 - 1/k) / 2**(k-1)`` in ``1/c``: the
  centre stays near the cluster's dominant pole and the other members only nudge it.

For complex pairs ``a_i +/- j b_i`` each rule is applied to the real parts and to the imaginary
parts separately (the pairs ordered by modulus), giving ``A +/- jB``.

``"improved"`` is the default because it is the rule the seed describes and it reproduces the
seed's published figure: on the building model at order 6 (t = 0..20 s, 2001 points) HC-PE-PA
gives 1.764e-09 against the seed's 1.758e-09, where IDM gives 8.68e-09 and ``"modified"``
3.01e-09 (``reports/mor_scale.md``, fidelity section).
"""

from __future__ import annotations

import numpy as np

CENTRES = ("idm", "modified", "improved")


def _idm(values: np.ndarray) -> float:
    return values.size / np.sum(1.0 / values)


def _modified(values_by_dominance: np.ndarray) -> float:
    c = values_by_dominance[-1]
    for v in values_by_dominance[-2::-1]:
        c = 2.0 / (1.0 / v + 1.0 / c)
    return c


def _improved(values_by_dominance: np.ndarray) -> float:
    c = _idm(values_by_dominance)
    p1 = values_by_dominance[0]
    for _ in range(values_by_dominance.size - 1):
        c = 2.0 / (1.0 / p1 + 1.0 / c)
    return c


def cluster_centre(poles: np.ndarray, rule: str = "idm") -> complex:
    """Centre of a cluster of real poles, or of complex poles given by their upper members.

    Examples
    --------
    >>> cluster_centre(np.array([-1.0, -2.0, -10.0]))
    (-1.875+0j)
    >>> round(cluster_centre(np.array([-1.0, -2.0, -10.0]), "modified").real, 4)
    -1.5385
    >>> round(cluster_centre(np.array([-1.0, -2.0, -10.0]), "improved").real, 4)
    -1.1321
    """
    poles = np.asarray(poles, dtype=complex)
    if rule not in CENTRES:
        raise ValueError(f"center must be one of {CENTRES}, got {rule!r}")
    if poles.size == 1:
        return complex(poles[0])
    order = np.argsort(np.abs(poles))
    poles = poles[order]
    f = {"idm": _idm, "modified": _modified, "improved": _improved}[rule]
    re = f(poles.real)
    im = f(poles.imag) if np.all(poles.imag > 0) else 0.0
    return complex(re, im)
