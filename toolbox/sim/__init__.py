"""MuJoCo side of the plants: loading MJCF by name, linearisation, dm_control environments.

Examples
--------
>>> from toolbox.sim import load_model
>>> load_model("cartpole").nq
2
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["known_plants", "load_model", "load_spec"]


def __getattr__(name: str) -> Any:
    # imported on first use: MuJoCo reads MUJOCO_GL once, when it is imported, and
    # ``toolbox.sim.video`` chooses the backend just before (``--render``)
    if name in __all__:
        return getattr(importlib.import_module("toolbox.sim.loading"), name)
    raise AttributeError(f"module 'toolbox.sim' has no attribute {name!r}")
