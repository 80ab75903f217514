"""The command line's one exception boundary: one stderr line and the exit status for every
failure, every option taking effect or refused, Ctrl-C and a closed pipe without a traceback,
help for every option, and the public API in ``dir(toolbox)``."""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import pty
import resource
import select
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest

import toolbox
from toolbox.cli import build_parser, main

ENV = dict(os.environ, MPLBACKEND="Agg", MUJOCO_GL="disable", OMP_NUM_THREADS="1")


def _one_error_line(capsys) -> str:
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1, out.err
    assert "Traceback" not in out.err
    return lines[0]


@pytest.mark.parametrize("argv,words", [
    (["train", "diffdrive", "--algo", "nshdp"],
     ["--algo nshdp", "value-gradient family", "dhp, vgl, nsvgl, snvgl, torque"]),
    (["train", "cartpole", "--algo", "foo"],
     ["--algo 'foo'", "adhdp, hdp, hdp-lambda, nshdp, grhdp"]),
    (["train", "cartpole", "--algo", "adhdp", "--runs", "0"], ["--runs=0", ">= 1"]),
    (["train", "cartpole", "--algo", "adhdp", "--runs", "1e9"], ["--runs=1000000000", "memory"]),
    (["train", "cartpole", "--algo", "adhdp", "--lambda", "0.5"], ["--lambda", "hdp-lambda"]),
    (["train", "maze2d", "--algo", "q", "--net", "mlp"], ["--net", "the mazes"]),
    (["sweep", "cartpole", "--algos", ","], ["--algos ','", "names no algorithm"]),
    (["sweep", "cartpole", "--algos", "adhdp", "--lambda", "0.5"], ["--lambda", "--algos adhdp"]),
    (["sweep", "cartpole", "--algos", "adhdp", "--scheduler", "tcp://127.0.0.1:1"],
     ["--scheduler", "--backend dask"]),
    (["sweep", "cartpole", "--algos", "adhdp", "--runs", "0"], ["--runs=0"]),
    (["train", "cartpole", "--algo", "adhdp", "--runs", "x"], ["--runs", "'x'"]),
])
def test_refused_options_are_one_line_and_exit_2(argv, words, capsys):
    assert main(argv) == 2
    line = _one_error_line(capsys)
    assert line.startswith(f"toolbox {argv[0]}: error: ")
    for word in words:
        assert word in line


def test_evaluate_refuses_zero_steps_and_broken_saves(tmp_path, capsys):
    assert main(["evaluate", str(tmp_path), "--steps", "0"]) == 2
    assert "--steps=0" in _one_error_line(capsys)
    (tmp_path / "agent.json").write_text("[1, 2]")
    assert main(["evaluate", str(tmp_path)]) == 2
    assert "agent.json holds a list" in _one_error_line(capsys)
    (tmp_path / "agent.json").write_text('{"family": "nope"}')
    assert main(["evaluate", str(tmp_path)]) == 2
    assert "'nope'" in _one_error_line(capsys)


def test_output_paths_are_refused_before_any_work(tmp_path, capsys):
    afile = tmp_path / "file.txt"
    afile.write_text("x")
    cases = [
        (["train", "cartpole", "--algo", "adhdp", "--save", str(afile)], "is a file"),
        (["train", "cartpole", "--algo", "adhdp", "--save", str(afile / "agent")], "is a file"),
        (["train", "cartpole", "--algo", "adhdp", "--save", "/sys/agent"], "not writable"),
        (["sweep", "cartpole", "--algos", "adhdp", "--out", str(afile)], "is a file"),
        (["reduce", "g8", "--order", "2", "--plot", str(tmp_path / "step")], "no file extension"),
        (["reduce", "g8", "--order", "2", "--plot", str(afile)], ".txt is not a known format"),
        (["reduce", "g8", "--order", "2", "--plot", str(tmp_path / "no" / "s.png")], "missing"),
    ]
    for argv, words in cases:
        start = time.perf_counter()
        assert main(argv) == 2, argv
        line = _one_error_line(capsys)
        assert words in line and line.startswith(f"toolbox {argv[0]}: error: "), line
        assert time.perf_counter() - start < 30  # refused up front, not after a training
    png = tmp_path / "s.png"
    png.write_bytes(b"")
    assert main(["reduce", "g8", "--order", "2", "--plot", str(png)]) == 2
    assert "--overwrite" in _one_error_line(capsys)


def test_a_write_failure_after_training_still_prints_the_summary(tmp_path, capsys):
    """A real failure to write: files larger than 64 bytes are refused by the kernel
    (``RLIMIT_FSIZE``; Python ignores ``SIGXFSZ``) while the save is written."""
    argv = ["train", "cartpole", "--algo", "adhdp", "--runs", "1", "--max-trials", "2",
            "--success-steps", "20", "--save", str(tmp_path / "agent")]
    import toolbox.adp.cli  # imported before the limit: nothing else is written
    import toolbox.saves  # noqa: F401

    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (64, hard))
    try:
        status = main(argv)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    out = capsys.readouterr()
    assert status == 1
    assert out.out.startswith("adhdp on cartpole (none): success ") and "of 1 runs" in out.out
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.err
    assert lines[0].startswith(f"toolbox train: failed: could not write --save {tmp_path}/agent")
    assert "nothing was written there" in lines[0]
    assert not (tmp_path / "agent").exists()


def test_ctrl_c_saves_the_partial_agent_and_exits_130(tmp_path):
    """SIGINT once training runs (its progress bar is on the terminal): exit 130, the summary on
    stdout, one line from the boundary, no traceback, the partial agent saved as interrupted."""
    folder = tmp_path / "agent"
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 24 x 100 chars
    proc = subprocess.Popen(
        [sys.executable, "-m", "toolbox", "train", "cartpole", "--algo", "adhdp", "--runs", "2",
         "--success-steps", "1000000", "--save", str(folder)],
        stdout=subprocess.PIPE, stderr=slave, text=True, env=ENV)
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 120
    while b"train cartpole" not in seen and time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 1.0)
        if ready:
            seen += os.read(master, 4096)
    assert b"train cartpole" in seen, "training did not start"
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the terminal closed with the child
            break
        if not chunk:
            break
        seen += chunk
    os.close(master)
    err = seen.decode()
    assert proc.returncode == 130
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    ours = [line for line in err.replace("\r", "\n").splitlines()
            if line.startswith("toolbox")]
    assert len(ours) == 1, err
    assert ours[0].startswith("toolbox train: interrupted: training stopped after ")
    assert f"the partial agent is saved in {folder}, marked interrupted" in ours[0]
    assert out.startswith("adhdp on cartpole (none): interrupted after ")
    meta = json.loads((folder / "agent.json").read_text())
    assert meta["summary"]["interrupted"] is True and meta["summary"]["steps"] > 0


def test_a_closed_pipe_ends_quietly():
    """``toolbox ... --json | head -c 0``: the reader is gone before the JSON is written."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "toolbox", "reduce", "g8", "--order", "2", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert err == ""


def test_dir_lists_the_public_api():
    names = dir(toolbox)
    assert {"reduce_model", "linearize", "compare", "adp", "vgl"} <= set(names)
    assert set(toolbox.__all__) <= set(names)
    assert callable(toolbox.reduce_model) and callable(toolbox.linearize)


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_option_of_every_subcommand_has_help_and_its_default():
    commands = _subcommands()
    assert {"reduce", "compare", "simulate", "train", "evaluate", "sweep", "plan"} <= set(commands)
    missing = []
    for name, cmd in commands.items():
        text = cmd.format_help()  # a stray % in a help string would raise here
        assert "usage:" in text
        formatter = cmd._get_formatter()
        for action in cmd._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            flag = action.option_strings[0] if action.option_strings else action.dest
            expanded = formatter._expand_help(action) if action.help else ""
            if not expanded:
                missing.append(f"{name} {flag}: no help")
            elif (action.option_strings and action.nargs != 0 and not action.required
                  and "default" not in expanded.lower()):
                missing.append(f"{name} {flag}: no default in {expanded!r}")
    assert missing == []


def test_help_shows_defaults_the_parser_uses():
    commands = _subcommands()
    seconds = next(a for a in commands["simulate"]._actions if "--seconds" in a.option_strings)
    assert "default" in seconds.help
    reduce_help = " ".join(commands["reduce"].format_help().split())
    for flag in ("--order", "--method", "--numerator"):
        assert flag in reduce_help
    assert "(default: hcpe)" in reduce_help and "(default: pade)" in reduce_help


def test_parse_errors_are_one_line(capsys):
    assert main(["train", "cartpole"]) == 2
    line = _one_error_line(capsys)
    assert line.startswith("toolbox train: error: ") and "--algo" in line


def test_the_sweep_summary_shows_unfinished_runs(tmp_path, capsys):
    assert main(["sweep", "cartpole", "--algos", "adhdp", "--runs", "2", "--max-steps", "5",
                 "--jobs", "1", "--backend", "threading"]) == 0
    out = capsys.readouterr().out
    assert "unfinished 2" in out and "2 runs were still learning" in out


def test_evaluate_explains_replay_against_training(tmp_path, capsys):
    folder = str(Path(tmp_path) / "agent")
    assert main(["train", "cartpole", "--algo", "adhdp", "--runs", "2", "--max-trials", "2",
                 "--success-steps", "30", "--save", folder]) == 0
    trained = capsys.readouterr().out
    assert main(["evaluate", folder]) == 0
    out = capsys.readouterr().out
    assert "in this replay (new initial states from seed 0" in out
    rate = trained.split("success ")[1].split("%")[0]
    assert f"in training {rate}% of 2 runs reached 30 steps" in out
