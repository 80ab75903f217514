"""Save and load trained agents (weights plus everything needed to rebuild them), and evaluate.

A saved agent is a folder: ``agent.json`` (algorithm, config, plant and its options, runs, seed,
noise, the training summary, the runs that diverged in training), ``weights.pt`` (``torch.save``
of the weight tensors) and ``manifest.json`` (toolbox version, config, seed and the checksum of
each file). It is written atomically (:func:`toolbox.saves.write`): a folder holds one whole
save or none; loading verifies the manifest and refuses a folder that differs from it with a
:class:`toolbox.saves.SaveError` naming the file.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import torch

from toolbox.adp import make_agent, make_config, tasks
from toolbox.adp.common import check_positive
from toolbox.adp.noise import Noise
from toolbox.saves import build_agent, read_meta, write

FAMILIES = ("hdp", "vgl")
"""Families that write saves; ``toolbox evaluate`` hands a folder to its family's CLI."""

REQUIRED = ("algo", "plant", "plant_options", "config", "runs", "seed", "noise", "summary")


def save(folder: str | Path, agent: Any, *, algo: str, plant: str, plant_options: dict[str, Any],
         seed: int, noise: Noise, summary: dict[str, Any], overwrite: bool = False) -> Path:
    """Write ``agent`` into ``folder`` atomically; return the folder.

    ``folder`` must not exist, be empty, or (with ``overwrite=True``) hold a save, which is
    replaced; anything else raises :class:`toolbox.saves.SaveError`. ``summary["diverged_runs"]``
    (from :meth:`toolbox.adp.runner.TrainResult.summary`) is kept as the runs that diverged.

    Examples
    --------
    >>> import tempfile
    >>> task = tasks.make("cartpole")
    >>> agent = make_agent("adhdp", task, runs=1, seed=0)
    >>> out = save(tempfile.mkdtemp(), agent, algo="adhdp", plant="cartpole", plant_options={},
    ...            seed=0, noise=Noise(), summary={})
    >>> sorted(p.name for p in out.iterdir())
    ['agent.json', 'manifest.json', 'weights.pt']
    """
    config = dataclasses.asdict(agent.config)
    meta = {"family": "hdp", "algo": algo, "plant": plant, "plant_options": plant_options,
            "config": config, "runs": agent.runs, "seed": seed, "noise": noise.label(),
            "summary": summary, "diverged_runs": list(summary.get("diverged_runs", []))}
    text = json.dumps(meta, indent=1)
    weights = agent.state_dict()
    return write(folder, {"agent.json": lambda path: path.write_text(text),
                          "weights.pt": lambda path: torch.save(weights, path)},
                 config=config, seed=seed, overwrite=overwrite)


def family(folder: str | Path) -> str:
    """Which family saved ``folder`` (``agent.json``'s ``"family"``, ``"hdp"`` when absent).

    The folder is verified against its manifest first. Other families (``"vgl"``) write their
    own ``agent.json`` with that key; ``toolbox evaluate`` hands such folders to
    ``toolbox.<family>.cli.evaluate_command``.

    Examples
    --------
    >>> family("/nonexistent")
    Traceback (most recent call last):
    ...
    FileNotFoundError: /nonexistent holds no saved agent; write one with toolbox train --save
    """
    return str(read_meta(folder, families=FAMILIES, required=("config",)).get("family", "hdp"))


def load(folder: str | Path) -> tuple[Any, Any, dict[str, Any]]:
    """Rebuild ``(agent, task, meta)`` from a folder written by :func:`save`.

    ``meta`` is ``agent.json``; ``meta["diverged_runs"]`` lists the runs that diverged in
    training. A folder that differs from its manifest, or whose files do not describe an agent,
    raises :class:`toolbox.saves.SaveError` naming the file.

    Examples
    --------
    >>> import tempfile
    >>> task = tasks.make("cartpole")
    >>> agent = make_agent("adhdp", task, runs=2, seed=3)
    >>> d = save(tempfile.mkdtemp(), agent, algo="adhdp", plant="cartpole", plant_options={},
    ...          seed=3, noise=Noise(), summary={})
    >>> again, _, meta = load(d)
    >>> bool(torch.equal(again.params["actor"]["W1"], agent.params["actor"]["W1"]))
    True
    """
    folder = Path(folder)
    meta = read_meta(folder, families=("hdp",), required=REQUIRED)
    task = None

    def make() -> Any:
        nonlocal task
        task = tasks.make(meta["plant"], **meta["plant_options"])
        config = make_config(meta["algo"], **meta["config"])
        return make_agent(meta["algo"], task, runs=meta["runs"], seed=meta["seed"],
                          config=config)

    agent = build_agent(folder, meta, make, lambda agent, weights: agent.load_state_dict(weights))
    meta.setdefault("diverged_runs", [])
    return agent, task, meta


def evaluate(agent: Any, task: Any, *, steps: int, seed: int,
             noise: Noise | None = None) -> dict[str, Any]:
    """Run every run's actor for ``steps`` steps without learning, from seeded initial states.

    Returns the steps each run stayed up (``balance`` tasks; ``steps`` if it never failed) and
    each run's return.

    Examples
    --------
    >>> task = tasks.make("lq2")
    >>> agent = make_agent("adhdp", task, runs=2, seed=0, approximator="lq")
    >>> evaluate(agent, task, steps=5, seed=0)["steps_up"]
    [5, 5]
    """
    check_positive("steps", steps, integer=True)
    noise = noise or Noise()
    gen = torch.Generator().manual_seed(seed)
    x = task.restart(task.initial_states(agent.runs, gen), gen)
    up = torch.full((agent.runs,), steps, dtype=torch.long)
    alive = torch.ones(agent.runs, dtype=torch.bool)
    ret = torch.zeros(agent.runs, dtype=x.dtype)
    with torch.no_grad():
        for t in range(steps):
            u = agent.act(noise.observe(task.observe(x), gen))
            x_next = task.step(x, noise.actuate(task.command(u), gen))
            r, failed = task.reward(x, u, x_next)
            ret += torch.where(alive, r, 0.0)
            up = torch.where(alive & failed, t + 1, up)
            alive &= ~failed
            x = x_next
    return {"steps_up": up.tolist(), "returns": ret.tolist(),
            "balanced": int((up == steps).sum()), "runs": agent.runs}
