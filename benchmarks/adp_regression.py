"""Same numbers: regenerate saved experiment cells and compare them with the saved ones.

Cells: the 100-run cart-pole cells of ``reports/data/adp_cartpole*/`` (family ``adp``; one JSON
file per cell, the ``toolbox.adp.sweep.Cell`` that made it inside) and paper VII's cells in
``reports/data/vgl_paper7_rho*.json`` (family ``vgl``; made by
``toolbox.experiments.vgl_robot.runs.paper7_cell``). Each selected cell is trained again, in this
process, one after the other, cheapest first (by the saved wall time), and compared by
:mod:`toolbox.experiments.regression`: identical (every run's numbers equal), else Fisher's exact
test (success or diverged counts) and Mann-Whitney U (trials to success, or final MSE), two-sided,
each at ``--level`` (0.01, fixed in advance, not adjusted for the number of tests).

``--engine`` picks how cells are regenerated (comma-separated, each a set of rows): ``default``
(the library's default: the saved ``engine`` option dropped), ``saved`` (the options exactly as
saved), or an engine name given to every cell. ``--vgl-iterations N`` regenerates only the first
``N`` iterations of a paper VII cell and compares with the saved per-run curve at ``N`` (a cheaper,
partial check). ``--budget S`` starts no cell whose estimated cost (saved wall time, scaled by the
new/saved ratio seen so far) would end past ``S`` seconds; those are listed as not run.

Usage: ``nice python benchmarks/adp_regression.py [--family adp|vgl|all] [--cells PATTERNS]
[--engine default] [--budget S] [--vgl-iterations N] [--level 0.01] [--list] [--json]``.
Writes ``reports/adp_regression.md`` (the command at its top).
"""

from __future__ import annotations

import argparse
import fnmatch
import inspect
import json
import os
import re
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from toolbox.base import emit_json
from toolbox.experiments import regression
from toolbox.progress import progress

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "reports" / "data"
REPORT = ROOT / "reports" / "adp_regression.md"


@dataclass(frozen=True)
class Saved:
    """One saved cell: its name, family, a short description, the saved numbers, its cost."""

    name: str
    family: str
    label: str
    data: dict[str, Any]
    wall_s: float


def saved_cells() -> list[Saved]:
    """Every saved cell of both families (a cell saved in several folders listed once)."""
    cells: list[Saved] = []
    seen: set[str] = set()
    for path in sorted(DATA.glob("adp_cartpole*/*.json")):
        if path.name in seen:
            continue
        seen.add(path.name)
        data = json.loads(path.read_text())
        c = data["cell"]
        options = ", ".join(f"{k}={v}" for k, v in sorted(c["options"].items()))
        label = (f"{c['algo']} on {c['plant']}, {c['noise']}, seed {c['seed']}, "
                 f"{c['max_steps']} steps" + (f", {options}" if options else ""))
        cells.append(Saved(f"{path.parent.name}/{path.stem}", "adp", label, data,
                           float(data["wall_s"])))
    for path in sorted(DATA.glob("vgl_paper7_rho*.json")):
        for row in json.loads(path.read_text())["rows"]:
            theta = "theta" if row["theta"] else "notheta"
            label = (f"{row['algo']}({row['lambda']}) {row['net']} {theta}, rho {row['rho']}, "
                     f"{row['runs']} runs x {row['iterations']} iterations, {row['engine']}")
            cells.append(Saved(f"{path.stem}/{row['net']}-{row['algo']}-{theta}", "vgl", label,
                               row, float(row["wall_s"]) + float(row.get("build_s", 0.0))))
    return cells


def select(cells: list[Saved], family: str, patterns: str | None) -> list[Saved]:
    """The cells of ``family`` whose names match one of the comma-separated glob ``patterns``."""
    chosen = [c for c in cells if family in ("all", c.family)]
    if patterns:
        globs = [p.strip() for p in patterns.split(",") if p.strip()]
        chosen = [c for c in chosen if any(fnmatch.fnmatch(c.name, g) for g in globs)]
    if not chosen:
        raise ValueError(f"--cells {patterns!r} (--family {family}) matches no saved cell; "
                         "allowed: glob patterns of the names --list prints")
    return sorted(chosen, key=lambda c: c.wall_s)


def adp_options(saved: dict[str, Any], engine: str) -> dict[str, Any]:
    """The cell's config options for regeneration with ``engine`` (see the module docstring)."""
    options = dict(saved["cell"]["options"])
    if engine == "saved":
        return options
    options.pop("engine", None)
    if engine != "default":
        options["engine"] = engine
    return options


def regenerate_adp(cell: Saved, engine: str) -> tuple[dict[str, Any], str]:
    """Train the cell again; return its summary and the engine its config resolved to."""
    from toolbox.adp import make_config
    from toolbox.adp.sweep import Cell, run_cell

    spec = dict(cell.data["cell"], options=adp_options(cell.data, engine))
    config = make_config(spec["algo"], **spec["options"])
    return run_cell(Cell(**spec)), str(getattr(config, "engine", "-"))


def regenerate_vgl(cell: Saved, engine: str, iterations: int | None) -> tuple[dict[str, Any], str]:
    """Train the paper VII cell again (its first ``iterations`` only, when given)."""
    from toolbox.experiments.vgl_robot.runs import paper7_cell

    row = cell.data
    params = inspect.signature(paper7_cell).parameters
    kwargs: dict[str, Any] = {"rho": row["rho"], "runs": row["runs"], "seed": row["seed"],
                              "iterations": iterations or row["iterations"]}
    if "lam" in params:
        kwargs["lam"] = row["lambda"]
    used = str(params["engine"].default) if "engine" in params else "-"
    if engine != "default":
        name = row["engine"] if engine == "saved" else engine
        if "engine" not in params:
            raise ValueError(f"--engine {engine} ({name}): paper7_cell takes no engine argument "
                             "now; allowed: --engine default")
        kwargs["engine"], used = name, name
    return paper7_cell(row["net"], row["algo"], row["theta"], **kwargs), used


def run(cells: list[Saved], engines: list[str], *, level: float, budget: float | None,
        vgl_iterations: int | None) -> dict[str, Any]:
    """Regenerate and compare every (cell, engine) pair within ``budget``; return the rows."""
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    scale = 1.0  # new wall / saved wall, the largest seen so far
    jobs = [(c, e) for c in cells for e in engines]
    for cell, engine in progress(jobs, desc="regression", unit="cell"):
        short = cell.family == "vgl" and vgl_iterations is not None
        cost = cell.wall_s * (vgl_iterations / cell.data["iterations"] if short else 1.0)
        row: dict[str, Any] = {"cell": cell.name, "family": cell.family, "label": cell.label,
                               "engine_requested": engine, "saved_wall_s": cell.wall_s,
                               "estimate_s": cost * scale}
        elapsed = time.perf_counter() - start
        if budget is not None and elapsed + cost * scale > budget:
            rows.append(row | {"verdict": "not run (budget)"})
            continue
        load = os.getloadavg()[0]
        began = time.perf_counter()
        try:
            if cell.family == "adp":
                new, used = regenerate_adp(cell, engine)
                cmp = regression.compare_balance(cell.data, new, level=level)
            else:
                new, used = regenerate_vgl(cell, engine, vgl_iterations)
                saved = (regression.tracking_prefix(cell.data, vgl_iterations) if short
                         else cell.data)
                cmp = regression.compare_tracking(saved, new, level=level)
        except Exception as exc:  # noqa: BLE001 (a broken learner is a finding, not a crash)
            rows.append(row | {"verdict": f"error: {type(exc).__name__}: {exc}"[:300],
                               "load_1min": load})
            continue
        wall = time.perf_counter() - began
        scale = max(scale, wall / cost) if cost > 0 else scale
        rows.append(row | cmp | {"engine": used, "wall_s": wall, "load_1min": load,
                                 "load_1min_end": os.getloadavg()[0],
                                 "iterations": new.get("iterations")})
    return {"level": level, "rows": rows, "wall_s": time.perf_counter() - start}


def write_section(path: Path, tag: str, title: str, text: str) -> str:
    """Write ``text`` into the report at ``path`` as its section ``tag``, keeping the others.

    Returns the whole report.
    """
    sections: dict[str, str] = {}
    if path.exists():
        parts = re.split(r"^<!-- section (.+?) -->\n", path.read_text(), flags=re.MULTILINE)
        sections = dict(zip(parts[1::2], parts[2::2]))
    sections[tag] = text
    whole = title + "\n\n" + "".join(f"<!-- section {t} -->\n{body.rstrip()}\n\n"
                                      for t, body in sections.items())
    path.write_text(whole)
    return whole


def _p(value: float | None) -> str:
    return "-" if value is None else f"{value:.3g}"


TITLE = ("# Same numbers: saved cells regenerated (generated)\n\nOne section per run (`--tag`), "
         "each with the command that wrote it.")


def markdown(out: dict[str, Any], command: str, tag: str) -> str:
    """The section of one run: the command, the method, one table row per (cell, engine)."""
    level = out["level"]
    head = (f"Command: `{command}` (at {out['date']}; toolbox from `{out['toolbox']}`; load "
            f"average {out['load_start']} at the start; 2 cores shared with other work, so wall "
            "times are indicative only).")
    method = ("Each cell is trained again in one process and compared with its saved copy by "
              "`toolbox.experiments.regression`: *identical* when every run's numbers are equal; "
              "otherwise Fisher's exact test on the success counts (VGL: diverged counts) and "
              "Mann-Whitney U on the trials of the successful runs (VGL: final MSE of the "
              f"healthy runs), two-sided, each at level {level} fixed in advance (not adjusted "
              "for the number of tests or cells). *same*: no test rejects; *different*: one "
              "does. `engine`: what the regenerated cell's config resolved to (`-`: no engine "
              "field).")
    header = ("| cell | what | engine | success or diverged (saved / new) | median trials or MSE "
              "(saved / new) | runs equal | p Fisher | p Mann-Whitney | verdict | wall s "
              "(saved / new) | load |")
    lines = [f"## {tag}", "", head, "", method, "",
             header, "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in out["rows"]:
        if "saved" not in r:
            lines.append(f"| {r['cell']} | {r['label']} | {r['engine_requested']} | | | | | | "
                         f"{r['verdict']} | {r['saved_wall_s']:.0f} / - | "
                         f"{r.get('load_1min', '-')} |")
            continue
        s, n = r["saved"], r["new"]
        key, med = ("success", "median_trials") if r["family"] == "adp" else ("diverged",
                                                                               "median_mse")
        equal = (f"{r['runs_equal']} / {s['runs']}" if "runs_equal" in r
                 else f"max rel. diff {_p(r['max_rel_diff'])}")
        what = r["label"] + (f" (first {r['iterations']} iterations)"
                             if r["family"] == "vgl" and r["iterations"] else "")
        lines.append(f"| {r['cell']} | {what} | {r['engine']} | {s[key]} / {n[key]} of "
                     f"{s['runs']} | {_p(s[med])} / {_p(n[med])} | {equal} | "
                     f"{_p(r['p_fisher'])} | {_p(r['p_mannwhitney'])} | {r['verdict']} | "
                     f"{r['saved_wall_s']:.0f} / {r['wall_s']:.0f} | {r['load_1min']:.2f} |")
    counts: dict[str, int] = {}
    for r in out["rows"]:
        verdict = r["verdict"].split(":")[0]
        counts[verdict] = counts.get(verdict, 0) + 1
    lines += ["", "Verdicts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
              + f". Whole run: {out['wall_s']:.0f} s.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=("adp", "vgl", "all"), default="all")
    parser.add_argument("--cells", default=None,
                        help="comma-separated glob patterns of cell names (see --list)")
    parser.add_argument("--engine", default="default",
                        help="comma-separated: default, saved, or an engine name")
    parser.add_argument("--budget", type=float, default=None, help="seconds (no cell past it)")
    parser.add_argument("--vgl-iterations", type=int, default=None,
                        help="regenerate only this many iterations of a VGL cell")
    parser.add_argument("--level", type=float, default=regression.LEVEL)
    parser.add_argument("--tag", default="latest", help="the report section this run replaces")
    parser.add_argument("--list", action="store_true", help="list the saved cells and stop")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = parser.parse_args(argv)
    try:
        cells = select(saved_cells(), args.family, args.cells)
        engines = [e.strip() for e in args.engine.split(",") if e.strip()]
        if not engines:
            raise ValueError(f"--engine {args.engine!r} names no engine; allowed: default, "
                             "saved or an engine name, comma-separated")
        if args.budget is not None and not args.budget > 0:
            raise ValueError(f"--budget {args.budget} is not allowed; allowed: seconds > 0")
        if not 0 < args.level < 1:
            raise ValueError(f"--level {args.level} is not allowed; allowed: a number in (0, 1)")
        if args.vgl_iterations is not None and not (args.vgl_iterations > 0
                                                    and args.vgl_iterations % 20 == 0):
            raise ValueError(f"--vgl-iterations {args.vgl_iterations} is not allowed; allowed: "
                             "a positive multiple of 20 (the saved curves' spacing)")
    except ValueError as exc:
        print(f"adp_regression: {exc}", file=sys.stderr)
        return 2
    if args.list:
        listing = [{"cell": c.name, "family": c.family, "what": c.label, "saved_wall_s": c.wall_s}
                   for c in cells]
        if args.json:
            emit_json({"cells": listing})
        else:
            for c in listing:
                print(f"{c['saved_wall_s']:7.0f} s  {c['cell']}  ({c['what']})")
        return 0
    import toolbox

    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    date = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    out = run(cells, engines, level=args.level, budget=args.budget,
              vgl_iterations=args.vgl_iterations) | {
                  "load_start": load, "date": date,
                  "toolbox": str(Path(toolbox.__file__).parent)}
    env = f"PYTHONPATH={os.environ['PYTHONPATH']} " if os.environ.get("PYTHONPATH") else ""
    command = env + "nice python benchmarks/adp_regression.py " + shlex.join(
        sys.argv[1:] if argv is None else argv)
    text = write_section(REPORT, args.tag, TITLE, markdown(out, command.strip(), args.tag))
    if args.json:
        emit_json(out | {"report": str(REPORT)})
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
