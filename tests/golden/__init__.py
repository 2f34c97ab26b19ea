"""Recorded digests of every scenario file's short run: refactors keep traces byte-identical.

``tests/test_scenarios.py`` runs each file of ``scenarios/files`` shortened
(:func:`short`) and compares the content digest of its trace and states with
``digests.json``. The digest covers every value of every column to the last
bit, and not the Parquet file's bytes, so a newer pyarrow (which stamps its
version into the file) does not change it.

A change that must alter results refreshes the record in the same commit
that reruns the affected tables (docs/RESULTS.md)::

    python -m tests.golden --update
"""

from __future__ import annotations

import hashlib
import json
import sys
import tomllib
from pathlib import Path
from typing import Any

import desim  # noqa: F401  (before NumPy: it keeps NumPy off its AVX-512 paths, desim/simd.py)

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios" / "files"
RECORD = Path(__file__).with_name("digests.json")


def scenario_files() -> list[Path]:
    """Every scenario file under scenarios/files (sweep files, with a [sweep] table, aside)."""
    return [p for p in sorted(SCENARIOS.glob("**/*.toml"))
            if "sweep" not in tomllib.loads(p.read_text())]


def short(path: Path, **extra):
    """A file's scenario shortened so the smoke test stays fast, whatever its kind."""
    from desim.scenarios import load

    sc = load(path)
    over = {}
    if sc.kind.name == "random_flights":
        over = {"random_flights.measure": 200.0, "random_flights.count": 10}
    elif sc.kind.name == "streams":  # at most 100 ticks
        over = {"scenario.duration": min(sc.si["scenario"]["duration"], 100 * sc.dt)}
    elif sc.kind.name == "rendezvous":  # at most 300 ticks
        over = {"scenario.duration": min(sc.si["scenario"]["duration"], 300 * sc.dt)}
    return load(path, {**over, **extra})


def digest(table: Any) -> str:
    """SHA-256 of a ``pyarrow.Table``'s column names, types and values (floats bit for bit)."""
    import numpy as np  # here, not above: ``python -m tests.golden`` imports desim first
    import pyarrow as pa

    h = hashlib.sha256()
    for name, col in zip(table.column_names, table.columns, strict=True):
        h.update(f"{name}:{col.type}:{len(col)}\n".encode())
        if pa.types.is_dictionary(col.type):
            col = col.cast(col.type.value_type)
        if pa.types.is_floating(col.type) or pa.types.is_integer(col.type):
            h.update(np.ascontiguousarray(col.to_numpy()).tobytes())
        else:
            h.update("\x1f".join(map(str, col.to_pylist())).encode())
    return h.hexdigest()


def digests(run) -> dict[str, str]:
    """Digests of a :class:`desim.runfolder.Run` (``""`` for states with no rows)."""
    st = run.states_table
    return {"trace": digest(run.trace_table),
            "states": digest(st) if st is not None and st.num_rows else ""}


def recorded() -> dict[str, dict[str, str]]:
    return json.loads(RECORD.read_text()) if RECORD.exists() else {}


def update() -> None:
    """Run every file short and write ``digests.json``."""
    from desim.scenarios import execute

    out = {}
    for p in scenario_files():
        run = execute(short(p))
        out[p.name] = digests(run)
        print(p.name, file=sys.stderr)
    RECORD.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
