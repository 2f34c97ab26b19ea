"""Run one scenario: build its world, run it, collect the summary.

:func:`execute` is what :meth:`desim.Scenario.run` and ``desim run`` call;
the result is a :class:`desim.runfolder.Run`, written as a run folder when an
``out`` folder is given.
"""

from __future__ import annotations

import gc
import os
import time
from typing import TYPE_CHECKING, Any

from desim.runfolder import check_writable
from desim.scenarios import budget
from desim.scenarios.budget import Limits
from desim.version import __version__

if TYPE_CHECKING:  # pragma: no cover
    from desim.runfolder import Run
    from desim.scenarios.loader import Scenario


def execute(scenario: Scenario, out: str | os.PathLike[str] | None = None, *,
            limits: Limits | None = None) -> Run:
    """Build, run and (optionally) write one scenario.

    Parameters
    ----------
    scenario : Scenario
        From :func:`desim.load`.
    out : path-like, optional
        Run folder, written as a whole, atomically
        (:meth:`desim.runfolder.Run.write`). Nothing is written when omitted.
        Checked before anything runs: it must be a folder or a path that can
        be created.
    limits : Limits, optional
        Memory and work the run may plan for (:mod:`desim.scenarios.budget`;
        default: a quarter of the machine's memory, 1e10 UAV-ticks).

    Returns
    -------
    Run

    Raises
    ------
    PlanError
        When the estimate exceeds the limits (before running), or a mission
        outgrows them while it runs.
    RunFolderError
        When ``out`` cannot be written.
    """
    wall0 = time.perf_counter()
    estimate = budget.check(scenario, limits)
    if out is not None:
        check_writable(out)
    built = scenario.kind.build(scenario)
    world = built.world
    if estimate.bounded:
        budget.guard(world, scenario, limits)
    every = scenario.si["trace"]["sample_every"]
    if every and every > 0:
        world.sample_states(every)
    # The objects alive now (imported modules, the built world) are set aside from
    # the cyclic collector while the run appends its trace rows: its full
    # collections then scan only what the run made, not the whole interpreter.
    frozen = gc.get_freeze_count() == 0  # (unless a caller froze them already)
    if frozen:
        gc.freeze()
    try:
        world.run(built.until)
    finally:
        if frozen:
            gc.unfreeze()
    t_end = built.until if world.stopped_at is None else world.stopped_at
    world.trace.event(t_end, "mission_end")
    metrics = built.summary()
    wall = time.perf_counter() - wall0
    uav_s = world.uav_seconds
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "kind": scenario.kind.name,
        "seed": scenario.seed,
        "version": __version__,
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
    run = world.result(summary)
    if out is not None:
        run.write(out)
    return run


__all__ = ["execute"]
