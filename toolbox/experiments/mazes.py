"""Maze learners on the seed's 2-D and 3-D mazes: learning curves over runs, final steps vs BFS.

:func:`run` trains every learner of :data:`toolbox.mazes.ALGORITHMS` (tabular and HDP family) on
both mazes for ``runs`` (20) runs of ``episodes`` (100) episodes, draws the value MSE against
value iteration's ``V*``, steps per episode and accumulated reward per episode (mean over runs
and the 10-90 % band) as in paper IV Figs. 21-24 and paper V Figs. 20-23,
and tabulates the final steps per episode against the shortest path found by breadth-first search.
``python -m toolbox.experiments.mazes`` writes the figures into ``reports/figures/`` and its section
of ``reports/planning.md``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolbox.mazes import ALGORITHMS, Maze, TrainResult, train

MAZES = ("maze2d", "maze3d")


@dataclass
class MazeStudy:
    """Results per ``(maze, algo)``, and the figure files written."""

    results: dict[tuple[str, str], TrainResult]
    figures: list[str] = field(default_factory=list)


def plot_curves(results: dict[str, TrainResult], key: str, path: str | Path, *,
                title: str) -> Path:
    """Mean over runs and the 10-90 % band of ``steps`` or ``returns`` per episode, per learner.

    Examples
    --------
    >>> import os, tempfile
    >>> res = {"q": train(Maze.builtin("maze2d"), "q", runs=2, episodes=3)}
    >>> os.path.exists(plot_curves(res, "steps", os.path.join(tempfile.mkdtemp(), "s.png"),
    ...                            title="demo"))
    True
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for algo, res in results.items():
        curve = getattr(res, key)
        episodes = np.arange(1, curve.shape[1] + 1)
        low, high = np.percentile(curve, [10, 90], axis=0)
        (line,) = ax.plot(episodes, curve.mean(axis=0), label=algo)
        ax.fill_between(episodes, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
    if key == "steps":
        shortest = next(iter(results.values())).shortest_path
        ax.axhline(shortest, color="k", linestyle=":", label=f"shortest path ({shortest})")
        ax.set_yscale("log")
        ax.set_ylabel("steps per episode")
    elif key == "mse":
        ax.set_ylim(bottom=0)
        ax.set_ylabel("MSE of state values vs V* (value iteration)")
    else:
        ax.set_ylabel("accumulated reward per episode")
    runs = next(iter(results.values())).steps.shape[0]
    ax.set_xlabel("episode")
    ax.set_title(f"{title}: mean of {runs} runs, band 10-90 %")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def markdown_table(results: dict[tuple[str, str], TrainResult]) -> str:
    """Final steps per episode against the BFS shortest path, one row per maze and learner.

    Examples
    --------
    >>> res = {("maze2d", "q"): train(Maze.builtin("maze2d"), "q", runs=2, episodes=3)}
    >>> print(markdown_table(res).splitlines()[0])
    | maze | learner | shortest path (BFS) | final steps/episode | greedy path (mean) | reaches goal % | shortest % | final MSE | wall s |
    """
    header = ("| maze | learner | shortest path (BFS) | final steps/episode | greedy path (mean) "
              "| reaches goal % | shortest % | final MSE | wall s |")
    lines = [header, "|---|---|---|---|---|---|---|---|---|"]
    for (maze, algo), res in results.items():
        s = res.summary()
        reached = res.greedy_steps[res.greedy_steps >= 0]
        greedy = f"{reached.mean():.2f}" if reached.size else "-"
        lines.append(f"| {maze} | {algo} | {s['shortest_path']} | "
                     f"{s['final_steps_per_episode']:.2f} | {greedy} | {s['success_rate']:.0f} | "
                     f"{s['optimal_rate']:.0f} | {s['final_mse']:.4f} | {s['wall_s']:.1f} |")
    return "\n".join(lines)


def run(out_dir: str | Path = "reports/figures", *, runs: int = 20, episodes: int = 100,
        seed: int = 0, algos: tuple[str, ...] = ALGORITHMS,
        mazes: tuple[str, ...] = MAZES) -> MazeStudy:
    """Train every learner on every maze and write the two curve figures per maze.

    Examples
    --------
    >>> import tempfile
    >>> study = run(tempfile.mkdtemp(), runs=2, episodes=3, algos=("q",), mazes=("maze2d",))
    >>> [Path(f).name for f in study.figures]
    ['maze2d_mse.png', 'maze2d_steps.png', 'maze2d_reward.png']
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    study = MazeStudy(results={})
    for name in mazes:
        maze = Maze.builtin(name)
        per_algo = {algo: train(maze, algo, runs=runs, episodes=episodes, seed=seed)
                    for algo in algos}
        study.results.update({(name, algo): res for algo, res in per_algo.items()})
        for key, stem, label in (("mse", "mse", "MSE learning curves"),
                                 ("steps", "steps", "steps per episode"),
                                 ("returns", "reward", "accumulated reward")):
            path = plot_curves(per_algo, key, out / f"{name}_{stem}.png",
                               title=f"{name}, {label}")
            study.figures.append(str(path))
    return study


def report(study: MazeStudy, *, runs: int, episodes: int, seed: int) -> str:
    """``reports/planning.md``: set-up, the table, and the figures.

    Examples
    --------
    >>> study = MazeStudy({("maze2d", "q"): train(Maze.builtin("maze2d"), "q", runs=1,
    ...                                           episodes=2)}, ["reports/figures/maze2d_steps.png"])
    >>> "![maze2d_steps]" in report(study, runs=1, episodes=2, seed=0)
    True
    """
    config = next(iter(study.results.values())).config
    figures = "\n".join(f"![{Path(f).stem}](figures/{Path(f).name})" for f in study.figures)
    return f"""# Mazes and path planning

## 1. Maze learners against the exact shortest path

Generated by `python -m toolbox.experiments.mazes --runs {runs} --episodes {episodes} \
--seed {seed}`.

Mazes of the seed (docs/mazes_planning.md 1): 2-D 7x7, start (0, 0), goal (6, 6), 10 obstacles (the
caption lists (3, 6) twice); 3-D 5x5x5, start (0, 0, 0), goal (4, 4, 4), 12 obstacles. Reward 1
for reaching the goal, -0.001 for bumping into an obstacle or the boundary (the agent stays), 0
otherwise; 4 or 6 actions. Shortest paths by breadth-first search (checked in the tests against
scipy's graph search).

Learners: SARSA(0), SARSA(lambda), Q-learning, Watkins's Q(lambda), Dyna-Q, and the HDP family
with tabular critics (`toolbox/mazes/adp.py`: HDP(0) and batch HDP(lambda) with a state-value
critic and the grid's transition table as model network, ADHDP and NSHDP(lambda) with
action-dependent critics and a softmax actor); {runs} runs of {episodes} episodes each, seed {seed}. Config: alpha {config.alpha}, gamma
{config.gamma}, lambda {config.lam}, epsilon-greedy from {config.epsilon} decaying by
{config.epsilon_decay} per episode (floor {config.epsilon_min}), Dyna-Q {config.planning_steps}
planning steps per real step, actor step {config.lr_actor}, NSHDP n = {config.n_steps}, HDP(lambda)
batch every {config.batch_steps} steps and at the end of an episode, episodes cut at
{config.max_steps} steps.

*MSE*: after every episode, the mean squared error of the learner's state values (max_a Q for
the tabular learners, V for HDP, J(s, A(s)) for ADHDP, the lambda-weighted J0/Jl for NSHDP)
against the optimal values V* computed by value iteration on the known maze (V*(s) =
gamma^(d(s)-1), d the BFS distance to the goal; the tests hold the two against each other), over
every free cell that reaches the goal, so cells the greedy policy no longer visits keep their
error. *final steps/episode*: mean over runs of the last episode's steps (exploration rate
{config.epsilon_at(episodes - 1):.4f}); *greedy path*: steps of the greedy policy (first maximum)
from start to goal; *reaches goal %*: runs whose greedy policy reaches the goal; *shortest %*:
runs whose greedy path is a shortest path.

{markdown_table(study.results)}

Exploration: with epsilon starting at 0.2 (decay 0.95) instead of 1, Watkins's Q(0.95) was
trapped on maze2d (20 runs, 100 episodes, seed 0): final steps per episode 1010.5, 4 runs still
cut off at 5000 steps in episode 100, 2 of them never reached the goal in any episode, and the
greedy policy reaches it in 80 % of the runs. The traces spread the bump penalty over the visited
pairs and the greedy policy circles between two cells.

Value MSE, steps per episode (log scale, dotted: the shortest path) and accumulated reward per
episode, mean over runs with the 10-90 % band:

{figures}
"""


def main(argv: list[str] | None = None) -> int:
    """Write the figures into ``reports/figures/`` and the section into
    ``reports/planning_mazes.part.md`` (joined into ``planning.md`` by
    :mod:`toolbox.experiments.planning`)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reports", default="reports", help="folder of planning.md")
    args = parser.parse_args(argv)
    reports = Path(args.reports)
    study = run(reports / "figures", runs=args.runs, episodes=args.episodes, seed=args.seed)
    (reports / "planning_mazes.part.md").write_text(report(study, runs=args.runs,
                                                           episodes=args.episodes, seed=args.seed))
    print(markdown_table(study.results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
