"""Dyna-HDP path planning (seed paper II Figs. 8-16) on the arena's grid and in MuJoCo.

:func:`exploration_study` (Fig. 8): one-step Q-learning with epsilon-greedy exploration against
k-max certainty. :func:`learner_study` (Fig. 9): Dyna-HDP (k-max and epsilon-greedy) against
Q-learning, SARSA(lambda) and Dyna-Q (:mod:`toolbox.mazes`, epsilon-greedy). :func:`sharing_study`
(Figs. 10-14): 1, 2 and 5 robots sharing one model. :func:`arena_study` (Figs. 15-16): the MJCF
robot driven by the fuzzy controller along each robot's plan, with the new obstacle.
``python -m toolbox.experiments.planning`` writes the figures into ``reports/figures/plan_*`` and
``reports/planning.md`` (with the maze section written by :mod:`toolbox.experiments.mazes`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from toolbox.mazes import TabularConfig, train
from toolbox.planning.arena import ArenaRun, arena_grid, plan_arena, random_starts
from toolbox.planning.dyna import DynaConfig, converged_at, run


def _band(ax: Any, curves: np.ndarray, label: str) -> None:
    episodes = np.arange(1, curves.shape[1] + 1)
    low, high = np.percentile(curves, [10, 90], axis=0)
    (line,) = ax.plot(episodes, curves.mean(axis=0), label=label)
    ax.fill_between(episodes, low, high, color=line.get_color(), alpha=0.2, linewidth=0)


def _save(fig: Any, ax: Any, path: Path, title: str, shortest: int | None) -> str:
    import matplotlib.pyplot as plt

    if shortest is not None:
        ax.axhline(shortest, color="k", linestyle=":", label=f"shortest path ({shortest})")
    ax.set_yscale("log")
    ax.set_xlabel("episode")
    ax.set_ylabel("steps per episode")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return str(path)


def _conv(steps: np.ndarray, shortest: int) -> list[int | None]:
    return [converged_at(row, shortest) for row in steps]


def _optimal(paths: list[Any], shortest: int) -> float:
    """Percentage of greedy paths (cell lists, ``None``: never arrives) that are shortest."""
    return 100.0 * float(np.mean([p is not None and len(p) - 1 == shortest for p in paths]))


def _conv_text(conv: list[int | None]) -> str:
    ok = [c for c in conv if c is not None]
    mean = f"{np.mean(ok):.1f}" if ok else "-"
    return f"{mean} ({len(ok)}/{len(conv)} converged)"


def exploration_study(out: Path, *, runs: int, episodes: int, seed: int) -> dict[str, Any]:
    """Fig. 8: Q-learning with epsilon-greedy vs k-max certainty on the arena grid.

    Examples
    --------
    >>> import tempfile
    >>> rows = exploration_study(Path(tempfile.mkdtemp()), runs=1, episodes=2, seed=0)
    >>> sorted(rows), rows["k-max"]["converge"]
    (['epsilon', 'figure', 'k-max'], [None])
    """
    import matplotlib.pyplot as plt

    maze = arena_grid().maze
    rows = {}
    fig, ax = plt.subplots(figsize=(7, 4))
    for exploration in ("epsilon", "k-max"):
        cfg = DynaConfig(algo="q", exploration=exploration)
        results = [run(maze, [maze.start], episodes=episodes, config=cfg, seed=seed + r)
                   for r in range(runs)]
        steps = np.stack([res.steps[0] for res in results])
        rows[exploration] = {"final_steps": float(steps[:, -1].mean()),
                             "converge": _conv(steps, maze.shortest_path()),
                             "first_episode": float(steps[:, 0].mean()),
                             "greedy_optimal": _optimal([res.greedy_paths[0] for res in results],
                                                        maze.shortest_path())}
        _band(ax, steps, f"Q-learning, {exploration}")
    rows["figure"] = _save(fig, ax, out / "plan_exploration.png",
                           f"arena grid: exploration, mean of {runs} runs, band 10-90 %",
                           maze.shortest_path())
    return rows


def learner_study(out: Path, *, runs: int, episodes: int, seed: int) -> dict[str, Any]:
    """Fig. 9: Dyna-HDP against one-step Q-learning, SARSA(lambda) and Dyna-Q, one robot.

    Examples
    --------
    >>> import tempfile
    >>> rows = learner_study(Path(tempfile.mkdtemp()), runs=1, episodes=2, seed=0)
    >>> [name for name in rows if name != "figure"][:2]
    ['dyna-hdp (k-max)', 'dyna-hdp (epsilon)']
    """
    import matplotlib.pyplot as plt

    maze = arena_grid().maze
    curves, optimal = {}, {}
    for exploration in ("k-max", "epsilon"):
        cfg = DynaConfig(exploration=exploration)
        results = [run(maze, [maze.start], episodes=episodes, config=cfg, seed=seed + r)
                   for r in range(runs)]
        name = f"dyna-hdp ({exploration})"
        curves[name] = np.stack([res.steps[0] for res in results])
        optimal[name] = _optimal([res.greedy_paths[0] for res in results], maze.shortest_path())
    for algo in ("q", "sarsa-lambda", "dyna-q"):
        res = train(maze, algo, runs=runs, episodes=episodes, seed=seed)
        curves[f"{algo} (epsilon)"] = res.steps
        optimal[f"{algo} (epsilon)"] = 100.0 * float(np.mean(res.greedy_steps
                                                             == maze.shortest_path()))
    fig, ax = plt.subplots(figsize=(7, 4))
    rows: dict[str, Any] = {}
    for name, steps in curves.items():
        _band(ax, steps, name)
        rows[name] = {"final_steps": float(steps[:, -1].mean()),
                      "converge": _conv(steps, maze.shortest_path()),
                      "total_steps": float(steps.sum(axis=1).mean()),
                      "greedy_optimal": optimal[name]}
    rows["figure"] = _save(fig, ax, out / "plan_learners.png",
                           f"arena grid, one robot: mean of {runs} runs, band 10-90 %",
                           maze.shortest_path())
    return rows


def sharing_study(out: Path, *, runs: int, episodes: int, seed: int) -> dict[str, Any]:
    """Figs. 10-14: 1, 2 and 5 robots sharing one model (Dyna-HDP, k-max certainty).

    Robot 0 starts in the south-west corner in every case, the others on random cells (seeded
    per run); the figure shows robot 0's steps per episode.

    Examples
    --------
    >>> import tempfile
    >>> rows = sharing_study(Path(tempfile.mkdtemp()), runs=1, episodes=2, seed=0)
    >>> len(rows["5"]["all_converge"])
    5
    """
    import matplotlib.pyplot as plt

    grid = arena_grid()
    rows: dict[str, Any] = {}
    fig, ax = plt.subplots(figsize=(7, 4))
    for robots in (1, 2, 5):
        robot0, conv0, conv_all, moves = [], [], [], []
        for r in range(runs):
            rng = np.random.default_rng(seed + r)
            starts = random_starts(grid, robots, rng)
            res = run(grid.maze, starts, episodes=episodes, seed=seed + r)
            robot0.append(res.steps[0])
            conv0.append(res.episodes_to_converge[0])
            conv_all.extend(res.episodes_to_converge)
            moves.append(res.total_moves)
        steps = np.stack(robot0)
        _band(ax, steps, f"{robots} robot(s), robot 0")
        ok_moves = [m for m in moves if m is not None]
        rows[str(robots)] = {"robot0_converge": conv0, "all_converge": conv_all,
                        "robot0_first_episode": float(steps[:, 0].mean()),
                        "robot0_total_steps": float(steps.sum(axis=1).mean()),
                        "total_moves": float(np.mean(ok_moves)) if ok_moves else None,
                        "moves_converged_runs": len(ok_moves)}
    rows["figure"] = _save(fig, ax, out / "plan_sharing.png",
                           f"arena grid, Dyna-HDP sharing one model: mean of {runs} runs",
                           grid.maze.shortest_path())
    return rows


def plot_arena(res: ArenaRun, path: Path, title: str) -> str:
    """Top view: boxes, the new obstacles, each robot's waypoints and driven trajectory.

    Examples
    --------
    >>> import os, tempfile
    >>> res = plan_arena(1, seed=0, episodes=20, time_limit=5)
    >>> os.path.exists(plot_arena(res, Path(tempfile.mkdtemp()) / "a.png", "demo"))
    True
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6))
    for box in res.grid.boxes:
        ax.add_patch(plt.Rectangle((box.centre[0] - box.half[0], box.centre[1] - box.half[1]),
                                   2 * box.half[0], 2 * box.half[1], color="0.5"))
    for k, drive in enumerate(res.drives):
        (line,) = ax.plot(drive.trajectory[:, 0], drive.trajectory[:, 1], label=f"robot {k}")
        wps = np.array(drive.waypoints)
        ax.plot(wps[:, 0], wps[:, 1], "o--", color=line.get_color(), alpha=0.5, markersize=3)
        if drive.new_obstacle is not None:
            x, y = drive.new_obstacle
            ax.add_patch(plt.Rectangle((x - 0.2, y - 0.2), 0.4, 0.4, color=line.get_color(),
                                       alpha=0.8, hatch="xx", fill=False, linewidth=2))
    ax.plot(*res.grid.goal_xy, "g*", markersize=15, label="goal")
    ax.set_xlim(-5.3, 5.3)
    ax.set_ylim(-5.3, 5.3)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return str(path)


def render_frame(res: ArenaRun, path: Path) -> str | None:
    """A MuJoCo frame (camera ``above``) of the first robot that met a new box, where it
    passed closest to it (robot 0 half way if no box was placed).

    Returns ``None`` (and writes nothing) when MuJoCo cannot render here (no OpenGL).
    """
    import matplotlib.pyplot as plt
    import mujoco

    from toolbox.planning.arena import build_model

    drive = next((d for d in res.drives if d.new_obstacle is not None), res.drives[0])
    model = build_model()
    data = mujoco.MjData(model)
    tick = len(drive.trajectory) // 2
    if drive.new_obstacle is not None:
        data.mocap_pos[0] = [*drive.new_obstacle, 0.25]
        gaps = np.hypot(*(drive.trajectory[:, :2] - np.array(drive.new_obstacle)).T)
        tick = int(np.argmin(gaps))
    q = model.jnt_qposadr
    for name, value in zip(("x", "y", "yaw"), drive.trajectory[tick]):
        data.qpos[q[model.joint(name).id]] = value
    mujoco.mj_forward(model, data)
    try:
        renderer = mujoco.Renderer(model, 480, 480)
    except Exception:  # noqa: BLE001 - any OpenGL failure means: no frame
        return None
    renderer.update_scene(data, camera="above")
    plt.imsave(path, renderer.render())
    renderer.close()
    return str(path)


def arena_study(out: Path, *, seed: int, episodes: int) -> dict[str, Any]:
    """Figs. 12-16: plan and drive 1, 2 and 5 robots; trajectories with the new obstacles."""
    rows: dict[str, Any] = {}
    for robots in (1, 2, 5):
        res = plan_arena(robots, seed=seed, episodes=episodes)
        rows[str(robots)] = {**res.summary(),
                        "figure": plot_arena(res, out / f"plan_arena_{robots}.png",
                                             f"{robots} robot(s), seed {seed}: hatched = box "
                                             "added mid-run")}
        if robots == 5:
            rows["frame"] = render_frame(res, out / "plan_arena_frame.png")
    return rows


def seeds_study(*, robots: int, seeds: range, episodes: int,
                known: dict[int, dict[str, Any]] | None = None) -> dict[str, Any]:
    """Collisions of ``robots`` robots over several seeds (starts, headings, new boxes);
    ``known`` holds summaries already computed, by seed."""
    known = known or {}
    return {str(seed): known[seed] if seed in known else
            plan_arena(robots, seed=seed, episodes=episodes).summary() for seed in seeds}


def report(ex: dict[str, Any], le: dict[str, Any], sh: dict[str, Any], ar: dict[str, Any],
           se: dict[str, Any], *, runs: int, episodes: int, seed: int) -> str:
    """The planning section of ``reports/planning.md``."""
    lines: list[str] = []
    add = lines.append
    add("## 2. Dyna-HDP path planning (paper II)\n")
    add("Generated by `python -m toolbox.experiments.planning --stage S --runs "
        f"{runs} --episodes {episodes} --seed {seed}` for S = exploration, learners, sharing, "
        "arena (each under 10 minutes on 2 shared cores; `--stage all` runs them in turn, "
        "`--stage report` only rewrites this file from `reports/planning_<S>.json`).\n")
    add("Grid: the arena (`mjcf/arena.xml`) as 20 x 20 cells of 0.5 m, a cell blocked when its "
        "centre is nearer than 0.7 m to a wall or box (`toolbox/planning/arena.py`); robot 0 "
        "starts at cell (2, 2), the goal is cell (17, 17); BFS shortest path "
        f"{arena_grid().maze.shortest_path()} moves. *Episodes to converge*: first episode from "
        "which every episode takes a shortest path (mean over the runs that converged).\n")
    add(f"### Exploration: epsilon-greedy vs k-max certainty (Fig. 8), Q-learning, {runs} runs\n")
    add("| exploration | first episode steps | final steps | episodes to converge | greedy path "
        "shortest % |")
    add("|---|---|---|---|---|")
    for name in ("epsilon", "k-max"):
        r = ex[name]
        add(f"| {name} | {r['first_episode']:.0f} | {r['final_steps']:.1f} | "
            f"{_conv_text(r['converge'])} | {r['greedy_optimal']:.0f} |")
    add(f"\n![plan_exploration](figures/{Path(ex['figure']).name})\n")
    add(f"### Dyna-HDP against the tabular learners, one robot (Fig. 9), {runs} runs\n")
    add("| learner | total steps over all episodes | final steps | episodes to converge | "
        "greedy path shortest % |")
    add("|---|---|---|---|---|")
    for name, r in le.items():
        if name != "figure":
            add(f"| {name} | {r['total_steps']:.0f} | {r['final_steps']:.1f} | "
                f"{_conv_text(r['converge'])} | {r['greedy_optimal']:.0f} |")
    add("\nThe epsilon-greedy learners still explore in the last episodes (rate 0.95^39 = 0.14 "
        "in episode 40), so no run of theirs takes a shortest path in every late episode; the "
        "last column shows whether their greedy policy has found one.")
    add(f"\nPlanning budgets differ: Dyna-HDP runs {DynaConfig().planning_steps} planning steps "
        f"per real move, Dyna-Q {TabularConfig().planning_steps} per real step (their defaults, "
        "`DynaConfig.planning_steps` and `TabularConfig.planning_steps`). Dyna-HDP here is "
        "tabular on the grid (a table V(s) as critic, the table of tried rules as the model, the "
        "exact look-ahead maximiser as actor), where the seed's Dyna-HDP has critic, action and "
        "model networks on the nine sensor readings, the relative angle and the relative "
        "distance to the goal (`docs/departures.md` section 6).")
    add(f"\n![plan_learners](figures/{Path(le['figure']).name})\n")
    add(f"### Shared experience: 1, 2 and 5 robots, one model (Figs. 10-14), {runs} runs\n")
    add("| robots | robot 0: first episode steps | robot 0: steps over all episodes | robot 0: "
        "episodes to converge | all robots: episodes to converge | moves of all robots until "
        "all converged |")
    add("|---|---|---|---|---|---|")
    for robots in (1, 2, 5):
        r = sh[str(robots)]
        moves = "-" if r["total_moves"] is None else f"{r['total_moves']:.0f}"
        add(f"| {robots} | {r['robot0_first_episode']:.0f} | {r['robot0_total_steps']:.0f} | "
            f"{_conv_text(r['robot0_converge'])} | {_conv_text(r['all_converge'])} | {moves} "
            f"({r['moves_converged_runs']} runs) |")
    one, five = sh["1"], sh["5"]

    def mean_conv(c: list[int | None]) -> float:
        ok = [x for x in c if x is not None]
        return float(np.mean(ok)) if ok else float("nan")

    add(f"\nDoes sharing help? With 5 robots sharing the model, robot 0's first episode takes "
        f"{five['robot0_first_episode']:.0f} moves instead of {one['robot0_first_episode']:.0f} "
        f"alone, and its moves over all {episodes} episodes are "
        f"{five['robot0_total_steps'] / one['robot0_total_steps']:.0%} of its moves alone; the "
        f"robots' mean episodes to converge go from {mean_conv(one['all_converge']):.1f} (1 "
        f"robot) to {mean_conv(five['all_converge']):.1f} (5 robots). The moves of all robots "
        "together before all have converged rise, from "
        f"{one['total_moves'] or float('nan'):.0f} to {five['total_moves'] or float('nan'):.0f}: "
        "sharing speeds each robot's learning per episode, because the others' moves fill the "
        "model it plans with, but the team as a whole does not need fewer moves.")
    add(f"\n![plan_sharing](figures/{Path(sh['figure']).name})\n")
    add("### The MJCF robot in the arena, fuzzy obstacle avoidance (Figs. 12-16), "
        f"seed {seed}\n")
    add("`toolbox plan arena --robots N --seed S --json`. Each robot's greedy plan (line of "
        "sight shortened) is driven by the pure-pursuit follower blended with the fuzzy rules "
        "(`toolbox/planning/fuzzy.py`); once a third of the plan is covered a 0.4 m box is "
        "moved onto the route ahead (hatched). Collisions: control steps at which any robot "
        "geom overlaps a wall or box (`mj_geomDistance < 0`), counted once per stretch.\n")
    add("| robots | episodes to converge (per robot) | collisions | path length m (mean) | "
        "reached goal | new box placed | min clearance per robot m |")
    add("|---|---|---|---|---|---|---|")
    for robots in (1, 2, 5):
        r = ar[str(robots)]
        conv = r["episodes_to_converge"]
        placed = sum(p is not None for p in r["new_obstacle"])
        add(f"| {robots} | {'-' if conv is None else f'{conv:.1f}'} "
            f"{r['episodes_to_converge_per_robot']} | {r['collisions']} | "
            f"{r['path_length']:.2f} | {sum(r['reached'])}/{len(r['reached'])} | "
            f"{placed}/{len(r['new_obstacle'])} | "
            f"{', '.join(f'{c:.3f}' for c in r['min_clearance'])} |")
    add("")
    for n in (1, 2, 5):
        add(f"![plan_arena_{n}](figures/{Path(ar[str(n)]['figure']).name})")
    if ar.get("frame"):
        add("\nA MuJoCo frame (camera `above`, MUJOCO_GL=egl; rangefinder rays in yellow) of "
            "the first of the 5 robots that met a new box (red), where it passed closest to it:"
            f"\n\n![plan_arena_frame](figures/{Path(ar['frame']).name})")
    else:
        add("\nNo MuJoCo frame: rendering needs OpenGL (MUJOCO_GL=egl), not available here.")
    if se:
        drives = sum(len(r["reached"]) for r in se.values())
        robots = next(iter(se.values()))["robots"]
        add(f"\nOver seeds {min(se, key=int)}-{max(se, key=int)} with {robots} robots ({drives} drives; `toolbox "
            f"plan arena --robots {robots} --seed S`):\n")
        add("| seed | collisions | reached | new box placed | min clearance m |")
        add("|---|---|---|---|---|")
        for s, r in se.items():
            placed = sum(p is not None for p in r["new_obstacle"])
            add(f"| {s} | {r['collisions']} | {sum(r['reached'])}/{len(r['reached'])} | "
                f"{placed}/{len(r['new_obstacle'])} | {min(r['min_clearance']):.3f} |")
    add(NOTES)
    return "\n".join(lines) + "\n"


NOTES = """
## 3. Choices, deviations, limits

- *Critics are tables.* The mazes have 49 and 125 cells: every critic and actor is a linear map
  of a one-hot encoding, and its gradient step is the tabular update (`toolbox/mazes/adp.py`).
  HDP uses the grid's transition table as its (identified) model network; ADHDP and NSHDP use a
  softmax actor descended on Si & Wang's actor error with `U_c = 1` (the goal reward); NSHDP's
  CN(lambda) gets a truncated 10-step lambda-return with a 10-step delay.
- *MSE* is against the exact optimal values over all free cells, so cells that the greedy policy
  stops visiting keep their error: the learners that plan over a model (Dyna-Q) drive it lowest,
  the on-policy ones (SARSA, HDP(0)) stay highest. This is not the seed's MSE (its definition is
  not in the seed text).
- *k-max certainty* values uncertain rules optimistically (1, the goal reward) in the critic's
  backups. Without that, a greedy robot with every rule of its state certain circles for ever
  between the least negative cells (the bump penalty makes all values slightly negative); with
  it, the robot heads for the nearest state with an untried rule.
- *Rangefinders*: the seed's 0.2 m reach is less than the distance from the side sensors (on the
  chassis' front edge) to the robot's flanks (0.3 m chassis, 0.45 m wheels), so the arena runs
  set the reach to 1 m through `toolbox.models.diffdrive.params(sensor_range=1.0)` on the
  compiled spec; no MJCF file is edited. The sensors cannot see beside the wheels, so the
  controller remembers what they saw in the last 1.5 m (world frame) and feeds the nearest
  remembered point to the same two fuzzy inputs.
- *Several robots in MuJoCo* drive one after another in the same arena (one robot body in the
  MJCF); they share the planner's model, not the floor, so robot-robot contact is not modelled.
- *The new obstacle* (paper II Fig. 16) is a mocap box moved onto the route once a third of the
  plan is covered, at the first point of the remaining route 1.5 m or more ahead, 0.8 m or more
  from a waypoint and leaving 1.2 m or more to every other box; where the route has no such
  point no box is placed (column *new box placed*). The planner is not told; the fuzzy
  controller has to get round it. The robot is 0.9 m wide; in development runs that left about
  1.1 m it grazed the box or the wall beside it. A min clearance of -0.000 in the tables is
  such a graze (penetration under 1 mm).
- *Rule tables*: the seed names Tables 1 and 2 but not their entries; ours are in
  `toolbox/planning/fuzzy.py` (numpy, no fuzzy library: scikit-fuzzy 0.5.0 installs and imports
  with numpy 2.4.6, but 15 rules per wheel did not need it).
"""


STAGES = ("exploration", "learners", "sharing", "arena")


def main(argv: list[str] | None = None) -> int:
    """Run the study of ``--stage`` (each under 10 minutes on 2 shared cores; ``all``: every
    one), keep its numbers in ``reports/planning_<stage>.json`` and, once all are there, write
    ``reports/planning.md`` (the maze section first, from :mod:`toolbox.experiments.mazes`)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reports", default="reports")
    parser.add_argument("--seeds", type=int, default=5,
                        help="seeds of the 5-robot collision table (0 .. N-1)")
    parser.add_argument("--stage", choices=[*STAGES, "all", "report"], default="all")
    args = parser.parse_args(argv)
    reports = Path(args.reports)
    out = reports / "figures"
    out.mkdir(parents=True, exist_ok=True)
    kw = {"runs": args.runs, "episodes": args.episodes, "seed": args.seed}
    todo = {"all": STAGES, "report": ()}.get(args.stage, (args.stage,))
    for stage in todo:
        if stage == "exploration":
            result: dict[str, Any] = exploration_study(out, **kw)
        elif stage == "learners":
            result = learner_study(out, **kw)
        elif stage == "sharing":
            result = sharing_study(out, **kw)
        else:
            ar = arena_study(out, seed=args.seed, episodes=args.episodes)
            se = seeds_study(robots=5, seeds=range(args.seeds), episodes=args.episodes,
                             known={args.seed: ar["5"]})
            result = {"ar": ar, "se": se}
        result["kw"] = kw
        (reports / f"planning_{stage}.json").write_text(json.dumps(result, default=_plain))
    parts = {stage: reports / f"planning_{stage}.json" for stage in STAGES}
    if not all(p.exists() for p in parts.values()):
        return 0
    got = {stage: json.loads(p.read_text()) for stage, p in parts.items()}
    kws = {stage: got[stage].pop("kw") for stage in STAGES}
    section = report(got["exploration"], got["learners"], got["sharing"], got["arena"]["ar"],
                     got["arena"]["se"], **kws["sharing"])
    mazes = reports / "planning_mazes.part.md"
    written = ("Written by `python -m toolbox.experiments.planning --stage report` (section 2, "
               "from `reports/planning_<stage>.json`) with section 1 from "
               "`reports/planning_mazes.part.md`, which `python -m toolbox.experiments.mazes` "
               "writes.\n\n")
    title, gap, maze_part = (mazes.read_text() if mazes.exists() else "").partition("\n\n")
    (reports / "planning.md").write_text(title + gap + written + maze_part
                                         + ("\n" if maze_part else "") + section)
    print(section)
    return 0


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


if __name__ == "__main__":
    raise SystemExit(main())
