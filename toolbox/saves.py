"""Saved-agent folders written atomically, with a manifest of checksums that loading verifies.

A save is a folder of files plus ``manifest.json``: the format, the toolbox version, the config
and the seed of what was saved, and the size and SHA-256 of every other file. :func:`write`
fills a temporary folder beside the target and renames it into place, so a reader sees the old
save or the new one, never a mixture; an existing save is replaced only with ``overwrite=True``
(the old folder is renamed aside, the new one renamed in, the old one removed). :func:`verify`
refuses a folder whose files differ from its manifest (missing, extra, truncated, changed).

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> target = Path(tempfile.mkdtemp()) / "agent"
>>> _ = write(target, {"a.txt": lambda p: p.write_text("hello")}, config={}, seed=0)
>>> sorted(verify(target)["files"])
['a.txt']
>>> (target / "a.txt").write_text("hell")
4
>>> verify(target)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
toolbox.saves.SaveError: .../agent/a.txt is 4 bytes; its manifest.json says 5 (truncated ...
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

MANIFEST = "manifest.json"
FORMAT = 1

__all__ = ["MANIFEST", "SaveError", "build_agent", "check_target", "load_weights", "read_json",
           "read_meta", "verify", "write"]


class SaveError(ValueError):
    """A saved folder that cannot be written there, or cannot be trusted when read back."""


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _is_save(folder: Path) -> bool:
    return (folder / MANIFEST).is_file() or (folder / "agent.json").is_file()


def check_target(folder: str | os.PathLike, *, overwrite: bool = False) -> Path:
    """Refuse a target :func:`write` could not fill, before any work is done; return it.

    Allowed: a path that does not exist under a writable folder, an empty folder, or (with
    ``overwrite=True``) a folder that holds a save.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> check_target(d).is_dir()
    True
    >>> _ = write(d, {"x": lambda p: p.write_text("1")}, config={}, seed=0)
    >>> check_target(d)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    toolbox.saves.SaveError: ... holds a saved agent already; pass overwrite=True (--overwrite) ...
    """
    target = Path(folder)
    if target.exists() and not target.is_dir():
        raise SaveError(f"{target} is a file, not a folder; give a folder path to save into")
    if target.is_dir() and any(target.iterdir()):
        if not _is_save(target):
            raise SaveError(f"{target} holds files that are not a saved agent; give a new or "
                            "empty folder")
        if not overwrite:
            raise SaveError(f"{target} holds a saved agent already; pass overwrite=True "
                            "(--overwrite) to replace it, or give another folder")
    parent = target.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise SaveError(f"{target}: {parent} is a file, so no folder can be made under it")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise SaveError(f"{target}: {parent} is not writable; give a folder you can write to")
    return target


def write(folder: str | os.PathLike, files: Mapping[str, Callable[[Path], Any]], *,
          config: Any, seed: int, overwrite: bool = False,
          extra: Mapping[str, Any] | None = None) -> Path:
    """Write a save atomically: ``files[name](path)`` writes each file, then the manifest.

    Parameters
    ----------
    folder : the save's folder (see :func:`check_target` for what is allowed).
    files : file name -> a function that writes that file at the path it is given.
    config, seed : recorded in the manifest beside the toolbox version.
    overwrite : replace a save already in ``folder``.
    extra : further JSON-ready entries for the manifest.

    Returns
    -------
    Path
        ``folder``.

    Examples
    --------
    >>> import tempfile
    >>> d = write(tempfile.mkdtemp(), {"x": lambda p: p.write_text("1")}, config={"a": 1},
    ...           seed=3)
    >>> m = json.loads((d / MANIFEST).read_text())
    >>> m["seed"], m["config"], sorted(m["files"]["x"])
    (3, {'a': 1}, ['bytes', 'sha256'])
    """
    from toolbox import __version__

    target = check_target(folder, overwrite=overwrite)
    if MANIFEST in files:
        raise ValueError(f"files may not include {MANIFEST!r}: write() writes it")
    target.absolute().parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.absolute().parent))
    try:
        entries = {}
        for name, write_file in files.items():
            path = staging / name
            write_file(path)
            with open(path, "rb+") as f:
                os.fsync(f.fileno())
            entries[name] = {"bytes": path.stat().st_size, "sha256": _sha256(path)}
        manifest = {"format": FORMAT, "toolbox": __version__, "config": config, "seed": seed,
                    **(extra or {}), "files": entries}
        with open(staging / MANIFEST, "w") as f:
            f.write(json.dumps(manifest, indent=1, allow_nan=False))
            f.flush()
            os.fsync(f.fileno())
        _publish(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return target


def _publish(staging: Path, target: Path) -> None:
    if not target.exists() or not any(target.iterdir()):
        os.replace(staging, target)  # onto nothing or an empty folder: one atomic rename
    else:
        aside = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=staging.parent))
        os.replace(target, aside / target.name)
        os.replace(staging, target)
        shutil.rmtree(aside, ignore_errors=True)
    descriptor = os.open(target.absolute().parent, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def verify(folder: str | os.PathLike) -> dict[str, Any]:
    """Check ``folder`` against its manifest; return the manifest.

    Raises :class:`SaveError` naming the file when the manifest is missing or unreadable, or a
    file is missing, extra, of another size or another checksum.

    Examples
    --------
    >>> import tempfile
    >>> d = write(tempfile.mkdtemp(), {"x": lambda p: p.write_text("1")}, config={}, seed=0)
    >>> (d / "y").write_text("stray")
    5
    >>> verify(d)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    toolbox.saves.SaveError: .../y is not in its manifest.json: the folder was changed ...
    """
    folder = Path(folder)
    if not (folder / MANIFEST).is_file():
        if not folder.is_dir() or not any(folder.iterdir()):
            aside = sorted(folder.absolute().parent.glob(f".{folder.name}.old-*/{folder.name}"))
            hint = (f"; an interrupted overwrite left the previous save in {aside[0]}: move it "
                    "back" if aside else "")
            raise FileNotFoundError(f"{folder} holds no saved agent{hint}; write one with "
                                    "toolbox train --save")
        raise SaveError(f"{folder} has no {MANIFEST}: written by an older toolbox, or the save "
                        "was interrupted; save the agent again")
    manifest = read_json(folder / MANIFEST, what="a save's manifest")
    files = manifest.get("files")
    if not isinstance(files, dict) or manifest.get("format") != FORMAT:
        raise SaveError(f"{folder / MANIFEST} is not a manifest of format {FORMAT} (it needs "
                        "'format' and 'files'); save the agent again")
    on_disk = {p.name for p in folder.iterdir() if p.name != MANIFEST}
    stray = sorted(on_disk - set(files))
    if stray:
        raise SaveError(f"{folder / stray[0]} is not in its {MANIFEST}: the folder was changed "
                        "after saving; remove the file or save the agent again")
    for name, entry in files.items():
        path = folder / name
        if name not in on_disk:
            raise SaveError(f"{path} is missing (listed in {MANIFEST}); save the agent again")
        size = path.stat().st_size
        if size != entry.get("bytes"):
            raise SaveError(f"{path} is {size} bytes; its {MANIFEST} says {entry.get('bytes')} "
                            "(truncated or replaced); save the agent again")
        if _sha256(path) != entry.get("sha256"):
            raise SaveError(f"{path} does not match the checksum in its {MANIFEST} (changed "
                            "after saving); save the agent again")
    return manifest


def read_json(path: str | os.PathLike, *, what: str) -> dict[str, Any]:
    """Read the JSON object at ``path``; :class:`SaveError` (naming ``path``) if it is not one.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "agent.json"
    >>> _ = p.write_text("[1, 2]")
    >>> read_json(p, what="a saved agent's metadata")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    toolbox.saves.SaveError: ...agent.json holds a list, not a JSON object (a saved agent's ...
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist ({what}); save the agent again")
    try:
        value = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SaveError(f"{path} is not valid JSON ({what}): {exc}") from None
    if not isinstance(value, dict):
        raise SaveError(f"{path} holds a {type(value).__name__}, not a JSON object ({what})")
    return value


def read_meta(folder: str | os.PathLike, *, families: Collection[str],
              required: Sequence[str]) -> dict[str, Any]:
    """Verify ``folder`` (:func:`verify`) and return its ``agent.json``, checked.

    Parameters
    ----------
    folder : a saved agent.
    families : the ``"family"`` values accepted (absent counts as ``"hdp"``).
    required : keys ``agent.json`` must hold; ``"config"`` must be an object.

    Raises
    ------
    FileNotFoundError
        ``folder`` holds no save.
    SaveError
        The folder differs from its manifest, or ``agent.json`` is not an object, names another
        family or lacks a key.

    Examples
    --------
    >>> import tempfile
    >>> d = write(tempfile.mkdtemp(), {"agent.json": lambda p: p.write_text('{"family": "x"}')},
    ...           config={}, seed=0)
    >>> read_meta(d, families=("hdp", "vgl"), required=("config",))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    toolbox.saves.SaveError: .../agent.json names the family 'x'; allowed here: hdp, vgl
    """
    folder = Path(folder)
    verify(folder)
    path = folder / "agent.json"
    meta = read_json(path, what="a saved agent's metadata")
    family = meta.get("family", "hdp")
    if family not in families:
        raise SaveError(f"{path} names the family {family!r}; allowed here: "
                        f"{', '.join(families)}")
    missing = [key for key in required if key not in meta]
    if missing:
        raise SaveError(f"{path} lacks {missing[0]!r} (needed: {', '.join(required)}); save the "
                        "agent again")
    if "config" in required and not isinstance(meta["config"], dict):
        raise SaveError(f"{path}: 'config' is a {type(meta['config']).__name__}, not an object; "
                        "save the agent again")
    return meta


def load_weights(path: str | os.PathLike) -> Any:
    """``torch.load(path, weights_only=True)``, or :class:`SaveError` naming ``path``.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "weights.pt"
    >>> _ = p.write_bytes(b"")
    >>> load_weights(p)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    toolbox.saves.SaveError: .../weights.pt could not be read as torch weights (...); save ...
    """
    import pickle

    import torch

    try:
        return torch.load(path, weights_only=True)
    except (RuntimeError, EOFError, KeyError, ValueError, OSError, pickle.UnpicklingError) as exc:
        reason = " ".join(str(exc).split())[:200]
        raise SaveError(f"{path} could not be read as torch weights ({type(exc).__name__}: "
                        f"{reason}); save the agent again") from None


def build_agent(folder: str | os.PathLike, meta: Mapping[str, Any], make: Callable[[], Any],
                fill: Callable[[Any, Any], None]) -> Any:
    """Build the agent that ``agent.json`` describes and fill it from ``weights.pt``.

    ``make()`` builds the agent from ``meta``; ``fill(agent, weights)`` loads the saved weights
    into it. A failure of either is a :class:`SaveError` naming the file at fault.

    Examples
    --------
    >>> import tempfile
    >>> build_agent(tempfile.mkdtemp(), {"algo": "x", "runs": 1}, lambda: {}[0], None)
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    toolbox.saves.SaveError: .../agent.json does not describe an agent this toolbox can build: 0
    """
    folder = Path(folder)
    try:
        agent = make()
    except (TypeError, ValueError, KeyError) as exc:
        raise SaveError(f"{folder / 'agent.json'} does not describe an agent this toolbox can "
                        f"build: {exc}") from None
    weights = load_weights(folder / "weights.pt")
    try:
        fill(agent, weights)
    except (TypeError, ValueError, KeyError, IndexError, AttributeError) as exc:
        raise SaveError(f"{folder / 'weights.pt'} does not fit the agent of agent.json "
                        f"({meta['algo']}, {meta['runs']} runs): {exc}") from None
    return agent
