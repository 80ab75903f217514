"""Grid mazes in 2-D and 3-D: layouts, validation, transition tables and exact shortest paths.

A cell is an integer tuple ``(x, y)`` or ``(x, y, z)``. Action ``2 d`` moves one cell up axis
``d`` and action ``2 d + 1`` one cell down it, so a 2-D maze has 4 actions and a 3-D maze 6.
Moving into the goal gives reward 1 and ends the episode; moving into an obstacle or across the
boundary gives -0.001 and leaves the agent where it was; every other move gives 0
(``docs/mazes_planning.md`` section 1).

Text layouts use ``.`` for a free cell, ``#`` for an obstacle, ``S`` for the start and ``G`` for
the goal; the character in line ``y``, column ``x`` is cell ``(x, y)``. A 3-D layout is a stack of
such blocks, layer ``z`` after ``z`` blank lines. JSON layouts are objects with the fields
``shape``, ``start``, ``goal`` and ``obstacles``.

Examples
--------
>>> maze = Maze.builtin("maze2d")
>>> maze.shape, maze.start, maze.goal, maze.n_actions
((7, 7), (0, 0), (6, 6), 4)
>>> maze.shortest_path()
12
>>> Maze.from_text("S.#\\n..G").shortest_path()
3
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from toolbox.base import check_memory

Cell = tuple[int, ...]

#: reward for moving into the goal
GOAL_REWARD = 1.0
#: reward for moving into an obstacle or across the boundary (the agent stays)
BUMP_REWARD = -0.001

#: the seed's two mazes (docs/mazes_planning.md section 1); the 2-D caption lists (3, 6) twice
BUILTIN: dict[str, dict[str, Any]] = {
    "maze2d": {
        "shape": (7, 7), "start": (0, 0), "goal": (6, 6),
        "obstacles": [(5, 0), (6, 0), (2, 1), (5, 2), (6, 2), (2, 3), (3, 3), (6, 3), (3, 6),
                      (3, 6), (0, 6)],
    },
    "maze3d": {
        "shape": (5, 5, 5), "start": (0, 0, 0), "goal": (4, 4, 4),
        "obstacles": [(0, 3, 0), (2, 4, 1), (2, 4, 2), (2, 3, 2), (2, 2, 2), (2, 1, 2),
                      *[(4, 0, z) for z in range(5)], (3, 0, 4)],
    },
}

_TEXT_CHARS = {".": "free", "#": "obstacle", "S": "start", "G": "goal"}
_JSON_FIELDS = ("shape", "start", "goal", "obstacles")


def _as_cell(name: str, value: Any, ndim: int) -> Cell:
    """``value`` as a tuple of ``ndim`` ints, or a ValueError naming ``name``."""
    try:
        cell = tuple(int(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a sequence of {ndim} "
                         f"integers") from None
    if len(cell) != ndim or any(int(v) != v for v in value):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: {ndim} integers (the maze "
                         f"has {ndim} dimensions)")
    return cell


@dataclass(frozen=True)
class Maze:
    """A validated grid maze with a start, a goal and obstacles.

    Parameters
    ----------
    shape : cells per axis, 2 or 3 positive integers.
    start, goal : distinct free cells inside the grid; the goal must be reachable.
    obstacles : blocked cells inside the grid (duplicates are merged).

    Raises
    ------
    ValueError
        Naming the field and what is allowed when any of the above does not hold.

    Examples
    --------
    >>> maze = Maze((3, 1), start=(0, 0), goal=(2, 0))
    >>> maze.n_states, maze.n_actions
    (3, 4)
    >>> maze.move((0, 0), 0), maze.move((0, 0), 1)
    (((1, 0), 0.0, False), ((0, 0), -0.001, False))
    >>> Maze((3, 1), start=(0, 0), goal=(2, 0), obstacles=[(1, 0)])
    Traceback (most recent call last):
    ...
    ValueError: goal=(2, 0) is not reachable from start=(0, 0); allowed: a layout with a free path
    """

    shape: Cell
    start: Cell
    goal: Cell
    obstacles: frozenset[Cell] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        try:
            shape = tuple(int(n) for n in self.shape)
        except (TypeError, ValueError):
            raise ValueError(f"shape={self.shape!r} is not allowed; allowed: 2 or 3 positive "
                             f"integers") from None
        if len(shape) not in (2, 3) or min(shape) < 1:
            raise ValueError(f"shape={self.shape!r} is not allowed; allowed: 2 or 3 positive "
                             f"integers")
        ndim = len(shape)
        # the transition tables (int64, float64, bool per state and action) and the distances
        check_memory("shape", shape, math.prod(shape) * (8 + 2 * ndim * 17))
        start = _as_cell("start", self.start, ndim)
        goal = _as_cell("goal", self.goal, ndim)
        obstacles = frozenset(_as_cell("obstacles", c, ndim) for c in self.obstacles)
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "obstacles", obstacles)
        for name, cell in (("start", start), ("goal", goal),
                           *(("obstacles", c) for c in sorted(obstacles))):
            if not self.inside(cell):
                raise ValueError(f"{name} cell {cell} is outside the grid of shape {shape}; "
                                 f"allowed: 0 <= coordinate < size on every axis")
        for name, cell in (("start", start), ("goal", goal)):
            if cell in obstacles:
                raise ValueError(f"{name}={cell} is inside an obstacle; allowed: a free cell")
        if start == goal:
            raise ValueError(f"goal={goal} equals start; allowed: a goal different from start")
        if self.distances()[self.index(goal)] < 0:
            raise ValueError(f"goal={goal} is not reachable from start={start}; allowed: a "
                             f"layout with a free path")

    # -- construction -----------------------------------------------------------------------

    @classmethod
    def builtin(cls, name: str) -> Maze:
        """The seed's maze ``name``: ``"maze2d"`` (7x7) or ``"maze3d"`` (5x5x5).

        Examples
        --------
        >>> len(Maze.builtin("maze2d").obstacles), len(Maze.builtin("maze3d").obstacles)
        (10, 12)
        """
        if name not in BUILTIN:
            raise ValueError(f"maze={name!r} is not known; allowed: {', '.join(BUILTIN)}")
        return cls.from_dict(BUILTIN[name])

    @classmethod
    def from_dict(cls, layout: Mapping[str, Any]) -> Maze:
        """A maze from a mapping with the fields ``shape``, ``start``, ``goal``, ``obstacles``.

        Examples
        --------
        >>> Maze.from_dict({"shape": [2, 2], "start": [0, 0], "goal": [1, 1]}).obstacles
        frozenset()
        """
        if not isinstance(layout, Mapping):
            raise TypeError(f"layout must be a JSON object, got {type(layout).__name__}")
        unknown = sorted(set(layout) - set(_JSON_FIELDS))
        if unknown:
            raise ValueError(f"layout field(s) {', '.join(unknown)} not known; allowed: "
                             f"{', '.join(_JSON_FIELDS)}")
        missing = [f for f in _JSON_FIELDS[:3] if f not in layout]
        if missing:
            raise ValueError(f"layout field(s) {', '.join(missing)} missing; required: "
                             f"{', '.join(_JSON_FIELDS[:3])} (obstacles is optional)")
        obstacles = layout.get("obstacles", [])
        if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, Iterable):
            raise TypeError(f"obstacles={obstacles!r} is not allowed; allowed: a list of cells")
        return cls(layout["shape"], layout["start"], layout["goal"], obstacles)

    @classmethod
    def from_json(cls, text: str) -> Maze:
        """A maze from a JSON object (see :meth:`from_dict`).

        Examples
        --------
        >>> Maze.from_json('{"shape": [3, 1], "start": [0, 0], "goal": [2, 0]}').shortest_path()
        2
        """
        try:
            layout = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"layout is not valid JSON: {exc}") from None
        return cls.from_dict(layout)

    @classmethod
    def from_text(cls, text: str) -> Maze:
        """A maze from a character layout (``.`` free, ``#`` obstacle, ``S`` start, ``G`` goal).

        Line ``y``, column ``x`` is cell ``(x, y)``; blocks separated by blank lines are the
        layers ``z`` of a 3-D maze.

        Examples
        --------
        >>> maze = Maze.from_text("S.\\n.#\\n\\n..\\n.G")
        >>> maze.shape, maze.goal, sorted(maze.obstacles)
        ((2, 2, 2), (1, 1, 1), [(1, 1, 0)])
        """
        blocks = [[line.strip() for line in block.strip().splitlines()]
                  for block in text.strip().split("\n\n") if block.strip()]
        if not blocks:
            raise ValueError("layout is empty; allowed: lines of . # S G")
        width, height = len(blocks[0][0]), len(blocks[0])
        cells: dict[str, list[Cell]] = {kind: [] for kind in _TEXT_CHARS.values()}
        for z, block in enumerate(blocks):
            if len(block) != height:
                raise ValueError(f"layout layer {z} has {len(block)} lines, layer 0 has {height}; "
                                 f"allowed: layers of equal size (wrong dimensions)")
            for y, line in enumerate(block):
                if len(line) != width:
                    raise ValueError(f"layout line {y} of layer {z} has {len(line)} characters, "
                                     f"line 0 has {width}; allowed: lines of equal length "
                                     f"(wrong dimensions)")
                for x, char in enumerate(line):
                    if char not in _TEXT_CHARS:
                        raise ValueError(f"layout character {char!r} at line {y}, column {x} is "
                                         f"not known; allowed: {' '.join(_TEXT_CHARS)}")
                    cell = (x, y, z) if len(blocks) > 1 else (x, y)
                    cells[_TEXT_CHARS[char]].append(cell)
        for kind, char in (("start", "S"), ("goal", "G")):
            if len(cells[kind]) != 1:
                raise ValueError(f"layout has {len(cells[kind])} {char} ({kind}) characters; "
                                 f"allowed: exactly one")
        shape = (width, height, len(blocks)) if len(blocks) > 1 else (width, height)
        return cls(shape, cells["start"][0], cells["goal"][0], frozenset(cells["obstacle"]))

    # -- cells and moves --------------------------------------------------------------------

    @property
    def ndim(self) -> int:
        """Number of axes, 2 or 3."""
        return len(self.shape)

    @property
    def n_actions(self) -> int:
        """Number of actions, ``2 * ndim``: up and down each axis."""
        return 2 * self.ndim

    @property
    def n_states(self) -> int:
        """Number of cells, obstacles included (they are never entered)."""
        return int(np.prod(self.shape))

    def inside(self, cell: Cell) -> bool:
        """Whether ``cell`` lies in the grid."""
        return all(0 <= c < n for c, n in zip(cell, self.shape))

    def index(self, cell: Cell) -> int:
        """Flat state index of ``cell`` (C order over ``shape``)."""
        return int(np.ravel_multi_index(cell, self.shape))

    def cell(self, index: int) -> Cell:
        """Cell of flat state index ``index``."""
        return tuple(int(c) for c in np.unravel_index(index, self.shape))

    def move(self, cell: Cell, action: int) -> tuple[Cell, float, bool]:
        """Next cell, reward and whether the episode ends, for ``action`` taken in ``cell``."""
        if not 0 <= action < self.n_actions:
            raise ValueError(f"action={action!r} is not allowed; allowed: 0 .. "
                             f"{self.n_actions - 1}")
        axis, sign = divmod(action, 2)
        target = list(cell)
        target[axis] += -1 if sign else 1
        nxt = tuple(target)
        if not self.inside(nxt) or nxt in self.obstacles:
            return tuple(cell), BUMP_REWARD, False
        if nxt == self.goal:
            return nxt, GOAL_REWARD, True
        return nxt, 0.0, False

    @cached_property
    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(next_state, reward, done)``, each of shape ``(n_states, n_actions)``.

        Examples
        --------
        >>> nxt, rew, done = Maze((3, 1), start=(0, 0), goal=(2, 0)).tables
        >>> nxt[1].tolist(), rew[1].tolist(), done[1].tolist()
        ([2, 0, 1, 1], [1.0, 0.0, -0.001, -0.001], [True, False, False, False])
        """
        nxt = np.empty((self.n_states, self.n_actions), dtype=np.int64)
        rew = np.empty((self.n_states, self.n_actions))
        done = np.empty((self.n_states, self.n_actions), dtype=bool)
        for s in range(self.n_states):
            for a in range(self.n_actions):
                cell, rew[s, a], done[s, a] = self.move(self.cell(s), a)
                nxt[s, a] = self.index(cell)
        for array in (nxt, rew, done):
            array.flags.writeable = False
        return nxt, rew, done

    # -- shortest paths ---------------------------------------------------------------------

    def distances(self, source: Cell | None = None) -> np.ndarray:
        """Moves from ``source`` (default: the start) to every cell by breadth-first search
        (-1: not reachable). Moves are reversible, so this is also the distance *to* ``source``.

        Examples
        --------
        >>> Maze((3, 1), start=(0, 0), goal=(2, 0)).distances().tolist()
        [0, 1, 2]
        >>> Maze((3, 1), start=(0, 0), goal=(2, 0)).distances((2, 0)).tolist()
        [2, 1, 0]
        """
        source = self.start if source is None else _as_cell("source", source, self.ndim)
        if not self.inside(source) or source in self.obstacles:
            raise ValueError(f"source={source} is not allowed; allowed: a free cell of the grid")
        dist = np.full(self.n_states, -1, dtype=np.int64)
        dist[self.index(source)] = 0
        queue = deque([source])
        while queue:
            cell = queue.popleft()
            for action in range(self.n_actions):
                nxt, _, _ = self.move(cell, action)
                if dist[self.index(nxt)] < 0:
                    dist[self.index(nxt)] = dist[self.index(cell)] + 1
                    queue.append(nxt)
        return dist

    def shortest_path(self, source: Cell | None = None) -> int:
        """Fewest moves from ``source`` (default: the start) to the goal (exact, by BFS)."""
        return int(self.distances(source)[self.index(self.goal)])

    def free_states(self) -> np.ndarray:
        """Flat indices of the cells from which the goal is reached: free, reachable, not the goal.

        Examples
        --------
        >>> Maze.from_text("S.#\\n..G").free_states().tolist()
        [0, 1, 2, 3]
        """
        dist = self.distances(self.goal)
        keep = dist > 0
        return np.flatnonzero(keep)

    def optimal_values(self, gamma: float, *, tol: float = 1e-12) -> np.ndarray:
        """Optimal state values ``V*`` by value iteration on the known transition tables.

        ``V*(s) = max_a [r(s, a) + gamma (1 - done(s, a)) V*(s')]``; the goal is terminal (0),
        obstacles stay 0. With reward only at the goal, ``V*(s) = gamma ** (d(s) - 1)`` for a
        cell ``d(s)`` moves from the goal (the tests hold the two against each other); with
        ``gamma = 1`` every cell that reaches the goal is worth 1.

        Examples
        --------
        >>> Maze.from_text("S..G").optimal_values(0.5).tolist()
        [0.25, 0.5, 1.0, 0.0]
        """
        if not 0 < gamma <= 1:
            raise ValueError(f"gamma={gamma!r} is not allowed; allowed: 0 < gamma <= 1")
        nxt, rew, done = self.tables
        value = np.zeros(self.n_states)
        live = ~done
        blocked = np.array([self.cell(s) in self.obstacles or self.cell(s) == self.goal
                            for s in range(self.n_states)])
        while True:
            new = (rew + gamma * live * value[nxt]).max(axis=1)
            new[blocked] = 0.0
            if np.abs(new - value).max() < tol:
                return new
            value = new

    def render(self) -> str:
        """The layout as text (inverse of :meth:`from_text`).

        Examples
        --------
        >>> print(Maze.from_text("S.#\\n..G").render())
        S.#
        ..G
        """
        marks = {self.start: "S", self.goal: "G", **{c: "#" for c in self.obstacles}}
        layers = [(z,) for z in range(self.shape[2])] if self.ndim == 3 else [()]
        return "\n\n".join(
            "\n".join("".join(marks.get((x, y, *z), ".") for x in range(self.shape[0]))
                      for y in range(self.shape[1]))
            for z in layers)
