"""Control-engineering toolbox: model order reduction (HC-PE), MuJoCo plants and ADP.

The public API is listed in ``__all__`` (and by ``dir(toolbox)``); each name and sub-package is
imported only when first used (MuJoCo and torch are slow to import), so ``import toolbox``
stays fast.

Examples
--------
>>> import control, toolbox
>>> g = control.tf([1, 4], [1, 6, 11, 6])
>>> gr = toolbox.reduce_model(g, 2)
>>> gr.den[0][0].size
3
>>> "reduce_model" in dir(toolbox) and "linearize" in dir(toolbox)
True
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: public function -> the module that defines it
_LAZY = {
    "reduce_model": "toolbox.mor.reduce",
    "compare": "toolbox.mor.compare",
    "linearize": "toolbox.sim.linearize",
    "linearize_discrete": "toolbox.sim.linearize",
}

#: sub-packages reachable as attributes (``toolbox.adp``...)
_PACKAGES = ("adp", "mazes", "mor", "nets", "planning", "sim", "vgl")

__all__ = ["__version__", "adp", "compare", "linearize", "linearize_discrete", "mazes", "mor",
           "nets", "planning", "reduce_model", "sim", "vgl"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    if name in _PACKAGES:
        return importlib.import_module(f"toolbox.{name}")
    raise AttributeError(f"module 'toolbox' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
