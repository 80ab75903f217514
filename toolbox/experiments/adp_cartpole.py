"""Experiment 1: cart-pole balancing on the analytic twin in the Si & Wang setting.

Success rate and mean trials to balance ``success_steps`` steps (1000) within ``max_trials``
(1000) trials, over ``runs`` (100) batched runs with different initial states, per algorithm and
noise condition, next to the published numbers (He, Ni & Fu 2012, Table 2;
``docs/adp.md`` section 9).
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np

from toolbox.adp import make_agent, runner, tasks
from toolbox.adp.noise import Noise

#: rows of the published table: noise spec -> (Si & Wang success %, mean trials; GrHDP trials)
PUBLISHED: dict[str, tuple[float, float, float]] = {
    "none": (100, 6, 13.7),
    "actuator:0.05": (100, 8, 16.1),
    "actuator:0.1": (100, 14, 20.6),
    "sensor:0.05": (100, 32, 12.6),
    "sensor:0.1": (100, 54, 14.4),
    "sensor-gauss:0.1": (100, 164, 15.0),
    "sensor-gauss:0.2": (100, 193, 21.3),
}
ALGOS: dict[str, dict[str, Any]] = {"adhdp": {}, "hdp-lambda": {"lam": 0.95},
                                    "nshdp": {"lam": 0.95}, "grhdp": {}}


def balance_row(algo: str, noise: str = "none", *, runs: int = 100, seed: int = 0,
                success_steps: int = 1000, max_trials: int = 1000,
                record: int | None = None, **options: Any) -> dict[str, Any]:
    """One cell of the table: ``algo`` under ``noise``, ``runs`` runs batched.

    Examples
    --------
    >>> row = balance_row("adhdp", runs=2, success_steps=20, max_trials=2)
    >>> row["runs"], row["noise"]
    (2, 'none')
    """
    task = tasks.make("cartpole")
    agent = make_agent(algo, task, runs=runs, seed=seed, **{**ALGOS.get(algo, {}), **options})
    res = runner.train(agent, task, runs=runs, seed=seed, noise=Noise.parse(noise),
                       success_steps=success_steps, max_trials=max_trials, record=record)
    out = {"algo": algo, "noise": Noise.parse(noise).label(), **res.summary()}
    if record is not None:
        out["last_trial"] = res.last_trial
    return out


def learned(row: dict[str, Any]) -> list[int]:
    """The trial counts of a cell's runs that learned to balance.

    Examples
    --------
    >>> learned({"trials": [3, 9, 4], "success": [True, False, True]})
    [3, 4]
    """
    return [t for t, ok in zip(row["trials"], row["success"]) if ok]


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """Measured rows beside the published Si & Wang and GrHDP numbers, as Markdown.

    Examples
    --------
    >>> print(markdown_table([{"algo": "adhdp", "noise": "none", "success_rate": 50.0,
    ...                        "mean_trials": 3.0, "std_trials": 0.0, "runs": 2, "diverged": 0,
    ...                        "unfinished": 1, "trials": [3, 9], "success": [True, False],
    ...                        "wall_s": 1.0}]))
    ... # doctest: +NORMALIZE_WHITESPACE
    | noise | algorithm | success % | mean trials (std) | median | runs | diverged | unfinished | engine | wall s | Si & Wang (%/trials) | GrHDP trials |
    |---|---|---|---|---|---|---|---|---|---|---|---|
    | none | adhdp | 50 | 3.0 (0.0) | 3 | 2 | 0 | 1 | default | 1 | 100 / 6 | 13.7 |
    """
    header = ("| noise | algorithm | success % | mean trials (std) | median | runs | diverged "
              "| unfinished | engine | wall s | Si & Wang (%/trials) | GrHDP trials |")
    lines = [header, "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pub = PUBLISHED.get(r["noise"])
        won = learned(r)
        mean = ("-" if r["mean_trials"] is None
                else f"{r['mean_trials']:.1f} ({r['std_trials']:.1f})")
        median = f"{np.median(won):g}" if won else "-"
        ref = f"{pub[0]:.0f} / {pub[1]:g}" if pub else "-"
        engine = r.get("cell", {}).get("options", {}).get("engine", "default")
        lines.append(f"| {r['noise']} | {r['algo']} | {r['success_rate']:.0f} | {mean} | "
                     f"{median} | {r['runs']} | {r['diverged']} | {r.get('unfinished', 0)} | "
                     f"{engine} | {r['wall_s']:.0f} | {ref} | {pub[2] if pub else '-'} |")
    return "\n".join(lines)


def plot_last_trial(trace: dict[str, np.ndarray], gamma: float, path: str | Path,
                    window: tuple[int, int] | None = None, title: str = "") -> Path:
    """Value ``J(t)`` and its target ``r(t) + gamma J(t+1)``, control and states (seed IV Figs 8-19).

    Parameters
    ----------
    trace : ``value``, ``r``, ``u``, ``state`` per step (``runner.train(..., record=i)``).
    gamma : the discount of the critic's target.
    path : the PNG to write.
    window : ``(first, last)`` steps to zoom into (the seed's zoomed windows), or the whole trial.
    title : figure title.

    Examples
    --------
    >>> import tempfile, os
    >>> t = {"value": np.zeros(3), "r": np.array([0, 0, -1.0]), "u": np.zeros((3, 1)),
    ...      "state": np.zeros((3, 4))}
    >>> os.path.exists(plot_last_trial(t, 0.95, os.path.join(tempfile.mkdtemp(), "f.png")))
    True
    """
    import matplotlib.pyplot as plt

    j, r = trace["value"], trace["r"]
    target = r + gamma * np.append(j[1:], 0.0) * (r == 0)
    lo, hi = window if window is not None else (0, len(j))
    steps = np.arange(len(j))[lo:hi]
    fig, ax = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    ax[0].plot(steps, j[lo:hi], label="J(t)")
    ax[0].plot(steps, target[lo:hi], "--", label="r(t) + gamma J(t+1)")
    ax[0].legend()
    ax[0].set_title(title)
    ax[1].plot(steps, trace["u"][lo:hi, 0])
    ax[1].set_ylabel("actor u")
    ax[2].plot(steps, np.degrees(trace["state"][lo:hi, 1]))
    ax[2].set_ylabel("theta, deg")
    ax[3].plot(steps, trace["state"][lo:hi, 0])
    ax[3].set_ylabel("x, m")
    ax[3].set_xlabel("step (0.02 s)")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def last_trial_figures(algo: str, folder: str | Path, *, runs: int = 4, seed: int = 0,
                       success_steps: int = 1000, max_trials: int = 200,
                       windows: tuple[tuple[int, int], ...] = ((0, 100), (900, 1000)),
                       **options: Any) -> list[Path]:
    """Train ``algo`` and draw the last trial of its first successful run, whole and zoomed.

    Run 0 is traced; if it does not succeed, the figure shows its last failed trial (the title
    says which).

    Examples
    --------
    >>> import tempfile
    >>> paths = last_trial_figures("adhdp", tempfile.mkdtemp(), runs=1, success_steps=30,
    ...                            max_trials=2, windows=((0, 10),))
    >>> [p.name for p in paths]
    ['adp_adhdp_last_trial.png', 'adp_adhdp_last_trial_0_10.png']
    """
    row = balance_row(algo, runs=runs, seed=seed, success_steps=success_steps,
                      max_trials=max_trials, record=0, **options)
    trace = row["last_trial"]
    gamma = {**ALGOS.get(algo, {}), **options}.get("alpha", 0.95)
    outcome = "balanced" if row["success"][0] else "failed"
    title = f"{algo}, run 0, trial {row['trials'][0]} ({outcome}, {len(trace['r'])} steps)"
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [plot_last_trial(trace, gamma, folder / f"adp_{algo}_last_trial.png", title=title)]
    for lo, hi in windows:
        if hi <= len(trace["r"]):
            paths.append(plot_last_trial(trace, gamma, folder / f"adp_{algo}_last_trial_{lo}_{hi}.png",
                                         window=(lo, hi), title=f"{title}, steps {lo}-{hi}"))
    return paths


def lqr_gain(q: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0), r: float = 1.0) -> np.ndarray:
    """The discrete LQR gain ``K`` (``F = -K x``, newtons) of the linearised twin at 0.02 s.

    ``x = [x, theta, x_dot, theta_dot]``; the plant is ``models/cartpole.py`` linearised exactly
    at upright and discretised with a zero-order hold at the control period.

    Examples
    --------
    >>> k = lqr_gain()
    >>> k.shape, bool(k[0, 1] < 0)
    ((1, 4), True)
    """
    import control

    from toolbox.models import cartpole as cartpole_model

    sys_d = control.c2d(cartpole_model.linearize(), cartpole_model.DEFAULT.dt, "zoh")
    k, _, _ = control.dlqr(sys_d.A, sys_d.B, np.diag(q), np.array([[r]]))
    return np.asarray(k)


def compare_with_lqr(agent: Any, task: Any, *, run: int = 0, samples: int = 2000, seed: int = 0,
                     k_lqr: np.ndarray | None = None) -> dict[str, Any]:
    """How close run ``run``'s learned actor is to the LQR law of the linearised cart-pole.

    The actor drives a bang-bang force ``F = 10 sign(u(x))``; LQR's force is ``-K x``. A bang-bang
    law is defined by its switching surface, so the comparison is of directions:

    - ``sign_agreement``: the fraction of states, uniform in the middle half of the failure box,
      where ``sign(u(x)) = sign(-K x)``;
    - ``K_actor``: the actor's local gain at upright, ``-10 du/dx`` in newtons per state unit
      (autograd through the actor and the observation scaling), and its ``cosine`` with ``K``;
    - ``closed_loop_radius``: the spectral radius of ``A_d - B_d K_actor`` (the linearised plant
      under the continuous local law; < 1 is stable) next to LQR's.

    Examples
    --------
    >>> from toolbox.adp import make_agent, tasks
    >>> task = tasks.make("cartpole")
    >>> out = compare_with_lqr(make_agent("adhdp", task, runs=1, seed=0), task, samples=50)
    >>> 0.0 <= out["sign_agreement"] <= 1.0
    True
    """
    import control
    import torch

    from toolbox.models import cartpole as cartpole_model

    k = lqr_gain() if k_lqr is None else np.asarray(k_lqr)
    scale = np.asarray(task.obs_scale)
    gen = np.random.default_rng(seed)
    x = gen.uniform(-0.5, 0.5, size=(samples, 4)) * scale
    obs = torch.tensor(x / scale, dtype=torch.float64)
    u = np.stack([agent.act(obs[i:i + 1].expand(agent.runs, -1))[run, 0].item()
                  for i in range(samples)])
    agree = float(np.mean(np.sign(u) == np.sign(-x @ k[0])))
    o0 = torch.zeros(agent.runs, 4, dtype=torch.float64, requires_grad=True)
    agent.act(o0)[run, 0].backward()
    k_actor = -task.params.force_max * o0.grad[run].numpy() / scale
    sys_d = control.c2d(cartpole_model.linearize(), cartpole_model.DEFAULT.dt, "zoh")
    radius = float(np.abs(np.linalg.eigvals(sys_d.A - sys_d.B @ k_actor[None])).max())
    radius_lqr = float(np.abs(np.linalg.eigvals(sys_d.A - sys_d.B @ k)).max())
    cosine = float(k_actor @ k[0] / (np.linalg.norm(k_actor) * np.linalg.norm(k[0]) + 1e-300))
    return {"K_lqr": k[0], "K_actor": k_actor, "cosine": cosine, "sign_agreement": agree,
            "closed_loop_radius": radius, "closed_loop_radius_lqr": radius_lqr}


def simulate_policies(agent: Any, task: Any, x0: np.ndarray, *, run: int = 0, steps: int = 500,
                      k_lqr: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Closed-loop trajectories from ``x0`` under the learned actor and under LQR (clipped 10 N).

    Examples
    --------
    >>> from toolbox.adp import make_agent, tasks
    >>> task = tasks.make("cartpole")
    >>> out = simulate_policies(make_agent("adhdp", task, runs=1, seed=0), task,
    ...                         np.array([0, 0.05, 0, 0]), steps=5)
    >>> out["actor"].shape, out["lqr"].shape
    ((6, 4), (6, 4))
    """
    import torch

    from toolbox.adp.tasks import cartpole_step_torch

    k = torch.tensor(lqr_gain() if k_lqr is None else k_lqr, dtype=torch.float64)
    fmax = task.params.force_max
    paths = {}
    for name in ("actor", "lqr"):
        x = torch.tensor(x0, dtype=torch.float64)[None].repeat(agent.runs, 1)
        xs = [x[run].clone()]
        for _ in range(steps):
            if name == "actor":
                force = fmax * task.command(agent.act(task.observe(x)))[:, 0]
            else:
                force = (-(x @ k.T)[:, 0]).clamp(-fmax, fmax)
            x = cartpole_step_torch(x, force, task.params)
            xs.append(x[run].clone())
        paths[name] = torch.stack(xs).numpy()
    return paths


#: The budget of batched steps per table cell (200 s of simulated time per run). Runs still
#: learning when it runs out count as failed and are reported as ``unfinished``; without it one
#: slow run keeps a 100-run batch going for up to 1000 trials of up to 1000 steps.
MAX_STEPS = 10_000


def table_cells(runs: int = 100, seed: int = 0, max_steps: int | None = MAX_STEPS,
                engine: str = "default", plant: str = "cartpole") -> list[Any]:
    """The cells of the published-table reproduction: every algorithm of :data:`ALGOS` under
    every noise condition of :data:`PUBLISHED` (algorithm by algorithm, ADHDP first), on the
    analytic twin ``"cartpole"`` or the MJCF twin ``"mjcf:cartpole"``.

    ``engine="casadi"`` names the engine in the options of ADHDP, NSHDP and GrHDP, as their saved
    cells do; ``"default"`` names none (the saved cells that name none were made on torch, the
    default until 2026-12-18; such a cell now runs on the compiled default); ``"torch"`` names
    the eager engine (a cell of its own).

    Examples
    --------
    >>> [c.noise for c in table_cells()][:3]
    ['none', 'actuator:0.05', 'actuator:0.1']
    >>> [c.options.get("engine") for c in table_cells(engine="casadi")][::7]
    ['casadi', 'casadi', None, 'casadi']
    """
    from toolbox.adp.engine_casadi import ENGINES
    from toolbox.adp.sweep import Cell

    if engine not in ("default", *ENGINES):
        raise ValueError(f"engine={engine!r} is not known; allowed: default, "
                         f"{', '.join(ENGINES)}")

    def options(algo: str) -> dict[str, Any]:
        named = engine == "torch" or (engine == "casadi" and algo in ("adhdp", "nshdp", "grhdp"))
        return ALGOS[algo] | ({"engine": engine} if named else {})

    return [Cell(algo, plant=plant, noise=noise, runs=runs, seed=seed, options=options(algo),
                 max_steps=max_steps)
            for algo in ("adhdp", "nshdp", "hdp-lambda", "grhdp") for noise in PUBLISHED]


def success_curve(row: dict[str, Any], max_trials: int = 1000) -> np.ndarray:
    """Percentage of a cell's runs that have learned to balance by trial ``1 .. max_trials``.

    Examples
    --------
    >>> success_curve({"trials": [2, 3, 9, 1], "success": [True, True, False, True]}, 4).tolist()
    [25.0, 50.0, 75.0, 75.0]
    """
    trials = np.asarray(row["trials"])
    won = np.asarray(row["success"], dtype=bool)
    k = np.arange(1, max_trials + 1)
    return 100.0 * (won[None, :] & (trials[None, :] <= k[:, None])).sum(1) / trials.size


def plot_success_curves(rows: list[dict[str, Any]], path: str | Path) -> Path:
    """The learning curves of the table: for each noise condition, the percentage of runs that
    have learned by trial ``k``, one line per algorithm, with Si & Wang's mean trials marked.

    Examples
    --------
    >>> import tempfile, os
    >>> rows = [{"algo": "adhdp", "noise": "none", "trials": [2, 5], "success": [True, True]}]
    >>> with tempfile.TemporaryDirectory() as d:
    ...     os.path.basename(plot_success_curves(rows, os.path.join(d, "c.png")))
    'c.png'
    """
    import matplotlib.pyplot as plt

    noises = [n for n in PUBLISHED if any(r["noise"] == n for r in rows)]
    cols = min(4, len(noises))
    nrows = -(-len(noises) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.6 * cols, 3.0 * nrows), sharey=True,
                             squeeze=False)
    colors = dict(zip(ALGOS, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for ax, noise in zip(axes.flat, noises):
        for row in rows:
            if row["noise"] == noise:
                ax.semilogx(np.arange(1, 1001), success_curve(row), color=colors.get(row["algo"]),
                            label=row["algo"])
        ax.axvline(PUBLISHED[noise][1], color="k", ls=":", lw=1)
        ax.set_title(f"{noise} (dotted: Si & Wang mean)", fontsize=9)
        ax.set_xlabel("trial")
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("runs learned (%)")
    for ax in list(axes.flat)[len(noises):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def mean_trials_ci(trials: list[int], *, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Bootstrap confidence interval (BCa, 10,000 resamples) of the mean of ``trials``, the
    trial counts of the runs that learned.

    Examples
    --------
    >>> low, high = mean_trials_ci([3, 5, 6, 7, 9, 12, 4, 8])
    >>> bool(low < 6.75 < high)
    True
    """
    from scipy.stats import bootstrap

    data = np.asarray(trials, dtype=float)
    if data.size < 2 or np.all(data == data[0]):
        return float(data.mean()), float(data.mean())
    res = bootstrap((data,), np.mean, confidence_level=level, n_resamples=10_000,
                    method="BCa", random_state=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def pooled_table(rows: list[dict[str, Any]], *, seed: int = 0) -> str:
    """The cells of several seeds pooled per algorithm and noise condition, as Markdown: runs,
    success, mean trials over the runs that learned with a 95 % bootstrap interval, median,
    divergences, unfinished runs and each seed's own mean.

    Examples
    --------
    >>> rows = [{"algo": "adhdp", "noise": "none", "cell": {"seed": s}, "trials": [2, 4, 9],
    ...          "success": [True, True, False], "diverged": 0, "unfinished": 1} for s in (0, 1)]
    >>> print(pooled_table(rows).splitlines()[2])
    | none | adhdp | 0, 1 | 6 | 67 | 3.0 [2.0, 4.0] | 3 | 0 | 2 | 3.0, 3.0 | 100 / 6 |
    """
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["noise"], r["algo"]), []).append(r)
    lines = [("| noise | algorithm | seeds | runs | success % | mean trials [95 % CI] | median "
              "| diverged | unfinished | mean trials per seed | Si & Wang (%/trials) |"),
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (noise, algo), cells in groups.items():
        cells = sorted(cells, key=lambda r: r["cell"]["seed"])
        won = [t for r in cells for t in learned(r)]
        runs = sum(len(r["trials"]) for r in cells)
        per_seed = ", ".join(f"{np.mean(learned(r)):.1f}" if learned(r) else "-" for r in cells)
        if won:
            low, high = mean_trials_ci(won, seed=seed)
            mean = f"{np.mean(won):.1f} [{low:.1f}, {high:.1f}]"
        else:
            mean = "-"
        pub = PUBLISHED.get(noise)
        lines.append(
            f"| {noise} | {algo} | {', '.join(str(r['cell']['seed']) for r in cells)} | {runs} "
            f"| {100 * len(won) / runs:.0f} | {mean} | {f'{np.median(won):g}' if won else '-'} "
            f"| {sum(r['diverged'] for r in cells)} "
            f"| {sum(r.get('unfinished', 0) for r in cells)} | {per_seed} "
            f"| {f'{pub[0]:.0f} / {pub[1]:g}' if pub else '-'} |")
    return "\n".join(lines)


def twin_comparison(rows: list[dict[str, Any]], twin_rows: list[dict[str, Any]]) -> str:
    """The same cells on the analytic and the MJCF twin side by side, as Markdown: success and
    mean (median) trials on each, Fisher's exact test on the successes and the Mann-Whitney U
    test on the trial counts of the runs that learned (two-sided p-values, scipy.stats).

    Examples
    --------
    >>> a = {"algo": "adhdp", "noise": "none", "trials": [2, 4, 9], "success": [True] * 3,
    ...      "diverged": 0}
    >>> print(twin_comparison([a], [a | {"trials": [3, 5, 8]}]).splitlines()[2])
    | none | adhdp | 100 / 5.0 (4) / 0 | 100 / 5.3 (5) / 0 | 1.00 | 1.00 |
    """
    from scipy.stats import fisher_exact, mannwhitneyu

    lines = [("| noise | algorithm | analytic: success % / mean trials (median) / diverged "
              "| MJCF: the same | Fisher p (success) | Mann-Whitney p (trials) |"),
             "|---|---|---|---|---|---|"]
    twins = {(r["algo"], r["noise"]): r for r in twin_rows}
    for a in rows:
        m = twins.get((a["algo"], a["noise"]))
        if m is None:
            continue
        won = [learned(r) for r in (a, m)]

        def cell(r: dict[str, Any], w: list[int]) -> str:
            rate = 100 * len(w) / len(r["trials"])
            trials = f"{np.mean(w):.1f} ({np.median(w):g})" if w else "-"
            return f"{rate:.0f} / {trials} / {r['diverged']}"

        fisher = fisher_exact([[len(w), len(r["trials"]) - len(w)]
                               for w, r in zip(won, (a, m))]).pvalue
        mw = (f"{mannwhitneyu(*won, alternative='two-sided').pvalue:.2f}"
              if all(won) else "-")
        lines.append(f"| {a['noise']} | {a['algo']} | {cell(a, won[0])} | {cell(m, won[1])} "
                     f"| {fisher:.2f} | {mw} |")
    return "\n".join(lines)


def engine_comparison(data: str | Path, runs: int = 100, seed: int = 0,
                      max_steps: int | None = MAX_STEPS) -> str:
    """The cells saved with both engines side by side, as Markdown: success, mean trials,
    divergences, unfinished runs and wall time, and how many runs ended with the same trial
    count and outcome on both.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     engine_comparison(d).splitlines()[0][:24]
    '| noise | algorithm | no'
    """
    import json

    pairs = zip(table_cells(runs, seed, max_steps, "default"),
                table_cells(runs, seed, max_steps, "casadi"))
    lines = [("| noise | algorithm | no engine named (torch when saved): success % / mean "
              "trials / diverged / unfinished / wall s | casadi: the same | runs with the same "
              "outcome and trial count |"),
             "|---|---|---|---|---|"]
    for t_cell, c_cell in pairs:
        paths = [Path(data) / f"{c.key()}.json" for c in (t_cell, c_cell)]
        if t_cell.options == c_cell.options or not all(p.is_file() for p in paths):
            continue
        t, c = (json.loads(p.read_text()) for p in paths)
        same = sum(a == b and x == y for a, b, x, y in
                   zip(t["trials"], c["trials"], t["success"], c["success"]))

        def cell(r: dict[str, Any]) -> str:
            mean = "-" if r["mean_trials"] is None else f"{r['mean_trials']:.1f}"
            return (f"{r['success_rate']:.0f} / {mean} / {r['diverged']} / {r['unfinished']} / "
                    f"{r['wall_s']:.0f}")

        lines.append(f"| {t['noise']} | {t['algo']} | {cell(t)} | {cell(c)} | {same} / "
                     f"{len(t['trials'])} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m toolbox.experiments.adp_cartpole``: the table and figures of experiment 1.

    The table's cells run through :func:`toolbox.adp.sweep.sweep` (``--jobs`` processes) and are
    kept in ``--data``; cells already there are read, not rerun. ``--saved-only`` formats what is
    saved without training. Writes ``reports/adp_cartpole_table.md`` and, with ``--figures``, the
    last-trial figures ``reports/figures/adp_*_last_trial*.png``.
    """
    import argparse

    from toolbox.adp.sweep import sweep

    parser = argparse.ArgumentParser(prog="python -m toolbox.experiments.adp_cartpole")
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seeds", default="",
                        help="comma-separated seeds: the cells of every seed, and a table "
                             "pooled over them (default: --seed only)")
    parser.add_argument("--jobs", type=int, default=-1)
    parser.add_argument("--data", default="reports/data/adp_cartpole")
    parser.add_argument("--saved-only", action="store_true")
    parser.add_argument("--figures", action="store_true")
    parser.add_argument("--curves", default="reports/figures/adp_cartpole_success.png",
                        help="learning-curve figure of the saved cells ('' for none)")
    parser.add_argument("--report", default="reports/adp_cartpole_table.md")
    parser.add_argument("--plant", choices=("cartpole", "mjcf:cartpole"), default="cartpole",
                        help="the twin the cells train on")
    parser.add_argument("--twin", default="",
                        help="a folder of the same cells on mjcf:cartpole: the report compares "
                             "the two twins")
    parser.add_argument("--engine", choices=("default", "torch", "casadi"), default="default",
                        help="engine named in the cells' options (default: none, i.e. the "
                             "compiled default; the saved cells naming none were made on torch)")
    parser.add_argument("--max-steps", type=int, default=MAX_STEPS,
                        help=f"budget of batched steps per cell (default {MAX_STEPS}; 0: none)")
    parser.add_argument("--algos", default=",".join(ALGOS),
                        help=f"comma-separated subset of {', '.join(ALGOS)}")
    args = parser.parse_args(argv)
    algos = [a for a in args.algos.split(",") if a]
    unknown = [a for a in algos if a not in ALGOS]
    if unknown:
        parser.error(f"--algos: {', '.join(unknown)} not known; allowed: {', '.join(ALGOS)}")
    try:
        seeds = [int(v) for v in args.seeds.split(",") if v.strip()] or [args.seed]
    except ValueError:
        parser.error(f"--seeds: {args.seeds!r} is not a comma-separated list of integers")
    if args.twin and args.plant != "cartpole":
        parser.error(f"--twin compares with the analytic twin; allowed with --plant cartpole, "
                     f"got --plant {args.plant}")
    cells = [c for seed in seeds
             for c in table_cells(args.runs, seed, args.max_steps or None, args.engine,
                                  args.plant)
             if c.algo in algos]
    if args.saved_only:
        cells = [c for c in cells if (Path(args.data) / f"{c.key()}.json").is_file()]
    rows = sweep(cells, out=args.data, n_jobs=args.jobs)
    budget = (f"within a budget of {args.max_steps} batched steps (runs still learning then are "
              "failures, counted as unfinished)" if args.max_steps else "with no step budget")
    command = " ".join(shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))
    intro = (f"`python -m toolbox.experiments.adp_cartpole {command}` ({args.runs} runs, seeds "
             f"{', '.join(map(str, seeds))}, engine {args.engine}; per-cell results in "
             f"`{args.data}/`; the same cells as `toolbox sweep cartpole ...`). Success: one "
             f"trial of 1000 steps within 1000 trials, {budget}; binary +/-10 N. Mean, std and "
             "median over the successful runs. Engine 'default': the cell names none (the saved "
             "ones were made on torch, the default until 2026-12-18; rerun, they run compiled); "
             "wall time per cell as measured (several cells at a time on a shared 2-core machine).")
    twin = ("analytic vs MJCF twin" if args.twin
            else {"cartpole": "analytic twin", "mjcf:cartpole": "MJCF twin"}[args.plant])
    lines = [f"# Cart-pole, {twin}: the {args.runs}-run table (generated)", "", intro, ""]
    if args.twin:
        twin_cells = [c for c in table_cells(args.runs, seeds[0], args.max_steps or None,
                                             args.engine, "mjcf:cartpole") if c.algo in algos]
        if args.saved_only:
            twin_cells = [c for c in twin_cells if (Path(args.twin) / f"{c.key()}.json").is_file()]
        twin_rows = sweep(twin_cells, out=args.twin, n_jobs=args.jobs)
        where = (f"Analytic twin: `{args.data}/`; MJCF twin (`mjcf:cartpole`, the same "
                 f"cells): `{args.twin}/`.")
        lines += [where, "", twin_comparison(rows, twin_rows), ""]
    elif len(seeds) > 1:
        lines += [("Pooled over the seeds: the interval is a BCa bootstrap of the mean over "
                   "every run that learned (scipy.stats.bootstrap, 10,000 resamples)."), "",
                  pooled_table(rows), ""]
    else:
        lines += [markdown_table(rows), ""]
        comparison = ("" if args.engine != "casadi" else
                      engine_comparison(args.data, args.runs, seeds[0], args.max_steps or None))
        if len(comparison.splitlines()) > 2:
            lines += ["## The same cells on both engines", "", comparison, ""]
    Path(args.report).write_text("\n".join(lines))
    print(f"wrote {args.report} ({len(rows)} cells)")
    if args.curves and rows and len(seeds) == 1 and not args.twin:
        print(f"wrote {plot_success_curves(rows, args.curves)}")
    if args.figures:
        for algo in ("adhdp", "nshdp"):
            for path in last_trial_figures(algo, "reports/figures", runs=4, seed=args.seed,
                                           **ALGOS[algo]):
                print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
