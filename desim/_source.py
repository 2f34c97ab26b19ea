"""Import ``desim.agents``, ``desim.network`` and ``desim.scenarios`` from a source tree.

Installed, the repository's top-level folders ``agents/``, ``network/`` and
``scenarios/`` sit beneath ``desim`` (``pyproject.toml`` maps them). Run from
a checkout that is not installed, or with the checkout's root first on
``sys.path`` (``python -m pytest`` puts it there, ahead of an installed copy),
``desim`` is the checkout's ``desim/`` folder and has no such subfolders. This
finder then maps exactly those three names to the sibling folders, so a source
tree imports as an installed package does. It is added only in that case, and
only for those names.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from pathlib import Path

#: Subpackage name -> the repository folder it comes from.
FOLDERS = ("agents", "network", "scenarios")


class _SourceTreeFinder(importlib.abc.MetaPathFinder):
    """Finds ``desim.<folder>`` for the folders of :data:`FOLDERS` in ``root``."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def find_spec(self, fullname: str, path: object = None, target: object = None):
        head, _, name = fullname.partition(".")
        if head != "desim" or name not in FOLDERS:
            return None
        init = self.root / name / "__init__.py"
        if not init.is_file():
            return None
        return importlib.util.spec_from_file_location(
            fullname, init, submodule_search_locations=[str(init.parent)]
        )

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _SourceTreeFinder) and other.root == self.root

    def __hash__(self) -> int:
        return hash(self.root)


def install(package_dir: Path) -> None:
    """Add the finder when ``package_dir`` (the ``desim`` folder) is a source tree's."""
    root = package_dir.parent
    if (package_dir / "agents").is_dir() or not (root / "pyproject.toml").is_file():
        return
    if not all((root / name / "__init__.py").is_file() for name in FOLDERS):
        return
    finder = _SourceTreeFinder(root)
    if finder not in sys.meta_path:
        # first: an editable install of another checkout maps these names to its own
        # folders, and its finder would otherwise answer before this one
        sys.meta_path.insert(0, finder)
