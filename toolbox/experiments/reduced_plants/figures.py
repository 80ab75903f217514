"""Figures of the reduced-plants experiments (saved as PNG files, listed in the result)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

from toolbox.experiments.reduced_plants.runs import Result


def _save(fig: plt.Figure, out_dir: str, name: str, res: Result) -> None:
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    res.figures.append(path)


def _outputs_figure(curves: dict[str, tuple[np.ndarray, np.ndarray]], names: Sequence[str],
                    title: str) -> plt.Figure:
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.3 * len(names) + 0.6), sharex=True)
    styles = ["-", "--", "-.", ":"] * 4
    for i, ax in enumerate(np.atleast_1d(axes)):
        for (label, (t, y)), ls in zip(curves.items(), styles):
            ax.plot(t, y[:, i], ls, lw=2.5 if ls == "-" else 1.4, label=label)
        ax.set_ylabel(names[i])
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=7, ncol=2)
    np.atleast_1d(axes)[0].set_title(title)
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return fig
