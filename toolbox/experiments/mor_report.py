"""``reports/mor.md``: HC-PE against the classical methods on paper I's systems, from one run.

``python -m toolbox.experiments.mor_report`` runs :func:`toolbox.experiments.mor_paper1.run`
(the comparison ``toolbox demo`` runs, same seed and budget; its figures go to a temporary
folder, so the demo's files under ``reports/figures/`` are left alone) and writes
``reports/mor.md``: the tables and every comparison sentence, each computed from that run.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from toolbox.experiments import mor_paper1

#: the classical methods HC-PE is compared with
BASELINES = ("bt", "spa", "hankel", "irka")

_ROWS_TEXT = (
    "Step-response MSE is the mean over the grid (and over channels) of the squared difference "
    "of the exact unit-step responses: building on t = 0..20 s with 2001 points (the seed's "
    "grid), G8 and G10 on t = 0..20 s with 4001 points. Rows: `hcpe-*` are HC-PE with the "
    "default (improved) centres and the named numerator; `-refine` is the local pole "
    "refinement with the least-squares numerator; `+d` also fits a direct (feedthrough) term; "
    "`euclid-pade` is the Euclidean-distance hierarchy of the seed's Fig. 4; `bt`, `spa`, "
    "`hankel`, `irka` are balanced truncation, singular perturbation (DC-matched balanced "
    "residualisation), optimal Hankel-norm approximation and IRKA.")


def _cells(rows: list[dict]) -> dict[tuple[str, int], float]:
    """``(method, order) -> step MSE``, a non-finite MSE as ``inf``."""
    return {(r["method"], r["order"]): math.inf if r["step_mse"] is None else r["step_mse"]
            for r in rows}


def best_baseline(cells: dict[tuple[str, int], float], order: int) -> tuple[str, float]:
    """The classical method with the lowest step MSE at ``order``, and that MSE.

    Examples
    --------
    >>> best_baseline({("bt", 2): 3.0, ("spa", 2): 1.0, ("hankel", 2): 2.0, ("irka", 2): 4.0}, 2)
    ('spa', 1.0)
    """
    return min(((m, cells[(m, order)]) for m in BASELINES), key=lambda mv: mv[1])


def claim_lines(cells: dict[tuple[str, int], float], orders: list[int], row: str) -> list[str]:
    """One sentence on whether ``row`` is at least as good as the best baseline at each order.

    Examples
    --------
    >>> cells = {(m, 2): v for m, v in zip(("bt", "spa", "hankel", "irka", "x"), (4, 2, 3, 5, 1))}
    >>> claim_lines(cells, [2], "x")[0].startswith("`x` is at least as good")
    True
    """
    held, ratios = [], []
    for o in orders:
        name, value = best_baseline(cells, o)
        ours = cells[(row, o)]
        ratios.append(f"{value / ours:.2f} (order {o}, {name})")
        if ours <= value:
            held.append(o)
    missed = [o for o in orders if o not in held]
    verdict = (f"`{row}` is at least as good as the best of BT, SPA, Hankel and IRKA at "
               f"{len(held)} of {len(orders)} orders"
               + (f" (not at order{'s' if len(missed) > 1 else ''} "
                  f"{', '.join(map(str, missed))})" if missed else " (every order)") + ".")
    return [verdict, "Best baseline divided by it: " + ", ".join(ratios) + "."]


def write_report(res: mor_paper1.Paper1Result, path: Path, command: str) -> str:
    """Write ``reports/mor.md`` from the numbers of one :func:`mor_paper1.run`; return the text.

    Examples
    --------
    >>> import tempfile
    >>> res = mor_paper1.run(tempfile.mkdtemp(), fast=True)  # doctest: +SKIP
    >>> text = write_report(res, Path(tempfile.mkdtemp()) / "mor.md", "cmd")  # doctest: +SKIP
    """
    seed6 = mor_paper1.SEED_BUILDING_ORDER6
    n6 = res.numbers["building_order6"]
    sweep = _cells(res.numbers["building_sweep"])
    orders = sorted({o for _, o in sweep})
    pa, pa_mod, bt6 = n6["hcpe-pade"], n6["hcpe-pade (modified centre)"], n6["bt"]
    lines = ["# Model order reduction: HC-PE against the classical methods (paper I)", "",
             (f"Written by `{command}` in {res.wall_s:.0f} s (the comparison of `toolbox demo`, "
             "same seed; the demo also draws the figures listed at the end). Speed: "
             "`reports/mor_speed.md` (`OMP_NUM_THREADS=1 python benchmarks/mor_speed.py`); "
             "all methods on 13 systems: `reports/mor_suite.md`."), "", _ROWS_TEXT, "",
             "## 1. Building model, order 6 (seed Fig. 12)", "", res.tables["building_order6"],
             "", "Seed: " + ", ".join(f"{k} {v:.3e}" for k, v in seed6.items()) + ".", "",
             (f"* Balanced truncation: {bt6:.3e} here against the seed's {seed6['bt']:.3e} "
             f"({abs(bt6 / seed6['bt'] - 1) * 100:.0f} % apart), so the grids agree."),
             (f"* HC-PE-PA against BT in the same run: {pa:.3e} (improved centres) and "
             f"{pa_mod:.3e} (modified centres) against {bt6:.3e}, {bt6 / pa:.1f}x and "
             f"{bt6 / pa_mod:.1f}x lower; against the seed's HC-PE-PA {seed6['hcpe-pade']:.3e}: "
             f"{pa / seed6['hcpe-pade']:.2f}x (improved), {pa_mod / seed6['hcpe-pade']:.2f}x "
             "(modified)."),
             (f"* GA numerator: {n6['hcpe-ga']:.3e} against the seed's {seed6['hcpe-ga']:.3e} "
             f"({n6['hcpe-ga'] / seed6['hcpe-ga']:.2f}x); the exact least-squares numerator on "
             f"the same poles gives {n6['hcpe-ls']:.3e}, with refinement {n6['hcpe-ls-refine']:.3e}"
             f" ({n6['hcpe-ls-refine+d']:.3e} with a direct term)."),
             (f"* Hankel-norm approximation: {n6['hankel']:.3e} against the seed's "
             f"{seed6['hankel']:.3e}."), "",
             f"## 2. Building model, orders {orders[0]}..{orders[-1]}", "", "Step MSE:", "",
             res.tables["building_sweep_step_mse"], "", "H-infinity error:", "",
             res.tables["building_sweep_hinf"], "", "Stable:", "",
             res.tables["building_sweep_stable"], ""]
    for row in ("hcpe-ls-refine+d", "hcpe-ls-refine"):
        first, second = claim_lines(sweep, orders, row)
        lines.append(f"* {first} {second}")
    worse = [o for o in orders if sweep[("hcpe-ls-refine", o)] > sweep[("hcpe-ls", o)]]
    lines += [("* Refinement against its LS start: "
               + (f"worse at order(s) {', '.join(map(str, worse))}." if worse else
                  f"never worse, at any of the {len(orders)} orders.")), ""]
    lines += ["## 3. G8 and the G10 candidate, orders 2 and 3", ""]
    for name, title in (("g8", "G8"), ("g10", "G10 candidate")):
        cells = _cells(res.numbers[name])
        lines += [f"{title}:", "", res.tables[f"{name}_step_mse"], ""]
        for row in ("hcpe-ls-refine+d", "hcpe-ls-refine"):
            first, second = claim_lines(cells, [2, 3], row)
            lines.append(f"* {first} {second}")
        lines.append("")
    lines += ["## Figures (`reports/figures/`, written by `toolbox demo`)", "",
              ", ".join(Path(f).name for f in res.figures) + "."]
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return text


def main(argv: list[str] | None = None) -> int:
    """Run paper I's comparison and write ``--out`` (default ``reports/mor.md``).

    Examples
    --------
    >>> main(["--out", "/tmp/mor.md"])  # doctest: +SKIP
    0
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="seed of the GA and IRKA")
    parser.add_argument("--out", default="reports/mor.md")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as figures:
        res = mor_paper1.run(figures, seed=args.seed)
    res.wall_s = time.perf_counter() - start
    command = "python -m toolbox.experiments.mor_report" + \
        (f" --seed {args.seed}" if args.seed else "")
    print(write_report(res, Path(args.out), command))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
