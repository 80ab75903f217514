"""Markdown tables of the reduced-plants experiments: poles, MSE per output, step metrics."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from toolbox import lqr


def mse_table(values: dict[str, np.ndarray], outputs: Sequence[str],
              reference: np.ndarray | None = None) -> str:
    """Markdown table of per-output MSEs (rows: methods; columns: ``outputs``).

    Parameters
    ----------
    values : ``{method: (q,) MSE per output}``, e.g. from :func:`per_output_mse`.
    outputs : the ``q`` output names.
    reference : the mean square of the full model's response per output, shown as a first row.

    Examples
    --------
    >>> print(mse_table({"bt": np.array([1e-3, 2e-4])}, ["x", "theta"]))
    | method | x | theta |
    |---|---|---|
    | bt | 1.000e-03 | 2.000e-04 |
    """
    head = "| method | " + " | ".join(outputs) + " |"
    lines = [head, "|---|" + "---|" * len(outputs)]
    if reference is not None:
        lines.append("| (mean square of the full response) | "
                     + " | ".join(f"{v:.3e}" for v in reference) + " |")
    lines += [f"| {k} | " + " | ".join(f"{x:.3e}" for x in v) + " |" for k, v in values.items()]
    return "\n".join(lines)


def poles_table(open_poles: np.ndarray, closed_poles: np.ndarray) -> str:
    """Markdown table of the open- and closed-loop poles side by side, each sorted.

    Examples
    --------
    >>> print(poles_table(np.array([1.0, -2.0]), np.array([-1.0 + 1j, -1.0 - 1j])))
    | # | open loop | closed loop (LQR) |
    |---|---|---|
    | 1 | -2.0000 | -1.0000 - 1.0000j |
    | 2 | 1.0000 | -1.0000 + 1.0000j |
    """
    o, c = np.sort_complex(open_poles), np.sort_complex(closed_poles)
    lines = ["| # | open loop | closed loop (LQR) |", "|---|---|---|"]
    fmt = lambda p: f"{p.real:.4f}" + (f" {'+' if p.imag > 0 else '-'} {abs(p.imag):.4f}j"
                                       if abs(p.imag) > 1e-9 else "")
    lines += [f"| {i + 1} | {fmt(a)} | {fmt(b)} |" for i, (a, b) in enumerate(zip(o, c))]
    return "\n".join(lines)


def _metrics_dict(m: lqr.StepMetrics) -> dict[str, float]:
    return {"rise_time": m.rise_time, "overshoot": m.overshoot, "settling_time": m.settling_time,
            "undershoot": m.undershoot, "final_error": m.final_error}
