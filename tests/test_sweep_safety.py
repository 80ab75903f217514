"""Sweeps under concurrency and damage: whole cell files, claims, corrupt files, orphan workers.

Issue 16 item 4. Every writer and sweep here is a real process; the references are the same
cell trained in this process (``run_cell``) and the summary a sweep wrote to disk.
"""

from __future__ import annotations

import json
import multiprocessing
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time

import psutil
import pytest

from toolbox.adp import sweep as sw
from toolbox.adp.sweep import Cell, run_cell, sweep

TINY = {"runs": 2, "success_steps": 20, "max_trials": 2}
NUMBERS = ("success", "trials", "diverged", "steps")


CELL = Cell("adhdp", seed=0, **TINY)


def _numbers(summary: dict) -> tuple:
    return tuple(json.dumps(summary[k]) for k in NUMBERS)


@pytest.fixture(scope="module")
def reference() -> tuple:
    """The numbers of ``CELL`` trained here, in this process."""
    return _numbers(run_cell(CELL))


def _writer(path: str, seed: int, count: int) -> None:
    from pathlib import Path

    summary = {"writer": seed, "payload": list(range(2000))}  # big enough to be written in parts
    for _ in range(count):
        sw._write(Path(path), summary)


def test_two_writers_of_one_cell_publish_only_whole_files(tmp_path):
    path = tmp_path / "cell.json"
    ctx = multiprocessing.get_context("fork")  # the writers touch no torch: forking is safe
    writers = [ctx.Process(target=_writer, args=(str(path), seed, 50)) for seed in (0, 1)]
    for w in writers:
        w.start()
    reads = []
    while any(w.is_alive() for w in writers) or not reads:
        try:
            reads.append(path.read_text())
        except FileNotFoundError:
            pass
    for w in writers:
        w.join()
        assert w.exitcode == 0  # no writer crashed on the other's temporary file
    assert len(reads) > 10
    for text in reads:  # every read is a whole file of one writer
        summary = json.loads(text)
        assert summary["writer"] in (0, 1) and summary["payload"] == list(range(2000))
    assert [p.name for p in tmp_path.iterdir()] == ["cell.json"]  # no temporary file left


@pytest.mark.parametrize("text, reason", [
    ('{"cell": {"algo": "adhdp", "runs"', "not JSON"),
    ("", "empty"),
    ("{}", "lacks cell"),
    ("[1, 2]", "not an object"),
    (None, "another cell"),
])
def test_a_corrupt_cell_file_is_named_moved_aside_and_recomputed(tmp_path, text, reason,
                                                                   reference):
    cell = CELL
    path = tmp_path / f"{cell.key()}.json"
    if text is None:  # a valid summary, but of another cell
        text = json.dumps(sweep([Cell("adhdp", seed=1, **TINY)], backend="threading")[0])
    path.write_text(text)
    with pytest.warns(RuntimeWarning, match=f"{path.name} is not a valid cell result.*{reason}"):
        out = sweep([cell], out=tmp_path, n_jobs=1, backend="threading")
    assert _numbers(out[0]) == reference
    assert (tmp_path / f"{cell.key()}.corrupt-1").read_text() == text
    assert json.loads(path.read_text())["wall_s"] == out[0]["wall_s"]


def test_a_stale_claim_is_taken_over_and_a_live_one_waited_for(tmp_path, reference):
    cells = [CELL, Cell("adhdp", seed=1, **TINY)]
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        for cell, pid in zip(cells, (dead.pid, live.pid)):
            (tmp_path / f"{cell.key()}.claim").write_text(
                json.dumps({"pid": pid, "host": socket.gethostname(), "time": time.time()}))
        box = {}
        thread = threading.Thread(target=lambda: box.update(
            out=sweep(cells, out=tmp_path, n_jobs=1, backend="threading")))
        thread.start()
        time.sleep(1.0)
        assert thread.is_alive()  # cell 1 is claimed by a live process: the sweep waits
        # the "other sweep" finishes cell 1 and lets its claim go
        theirs = run_cell(cells[1])
        sw._write(tmp_path / f"{cells[1].key()}.json", theirs)
        (tmp_path / f"{cells[1].key()}.claim").unlink()
        thread.join(timeout=30)
    finally:
        live.kill()
        live.wait()
    assert not thread.is_alive()
    assert box["out"][1] == json.loads(json.dumps(theirs))  # read, not computed again
    assert _numbers(box["out"][0]) == reference  # the dead claim taken over
    assert not list(tmp_path.glob("*.claim"))


def test_two_sweeps_into_one_folder_compute_each_cell_once(tmp_path):
    cells = [Cell("adhdp", seed=s, **TINY) for s in range(4)]
    walls: list[list[float]] = [[], []]
    go = threading.Barrier(2)

    def one_sweep(k: int) -> None:
        go.wait()
        walls[k] = [r["wall_s"] for r in sweep(cells, out=tmp_path, n_jobs=1,
                                                backend="threading")]

    sweeps = [threading.Thread(target=one_sweep, args=(k,)) for k in (0, 1)]
    for t in sweeps:
        t.start()
    for t in sweeps:
        t.join(timeout=120)
    # a cell's wall time is measured where it was computed: equal floats, computed once
    assert len(walls[0]) == 4 and walls[0] == walls[1]
    assert len(list(tmp_path.glob("*.json"))) == 4 and not list(tmp_path.glob("*.claim"))


_ORPHAN = textwrap.dedent("""
    import sys
    from toolbox.adp.sweep import Cell, sweep
    sweep([Cell("adhdp", seed=s, runs=50, success_steps=10**6, max_trials=10**6)
           for s in range(2)], n_jobs=2, backend="loky")
""")


def test_loky_workers_end_when_the_sweep_is_killed():
    parent = subprocess.Popen([sys.executable, "-c", _ORPHAN])
    children: list[psutil.Process] = []
    workers: list[psutil.Process] = []
    try:
        deadline = time.time() + 90
        while len(workers) < 2 and time.time() < deadline:
            time.sleep(0.5)
            children = psutil.Process(parent.pid).children(recursive=True)
            workers = [c for c in children if "popen_loky" in " ".join(c.cmdline())]
        assert len(workers) == 2
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        # a worker ends within a second of starting its watch (on a busy machine its start,
        # importing torch, can take tens of seconds)
        _, alive = psutil.wait_procs(workers, timeout=60)
        assert not alive, f"workers {[p.pid for p in alive]} outlived their sweep"
    finally:
        if parent.poll() is None:
            parent.kill()
        for p in children:  # the workers and loky's resource tracker, if any outlived it
            if p.is_running():
                p.kill()


def test_bad_sweep_settings_are_refused_naming_them():
    cells = [Cell("adhdp", **TINY)]
    with pytest.raises(ValueError, match=r"cells=\[\] is empty"):
        sweep([])
    with pytest.raises(ValueError, match="scheduler='tcp://127.0.0.1:9' applies only to "
                                         "backend='dask'"):
        sweep(cells, scheduler="tcp://127.0.0.1:9")
    with pytest.raises(ConnectionError, match="no Dask scheduler answered at "
                                              "'tcp://127.0.0.1:9' within 1 s"):
        sweep(cells, backend="dask", scheduler="tcp://127.0.0.1:9", timeout=1.0)
