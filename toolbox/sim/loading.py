"""Open a plant's MJCF by name (shipped in ``toolbox.mjcf``) or by file path, with parameters.

Parameters of a named plant are those of its analytic twin ``toolbox.models.<name>``; they are
written into the ``mujoco.MjSpec`` by the twin's ``apply_to_spec`` before compiling, so the MuJoCo
model and the equations always carry the same numbers.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from types import ModuleType

import mujoco
import numpy as np

from toolbox import mjcf


def known_plants() -> tuple[str, ...]:
    """Names accepted by :func:`load_model`.

    Examples
    --------
    >>> "triple_pendulum" in known_plants()
    True
    """
    return mjcf.names()


def twin(name: str) -> ModuleType | None:
    """The analytic twin module ``toolbox.models.<name>``, or ``None`` if the plant has none.

    Examples
    --------
    >>> twin("cartpole").STATES[:2]
    ('x', 'theta')
    """
    try:
        return importlib.import_module(f"toolbox.models.{name}")
    except ModuleNotFoundError:
        return None


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


def _is_path(plant: str | os.PathLike) -> bool:
    text = os.fspath(plant)
    return isinstance(plant, os.PathLike) or text.endswith(".xml") or os.sep in text


def load_spec(plant: str | os.PathLike, **params: float) -> mujoco.MjSpec:
    """Parse ``plant`` (a known name or an MJCF file path) into a ``mujoco.MjSpec``.

    Parameters
    ----------
    plant : a name from :func:`known_plants` or the path of an MJCF file.
    **params : parameters of the plant's analytic twin (e.g. ``m1=0.4`` for the triple pendulum);
        only for named plants.

    Examples
    --------
    >>> load_spec("cartpole", m=0.2).body("pole").mass
    0.2
    """
    if _is_path(plant):
        path = Path(plant)
        if params:
            raise TypeError(f"parameters {sorted(params)} need a named plant; {str(path)!r} is a "
                            "file (edit the file instead)")
        if not path.is_file():
            raise ValueError(f"plant {str(path)!r}: no such MJCF file")
        try:
            return mujoco.MjSpec.from_file(str(path))
        except ValueError as exc:
            raise ValueError(f"MJCF file {str(path)!r} could not be parsed: {_one_line(exc)}") from None
    if plant not in known_plants():
        raise ValueError(f"plant {plant!r} is not known; known plants: {', '.join(known_plants())}"
                         " (or give the path of an MJCF file)")
    spec = mjcf.load_spec(plant)
    if params:
        model = twin(plant)
        if model is None:
            raise TypeError(f"plant {plant!r} takes no parameters; got {sorted(params)}")
        model.apply_to_spec(spec, model.params(**params))
    return spec


def compile_spec(spec: mujoco.MjSpec, source: str) -> mujoco.MjModel:
    """Compile ``spec``, naming ``source`` in the error if MuJoCo refuses it.

    Examples
    --------
    >>> compile_spec(load_spec("cartpole"), "cartpole").nu
    1
    """
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ValueError(f"MJCF model {source!r} does not compile: {_one_line(exc)}") from None
    check_physical(model, source)
    return model


def check_physical(model: mujoco.MjModel, source: str) -> None:
    """Refuse a model MuJoCo compiles but physics does not allow, naming the element.

    The time step must be positive; joint damping, stiffness, friction loss and armature, and
    tendon damping and stiffness, non-negative (MuJoCo itself refuses non-positive masses and
    inertias of moving bodies).

    Examples
    --------
    >>> spec = load_spec("cartpole")
    >>> spec.joint("theta").damping = [-0.5, 0.0, 0.0]
    >>> compile_spec(spec, "cartpole")
    Traceback (most recent call last):
    ...
    ValueError: MJCF model 'cartpole': joint 'theta' has damping -0.5; allowed: >= 0
    """
    if not model.opt.timestep > 0:
        raise ValueError(f"MJCF model {source!r}: option timestep={model.opt.timestep:g}; "
                         "allowed: > 0")
    dof_joint = [model.joint(int(j)).name or f"joint{j}" for j in model.dof_jntid]
    tendons = [model.tendon(t).name or f"tendon{t}" for t in range(model.ntendon)]
    checks = [("joint", dof_joint, "damping", model.dof_damping),
              ("joint", dof_joint, "frictionloss", model.dof_frictionloss),
              ("joint", dof_joint, "armature", model.dof_armature),
              ("joint", [model.joint(j).name or f"joint{j}" for j in range(model.njnt)],
               "stiffness", model.jnt_stiffness),
              ("tendon", tendons, "damping", _per_tendon(model.tendon_damping, model.ntendon)),
              ("tendon", tendons, "stiffness",
               _per_tendon(model.tendon_stiffness, model.ntendon))]
    for kind, names, attribute, values in checks:
        for name, value in zip(names, values):
            if value < 0:
                raise ValueError(f"MJCF model {source!r}: {kind} {name!r} has {attribute} "
                                 f"{value:g}; allowed: >= 0")


def _per_tendon(values: np.ndarray, n: int) -> list[float]:
    """The smallest of each tendon's entries (MuJoCo keeps one or more per tendon)."""
    flat = np.asarray(values, dtype=float).ravel()
    width = flat.size // n if n else 0
    return [float(flat[t * width:(t + 1) * width].min()) for t in range(n)]


def load_model(plant: str | os.PathLike, **params: float) -> mujoco.MjModel:
    """Compile ``plant`` (a known name or an MJCF file path) into a ``mujoco.MjModel``.

    Examples
    --------
    >>> round(float(load_model("cartpole", m=0.2).body("pole").mass[0]), 3)
    0.2
    """
    return compile_spec(load_spec(plant, **params), os.fspath(plant))
