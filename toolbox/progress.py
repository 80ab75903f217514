"""Progress bars a person can read: done/total, an ETA and a one-line summary, on stderr only.

A bar is drawn when stderr is a terminal or a Jupyter kernel's stream (as plain text: no
ipywidgets needed, so no ``TqdmWarning``), and nothing at all otherwise (pipes, CI, files). Work
that ends within ``delay`` seconds (default 1) shows neither bar nor summary; in Jupyter a bar
inside another (the merges of each reduction in a comparison) is not drawn.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

from tqdm.std import tqdm

T = TypeVar("T")

_REFRESH_S = 0.2
_open_bars = [0]  # bars drawn now: Jupyter cannot move the cursor up, so it shows the outer one only


def interactive(stream=None) -> bool:
    """Whether ``stream`` (default ``sys.stderr``) is read by a person: a terminal or Jupyter.

    Examples
    --------
    >>> import io
    >>> interactive(io.StringIO())
    False
    """
    stream = sys.stderr if stream is None else stream
    if type(stream).__module__.startswith("ipykernel"):
        return True
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


def progress(iterable: Iterable[T], *, desc: str = "", total: int | None = None,
             unit: str = "it", count: Callable[[], int] | None = None,
             postfix: Callable[[], str] | None = None,
             enabled: bool | None = None, delay: float = 1.0) -> Iterator[T]:
    """Iterate over ``iterable`` with a progress bar on stderr and a summary line at the end.

    Parameters
    ----------
    iterable : the work, one item per step.
    desc : what is being done, e.g. ``"train cartpole"``.
    total : how many ``unit`` make the whole job (default ``len(iterable)`` where it has one);
        shown as done/total with an ETA.
    unit : what is counted: ``"run"``, ``"trial"``, ``"iteration"``, ``"merge"``...
    count : when given, the number of ``unit`` done so far (read after each step) instead of one
        per item, e.g. the runs finished while the loop advances in steps.
    postfix : a short status after the bar (read after each step), e.g. ``"2/3 runs finished"``;
        it also ends the summary line.
    enabled : draw it (default: when :func:`interactive`).
    delay : seconds before the bar appears; work done sooner prints no summary either.

    Returns
    -------
    An iterator over the items of ``iterable``.

    Examples
    --------
    >>> sum(progress(range(3), desc="demo", unit="merge"))
    3
    >>> import io, contextlib
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     items = list(progress(range(4), desc="demo", unit="run", enabled=True, delay=0,
    ...                           postfix=lambda: "all done"))
    >>> err.getvalue().splitlines()[-1].split(" in ")[0]
    'demo: 4/4 runs'
    """
    if enabled is None:
        enabled = interactive() and not (_open_bars[0] and not sys.stderr.isatty())
    if not enabled:
        return iter(iterable)
    if total is None and hasattr(iterable, "__len__"):
        total = len(iterable)  # type: ignore[arg-type]
    return _bar(iterable, desc, total, unit, count, postfix, delay)


def _bar(iterable: Iterable[T], desc: str, total: int | None, unit: str,
         count: Callable[[], int] | None, postfix: Callable[[], str] | None,
         delay: float) -> Iterator[T]:
    units = unit if unit.endswith("s") else f"{unit}s"
    bar = tqdm(desc=desc, total=total, unit=f" {units}", file=sys.stderr, leave=False,
               mininterval=_REFRESH_S, dynamic_ncols=True, delay=delay)
    start = last = time.perf_counter()
    items = 0
    _open_bars[0] += 1
    try:
        for item in iterable:
            items += 1
            yield item
            now = time.perf_counter()
            if now - last >= _REFRESH_S:
                last = now
                if postfix is not None:
                    bar.set_postfix_str(postfix(), refresh=False)
                bar.update((count() if count is not None else items) - bar.n)
    finally:
        _open_bars[0] -= 1
        bar.close()
        done = count() if count is not None else items
        elapsed = time.perf_counter() - start
        if elapsed >= delay:
            of = f"/{total}" if total is not None else ""
            tail = f", {postfix()}" if postfix is not None else ""
            print(f"{desc}: {done}{of} {units} in {elapsed:.1f} s{tail}", file=sys.stderr,
                  flush=True)
