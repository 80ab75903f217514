"""Grid mazes: layouts, exact shortest paths, the dm_env wrapper, the tabular learners, the HDP
family and the ``toolbox train maze2d|maze3d`` command.

References: the maze layouts and rewards of docs/mazes_planning.md 1 (the seed's captions); the
shortest paths are checked against scipy's graph search on an adjacency built independently of
:meth:`Maze.move`; value iteration against the closed form ``gamma ** (d - 1)``; Q-learning
against the closed-form optimal action values of a corridor; the numpy lambda-returns against
the torch ones of :mod:`toolbox.adp.returns`.
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys

import dm_env
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from toolbox import cli
from toolbox.mazes import ALGORITHMS, Maze, MazeEnv, TabularConfig, adp, train
from toolbox.mazes.grid import BUMP_REWARD, GOAL_REWARD


def _graph_distances(maze: Maze) -> np.ndarray:
    """Distances from the start by scipy's breadth-first search on the free cells' grid graph."""
    cells = list(itertools.product(*(range(n) for n in maze.shape)))
    index = {c: i for i, c in enumerate(cells)}
    rows, cols = [], []
    for c in cells:
        if c in maze.obstacles:
            continue
        for axis in range(maze.ndim):
            nb = tuple(v + (k == axis) for k, v in enumerate(c))
            if nb in index and nb not in maze.obstacles:
                rows += [index[c], index[nb]]
                cols += [index[nb], index[c]]
    graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(cells),) * 2)
    dist = shortest_path(graph, unweighted=True, indices=index[maze.start])
    return np.where(np.isinf(dist), -1, dist).astype(int)


# -- layouts and shortest paths -----------------------------------------------------------------

@pytest.mark.parametrize("name, n_obstacles", [("maze2d", 10), ("maze3d", 12)])
def test_builtin_layouts_match_the_seed(name: str, n_obstacles: int) -> None:
    maze = Maze.builtin(name)
    assert len(maze.obstacles) == n_obstacles  # maze2d: eleven listed, (3, 6) twice
    assert maze.start == (0,) * maze.ndim
    assert maze.goal == (maze.shape[0] - 1,) * maze.ndim
    assert maze.n_actions == 2 * maze.ndim


@pytest.mark.parametrize("name", ["maze2d", "maze3d"])
def test_bfs_matches_scipy_graph_search(name: str) -> None:
    maze = Maze.builtin(name)
    free = np.array([maze.cell(s) not in maze.obstacles for s in range(maze.n_states)])
    np.testing.assert_array_equal(maze.distances()[free], _graph_distances(maze)[free])
    # both mazes admit a path as short as the Manhattan distance (12), and none can be shorter
    assert maze.shortest_path() == sum(g - s for g, s in zip(maze.goal, maze.start)) == 12


def test_text_and_json_layouts_agree_with_the_builtin() -> None:
    maze = Maze.builtin("maze3d")
    assert Maze.from_text(maze.render()) == maze
    layout = {"shape": list(maze.shape), "start": list(maze.start), "goal": list(maze.goal),
              "obstacles": [list(c) for c in sorted(maze.obstacles)]}
    assert Maze.from_json(json.dumps(layout)) == maze


@pytest.mark.parametrize("make, message", [
    (lambda: Maze.from_text("S#\n#G"), "goal=.* is not reachable"),
    (lambda: Maze.from_text("S..\n..G\n.."), "line 2 of layer 0 .*wrong dimensions"),
    (lambda: Maze.from_text("S..\n..G\n\n...\n...\n..."), "layer 1 has 3 lines"),
    (lambda: Maze.from_text("S.x\n..G"), "character 'x' .* allowed: . # S G"),
    (lambda: Maze.from_text("S.S\n..G"), "2 S \\(start\\) characters; allowed: exactly one"),
    (lambda: Maze.from_text("S..\n..."), "0 G \\(goal\\) characters"),
    (lambda: Maze((3, 3), (0, 0), (2, 2), [(0, 0)]), "start=\\(0, 0\\) is inside an obstacle"),
    (lambda: Maze((3, 3), (0, 0), (2, 2), [(2, 2)]), "goal=\\(2, 2\\) is inside an obstacle"),
    (lambda: Maze((3, 3), (0, 0), (3, 2)), "goal cell \\(3, 2\\) is outside the grid"),
    (lambda: Maze((3, 3), (0, 0), (2, 2), [(1, -1)]), "obstacles cell \\(1, -1\\) is outside"),
    (lambda: Maze((3, 3), (0, 0), (0, 0)), "goal=.* equals start"),
    (lambda: Maze((3, 3), (0, 0), (1, 1, 1)), "goal=.* allowed: 2 integers"),
    (lambda: Maze((3, 3, 3, 3), (0,) * 4, (1,) * 4), "shape=.* allowed: 2 or 3"),
    (lambda: Maze.from_json('{"shape": [3, 3], "start": [0, 0]}'), "goal missing"),
    (lambda: Maze.from_json('{"shape": [3, 3], "start": [0, 0], "goal": [2, 2], "walls": []}'),
     "walls not known; allowed: shape, start, goal, obstacles"),
    (lambda: Maze.from_json('{"shape": [3, 3], "start": [0, 0], "goal": [2.5, 2]}'),
     "goal=.* allowed: 2 integers"),
    (lambda: Maze.from_json("{shape"), "not valid JSON"),
    (lambda: Maze.builtin("maze4d"), "maze='maze4d' is not known; allowed: maze2d, maze3d"),
])
def test_bad_layouts_raise_clear_errors(make, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make()


def test_layout_of_the_wrong_type_raises_type_error() -> None:
    with pytest.raises(TypeError, match="layout must be a JSON object, got list"):
        Maze.from_json("[1, 2]")
    with pytest.raises(TypeError, match="obstacles='ab' is not allowed; allowed: a list of cells"):
        Maze.from_dict({"shape": [2, 2], "start": [0, 0], "goal": [1, 1], "obstacles": "ab"})


# -- dm_env wrapper -----------------------------------------------------------------------------

class TestMazeEnvContract(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own conformance checks (specs, restart/transition/termination sequence)."""

    def make_object_under_test(self) -> dm_env.Environment:
        return MazeEnv("maze3d", seed=0, slip=0.2, time_limit=50)


@pytest.mark.parametrize("name", ["maze2d", "maze3d"])
def test_env_specs(name: str) -> None:
    env = MazeEnv(name)
    obs_spec, act_spec = env.observation_spec(), env.action_spec()
    assert obs_spec.shape == (env.maze.ndim,) and obs_spec.dtype == np.int64
    np.testing.assert_array_equal(obs_spec.maximum, np.array(env.maze.shape) - 1)
    assert act_spec.num_values == 2 * env.maze.ndim
    obs_spec.validate(env.reset().observation)


def test_seeded_random_rollout_follows_the_rules() -> None:
    def rollout(seed: int) -> list[tuple[tuple[int, ...], float, bool]]:
        env = MazeEnv("maze2d", seed=seed, slip=0.3)
        rng = np.random.default_rng(seed)
        ts = env.reset()
        out = []
        for _ in range(3000):
            before = tuple(ts.observation.tolist())
            ts = env.step(int(rng.integers(4)))
            after = tuple(ts.observation.tolist())
            env.observation_spec().validate(ts.observation)
            moved = sum(abs(a - b) for a, b in zip(after, before))
            if ts.reward == BUMP_REWARD:
                assert moved == 0
            else:
                assert moved == 1 and after not in env.maze.obstacles
            assert (ts.reward == GOAL_REWARD) == ts.last() == (after == env.maze.goal)
            out.append((after, ts.reward, ts.last()))
            if ts.last():
                ts = env.reset()
        return out

    first = rollout(3)
    assert first == rollout(3) and first != rollout(4)
    assert any(done for _, _, done in first)  # 3000 random steps reach the goal


def test_env_agrees_with_the_transition_tables() -> None:
    maze = Maze.builtin("maze3d")
    nxt, rew, done = maze.tables
    env = MazeEnv(maze)
    for s, a in itertools.product(range(maze.n_states), range(maze.n_actions)):
        if maze.cell(s) in maze.obstacles or maze.cell(s) == maze.goal:
            continue
        env.reset()
        env._cell = maze.cell(s)
        ts = env.step(a)
        assert maze.index(tuple(ts.observation.tolist())) == nxt[s, a]
        assert ts.reward == rew[s, a] and ts.last() == done[s, a]


# -- learners -----------------------------------------------------------------------------------

#: the budget every learner gets on maze2d: 3 runs of 100 episodes, default config, seed 1.
#: The on-policy SARSA learners settle on a 14-step path in about 1 run of 20 once exploration has
#: decayed (seed 0: run 0 of SARSA(lambda); seed 2: SARSA and SARSA(lambda)), so the seed is pinned;
#: reports/planning.md gives the rates over 20 runs.
BUDGET = {"runs": 3, "episodes": 100, "seed": 1}


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_learners_find_the_shortest_path_on_maze2d(algo: str) -> None:
    maze = Maze.builtin("maze2d")
    res = train(maze, algo, **BUDGET)
    assert res.greedy_steps.tolist() == [maze.shortest_path()] * BUDGET["runs"]
    assert res.steps[:, 0].mean() > 3 * maze.shortest_path()  # it did have to learn


def test_q_learning_matches_closed_form_values_on_a_corridor() -> None:
    # corridor S...G of length 5: from x the goal is 4 - x moves away; the optimal values are
    # Q*(x, right) = gamma**(3 - x), Q*(x, left/up/down) = -0.001 * bump + gamma * V*(x'),
    # V*(x) = gamma**(3 - x); Q-learning is off-policy, so uniformly random behaviour suffices
    maze = Maze.from_text("S...G")
    gamma = 0.9
    cfg = TabularConfig(alpha=0.5, gamma=gamma, epsilon=1.0, epsilon_decay=1.0)
    res = train(maze, "q", runs=1, episodes=300, seed=0, config=cfg)
    value = {x: gamma ** (3 - x) for x in range(4)}
    expected = np.zeros((5, 4))
    for x in range(4):
        expected[x] = [value[x] if x == 3 else gamma * value[x + 1],       # +x
                       BUMP_REWARD + gamma * value[x] if x == 0 else gamma * value[x - 1],  # -x
                       BUMP_REWARD + gamma * value[x], BUMP_REWARD + gamma * value[x]]  # +-y
    np.testing.assert_allclose(res.q[0][:4], expected[:4], atol=1e-6)
    np.testing.assert_array_equal(res.q[0][4], 0.0)  # the goal is terminal, never updated


def test_runs_are_reproducible_and_independent_of_the_number_of_runs() -> None:
    maze = Maze.builtin("maze2d")
    two = train(maze, "sarsa-lambda", runs=2, episodes=5, seed=7)
    one = train(maze, "sarsa-lambda", runs=1, episodes=5, seed=7)
    np.testing.assert_array_equal(two.steps[:1], one.steps)
    assert not np.array_equal(two.steps[0], two.steps[1])


@pytest.mark.parametrize("kwargs, message", [
    ({"algo": "td"}, "algo='td' is not known"),
    ({"runs": 0}, "runs=0 is not allowed"),
    ({"config": "fast"}, "config="),
])
def test_train_rejects_bad_arguments(kwargs, message: str) -> None:
    args = {"algo": "q", "runs": 1, "episodes": 1, **kwargs}
    with pytest.raises((ValueError, TypeError), match=message):
        train(Maze.builtin("maze2d"), **args)


@pytest.mark.parametrize("name", ["maze2d", "maze3d"])
@pytest.mark.parametrize("gamma", [0.9, 0.95])
def test_value_iteration_matches_the_closed_form(name: str, gamma: float) -> None:
    # reward 1 only on entering the goal: a cell d moves from the goal is worth gamma ** (d - 1)
    maze = Maze.builtin(name)
    to_goal = maze.distances(maze.goal)
    free = maze.free_states()
    np.testing.assert_allclose(maze.optimal_values(gamma)[free], gamma ** (to_goal[free] - 1),
                               rtol=1e-10)


def test_numpy_lambda_returns_match_the_torch_ones() -> None:
    torch = pytest.importorskip("torch")
    from toolbox.adp.returns import lambda_returns as torch_returns

    rng = np.random.default_rng(0)
    reward, v_next = rng.normal(size=12), rng.normal(size=12)
    done = np.zeros(12, dtype=bool)
    done[-1] = True
    for lam in (0.0, 0.5, 0.95, 1.0):
        ours = adp.lambda_returns(reward, v_next, done, 0.9, lam)
        theirs = torch_returns(torch.tensor(reward[None]), torch.tensor(v_next[None]),
                               torch.tensor(done[None]), torch.tensor([12]), 0.9, lam)
        np.testing.assert_allclose(ours, theirs.numpy()[0], rtol=1e-12)
    truncated = adp.lambda_returns(reward[:5], v_next[:5], done[:5], 0.9, 0.7)
    theirs = torch_returns(torch.tensor(reward[None]), torch.tensor(v_next[None]),
                           torch.tensor(done[None]), torch.tensor([5]), 0.9, 0.7)
    np.testing.assert_allclose(truncated, theirs.numpy()[0, :5], rtol=1e-12)


@pytest.mark.parametrize("algo", adp.ALGORITHMS + ("q", "sarsa"))
def test_value_mse_falls_toward_the_optimal_values(algo: str) -> None:
    res = train(Maze.builtin("maze2d"), algo, runs=2, episodes=60, seed=3)
    assert res.mse.shape == (2, 60)
    # the first episode has barely moved the values off 0; V* is up to 1 on 39 cells
    assert (res.mse[:, -1] < 0.5 * res.mse[:, 0]).all()


def test_hdp_critic_learns_the_optimal_values_along_the_path() -> None:
    # greedy HDP(lambda) on maze2d: on the cells of its (shortest) greedy path the critic is
    # close to V* = gamma ** (d - 1) once exploration has decayed
    maze = Maze.builtin("maze2d")
    cfg = TabularConfig()
    curves = adp.run_once(maze, "hdp-lambda", 150, cfg, np.random.default_rng(0))
    nxt, _, done = maze.tables
    s, path = maze.index(maze.start), []
    while True:
        path.append(s)
        a = int(np.argmax(curves.preferences[s]))
        if done[s, a]:
            break
        s = int(nxt[s, a])
    assert len(path) == maze.shortest_path()
    v_star = maze.optimal_values(cfg.gamma)
    np.testing.assert_allclose(curves.values[path], v_star[path], atol=0.02)


# -- command line -------------------------------------------------------------------------------

def _toolbox(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "toolbox", *argv], capture_output=True,
                          text=True, timeout=120, check=False)


def test_cli_prints_one_json_object() -> None:
    out = _toolbox("train", "maze3d", "--algo", "dyna-q", "--runs", "2", "--episodes", "40",
                   "--planning-steps", "5", "--seed", "1", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["shortest_path"] == 12 and report["runs"] == 2
    assert report["config"]["planning_steps"] == 5
    for key in ("final_steps_per_episode", "success_rate", "wall_s", "final_steps_per_run"):
        assert key in report
    assert report["final_steps_per_episode"] >= report["shortest_path"]


def test_cli_hdp_on_a_json_layout(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    layout = tmp_path / "corridor.json"
    layout.write_text(json.dumps({"shape": [5, 2], "start": [0, 0], "goal": [4, 0],
                                  "obstacles": [[2, 1]]}))
    status = cli.main(["train", "maze2d", "--algo", "nshdp", "--layout", str(layout), "--runs",
                       "2", "--episodes", "30", "--lambda", "0.9", "--json"])
    assert status == 0
    report = json.loads(capsys.readouterr().out)
    assert report["shortest_path"] == 4 and report["config"]["lam"] == 0.9
    assert report["greedy_steps"] == [4, 4] and report["success_rate"] == 100.0


@pytest.mark.parametrize("argv, message", [
    (["maze2d", "--algo", "q", "--planning-steps", "5"],
     "--planning-steps does not apply to --algo q; allowed with: dyna-q"),
    (["maze2d", "--algo", "q", "--net", "mlp"], "--net does not apply to the mazes"),
    (["maze2d", "--algo", "q", "--lambda", "0.9"], "--lambda does not apply to --algo q"),
    (["maze2d", "--algo", "hdp-lambda", "--lambda", "1.5"], "--lambda=1.5 is not allowed"),
    (["maze2d", "--algo", "td"], "--algo 'td' is not known for the mazes"),
    (["maze3d", "--algo", "q", "--layout", "LAYOUT"], "has 2 dimensions; maze3d needs 3"),
    (["maze2d", "--algo", "q", "--layout", "missing.txt"], "no such file"),
    (["maze2d", "--algo", "q", "--layout", "BAD"], "start=(1, 1) is inside an obstacle"),
])
def test_cli_rejects_bad_options_with_one_line(argv: list[str], message: str, tmp_path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "m.txt").write_text("S.#\n..G\n")
    (tmp_path / "bad.json").write_text(
        '{"shape": [3, 3], "start": [1, 1], "goal": [2, 2], "obstacles": [[1, 1]]}')
    files = {"LAYOUT": str(tmp_path / "m.txt"), "BAD": str(tmp_path / "bad.json")}
    assert cli.main(["train", *(files.get(a, a) for a in argv)]) == 2
    out = capsys.readouterr()
    assert out.out == "" and message in out.err and len(out.err.strip().splitlines()) == 1
