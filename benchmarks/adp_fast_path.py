"""Speed targets of the HDP family (issue 14): the 100-run cart-pole cell and dm_control cart-pole.

1. Cart-pole cell: for every HDP-family learner (``toolbox.adp.ALGORITHMS``, with the table's
   options, ``toolbox.experiments.adp_cartpole.ALGOS``), 100 runs batched on the analytic
   cart-pole for ``--steps`` batched steps (Si & Wang's protocol, ``toolbox.adp.runner.train``),
   once per engine the config accepts: the default and every other engine name it takes, in the
   same process, one after the other, from the same seed. The first step (which may compile) is
   timed apart; the 10,000-step time is *extrapolated* as first step + the mean of the others x
   9,999 (labelled so; the first steps, with all runs still learning, cost the most, so this
   likely over-estimates), or measured with ``--full`` (10,000 steps). Target: <= 60 s.
2. dm_control ``cartpole-balance`` (``toolbox.adp.tasks_dmc``) with learning, one run: env
   steps/s per learner and engine, against ``Environment.step`` with a fixed action measured in
   the same run (target >= 500 steps/s); and 1, 4, 16 runs batched against a Python loop of single
   runs (run-steps/s and their ratio: scaling).

Timings on a shared 2-core machine: the load average is recorded with every figure; compare the
ratios, not the rates. torch uses one thread.

Usage: ``nice python benchmarks/adp_fast_path.py [--steps 500] [--full] [--algos ...]
[--engines default,torch] [--dmc-steps 300] [--batches 1,4,16] [--loop 4] [--seed 0]
[--baseline PATH] [--tag TAG] [--json]``. Writes
``reports/adp_fast_path.md`` (the command at its top).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from adp_regression import write_section

from toolbox.base import emit_json
from toolbox.progress import progress

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "reports" / "adp_fast_path.md"
TITLE = ("# HDP family: the fast-path speed targets (generated)\n\nOne section per run (`--tag`), "
         "each with the command that wrote it.")
CELL_STEPS = 10_000
CELL_TARGET_S = 60.0
DMC_TARGET = 500.0
#: engine names tried besides the config's default (today's engines)
KNOWN_ENGINES = ("torch", "casadi")


def load() -> float:
    """The 1-minute load average."""
    return round(os.getloadavg()[0], 2)


def cell_options(algo: str) -> dict[str, Any]:
    """The options of ``algo``'s table cells (the experiment's, without an engine)."""
    from toolbox.experiments.adp_cartpole import ALGOS

    return {k: v for k, v in ALGOS.get(algo, {}).items() if k != "engine"}


def engines(algo: str, task: Any) -> list[tuple[str, dict[str, Any]]]:
    """``(label, options)`` for the default engine and every other engine ``algo`` accepts.

    An engine is accepted when its config and a one-run agent can be built with it.
    """
    from toolbox.adp import ALGORITHMS, make_agent

    fields = {f.name: f for f in dataclasses.fields(ALGORITHMS[algo][1])}
    if "engine" not in fields:
        return [("default (no engine option)", {})]
    default = fields["engine"].default
    names = list(KNOWN_ENGINES)
    try:
        from toolbox.adp import engine_casadi

        names += [e for e in getattr(engine_casadi, "ENGINES", ()) if e not in names]
    except ImportError:
        pass
    out = [(f"default ({default})", {})]
    for name in names:
        if name == default:
            continue
        try:
            make_agent(algo, task, runs=1, seed=0, engine=name, **cell_options(algo))
        except (TypeError, ValueError):
            continue
        out.append((name, {"engine": name}))
    return out


def timed_train(agent: Any, task: Any, *, runs: int, seed: int, steps: int,
                **train_options: Any) -> dict[str, Any]:
    """Train for ``steps`` batched steps: the first step's time, the mean step after it, and the
    mean step over the second half (``tail_step_s``: past one-off costs such as a compilation
    done on some later call)."""
    from toolbox.adp import runner

    marks: list[float] = []
    start = time.perf_counter()
    res = runner.train(agent, task, runs=runs, seed=seed, max_steps=steps, progress_bar=False,
                       callback=lambda step, _a, _e: marks.append(time.perf_counter()),
                       **train_options)
    wall = time.perf_counter() - start
    first = marks[0] - start
    rest = (marks[-1] - marks[0]) / max(len(marks) - 1, 1)
    half = len(marks) // 2
    tail = (marks[-1] - marks[half]) / max(len(marks) - 1 - half, 1)
    unfinished = res.unfinished if res.unfinished is not None else np.zeros(runs, dtype=bool)
    return {"wall_s": wall, "first_step_s": first, "step_s": rest, "tail_step_s": tail,
            "steps": res.steps,
            "learning_at_end": int(unfinished.sum()), "succeeded": int(res.success.sum())}


def cartpole_cell(algo: str, options: dict[str, Any], steps: int, seed: int) -> dict[str, Any]:
    """One 100-run cart-pole cell of ``steps`` batched steps: build and training times."""
    from toolbox.adp import make_agent, tasks

    task = tasks.make("cartpole")
    before = load()
    start = time.perf_counter()
    agent = make_agent(algo, task, runs=100, seed=seed, **{**cell_options(algo), **options})
    build = time.perf_counter() - start
    out = timed_train(agent, task, runs=100, seed=seed, steps=steps, success_steps=1000,
                      max_trials=1000)
    total = build + out["wall_s"]
    cell = (total if out["steps"] >= CELL_STEPS
            else total + out["tail_step_s"] * (CELL_STEPS - out["steps"]))
    return out | {"build_s": build, "total_s": total, "cell_10k_s": cell,
                  "cell_10k": "measured" if out["steps"] >= CELL_STEPS else "extrapolated",
                  "load": before, "load_end": load()}


def dmc_raw(steps: int, seed: int) -> dict[str, Any]:
    """``Environment.step`` of ``cartpole-balance`` with a fixed action: steps/s."""
    from dm_control import suite

    env = suite.load("cartpole", "balance", task_kwargs={"random": seed})
    action = np.zeros(env.action_spec().shape)
    env.reset()
    before = load()
    start = time.perf_counter()
    for _ in range(steps):
        if env.step(action).last():
            env.reset()
    wall = time.perf_counter() - start
    return {"steps": steps, "wall_s": wall, "steps_per_s": steps / wall, "load": before}


def dmc_learning(algo: str, options: dict[str, Any], runs: int, steps: int,
                 seed: int) -> dict[str, Any]:
    """``runs`` runs of ``algo`` learning on ``dmc:cartpole-balance`` for ``steps`` steps."""
    from toolbox.adp import make_agent, tasks

    task = tasks.make("dmc:cartpole-balance")
    before = load()
    start = time.perf_counter()
    agent = make_agent(algo, task, runs=runs, seed=seed, **options)
    build = time.perf_counter() - start
    out = timed_train(agent, task, runs=runs, seed=seed, steps=steps, max_trials=10**6)
    per_run_steps = runs * out["steps"]
    return out | {"build_s": build, "runs": runs,
                  "steps_per_s": out["steps"] / out["wall_s"],
                  "run_steps_per_s": per_run_steps / out["wall_s"],
                  "steady_run_steps_per_s": runs / out["tail_step_s"], "load": before,
                  "load_end": load()}


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """Every measurement the options ask for."""
    from toolbox.adp import tasks

    torch.set_num_threads(1)
    steps = CELL_STEPS if args.full else args.steps
    algos = [a.strip() for a in args.algos.split(",") if a.strip()]
    cart = tasks.make("cartpole")
    dmc_task = tasks.make("dmc:cartpole-balance")
    wanted = {e.strip() for e in args.engines.split(",")} if args.engines else None

    def chosen(algo: str, task: Any) -> list[tuple[str, dict[str, Any]]]:
        return [(label, options) for label, options in engines(algo, task)
                if wanted is None or label.split(" ")[0] in wanted]

    jobs: list[tuple[str, Any]] = []
    for algo in algos:
        for label, options in chosen(algo, cart):
            jobs.append(("cell", (algo, label, options)))
    jobs.append(("raw", None))
    for algo in ("adhdp", "nshdp"):
        for label, options in chosen(algo, dmc_task):
            jobs.append(("dmc", (algo, label, options)))
    for runs in args.batches:
        jobs.append(("batch", runs))
    for i in range(args.loop):
        jobs.append(("loop", i))
    out: dict[str, Any] = {"cells": [], "dmc": [], "batches": [], "loop": [], "raw": None}
    for kind, job in progress(jobs, desc="fast path", unit="measurement"):
        try:
            if kind == "cell":
                algo, label, options = job
                out["cells"].append({"algo": algo, "engine": label, "options": options}
                                    | cartpole_cell(algo, options, steps, args.seed))
            elif kind == "raw":
                out["raw"] = dmc_raw(args.raw_steps, args.seed)
            elif kind == "dmc":
                algo, label, options = job
                out["dmc"].append({"algo": algo, "engine": label}
                                  | dmc_learning(algo, options, 1, args.dmc_steps, args.seed))
            elif kind == "batch":
                out["batches"].append(dmc_learning(args.batch_algo, {}, job, args.dmc_steps,
                                                   args.seed))
            else:
                out["loop"].append(dmc_learning(args.batch_algo, {}, 1, args.dmc_steps,
                                                args.seed + job))
        except Exception as exc:  # noqa: BLE001 (a broken learner is a finding, not a crash)
            out.setdefault("errors", []).append(f"{kind} {job}: {type(exc).__name__}: {exc}")
    return out


def _baseline_note(rows: list[dict[str, Any]], algo: str, value: float, key: str,
                   faster_is_lower: bool) -> str:
    """``engine: figure (speed-up)`` for each baseline row of ``algo``."""
    notes = []
    for r in rows:
        if r["algo"] == algo:
            old = r[key]
            gain = old / value if faster_is_lower else value / old
            notes.append(f"{r['engine']}: {old:.0f} ({gain:.1f}x)")
    return "; ".join(notes) or "-"


def markdown(out: dict[str, Any], args: argparse.Namespace, command: str) -> str:
    """The section of one run: the command, the cart-pole cells, dm_control, batching."""
    steps = CELL_STEPS if args.full else args.steps
    base = out.get("baseline") or {}
    source = (f" Baseline: the same measurements in a subprocess with `PYTHONPATH={args.baseline}`"
              " (the code before the rewrite), right before this run's; speed-up = baseline time"
              " / this time." if base else "")
    head = (f"Command: `{command}` (at {out['date']}; toolbox from `{out['toolbox']}`; load "
            f"average {out['load_start']} at the start, each row's 1-minute load beside it; 2 "
            "cores shared with other work: compare ratios, not rates; torch on one thread)."
            + source)
    extrapolation = ("measured." if args.full else
                     "**extrapolated** as the measured time (build and every step, so one-off "
                     "costs such as compilation count once) + the mean step of the second half "
                     "x the steps left (the first steps, with all 100 runs learning, cost the "
                     "most for the on-line learners, so this likely over-estimates; HDP(lambda) "
                     "learns at the end of each trial, so its cost per step follows the trial "
                     "lengths; `--full` measures it).")
    lines = [f"## {args.tag}", "", head, "",
             (f"### 100-run cart-pole cell ({steps} batched steps measured; target: "
             f"{CELL_STEPS:,} steps <= {CELL_TARGET_S:.0f} s)"), "",
             "Build: the agent (and any compilation done then); first step: the first batched "
             "step (any compilation done on first use). 10,000 steps: " + extrapolation, "",
             ("| algorithm | engine | build s | first step s | ms/step (after the first; 2nd half) "
             "| 10,000 steps s | "
             "vs target | speed-up over the default engine | baseline engines: 10,000 steps s "
             "(speed-up) | runs learning at end | load |"),
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    default = {c["algo"]: c["cell_10k_s"] for c in out["cells"]
               if c["engine"].startswith("default")}
    for c in out["cells"]:
        ratio = (f"{default[c['algo']] / c['cell_10k_s']:.1f}x" if c["algo"] in default
                 and not c["engine"].startswith("default") else "-")
        verdict = "met" if c["cell_10k_s"] <= CELL_TARGET_S else "not met"
        note = _baseline_note(base.get("cells", []), c["algo"], c["cell_10k_s"], "cell_10k_s",
                              True)
        lines.append(f"| {c['algo']} | {c['engine']} | {c['build_s']:.2f} | "
                     f"{c['first_step_s']:.2f} | {1e3 * c['step_s']:.1f}; "
                     f"{1e3 * c.get('tail_step_s', c['step_s']):.1f} | "
                     f"{c['cell_10k_s']:.0f} ({c['cell_10k']}) | "
                     f"{c['cell_10k_s'] / CELL_TARGET_S:.1f}x the target, {verdict} | {ratio} | "
                     f"{note} | {c['learning_at_end']} / 100 | {c['load']:.2f} |")
    raw = out["raw"]
    lines += ["", (f"### dm_control `cartpole-balance`, one run learning ({args.dmc_steps} steps; "
              f"target >= {DMC_TARGET:.0f} env steps/s)"), ""]
    if raw is not None:
        lines.append(f"Raw `Environment.step` with a fixed action, same process: "
                     f"{raw['steps_per_s']:.0f} steps/s ({raw['steps']} steps, load "
                     f"{raw['load']:.2f}). Env steps/s include the first step (building the "
                     "suite environment, any compilation); steady: the mean over the second half "
                     "of the steps.")
    lines += ["", ("| algorithm | engine | env steps/s | steady (2nd half) | steady vs target | "
              "of raw stepping | baseline engines: env steps/s (speed-up) | load |"),
              "|---|---|---|---|---|---|---|---|"]
    for d in out["dmc"]:
        vs_raw = f"{d['steps_per_s'] / raw['steps_per_s']:.3f}" if raw else "-"
        note = _baseline_note(base.get("dmc", []), d["algo"], d["steps_per_s"], "steps_per_s",
                              False)
        lines.append(f"| {d['algo']} | {d['engine']} | {d['steps_per_s']:.0f} | "
                     f"{d['steady_run_steps_per_s']:.0f} | "
                     f"{d['steady_run_steps_per_s'] / DMC_TARGET:.2f}x | {vs_raw} | {note} | "
                     f"{d['load']:.2f} |")
    rate = loop_rate(out)
    old_rate = loop_rate(base) if base else None
    lines += ["", (f"### Batched runs against a loop ({args.batch_algo}, default engine, "
              f"dm_control cartpole-balance, {args.dmc_steps} steps)"), "",
              f"Loop: {len(out['loop'])} single runs (seeds {args.seed}.."
              f"{args.seed + args.loop - 1}) one after the other: "
              + (f"{rate:.0f} run-steps/s" if rate else "not measured")
              + (f" (baseline: {old_rate:.0f})." if old_rate else "."), "",
              ("| runs batched | run-steps/s | vs loop of single runs | baseline: run-steps/s, vs "
              "its loop | load |"), "|---|---|---|---|---|"]
    old_batches = {b["runs"]: b for b in base.get("batches", [])}
    for b in out["batches"]:
        vs = f"{b['run_steps_per_s'] / rate:.2f}x" if rate else "-"
        old = old_batches.get(b["runs"])
        was = (f"{old['run_steps_per_s']:.0f}, {old['run_steps_per_s'] / old_rate:.2f}x"
               if old and old_rate else "-")
        lines.append(f"| {b['runs']} | {b['run_steps_per_s']:.0f} | {vs} | {was} | "
                     f"{b['load']:.2f} |")
    errors = out.get("errors", []) + [f"baseline: {e}" for e in base.get("errors", [])]
    if errors:
        lines += ["", "### Errors", ""] + [f"- {e}" for e in errors]
    lines += ["", f"Whole run: {out['wall_s']:.0f} s.", ""]
    return "\n".join(lines)


def loop_rate(out: dict[str, Any]) -> float | None:
    """Run-steps/s of the loop of single runs (``None`` when there is none)."""
    if not out.get("loop"):
        return None
    return (sum(r["runs"] * r["steps"] for r in out["loop"])
            / sum(r["wall_s"] for r in out["loop"]))


def baseline(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """The same measurements with the toolbox at ``args.baseline``, in a subprocess."""
    env = dict(os.environ, PYTHONPATH=args.baseline)
    keep = [a for a in argv if a not in ("--json",)]
    cmd = [sys.executable, __file__, *keep, "--json", "--no-report", "--baseline", ""]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        return {"errors": [f"exit {done.returncode}: {done.stderr.strip()[-300:]}"]}
    return json.loads(done.stdout)


def _positive_list(text: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; allowed: comma-separated "
                                         "integers >= 1")
    return values


def main(argv: list[str] | None = None) -> int:
    from toolbox.adp import ALGORITHMS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500, help="batched steps of each cell")
    parser.add_argument("--full", action="store_true", help="measure the whole 10,000 steps")
    parser.add_argument("--algos", default=",".join(ALGORITHMS))
    parser.add_argument("--engines", default=None,
                        help="comma-separated: default and/or engine names (default: all)")
    parser.add_argument("--dmc-steps", type=int, default=300)
    parser.add_argument("--raw-steps", type=int, default=3000)
    parser.add_argument("--batches", type=_positive_list, default=[1, 4, 16])
    parser.add_argument("--batch-algo", default="adhdp")
    parser.add_argument("--loop", type=int, default=4, help="single runs timed in the loop")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--baseline", default=None, metavar="PATH",
                        help="also measure the toolbox at PATH (a PYTHONPATH entry), first")
    parser.add_argument("--tag", default="latest", help="the report section this run replaces")
    parser.add_argument("--no-report", action="store_true", help="write no report")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = parser.parse_args(argv)
    unknown = [a for a in args.algos.split(",") + [args.batch_algo] if a and a not in ALGORITHMS]
    problems = ([(f"--algos/--batch-algo {unknown[0]!r} is not known; allowed: "
                 f"{', '.join(ALGORITHMS)}")] if unknown else [])
    for flag, value in (("--steps", args.steps), ("--dmc-steps", args.dmc_steps),
                        ("--raw-steps", args.raw_steps)):
        if value < 2:
            problems.append(f"{flag} {value} is not allowed; allowed: an integer >= 2")
    if args.loop < 0:
        problems.append(f"--loop {args.loop} is not allowed; allowed: an integer >= 0")
    if problems:
        print(f"adp_fast_path: {problems[0]}", file=sys.stderr)
        return 2
    import toolbox

    given = sys.argv[1:] if argv is None else argv
    start = time.perf_counter()
    load_start = " ".join(f"{v:.2f}" for v in os.getloadavg())
    old = baseline(args, given) if args.baseline else None
    out = measure(args) | {"load_start": load_start, "baseline": old,
                           "toolbox": str(Path(toolbox.__file__).parent),
                           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    out["wall_s"] = time.perf_counter() - start
    if args.no_report:
        emit_json(out)
        return 0
    env = f"PYTHONPATH={os.environ['PYTHONPATH']} " if os.environ.get("PYTHONPATH") else ""
    command = env + "nice python benchmarks/adp_fast_path.py " + shlex.join(given)
    text = write_section(REPORT, args.tag, TITLE, markdown(out, args, command.strip()))
    if args.json:
        emit_json(out | {"report": str(REPORT)})
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
