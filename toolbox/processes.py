"""Worker processes that end with the process that started them.

A pool of worker processes (joblib's ``loky``) outlives a parent killed with ``SIGKILL``: nothing
tells the workers. :func:`watch_parent`, run in each worker as it starts (a pool
``initializer``), ends the worker within half a second of its parent's end. It imports nothing
heavy, so a worker still starting up is ended as promptly.

Examples
--------
>>> import os
>>> watch_parent(os.getpid())  # in the parent itself: nothing to watch
False
"""

from __future__ import annotations

import os
import threading
import time

__all__ = ["watch_parent"]

_WATCHING: list[int] = []


def watch_parent(parent: int, *, every: float = 0.5) -> bool:
    """End this process (``os._exit(1)``) once ``parent`` is no longer its parent.

    Checks ``os.getppid()`` every ``every`` seconds from a daemon thread; a process whose parent
    ends is handed to another (init or a subreaper), so its parent id changes. Returns whether a
    watch was started (not in ``parent`` itself, and once per process).

    Examples
    --------
    >>> watch_parent(os.getpid())
    False
    """
    if _WATCHING or os.getpid() == parent:
        return False
    _WATCHING.append(parent)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()
    return True
