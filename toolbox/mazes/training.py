"""Train any maze learner over independent runs: the tabular ones and the HDP family.

All randomness comes from one ``numpy.random.Generator`` seeded by ``seed``; each run gets its own
child generator (``Generator.spawn``), so run ``r`` is the same whatever the number of runs.

Examples
--------
>>> from toolbox.mazes.grid import Maze
>>> res = train(Maze.builtin("maze2d"), "dyna-q", runs=2, episodes=60, seed=0)
>>> res.steps.shape, res.greedy_steps.tolist(), res.shortest_path
((2, 60), [12, 12], 12)
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from toolbox.mazes import adp, tabular
from toolbox.mazes.grid import Maze
from toolbox.mazes.tabular import TabularConfig
from toolbox.progress import progress

#: every learner: the tabular ones, then the HDP family
ALGORITHMS = tabular.ALGORITHMS + adp.ALGORITHMS


@dataclass
class TrainResult:
    """Learning curves and final tables of ``runs`` runs of one learner on one maze.

    Attributes
    ----------
    algo : the learner.
    steps : steps of every episode, shape ``(runs, episodes)``.
    returns : accumulated (undiscounted) reward of every episode, shape ``(runs, episodes)``.
    mse : MSE of the state values against the optimal ``V*`` after every episode,
        ``(runs, episodes)`` (see :class:`~toolbox.mazes.tabular.Curves`).
    q : final preferences (Q table, HDP's model look-ahead, the actor's preferences),
        ``(runs, n_states, n_actions)``.
    greedy_steps : steps of the greedy policy from start to goal per run, -1 if it never arrives.
    shortest_path : fewest steps from start to goal (breadth-first search).
    config : the hyper-parameters.
    wall_s : wall-clock seconds of the training.
    """

    algo: str
    steps: np.ndarray
    returns: np.ndarray
    mse: np.ndarray
    q: np.ndarray
    greedy_steps: np.ndarray
    shortest_path: int
    config: TabularConfig
    wall_s: float

    def summary(self) -> dict[str, Any]:
        """The headline numbers as plain Python values.

        ``final_steps_per_episode`` is the mean over runs of the last episode's steps (with the
        exploration rate of that episode); ``success_rate`` the percentage of runs whose greedy
        policy reaches the goal; ``optimal_rate`` the percentage whose greedy path is a shortest
        path; ``final_mse`` the mean over runs of the last episode's value MSE.

        Examples
        --------
        >>> res = train(Maze.builtin("maze2d"), "q", runs=1, episodes=2, seed=0)
        >>> s = res.summary()
        >>> s["shortest_path"], s["runs"], s["episodes"]
        (12, 1, 2)
        """
        reached = self.greedy_steps >= 0
        return {
            "algo": self.algo,
            "runs": int(self.steps.shape[0]),
            "episodes": int(self.steps.shape[1]),
            "final_steps_per_episode": float(self.steps[:, -1].mean()),
            "shortest_path": self.shortest_path,
            "greedy_steps": self.greedy_steps.tolist(),
            "success_rate": 100.0 * float(reached.mean()),
            "optimal_rate": 100.0 * float((self.greedy_steps == self.shortest_path).mean()),
            "final_return": float(self.returns[:, -1].mean()),
            "final_mse": float(self.mse[:, -1].mean()),
            "final_steps_per_run": self.steps[:, -1].tolist(),
            "config": asdict(self.config),
            "wall_s": self.wall_s,
        }


def greedy_steps(maze: Maze, q: np.ndarray) -> int:
    """Steps the greedy policy of ``q`` (first maximum) takes from start to goal, -1 if never.

    A deterministic policy that has not arrived after ``n_states`` steps has revisited a cell
    and loops for ever, so ``n_states`` steps decide it.

    Examples
    --------
    >>> maze = Maze((3, 1), start=(0, 0), goal=(2, 0))
    >>> right, left = np.eye(4)[0], np.eye(4)[1]
    >>> greedy_steps(maze, np.tile(right, (3, 1))), greedy_steps(maze, np.tile(left, (3, 1)))
    (2, -1)
    """
    nxt, _, done = maze.tables
    s = maze.index(maze.start)
    for t in range(1, maze.n_states + 1):
        a = int(np.argmax(q[s]))
        if done[s, a]:
            return t
        s = int(nxt[s, a])
    return -1


def train(maze: Maze, algo: str, *, runs: int = 20, episodes: int = 100, seed: int = 0,
          config: TabularConfig | None = None, progress_bar: bool | None = None) -> TrainResult:
    """Run ``algo`` ``runs`` times on ``maze`` for ``episodes`` episodes each.

    Parameters
    ----------
    maze : the maze.
    algo : one of :data:`ALGORITHMS`.
    runs, episodes : positive integers.
    seed : seed of the one generator all randomness comes from.
    config : hyper-parameters (default :class:`TabularConfig()`).
    progress_bar : draw a bar over runs (default: when stderr is a terminal).

    Examples
    --------
    >>> res = train(Maze.builtin("maze2d"), "hdp-lambda", runs=2, episodes=5, seed=1)
    >>> res.returns.shape, res.mse.shape
    ((2, 5), (2, 5))
    >>> train(Maze.builtin("maze2d"), "td", runs=1)
    Traceback (most recent call last):
    ...
    ValueError: algo='td' is not known; allowed: sarsa, sarsa-lambda, q, q-lambda, dyna-q, hdp, \
hdp-lambda, adhdp, nshdp
    """
    if algo not in ALGORITHMS:
        raise ValueError(f"algo={algo!r} is not known; allowed: {', '.join(ALGORITHMS)}")
    for name, value in (("runs", runs), ("episodes", episodes)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name}={value!r} is not allowed; allowed: an integer >= 1")
    config = TabularConfig() if config is None else config
    if not isinstance(config, TabularConfig):
        raise TypeError(f"config={config!r} is not allowed; allowed: a TabularConfig or None")
    run_once = tabular.run_once if algo in tabular.ALGORITHMS else adp.run_once
    t0 = time.perf_counter()
    curves = [run_once(maze, algo, episodes, config, rng)
              for rng in progress(np.random.default_rng(seed).spawn(runs), desc=algo,
                                  total=runs, unit="run", enabled=progress_bar)]
    q = np.stack([c.preferences for c in curves])
    return TrainResult(algo=algo, steps=np.stack([c.steps for c in curves]),
                       returns=np.stack([c.returns for c in curves]),
                       mse=np.stack([c.mse for c in curves]), q=q,
                       greedy_steps=np.array([greedy_steps(maze, qr) for qr in q]),
                       shortest_path=maze.shortest_path(), config=config,
                       wall_s=time.perf_counter() - t0)
