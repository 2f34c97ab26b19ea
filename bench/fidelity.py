"""docs/FIDELITY.md: every thesis table and results figure beside desim's number.

The rows are in ``docs/fidelity.toml``: the item, the thesis' value, a status
(``reproduced``, ``trend``, ``differs``), the command that makes desim's value and
why the two differ. Where desim's value comes from a run or a sweep, the row
names it and the cell is written from the stored numbers, not typed in:

- ``[[row.runs]]``: a scenario file (with overrides); ``--runs`` runs each one and
  stores the summary values the row's template reads in ``docs/fidelity/runs.json``.
- ``[[row.series]]``: a sweep's metric against one grid key; ``--sweeps DIR`` reads
  ``DIR/<sweep>/`` (the folders ``desim sweep`` writes) and stores the per-point
  means in ``docs/fidelity/sweeps/<sweep>.csv``.

Usage::

    python bench/fidelity.py                    # write docs/FIDELITY.md from the stored numbers
    python bench/fidelity.py --check            # exit 1 if docs/FIDELITY.md is stale
    python bench/fidelity.py --runs             # rerun every [[row.runs]] first (about a minute)
    python bench/fidelity.py --sweeps results   # re-read the sweeps from results/<sweep>/

``tests/test_fidelity.py`` checks that the document is current, that every row
is complete, and reruns the quick runs to check their stored numbers.
"""

from __future__ import annotations

import desim  # (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import json
import math
import sys
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
ROWS = ROOT / "docs" / "fidelity.toml"
DATA = ROOT / "docs" / "fidelity"
RUNS = DATA / "runs.json"
SWEEPS = DATA / "sweeps"
OUT = ROOT / "docs" / "FIDELITY.md"
STATUSES = ("reproduced", "trend", "differs")


def load_rows(path: Path = ROWS) -> list[dict[str, Any]]:
    """The rows of ``docs/fidelity.toml``, in order."""
    with path.open("rb") as f:
        return tomllib.load(f)["row"]


def run_specs(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Every ``[[row.runs]]`` by name (a name may be shared by rows, with one spec)."""
    specs: dict[str, dict[str, Any]] = {}
    for row in rows:
        for spec in row.get("runs", []):
            old = specs.setdefault(spec["name"], spec)
            if old != spec:
                raise ValueError(f"run {spec['name']!r} is given twice, differently")
    return specs


def execute(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one spec and return the summary values it keeps (NaN as None)."""
    summary = desim.load(ROOT / spec["file"], dict(spec.get("set", {}))).run().summary
    kept = {}
    for k in spec["keys"]:
        v = summary[k]
        kept[k] = None if isinstance(v, float) and math.isnan(v) else v
    return kept


def refresh_runs(rows: list[dict[str, Any]]) -> None:
    """Rerun every named run and store what the rows read."""
    out = {name: execute(spec) for name, spec in sorted(run_specs(rows).items())}
    _write(RUNS, json.dumps(out, indent=1, sort_keys=True) + "\n")


def refresh_sweeps(rows: list[dict[str, Any]], results: Path) -> None:
    """Store the per-point statistics of every sweep the rows read."""
    from desim.sweeps.aggregate import aggregate
    from desim.sweeps.store import read_results

    names = sorted({s["sweep"] for row in rows for s in row.get("series", [])})
    for name in names:
        folder = results / name
        if not folder.is_dir():
            print(f"skipped {name}: no {folder}", file=sys.stderr)
            continue
        table = aggregate(read_results(folder))
        _write(SWEEPS / f"{name}.csv", table.to_csv(index=False, float_format="%.6g"))


def _write(path: Path, text: str) -> None:
    from desim.atomic import write_bytes

    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, text.encode())


def _sweep(name: str):
    import pandas as pd

    return pd.read_csv(SWEEPS / f"{name}.csv")


def render_series(spec: dict[str, Any]) -> str:
    """``label: v1 / v2 / ... unit`` over the sweep's values of ``spec["x"]``."""
    import pandas as pd

    df = _sweep(spec["sweep"])
    for key, value in spec.get("where", {}).items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            df = df[df[key].astype(str) == str(value)]
        else:  # 6 and 6.0 are one grid value
            df = df[pd.to_numeric(df[key], errors="coerce") == float(value)]
    df = df.sort_values(spec["x"])
    col = f"{spec['metric']}_mean"
    if df.empty:
        raise ValueError(f"sweep {spec['sweep']}: no point matches {spec.get('where')}")
    fmt = spec.get("fmt", "{:.1f}")
    values = " / ".join(fmt.format(v) for v in df[col])
    xs = " / ".join(f"{x:g}" for x in df[spec["x"]])
    label = spec.get("label", "")
    head = f"{label}: " if label else ""
    x_name = spec.get("x_name", spec["x"])
    return f"{head}{values}{spec.get('unit', '')} ({x_name} {xs})"


def desim_cell(row: dict[str, Any], runs: dict[str, dict[str, Any]]) -> str:
    """The desim column of a row: its template filled from stored runs and sweeps."""
    series = [render_series(s) for s in row.get("series", [])]
    if not series and not row.get("runs"):
        return row["desim"]  # plain text: its braces are the thesis' sets, not fields
    template = row.get("desim", "{series}")
    fields: dict[str, Any] = {"series": "; ".join(series)}
    for i, text in enumerate(series):
        fields[f"series{i}"] = text
    for spec in row.get("runs", []):
        fields[spec["name"].replace("-", "_").replace(".", "_")] = runs[spec["name"]]
    return template.format_map(fields)


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def build(rows: list[dict[str, Any]] | None = None) -> str:
    """The text of docs/FIDELITY.md."""
    rows = load_rows() if rows is None else rows
    runs = json.loads(RUNS.read_text()) if RUNS.exists() else {}
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    lines = [
        "# Fidelity: the thesis' tables and figures, one by one",
        "",
        "<!-- written by `python bench/fidelity.py` from docs/fidelity.toml; edit that -->",
        "",
        "Every results table and figure of Manathara (2011) with desim's value beside",
        "the thesis'. `status` is `reproduced` (within 1.5x for counts, 2 points for",
        "percentages, the same trend and magnitude for a figure), `trend` (the same",
        "trend, not the same numbers) or `differs`; every `trend` and `differs` row says",
        "why, with the run that shows it. docs/RESULTS.md has the full tables behind",
        "each row. Where the desim column comes from a run or a sweep it is written",
        "from the stored numbers (`docs/fidelity/`), which `python bench/fidelity.py",
        "--runs` and `--sweeps results` refresh from the commands given.",
        "",
        f"**{len(rows)} items: {counts['reproduced']} reproduced, {counts['trend']} in "
        f"trend, {counts['differs']} different, none missing.**",
        "",
        "| item | thesis | desim | status | command | explanation |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        cells = [row["item"], row["thesis"], desim_cell(row, runs), row["status"],
                 f"`{row['command']}`", row.get("explanation", "")]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="exit 1 if docs/FIDELITY.md is stale")
    p.add_argument("--runs", action="store_true", help="rerun the rows' runs first")
    p.add_argument("--sweeps", type=Path, default=None, metavar="DIR",
                   help="re-read the rows' sweeps from DIR/<sweep>/ first")
    a = p.parse_args()
    rows = load_rows()
    if a.runs:
        refresh_runs(rows)
    if a.sweeps is not None:
        refresh_sweeps(rows, a.sweeps)
    text = build(rows)
    if a.check:
        if OUT.read_text() != text:
            print("docs/FIDELITY.md is stale: run python bench/fidelity.py", file=sys.stderr)
            sys.exit(1)
        return
    _write(OUT, text)
    print(OUT)


if __name__ == "__main__":
    main()
