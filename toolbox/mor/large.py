"""Sparse, descriptor and file inputs of :func:`toolbox.reduce_model`.

A model can be given as matrices ``E x' = A x + B u``, ``y = C x + D u`` in any of these forms:

* a pyMOR ``LTIModel`` (continuous time, not parametric);
* a tuple ``(A, B, C)``, ``(A, B, C, D)`` or ``(A, B, C, D, E)``, or a dict with keys
  ``A, B, C`` and optionally ``D, E``, each a NumPy array or a ``scipy.sparse`` matrix;
* the path of a ``.mat`` file (``scipy.io.loadmat``: the format of the SLICOT and MOR Wiki
  benchmark collections, where ``A`` and ``E`` are stored sparse) or a ``.npz`` file
  (:func:`save_matrices` writes one, sparse matrices included) holding the same keys.

:func:`as_system` validates them once and decides how the model is reduced:

* ``n <= DENSE_MAX`` states and ``E`` absent or well conditioned (1-norm condition number at
  most :data:`E_COND_MAX`): the equivalent standard system ``(E^-1 A, E^-1 B, C, D)`` as a
  dense ``control.StateSpace``, which every method of ``reduce_model`` takes, with slycot's
  dense routines;
* otherwise a pyMOR ``LTIModel`` that keeps ``A`` sparse and ``E`` as a descriptor (never
  inverted), reduced by pyMOR's low-rank methods (see :mod:`toolbox.mor.baselines`).

A singular ``E`` (algebraic equations: a DAE) and second-order forms (``M, D, K``: the MOR
Wiki's mechanical models) are refused; write a second-order model in first-order form
``x = [q; q']``, ``E = blkdiag(I, M)``, ``A = [[0, I], [-K, -D]]`` first.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import control
import numpy as np
import scipy.io
import scipy.sparse as sps
import scipy.sparse.linalg as spla

__all__ = ["DENSE_MAX", "E_COND_MAX", "as_lti", "as_system", "is_matrix_input",
           "lti_to_statespace", "read_matrices", "save_matrices"]

#: Largest order converted to a dense ``control.StateSpace`` (the slycot/pyMOR crossover of
#: balanced truncation, measured in ``docs/mor.md``, section "Large and sparse models").
DENSE_MAX = 1000
#: A descriptor ``E`` is inverted for the dense path only when its 1-norm condition number
#: is at most this; above it the model stays in descriptor form.
E_COND_MAX = 1e8
KEYS = ("A", "B", "C", "D", "E")
#: Keys of second-order benchmark files (``M q'' + D q' + K q = B u``), which are refused.
SECOND_ORDER_KEYS = ("M", "K")
_SPARSE_PARTS = ("data", "indices", "indptr", "shape")


def is_matrix_input(obj: object) -> bool:
    """True for the matrix forms of this module (tuple, dict, file path, pyMOR ``LTIModel``).

    Examples
    --------
    >>> import control
    >>> is_matrix_input(([[-1.0]], [[1.0]], [[1.0]])), is_matrix_input(control.tf([1], [1, 1]))
    (True, False)
    """
    if isinstance(obj, (tuple, Mapping, str, os.PathLike)):
        return True
    return _is_lti(obj)


def _is_lti(obj: object) -> bool:
    try:
        from pymor.models.iosys import LTIModel
    except ImportError:  # pragma: no cover - pymor is a dependency
        return False
    return isinstance(obj, LTIModel)


def read_matrices(path: str | os.PathLike) -> dict[str, np.ndarray | sps.csc_array]:
    """The matrices ``A, B, C`` (and ``D, E`` when present) stored in a ``.mat`` or ``.npz`` file.

    Sparse matrices stay sparse. A ``.npz`` stores a sparse matrix ``K`` as the arrays
    ``K_data, K_indices, K_indptr, K_shape`` of its CSC form (as :func:`save_matrices` writes).

    Parameters
    ----------
    path : str or os.PathLike
        A ``.mat`` file (MATLAB 5 or 7; MATLAB 7.3/HDF5 files are not read) or a ``.npz`` file.

    Returns
    -------
    dict
        ``{"A": ..., "B": ..., "C": ..., ["D": ..., "E": ...]}``, unvalidated.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Another extension, a second-order file or a missing ``A``, ``B`` or ``C``; the message
        names the keys found and those allowed.

    Examples
    --------
    >>> import os, tempfile
    >>> import scipy.sparse as sps
    >>> path = os.path.join(tempfile.mkdtemp(), "m.npz")
    >>> save_matrices(path, A=-sps.eye(3), B=[[1.0], [0.0], [0.0]], C=[[0.0, 0.0, 1.0]])
    >>> sorted(read_matrices(path)), sps.issparse(read_matrices(path)["A"])
    (['A', 'B', 'C'], True)
    """
    path = os.fspath(path)
    if not path.endswith((".mat", ".npz")):
        raise ValueError(f"model file {path!r}: the extension must be .mat or .npz")
    if not os.path.exists(path):
        raise FileNotFoundError(f"model file {path!r} does not exist")
    if path.endswith(".mat"):
        try:
            raw = scipy.io.loadmat(path)
        except (ValueError, NotImplementedError) as exc:
            raise ValueError(f"model file {path!r} is not a readable MATLAB 5/7 .mat file "
                             f"({exc}); save it with -v7 (MATLAB 7.3 HDF5 is not read)") from None
        found = {k: v for k, v in raw.items() if not k.startswith("__")}
    else:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
        found = {}
        for key, value in arrays.items():
            stem, _, part = key.rpartition("_")
            if part in _SPARSE_PARTS and stem:
                continue
            found[key] = value
        for key in {k.rpartition("_")[0] for k in arrays if k.endswith("_indptr")}:
            parts = [f"{key}_{p}" for p in _SPARSE_PARTS]
            if not all(p in arrays for p in parts):
                raise ValueError(f"model file {path!r}: sparse matrix {key} needs the arrays "
                                 f"{parts}, found {sorted(k for k in arrays if k in parts)}")
            found[key] = sps.csc_array((arrays[parts[0]], arrays[parts[1]], arrays[parts[2]]),
                                       shape=tuple(int(s) for s in arrays[parts[3]]))
    return _select(found, f"model file {path!r}")


def _select(found: Mapping[str, Any], name: str) -> dict[str, Any]:
    keys = sorted(found)
    if any(k in found for k in SECOND_ORDER_KEYS) and "A" not in found:
        raise ValueError(f"{name}: keys {keys} look like a second-order model "
                         "(M q'' + D q' + K q = B u), which is not read; allowed keys are "
                         "A, B, C (required) and D, E (optional): write it in first-order form "
                         "E = blkdiag(I, M), A = [[0, I], [-K, -D]], B = [0; B], C = [Cp, Cv]")
    missing = [k for k in "ABC" if k not in found]
    if missing:
        raise ValueError(f"{name}: missing matrix {missing} (found keys {keys}); allowed keys "
                         "are A, B, C (required) and D, E (optional)")
    return {k: found[k] for k in KEYS if k in found and found[k] is not None}


def save_matrices(path: str | os.PathLike, **matrices: Any) -> None:
    """Write ``A, B, C`` (and ``D, E``) to a ``.npz`` or ``.mat`` file; sparse ones stay sparse.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "m.mat")
    >>> save_matrices(path, A=[[-1.0]], B=[[1.0]], C=[[2.0]])
    >>> float(read_matrices(path)["C"][0, 0])
    2.0
    """
    path = os.fspath(path)
    unknown = sorted(set(matrices) - set(KEYS))
    if unknown:
        raise ValueError(f"save_matrices: unknown matrix name(s) {unknown}; allowed {KEYS}")
    if path.endswith(".mat"):
        scipy.io.savemat(path, {k: (sps.csc_matrix(v) if sps.issparse(v) else np.asarray(v))
                                for k, v in matrices.items()})
        return
    if not path.endswith(".npz"):
        raise ValueError(f"save_matrices: path {path!r} must end in .npz or .mat")
    out: dict[str, np.ndarray] = {}
    for key, value in matrices.items():
        if sps.issparse(value):
            csc = sps.csc_array(value)
            out.update({f"{key}_data": csc.data, f"{key}_indices": csc.indices,
                        f"{key}_indptr": csc.indptr, f"{key}_shape": np.array(csc.shape)})
        else:
            out[key] = np.asarray(value)
    np.savez(path, **out)


def _matrix(key: str, value: object, name: str) -> np.ndarray | sps.csc_array:
    """One real, finite matrix: dense ``float`` 2-D array or sparse CSC."""
    if sps.issparse(value):
        mat = sps.csc_array(value)
        data = mat.data
    else:
        try:
            data = mat = np.asarray(value)
        except (ValueError, TypeError):
            raise TypeError(f"{name}: matrix {key} must be a numeric array or a scipy.sparse "
                            f"matrix, got {type(value).__name__}") from None
    if not (np.issubdtype(data.dtype, np.number) or data.dtype == bool):
        raise TypeError(f"{name}: matrix {key} must be numeric, got dtype {data.dtype}")
    if np.iscomplexobj(data) and np.any(data.imag != 0):
        raise ValueError(f"{name}: matrix {key} is complex; only real systems can be reduced")
    if not np.all(np.isfinite(np.real(data))):
        raise ValueError(f"{name}: matrix {key} has NaN or Inf entries; all entries must be "
                         "finite")
    if sps.issparse(mat):
        return sps.csc_array(mat.real.astype(float)) if np.iscomplexobj(data) else \
            mat.astype(float)
    if mat.ndim > 2:
        raise ValueError(f"{name}: matrix {key} has {mat.ndim} dimensions, need 2")
    return np.atleast_2d(np.real(mat).astype(float))


def _dense(mat: np.ndarray | sps.csc_array) -> np.ndarray:
    return mat.toarray() if sps.issparse(mat) else mat


def _condition(e: np.ndarray | sps.csc_array) -> float:
    """1-norm condition number of ``E`` (exact when dense, estimated when sparse); inf if
    singular."""
    if not sps.issparse(e):
        with np.errstate(all="ignore"):
            return float(np.linalg.cond(e, 1))
    try:
        lu = spla.splu(sps.csc_matrix(e))
    except RuntimeError:  # "Factor is exactly singular"
        return np.inf
    n = e.shape[0]
    inv = spla.LinearOperator((n, n), matvec=lu.solve, rmatvec=lambda x: lu.solve(x, trans="T"),
                              dtype=float)
    with np.errstate(all="ignore"):
        return float(spla.norm(e, 1) * spla.onenormest(inv))


def _validated(mats: Mapping[str, Any], name: str
               ) -> tuple[dict[str, np.ndarray | sps.csc_array], float | None]:
    """Check types, shapes and ``E``; return the matrices and ``cond(E)`` (None without E)."""
    out = {k: _matrix(k, mats[k], name) for k in KEYS if mats.get(k) is not None}
    a, b, c = out["A"], out["B"], out["C"]
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"{name}: A has shape {a.shape}; A must be square (n, n)")
    n = a.shape[0]
    if b.shape[0] != n or c.shape[1] != n:
        raise ValueError(f"{name}: inconsistent shapes A {a.shape}, B {b.shape}, C {c.shape}; "
                         "need A (n, n), B (n, m), C (p, n)")
    p, m = c.shape[0], b.shape[1]
    if "D" in out and out["D"].shape != (p, m):
        raise ValueError(f"{name}: D has shape {out['D'].shape}, need {(p, m)} (outputs of C "
                         "by inputs of B)")
    if "E" not in out:
        return out, None
    e = out["E"]
    if e.shape != (n, n):
        raise ValueError(f"{name}: E has shape {e.shape}, need {(n, n)} like A")
    cond = _condition(e)
    if not cond < 1.0 / np.finfo(float).eps:
        raise ValueError(f"{name}: the descriptor matrix E is singular (1-norm condition "
                         f"number {cond:.3g}): the model has algebraic equations; allowed is an "
                         "invertible E. Eliminate the algebraic states (solve their equations "
                         "and substitute) and pass A, B, C, D, E again")
    return out, cond


def _from_lti(lti: Any, name: str) -> dict[str, Any]:
    if lti.parametric:
        raise ValueError(f"{name}: the LTIModel is parametric ({lti.parameters}); allowed are "
                         "non-parametric models (fix the parameters with lti.with_(...) first)")
    if lti.sampling_time != 0:
        raise ValueError(f"{name}: the LTIModel is discrete-time (sampling_time="
                         f"{lti.sampling_time}); allowed here are continuous-time models")
    return {k: v for k, v in zip(KEYS, lti.to_abcde_matrices()) if v is not None}


def _collect(obj: object, name: str) -> dict[str, Any]:
    if isinstance(obj, (str, os.PathLike)):
        return read_matrices(obj)
    if _is_lti(obj):
        return _from_lti(obj, name)
    if isinstance(obj, Mapping):
        unknown = sorted(set(obj) - set(KEYS))
        if unknown:
            raise ValueError(f"{name}: unknown key(s) {unknown} (found keys {sorted(obj)}); "
                             f"allowed keys are A, B, C (required) and D, E (optional)")
        return _select(obj, name)
    if isinstance(obj, tuple):
        if not 3 <= len(obj) <= 5:
            raise ValueError(f"{name}: a tuple of {len(obj)} matrices; allowed are (A, B, C), "
                             "(A, B, C, D) and (A, B, C, D, E)")
        return {k: v for k, v in zip(KEYS, obj) if v is not None}
    raise TypeError(f"{name} must be a control.StateSpace or TransferFunction, a pyMOR LTIModel, "
                    "a tuple (A, B, C[, D[, E]]), a dict of those keys or a .mat/.npz path, got "
                    f"{type(obj).__name__}")


def as_lti(obj: object, *, name: str = "sys") -> Any:
    """The pyMOR ``LTIModel`` of a validated matrix input (sparse and descriptor form kept).

    Parameters
    ----------
    obj : tuple, dict, str, os.PathLike, pyMOR LTIModel or control.StateSpace
        See the module docstring.
    name : str
        How error messages name the argument.

    Returns
    -------
    pymor.models.iosys.LTIModel

    Examples
    --------
    >>> import scipy.sparse as sps
    >>> lti = as_lti((-2.0 * sps.eye(4), [[1.0]] * 4, [[1.0] * 4]))
    >>> lti.order, lti.dim_input, lti.dim_output
    (4, 1, 1)
    """
    from pymor.models.iosys import LTIModel

    if _is_lti(obj):
        _validated(_from_lti(obj, name), name)
        return obj
    if isinstance(obj, control.StateSpace):
        mats = {k: np.asarray(getattr(obj, k), dtype=float) for k in "ABCD"}
    else:
        mats = _collect(obj, name)
    mats, _ = _validated(mats, name)
    return LTIModel.from_matrices(*(mats.get(k) for k in KEYS))


def as_system(obj: object, *, name: str = "sys", dense_max: float = DENSE_MAX,
              e_cond_max: float = E_COND_MAX) -> Any:
    """Validate a matrix input and choose its path: a dense ``control.StateSpace`` or a pyMOR
    ``LTIModel``.

    Parameters
    ----------
    obj : tuple, dict, str, os.PathLike or pyMOR LTIModel
        See the module docstring.
    name : str
        How error messages name the argument.
    dense_max : int
        Largest order converted to a dense ``StateSpace`` (default :data:`DENSE_MAX`).
    e_cond_max : float
        Largest condition number of ``E`` inverted for the dense form (default
        :data:`E_COND_MAX`).

    Returns
    -------
    control.StateSpace or pymor.models.iosys.LTIModel
        A ``StateSpace`` ``(E^-1 A, E^-1 B, C, D)`` when ``n <= dense_max`` and ``E`` is absent
        or has a condition number at most ``e_cond_max``, else an ``LTIModel`` keeping ``E``.

    Raises
    ------
    TypeError, ValueError
        A bad matrix (name, shape, type, NaN, complex entries, singular ``E``); the message
        names the argument and what is allowed.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sps
    >>> ss = as_system({"A": -sps.eye(3), "B": np.ones((3, 1)), "C": np.ones((1, 3)),
    ...                 "E": 2.0 * sps.eye(3)})
    >>> type(ss).__name__, float(ss.A[0, 0])
    ('StateSpace', -0.5)
    >>> type(as_system((-sps.eye(3), np.ones((3, 1)), np.ones((1, 3))), dense_max=2)).__name__
    'LTIModel'
    """
    from pymor.models.iosys import LTIModel

    mats, cond = _validated(_collect(obj, name), name)
    n = mats["A"].shape[0]
    if n > dense_max or (cond is not None and cond > e_cond_max):
        if _is_lti(obj):
            return obj
        return LTIModel.from_matrices(*(mats.get(k) for k in KEYS))
    a, b, c = (_dense(mats[k]) for k in "ABC")
    d = _dense(mats["D"]) if "D" in mats else np.zeros((c.shape[0], b.shape[1]))
    if cond is not None:
        e = _dense(mats["E"])
        a, b = np.linalg.solve(e, a), np.linalg.solve(e, b)
    return control.ss(a, b, c, d, name=_name(obj))


def _name(obj: object) -> str | None:
    if isinstance(obj, (str, os.PathLike)):
        return os.path.splitext(os.path.basename(os.fspath(obj)))[0]
    if _is_lti(obj) and obj.name and obj.name != "LTIModel":
        return str(obj.name)
    return None


def lti_to_statespace(lti: Any, **labels: Any) -> control.StateSpace:
    """A small pyMOR ``LTIModel`` (a reduced model) as a dense standard ``control.StateSpace``.

    ``E`` (a projected ``W' E V`` when the reductor did not make it the identity) is solved
    away: ``(E^-1 A, E^-1 B, C, D)``.

    Examples
    --------
    >>> import numpy as np
    >>> from pymor.models.iosys import LTIModel
    >>> lti = LTIModel.from_matrices(np.array([[-2.0]]), np.array([[2.0]]), np.array([[1.0]]),
    ...                              E=np.array([[2.0]]))
    >>> lti_to_statespace(lti).A.tolist()
    [[-1.0]]
    """
    a, b, c, d, e = (None if m is None else _dense(np.asarray(m) if not sps.issparse(m) else m)
                     for m in lti.to_abcde_matrices())
    d = np.zeros((c.shape[0], b.shape[1])) if d is None else d
    if e is not None:
        a, b = np.linalg.solve(e, a), np.linalg.solve(e, b)
    return control.ss(a, b, c, d, **labels)
