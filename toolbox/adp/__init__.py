"""Adaptive dynamic programming, HDP family, batched over independent runs (torch).

One module per algorithm, each readable top to bottom with its config dataclass:
:mod:`~toolbox.adp.adhdp` (Si & Wang), :mod:`~toolbox.adp.hdp` (classic, with a model network),
:mod:`~toolbox.adp.hdp_lambda` (paper IV), :mod:`~toolbox.adp.nshdp` (paper V),
:mod:`~toolbox.adp.grhdp` (He, Ni & Fu). Shared: :mod:`~toolbox.adp.returns` (lambda-returns),
:mod:`~toolbox.adp.runner` (the batched loop), :mod:`~toolbox.adp.noise`,
:mod:`~toolbox.adp.tasks` (plants and their registry), :mod:`~toolbox.adp.io` (save/load).

Examples
--------
>>> from toolbox.adp import make_agent, tasks, runner
>>> task = tasks.make("cartpole")
>>> agent = make_agent("adhdp", task, runs=2, seed=0)
>>> runner.train(agent, task, runs=2, seed=0, success_steps=20, max_trials=3).trials.shape
(2,)
"""

from __future__ import annotations

from typing import Any

from toolbox import base
from toolbox.adp.adhdp import ADHDP, ADHDPConfig
from toolbox.adp.common import check_positive
from toolbox.adp.grhdp import GrHDP, GrHDPConfig
from toolbox.adp.hdp import HDP, HDPConfig
from toolbox.adp.hdp_lambda import HDPLambda, HDPLambdaConfig
from toolbox.adp.nshdp import NSHDP, NSHDPConfig
from toolbox.base import check_memory, tensor_bytes

ALGORITHMS: dict[str, tuple[type, type]] = {
    "adhdp": (ADHDP, ADHDPConfig),
    "hdp": (HDP, HDPConfig),
    "hdp-lambda": (HDPLambda, HDPLambdaConfig),
    "nshdp": (NSHDP, NSHDPConfig),
    "grhdp": (GrHDP, GrHDPConfig),
}


def make_config(algo: str, **options: Any) -> Any:
    """The config dataclass of ``algo`` with ``options`` (unknown names refused).

    Examples
    --------
    >>> make_config("nshdp", lam=0.5).lam
    0.5
    >>> make_config("adhdp", lam=0.5)
    Traceback (most recent call last):
    ...
    ValueError: option lam=0.5 does not apply to adhdp; allowed: actor_cycles, actor_tol, alpha, ...
    """
    return base.make_config(ALGORITHMS, algo, **options)


def make_agent(algo: str, task: Any, *, runs: int, seed: int, config: Any = None,
               **options: Any) -> Any:
    """A batched agent of ``algo`` for ``task`` (``config`` or ``options`` set its parameters).

    Examples
    --------
    >>> from toolbox.adp import tasks
    >>> make_agent("hdp-lambda", tasks.make("lq2"), runs=3, seed=0, approximator="lq").runs
    3
    """
    config = config if config is not None else make_config(algo, **options)
    if algo not in ALGORITHMS:
        raise ValueError(f"algo={algo!r} is not known; allowed: {', '.join(ALGORITHMS)}")
    cls = ALGORITHMS[algo][0]
    check_positive("runs", runs, integer=True)
    extra = {"reward_grad_u": task.reward_grad_u} if algo == "hdp" else {}
    if runs > 1024:  # a run's weights are small: only a large batch is checked against memory
        one = cls(config, task.obs_dim, task.act_dim, 1, seed, **extra)
        check_memory("runs", runs, runs * tensor_bytes(one.state_dict()))
    return cls(config, task.obs_dim, task.act_dim, runs, seed, **extra)


__all__ = ["ALGORITHMS", "make_agent", "make_config"]
