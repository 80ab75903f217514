"""The robot velocity-tracking task on the MJCF twin (``mjcf/diffdrive.xml``), for the learners.

The plant is MuJoCo: one ``MjData`` per run and trajectory, wheels rolling on soft contacts,
five 2 ms steps per 0.01 s control period, the run's disturbance as the actuators' affine bias
(one compiled model per run). The learner's model is linear, from MuJoCo itself: central finite
differences of the 0.01 s velocity map at the reference, ``x+ = F_x x + F_u (u - u_ss)`` with
``u_ss`` the analytic twin's holding torque, so ``F_x`` and ``F_u`` are the model Jacobians.

Examples
--------
>>> task = MJCFRobotTracking(rho=0.001)
>>> x = task.reset(2, 1, torch.Generator().manual_seed(0))
>>> task.advance(x, torch.zeros(2, 1, 2, dtype=DTYPE)).shape
torch.Size([2, 1, 2])
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

from toolbox.base import DTYPE
from toolbox.models import diffdrive
from toolbox.sim.loading import load_model
from toolbox.vgl.robot_task import RobotTracking

#: MuJoCo steps to let the wheels settle onto their contacts before a trajectory
SETTLE_STEPS = 200


class MJCFRobotTracking(RobotTracking):
    """:class:`~toolbox.vgl.tasks.RobotTracking` with MuJoCo as the plant (see the module text).

    Parameters are those of :class:`~toolbox.vgl.tasks.RobotTracking`; ``spread`` is not used.

    Examples
    --------
    >>> MJCFRobotTracking().name
    'mjcf:diffdrive'
    """

    name = "mjcf:diffdrive"
    differentiable = False
    traceable = False
    untraceable = "its plant steps MuJoCo"

    def __post_init__(self) -> None:
        super().__post_init__()
        self._models: list[mujoco.MjModel] = []
        self._datas: list[list[mujoco.MjData]] = []
        nominal = load_model("diffdrive", F_v=self.p.F_v, F_d=self.p.F_d)
        self._substeps = round(self.p.dt / nominal.opt.timestep)
        self._settled = self._settle(nominal)
        self.u_ss = diffdrive.holding_torque(self.ref.numpy(), np.zeros(2), self.p)
        self.f_x, self.f_u = self._finite_differences(nominal)

    def _settle(self, model: mujoco.MjModel) -> mujoco.MjData:
        data = mujoco.MjData(model)
        for _ in range(SETTLE_STEPS):
            mujoco.mj_step(model, data)
        data.qvel[:] = 0.0
        return data

    def _set_velocity(self, data: mujoco.MjData, v: np.ndarray) -> None:
        """Rolling without slip at ``[v, omega]`` (axle centre), heading kept."""
        p, th = self.p, data.qpos[3]
        data.qvel[:] = 0.0
        data.qvel[0], data.qvel[1], data.qvel[3] = v[0] * np.cos(th), v[0] * np.sin(th), v[1]
        data.qvel[4], data.qvel[5] = (v[0] + p.b * v[1]) / p.r, (v[0] - p.b * v[1]) / p.r

    @staticmethod
    def _velocity(data: mujoco.MjData) -> np.ndarray:
        return np.array([data.sensor("velocity").data[0], data.sensor("rate").data[2]])

    def _period(self, model: mujoco.MjModel, data: mujoco.MjData, u: np.ndarray) -> np.ndarray:
        data.ctrl[:] = u
        for _ in range(self._substeps):
            mujoco.mj_step(model, data)
        return self._velocity(data)

    def _operating_point(self, model: mujoco.MjModel) -> tuple[mujoco.MjData, np.ndarray]:
        """Rolling at the reference: from rest, held there for 2 s by the analytic twin's LQR."""
        from toolbox.vgl.references import lqr

        law = lqr(RobotTracking(rho=self.rho, q=self.q, r=self.r, reference=self.reference))
        data = mujoco.MjData(model)
        data.qpos[:], data.act[:] = self._settled.qpos, self._settled.act
        mujoco.mj_forward(model, data)
        u = self.u_ss
        for _ in range(200):
            e = torch.from_numpy(self._velocity(data) - self.ref.numpy()).reshape(1, 1, 2)
            u = law(e).numpy()[0, 0]
            self._period(model, data, u)
        return data, u

    def _finite_differences(self, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        """Central differences of the 0.01 s velocity map at the rolling operating point."""
        point, u_op = self._operating_point(model)
        v_op = self._velocity(point)

        def vel_map(dv: np.ndarray, du: np.ndarray) -> np.ndarray:
            data = mujoco.MjData(model)
            mujoco.mj_copyData(data, model, point)
            if np.any(dv):
                self._set_velocity(data, v_op + dv)
                mujoco.mj_forward(model, data)
            return self._period(model, data, u_op + du)

        f_x, f_u = np.zeros((2, 2)), np.zeros((2, 2))
        for j in range(2):
            e = np.zeros(2)
            e[j] = 1e-3
            f_x[:, j] = (vel_map(e, 0 * e) - vel_map(-e, 0 * e)) / 2e-3
            f_u[:, j] = (vel_map(0 * e, 100 * e) - vel_map(0 * e, -100 * e)) / 0.2
        return f_x, f_u

    def reset(self, runs: int, batch: int, generator: torch.Generator) -> torch.Tensor:
        """Every run and trajectory at rest on settled contacts; draws the disturbances.

        Examples
        --------
        >>> [round(v, 4) for v in MJCFRobotTracking().reset(2, 1, torch.Generator())[0, 0].tolist()]
        [-0.5, -1.101]
        """
        x = super().reset(runs, batch, generator)
        dist = self.disturbance.numpy()
        if len(self._models) != runs:
            self._models = [load_model("diffdrive", F_v=self.p.F_v, F_d=self.p.F_d)
                            for _ in range(runs)]
        self._datas = []
        for r, model in enumerate(self._models):
            model.actuator_biasprm[:, 0] = dist[r, 0]  # the actuators' affine bias: tau_d
            row = []
            for _ in range(batch):
                data = mujoco.MjData(model)
                data.qpos[:], data.act[:] = self._settled.qpos, self._settled.act
                mujoco.mj_forward(model, data)
                row.append(data)
            self._datas.append(row)
        return x

    def advance(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """One 0.01 s control period of MuJoCo per run and trajectory (``x`` is the state MuJoCo
        holds; the returned error is measured by the velocity sensors).

        Examples
        --------
        >>> task = MJCFRobotTracking()
        >>> x = task.reset(1, 1, torch.Generator())
        >>> bool(task.advance(x, torch.full((1, 1, 2), 20.0, dtype=DTYPE))[0, 0, 0] > x[0, 0, 0])
        True
        """
        uu = u.detach().numpy()
        out = np.array([[self._period(self._models[r], d, uu[r, b]) - self.ref.numpy()
                         for b, d in enumerate(row)] for r, row in enumerate(self._datas)])
        return torch.from_numpy(out)

    def step(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The learner's linear model from MuJoCo finite differences at the reference.

        Examples
        --------
        >>> task = MJCFRobotTracking()
        >>> u = torch.from_numpy(task.u_ss).reshape(1, 1, 2)
        >>> task.step(torch.zeros(1, 1, 2, dtype=DTYPE), u).abs().max().item()
        0.0
        """
        f_x = torch.as_tensor(self.f_x, dtype=DTYPE)
        f_u = torch.as_tensor(self.f_u, dtype=DTYPE)
        return x @ f_x.T + (u - torch.as_tensor(self.u_ss, dtype=DTYPE)) @ f_u.T

    def jacobians(self, x: torch.Tensor, u: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The finite-difference ``(F_x, F_u)``, broadcast to the batch.

        Examples
        --------
        >>> task = MJCFRobotTracking()
        >>> task.jacobians(torch.zeros(2, 3, 2), torch.zeros(2, 3, 2))[0].shape
        torch.Size([2, 3, 2, 2])
        """
        lead = x.shape[:-1]
        return (torch.as_tensor(self.f_x, dtype=DTYPE).expand(*lead, 2, 2),
                torch.as_tensor(self.f_u, dtype=DTYPE).expand(*lead, 2, 2))
