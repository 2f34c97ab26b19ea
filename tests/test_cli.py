"""The desim command line: exit codes, messages, run folder."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from desim.cli import main
from tests.conftest import ROOT, SCENARIOS

TABLE = str(SCENARIOS / "table-2.1.toml")
SHORT = ["--set", "random_flights.count=5", "--set", "random_flights.measure=100"]


def test_run_writes_folder_and_prints_summary(tmp_path, capsys):
    code = main(["run", TABLE, "--seed", "3", "--out", str(tmp_path / "r"), *SHORT])
    assert code == 0
    out = capsys.readouterr().out
    assert "near_misses" in out and "efficiency" in out
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["seed"] == 3
    assert summary["parameters"]["random_flights"]["count"] == 5


def test_default_run_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", TABLE, "--quiet", *SHORT]) == 0
    assert (tmp_path / "runs" / "table-2.1-1" / "trace.parquet").exists()


def test_validate(capsys):
    assert main(["validate", TABLE]) == 0
    assert "random_flights.r_outer = 193121" in capsys.readouterr().out


def test_validate_a_sweep_file_checks_every_point(tmp_path, capsys):
    sweep = SCENARIOS / "sweeps" / "fig-5.17.toml"
    assert main(["validate", str(sweep)]) == 0
    out = capsys.readouterr().out
    assert "15 grid points x 100 seeds = 1500 runs" in out
    assert "network.hop_delay [s] = 0.1, 0.5, 1" in out
    bad = tmp_path / "bad.toml"
    bad.write_text(sweep.read_text().replace('"network.hmax" = [1, 2, 3, 4, 5]',
                                             '"network.hmax" = [1, 2, -3]')
                   .replace('scenario = "../', f'scenario = "{SCENARIOS}/'))
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "grid.network.hmax = -3" in err[0]


def test_bad_set_value_exits_2_with_one_line(capsys):
    assert main(["validate", TABLE, "--set", "uav.speed=-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "uav.speed = -1" in err[0] and "positive" in err[0]


def test_unknown_set_key_exits_2(capsys):
    assert main(["run", TABLE, "--set", "uav.sped=1"]) == 2
    assert "uav.sped" in capsys.readouterr().err


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["run", str(tmp_path / "none.toml")]) == 2
    assert "none.toml" in capsys.readouterr().err


def test_bad_file_from_a_real_process_has_no_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(TABLE).read_text().replace('method = "rca2d"', 'method = "rca9"'))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "desim", "run", str(bad)], capture_output=True,
                       text=True, env=env, cwd=tmp_path, check=False)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert 'bad.toml: avoidance.method = "rca9": expected one of "none", "rca2d"' in p.stderr


def test_a_warning_is_one_line_from_the_command_line(tmp_path):
    """A legal but degenerate setting warns as ``desim: warning: ...`` on one line, not
    as Python's file, line and source, in a real process."""
    text = (SCENARIOS / "flood-csma.toml").read_text()
    bad = tmp_path / "deaf.toml"
    bad.write_text(text.replace("capture_db = 10.0", "capture_db = 10.0\ncs_threshold_dbm = 0.0"))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "desim", "validate", str(bad)],
                       capture_output=True, text=True, env=env, cwd=tmp_path, check=False)
    assert p.returncode == 0
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("desim: warning: ") and "deaf.toml" in err[0]
    assert "never sensed busy" in err[0] and "UserWarning" not in p.stderr


def test_usage_error_exits_2():
    with pytest.raises(SystemExit) as ei:
        main(["frobnicate"])
    assert ei.value.code == 2
