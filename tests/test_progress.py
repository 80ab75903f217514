"""Progress bars: done/total and a summary on stderr for a person, nothing at all otherwise."""

from __future__ import annotations

import contextlib
import io
import warnings

from toolbox.progress import interactive, progress


def test_quiet_off_a_terminal_and_never_on_stdout(capsys):
    assert list(progress(range(5), desc="work", unit="run")) == [0, 1, 2, 3, 4]
    out, err = capsys.readouterr()
    assert out == "" and err == ""  # pytest's capture is not a terminal


def test_summary_counts_the_unit_that_matters():
    finished = []
    err = io.StringIO()
    with contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. tqdm's "IProgress not found"
        for step in progress(range(1, 100), desc="train", unit="step", total=200, enabled=True, delay=0,
                             postfix=lambda: f"{len(finished)}/3 runs finished"):
            if step % 10 == 0:
                finished.append(step)
            if len(finished) == 3:
                break
    assert err.getvalue().splitlines()[-1].startswith("train: 30/200 steps in ")
    assert err.getvalue().splitlines()[-1].endswith(", 3/3 runs finished")


def test_count_replaces_items_and_a_string_buffer_is_not_interactive():
    err = io.StringIO()
    done = [0]
    with contextlib.redirect_stderr(err):
        for _ in progress(range(4), desc="merge", unit="order", total=8, enabled=True, delay=0,
                          count=lambda: done[0]):
            done[0] += 2
    assert err.getvalue().splitlines()[-1].startswith("merge: 8/8 orders in ")
    assert not interactive(io.StringIO())


def test_quick_work_prints_nothing_even_where_a_person_reads():
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert sum(progress(range(3), desc="quick", enabled=True)) == 3
    assert err.getvalue() == ""


def test_a_bar_inside_another_is_not_drawn_off_a_terminal(monkeypatch):
    import toolbox.progress

    monkeypatch.setattr(toolbox.progress, "interactive", lambda: True)  # as in Jupyter: no tty
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert hasattr(progress(range(1), desc="alone", delay=0), "send")  # drawn alone
        outer = progress(range(2), desc="compare", unit="reduction", enabled=True, delay=0)
        for _ in outer:
            inner = progress(range(3), desc="hcpe", unit="order", delay=0)
            assert not hasattr(inner, "send")  # a plain iterator: no bar of its own
            list(inner)
    assert "hcpe" not in err.getvalue()
    assert err.getvalue().splitlines()[-1].startswith("compare: 2/2 reductions")
