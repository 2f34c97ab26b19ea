"""Every example in a docstring, and in the docs, runs and gives what it shows.

Each module of the package whose source holds an example (``>>>``) is one
test, imported by its installed name; the Markdown files under ``docs/`` with
examples are one test each.
"""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

from tests.test_layers import MODULES

ROOT = Path(__file__).resolve().parent.parent
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE

WITH_EXAMPLES = sorted(m for m, p in MODULES.items() if ">>> " in p.read_text())
DOCS = sorted(p for p in (ROOT / "docs").glob("*.md") if "\n>>> " in p.read_text())


def test_the_examples_are_found():
    assert len(WITH_EXAMPLES) >= 20
    assert ROOT / "docs" / "API.md" in DOCS


@pytest.mark.parametrize("name", WITH_EXAMPLES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=FLAGS)
    assert result.attempted > 0
    assert result.failed == 0


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_doc_examples(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    result = doctest.testfile(str(path), module_relative=False, optionflags=FLAGS,
                              globs={"ROOT": ROOT})
    assert result.attempted > 0
    assert result.failed == 0
