"""``toolbox reduce`` and ``toolbox compare`` through the real entry point."""

from __future__ import annotations

import json
import subprocess
import sys

import control
import numpy as np
from toolbox.models import lti_benchmarks

from toolbox.mor.metrics import hinf_error
from toolbox.mor.timedomain import step_mse


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "toolbox", *args], check=False,
                          capture_output=True, text=True, timeout=300)


def test_reduce_json_is_one_object_with_the_pade_dc_gain(tmp_path):
    out = run("reduce", "g8", "--order", "2", "--json", "--plot", str(tmp_path / "s.png"))
    assert out.returncode == 0, out.stderr
    obj = json.loads(out.stdout)  # exactly one JSON document on stdout
    red = control.ss(np.array(obj["A"]), np.array(obj["B"]), np.array(obj["C"]),
                     np.array(obj["D"]))
    assert abs(float(control.dcgain(red)) - 1.0) < 1e-9  # G8(0) = 1 is kept
    assert obj["stable"] is True and (tmp_path / "s.png").stat().st_size > 0
    ref = lti_benchmarks.load("g8")
    assert len(obj["poles"]) == 2
    assert abs(obj["step_mse"] - step_mse(ref, red)) <= 1e-9 * obj["step_mse"]
    assert abs(obj["hinf"] - hinf_error(ref, red)) <= 1e-6 * obj["hinf"]


def test_reduce_a_model_file(tmp_path):
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"num": [1, 3], "den": [1, 6, 11, 6]}))
    out = run("reduce", str(path), "--order", "1", "--numerator", "ls", "--json")
    assert out.returncode == 0, out.stderr
    poles = json.loads(out.stdout)["poles"]
    assert len(poles) == 1 and poles[0][0] < 0


def test_compare_json_rows_hold_the_bt_bound():
    out = run("compare", "g8", "--orders", "2..3", "--methods", "hcpe-pade,bt", "--json")
    assert out.returncode == 0, out.stderr
    obj = json.loads(out.stdout)
    assert obj["orders"] == [2, 3] and len(obj["rows"]) == 4
    hsv = np.array([1.216652, 0.7464035, 0.027916, 0.001940649, 0.0001070695, 1.589362e-06])
    for row in obj["rows"]:
        if row["method"] == "bt":  # ||G - Gr||_inf <= 2 sum_{k>r} sigma_k (docs/mor.md section 8)
            assert row["hinf"] <= 2 * hsv[row["order"]:].sum() * 1.001


def test_bad_input_is_one_line_and_exit_2():
    for args, text in ((["reduce", "g8", "--order", "9"], "1 <= order < 8"),
                       (["reduce", "nosuch", "--order", "2"], "MODEL must be one of"),
                       (["compare", "g8", "--orders", "two"], "--orders must look like"),
                       (["reduce", "g8", "--order", "2", "--method", "pod"], "invalid choice")):
        out = run(*args)
        assert out.returncode == 2, args
        assert text in out.stderr and out.stderr.count("\n") == 1 and out.stdout == ""
