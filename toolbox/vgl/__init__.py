"""Value-gradient learning, batched over runs: DHP, VGL(lambda), NSVGL(lambda), SNVGL(lambda) and
paper III's critic-only optimal-torque learner.

One module per algorithm, each written once against the array namespace of :mod:`toolbox.xp`
with its config dataclass: :mod:`~toolbox.vgl.vgl` (Fairbank & Alonso's VGL(lambda),
actor-critic), :mod:`~toolbox.vgl.dhp` (VGL(0)), :mod:`~toolbox.vgl.nsvgl` (paper VI: one-step
and n-step critics, online), :mod:`~toolbox.vgl.snvgl` (paper VII: single critic, control from the
optimality condition), :mod:`~toolbox.vgl.torque` (paper III). Shared: :mod:`~toolbox.vgl.common`
(the agent template, the eager runner, the training loop, divergence),
:mod:`~toolbox.vgl.engine_casadi` (the compiled runner, the default where the plant is
traceable), :mod:`~toolbox.vgl.tasks` (plants), :mod:`~toolbox.vgl.references` (computed-torque
and LQR trackers), :mod:`~toolbox.vgl.io`.

Examples
--------
>>> from toolbox.vgl import make_agent, tasks
>>> from toolbox.vgl.common import train
>>> agent = make_agent("vgl", tasks.make("diffdrive"), runs=2, seed=0, horizon=10)
>>> train(agent, 2).summary()["runs"]
2
"""

from __future__ import annotations

from typing import Any

from toolbox import base
from toolbox.base import check_memory, tensor_bytes
from toolbox.vgl.dhp import DHP, DHPConfig
from toolbox.vgl.nsvgl import NSVGL, NSVGLConfig
from toolbox.vgl.snvgl import SNVGL, SNVGLConfig
from toolbox.vgl.torque import OptimalTorque, TorqueConfig
from toolbox.vgl.vgl import VGL, VGLConfig

ALGORITHMS: dict[str, tuple[type, type]] = {
    "dhp": (DHP, DHPConfig),
    "vgl": (VGL, VGLConfig),
    "nsvgl": (NSVGL, NSVGLConfig),
    "snvgl": (SNVGL, SNVGLConfig),
    "torque": (OptimalTorque, TorqueConfig),
}


def make_config(algo: str, **options: Any) -> Any:
    """The config dataclass of ``algo`` with ``options`` (unknown names refused).

    Examples
    --------
    >>> make_config("vgl", lam=0.5).lam
    0.5
    >>> make_config("dhp", lam=0.5)
    Traceback (most recent call last):
    ...
    ValueError: option lam=0.5 does not apply to dhp; allowed: batch, gamma, gradient_scale, ...
    """
    return base.make_config(ALGORITHMS, algo, **options)


def make_agent(algo: str, task: Any, *, runs: int = 1, seed: int = 0, config: Any = None,
               **options: Any) -> Any:
    """A batched agent of ``algo`` on ``task`` (``config``, or the defaults with ``options``).

    Examples
    --------
    >>> from toolbox.vgl import tasks
    >>> make_agent("snvgl", tasks.make("lq"), runs=3, net="linear").runs
    3
    """
    if config is None:
        config = make_config(algo, **options)
    elif options:
        raise ValueError(f"options {sorted(options)} given with config=; allowed: one of the two")
    elif algo not in ALGORITHMS:
        raise ValueError(f"algo={algo!r} is not known; allowed: {', '.join(ALGORITHMS)}")
    cls = ALGORITHMS[algo][0]
    if isinstance(runs, int) and runs > 1024:  # only a large batch is checked against memory
        one = cls(config, task, runs=1, seed=seed)
        check_memory("runs", runs, runs * tensor_bytes(one.state_dict()))
    return cls(config, task, runs=runs, seed=seed)


__all__ = ["ALGORITHMS", "DHP", "NSVGL", "SNVGL", "VGL", "DHPConfig", "NSVGLConfig",
           "OptimalTorque", "SNVGLConfig", "TorqueConfig", "VGLConfig", "make_agent",
           "make_config"]
