"""Shared vocabulary of the toolbox: dtype, validation checks, JSON output.

The bottom layer: it imports nothing from the toolbox, and every other module (library and
command line alike) may import from it.

Examples
--------
>>> import numpy as np
>>> to_builtin({"a": np.float64(np.inf), "b": np.arange(2)})
{'a': None, 'b': [0, 1]}
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["Budget", "Interrupted", "NotWritten", "attempt_write", "available_memory", "budget",
           "check_memory", "check_output_file", "check_output_folder", "count", "emit_json",
           "make_config", "refuse_options", "to_builtin"]  # and DTYPE, looked up on first use (``__getattr__``)


def to_builtin(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python numbers and lists, ready for JSON.

    Non-finite floats become ``None``; complex numbers become ``[real, imag]``.

    Examples
    --------
    >>> import numpy as np
    >>> to_builtin((np.int64(3), 1 + 2j, float("nan")))
    [3, [1.0, 2.0], None]
    """
    import numpy as np

    if isinstance(value, dict):
        return {str(k): to_builtin(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_builtin(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_builtin(value.tolist())
    if isinstance(value, np.generic):
        return to_builtin(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, complex):
        return [to_builtin(value.real), to_builtin(value.imag)]
    return value


def emit_json(obj: Any) -> None:
    """Print ``obj`` as one JSON object on stdout (through :func:`to_builtin`).

    Examples
    --------
    >>> import numpy as np
    >>> emit_json({"x": np.float32(0.5)})
    {"x": 0.5}
    """
    print(json.dumps(to_builtin(obj), allow_nan=False))


def refuse_options(args: argparse.Namespace, flags: Mapping[str, str], allowed: tuple[str, ...],
                   where: str) -> None:
    """Raise ``ValueError`` naming the first option given that ``where`` does not read.

    ``flags`` maps each option's destination name to its flag; an option counts as given when
    its value is neither ``None`` nor ``False``.

    Examples
    --------
    >>> ns = argparse.Namespace(lam=None, net="tsrnf", runs=3)
    >>> refuse_options(ns, {"lam": "--lambda", "net": "--net", "runs": "--runs"},
    ...                ("lam", "runs"), "the HDP family")
    Traceback (most recent call last):
    ...
    ValueError: --net does not apply to the HDP family; allowed here: --lambda, --runs
    """
    for dest, flag in flags.items():
        value = getattr(args, dest, None)
        if dest not in allowed and value not in (None, False):
            names = [flags[a] for a in allowed if a in flags]
            shown = ", ".join(names[:2]) + (", ..." if len(names) > 2 else "")
            raise ValueError(f"{flag} does not apply to {where}; allowed here: {shown}")


def make_config(algorithms: Mapping[str, tuple[Any, type]], algo: str, **options: Any) -> Any:
    """The config dataclass of ``algo`` (``algorithms[algo][1]``) with ``options``.

    Every learner family's ``make_config`` is this one: an unknown ``algo`` or an option the
    algorithm does not have is refused with a ValueError naming it and what is allowed.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class Config:
    ...     lam: float = 0.0
    >>> make_config({"x": (None, Config)}, "x", lam=0.5).lam
    0.5
    >>> make_config({"x": (None, Config)}, "x", gamma=0.5)
    Traceback (most recent call last):
    ...
    ValueError: option gamma=0.5 does not apply to x; allowed: lam
    """
    if algo not in algorithms:
        raise ValueError(f"algo={algo!r} is not known; allowed: {', '.join(algorithms)}")
    cls = algorithms[algo][1]
    names = sorted(f.name for f in dataclasses.fields(cls))
    for key, value in options.items():
        if key not in names:
            shown = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
            raise ValueError(f"option {key}={value!r} does not apply to {algo}; allowed: {shown}")
    return cls(**options)

def available_memory() -> int:
    """Bytes of memory this machine can give a new allocation now (``psutil``'s ``available``).

    Examples
    --------
    >>> available_memory() > 0
    True
    """
    try:
        import psutil
    except ImportError:  # psutil comes with distributed; the page count is the fallback
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    return int(psutil.virtual_memory().available)


def _size(nbytes: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB"):
        if nbytes < 1000 or unit == "TB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1000
    raise AssertionError("unreachable")


def check_memory(name: str, value: Any, nbytes: float, *, fraction: float = 0.8) -> None:
    """Refuse ``name=value`` before allocating when its estimated ``nbytes`` cannot fit.

    The limit is ``fraction`` of :func:`available_memory`; the message gives the estimate.

    Examples
    --------
    >>> check_memory("runs", 10, 8e3)
    >>> check_memory("runs", 10**12, 8e15)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: runs=1000000000000 needs about 8e+03 TB of memory (estimate); ...
    """
    limit = fraction * available_memory()
    if nbytes > limit:
        raise ValueError(f"{name}={value!r} needs about {_size(nbytes)} of memory (estimate); "
                         f"{fraction:.0%} of the memory available now is {_size(limit)}; "
                         f"lower {name}")


def __getattr__(name: str) -> Any:
    """``DTYPE``, the floating type of every torch tensor of the toolbox (``torch.float64``).

    Looked up on first use, so that importing this module does not import torch.

    Examples
    --------
    >>> from toolbox.base import DTYPE
    >>> DTYPE
    torch.float64
    """
    if name == "DTYPE":
        import torch

        return torch.float64
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: the environment variable that asks for tiny budgets (the tests and notebooks set it)
FAST_VARIABLE = "TOOLBOX_FAST"


@dataclass(frozen=True)
class Budget:
    """How much work a run may do: the full budget, or the tiny one that the tests run.

    Parameters
    ----------
    fast : tiny budgets (every number a run prints then means nothing).

    Examples
    --------
    >>> Budget(fast=True).pick(full=12000, fast=3)
    3
    """

    fast: bool = False

    def pick(self, *, full: Any, fast: Any) -> Any:
        """``fast`` under the tiny budget, ``full`` otherwise.

        Examples
        --------
        >>> Budget(fast=False).pick(full=100, fast=2)
        100
        """
        return fast if self.fast else full


def budget(fast: bool | None = None, *, environ: Mapping[str, str] = os.environ) -> Budget:
    """The budget of this process: ``fast`` when given, else from ``TOOLBOX_FAST``.

    The one reader of the variable (in ``environ``): unset, ``""`` or ``"0"`` mean the full
    budget, ``"1"`` the tiny one; any other value is refused.

    Examples
    --------
    >>> budget(fast=True)
    Budget(fast=True)
    >>> budget(environ={"TOOLBOX_FAST": "1"}).pick(full=1000, fast=10)
    10
    >>> budget(environ={"TOOLBOX_FAST": "yes"})
    Traceback (most recent call last):
    ...
    ValueError: TOOLBOX_FAST='yes' is not understood; allowed: unset, '', '0' (full budgets) or \
'1' (tiny budgets)
    """
    if fast is not None:
        return Budget(fast=bool(fast))
    value = environ.get(FAST_VARIABLE, "")
    if value not in ("", "0", "1"):
        raise ValueError(f"{FAST_VARIABLE}={value!r} is not understood; allowed: unset, '', '0' "
                         "(full budgets) or '1' (tiny budgets)")
    return Budget(fast=value == "1")


class Interrupted(KeyboardInterrupt):
    """Ctrl-C ended a run after its summary was printed; the message says what was kept."""


class NotWritten(RuntimeError):
    """The work is done and its summary printed, but its results could not be written."""


def count(text: str) -> int:
    """An ``argparse`` type: a whole number, also written like ``1e6``.

    Examples
    --------
    >>> count("12"), count("1e3")
    (12, 1000)
    >>> count("2.5")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: '2.5' is not a whole number
    """
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not (math.isfinite(value) and value.is_integer()):
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number")
    return int(value)


def _writable_ancestor(path: str, flag: str, *, create: bool) -> None:
    parent = os.path.dirname(os.path.abspath(path))
    if not create and not os.path.isdir(parent):
        what = "a file" if os.path.exists(parent) else "missing"
        raise ValueError(f"{flag} {path}: its folder {parent} is {what}; give a path in an "
                         "existing folder")
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise ValueError(f"{flag} {path}: {parent} is a file, so nothing can be written under it")
    _probe(parent, f"{flag} {path}: {parent}")


def _probe(folder: str, what: str) -> None:
    """Create and remove a file in ``folder``: the one sure test that it can be written."""
    import tempfile

    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise ValueError(f"{what} is not writable ({exc.strerror or exc}); give a folder you can "
                         "write to") from None


def check_output_file(path: str, flag: str, *, overwrite: bool = False,
                      suffixes: Collection[str] = ()) -> None:
    """Refuse an output file before any work starts: one that exists (unless ``overwrite``), a
    folder, a name without one of ``suffixes``, or a parent folder that is missing or read-only.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> check_output_file(os.path.join(d, "fig.png"), "--plot", suffixes=("png", "pdf"))
    >>> check_output_file(os.path.join(d, "fig"), "--plot", suffixes=("png", "pdf"))
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: --plot .../fig has no file extension; allowed: .png, .pdf
    >>> check_output_file(os.path.join(d, "no", "fig.png"), "--plot")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: --plot .../no/fig.png: its folder .../no is missing; give a path in an ...
    """
    if os.path.isdir(path):
        raise ValueError(f"{flag} {path} is a folder; give a file name")
    if suffixes:
        ext = os.path.splitext(path)[1].lstrip(".").lower()
        allowed = ", ".join(f".{s}" for s in suffixes)
        if not ext:
            raise ValueError(f"{flag} {path} has no file extension; allowed: {allowed}")
        if ext not in suffixes:
            raise ValueError(f"{flag} {path}: .{ext} is not a known format; allowed: {allowed}")
    if os.path.exists(path) and not overwrite:
        raise ValueError(f"{flag} {path} exists already; pass --overwrite to replace it, or give "
                         "another name")
    _writable_ancestor(path, flag, create=False)


def check_output_folder(path: str, flag: str) -> None:
    """Refuse an output folder before any work starts: a file, or a place that cannot be written
    (missing folders above it are created later, under the nearest one that exists).

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> check_output_folder(os.path.join(d, "a", "b"), "--out")
    >>> open(os.path.join(d, "f"), "w").close()
    >>> check_output_folder(os.path.join(d, "f", "b"), "--out")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: --out .../f/b: .../f is a file, so nothing can be written under it
    """
    if os.path.exists(path) and not os.path.isdir(path):
        raise ValueError(f"{flag} {path} is a file; give a folder")
    if os.path.isdir(path):
        _probe(path, f"{flag} {path}")
        return
    _writable_ancestor(path, flag, create=True)


def tensor_bytes(tree: Any) -> int:
    """Bytes held by the tensors or arrays in ``tree`` (nested mappings, lists and tuples).

    Examples
    --------
    >>> import numpy as np
    >>> tensor_bytes({"actor": {"W": np.zeros((2, 3))}, "b": [np.zeros(4, dtype=np.float32)]})
    64
    """
    if isinstance(tree, Mapping):
        return sum(tensor_bytes(v) for v in tree.values())
    if isinstance(tree, (list, tuple)):
        return sum(tensor_bytes(v) for v in tree)
    if hasattr(tree, "element_size"):  # torch.Tensor
        return int(tree.numel() * tree.element_size())
    return int(getattr(tree, "nbytes", 0))


def attempt_write(write: Callable[[], Any], what: str) -> NotWritten | None:
    """Run ``write()``, which writes finished results; return a :class:`NotWritten` naming
    ``what`` instead of raising, so that the caller prints its summary first and raises after.

    Examples
    --------
    >>> def fail():
    ...     raise PermissionError("read-only file system")
    >>> print(attempt_write(fail, "--save out"))
    could not write --save out (PermissionError: read-only file system); nothing was written \
there, the summary above is all that was kept
    >>> attempt_write(lambda: None, "--save out") is None
    True
    """
    try:
        write()
    except (OSError, ValueError, TypeError, RuntimeError) as exc:
        return NotWritten(f"could not write {what} ({type(exc).__name__}: {exc}); nothing was "
                          "written there, the summary above is all that was kept")
    return None
