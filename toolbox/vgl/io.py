"""Save and load trained value-gradient agents (weights plus what rebuilds them).

A saved agent is a folder: ``agent.json`` (``"family": "vgl"``, algorithm, config, plant, rho,
runs, seed, the training summary, the runs that diverged), ``weights.pt`` (``torch.save`` of the
weight tensors and the divergence flags) and ``manifest.json`` (toolbox version, config, seed,
each file's checksum), written atomically by :func:`toolbox.saves.write` and verified on
loading. ``toolbox evaluate DIR`` reads the family and hands the folder to
:func:`toolbox.vgl.cli.evaluate_command`.

Examples
--------
>>> import tempfile
>>> from toolbox.vgl import make_agent, tasks
>>> agent = make_agent("vgl", tasks.make("lq"), runs=2, seed=1, net="linear")
>>> d = save(tempfile.mkdtemp(), agent, algo="vgl", plant="lq", rho=None, seed=1, summary={})
>>> again, meta = load(d)
>>> bool(torch.equal(again.params["critic"]["W"], agent.params["critic"]["W"]))
True
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import torch

from toolbox.saves import SaveError, build_agent, read_meta, write
from toolbox.vgl import ALGORITHMS, make_agent, make_config, tasks

REQUIRED = ("algo", "plant", "rho", "config", "runs", "seed")


def save(folder: str | Path, agent: Any, *, algo: str, plant: str, rho: float | None, seed: int,
         summary: dict[str, Any], overwrite: bool = False) -> Path:
    """Write ``agent`` into ``folder`` atomically; return the folder.

    ``folder`` must not exist, be empty, or (with ``overwrite=True``) hold a save, which is
    replaced; anything else raises :class:`toolbox.saves.SaveError`.

    Examples
    --------
    >>> import tempfile
    >>> from toolbox.vgl import make_agent, tasks
    >>> agent = make_agent("dhp", tasks.make("lq"), runs=1, net="linear")
    >>> out = save(tempfile.mkdtemp(), agent, algo="dhp", plant="lq", rho=None, seed=0, summary={})
    >>> sorted(p.name for p in out.iterdir())
    ['agent.json', 'manifest.json', 'weights.pt']
    """
    config = dataclasses.asdict(agent.config)
    diverged = torch.nonzero(agent.diverged_at >= 0).flatten().tolist()
    meta = {"family": "vgl", "algo": algo, "plant": plant, "rho": rho, "config": config,
            "runs": agent.runs, "seed": seed, "iterations_done": agent.iterations_done,
            "summary": summary, "diverged_runs": diverged}
    text = json.dumps(meta, indent=1)
    state = {"weights": agent.state_dict(), "active": agent.active.clone(),
             "diverged_at": agent.diverged_at.clone()}
    return write(folder, {"agent.json": lambda path: path.write_text(text),
                          "weights.pt": lambda path: torch.save(state, path)},
                 config=config, seed=seed, overwrite=overwrite)


def load(folder: str | Path) -> tuple[Any, dict[str, Any]]:
    """Rebuild ``(agent, meta)`` from a folder written by :func:`save`.

    ``meta["diverged_runs"]`` lists the runs that diverged in training. A folder that differs
    from its manifest, or whose files do not describe an agent, raises
    :class:`toolbox.saves.SaveError` naming the file.

    Examples
    --------
    >>> load("/nonexistent")
    Traceback (most recent call last):
    ...
    FileNotFoundError: /nonexistent holds no saved agent; write one with toolbox train --save
    """
    folder = Path(folder)
    meta = read_meta(folder, families=("vgl",), required=REQUIRED)
    if meta["algo"] not in ALGORITHMS:
        raise SaveError(f"{folder / 'agent.json'}: algo {meta['algo']!r} is not a value-gradient "
                        f"algorithm; allowed: {', '.join(ALGORITHMS)}")
    def make() -> Any:
        task = tasks.make(meta["plant"], **({} if meta["rho"] is None else {"rho": meta["rho"]}))
        config = make_config(meta["algo"], **meta["config"])
        return make_agent(meta["algo"], task, runs=meta["runs"], seed=meta["seed"],
                          config=config)

    def fill(agent: Any, saved: Any) -> None:
        agent.load_state_dict(saved["weights"])
        active, diverged_at = saved["active"], saved["diverged_at"]
        if active.shape != agent.active.shape or diverged_at.shape != agent.diverged_at.shape:
            raise ValueError(f"divergence flags for {active.shape[0]} runs")
        agent.active, agent.diverged_at = active, diverged_at

    agent = build_agent(folder, meta, make, fill)
    agent.iterations_done = int(meta.get("iterations_done", 0))
    meta.setdefault("diverged_runs", torch.nonzero(agent.diverged_at >= 0).flatten().tolist())
    return agent, meta
