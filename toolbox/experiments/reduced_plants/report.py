"""``reports/reduced_plants.md``: the tables and figures of :func:`~.experiment.run` as Markdown."""

from __future__ import annotations

import os

from toolbox.experiments.reduced_plants.experiment import run
from toolbox.experiments.reduced_plants.runs import BUILDING_IMPULSE, IMPULSE, MASS_SCALE, Result

_SECTIONS = (
    ("Triple pendulum: poles (Table 2)", "pendulum_poles"),
    ("Triple pendulum: 3rd-order reductions of the closed loop", "pendulum_reduced"),
    ("Triple pendulum: step MSE per output (Figs. 15, 16)", "pendulum_step_mse"),
    (f"Triple pendulum: impulse {IMPULSE} N s on the cart, MSE per output (Figs. 19, 20)",
     "pendulum_impulse_mse"),
    ((f"Triple pendulum: link masses x{MASS_SCALE}, same controller, old reduced models "
     "(Fig. 17)"), "pendulum_mass_change_mse"),
    ("Triple pendulum: MuJoCo to the set-points under the LQR (Fig. 21)",
     "pendulum_mujoco_tracking"),
    ("Triple pendulum: outer-loop servo designed on each 3rd-order model",
     "pendulum_servo_verdict"),
    (("Triple pendulum: servo step metrics, reduced vs full linear vs MuJoCo "
     "(normalised by the set-point)"), "pendulum_servo_step_metrics"),
    ("MJCF building: step MSE (input in units of the 2 MN actuator bound)",
     "building_sweep_step_mse"),
    ("MJCF building: H-infinity error", "building_sweep_hinf"),
    ("MJCF building: stable", "building_sweep_stable"),
    (f"MJCF building: LQR vibration suppressors, impulse {BUILDING_IMPULSE:.0e} N s on floor 1",
     "building_lqr"),
)


def write_report(res: Result, path: str, *, command: str) -> None:
    """Write the tables and figures of :func:`run` as Markdown to ``path``.

    Examples
    --------
    >>> import tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "r.md")
    >>> write_report(Result(tables={"pendulum_poles": "| a |"}), p, command="x")
    >>> "| a |" in open(p).read()
    True
    """
    here = os.path.dirname(os.path.abspath(path))
    lines = ["# Reduced models of the MuJoCo plants, checked against LQR and the full models", "",
             (f"Made by `{command}` in {res.wall_s:.1f} s. Definitions, weights and choices: "
             "the docstring of `toolbox/experiments/reduced_plants/__init__.py`."), ""]
    for title, key in _SECTIONS:
        if key in res.tables:
            lines += [f"## {title}", "", res.tables[key], ""]
    lines += ["## Figures", ""]
    lines += [f"- ![{os.path.basename(f)}]({os.path.relpath(f, here)})" for f in res.figures]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def report(out: str = "reports", *, fast: bool = False, seed: int = 0,
           progress_bar: bool | None = None) -> Result:
    """Run :func:`run` with figures under ``out/figures`` and write ``out/reduced_plants.md``.

    Examples
    --------
    >>> res = report("reports")  # doctest: +SKIP
    """
    res = run(os.path.join(out, "figures"), fast=fast, seed=seed, progress_bar=progress_bar)
    write_report(res, os.path.join(out, "reduced_plants.md"),
                 command=f'python -c "from toolbox.experiments import reduced_plants as rp; '
                         f'rp.report({out!r}{", fast=True" if fast else ""})"')
    return res
