"""The HDP family on grid mazes: HDP(0), HDP(lambda), ADHDP and NSHDP(lambda), tabular critics.

One file, read top to bottom, like :mod:`toolbox.mazes.tabular` (same
:class:`~toolbox.mazes.tabular.TabularConfig`, epsilon-greedy schedule, seeding and
:class:`~toolbox.mazes.tabular.Curves`). The mazes have a few dozen cells, so every network is a
linear map of a one-hot state (or state-action) encoding, i.e. a table; a gradient step on the
squared error of such a map is the tabular update written here. ``docs/adp.md`` gives the
designs, ``docs/mazes_planning.md`` section 3 these maze versions; the seed has only the figure
captions of the maze experiments (paper IV Figs. 21-24, paper V Figs. 20-23), so the
discrete-action details below are our choices.

- ``hdp`` (HDP(0), paper IV): a state-value critic ``V(s)`` and a model network. HDP's model
  network is identified before the critic and actor are trained; on a deterministic grid the
  identified model is the transition table itself (:attr:`Maze.tables`), which is what is used
  here (Dyna-HDP in :mod:`toolbox.planning.dyna` learns the model on line instead). The actor
  is the exact maximiser over the 4 or 6 actions of the model's one-step look-ahead
  ``r(s, a) + gamma V(s')`` (a trained actor network would only approximate it), taken
  epsilon-greedily. Critic: online TD(0), ``V(s) += alpha [r + gamma V(s') - V(s)]``. (With a
  model learned on line and untried pairs predicted to be worth 0, the greedy policy of one run
  in three on maze2d, seed 1, looped: the pairs it had never tried led elsewhere than predicted.)
- ``hdp-lambda`` (HDP(lambda), paper IV, batch): the same actor and model; the critic is fitted
  to the forward-view lambda-returns ``R_t = r_t + gamma [(1 - lambda) V(s_{t+1}) +
  lambda R_{t+1}]`` of the trajectory (:func:`lambda_returns`; no eligibility traces) at the end
  of every episode and every ``batch_steps`` steps (then truncated: the last step bootstraps).
- ``adhdp`` (Si & Wang's direct HDP): an action-dependent critic ``J(s, a)`` and an actor whose
  preferences ``theta(s, .)`` give the softmax policy ``pi``; the agent takes the actor's action
  ``A(s) = argmax theta(s, .)`` epsilon-greedily. Critic error
  ``e_c = gamma J(s', A(s')) - [J(s, a) - r]``; actor error ``e_a = J(s, pi) - U_c`` with
  ``J(s, pi) = sum_b pi(b) J(s, b)`` and ``U_c = 1``, the largest value a cell can have (the
  goal reward; ``docs/adp.md``'s ``U_c = 0`` is for costs), descended by
  ``theta(s, b) -= lr_actor e_a pi(b) [J(s, b) - J(s, pi)]``.
- ``nshdp`` (NSHDP(lambda), paper V, online): two action-dependent critics, CN(0) ``J0`` on the
  one-step error as in ADHDP and CN(lambda) ``Jl`` on a truncated ``n_steps`` lambda-return
  applied with an ``n_steps`` delay (the oldest of the last ``n_steps`` transitions gets the
  return over them, bootstrapped with ``Jl`` at the newest state; at the end of an episode
  every held transition gets its shorter return). The actor descends both errors, the two paths
  weighted ``1 - lambda`` and ``lambda``.

State values for the MSE curves: ``V`` for HDP, ``J(s, A(s))`` for ADHDP and
``(1 - lambda) J0(s, A(s)) + lambda Jl(s, A(s))`` for NSHDP.

Examples
--------
>>> from toolbox.mazes.grid import Maze
>>> c = run_once(Maze.builtin("maze2d"), "hdp", 40, TabularConfig(), np.random.default_rng(0))
>>> c.steps.shape, bool(c.mse[-1] < c.mse[0])
((40,), True)
"""

from __future__ import annotations

import numpy as np

from toolbox.mazes.grid import GOAL_REWARD, Maze
from toolbox.mazes.tabular import Curves, TabularConfig, epsilon_greedy, value_error

ALGORITHMS = ("hdp", "hdp-lambda", "adhdp", "nshdp")

#: the actor's desired objective: the goal reward, the largest value of any cell
U_C = GOAL_REWARD


def lambda_returns(rewards: np.ndarray, v_next: np.ndarray, done: np.ndarray, gamma: float,
                   lam: float) -> np.ndarray:
    """Forward-view lambda-returns of one trajectory, truncated at its last step.

    ``R_t = r_t + gamma [(1 - lam) V_{t+1} + lam R_{t+1}]``; a terminal step does not bootstrap
    and the last step bootstraps fully (``R_T = r_T + gamma V_{T+1}``). The same recursion as
    :func:`toolbox.adp.returns.lambda_returns` for one run (held against it in the tests), in
    numpy so that the mazes do not import torch.

    Examples
    --------
    >>> r, v = np.array([0.0, 0.0, 1.0]), np.array([0.5, 0.5, 0.0])
    >>> lambda_returns(r, v, np.array([False, False, True]), 0.9, 1.0).tolist()  # Monte Carlo
    [0.81, 0.9, 1.0]
    >>> float(lambda_returns(r, v, np.array([False, False, True]), 0.9, 0.0)[0])  # TD(0)
    0.45
    """
    out = np.zeros(len(rewards))
    ahead = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        mix = v_next[t] if t == len(rewards) - 1 else (1 - lam) * v_next[t] + lam * ahead
        ahead = rewards[t] + (0.0 if done[t] else gamma * mix)
        out[t] = ahead
    return out


def _softmax(prefs: np.ndarray) -> np.ndarray:
    z = np.exp(prefs - prefs.max())
    return z / z.sum()


def _actor_step(theta: np.ndarray, j: np.ndarray, lr: float) -> None:
    """One descent step on ``0.5 e_a^2``, ``e_a = sum_b pi(b) j(b) - U_c``, in place."""
    pi = _softmax(theta)
    mean = float(pi @ j)
    theta -= lr * (mean - U_C) * pi * (j - mean)


def _greedy(prefs: np.ndarray) -> int:
    return int(np.argmax(prefs))


def run_once(maze: Maze, algo: str, episodes: int, config: TabularConfig,
             rng: np.random.Generator) -> Curves:
    """One run of ``algo`` (one of :data:`ALGORITHMS`) on ``maze``.

    Examples
    --------
    >>> from toolbox.mazes.grid import Maze
    >>> c = run_once(Maze.builtin("maze2d"), "nshdp", 3, TabularConfig(), np.random.default_rng(0))
    >>> c.preferences.shape, c.values.shape
    ((49, 4), (49,))
    >>> run_once(Maze.builtin("maze2d"), "dhp", 3, TabularConfig(), np.random.default_rng(0))
    Traceback (most recent call last):
    ...
    ValueError: algo='dhp' is not known; allowed: hdp, hdp-lambda, adhdp, nshdp
    """
    if algo not in ALGORITHMS:
        raise ValueError(f"algo={algo!r} is not known; allowed: {', '.join(ALGORITHMS)}")
    if algo in ("hdp", "hdp-lambda"):
        return _run_hdp(maze, algo == "hdp-lambda", episodes, config, rng)
    return _run_action_dependent(maze, algo == "nshdp", episodes, config, rng)


def _run_hdp(maze: Maze, batch: bool, episodes: int, config: TabularConfig,
             rng: np.random.Generator) -> Curves:
    nxt, rew, done = maze.tables
    n_states = nxt.shape[0]
    alpha, gamma, lam = config.alpha, config.gamma, config.lam
    v_star, free = maze.optimal_values(gamma), maze.free_states()
    value = np.zeros(n_states)
    live = ~done
    steps, returns, mse = np.zeros(episodes, dtype=np.int64), np.zeros(episodes), np.zeros(episodes)
    start = maze.index(maze.start)

    def fit(states: list[int], rewards: list[float], nexts: list[int], ends: list[bool]) -> None:
        targets = lambda_returns(np.array(rewards), value[np.array(nexts)], np.array(ends),
                                 gamma, lam)
        for s_t, target in zip(states, targets):
            value[s_t] += alpha * (target - value[s_t])

    for episode in range(episodes):
        epsilon = config.epsilon_at(episode)
        s = start
        window: tuple[list[int], list[float], list[int], list[bool]] = ([], [], [], [])
        for t in range(1, config.max_steps + 1):
            a = epsilon_greedy(rew[s] + gamma * live[s] * value[nxt[s]], epsilon, rng)
            s2, r, end = int(nxt[s, a]), float(rew[s, a]), bool(done[s, a])
            if batch:
                for part, item in zip(window, (s, r, s2, end)):
                    part.append(item)
                if end or len(window[0]) >= config.batch_steps or t == config.max_steps:
                    fit(*window)
                    window = ([], [], [], [])
            else:
                value[s] += alpha * (r + (0.0 if end else gamma * value[s2]) - value[s])
            returns[episode] += r
            if end:
                break
            s = s2
        steps[episode] = t
        mse[episode] = value_error(value, v_star, free)
    return Curves(steps, returns, mse, rew + gamma * live * value[nxt], value.copy())


def _run_action_dependent(maze: Maze, two_critics: bool, episodes: int, config: TabularConfig,
                          rng: np.random.Generator) -> Curves:
    nxt, rew, done = maze.tables
    n_states, n_actions = nxt.shape
    alpha, gamma, lam, lr_actor = config.alpha, config.gamma, config.lam, config.lr_actor
    v_star, free = maze.optimal_values(gamma), maze.free_states()
    j0 = np.zeros((n_states, n_actions))       # ADHDP's critic, NSHDP's CN(0)
    jl = np.zeros((n_states, n_actions))       # NSHDP's CN(lambda)
    theta = np.zeros((n_states, n_actions))    # the actor's preferences
    steps, returns, mse = np.zeros(episodes, dtype=np.int64), np.zeros(episodes), np.zeros(episodes)
    start = maze.index(maze.start)
    w0 = 1.0 - lam if two_critics else 1.0

    def flush(held: list[tuple[int, int, float, int, bool]], count: int) -> None:
        """Give the oldest ``count`` held transitions their truncated lambda-return on ``Jl``."""
        s_h, a_h, r_h, n_h, e_h = (np.array(x) for x in zip(*held))
        boot = jl[n_h, np.argmax(theta[n_h], axis=1)]
        targets = lambda_returns(r_h, boot, e_h, gamma, lam)
        for k in range(count):
            jl[s_h[k], a_h[k]] += alpha * (targets[k] - jl[s_h[k], a_h[k]])

    for episode in range(episodes):
        epsilon = config.epsilon_at(episode)
        s = start
        held: list[tuple[int, int, float, int, bool]] = []
        for t in range(1, config.max_steps + 1):
            a = epsilon_greedy(theta[s], epsilon, rng)
            s2, r, end = int(nxt[s, a]), float(rew[s, a]), bool(done[s, a])
            a2 = _greedy(theta[s2])
            j0[s, a] += alpha * (r + (0.0 if end else gamma * j0[s2, a2]) - j0[s, a])
            if two_critics:
                held.append((s, a, r, s2, end))
                if end or t == config.max_steps:
                    flush(held, len(held))
                    held = []
                elif len(held) == config.n_steps:
                    flush(held, 1)
                    held.pop(0)
                _actor_step(theta[s], j0[s], lr_actor * w0)
                _actor_step(theta[s], jl[s], lr_actor * lam)
            else:
                _actor_step(theta[s], j0[s], lr_actor)
            returns[episode] += r
            if end:
                break
            s = s2
        steps[episode] = t
        greedy = np.argmax(theta, axis=1)
        rows = np.arange(n_states)
        values = w0 * j0[rows, greedy] + (lam * jl[rows, greedy] if two_critics else 0.0)
        mse[episode] = value_error(values, v_star, free)
    greedy = np.argmax(theta, axis=1)
    rows = np.arange(n_states)
    values = w0 * j0[rows, greedy] + (lam * jl[rows, greedy] if two_critics else 0.0)
    return Curves(steps, returns, mse, theta.copy(), values)
