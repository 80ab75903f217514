"""``toolbox demo``: the main job.

Runs the paper-I model-reduction comparison (SLICOT building, G8, G10) and the reduced MuJoCo
plants under LQR (triple pendulum steps 1-6, MJCF building at a few orders), and writes
``reports/demo.md`` with the tables and the figures under ``reports/figures/``."""

from __future__ import annotations

import os

from toolbox.base import budget
from toolbox.experiments import mor_paper1, reduced_plants

_PLANT_SECTIONS = (("Triple pendulum: poles (Table 2)", "pendulum_poles"),
                   ("Triple pendulum: 3rd-order step MSE per output", "pendulum_step_mse"),
                   ("Triple pendulum: MuJoCo to the set-points 4, 6, 10 m",
                    "pendulum_mujoco_tracking"),
                   ("Triple pendulum: outer-loop servo designed on the 3rd-order models",
                    "pendulum_servo_verdict"),
                   ("MJCF building: LQR vibration suppressors under an impulse load",
                    "building_lqr"))


def write_report(res: mor_paper1.Paper1Result, plants: reduced_plants.Result,
                 path: str) -> None:
    """Write the demo summary as Markdown."""
    n6 = res.numbers["building_order6"]
    lines = ["# toolbox demo: model order reduction (paper I)", "",
             (f"Written by `toolbox demo` (`make demo`). Run time {res.wall_s:.1f} s. Step "
              "responses on t = 0..20 s, 2001 points "
              "(building) and t = 0..20 s, 4001 points (G8, G10)."), "",
             "## Building model, order 6 (seed Fig. 12)", "",
             res.tables["building_order6"], "",
             "Seed's published values: " + ", ".join(
                 f"{k} {v:.3e}" for k, v in mor_paper1.SEED_BUILDING_ORDER6.items()) + ".",
             (f"HC-PE-PA with the modified (dominant-biased) centre: "
              f"{n6['hcpe-pade (modified centre)']:.3e}."), "",
             "## Building model, orders 2..12: step MSE", "",
             res.tables["building_sweep_step_mse"], "",
             "## Building model, orders 2..12: H-infinity error", "",
             res.tables["building_sweep_hinf"], "",
             "## Building model, orders 2..12: stable", "",
             res.tables["building_sweep_stable"], "",
             "## G8, orders 2 and 3: step MSE", "", res.tables["g8_step_mse"], "",
             "## G10 candidate, orders 2 and 3: step MSE", "", res.tables["g10_step_mse"], "",
             (f"# Reduced MuJoCo plants under LQR ({plants.wall_s:.1f} s; the full building "
              "sweep 2..12 is in reports/reduced_plants.md)"), ""]
    for title, key in _PLANT_SECTIONS:
        lines += [f"## {title}", "", plants.tables[key], ""]
    lines += ["## Figures", ""]
    here = os.path.dirname(path)
    lines += [f"- ![{os.path.basename(f)}]({os.path.relpath(f, here)})"
              for f in res.figures + plants.figures]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def _demo(args) -> int:
    fast = args.fast or budget().fast
    fig_dir = os.path.join(args.out, "figures")
    res = mor_paper1.run(fig_dir, fast=fast, seed=args.seed)
    plants = reduced_plants.run(fig_dir, fast=fast, seed=args.seed,
                                building_orders=reduced_plants.DEMO_BUILDING_ORDERS)
    report = os.path.join(args.out, "demo.md")
    write_report(res, plants, report)
    print("Building (SLICOT), order 6, step MSE\n" + res.tables["building_order6"])
    print("\nBuilding (SLICOT), orders 2..12, step MSE\n" + res.tables["building_sweep_step_mse"])
    for title, key in _PLANT_SECTIONS[1:]:
        print(f"\n{title}\n{plants.tables[key]}")
    n_fig = len(res.figures) + len(plants.figures)
    print(f"\nReport: {report}\nFigures: {fig_dir}/ ({n_fig} files); "
          f"{res.wall_s + plants.wall_s:.1f} s")
    return 0


def register(sub) -> None:
    """Add the ``demo`` sub-command."""
    p = sub.add_parser("demo", help="run the main demonstration and write reports/demo.md")
    p.add_argument("--out", default="reports", help="output folder (default: reports)")
    p.add_argument("--seed", type=int, default=0, help="seed of the GA and IRKA")
    p.add_argument("--fast", action="store_true", help="small budgets (also TOOLBOX_FAST=1)")
    p.set_defaults(func=_demo)
