"""How the ``desim`` script ends its process: at once after a command that ran alone,
with its output flushed and its exit handlers run; by the normal teardown when a
thread, a child process or a plugin's code may still need it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from desim.cli import QUICK_EXIT
from tests.conftest import ROOT, SCENARIOS

FLOOD = str(SCENARIOS / "flood.toml")

#: A module-level object whose finaliser prints at the interpreter's teardown (on
#: the normal exit), and an exit handler that prints too (on both).
_MARKERS = """
import atexit, sys
class _Teardown:
    def __del__(self):
        sys.stdout.write("teardown ran\\n")
        sys.stdout.flush()
_keep = _Teardown()
atexit.register(print, "exit handler ran")
"""


def _python(code: str, cwd: Path, *extra_path: Path) -> subprocess.CompletedProcess[str]:
    path = os.pathsep.join(str(p) for p in (ROOT, *extra_path))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": path}, cwd=cwd, check=False)


def _entry(argv: list[str], before: str = "") -> str:
    """A script that runs ``desim argv`` through the console script's entry point."""
    return (_MARKERS + textwrap.dedent(before)
            + f"sys.argv = ['desim', *{argv!r}]\nfrom desim.cli import entry\nentry()\n")


def test_a_run_ends_at_once_with_its_output_and_folder_whole(tmp_path):
    """Piped output is block-buffered: without the flush before the process ends it
    would be lost. The run folder is complete; the exit handler ran and the teardown
    (the finaliser) did not."""
    out = tmp_path / "r"
    p = _python(_entry(["run", FLOOD, "--out", str(out)]), tmp_path)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[0].startswith("flood (seed ") and lines[0].endswith(str(out))
    assert any(line.split()[:1] == ["wall_time_s"] for line in lines)
    assert "exit handler ran" in lines and "teardown ran" not in lines
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["files"]) == {p.name for p in out.glob("*.parquet")}


def test_python_m_desim_ends_the_same_way(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "desim", "validate", FLOOD], capture_output=True,
                       text=True, env=env, cwd=tmp_path, check=False)
    assert p.returncode == 0 and "network.hop_delay" in p.stdout


def test_the_exit_status_is_kept(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(FLOOD).read_text().replace("\nhmax = 3", "\nhmax = -3"))
    p = _python(_entry(["run", str(bad), "--out", str(tmp_path / "r")]), tmp_path)
    assert p.returncode == 2 and "bad.toml" in p.stderr and "Traceback" not in p.stderr
    assert "exit handler ran" in p.stdout and "teardown ran" not in p.stdout


def test_a_live_thread_keeps_the_normal_exit(tmp_path):
    """A non-daemon thread still running when the command returns is waited for, as
    Python does: ending at once would kill it before it writes its file. (It runs
    until the main thread has ended, which Python's exit marks before it joins the
    other threads, so it is alive when the command returns however long that takes.)"""
    done = tmp_path / "thread-done"
    before = f"""
    import threading, time
    def work():
        while threading.main_thread().is_alive():
            time.sleep(0.01)
        with open({str(done)!r}, "w") as f:
            f.write("done")
    threading.Thread(target=work).start()
    """
    p = _python(_entry(["validate", FLOOD], before), tmp_path)
    assert p.returncode == 0, p.stderr
    assert done.read_text() == "done"
    assert "teardown ran" in p.stdout


def test_a_plugin_keeps_the_normal_exit(tmp_path):
    """A plugin's module may hold a file it never closed; only the teardown flushes
    it. Once a registry resolved a plugin's name, the process ends normally."""
    log = tmp_path / "plugin.log"
    (tmp_path / "plug").mkdir()
    (tmp_path / "plug" / "__init__.py").write_text(
        f"LOG = open({str(log)!r}, 'w')\nLOG.write('written, never flushed')\nVALUE = 1\n")
    before = """
    from desim.registry import Registry
    assert Registry("thing", "desim.test-things")["plug:VALUE"] == 1
    """
    p = _python(_entry(["validate", FLOOD], before), tmp_path, tmp_path)
    assert p.returncode == 0, p.stderr
    assert log.read_text() == "written, never flushed"
    assert "teardown ran" in p.stdout


def test_commands_that_leave_work_running_end_normally():
    assert QUICK_EXIT.isdisjoint({"sweep", "view", "worker"})
    assert "run" in QUICK_EXIT
