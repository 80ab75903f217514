"""Sweeps over algorithms, noise conditions and seeds: joblib on all cores, or a Dask cluster.

A sweep is a list of :class:`Cell` (one ``toolbox train`` call each: an algorithm on a plant under
one noise condition and one seed, ``runs`` runs batched together). Cells are independent, so
:func:`sweep` hands them to :class:`joblib.Parallel`: the ``loky`` backend uses the cores of this
machine, and the ``dask`` backend (joblib's, with a ``dask.distributed.Client`` connected) sends them
to the workers of a Dask cluster. Each finished cell is written at once to ``out/<key>.json``; a
sweep that is interrupted and started again reads the cells already written and computes only
the others (resume). The numbers do not depend on the backend or on the order: a cell's runs are
seeded by the cell alone.

Examples
--------
>>> cells = [Cell("adhdp", runs=2, seed=0, success_steps=20, max_trials=3)]
>>> [r["runs"] for r in sweep(cells, n_jobs=1)]
[2]
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import json
import os
import socket
import tempfile
import time
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from toolbox.adp.noise import Noise
from toolbox.processes import watch_parent
from toolbox.progress import progress

BACKENDS = ("loky", "threading", "dask")


@dataclass(frozen=True)
class Cell:
    """One training job of a sweep: the arguments of one ``toolbox train`` call.

    Attributes
    ----------
    algo : algorithm name (``toolbox.adp.ALGORITHMS``).
    plant : registered task name.
    noise : noise spec, e.g. ``"sensor:0.05"`` (``toolbox.adp.noise.Noise.parse``).
    runs, seed : batched runs and their seed.
    success_steps, max_trials : the balance criterion and the trial budget.
    options : config fields of ``algo`` (e.g. ``{"lam": 0.95}``).
    max_steps : a budget of batched steps; runs still learning when it runs out count as failed
        (``unfinished`` in the summary). ``None``: no budget.

    Examples
    --------
    >>> Cell("nshdp", noise="actuator:0.1", options={"lam": 0.95}).key()
    'cartpole_nshdp_actuator0.1_s0_r100_346bf58a'
    """

    algo: str
    plant: str = "cartpole"
    noise: str = "none"
    runs: int = 100
    seed: int = 0
    success_steps: int = 1000
    max_trials: int = 1000
    options: dict[str, Any] = field(default_factory=dict)
    max_steps: int | None = None

    def __post_init__(self) -> None:
        from toolbox.adp import ALGORITHMS, tasks

        if self.algo not in ALGORITHMS:
            raise ValueError(f"algo={self.algo!r} is not known; allowed: {', '.join(ALGORITHMS)}")
        tasks.entry(self.plant)
        object.__setattr__(self, "noise", Noise.parse(self.noise).label())

    def key(self) -> str:
        """A file name for the cell: readable fields and a digest of all of them."""
        spec = json.dumps(dataclasses.asdict(self), sort_keys=True)
        digest = hashlib.sha1(spec.encode()).hexdigest()[:8]
        noise = self.noise.replace(":", "").replace(",", "+")
        return f"{self.plant}_{self.algo}_{noise}_s{self.seed}_r{self.runs}_{digest}"


def run_cell(cell: Cell) -> dict[str, Any]:
    """Train one cell and return its summary (the ``toolbox train --json`` object, plus the cell).

    Examples
    --------
    >>> out = run_cell(Cell("adhdp", runs=2, seed=0, success_steps=20, max_trials=3))
    >>> sorted(out["cell"])[:3], out["runs"]
    (['algo', 'max_steps', 'max_trials'], 2)
    """
    import torch

    from toolbox.adp import make_agent, make_config, runner, tasks

    torch.set_num_threads(1)
    task = tasks.make(cell.plant)
    noise = Noise.parse(cell.noise)
    agent = make_agent(cell.algo, task, runs=cell.runs, seed=cell.seed,
                       config=make_config(cell.algo, **cell.options))
    res = runner.train(agent, task, runs=cell.runs, seed=cell.seed, noise=noise,
                       success_steps=cell.success_steps, max_trials=cell.max_trials,
                       progress_bar=False, max_steps=cell.max_steps)
    return {"cell": dataclasses.asdict(cell), "plant": cell.plant, "algo": cell.algo,
            "noise": noise.label(), **res.summary()}


SUMMARY_KEYS = ("cell", "plant", "algo", "noise", "success_rate", "mean_trials", "std_trials",
                "runs", "diverged", "unfinished", "trials", "success", "steps", "wall_s")
"""Keys every cell file holds (a file without them is corrupt and recomputed)."""


def sweep(cells: Sequence[Cell], *, out: str | Path | None = None, n_jobs: int = -1,
          backend: str = "loky", scheduler: str | None = None,
          timeout: float = 10.0) -> list[dict[str, Any]]:
    """Run ``cells`` in parallel and return their summaries in the order of ``cells``.

    With ``out``, each finished cell is written to ``out/<key>.json`` under a temporary name of
    its own and renamed into place, so a reader sees a whole file or none. Before computing a
    cell the sweep claims it (``out/<key>.claim``, created exclusively, holding pid, host and
    time); a cell claimed by another live sweep is not computed twice but waited for, and the
    claim of a process that died is taken over. A cell file that is not a valid summary of its
    cell (truncated, empty, other keys) is named in a warning, moved aside to
    ``<key>.corrupt-<n>`` and recomputed. Worker processes (``loky``) end when this process ends.

    Parameters
    ----------
    cells : the jobs (at least one).
    out : folder for one JSON file per finished cell; cells already there are read, not rerun
        (resume). ``None`` keeps nothing.
    n_jobs : parallel workers (joblib's convention: -1 is every core).
    backend : ``"loky"`` (processes on this machine), ``"threading"``, or ``"dask"`` (the Dask
        cluster of ``scheduler``, or of the current ``dask.distributed.Client``).
    scheduler : address of a Dask scheduler to connect to (``backend="dask"`` only).
    timeout : seconds to wait for ``scheduler`` to answer.

    Returns
    -------
    list of dict
        One summary per cell (see :func:`run_cell`).

    Examples
    --------
    >>> sweep([])
    Traceback (most recent call last):
    ...
    ValueError: cells=[] is empty (no algorithm, noise condition or seed); allowed: at least one cell
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r} is not allowed; allowed: {', '.join(BACKENDS)}")
    if not isinstance(n_jobs, int) or n_jobs == 0:
        raise ValueError(f"n_jobs={n_jobs!r} is not allowed; allowed: a non-zero integer")
    if not cells:
        raise ValueError("cells=[] is empty (no algorithm, noise condition or seed); allowed: at "
                         "least one cell")
    if scheduler is not None and backend != "dask":
        raise ValueError(f"scheduler={scheduler!r} applies only to backend='dask'; got "
                         f"backend={backend!r}")
    folder = Path(out) if out is not None else None
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
    results: dict[int, dict[str, Any]] = {}
    pending = [i for i in range(len(cells))
               if folder is None or not _resume(folder, cells[i], results, i)]
    with contextlib.ExitStack() as stack:
        if pending and backend == "dask" and scheduler is not None:
            stack.enter_context(connect(scheduler, timeout=timeout))
        while pending:
            pending = _round(cells, pending, results, folder, n_jobs, backend)
    return [results[i] for i in range(len(cells))]


def connect(address: str, *, timeout: float = 10.0) -> Any:
    """A ``dask.distributed.Client`` of the scheduler at ``address``, or ``ConnectionError``.

    Examples
    --------
    >>> connect("tcp://127.0.0.1:9", timeout=0.5)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ConnectionError: no Dask scheduler answered at 'tcp://127.0.0.1:9' within 0.5 s; ...
    """
    from dask.distributed import Client

    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConnectionError(f"no Dask scheduler answered at {address!r} within {timeout:g} s; "
                              "start one (dask scheduler) or check the address "
                              f"({type(exc).__name__})") from None


def _round(cells: Sequence[Cell], pending: list[int], results: dict[int, dict[str, Any]],
           folder: Path | None, n_jobs: int, backend: str) -> list[int]:
    """Compute the pending cells this sweep can claim; return those claimed by others."""
    import joblib

    held: dict[int, Path] = {}
    others: list[int] = []
    queue = iter(pending)

    def next_claimed() -> int | None:
        """The next pending cell this sweep now holds the claim of (claims are taken lazily, as
        joblib dispatches, so that two sweeps share the cells)."""
        for i in queue:
            if folder is None:
                return i
            claim = _claim(folder, cells[i])
            if claim is None:
                others.append(i)
            elif _resume(folder, cells[i], results, i):  # finished meanwhile elsewhere
                _release(claim)
            else:
                held[i] = claim
                return i
        return None

    def claimed_jobs(first: int) -> Iterator[Any]:
        i: int | None = first
        while i is not None:
            yield joblib.delayed(_indexed)(i, cells[i])
            i = next_claimed()

    first = next_claimed()
    if first is None:
        time.sleep(0.2)  # every pending cell is being computed by another sweep: look again
        return [i for i in others if not _resume(folder, cells[i], results, i)]

    context = (joblib.parallel_config(backend="dask") if backend == "dask"
               else contextlib.nullcontext())
    # each loky worker watches this process from its start and ends when it is gone
    watch = {"initializer": watch_parent, "initargs": (os.getpid(),)} if backend == "loky" else {}
    try:
        with context:
            parallel = joblib.Parallel(n_jobs=n_jobs, backend=None if backend == "dask" else backend,
                                       return_as="generator_unordered", **watch)
            for i, summary in progress(parallel(claimed_jobs(first)), desc="sweep", unit="cell",
                                       total=len(pending)):
                results[i] = summary
                if folder is not None:
                    _write(folder / f"{cells[i].key()}.json", summary)
                    _release(held.pop(i))
    finally:
        for claim in held.values():
            _release(claim)
    return [i for i in others if not _resume(folder, cells[i], results, i)]


def _indexed(i: int, cell: Cell) -> tuple[int, dict[str, Any]]:
    return i, run_cell(cell)


def _resume(folder: Path | None, cell: Cell, results: dict[int, dict[str, Any]], i: int) -> bool:
    """Read ``cell``'s file into ``results[i]`` if it holds a valid summary; say whether it did.

    A file that does not is named in a warning and moved aside to ``<key>.corrupt-<n>``.
    """
    if folder is None:
        return False
    path = folder / f"{cell.key()}.json"
    try:
        text = path.read_text()
    except FileNotFoundError:
        return False
    summary, problem = _parse(text, cell)
    if summary is not None:
        results[i] = summary
        return True
    for n in itertools.count(1):
        aside = path.with_name(f"{cell.key()}.corrupt-{n}")
        if not aside.exists():
            break
    try:
        os.replace(path, aside)
    except FileNotFoundError:  # another sweep moved it aside first
        return False
    warnings.warn(f"{path} is not a valid cell result ({problem}); moved aside to {aside.name} "
                  "and recomputed", RuntimeWarning, stacklevel=2)
    return False


def _parse(text: str, cell: Cell) -> tuple[dict[str, Any] | None, str]:
    if not text.strip():
        return None, "empty"
    try:
        summary = json.loads(text)
    except json.JSONDecodeError as exc:
        return None, f"not JSON: {exc.msg} at character {exc.pos}"
    if not isinstance(summary, dict):
        return None, f"a JSON {type(summary).__name__}, not an object"
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    if missing:
        return None, f"lacks {', '.join(missing[:3])}{', ...' if len(missing) > 3 else ''}"
    if summary["cell"] != json.loads(json.dumps(dataclasses.asdict(cell))):
        return None, "it is the result of another cell"
    return summary, ""


def _claim(folder: Path, cell: Cell) -> Path | None:
    """Create ``<key>.claim`` exclusively (pid, host, time); ``None`` if a live sweep holds it.

    The claim of a process on this host that no longer runs is stale and taken over.
    """
    path = folder / f"{cell.key()}.claim"
    me = {"pid": os.getpid(), "host": socket.gethostname(), "time": time.time()}
    for _ in range(3):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            if not _stale(path):
                return None
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)  # a dead process's claim
            continue
        with os.fdopen(fd, "w") as f:
            json.dump(me, f)
        return path
    return None


def _stale(path: Path) -> bool:
    try:
        holder = json.loads(path.read_text())
        pid, host = int(holder["pid"]), holder["host"]
    except FileNotFoundError:
        return True
    except (ValueError, KeyError, TypeError):
        # being written this instant, or damaged: stale once it is older than a few seconds
        return time.time() - path.stat().st_mtime > 5.0
    if host != socket.gethostname():
        return False  # a sweep on another machine: its liveness cannot be checked from here
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def _release(claim: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(claim)


def _write(path: Path, summary: dict[str, Any]) -> None:
    from toolbox.base import to_builtin

    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(to_builtin(summary), allow_nan=False))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
