"""``toolbox`` command line: one sub-command per task, every failure one line on stderr.

Each area of the toolbox registers its own sub-commands through a ``register(subparsers)``
function in its ``cli`` module; this file wires them together and holds the one exception
boundary (:func:`main`):

- bad input (``ValueError``, ``TypeError``, a missing or unwritable path, an argparse error):
  ``toolbox CMD: error: ...``, exit 2;
- a failed run (any other exception, or results that could not be written after the summary
  was printed): ``toolbox CMD: failed: ...``, exit 1 (``TOOLBOX_DEBUG=1`` shows the traceback);
- Ctrl-C: ``toolbox CMD: interrupted...``, exit 130; a closed pipe on stdout: quiet, exit 141.

Output paths (``--save``, ``--out``, ``--plot``) are checked before any work starts.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import Any

from toolbox.base import NotWritten, check_output_file, check_output_folder, emit_json

__all__ = ["build_parser", "emit_json", "main"]

_AREAS = ("toolbox.mor.cli", "toolbox.sim.cli", "toolbox.experiments.lqr_cli",
          "toolbox.train_cli", "toolbox.adp.cli", "toolbox.planning.cli", "toolbox.demo")

#: Which area registers each command, so that a command imports only its own area
#: (torch and MuJoCo are slow to import); ``--help`` loads them all.
_COMMANDS = {"reduce": "toolbox.mor.cli", "compare": "toolbox.mor.cli",
             "linearize": "toolbox.sim.cli", "simulate": "toolbox.sim.cli",
             "lqr-check": "toolbox.experiments.lqr_cli",
             "train": "toolbox.train_cli", "evaluate": "toolbox.train_cli",
             "sweep": "toolbox.adp.cli", "plan": "toolbox.planning.cli", "demo": "toolbox.demo"}

#: exceptions that mean the input was wrong (exit 2); any other is a failed run (exit 1)
_BAD_INPUT = (ValueError, TypeError, FileNotFoundError, FileExistsError, NotADirectoryError,
              IsADirectoryError, PermissionError)


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show ``(default: X)`` after an option's help unless the help already says its default."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if ("default" in text.lower() or not action.option_strings or action.required
                or any(action.default is v for v in (None, False, argparse.SUPPRESS))):
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # one line, exit 2, no usage dump
        sys.stderr.write(f"{self.prog}: error: {_one_line(message)} (see {self.prog} --help)\n")
        raise SystemExit(2)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """Return the top-level parser: with ``command``, only the area that provides it.

    Every sub-command that writes a ``--plot`` file also gets ``--overwrite``.

    Examples
    --------
    >>> build_parser("reduce").parse_args(["reduce", "g8", "--order", "2"]).overwrite
    False
    """
    parser = _Parser(prog="toolbox", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    areas = (_COMMANDS[command],) if command in _COMMANDS else _AREAS
    for area in areas:
        importlib.import_module(area).register(sub)
    for cmd in sub.choices.values():
        dests = {a.dest for a in cmd._actions}
        if "plot" in dests and "overwrite" not in dests:
            cmd.add_argument("--overwrite", action="store_true",
                             help="replace an existing --plot file")
    return parser


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _figure_formats() -> tuple[str, ...]:
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(sorted(FigureCanvasBase.get_supported_filetypes()))


def check_paths(args: argparse.Namespace) -> None:
    """Refuse the output paths of ``args`` before any work starts.

    ``--save DIR`` (:func:`toolbox.saves.check_target`): not a file, not a folder of other
    files, not an existing save without ``--overwrite``, under a writable folder. ``--out DIR``:
    not a file, writable. ``--plot FILE``: a figure format's extension, not existing without
    ``--overwrite``, in an existing writable folder.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> check_paths(argparse.Namespace(plot=os.path.join(d, "step")))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: --plot .../step has no file extension; allowed: ..., .pdf, ..., .png, ...
    """
    overwrite = bool(getattr(args, "overwrite", False))
    if getattr(args, "save", None):
        from toolbox.saves import SaveError, check_target

        try:
            check_target(args.save, overwrite=overwrite)
        except SaveError as exc:  # name the option as well as the path
            raise SaveError(f"--save {exc}") from None
        check_output_folder(args.save, "--save")
    if getattr(args, "out", None):
        check_output_folder(args.out, "--out")
    if getattr(args, "plot", None):
        check_output_file(args.plot, "--plot", overwrite=overwrite, suffixes=_figure_formats())


def _quiet_stdout() -> None:
    """After a closed pipe: point stdout at devnull so the exit flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a file descriptor (e.g. captured in tests)
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0, 1, 2, 130 or 141).

    Examples
    --------
    >>> main(["reduce", "nosuchmodel", "--order", "2"])
    2
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    name = f"toolbox {argv[0]}" if argv and argv[0] in _COMMANDS else "toolbox"
    debug = os.environ.get("TOOLBOX_DEBUG", "") not in ("", "0")
    try:
        try:
            args = build_parser(argv[0] if argv else None).parse_args(argv)
        except SystemExit as stop:  # --help (0) or a parse error, already one line (2)
            sys.stdout.flush()
            return stop.code if isinstance(stop.code, int) else 2
        check_paths(args)
        status = int(args.func(args) or 0)
        sys.stdout.flush()
        return status
    except BrokenPipeError:
        _quiet_stdout()
        return 141
    except KeyboardInterrupt as exc:
        why = _one_line(exc)
        sys.stderr.write(f"{name}: interrupted{': ' + why if why else ''}\n")
        return 130
    except _BAD_INPUT as exc:
        if debug:
            raise
        sys.stderr.write(f"{name}: error: {_one_line(exc)}\n")
        return 2
    except Exception as exc:  # the boundary: any other failure is one line, exit 1
        if debug:
            raise
        what = "" if isinstance(exc, NotWritten) else f"{type(exc).__name__}: "
        sys.stderr.write(f"{name}: failed: {what}{_one_line(exc)} (run with TOOLBOX_DEBUG=1 for "
                         "the traceback)\n")
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
