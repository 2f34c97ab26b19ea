"""docs/FIDELITY.md: current, complete, and its stored numbers those of its commands."""

from __future__ import annotations

import math
import re
import shlex
from pathlib import Path

import pytest

from bench import fidelity

ROOT = Path(__file__).resolve().parents[1]
ROWS = fidelity.load_rows()


def test_document_is_current():
    assert fidelity.OUT.read_text() == fidelity.build(ROWS), (
        "docs/FIDELITY.md is stale: run python bench/fidelity.py")


def test_every_thesis_result_has_a_row():
    assert len(ROWS) >= 51
    reproduced = sum(r["status"] == "reproduced" for r in ROWS)
    assert reproduced >= 40, f"{reproduced} rows reproduced"
    items = [r["item"] for r in ROWS]
    assert len(set(items)) == len(items), "an item is listed twice"


@pytest.mark.parametrize("row", ROWS, ids=[r["item"] for r in ROWS])
def test_row_is_complete(row):
    assert row["status"] in fidelity.STATUSES
    for key in ("item", "thesis", "command"):
        assert row[key].strip()
    assert row.get("desim") or row.get("series") or row.get("runs")
    if row["status"] != "reproduced":
        assert len(row.get("explanation", "")) > 80, "a difference needs its reason"
    # every file the command names exists
    for word in shlex.split(row["command"].replace("&&", " ").replace(";", " ")):
        if re.match(r"^(scenarios|bench|tests|examples)/\S+\.(py|toml)$", word):
            assert (ROOT / word).is_file(), word
    for spec in row.get("series", []):
        assert (fidelity.SWEEPS / f"{spec['sweep']}.csv").is_file()
        assert (ROOT / "scenarios" / "files" / "sweeps" / f"{spec['sweep']}.toml").is_file()
        assert spec["sweep"] in row["command"]
    for spec in row.get("runs", []):
        assert (ROOT / spec["file"]).is_file()
        assert spec["file"] in row["command"]


QUICK = sorted((name, spec) for name, spec in fidelity.run_specs(ROWS).items()
               if spec.get("quick"))


@pytest.mark.parametrize(("name", "spec"), QUICK, ids=[n for n, _ in QUICK])
def test_stored_run_is_what_the_command_gives(name, spec):
    import json

    stored = json.loads(fidelity.RUNS.read_text())[name]
    fresh = fidelity.execute(spec)
    assert set(fresh) == set(stored)
    for k, v in fresh.items():
        if isinstance(v, float) and not (v is None or math.isnan(v)):
            assert v == pytest.approx(stored[k], rel=1e-9, abs=1e-9), k
        else:
            assert v == stored[k], k
