"""The compiled engine of the on-line learners: glue that traces, compiles and maps cycle loops.

A learner (:class:`toolbox.adp.common.OnlineLearner`) writes each of its internal training loops
once, as a *cycle function* ``cycle(ns, w, data) -> (w_next, need)`` against the array namespace
of :mod:`toolbox.xp`. The eager engine runs it on batched torch tensors; this module traces it
with CasADi for one run and builds from the trace:

1. the *cycle*: one ``SX`` :class:`casadi.Function` (common subexpressions eliminated), run by
   CasADi's virtual machine and, once the loop has been called :data:`NATIVE_AFTER` times,
   compiled to C by gcc and cached on disk (:func:`native`; the virtual machine stays where gcc
   fails): about 2.7 times faster on the ADHDP actor's cycle, and the same numbers;
2. a *loop*: chunks of 1, 1, 2, 4, 8, 8, ... cycles (:func:`chunk_sizes`) chained in an ``MX``
   function, each chunk behind a conditional that runs it only
   while the run still needs cycles (the ``need`` of the chunk's last cycle): the early exit of
   the torch loop, per run, inside compiled code. A run whose error is below the tolerance takes
   no step, so its weights stay as they are and its later cycles would be no-ops too; the loop
   therefore costs the cycles a run actually needs, rounded up to the chunk;
3. the loop mapped over the ``R`` runs: one call per learner loop and time step, the weights and
   data passed as ``(n, R)`` columns.

Compiled loops are cached per learner class, configuration, loop name and data shapes, so two
agents of one configuration (the cells of a sweep, the tests) compile once. Nothing here knows an
algorithm: the equations are the learners' (``grep`` finds no activation and no error formula here).

Examples
--------
>>> import torch
>>> from toolbox.xp import TORCH
>>> def halve(ns, w, data):            # halve w until w^2 / 2 <= 0.01
...     need = ns.step(0.5 * w * w - 0.01)
...     return w - 0.5 * need * w, need
>>> loop = compiled_loop(("doc", "halve"), halve, 1, [], cycles=50, chunk=4)
>>> loop.run(torch.tensor([[[1.0]], [[0.05]]], dtype=torch.float64), [],
...          torch.tensor([True, True]))[:, 0, 0].tolist()
[0.125, 0.05]
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import torch

from toolbox.xp import CASADI

#: the engines an on-line learner's ``engine`` field may name (the first is the default)
ENGINES = ("casadi", "torch")
#: the algorithms that run on either engine (every on-line HDP learner)
ALGOS = ("adhdp", "hdp", "hdp-lambda", "nshdp", "grhdp")
#: the longest compiled chunk (see :func:`chunk_sizes`)
CHUNK = 8
#: compile each loop's cycle to C with gcc (:func:`native`; ``TOOLBOX_ADP_JIT=0`` turns it off,
#: and a failed compile falls back to CasADi's SX virtual machine)
JIT = os.environ.get("TOOLBOX_ADP_JIT", "1") != "0"
#: a loop runs its cycle as C from this call on: a short run (a test, a doctest) never waits for
#: gcc, a long one (a table cell, a dm_control run) pays it once, against thousands of calls
NATIVE_AFTER = 100

#: one cycle: ``(ns, w, data) -> (w_next, need)``, ``need`` 1 where the run stepped
Cycle = Callable[[Any, Any, Sequence[Any]], tuple[Any, Any]]

_CACHE: dict[Any, CompiledLoop] = {}


def check_engine(engine: Any) -> None:
    """Refuse an unknown ``engine`` naming the allowed ones.

    Examples
    --------
    >>> check_engine("cuda")
    Traceback (most recent call last):
    ...
    ValueError: engine='cuda' is not known; allowed: casadi, torch
    """
    if engine not in ENGINES:
        raise ValueError(f"engine={engine!r} is not known; allowed: {', '.join(ENGINES)}")


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "toolbox" / "adp-cycles"


def native(fn: ca.Function) -> ca.Function:
    """``fn`` compiled to C by gcc (-O2) and loaded, or ``fn`` itself where that fails.

    The shared library is kept in ``$XDG_CACHE_HOME/toolbox/adp-cycles`` under the hash of the
    generated source, so a configuration compiles once per machine, not once per process. The
    compiled function computes what CasADi's virtual machine computes, in the same order
    (``tests/test_adp_engine.py``); gcc is not asked to reassociate (no ``-ffast-math``).

    Examples
    --------
    >>> x = ca.SX.sym("x")
    >>> float(native(ca.Function("sq", [x], [x * x]))(3.0))
    9.0
    """
    if not JIT:
        return fn
    try:
        folder = _cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            source = Path(tmp) / f"{fn.name()}.c"
            cwd = os.getcwd()
            os.chdir(tmp)
            try:
                fn.generate(source.name)
            finally:
                os.chdir(cwd)
            digest = hashlib.sha1(source.read_bytes()).hexdigest()[:20]
            lib = folder / f"{fn.name()}_{digest}.so"
            if not lib.is_file():
                built = Path(tmp) / lib.name
                subprocess.run(["gcc", "-O2", "-fPIC", "-shared", str(source), "-o", str(built)],
                               check=True, capture_output=True, timeout=600)
                os.replace(built, lib)
        return ca.external(fn.name(), str(lib))
    except (OSError, RuntimeError, subprocess.SubprocessError):
        return fn


class CompiledLoop:
    """Up to ``cycles`` cycles of one run, compiled with per-run early exit, mapped over the runs.

    Parameters
    ----------
    cycle : the cycle function (traced with :data:`toolbox.xp.CASADI`).
    n_w : weights of the network the loop trains (a row ``(1, n_w)`` in the cycle).
    shapes : the ``(rows, cols)`` of each data item, per run.
    cycles : the most cycles of a loop.
    chunk : cycles per compiled chunk.
    """

    def __init__(self, cycle: Cycle, n_w: int, shapes: Sequence[tuple[int, int]], cycles: int,
                 chunk: int = CHUNK):
        self.cycles, self.n_w, self.shapes = cycles, n_w, list(shapes)
        self.chunk = max(1, min(chunk, cycles)) if cycles else 1
        self._maps: dict[int, ca.Function] = {}
        w = ca.SX.sym("w", n_w)
        data = [ca.SX.sym(f"d{i}", r * c) for i, (r, c) in enumerate(self.shapes)]
        # a column (r c, 1) holds a (r, c) matrix row-major: casadi reshapes column-major
        mats = [ca.reshape(d, c, r).T for d, (r, c) in zip(data, self.shapes)]
        w_next, need = cycle(CASADI, w.T, mats)
        self._one = ca.Function("cycle", [w, *data], [w_next.T, need], {"cse": True})
        self._calls, self.native = 0, False
        self._loop = self._build(self._one)

    def _build(self, one: ca.Function) -> ca.Function:
        """The loop of chunks of ``one`` behind per-run conditionals, on one packed input."""
        wm = ca.MX.sym("w", self.n_w)
        dm = [ca.MX.sym(f"d{i}", r * c) for i, (r, c) in enumerate(self.shapes)]
        go = ca.MX.sym("go")
        skip = ca.Function("skip", [wm, *dm], [wm, ca.MX(0)])
        chunks = {}
        for k in sorted(set(chunk_sizes(self.cycles, self.chunk))):
            wk, nk = wm, ca.MX(0)
            for _ in range(k):
                wk, nk = one(wk, *dm)
            chunks[k] = ca.Function.if_else(f"maybe{k}", ca.Function(f"chunk{k}", [wm, *dm],
                                                                     [wk, nk]), skip)
        wk, nk = wm, go
        for k in chunk_sizes(self.cycles, self.chunk):
            wk, nk = chunks[k](nk, wk, *dm)
        loop = ca.Function("loop", [wm, *dm, go], [wk])
        # one packed input column per run, [w, data..., go]: one conversion per call
        sizes = [self.n_w, *(r * c for r, c in self.shapes), 1]
        z = ca.MX.sym("z", sum(sizes))
        cuts = np.cumsum([0, *sizes]).tolist()
        return ca.Function("packed", [z], [loop(*ca.vertsplit(z, cuts))])

    def compile_native(self) -> None:
        """Run the cycle as C from now on (:func:`native`; the same numbers, faster)."""
        one = native(self._one)
        self.native = one is not self._one
        if self.native:
            self._loop, self._maps = self._build(one), {}

    def _mapped(self, runs: int) -> ca.Function:
        if runs not in self._maps:
            self._maps[runs] = self._loop.map(runs) if runs > 1 else self._loop
        return self._maps[runs]

    def run(self, w: torch.Tensor, data: Sequence[torch.Tensor],
            candidates: torch.Tensor) -> torch.Tensor:
        """The weights ``(R, 1, N)`` after the loop; the non-candidate runs unchanged.

        Parameters
        ----------
        w : weight rows ``(R, 1, N)``.
        data : the fixed inputs, each ``(R, rows, cols)``.
        candidates : ``(R,)`` the runs that may cycle.
        """
        runs = w.shape[0]
        if not self.cycles or not bool(candidates.any()):
            return w
        self._calls += 1
        if self._calls == NATIVE_AFTER and JIT:
            self.compile_native()
        packed = np.concatenate([w.detach().numpy().reshape(runs, -1),
                                 *(d.detach().numpy().reshape(runs, -1) for d in data),
                                 candidates.numpy().reshape(runs, 1)], 1, dtype=np.float64)
        out = self._mapped(runs)(packed.T)
        return torch.from_numpy(out.full().T.copy()).reshape(w.shape)


def chunk_sizes(cycles: int, chunk: int = CHUNK) -> list[int]:
    """The chunks of a loop: 1, 1, 2, 4, ... doubling up to ``chunk``, then ``chunk`` each.

    Most steps need a few cycles, so the first chunks are short (a run that needs ``n`` cycles
    runs at most about ``n`` no-op cycles more); the long ones keep a long loop cheap.

    Examples
    --------
    >>> chunk_sizes(50, 8)
    [1, 1, 2, 4, 8, 8, 8, 8, 8, 2]
    """
    sizes, k = [], 1
    while sum(sizes) < cycles:
        sizes.append(min(k, cycles - sum(sizes)))
        k = min(chunk, k * 2) if len(sizes) > 1 else 1
    return sizes


def compiled_loop(key: Any, cycle: Cycle, n_w: int, shapes: Sequence[tuple[int, int]],
                  cycles: int, chunk: int = CHUNK) -> CompiledLoop:
    """The :class:`CompiledLoop` of ``key``, built on the first call and cached.

    ``key`` must identify the cycle's equations (the learner, its configuration and the loop's
    name); the data shapes, cycles and chunk are added to it here.
    """
    full = (key, n_w, tuple(shapes), cycles, chunk)
    if full not in _CACHE:
        _CACHE[full] = CompiledLoop(cycle, n_w, shapes, cycles, chunk)
    return _CACHE[full]
