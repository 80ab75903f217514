"""Linear benchmark models for model order reduction, loaded from the files in ``data/``.

Provenance of each file is in ``data/PROVENANCE.md``:

* ``building``: SLICOT "build" (Los Angeles University Hospital), 48 states, SISO;
* ``g8``: the classic 8th-order G8(s) with denominator (s+1)(s+2)...(s+8);
* ``g10``: a 10th-order candidate for the dissertation's G10(s) (not confirmed).
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources

import control
import numpy as np

NAMES = ("building", "g8", "g10")


@cache
def _literature() -> dict[str, dict]:
    text = resources.files("toolbox.models").joinpath("data/literature_systems.json").read_text()
    return {s["id"]: s for s in json.loads(text)["systems"] if "num" in s}


def building_hsv() -> np.ndarray:
    """Hankel singular values of the SLICOT building stored with the data (square-root method)."""
    with resources.files("toolbox.models").joinpath("data/build.npz").open("rb") as f:
        return np.load(f)["hsv"]


def load(name: str) -> control.StateSpace | control.TransferFunction:
    """Return a named benchmark: ``building`` as StateSpace, ``g8``/``g10`` as TransferFunction.

    Examples
    --------
    >>> load("building").nstates
    48
    >>> float(control.dcgain(load("g8")))
    1.0
    """
    if name == "building":
        with resources.files("toolbox.models").joinpath("data/build.npz").open("rb") as f:
            d = np.load(f)
            return control.ss(d["A"], d["B"], d["C"], d["D"], inputs="u", outputs="y",
                              name="building")
    key = {"g8": "G8", "g10": "G10_candidate"}.get(name)
    if key is None:
        raise ValueError(f"model must be one of {NAMES} or a .npz/.json file, got {name!r}")
    s = _literature()[key]
    return control.tf(s["num"], s["den"], inputs="u", outputs="y", name=name)


def load_file(path: str) -> control.StateSpace | control.TransferFunction:
    """Load a ``.json`` model file holding ``num`` and ``den`` (highest power first; nested lists
    for MIMO). State-space ``.npz`` files (A, B, C, D, E) are read by
    :func:`toolbox.mor.system.from_arrays`, which also handles a descriptor ``E``.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "g.json")
    >>> _ = open(p, "w").write('{"num": [1], "den": [1, 2]}')
    >>> load_file(p).poles()
    array([-2.+0.j])
    """
    if path.endswith(".json"):
        with open(path) as f:
            spec = json.load(f)
        if not isinstance(spec, dict) or "num" not in spec or "den" not in spec:
            raise ValueError(f"model file {path!r} must hold an object with 'num' and 'den'")
        return control.tf(spec["num"], spec["den"])
    raise ValueError(f"model file {path!r}: load_file reads .json (num, den) files; read a .npz "
                     "(A, B, C, D, E) with toolbox.mor.system.from_arrays")
