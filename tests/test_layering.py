"""The layering rules of DESIGN.md, checked on the import statements of the package's source.

Every module of the installed package (``toolbox/`` plus ``models/`` and ``mjcf/``, installed as
``toolbox.models`` and ``toolbox.mjcf``) is parsed with :mod:`ast`; every ``import`` and
``from ... import`` counts, at module level or inside a function (a lazy import is still an edge).
A ``from package import name`` counts as an edge to ``package.name`` when that is a module, and to
``package`` otherwise. The rules:

* no import cycles among the package's modules;
* a CLI module (``cli.py``, ``*_cli.py``) is imported only by CLI modules, and a family's CLI
  only by its own family or the top-level command line;
* no library module (models, nets, mor, sim, adp, vgl, mazes, planning) imports
  ``toolbox.experiments`` or a CLI module;
* no file cites the shared reference page outside the repository: the code cites ``docs/``;
* ``TOOLBOX_FAST`` is read only by :mod:`toolbox.base`.
"""

from __future__ import annotations

import ast
import functools
import os
import re
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parents[1]
#: source folder -> the package name it is installed as (pyproject.toml's package-dir)
PACKAGE_DIRS = {"toolbox": "toolbox", "models": "toolbox.models", "mjcf": "toolbox.mjcf"}
LIBRARY = ("models", "nets", "mor", "sim", "adp", "vgl", "mazes", "planning")


def _modules() -> dict[str, Path]:
    """Dotted module name -> source file, for every ``.py`` file of the package."""
    out = {}
    for folder, package in PACKAGE_DIRS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([package, *parts])] = path
    return out


MODULES = _modules()


def _resolve(module: str, level: int, here: str, is_package: bool) -> str:
    """The absolute name of ``from <level dots><module> import ...`` written in module ``here``."""
    if level == 0:
        return module
    base = here.split(".") if is_package else here.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


@functools.cache
def _tree(source: str) -> ast.Module:
    return ast.parse(source)


@functools.cache
def _nodes(source: str) -> tuple[list[ast.Import | ast.ImportFrom], set[str]]:
    """The import statements of ``source`` (any scope) and its string constants, in one walk."""
    imports, strings = [], set()
    for node in ast.walk(_tree(source)):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            imports.append(node)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            strings.add(node.value)
    return imports, strings


def _imports(name: str, source: str, is_package: bool = False) -> set[str]:
    """The package's modules that module ``name`` (source text ``source``) imports.

    Any scope counts (a lazy import inside a function is an edge), and so does a dynamic import:
    in a module that calls ``importlib.import_module``, every string constant that names one of
    the package's modules.
    """
    imports, strings = _nodes(source)
    targets = [s for s in strings if s in MODULES] if "import_module(" in source else []
    for node in imports:
        if isinstance(node, ast.Import):
            targets += [alias.name for alias in node.names]
        else:
            base = _resolve(node.module or "", node.level, name, is_package)
            targets += [f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base
                        for alias in node.names]
    found = set()
    for target in targets:
        # ``import a.b.c`` binds ``a`` but loads ``a.b.c``: the edge goes to the deepest module
        while target and target not in MODULES:
            target = target.rpartition(".")[0]
        if target and target != name:
            found.add(target)
    return found


@functools.cache
def import_graph() -> nx.DiGraph:
    """The directed graph module -> imported module over :data:`MODULES`.

    Examples
    --------
    >>> "toolbox.mor.hcpe" in import_graph()
    True
    """
    graph = nx.DiGraph()
    graph.add_nodes_from(MODULES)
    for name, path in MODULES.items():
        targets = _imports(name, path.read_text(), path.name == "__init__.py")
        graph.add_edges_from((name, target) for target in targets)
    return graph


def _is_cli(name: str) -> bool:
    leaf = name.rpartition(".")[2]
    return leaf == "cli" or leaf.endswith("_cli")


def _edges(pred) -> list[str]:
    return sorted(f"{a} -> {b}" for a, b in import_graph().edges if pred(a, b))


def test_the_parser_sees_lazy_relative_and_dynamic_imports():
    """Edges of a hand-written module, known by reading it."""
    source = (
        "import importlib\n"
        "import numpy as np\n"
        "from . import tasks\n"
        "from .common import Agent\n"
        "from ..nets import mlp, registry\n"
        "import toolbox.mor.hcpe\n"
        "AREAS = ('toolbox.sim.cli', 'not.a.module')\n"
        "def lazy():\n"
        "    from toolbox.models import diffdrive\n"
        "    return importlib.import_module(AREAS[0])\n"
    )
    assert _imports("toolbox.vgl.nsvgl", source) == {
        "toolbox.vgl.tasks", "toolbox.vgl.common", "toolbox.nets.mlp", "toolbox.nets.registry",
        "toolbox.mor.hcpe", "toolbox.sim.cli", "toolbox.models.diffdrive"}
    assert _imports("toolbox.vgl", "from . import tasks\n", is_package=True) == {"toolbox.vgl.tasks"}


def test_no_import_cycles():
    cycles = [c for c in nx.strongly_connected_components(import_graph()) if len(c) > 1]
    assert cycles == [], f"import cycles: {[sorted(c) for c in cycles]}"


def test_only_cli_modules_import_cli_modules():
    bad = _edges(lambda a, b: _is_cli(b) and not _is_cli(a) and a != "toolbox.__main__")
    assert bad == [], f"non-CLI modules importing a CLI module: {bad}"


def test_no_family_imports_another_familys_cli():
    """Only the top-level command line (``toolbox.cli``, ``toolbox.train_cli``) gathers the
    families' CLI modules; ``toolbox.vgl`` may not borrow from ``toolbox.adp.cli``, say."""

    def family(name: str) -> str | None:
        parts = name.split(".")
        return parts[1] if len(parts) > 2 else None

    bad = _edges(lambda a, b: _is_cli(b) and family(b) is not None
                 and family(a) is not None and family(a) != family(b))
    assert bad == [], f"modules importing another family's CLI: {bad}"


def test_library_modules_import_neither_experiments_nor_cli():
    library = tuple(f"toolbox.{family}" for family in LIBRARY)

    def upwards(a: str, b: str) -> bool:
        in_library = any(a == p or a.startswith(p + ".") for p in library) and not _is_cli(a)
        return in_library and (b == "toolbox.experiments" or b.startswith("toolbox.experiments.")
                               or _is_cli(b) or b == "toolbox.cli")

    bad = _edges(upwards)
    assert bad == [], f"library modules importing upwards: {bad}"


@functools.cache
def _repository_files() -> tuple[Path, ...]:
    """The repository's ``.py``, ``.md`` and ``.ipynb`` files (no virtual environment, no build)."""
    skip = {".venv", ".git", "build", "toolbox.egg-info", ".ipynb_checkpoints", "__pycache__",
            "figures", ".pytest_cache", ".ruff_cache"}
    found = []
    for folder, subfolders, files in os.walk(ROOT):
        subfolders[:] = [d for d in subfolders if d not in skip]
        found += [Path(folder) / f for f in files if f.endswith((".py", ".md", ".ipynb"))]
    return tuple(found)


def test_no_file_cites_reference_md():
    name = "REFERENCE" + ".md"  # spelt in two parts so that this file does not cite it either
    pattern = re.compile(re.escape(name))
    bad = [str(p.relative_to(ROOT)) for p in _repository_files()
           if pattern.search(p.read_text(errors="replace"))]
    assert bad == [], f"files citing {name} (cite docs/ instead): {bad}"


def test_toolbox_fast_is_read_only_by_the_budget():
    """The package names the variable only in :mod:`toolbox.base`; scripts and notebooks ask
    :func:`toolbox.base.budget` (setting the variable, as the tests do, is not reading it)."""
    named = sorted(name for name, path in MODULES.items()
                   if "TOOLBOX_FAST" in _nodes(path.read_text())[1])
    assert named == ["toolbox.base"]
    read = re.compile(r"""(environ(\.get)?|getenv)\s*[(\[]\s*\\?['"]TOOLBOX_FAST""")
    readers = [str(p.relative_to(ROOT)) for p in _repository_files()
               if read.search(p.read_text(errors="replace"))]
    assert readers == [], f"files reading TOOLBOX_FAST themselves: {readers}"


def test_one_dtype_defined_in_the_bottom_module():
    """``DTYPE`` is defined once, in :mod:`toolbox.base`; every other module imports it."""
    defining = sorted(name for name, path in MODULES.items()
                      for node in _tree(path.read_text()).body
                      if isinstance(node, (ast.Assign, ast.AnnAssign))
                      and "DTYPE" in {t.id for t in (node.targets if isinstance(node, ast.Assign)
                                                      else [node.target])
                                      if isinstance(t, ast.Name)})
    assert defining == []  # toolbox.base provides it through its module __getattr__
    base = (ROOT / "toolbox" / "base.py").read_text()
    assert 'if name == "DTYPE":' in base and "return torch.float64" in base
