"""Small sweep files for the sweep tests, written into a test's tmp_path."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

SHORT = Path(__file__).resolve().parent / "data" / "short-random-flights.toml"

#: 2 x 2 grid of the short random-flights scenario.
GRID = {"random_flights.count": [4, 6], "avoidance.method": ["none", "rca2d"]}
METRICS = ["near_misses", "conflicts", "spawned", "efficiency"]


def write_sweep(folder: Path, *, name: str = "short", seeds: Any = 2,
                grid: dict[str, list[Any]] | None = None, metrics: list[str] | None = None,
                scenario: Path | str = SHORT, extra: str = "",
                linked: list[dict[str, list[Any]]] | None = None) -> Path:
    """Write ``folder/<name>.toml`` and return its path (``linked``: one
    ``[[grid.linked]]`` table per dict, after ``[grid]``)."""
    grid = GRID if grid is None else grid
    lines = ["[sweep]", f"name = {json.dumps(name)}",
             f"scenario = {json.dumps(str(scenario))}", f"seeds = {json.dumps(seeds)}",
             f"metrics = {json.dumps(METRICS if metrics is None else metrics)}", extra, "[grid]"]
    lines += [f"{json.dumps(k)} = {json.dumps(v)}" for k, v in grid.items()]
    for table in linked or []:
        lines.append("[[grid.linked]]")
        lines += [f"{json.dumps(k)} = {json.dumps(v)}" for k, v in table.items()]
    path = folder / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path
