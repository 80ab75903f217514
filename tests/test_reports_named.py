"""Every report under ``reports/`` names, within its first lines, the command that writes it,
and that command's script or module is in the repository.

A command is an inline code span or a line of a fenced block that starts with ``python``,
``toolbox`` or ``make`` (optionally after ``nice``, environment assignments such as
``OMP_NUM_THREADS=1`` and a ``.venv/bin/`` prefix). It resolves when its script file exists,
its ``-m`` module (or the modules a ``-c`` snippet imports) can be found, its ``toolbox``
sub-command is registered, or its ``make`` target is in the Makefile.

``reports/planning_mazes.part.md`` is a fragment (section 1 of ``reports/planning.md``, which
``toolbox.experiments.planning`` prepends); it names ``toolbox.experiments.mazes``, which writes
it, so it is held to the same rule as the whole reports.

``reports/adp_cartpole.md`` is left out (:data:`HAND_KEPT`): it is the HDP family's hand-written
account of the cart-pole work (what was wrong, what was changed), and its numbers live in the
generated tables it links to (``reports/adp_cartpole_table.md`` and the others), which are checked.
"""

from __future__ import annotations

import ast
import importlib.util
import re
import shlex
from pathlib import Path

import pytest

from toolbox import cli

ROOT = Path(__file__).resolve().parents[1]
#: reports written by hand, with the reason in the module docstring
HAND_KEPT = {"adp_cartpole.md"}
REPORTS = sorted(p for p in (ROOT / "reports").glob("*.md") if p.name not in HAND_KEPT)
#: how many lines from the top the command must appear within
HEAD_LINES = 10

_ASSIGN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=\S*$")


def _spans(head: str) -> list[str]:
    """Inline code spans and the lines of fenced blocks in ``head``."""
    spans: list[str] = []
    fenced = False
    for line in head.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            spans.append(line.split(" #")[0].strip())
        else:
            spans += re.findall(r"`([^`]+)`", line)
    return spans


def _words(span: str) -> list[str]:
    """The command's words after ``nice``, assignments and a ``.venv/bin/`` prefix."""
    try:
        words = shlex.split(span)
    except ValueError:
        return []
    while words and (words[0] == "nice" or _ASSIGN.match(words[0])):
        words = words[1:]
    if words:
        words[0] = words[0].removeprefix(".venv/bin/")
    return words


def _module_found(name: str) -> bool:
    try:
        spec = importlib.util.find_spec(name)
    except ModuleNotFoundError:
        return False
    if spec is None or spec.origin is None:
        return False
    origin = Path(spec.origin).resolve()
    return origin.is_relative_to(ROOT) and not origin.is_relative_to(ROOT / ".venv")


def _snippet_modules(code: str) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.append(node.module)
        elif isinstance(node, ast.Import):
            names += [a.name for a in node.names]
    return names


def resolves(words: list[str]) -> bool:
    """Whether the command ``words`` (from :func:`_words`) names something in the repository."""
    if not words:
        return False
    head, rest = words[0], words[1:]
    if re.fullmatch(r"python(3(\.\d+)?)?", head):
        if rest[:1] == ["-m"] and len(rest) > 1:
            return _module_found(rest[1])
        if rest[:1] == ["-c"] and len(rest) > 1:
            mods = [m for m in _snippet_modules(rest[1]) if m.split(".")[0] == "toolbox"]
            return bool(mods) and all(_module_found(m) for m in mods)
        return bool(rest) and rest[0].endswith(".py") and (ROOT / rest[0]).is_file()
    if head == "toolbox":
        return bool(rest) and rest[0] in cli._COMMANDS and _module_found(cli._COMMANDS[rest[0]])
    if head == "make":
        targets = re.findall(r"^([A-Za-z0-9_-]+):", (ROOT / "Makefile").read_text(), re.MULTILINE)
        return bool(rest) and rest[0] in targets
    return False


def named_commands(path: Path) -> list[list[str]]:
    """The commands named in the first :data:`HEAD_LINES` lines of the report ``path``."""
    head = "\n".join(path.read_text().splitlines()[:HEAD_LINES])
    words = [_words(s) for s in _spans(head)]
    return [w for w in words if w and re.fullmatch(r"python(3(\.\d+)?)?|toolbox|make", w[0])]


def test_the_reports_are_found():
    assert len(REPORTS) > 10


@pytest.mark.parametrize("path", REPORTS, ids=[p.name for p in REPORTS])
def test_report_names_its_command(path):
    commands = named_commands(path)
    assert commands, f"{path.name}: no command in its first {HEAD_LINES} lines"
    assert any(resolves(c) for c in commands), \
        f"{path.name}: none of {[' '.join(c) for c in commands]} resolves in the repository"


@pytest.mark.parametrize("words, ok", [
    (["python", "benchmarks/mor_suite.py"], True),
    (["python", "benchmarks/mor_quality.py"], False),
    (["python", "-m", "toolbox.experiments.planning"], True),
    (["python", "-m", "toolbox.experiments.no_such_module"], False),
    (["python", "-m", "numpy"], False),
    (["python", "-c", "from toolbox.experiments import reduced_plants"], True),
    (["toolbox", "demo"], True), (["toolbox", "no-such-command"], False),
    (["make", "demo"], True), (["make", "no-such-target"], False)])
def test_resolves_tells_real_from_missing(words, ok):
    assert resolves(words) is ok


def test_words_strip_prefixes():
    assert _words("nice OMP_NUM_THREADS=1 .venv/bin/python benchmarks/x.py --n 3") == \
        ["python", "benchmarks/x.py", "--n", "3"]


def test_a_command_below_the_first_lines_or_in_prose_is_not_counted(tmp_path):
    late = tmp_path / "late.md"
    late.write_text("# Title\n" + "text\n" * HEAD_LINES + "`python benchmarks/mor_suite.py`\n")
    prose = tmp_path / "prose.md"
    prose.write_text("# Title\n\nWritten by python benchmarks/mor_suite.py, `reports/x.md`.\n")
    assert named_commands(late) == [] and named_commands(prose) == []
    fenced = tmp_path / "fenced.md"
    fenced.write_text("# Title\n\n```bash\nnice .venv/bin/toolbox demo   # tables\n```\n")
    assert named_commands(fenced) == [["toolbox", "demo"]]
