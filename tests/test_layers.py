"""The layers of docs/LAYERS.md are the imports of the code: one way, no cycles.

Every ``import`` and ``from ... import`` of every module is read from its
source (also those inside functions and ``TYPE_CHECKING`` blocks), each module
is put in its layer by its path, and the imports between layers must run
downwards only. The package list of ``pyproject.toml`` must name every folder
that installs.
"""

from __future__ import annotations

import ast
import importlib
import tomllib
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Folder of the repository -> the package it installs as.
FOLDERS = {"desim": "desim", "agents": "desim.agents", "network": "desim.network",
           "scenarios": "desim.scenarios"}

#: Subpackages of desim/ that are the application (above the scenarios).
APPLICATION = ("cli", "analysis", "sweeps", "plots", "viewer")

#: Layer -> rank; a module may import only modules of its own rank or below.
RANK = {"kernel": 0, "agents": 1, "network": 1, "scenarios": 2, "application": 3, "facade": 4}


def _modules() -> dict[str, Path]:
    """Dotted module name -> source file, for every module that installs."""
    out = {}
    for folder, package in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            if folder == "desim" and parts and parts[0] in ("agents", "network", "scenarios"):
                continue  # never inside desim/ itself
            out[".".join([package, *parts])] = path
    return out


MODULES = _modules()


def layer(module: str) -> str:
    """The layer of an installed module name."""
    parts = module.split(".")
    if module in ("desim", "desim.__main__"):
        return "facade"
    if parts[1] in ("agents", "network", "scenarios"):
        return parts[1]
    if parts[1] in APPLICATION:
        return "application"
    return "kernel"


def node(module: str) -> str:
    """The package-level node of a module: the kernel, or desim's subpackage."""
    parts = module.split(".")
    if layer(module) in ("kernel", "facade"):
        return layer(module)
    return ".".join(parts[:2])


def _imports(module: str, path: Path, *, top_level_only: bool = False) -> set[str]:
    """Installed modules ``module`` imports (resolved to the longest module name)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    for n in nodes:
        if isinstance(n, ast.Import):
            names = [a.name for a in n.names]
        elif isinstance(n, ast.ImportFrom):
            base = n.module or ""
            if n.level:  # relative import
                pkg = module if path.name == "__init__.py" else module.rpartition(".")[0]
                for _ in range(n.level - 1):
                    pkg = pkg.rpartition(".")[0]
                base = f"{pkg}.{base}" if base else pkg
            names = [f"{base}.{a.name}" for a in n.names] + [base]
        else:
            continue
        for name in names:
            while name and name not in MODULES:
                name = name.rpartition(".")[0]
            if name.startswith("desim") and name != module:
                found.add(name)
    return found


def test_every_installed_folder_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    packages = {m for m, p in MODULES.items() if p.name == "__init__.py"}
    data = {"desim.scenarios." + ".".join(d.relative_to(ROOT / "scenarios").parts)
            for d in [ROOT / "scenarios" / "files", *(ROOT / "scenarios" / "files").rglob("*")]
            if d.is_dir()}
    assert listed == packages | data


def test_no_folder_is_left_without_an_init():
    for folder in FOLDERS:
        for d in (ROOT / folder).rglob("*"):
            if d.is_dir() and d.name != "__pycache__" and any(d.glob("*.py")):
                assert (d / "__init__.py").is_file(), d


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_run_down_the_layers(module):
    mine = layer(module)
    for imported in _imports(module, MODULES[module]):
        theirs = layer(imported)
        assert RANK[theirs] <= RANK[mine], f"{module} ({mine}) imports {imported} ({theirs})"
        if mine == "network":
            assert theirs != "agents", f"{module} (network) imports {imported} (agents)"


def test_no_package_level_cycle():
    g = nx.DiGraph()
    for module, path in MODULES.items():
        for imported in _imports(module, path):
            a, b = node(module), node(imported)
            if a != b:
                g.add_edge(a, b)
    assert nx.is_directed_acyclic_graph(g), list(nx.simple_cycles(g))


def test_no_module_level_import_cycle():
    """What a module imports when it is imported (its top-level imports) has no cycle."""
    g = nx.DiGraph()
    for module, path in MODULES.items():
        g.add_node(module)
        for imported in _imports(module, path, top_level_only=True):
            parent = module.rpartition(".")[0]
            if imported != parent:  # a package's own __init__ runs first by definition
                g.add_edge(module, imported)
    cycles = list(nx.simple_cycles(g))
    assert not cycles, cycles[:3]


def test_the_diagram_in_the_docs_names_every_layer():
    text = (ROOT / "docs" / "LAYERS.md").read_text()
    for sub in ("desim.agents", "desim.network", "desim.scenarios", *[f"desim.{a}" for a in
                                                                      APPLICATION[:4]]):
        assert sub in text


def test_the_subpackages_come_from_the_same_tree_as_desim():
    """A checkout run from its root imports its own agents/, network/ and scenarios/, even
    when another checkout of the project is the one installed (editable)."""
    import desim

    root = Path(desim.__file__).resolve().parents[1]
    for name in ("agents", "network", "scenarios"):
        mod = importlib.import_module(f"desim.{name}")
        assert Path(mod.__file__).resolve().parents[1] == root, name
