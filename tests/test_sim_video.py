"""Videos of MuJoCo runs (``toolbox.sim.video``) and the closed loops of ``toolbox simulate``.

Rendering runs in one child process with ``MUJOCO_GL=egl`` (``make test`` sets ``disable``, and
MuJoCo reads the variable when it is imported); everything else runs here, without OpenGL.
"""

from __future__ import annotations

import contextlib
import ctypes.util
import io
import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
import torch
from PIL import Image, ImageSequence

from toolbox.cli import main
from toolbox.sim import watch

FPS, SECONDS, WIDTH, HEIGHT = 5, 1.0, 96, 72

RENDER = textwrap.dedent(f"""
    import sys
    import numpy as np
    from toolbox.cli import main
    from toolbox.sim import video
    from toolbox.sim.loading import load_model

    out = sys.argv[1]
    small = ["--fps", "{FPS}", "--width", "{WIDTH}", "--height", "{HEIGHT}", "--json"]
    for name, tilt in (("cartpole.gif", "20"), ("cartpole.mp4", "20"), ("upright.mp4", "0")):
        assert main(["simulate", "cartpole", "--seconds", "{SECONDS}", "--theta0", tilt,
                     "--render", f"{{out}}/{{name}}", *small]) == 0
    for name, plant, camera in (("triple_pendulum", "triple_pendulum", None),
                                ("robot", "diffdrive", "above")):
        run = np.load(f"{{out}}/{{name}}.npz")
        frames = video.record(load_model(plant), run["qpos"], dt=float(run["dt"]), fps={FPS},
                              width={WIDTH}, height={HEIGHT}, camera=camera)
        for ext in ("gif", "mp4"):
            video.save(frames, f"{{out}}/{{name}}.{{ext}}", fps={FPS})
""")


def _env(**changes: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env.update(changes)
    return env


@pytest.fixture(scope="module")
def robot_run():
    """The computed-torque tracker on the MJCF robot for 3 s (``toolbox simulate diffdrive``)."""
    return watch.robot(seconds=3.0)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory, robot_run) -> tuple[Path, list[dict]]:
    """The cart-pole through ``toolbox simulate --render``; the triple pendulum and the robot
    (runs made here, rendered there) through ``toolbox.sim.video``; all in one child process."""
    out = tmp_path_factory.mktemp("videos")
    triple = watch.lqr("triple_pendulum", seconds=SECONDS, theta0_deg=10.0)
    for name, run in (("triple_pendulum", triple), ("robot", robot_run)):
        rows = round(SECONDS / run.dt) + 1
        np.savez(out / f"{name}.npz", qpos=run.qpos[:rows], dt=run.dt)
    proc = subprocess.run([sys.executable, "-c", RENDER, str(out)], env=_env(MUJOCO_GL="egl"),
                          capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, [json.loads(line) for line in proc.stdout.splitlines()]


def _mp4(path: Path) -> np.ndarray:
    return iio.imread(path, index=None, plugin="FFMPEG")


def _gif_shown_frames(path: Path) -> tuple[float, tuple[int, int]]:
    """Frames a GIF shows at ``FPS`` (Pillow merges identical neighbours into a longer one)."""
    with Image.open(path) as im:
        total = sum(frame.info["duration"] for frame in ImageSequence.Iterator(im))
        return total / (1000 / FPS), im.size


@pytest.mark.parametrize("name", ["cartpole", "triple_pendulum", "robot"])
def test_gif_and_mp4_hold_the_whole_run(rendered, name):
    out, _ = rendered
    expected = SECONDS * FPS
    frames = _mp4(out / f"{name}.mp4")
    assert frames.shape[1:] == (HEIGHT, WIDTH, 3) and abs(len(frames) - expected) <= 1
    shown, size = _gif_shown_frames(out / f"{name}.gif")
    assert size == (WIDTH, HEIGHT) and abs(shown - expected) <= 1
    moved = np.abs(frames[0].astype(int) - frames[-1].astype(int)).max(-1) > 40
    assert moved.sum() >= 5  # the pole swings back up / the robot drives off


def test_theta0_is_what_moves_the_cart_pole(rendered):
    out, reports = rendered
    assert [r["theta0_deg"] for r in reports] == pytest.approx([20, 20, 0])
    assert reports[0]["render"]["frames"] == math.floor(SECONDS * FPS) + 1
    tilted, upright = _mp4(out / "cartpole.mp4"), _mp4(out / "upright.mp4")
    # the equilibrium stays put: every frame equal (to the codec's rounding), unlike the tilt
    still = np.abs(upright.astype(int) - upright[:1].astype(int)).max()
    swing = np.abs(tilted.astype(int) - tilted[:1].astype(int)).max()
    assert still <= 8 < swing


def _cli(argv: list[str], capsys) -> tuple[int, str, str]:
    rc = main(argv)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_bad_extension_is_one_line_and_exit_2(tmp_path, capsys):
    rc, out, err = _cli(["simulate", "cartpole", "--render", str(tmp_path / "run.avi")], capsys)
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert "--render" in err and "'.avi' is not allowed; allowed: .gif, .mp4" in err


@pytest.mark.parametrize("gl", ["bogus", "osmesa"])
def test_no_opengl_is_one_line_and_exit_2(tmp_path, gl):
    if gl == "osmesa" and ctypes.util.find_library("OSMesa"):
        pytest.skip("OSMesa is installed here, so MUJOCO_GL=osmesa renders")
    proc = subprocess.run([sys.executable, "-m", "toolbox", "simulate", "cartpole",
                           "--seconds", "0.1", "--render", str(tmp_path / "f.png")],
                          env=_env(MUJOCO_GL=gl), capture_output=True, text=True, timeout=300,
                          check=False)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "--render" in proc.stderr and f"MUJOCO_GL={gl}" in proc.stderr.replace("'", "")
    assert not (tmp_path / "f.png").exists()


def _json(argv: list[str]) -> dict:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main([*argv, "--json"]) == 0
    lines = buf.getvalue().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_computed_torque_tracks_the_circle_reference(robot_run):
    rep = robot_run.report
    v_r, w_r = rep["reference"]
    assert rep["controller"] == "computed-torque"
    assert rep["final_velocity_error"][0] < 1e-3 * math.hypot(v_r, w_r)
    # the axle centre drives the reference's circle of radius v_r / omega_r
    assert rep["circle_radius"] == pytest.approx(v_r / w_r, rel=5e-3)


def _twin_rms(controller, runs: int, steps: int, rho: float) -> np.ndarray:
    """Velocity RMS error of ``controller`` on the analytic twin from the same start and
    disturbances as ``toolbox simulate diffdrive`` (seed 0)."""
    from toolbox.vgl import tasks

    task = tasks.make("diffdrive", rho=rho)
    x = task.reset(runs, 1, torch.Generator().manual_seed(7919))
    law = controller(task)
    errors = [x[:, 0].numpy().copy()]
    with torch.no_grad():
        for _ in range(steps):
            x = task.advance(x, law(x))
            errors.append(x[:, 0].numpy().copy())
    return np.sqrt((np.array(errors) ** 2).sum(-1).mean(0))


def test_lqr_tracker_on_mujoco_matches_the_analytic_twin():
    from toolbox.vgl import references

    rep = _json(["simulate", "diffdrive", "--controller", "lqr", "--seconds", "2"])
    twin = _twin_rms(references.lqr, 1, 200, rep["rho"])
    assert rep["velocity_rms_error"] == pytest.approx(twin, rel=0.1)


def test_value_gradient_actor_on_mujoco_matches_the_analytic_twin(tmp_path):
    from toolbox.vgl import io as vgl_io

    folder = str(tmp_path / "vgl")
    _json(["train", "diffdrive", "--algo", "vgl", "--iterations", "2", "--runs", "2",
           "--save", folder])
    rep = _json(["simulate", "diffdrive", "--controller", f"agent:{folder}", "--seconds", "1"])
    agent, meta = vgl_io.load(folder)

    def actor(task):
        states = agent.initial_states(1)

        def law(x):
            nonlocal states
            u, states = agent.act(x, states)
            return u
        return law

    twin = _twin_rms(actor, 2, 100, meta["rho"])
    assert rep["runs"] == 2 and rep["velocity_rms_error"] == pytest.approx(twin, rel=0.02)


def test_hdp_actor_on_mujoco_fails_when_the_analytic_twin_does(tmp_path):
    from toolbox.adp import io as adp_io

    folder = str(tmp_path / "hdp")
    _json(["train", "cartpole", "--algo", "adhdp", "--runs", "3", "--max-trials", "2",
           "--success-steps", "20", "--save", folder])
    rep = _json(["simulate", "cartpole", "--controller", f"agent:{folder}", "--seconds", "1",
                 "--theta0", "3"])
    agent, task, _ = adp_io.load(folder)
    x = torch.zeros(agent.runs, 4, dtype=torch.float64)
    x[:, 1] = math.radians(3)
    steps = 50
    up = np.full(agent.runs, steps)
    with torch.no_grad():
        for t in range(steps):
            x = task.step(x, task.command(agent.act(task.observe(x))))
            up[task.failed(x).numpy() & (up == steps)] = t + 1
    assert rep["seconds_up_per_run"] == pytest.approx(up * task.params.dt, abs=0.041)
    assert rep["theta0_deg"] == pytest.approx(3.0) and rep["runs"] == 3


def test_evaluate_render_is_checked_before_the_replay(tmp_path, capsys):
    folder = str(tmp_path / "lq")
    _json(["train", "lq2", "--algo", "adhdp", "--runs", "1", "--max-trials", "2",
           "--save", folder])
    rc, out, err = _cli(["evaluate", folder, "--render", str(tmp_path / "run.gif")], capsys)
    assert rc == 2 and out == "" and err.count("\n") == 1 and "has no MuJoCo model" in err
