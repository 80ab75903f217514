"""Closed loops on the MuJoCo plants, kept as joint-position trajectories one can watch.

Every function runs a controller on an MJCF plant and returns a :class:`Watch`: the rows of
``qpos`` at a fixed step (what :func:`toolbox.sim.video.record` replays), the model to draw them
with, and a report of what the run measured.

* :func:`lqr` -- cart-pole, triple pendulum, building under the twin-designed LQR
  (:func:`toolbox.sim.closed_loop.lqr_rollout`);
* :func:`hdp_agent` -- a saved HDP-family actor (``toolbox train cartpole --save DIR``) balancing
  the MJCF cart-pole (:class:`toolbox.adp.tasks_mjcf.MjcfCartPole`, every saved run at once);
* :func:`robot` -- the differential-drive robot (``mjcf/diffdrive.xml``, the value-gradient
  learners' MJCF task :class:`toolbox.vgl.mjcf_task.MJCFRobotTracking`) tracking the circle
  reference ``(v_r, omega_r)`` with the computed-torque tracker, the LQR tracker, or a saved
  value-gradient actor (``toolbox train diffdrive --save DIR``);
* :func:`arena` -- the robot in the arena (``mjcf/arena.xml``) driven by the fuzzy obstacle
  avoider along the grid's shortest path, with the box added mid-run
  (:func:`toolbox.planning.arena.drive`); :func:`arena_frames` turns any such drive (also those
  of ``toolbox plan arena``) into ``qpos`` and mocap rows.

Examples
--------
>>> w = lqr("cartpole", seconds=2.0, theta0_deg=10.0)
>>> w.qpos.shape, w.dt, round(float(np.degrees(w.qpos[0, 1])), 6)
((201, 2), 0.01, 10.0)
>>> abs(w.report["cost_ratio"] - 1) < 0.01  # the cost is the Riccati value x0' P x0 / 2
True
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: the controllers of each plant (``agent:DIR``: a saved agent), the first one the default
CONTROLLERS = {"cartpole": ("lqr", "agent:DIR"), "triple_pendulum": ("lqr",),
               "building": ("lqr",), "diffdrive": ("computed-torque", "lqr", "agent:DIR"),
               "arena": ("fuzzy",)}
#: the angle a pendulum starts tilted by when no ``theta0_deg`` is given (sign from the seed)
DEFAULT_TILT_DEG = 5.0


@dataclass
class Watch:
    """A run to watch: ``qpos`` rows every ``dt`` s on ``model`` (a ``mujoco.MjModel``), the
    camera to watch it through, mocap body positions per row (or ``None``) and the report."""

    model: Any
    qpos: np.ndarray
    dt: float
    report: dict[str, Any]
    camera: str | None = None
    mocap_pos: np.ndarray | None = field(default=None, repr=False)

    def write(self, path: str, **options: Any) -> dict[str, Any]:
        """Render the run into ``path`` (see :func:`toolbox.sim.video.write`).

        Examples
        --------
        >>> lqr("cartpole", seconds=0.1).write("run.avi")
        Traceback (most recent call last):
        ...
        ValueError: --render 'run.avi': extension '.avi' is not allowed; allowed: .gif, .mp4 (the whole run), .png (the final frame)
        """
        from toolbox.sim import video

        return video.write(self.model, self.qpos, path, dt=self.dt, camera=self.camera,
                           mocap_pos=self.mocap_pos, **options)


def check_seconds(seconds: float) -> float:
    """Refuse a run length outside ``(0, 600]`` seconds.

    Examples
    --------
    >>> check_seconds(0)
    Traceback (most recent call last):
    ...
    ValueError: --seconds 0 is not allowed; allowed: a number in (0, 600] (simulated seconds)
    """
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and 0 < seconds <= 600):
        raise ValueError(f"--seconds {seconds!r} is not allowed; allowed: a number in (0, 600] "
                         "(simulated seconds)")
    return float(seconds)


def _tilt(theta0_deg: float | None, seed: int) -> float:
    """The initial tilt in radians: ``theta0_deg``, else ``DEFAULT_TILT_DEG`` with a seeded sign
    (the draw of :func:`toolbox.sim.closed_loop.initial_state`)."""
    if theta0_deg is None:
        return math.radians(DEFAULT_TILT_DEG) * float(np.random.default_rng(seed).choice([-1.0, 1.0]))
    if not (math.isfinite(theta0_deg) and abs(theta0_deg) < 90):
        raise ValueError(f"--theta0 {theta0_deg!r} is not allowed; allowed: degrees in (-90, 90)")
    return math.radians(theta0_deg)


def lqr(plant: str, *, seconds: float = 10.0, seed: int = 0,
        theta0_deg: float | None = None) -> Watch:
    """The twin-designed LQR on the MuJoCo ``plant`` (cartpole, triple_pendulum, building),
    from the first pole joint tilted by ``theta0_deg`` degrees (pendulums; default
    ``DEFAULT_TILT_DEG`` with a seeded sign) or seeded storey drifts (building).

    Examples
    --------
    >>> lqr("building", theta0_deg=3.0)
    Traceback (most recent call last):
    ...
    ValueError: --theta0 does not apply to building (it has no pole); allowed with: cartpole, triple_pendulum
    """
    from toolbox.sim.closed_loop import initial_state, lqr_rollout
    from toolbox.sim.loading import load_model

    seconds = check_seconds(seconds)
    if plant == "building" and theta0_deg is not None:
        raise ValueError("--theta0 does not apply to building (it has no pole); allowed with: "
                         "cartpole, triple_pendulum")
    x0 = initial_state(plant, seed)
    if plant != "building":
        x0[1] = _tilt(theta0_deg, seed)
    run = lqr_rollout(plant, x0, seconds)
    model = load_model(plant)
    report = {"x0": x0, "theta0_deg": None if plant == "building" else math.degrees(x0[1]),
              "final_state_norm": float(np.linalg.norm(run.states[-1])),
              "max_abs_input": float(np.abs(run.inputs).max()), "cost": run.cost,
              "riccati_value": run.predicted, "cost_ratio": run.cost / run.predicted if run.predicted > 0 else None,
              "saturated_steps": run.saturated}
    return Watch(model, run.states[:, :model.nq], float(model.opt.timestep), report)


def hdp_agent(folder: str, *, seconds: float = 10.0, seed: int = 0,
              theta0_deg: float | None = None) -> Watch:
    """Every run of a saved HDP-family cart-pole actor balancing the MJCF cart-pole from the
    same tilt (no noise, no learning); the run shown is the first that stays up, else the one
    that stays up longest. After a failure (Si & Wang's 12 degree / 2.4 m box) the run goes on.

    Examples
    --------
    >>> hdp_agent("/nonexistent")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: /nonexistent holds no saved agent...
    """
    import dataclasses

    import torch

    from toolbox.adp import io
    from toolbox.adp.tasks import CartPole
    from toolbox.adp.tasks_mjcf import MjcfCartPole

    seconds = check_seconds(seconds)
    agent, task, meta = io.load(folder)
    if not isinstance(task, CartPole):
        raise ValueError(  # noqa: TRY004 (a wrong saved plant is a bad argument value)
            f"the agent in {folder} was trained on {meta['plant']!r}; allowed in MuJoCo: "
            "HDP-family agents of cartpole or mjcf:cartpole")
    shared = {f.name: getattr(task, f.name) for f in dataclasses.fields(CartPole)
              if f.name != "name"}
    plant = MjcfCartPole(**shared)
    tilt = _tilt(theta0_deg, seed)
    x = torch.zeros(agent.runs, 4, dtype=torch.float64)
    x[:, 1] = tilt
    steps = round(seconds / plant.params.dt)
    states, up = [x.numpy().copy()], np.full(agent.runs, steps)
    with torch.no_grad():
        for t in range(steps):
            x = plant.step(x, plant.command(agent.act(plant.observe(x))))
            failed = plant.failed(x).numpy() & (up == steps)
            up[failed] = t + 1
            states.append(x.numpy().copy())
    shown = int(np.flatnonzero(up == steps)[0]) if (up == steps).any() else int(np.argmax(up))
    trajectory = np.array(states)[:, shown, :plant.model.nq]
    report = {"algo": meta["algo"], "trained_on": meta["plant"], "runs": agent.runs,
              "theta0_deg": math.degrees(tilt), "runs_up": int((up == steps).sum()),
              "seconds_up_per_run": (up * plant.params.dt).tolist(), "shown_run": shown,
              "shown_final_theta_deg": math.degrees(float(trajectory[-1, 1]))}
    return Watch(plant.model, trajectory, float(plant.params.dt), report)


def check_saved(folder: str) -> str:
    """The family (``"hdp"`` or ``"vgl"``) of the saved agent in ``folder`` if it can be watched
    in MuJoCo (cart-pole HDP-family agents, robot value-gradient agents), else ``ValueError``.

    Examples
    --------
    >>> check_saved("/nonexistent")
    Traceback (most recent call last):
    ...
    FileNotFoundError: /nonexistent holds no saved agent (no agent.json)
    """
    import json
    from pathlib import Path

    meta_file = Path(folder) / "agent.json"
    if not meta_file.is_file():
        raise FileNotFoundError(f"{folder} holds no saved agent (no agent.json)")
    meta = json.loads(meta_file.read_text())
    family, plant = meta.get("family", "hdp"), meta.get("plant")
    allowed = {"hdp": ("cartpole", "mjcf:cartpole"), "vgl": ("diffdrive", "mjcf:diffdrive")}
    if plant not in allowed.get(family, ()):
        raise ValueError(f"--render: the agent in {folder} ({family} family) was trained on "
                         f"{plant!r}, which has no MuJoCo model to watch; allowed: HDP-family "
                         "agents of cartpole, mjcf:cartpole, value-gradient agents of diffdrive, "
                         "mjcf:diffdrive")
    return str(family)


def saved_agent(folder: str, *, steps: int | None = None, seed: int = 0) -> Watch:
    """A saved agent (``toolbox train ... --save DIR``) on its MJCF plant: an HDP-family
    cart-pole actor (:func:`hdp_agent`) or a value-gradient robot actor (:func:`robot`), for
    ``steps`` control steps (default 10 s).

    Examples
    --------
    >>> saved_agent("/nonexistent")
    Traceback (most recent call last):
    ...
    FileNotFoundError: /nonexistent holds no saved agent (no agent.json)
    """
    family = check_saved(folder)
    period = 0.02 if family == "hdp" else 0.01
    seconds = 10.0 if steps is None else steps * period
    if family == "hdp":
        return hdp_agent(folder, seconds=seconds, seed=seed)
    return robot("agent", folder=folder, seconds=seconds, seed=seed)


def _circle_radius(xy: np.ndarray) -> float:
    """Radius of the least-squares circle ``x^2 + y^2 + D x + E y + F = 0`` through ``xy``."""
    a = np.column_stack([xy, np.ones(len(xy))])
    (d, e, f), *_ = np.linalg.lstsq(a, -(xy**2).sum(1), rcond=None)
    return float(np.sqrt(d * d / 4 + e * e / 4 - f))


def robot(controller: str = "computed-torque", *, seconds: float = 10.0, seed: int = 0,
          folder: str | None = None, rho: float = 0.001) -> Watch:
    """The MJCF robot tracking the circle reference from rest, under ``controller``:
    ``"computed-torque"`` (inverse dynamics with the true model,
    :func:`toolbox.vgl.references.computed_torque`), ``"lqr"`` (:func:`toolbox.vgl.references.lqr`)
    or ``"agent"`` (the saved value-gradient actor in ``folder``, every run; ``rho`` is then the
    one it was trained at). The run's wheel-torque disturbance is drawn from ``seed``.

    The report holds the reference, each run's velocity RMS error and final error, and the
    radius of the circle the axle centre drives over the second half against the reference's
    ``v_r / omega_r``; the run shown is the one with the smallest RMS error.

    Examples
    --------
    >>> w = robot(seconds=3.0)
    >>> w.report["final_velocity_error"][0] < 1e-2
    True
    >>> abs(w.report["circle_radius"] / w.report["reference_radius"] - 1) < 0.02
    True
    """
    import torch

    from toolbox.vgl import references
    from toolbox.vgl.mjcf_task import MJCFRobotTracking

    seconds = check_seconds(seconds)
    agent, meta = None, {}
    if controller == "agent":
        from toolbox.vgl import io

        agent, meta = io.load(folder)
        if meta["plant"] not in ("diffdrive", "mjcf:diffdrive"):
            raise ValueError(f"the agent in {folder} was trained on {meta['plant']!r}; allowed "
                             "in MuJoCo: value-gradient agents of diffdrive or mjcf:diffdrive")
        rho = 0.001 if meta["rho"] is None else meta["rho"]
    elif controller not in ("computed-torque", "lqr"):
        raise ValueError(f"--controller {controller!r} is not allowed for diffdrive; allowed: "
                         f"{', '.join(CONTROLLERS['diffdrive'])}")

    class Watched(MJCFRobotTracking):
        """The MJCF task, keeping every run's joint positions after each period."""

        def reset(self, runs: int, batch: int, generator: torch.Generator) -> torch.Tensor:
            x = super().reset(runs, batch, generator)
            self.kept = [self._qpos()]
            return x

        def advance(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
            out = super().advance(x, u)
            self.kept.append(self._qpos())
            return out

        def _qpos(self) -> np.ndarray:
            return np.array([row[0].qpos.copy() for row in self._datas])

        def model_of(self, run: int) -> Any:
            return self._models[run]

    task = Watched(rho=rho)
    runs = 1 if agent is None else agent.runs
    x = task.reset(runs, 1, torch.Generator().manual_seed(int(seed) + 7919))
    law = {"computed-torque": references.computed_torque, "lqr": references.lqr}.get(controller)
    law = law(task) if law else None
    states = agent.initial_states(1) if agent is not None else None
    errors = [x[:, 0].numpy().copy()]
    steps = round(seconds / task.p.dt)
    with torch.no_grad():
        for _ in range(steps):
            if agent is None:
                u = law(x)
            else:
                u, states = agent.act(x, states)
            x = task.advance(x, u)
            errors.append(x[:, 0].numpy().copy())
    err = np.array(errors)                      # (T, runs, 2)
    rms = np.sqrt(np.nanmean((err**2).sum(-1), axis=0))
    shown = int(np.nanargmin(np.where(np.isfinite(rms), rms, np.inf)))
    qpos = np.array(task.kept)[:, shown]
    half = qpos[len(qpos) // 2:, :2]
    v_r, w_r = task.reference
    report = {"controller": controller if agent is None else f"agent ({meta['algo']})",
              "rho": rho, "runs": runs, "reference": [v_r, w_r],
              "velocity_rms_error": rms.tolist(),
              "final_velocity_error": np.linalg.norm(err[-1], axis=-1).tolist(),
              "shown_run": shown, "reference_radius": v_r / w_r,
              "circle_radius": _circle_radius(half) if np.isfinite(half).all() else None}
    return Watch(task.model_of(shown), qpos, float(task.p.dt), report, camera="above")


def _grid_path(maze: Any) -> list[tuple[int, ...]]:
    """A shortest path of cells from the maze's start to its goal (down the BFS distances)."""
    dist = maze.distances(maze.goal)
    if dist[maze.index(maze.start)] < 0:
        raise ValueError("the arena grid has no path from the start to the goal")
    path = [maze.start]
    while path[-1] != maze.goal:
        here = dist[maze.index(path[-1])]
        path.append(next(nxt for a in range(maze.n_actions)
                         if dist[maze.index(nxt := maze.move(path[-1], a)[0])] == here - 1))
    return path


def arena_frames(model: Any, drive: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(qpos, mocap_pos)`` rows of a :class:`toolbox.planning.arena.DriveResult` at its
    control period: the pose ``[x, y, heading]`` on the robot's joints (wheels at rest), the
    added box parked until the tick the drive placed it (after a third of the planned length
    was driven, the rule of :func:`toolbox.planning.arena.drive`), then where it was put.

    Examples
    --------
    >>> from toolbox.planning.arena import build_model, DriveResult
    >>> m = build_model()
    >>> run = DriveResult(np.zeros((4, 3)), 0, 1.0, 0.0, False, 0.16, None, [(0, 0), (1, 0)])
    >>> [a.shape for a in arena_frames(m, run)]
    [(4, 6), (4, 1, 3)]
    """
    traj = np.asarray(drive.trajectory, dtype=float)
    qpos = np.zeros((len(traj), model.nq))
    for col, name in enumerate(("x", "y", "yaw")):
        qpos[:, model.jnt_qposadr[model.joint(name).id]] = traj[:, col]
    mocap = np.tile(model.body_pos[model.body("new_obstacle").id], (len(traj), 1, 1))
    if drive.new_obstacle is not None:
        plan = sum(math.dist(a, b) for a, b in itertools.pairwise(drive.waypoints))
        travelled = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(traj[:, :2], axis=0), axis=1))]
        tick = int(np.argmax(travelled > plan / 3))
        mocap[tick:, 0] = [*drive.new_obstacle, model.body_pos[model.body("new_obstacle").id][2]]
    return qpos, mocap


def arena_watch(drives: list[Any]) -> Watch:
    """The drives of :func:`toolbox.planning.arena.plan_arena` one after the other, as one
    :class:`Watch` of the arena seen from above.

    Examples
    --------
    >>> from toolbox.planning.arena import DriveResult
    >>> run = DriveResult(np.zeros((4, 3)), 0, 1.0, 0.0, False, 0.16, None, [(0, 0), (1, 0)])
    >>> arena_watch([run, run]).qpos.shape
    (8, 6)
    >>> arena_watch([])
    Traceback (most recent call last):
    ...
    ValueError: --render: no robot was driven (no greedy path reached the goal); nothing to show
    """
    from toolbox.planning import arena as arena_mod

    if not drives:
        raise ValueError("--render: no robot was driven (no greedy path reached the goal); "
                         "nothing to show")
    model = arena_mod.build_model()
    rows = [arena_frames(model, d) for d in drives]
    report = {"robots_shown": len(drives)}
    return Watch(model, np.concatenate([q for q, _ in rows]), arena_mod.CONTROL_PERIOD, report,
                 camera="above", mocap_pos=np.concatenate([m for _, m in rows]))


def arena(*, seconds: float = 120.0, seed: int = 0, new_obstacle: bool = True) -> Watch:
    """The fuzzy obstacle avoider driving the MJCF robot through the arena along the grid's
    shortest path (waypoints by line of sight), from a seeded heading, with the box added
    mid-run; stops at the goal or after ``seconds``.

    Examples
    --------
    >>> w = arena(seconds=2.0)
    >>> w.report["collisions"], w.qpos.shape[1], w.dt
    (0, 6, 0.04)
    """
    from toolbox.planning import arena as arena_mod

    seconds = check_seconds(seconds)
    grid = arena_mod.arena_grid()
    wps = arena_mod.waypoints(grid, _grid_path(grid.maze))
    heading = float(np.random.default_rng(seed).uniform(-np.pi, np.pi))
    model = arena_mod.build_model()
    res = arena_mod.drive(model, grid, wps, heading, new_obstacle=new_obstacle,
                          time_limit=seconds)
    qpos, mocap = arena_frames(model, res)
    report = {"heading0_deg": math.degrees(heading), "waypoints": wps, "reached": res.reached,
              "time_s": res.time_s, "collisions": res.collisions,
              "min_clearance": res.min_clearance, "path_length": res.path_length,
              "new_obstacle": res.new_obstacle}
    return Watch(model, qpos, arena_mod.CONTROL_PERIOD, report, camera="above", mocap_pos=mocap)
