"""Saved agents: atomic, checksummed folders; a killed save never leaves a mixture (issue 16)."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import sys
from pathlib import Path

import pytest
import torch

import toolbox
from toolbox import saves
from toolbox.adp import io, make_agent, runner, tasks
from toolbox.adp.noise import Noise
from toolbox.saves import SaveError


def _agent(seed: int, runs: int = 2):
    return make_agent("adhdp", tasks.make("cartpole"), runs=runs, seed=seed)


def _save(folder, agent, seed, **kw):
    return io.save(folder, agent, algo="adhdp", plant="cartpole", plant_options={}, seed=seed,
                   noise=Noise(), summary={}, **kw)


def _same_weights(a, b) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return all(torch.equal(sa[n][k], sb[n][k]) for n in sa for k in sa[n])


def test_manifest_records_version_config_seed_and_checksums(tmp_path):
    agent = _agent(4)
    folder = _save(tmp_path / "a", agent, 4)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["toolbox"] == toolbox.__version__ and manifest["seed"] == 4
    assert manifest["config"] == json.loads((folder / "agent.json").read_text())["config"]
    for name in ("agent.json", "weights.pt"):  # the checksum computed another way
        data = (folder / name).read_bytes()
        assert manifest["files"][name] == {"bytes": len(data),
                                           "sha256": hashlib.sha256(data).hexdigest()}
    again, _, meta = io.load(folder)
    assert _same_weights(again, agent) and meta["seed"] == 4


def test_existing_save_is_replaced_only_with_overwrite(tmp_path):
    first, second = _agent(0), _agent(1)
    _save(tmp_path / "a", first, 0)
    with pytest.raises(SaveError, match="overwrite"):
        _save(tmp_path / "a", second, 1)
    assert _same_weights(io.load(tmp_path / "a")[0], first)
    _save(tmp_path / "a", second, 1, overwrite=True)
    again, _, meta = io.load(tmp_path / "a")
    assert _same_weights(again, second) and meta["seed"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]  # nothing left beside it


@pytest.mark.parametrize("make, word", [
    (lambda d: (d / "notes.txt").write_text("mine"), "not a saved agent"),
    (lambda d: d.rmdir() or d.write_text("a file"), "is a file"),
])
def test_a_folder_that_is_not_a_save_is_never_overwritten(tmp_path, make, word):
    target = tmp_path / "a"
    target.mkdir()
    make(target)
    with pytest.raises(SaveError, match=word):
        _save(target, _agent(0), 0, overwrite=True)


def test_divergence_in_training_is_recorded_and_loaded(tmp_path):
    task = tasks.make("cartpole")
    lr = {"lr_critic": 3.0, "lr_critic_final": 3.0, "lr_actor": 3.0, "lr_actor_final": 3.0}
    agent = make_agent("adhdp", task, runs=4, seed=0, **lr)
    res = runner.train(agent, task, runs=4, seed=0, success_steps=20, max_trials=3,
                       progress_bar=False)
    summary = res.summary()
    assert 0 < summary["diverged"] < 4  # some runs diverge with these rates, some do not
    io.save(tmp_path / "a", agent, algo="adhdp", plant="cartpole", plant_options={}, seed=0,
            noise=Noise(), summary=summary)
    _, _, meta = io.load(tmp_path / "a")
    assert meta["diverged_runs"] == [i for i in range(4) if res.diverged[i]]


def _reseal(folder, meta_text):
    """A save whose agent.json is ``meta_text`` with a manifest that matches it."""
    weights = (folder / "weights.pt").read_bytes()
    target = folder.parent / (folder.name + "-bad")
    return saves.write(target, {"agent.json": lambda p: p.write_text(meta_text),
                                "weights.pt": lambda p: p.write_bytes(weights)},
                       config={}, seed=0)


@pytest.mark.parametrize("damage, file, word", [
    (lambda d: (d / "weights.pt").write_bytes((d / "weights.pt").read_bytes()[:100]),
     "weights.pt", "truncated"),
    (lambda d: (d / "weights.pt").write_bytes(b""), "weights.pt", "truncated"),
    (lambda d: (d / "weights.pt").unlink(), "weights.pt", "missing"),
    (lambda d: (d / "extra.pt").write_bytes(b"x"), "extra.pt", "not in its manifest"),
    (lambda d: (d / "manifest.json").unlink(), "manifest.json", "no manifest"),
    (lambda d: (d / "agent.json").write_text("[1, 2]"), "agent.json", "truncated"),
    (lambda d: _reseal(d, "[1, 2]"), "agent.json", "holds a list"),
    (lambda d: _reseal(d, '{"family": "hdp", "algo": "adhdp"}'), "agent.json", "lacks"),
    (lambda d: _reseal(d, '{"family": "planets", "config": {}}'), "agent.json", "'planets'"),
])
def test_a_damaged_save_is_refused_naming_the_file(tmp_path, damage, file, word):
    folder = _save(tmp_path / "a", _agent(0), 0)
    resealed = damage(folder)
    folder = resealed if isinstance(resealed, Path) else folder
    for read in (io.family, io.load):
        with pytest.raises(SaveError, match=word) as err:
            read(folder)
        assert file in str(err.value)


def test_weights_that_match_their_manifest_but_not_torch_are_refused(tmp_path):
    folder = _save(tmp_path / "a", _agent(0), 0)
    meta = (folder / "agent.json").read_text()
    bad = saves.write(tmp_path / "b", {"agent.json": lambda p: p.write_text(meta),
                                       "weights.pt": lambda p: p.write_bytes(b"\0" * 64)},
                      config={}, seed=0)
    with pytest.raises(SaveError, match="weights.pt could not be read as torch weights"):
        io.load(bad)
    other = _agent(0, runs=3)  # real torch weights, but of a 3-run agent
    wrong = saves.write(tmp_path / "c", {"agent.json": lambda p: p.write_text(meta),
                                         "weights.pt": lambda p: torch.save(other.state_dict(),
                                                                            p)},
                        config={}, seed=0)
    with pytest.raises(SaveError, match="weights.pt does not fit"):
        io.load(wrong)


def _kill_at(point: str, nth: int):
    """A profiler hook that SIGKILLs this process at the ``nth`` call of ``point``."""
    calls = {"n": 0}

    def hook(frame, event, arg):
        hit = ((point == "torch.save" and event == "call"
                and frame.f_code is torch.serialization.save.__code__)
               or (point == "os.replace" and event == "c_call" and arg is os.replace))
        if hit:
            calls["n"] += 1
            if calls["n"] == nth:
                os.kill(os.getpid(), signal.SIGKILL)
    return hook


@pytest.mark.skipif(not hasattr(os, "fork"), reason="the interruption forks a process (POSIX)")
@pytest.mark.parametrize("point, nth", [
    ("torch.save", 1),  # agent.json written, weights not yet
    ("os.replace", 1),  # every file written, not yet renamed into place
    ("os.replace", 2),  # the old save renamed aside, the new one not yet in
])
def test_a_save_killed_between_its_writes_leaves_no_mixture(tmp_path, point, nth):
    old, new = _agent(0), _agent(1)
    folder = _save(tmp_path / "a", old, 0)
    pid = os.fork()
    if pid == 0:  # the child: overwrite the save, killed for real part way through
        try:
            sys.setprofile(_kill_at(point, nth))
            _save(folder, new, 1, overwrite=True)
        finally:
            os._exit(0)
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
    try:
        agent, _, meta = io.load(folder)
    except FileNotFoundError as exc:
        assert point == "os.replace" and nth == 2  # the only window without a save in place
        assert "an interrupted overwrite left the previous save in" in str(exc)
        aside = next(tmp_path.glob(".a.old-*/a"))
        aside.rename(folder)  # as the message says: move it back
        agent, _, meta = io.load(folder)
        assert meta["seed"] == 0 and _same_weights(agent, old)
        return
    expected = {0: old, 1: new}[meta["seed"]]  # whichever agent.json says, its own weights
    assert _same_weights(agent, expected)
    assert meta["seed"] == 0  # killed before the rename: the old save is still whole


def test_a_value_gradient_save_keeps_its_divergence_and_refuses_damage(tmp_path):
    from toolbox.vgl import io as vgl_io
    from toolbox.vgl import make_agent as make_vgl
    from toolbox.vgl import tasks as vgl_tasks
    from toolbox.vgl.common import train

    agent = make_vgl("vgl", vgl_tasks.make("lq"), runs=4, seed=0, net="linear", lr_critic=1.0,
                     lr_actor=1.0)
    train(agent, 3, seed=0)
    diverged = [i for i in range(4) if agent.diverged_at[i] >= 0]
    assert 0 < len(diverged) < 4  # with these rates some runs diverge, some do not
    folder = vgl_io.save(tmp_path / "v", agent, algo="vgl", plant="lq", rho=None, seed=0,
                         summary={})
    again, meta = vgl_io.load(folder)
    assert meta["diverged_runs"] == diverged
    assert torch.equal(again.diverged_at, agent.diverged_at)
    assert io.family(folder) == "vgl"
    with pytest.raises(SaveError, match="names the family 'vgl'; allowed here: hdp"):
        io.load(folder)  # the HDP loader refuses another family's save by name
    with pytest.raises(SaveError, match="overwrite"):
        vgl_io.save(folder, agent, algo="vgl", plant="lq", rho=None, seed=0, summary={})
    (folder / "weights.pt").write_bytes(b"")
    with pytest.raises(SaveError, match="weights.pt is 0 bytes"):
        vgl_io.load(folder)
