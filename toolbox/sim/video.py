"""Videos of MuJoCo runs: a headless OpenGL backend, frames, GIF / MP4 / PNG files, inline HTML5.

* :func:`gl_backend` picks MuJoCo's OpenGL backend when rendering is first asked for (never at
  import): ``MUJOCO_GL`` if it is set; a display's default (GLFW) if there is a display;
  otherwise ``egl``, then ``osmesa``, each tried in a short child process. If none works it
  raises one ``ValueError`` line that says what to set.
* :func:`record` replays a run's joint positions (``qpos`` rows at a fixed step) through
  ``mujoco.Renderer`` at ``fps`` frames per second and returns the frames ``(n, H, W, 3)``.
* :func:`save` writes ``.gif`` (Pillow through imageio) or ``.mp4`` (H.264 through imageio's
  ffmpeg plugin; imageio-ffmpeg ships the ffmpeg binary) of all frames, or ``.png`` of the last.
* :func:`html` wraps the frames as an inline HTML5 ``<video>`` (base64 MP4) for Jupyter.

A run of ``seconds`` gives ``floor(seconds * fps) + 1`` frames, at ``t = k / fps`` (the first
and, when ``seconds * fps`` is whole, the last state included).

Examples
--------
>>> check_path("run.avi")
Traceback (most recent call last):
...
ValueError: --render 'run.avi': extension '.avi' is not allowed; allowed: .gif, .mp4 (the whole run), .png (the final frame)
>>> frame_count(2.0, 25)
51
>>> import tempfile, os
>>> frames = np.zeros((3, 32, 48, 3), dtype=np.uint8)
>>> path = save(frames, os.path.join(tempfile.mkdtemp(), "still.png"))
>>> os.path.getsize(path) > 0
True

With OpenGL (``MUJOCO_GL=egl``), a cart-pole run as a video (``tests/test_sim_video.py`` runs
this):

>>> from toolbox.sim.closed_loop import initial_state, lqr_rollout
>>> run = lqr_rollout("cartpole", initial_state("cartpole", 0, angle_deg=20), 2.0)
>>> frames = record("cartpole", run.states, dt=0.01, fps=10)  # doctest: +SKIP
>>> frames.shape  # doctest: +SKIP
(21, 480, 640, 3)
>>> save(frames, "cartpole.mp4", fps=10)  # doctest: +SKIP
'cartpole.mp4'
"""

from __future__ import annotations

import base64
import functools
import importlib
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_FPS = 25
DEFAULT_WIDTH = 640
DEFAULT_HEIGHT = 480
#: file extensions :func:`save` writes: the whole run, or (``.png``) the final frame
EXTENSIONS = (".gif", ".mp4", ".png")
#: shadow map size (pixels) of the frames: MuJoCo's 4096 costs software OpenGL 2-3x the time
SHADOW_SIZE = 1024
_OFF = ("disable", "disabled", "off", "false", "0")
_DISPLAY_DEFAULT = ("", "enable", "enabled", "on", "true", "1", "glfw")
_KNOWN = _DISPLAY_DEFAULT + ("glx", "egl", "osmesa")
_PROBE = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); "
          "mujoco.Renderer(m, 8, 8).close()")


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def check_path(path: str | os.PathLike, arg: str = "--render") -> str:
    """The lower-case extension of ``path`` if :func:`save` can write it, else ``ValueError``.

    Examples
    --------
    >>> check_path("cart.MP4")
    '.mp4'
    """
    suffix = Path(path).suffix.lower()
    if suffix not in EXTENSIONS:
        raise ValueError(f"{arg} {os.fspath(path)!r}: extension {suffix or '(none)'!r} is not "
                         "allowed; allowed: .gif, .mp4 (the whole run), .png (the final frame)")
    return suffix


def check_options(fps: float = DEFAULT_FPS, width: int = DEFAULT_WIDTH,
                  height: int = DEFAULT_HEIGHT, path: str | os.PathLike | None = None) -> None:
    """Refuse a frame rate outside ``[1, 100]``, a size outside ``[16, 4096]`` pixels, or (for
    ``.mp4``, whose H.264 colour format halves the resolution of the colours) an odd size.

    Examples
    --------
    >>> check_options(fps=0)
    Traceback (most recent call last):
    ...
    ValueError: --fps 0 is not allowed; allowed: a number in [1, 100] (frames per second)
    >>> check_options(width=101, path="a.mp4")
    Traceback (most recent call last):
    ...
    ValueError: --width 101 is not allowed for .mp4; allowed: an even number of pixels
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 1 <= fps <= 100):
        raise ValueError(f"--fps {fps!r} is not allowed; allowed: a number in [1, 100] "
                         "(frames per second)")
    for flag, value in (("--width", width), ("--height", height)):
        if not (isinstance(value, (int, np.integer)) and 16 <= value <= 4096):
            raise ValueError(f"{flag} {value!r} is not allowed; allowed: an integer in "
                             "[16, 4096] (pixels)")
        if path is not None and Path(path).suffix.lower() == ".mp4" and value % 2:
            raise ValueError(f"{flag} {value!r} is not allowed for .mp4; allowed: an even "
                             "number of pixels")


def frame_count(seconds: float, fps: float) -> int:
    """Frames of a run of ``seconds`` at ``fps``: ``t = 0, 1/fps, ...`` up to ``seconds``.

    Examples
    --------
    >>> frame_count(1.0, 10), frame_count(0.95, 10)
    (11, 10)
    """
    return math.floor(seconds * fps + 1e-9) + 1


@functools.cache
def _probe(backend: str) -> str | None:
    """``None`` if MuJoCo renders with ``MUJOCO_GL=backend`` in a child process, else why not."""
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env["MUJOCO_GL"] = backend
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                             text=True, timeout=120, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return _one_line(exc)
    if out.returncode == 0:
        return None
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    return _one_line(lines[-1]) if lines else f"exit status {out.returncode}"


def gl_backend() -> str:
    """Choose MuJoCo's OpenGL backend for rendering in this process and switch to it.

    ``MUJOCO_GL`` wins when set; with a display (``DISPLAY`` / ``WAYLAND_DISPLAY``) or off Linux,
    MuJoCo's own default; otherwise the first of ``egl``, ``osmesa`` that renders in a child
    process. The choice is written to ``os.environ["MUJOCO_GL"]`` (for dm_control and child
    processes) and, if ``mujoco`` was imported before the choice, given to MuJoCo's renderer.

    Returns
    -------
    The backend: ``"egl"``, ``"osmesa"`` or ``MUJOCO_GL``'s value (``""``: MuJoCo's default).

    Raises
    ------
    ValueError
        ``MUJOCO_GL`` switches rendering off or names no backend, or no headless backend works.

    Examples
    --------
    >>> import os
    >>> saved = os.environ.get("MUJOCO_GL")
    >>> os.environ["MUJOCO_GL"] = "off"
    >>> try:
    ...     gl_backend()
    ... except ValueError as exc:
    ...     print(exc)
    rendering is switched off (MUJOCO_GL=off); allowed: MUJOCO_GL=egl, osmesa or glfw (or unset it)
    >>> _ = os.environ.pop("MUJOCO_GL") if saved is None else os.environ.update(MUJOCO_GL=saved)
    """
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    if requested in _OFF:
        raise ValueError(f"rendering is switched off (MUJOCO_GL={os.environ['MUJOCO_GL']}); "
                         "allowed: MUJOCO_GL=egl, osmesa or glfw (or unset it)")
    if requested and requested not in _KNOWN:
        raise ValueError(f"MUJOCO_GL={os.environ['MUJOCO_GL']!r} is not an OpenGL backend; "
                         "allowed: egl, osmesa, glfw (or unset it)")
    headless = sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if requested or not headless:
        backend = requested
    else:
        failures = {}
        for candidate in ("egl", "osmesa"):
            failures[candidate] = _probe(candidate)
            if failures[candidate] is None:
                backend = candidate
                break
        else:
            raise ValueError("no OpenGL for rendering: there is no display and neither "
                             f"MUJOCO_GL=egl ({failures['egl']}) nor MUJOCO_GL=osmesa "
                             f"({failures['osmesa']}) works here; allowed: install EGL or "
                             "OSMesa drivers, or set MUJOCO_GL for a display")
        os.environ["MUJOCO_GL"] = backend
    if backend in ("egl", "osmesa") and "mujoco" in sys.modules:
        _hand_to_mujoco(backend)
    return backend


def _hand_to_mujoco(backend: str) -> None:
    """Give an already imported ``mujoco`` the ``backend``'s GL context class.

    MuJoCo reads ``MUJOCO_GL`` once, when it is imported; ``mujoco.Renderer`` looks the context
    class up in its ``gl_context`` module at each construction, so setting it there is what
    importing MuJoCo after the choice would have done.
    """
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # mujoco < 3.4 keeps the module at the top level
        from mujoco import gl_context
    try:
        wanted = importlib.import_module(f"mujoco.{backend}").GLContext
    except (ImportError, OSError, AttributeError) as exc:
        raise ValueError(f"MUJOCO_GL={backend} cannot be used in this process: "
                         f"{_one_line(exc)}") from None
    if getattr(gl_context, "GLContext", None) is not wanted:
        gl_context.GLContext = wanted


def renderer(model: Any, width: int = DEFAULT_WIDTH, height: int = DEFAULT_HEIGHT) -> Any:
    """A ``mujoco.Renderer`` for ``model`` (offscreen buffer enlarged as needed), on the
    backend of :func:`gl_backend`; ``ValueError`` (one line) if no OpenGL context can be made.

    Examples
    --------
    >>> from toolbox.sim.loading import load_model
    >>> with renderer(load_model("cartpole"), 64, 48) as r:  # doctest: +SKIP
    ...     r.render().shape
    (48, 64, 3)
    """
    check_options(width=width, height=height)
    backend = gl_backend()
    import mujoco

    glob = model.vis.global_
    glob.offwidth, glob.offheight = max(glob.offwidth, width), max(glob.offheight, height)
    model.vis.quality.shadowsize = min(model.vis.quality.shadowsize, SHADOW_SIZE)
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:  # noqa: BLE001 (OpenGL, GLFW and MuJoCo raise their own types)
        raise ValueError(f"no OpenGL context for rendering (MUJOCO_GL={backend or 'unset'}): "
                         f"{_one_line(exc)}; allowed: MUJOCO_GL=egl or osmesa where their "
                         "drivers are installed") from None


def _model(plant: Any) -> Any:
    if isinstance(plant, (str, os.PathLike)):
        from toolbox.sim.loading import load_model

        return load_model(plant)
    return plant


def record(plant: Any, qpos: np.ndarray, *, dt: float, fps: float = DEFAULT_FPS,
           width: int = DEFAULT_WIDTH, height: int = DEFAULT_HEIGHT, camera: str | int | None = None,
           mocap_pos: np.ndarray | None = None) -> np.ndarray:
    """Frames of a run: the rows of ``qpos`` (one every ``dt`` s) shown at ``fps``.

    Parameters
    ----------
    plant : a plant name, an MJCF path or a ``mujoco.MjModel``.
    qpos : ``(T, nq)`` joint positions, or ``(T, nq + nv)`` states ``[qpos, qvel]``.
    dt : seconds between rows (the run lasts ``(T - 1) dt``).
    fps, width, height : frame rate and size in pixels.
    camera : a camera name or index of the model (default: its first camera, else the free one).
    mocap_pos : ``(T, nmocap, 3)`` mocap body positions per row (bodies moved during the run).

    Returns
    -------
    ``(n, height, width, 3)`` uint8 frames, ``n = frame_count((T - 1) dt, fps)``; frame ``k``
    shows the row nearest ``t = k / fps``. Floor reflections are off and shadows are
    ``SHADOW_SIZE`` pixels (the software OpenGL of a headless machine renders 2-3x faster).

    Examples
    --------
    >>> import numpy as np
    >>> qpos = np.zeros((51, 2)); qpos[:, 1] = np.linspace(0.3, 0.0, 51)
    >>> record("cartpole", qpos, dt=0.02, fps=10, width=64, height=48).shape  # doctest: +SKIP
    (11, 48, 64, 3)
    """
    model = _model(plant)
    qpos = np.asarray(qpos, dtype=float)
    if qpos.ndim != 2 or qpos.shape[1] not in (model.nq, model.nq + model.nv) or len(qpos) < 1:
        raise ValueError(f"qpos of shape {qpos.shape} is not allowed; allowed: (T, {model.nq}) "
                         f"or (T, {model.nq + model.nv}) rows of the model's state")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt={dt!r} is not allowed; allowed: a number > 0 (seconds)")
    if mocap_pos is not None and np.shape(mocap_pos) != (len(qpos), model.nmocap, 3):
        raise ValueError(f"mocap_pos of shape {np.shape(mocap_pos)} is not allowed; allowed: "
                         f"({len(qpos)}, {model.nmocap}, 3)")
    check_options(fps, width, height)
    import mujoco

    rows = np.minimum(np.rint(np.arange(frame_count((len(qpos) - 1) * dt, fps)) / fps / dt)
                      .astype(int), len(qpos) - 1)
    cam = (0 if model.ncam else -1) if camera is None else camera
    data = mujoco.MjData(model)
    frames = np.empty((len(rows), height, width, 3), dtype=np.uint8)
    with renderer(model, width, height) as ren:
        for k, row in enumerate(rows):
            data.qpos[:] = qpos[row, :model.nq]
            if mocap_pos is not None:
                data.mocap_pos[:] = mocap_pos[row]
            mujoco.mj_forward(model, data)
            try:
                ren.update_scene(data, camera=cam)
            except (ValueError, KeyError) as exc:
                raise ValueError(f"camera {camera!r} is not allowed; allowed: "
                                 f"{_camera_names(model)}") from exc
            ren.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            frames[k] = ren.render()
    return frames


def _camera_names(model: Any) -> str:
    names = [model.camera(i).name or str(i) for i in range(model.ncam)]
    return ", ".join(names) + (", " if names else "") + "-1 (the free camera)"


def save(frames: np.ndarray, path: str | os.PathLike, fps: float = DEFAULT_FPS) -> str:
    """Write ``frames`` ``(n, H, W, 3)`` to ``path``: ``.gif`` or ``.mp4`` all of them at ``fps``,
    ``.png`` the last one. Returns the path.

    A GIF shows identical neighbouring frames as one frame of their summed duration (Pillow's
    encoder merges them), so it may hold fewer frames than ``n``; it plays as long.

    Examples
    --------
    >>> import tempfile, os
    >>> import imageio.v3 as iio
    >>> frames = np.random.default_rng(0).integers(0, 255, (5, 32, 32, 3), dtype=np.uint8)
    >>> gif = save(frames, os.path.join(tempfile.mkdtemp(), "noise.gif"), fps=5)
    >>> iio.imread(gif, index=None).shape[0]
    5
    """
    suffix = check_path(path, "path")
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or len(frames) == 0 or frames.dtype != np.uint8:
        raise ValueError(f"frames of shape {frames.shape} and dtype {frames.dtype} are not "
                         "allowed; allowed: (n >= 1, H, W, 3) uint8")
    check_options(fps, int(frames.shape[2]), int(frames.shape[1]), path)
    import imageio.v3 as iio

    path = os.fspath(path)
    if suffix == ".png":
        iio.imwrite(path, frames[-1])
    elif suffix == ".gif":
        iio.imwrite(path, frames, extension=".gif", duration=1000.0 / fps, loop=0)
    else:
        iio.imwrite(path, frames, plugin="FFMPEG", fps=fps, codec="libx264",
                    macro_block_size=2, ffmpeg_log_level="error")
    return path


def html(frames: np.ndarray, fps: float = DEFAULT_FPS) -> Any:
    """An inline HTML5 ``<video>`` of ``frames`` (base64 H.264 MP4) for Jupyter.

    Examples
    --------
    >>> frames = np.zeros((4, 32, 32, 3), dtype=np.uint8)
    >>> html(frames, fps=4).data.startswith("<video")
    True
    """
    from IPython.display import HTML

    with tempfile.TemporaryDirectory() as tmp:
        path = save(frames, Path(tmp) / "run.mp4", fps=fps)
        payload = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return HTML(f'<video controls autoplay loop muted playsinline width="{frames.shape[2]}" '
                f'src="data:video/mp4;base64,{payload}"></video>')


def write(plant: Any, qpos: np.ndarray, path: str | os.PathLike, *, dt: float,
          fps: float = DEFAULT_FPS, width: int = DEFAULT_WIDTH, height: int = DEFAULT_HEIGHT,
          camera: str | int | None = None, mocap_pos: np.ndarray | None = None) -> dict[str, Any]:
    """:func:`record` then :func:`save`; ``.png`` renders only the final state. Returns what was
    written: ``{"path", "frames", "fps", "width", "height", "bytes"}``.

    Examples
    --------
    >>> write("cartpole", np.zeros((3, 2)), "run.webm", dt=0.01)
    Traceback (most recent call last):
    ...
    ValueError: --render 'run.webm': extension '.webm' is not allowed; allowed: .gif, .mp4 (the whole run), .png (the final frame)
    """
    suffix = check_path(path)
    check_options(fps, width, height, path)
    qpos = np.asarray(qpos, dtype=float)
    if suffix == ".png":  # the final state only
        qpos = qpos[-1:]
        mocap_pos = None if mocap_pos is None else np.asarray(mocap_pos)[-1:]
    frames = record(plant, qpos, dt=dt, fps=fps, width=width, height=height, camera=camera,
                    mocap_pos=mocap_pos)
    save(frames, path, fps=fps)
    return {"path": os.fspath(path), "frames": len(frames), "fps": float(fps), "width": width,
            "height": height, "bytes": os.path.getsize(path)}


def add_options(parser: Any, what: str = "the run") -> None:
    """Add ``--render FILE``, ``--fps``, ``--width``, ``--height`` to an argparse parser.

    Examples
    --------
    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> add_options(p)
    >>> p.parse_args(["--render", "a.gif"]).fps
    25
    """
    parser.add_argument("--render", metavar="FILE", default=None,
                        help=f"write {what} as a video: .gif or .mp4 (the whole run), .png (the "
                        "final frame); headless OpenGL: MUJOCO_GL, else egl, else osmesa "
                        "(default: no file)")
    parser.add_argument("--fps", type=float, default=DEFAULT_FPS,
                        help=f"frames per second of --render (default {DEFAULT_FPS})")
    parser.add_argument("--width", type=int, default=DEFAULT_WIDTH,
                        help=f"--render frame width in pixels (default {DEFAULT_WIDTH})")
    parser.add_argument("--height", type=int, default=DEFAULT_HEIGHT,
                        help=f"--render frame height in pixels (default {DEFAULT_HEIGHT})")


def check_args(args: Any) -> None:
    """Check ``--render``/``--fps``/``--width``/``--height`` before a run, choose the OpenGL
    backend and make one small context with it (so a run is not wasted on a file that cannot be
    written).

    Examples
    --------
    >>> import argparse
    >>> check_args(argparse.Namespace(render=None, fps=25, width=640, height=480))
    """
    if getattr(args, "render", None) is None:
        return
    from toolbox.base import check_output_file

    check_path(args.render)
    check_options(args.fps, args.width, args.height, args.render)
    check_output_file(args.render, "--render", overwrite=True)
    try:
        gl_backend()
        import mujoco

        renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 16, 16).close()
    except ValueError as exc:
        raise ValueError(f"--render {args.render!r} needs an OpenGL context: {exc}") from None
