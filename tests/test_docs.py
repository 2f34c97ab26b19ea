"""The API reference builds from the docstrings, without a warning; the docs cite
nothing outside the repository."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_the_api_reference_builds(tmp_path):
    pytest.importorskip("sphinx", reason="sphinx is in the test extras: pip install '.[test]'")
    pytest.importorskip("numpydoc", reason="numpydoc is in the test extras")
    src = tmp_path / "reference"
    shutil.copytree(ROOT / "docs" / "reference", src,
                    ignore=shutil.ignore_patterns("_build", "_generated"))
    out = subprocess.run([sys.executable, "-m", "sphinx", "-q", "-W", "--keep-going", "-b", "html",
                          str(src), str(tmp_path / "html")], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    page = (tmp_path / "html" / "_generated" / "desim.agents.avoidance.rca2d.html").read_text()
    assert "Eq. (2.8)" in page and "RCA2D" in page
    assert (tmp_path / "html" / "_generated" / "desim.world.html").is_file()


def test_the_docs_cite_only_the_repository():
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = path.read_text()
        assert not re.search(r"DESIGN\.md|STYLE\.md|\.\./shared", text), path.name
