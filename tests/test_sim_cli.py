"""``linearize`` and ``simulate`` sub-commands, driven through an argparse parser."""

from __future__ import annotations

import argparse
import json
import os

import pytest

os.environ.setdefault("MUJOCO_GL", "disable")

from toolbox.sim.cli import register


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_linearize_json_is_one_object_with_twin_agreement(capsys):
    assert _run(["linearize", "cartpole", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["states"] == ["x", "theta", "x_dot", "theta_dot"]
    assert report["twin_agreement"]["max_rel_error_A"] < 1e-6
    assert report["twin_agreement"]["unstable_eig_rel_error"] < 0.01
    assert max(report["poles_real"]) == pytest.approx(3.9718, abs=1e-3)


def test_linearize_with_parameters_and_discrete(capsys):
    assert _run(["linearize", "building", "--param", "n_floors=2", "--discrete", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert len(report["states"]) == 12 and report["dt"] == 0.001


def test_simulate_lqr_balances_and_matches_riccati(capsys):
    assert _run(["simulate", "cartpole", "--controller", "lqr", "--seconds", "8",
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert abs(report["cost_ratio"] - 1) < 0.02 and report["final_state_norm"] < 1e-3
    assert report["saturated_steps"] == 0


@pytest.mark.parametrize("argv, exc, match", [
    (["linearize", "pendulum"], ValueError, "known plants: arena, building, cartpole"),
    (["linearize", "cartpole", "--param", "mass=3"], TypeError, "allowed: .*m_c"),
    (["simulate", "diffdrive", "--controller", "fuzzy"], ValueError,
     "allowed: computed-torque, lqr, agent:DIR"),
    (["simulate", "cartpole", "--seconds", "-1"], ValueError, "--seconds -1.0"),
])
def test_user_mistakes_raise_with_a_message(argv, exc, match):
    with pytest.raises(exc, match=match):
        _run(argv)


def test_render_without_opengl_says_so(tmp_path):
    if os.environ.get("MUJOCO_GL") != "disable":
        pytest.skip("an OpenGL context may exist here")
    with pytest.raises(ValueError, match="--render .* needs an OpenGL context"):
        _run(["simulate", "cartpole", "--seconds", "0.1", "--render", str(tmp_path / "f.png")])
