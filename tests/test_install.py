"""Installs: one top-level name, read-only locations, the example plugin.

These tests build and install the package (pip, no network: ``--no-deps``
and no build isolation), so they take some seconds each.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# jit.load(): compiled kernels from the first call (a study this small would otherwise
# run them as Python and never need a cache)
RUN_BROADCAST = textwrap.dedent("""
    import desim
    from desim import jit
    jit.load()
    sc = desim.load({"scenario": {"kind": "broadcast", "duration": 1.0},
                     "network": {"comm_range": 150.0},
                     "uavs": [{"id": 1, "pos": [0, 0]}, {"id": 2, "pos": [100, 0]}],
                     "broadcasts": [{"t": 0.2, "uav": 1, "go_ahead_after": 1.0}]})
    run = sc.run(seed=1)
    print(int((run.trace.kind == "recv").sum()))
""")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A non-editable install of the package into a folder of its own (``--target``)."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--no-build-isolation", "--target", str(target), str(ROOT)],
                   check=True, capture_output=True, cwd=tmp_path_factory.mktemp("cwd"))
    return target


def _python(code: str, env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, text=True,
                          capture_output=True, timeout=300)


def test_a_non_editable_install_has_one_top_level_name(installed, tmp_path):
    names = sorted(p.name for p in installed.iterdir()
                   if not p.name.endswith((".dist-info", ".egg-info")) and p.name != "bin")
    assert names == ["desim"]
    assert (installed / "desim" / "py.typed").is_file()
    assert (installed / "desim" / "scenarios" / "files" / "table-2.1.toml").is_file()
    env = {**os.environ, "PYTHONPATH": str(installed)}
    out = _python("import agents", env, tmp_path)
    assert out.returncode != 0 and "No module named 'agents'" in out.stderr
    out = _python("import desim.agents.avoidance, desim.network.radio, desim.scenarios; "
                  "print(desim.agents.avoidance.__file__)", env, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(str(installed / "desim" / "agents"))


def test_a_read_only_install_and_home_still_run(installed, tmp_path):
    """Neither __pycache__ nor ~/.cache is writable: the kernels cache in a temporary
    folder, and when that is blocked too they compile in memory."""
    tree = tmp_path / "site"
    shutil.copytree(installed, tree)
    for d in [p for p in tree.rglob("*") if p.is_dir() and p.name != "__pycache__"]:
        cache = d / "__pycache__"
        if cache.is_dir():
            shutil.rmtree(cache)
        if any(d.glob("*.py")):
            cache.write_text("")  # a file where __pycache__ would go: not writable, even as root
    home = tmp_path / "home"
    home.write_text("")  # a file where the home folder would be
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(tree), HOME=str(home), XDG_CACHE_HOME=str(home),
               TMPDIR=str(tmp), PYTHONDONTWRITEBYTECODE="1")
    out = _python(RUN_BROADCAST, env, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1"]
    assert any((tmp / f"desim-numba-{os.getuid()}").iterdir())  # cached there
    shutil.rmtree(tmp / f"desim-numba-{os.getuid()}")
    (tmp / f"desim-numba-{os.getuid()}").write_text("")  # and now nowhere at all
    out = _python(RUN_BROADCAST, env, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1"]


def test_a_checkout_imports_its_own_subpackages():
    """``python -m pytest`` from a checkout: ``desim.agents``, ``desim.network`` and
    ``desim.scenarios`` come from the tree ``desim`` comes from, also when another tree
    of the package is installed editable in the same environment (its finder maps the
    three names to that other tree; desim._source appends its own finder after it)."""
    import desim.agents
    import desim.network
    import desim.scenarios

    root = Path(desim.__file__).resolve().parent.parent
    for sub in (desim.agents, desim.network, desim.scenarios):
        assert Path(sub.__file__).resolve().is_relative_to(root), (sub.__name__, sub.__file__)
