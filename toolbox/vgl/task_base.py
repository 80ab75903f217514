"""The base of the value-gradient tasks: quadratic utility, autograd Jacobians, model = plant.

:class:`Task` is what every task of :mod:`toolbox.vgl.tasks` (and the MJCF twin of
:mod:`toolbox.vgl.mjcf_task`) extends; a module of its own so that the robot task and its MJCF
twin can both build on it without importing the task registry.

Examples
--------
>>> import numpy as np
>>> from toolbox.base import DTYPE
>>> from toolbox.vgl.tasks import LinearQuadratic
>>> task = LinearQuadratic(np.eye(1), np.ones((1, 1)))
>>> task.utility(torch.ones(1, 1, 1, dtype=DTYPE), torch.zeros(1, 1, 1, dtype=DTYPE)).item()
1.0
"""

from __future__ import annotations

from typing import Any

import torch


class Task:
    """Base of the tasks: quadratic utility, autograd Jacobians, model = plant.

    Subclasses set ``n``, ``m``, ``Q``, ``R`` (torch ``(n, n)``, ``(m, m)``), ``u_max`` (``None``:
    unbounded) and implement ``step`` and ``reset``.
    """

    name = "task"
    n: int
    m: int
    Q: torch.Tensor
    R: torch.Tensor
    u_max: float | None = None
    #: whether ``step`` is differentiable torch (``jacobians`` by autograd)
    differentiable = True
    #: whether :meth:`model` traces on CasADi symbols (the compiled fast path applies)
    traceable = False
    #: why not, when it does not
    untraceable = "its equations are torch only"

    def model(self, ns: Any, x: Any, u: Any, disturbance: Any = None) -> Any:
        """The model (and, with the run's ``disturbance``, the plant) on ``(B, n)`` arrays of the
        namespace ``ns`` of :mod:`toolbox.xp`; tasks with :attr:`traceable` implement it."""
        raise NotImplementedError(f"{type(self).__name__} has no traceable model")

    def step(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:  # pragma: no cover
        """The model ``f(x, u)``."""
        raise NotImplementedError

    def reset(self, runs: int, batch: int, generator: torch.Generator) -> torch.Tensor:
        """Initial states ``(runs, batch, n)``."""  # pragma: no cover
        raise NotImplementedError

    def advance(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The true plant's next state (the model itself, except for the MJCF twin).

        Examples
        --------
        >>> import numpy as np
        >>> from toolbox.base import DTYPE
        >>> from toolbox.vgl.tasks import LinearQuadratic
        >>> task = LinearQuadratic(np.eye(1), np.ones((1, 1)))
        >>> task.advance(torch.ones(1, 1, 1, dtype=DTYPE), torch.ones(1, 1, 1, dtype=DTYPE)).item()
        2.0
        """
        return self.step(x, u)

    def utility(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """``x'Qx + u'Ru`` per sample, ``(R, B)``.

        Examples
        --------
        >>> import numpy as np
        >>> from toolbox.base import DTYPE
        >>> from toolbox.vgl.tasks import LinearQuadratic
        >>> task = LinearQuadratic(np.eye(1), np.ones((1, 1)), r=2.0 * np.eye(1))
        >>> task.utility(torch.ones(1, 1, 1, dtype=DTYPE), torch.ones(1, 1, 1, dtype=DTYPE)).item()
        3.0
        """
        return (x @ self.Q * x).sum(-1) + (u @ self.R * u).sum(-1)

    def utility_grads(self, x: torch.Tensor, u: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(dU/dx, dU/du) = (2 Q x, 2 R u)`` (``Q``, ``R`` symmetric).

        Examples
        --------
        >>> import numpy as np
        >>> from toolbox.base import DTYPE
        >>> from toolbox.vgl.tasks import LinearQuadratic
        >>> task = LinearQuadratic(np.eye(1), np.ones((1, 1)))
        >>> [g.item() for g in task.utility_grads(torch.ones(1, 1, 1, dtype=DTYPE),
        ...                                       torch.ones(1, 1, 1, dtype=DTYPE))]
        [2.0, 2.0]
        """
        return 2 * x @ self.Q, 2 * u @ self.R

    def jacobians(self, x: torch.Tensor, u: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(F_x (R, B, n, n), F_u (R, B, n, m))``, row ``i`` = output ``i``, by autograd.

        Examples
        --------
        >>> import numpy as np
        >>> from toolbox.base import DTYPE
        >>> from toolbox.vgl.tasks import LinearQuadratic
        >>> task = LinearQuadratic(np.array([[1.0, 2.0], [0.0, 1.0]]), np.eye(2))
        >>> one = torch.ones(1, 3, 2, dtype=DTYPE)
        >>> fx, fu = task.jacobians(one, one)
        >>> fx[0, 0].tolist()
        [[1.0, 2.0], [0.0, 1.0]]
        """
        with torch.enable_grad():
            xg = x.detach().requires_grad_(True)
            ug = u.detach().requires_grad_(True)
            y = self.step(xg, ug)
            rows_x, rows_u = [], []
            for i in range(self.n):
                gx, gu = torch.autograd.grad(y[..., i].sum(), (xg, ug), retain_graph=i < self.n - 1)
                rows_x.append(gx)
                rows_u.append(gu)
        return torch.stack(rows_x, -2), torch.stack(rows_u, -2)

    def input_matrix(self, x: torch.Tensor) -> torch.Tensor:
        """``g(x) = df/du`` at ``(x, 0)``: the control-affine input matrix ``(R, B, n, m)``.

        Examples
        --------
        >>> import numpy as np
        >>> from toolbox.base import DTYPE
        >>> from toolbox.vgl.tasks import LinearQuadratic
        >>> task = LinearQuadratic(np.eye(2), np.array([[1.0], [2.0]]))
        >>> task.input_matrix(torch.zeros(1, 1, 2, dtype=DTYPE))[0, 0].squeeze(-1).tolist()
        [1.0, 2.0]
        """
        return self.jacobians(x, torch.zeros(*x.shape[:-1], self.m, dtype=x.dtype))[1]

    def clip(self, u: torch.Tensor) -> torch.Tensor:
        """``u`` limited to ``[-u_max, u_max]`` (unchanged when unbounded).

        Examples
        --------
        >>> from toolbox.vgl.tasks import make
        >>> make("diffdrive").clip(torch.tensor([30.0, -1.0])).tolist()
        [20.0, -1.0]
        """
        return u if self.u_max is None else u.clamp(-self.u_max, self.u_max)

    def error(self, x: torch.Tensor) -> torch.Tensor:
        """The tracking (or regulation) error whose mean square is the learning curve.

        Examples
        --------
        >>> from toolbox.base import DTYPE
        >>> from toolbox.vgl.tasks import make
        >>> make("lq").error(torch.ones(1, 1, 2, dtype=DTYPE)).shape
        torch.Size([1, 1, 2])
        """
        return x
