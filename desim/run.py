"""Run one scenario and write its run folder."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd
import pyarrow as pa

import desim
from desim.atomic import write_json
from desim.sampling import StateSampler
from desim.trace import Trace, write_table

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World
    from scenarios.loader import Scenario


@dataclass
class RunResult:
    """What a run produced.

    Attributes
    ----------
    summary : dict
        Metrics, timings, parameters, seed and package version
        (``summary.json``).
    trace : Trace
        The event trace (``trace.parquet``).
    states : pyarrow.Table
        Fleet-state samples (``states.parquet``).
    world : World
        The finished world, for inspection.
    out : Path or None
        The run folder, when written.
    """

    summary: dict[str, Any]
    trace: Trace
    states: pa.Table
    world: World
    out: Path | None = None

    def to_pandas(self) -> pd.DataFrame:
        """The trace as a DataFrame."""
        return self.trace.to_pandas()


def run(scenario: Scenario, out: str | os.PathLike[str] | None = None) -> RunResult:
    """Build, run and (optionally) write one scenario.

    Parameters
    ----------
    scenario : Scenario
        From :func:`scenarios.load`.
    out : path-like, optional
        Run folder; ``trace.parquet``, ``states.parquet`` and ``summary.json``
        are written atomically into it. Nothing is written when omitted.

    Returns
    -------
    RunResult
    """
    wall0 = time.perf_counter()
    built = scenario.kind.build(scenario)
    world = built.world
    every = scenario.si["trace"]["sample_every"]
    sampler = StateSampler(every) if every and every > 0 else None
    if sampler:
        world.add_hook(sampler, after_decide=True)
    world.run(built.until)
    t_end = built.until if world.stopped_at is None else world.stopped_at
    world.trace.event(t_end, "mission_end")
    metrics = built.summary()
    wall = time.perf_counter() - wall0
    uav_s = world.uav_seconds
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "kind": scenario.kind.name,
        "seed": scenario.seed,
        "version": desim.__version__,
        "vehicle_model": world.model.name,
        **metrics,
        "sim_time_s": t_end,
        "ticks": world.ticks,
        "uav_seconds": uav_s,
        "decision_time_s": world.decision_time,
        "decision_time_per_uav_s": world.decision_time / uav_s if uav_s else float("nan"),
        "wall_time_s": wall,
        "timers_s": dict(world.timers),
        "parameters": scenario.given,
        "overrides": scenario.overrides,
    }
    states = sampler.to_arrow() if sampler else StateSampler(1.0).to_arrow()
    result = RunResult(summary, world.trace, states, world)
    if out is not None:
        result.out = write_run(result, out)
    return result


def write_run(result: RunResult, out: str | os.PathLike[str]) -> Path:
    """Write a run folder atomically (each file via temp file and rename)."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    result.trace.write(folder / "trace.parquet")
    write_table(result.states, folder / "states.parquet")
    write_json(folder / "summary.json", result.summary)
    return folder
