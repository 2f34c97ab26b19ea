"""Scenario kind ``streams``: perpendicular flow (2.5.2, 3.6.3) and array flow (3.6.4)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from desim.agents.streams import Stream, StreamFlights
from desim.agents.vehicles import MODELS
from desim.errors import ScenarioError
from desim.metrics import MinSeparation, NearMissMonitor, efficiency
from desim.scenarios import budget
from desim.scenarios.common import (
    AVOIDANCE,
    BEHAVIOURS_SLOT,
    SENSING,
    TRACE,
    UAV_FIELDS,
    UNITS,
    add_behaviours,
    add_guidance,
    check_avoidance,
    check_behaviours,
    check_model,
    check_trim,
    scenario_section,
    vehicle_model,
)
from desim.scenarios.kinds import Built, Kind, register
from desim.scenarios.loader import Scenario
from desim.scenarios.schema import REQUIRED, Checked, Field, Section, TableArray
from desim.world import World

#: Collision radius when ``metrics.collision`` is not set: 300 ft (Rc of 2.4.4), m.
COLLISION_DEFAULT = 300 * 0.3048

SCHEMA = {
    "scenario": scenario_section(dt=1.0, duration=True),
    "units": UNITS,
    "uav": Section(
        {
            "speed": Field("speed", REQUIRED, positive=True,
                           doc="airspeed (a stream may set its own)"),
            "turn_rate_max_deg": Field("rate", REQUIRED, positive=True,
                                       doc="maximum turn rate, deg/s"),
            **UAV_FIELDS,
        },
        required=True,
    ),
    "avoidance": AVOIDANCE,
    "sensing": SENSING,
    "metrics": Section(
        {
            "near_miss": Field("length", REQUIRED, positive=True, doc="near-miss radius"),
            "collision": Field("length", None, positive=True,
                               doc="collision radius (default 300 ft)"),
        },
        required=True,
    ),
    "trace": TRACE,
    "behaviours": BEHAVIOURS_SLOT,
    "streams": TableArray(
        {
            "origin": Field("lengths", REQUIRED, length=(2, 3),
                            doc="centre of the entry line, [x, y] or [x, y, z]"),
            "heading_deg": Field("angle", REQUIRED, doc="direction of flight, deg from +x"),
            "length": Field("length", REQUIRED, positive=True,
                            doc="distance each UAV flies to its destination"),
            "count": Field("int", REQUIRED, positive=True, doc="rows"),
            "abreast": Field("int", 1, positive=True, doc="UAVs side by side per row"),
            "spacing": Field("length", 0.0, nonnegative=True,
                             doc="lateral distance between UAVs of a row"),
            "interval": Field("time", 0.0, nonnegative=True, doc="s between rows"),
            "start": Field("time", 0.0, nonnegative=True, doc="entry time of the first row, s"),
            "speed": Field("speed", None, positive=True, doc="airspeed (default uav.speed)"),
            "cooperative": Field("bool", True, doc="false: the UAVs never deviate"),
            "arrival_radius": Field("length", None, positive=True,
                                    doc="distance that counts as arrival (default one step)"),
        },
        doc="one table per stream",
        required=True,
    ),
}


def _altitudes(given: dict[str, Any]) -> list[float]:
    """Entry altitude of every stream (file units)."""
    return [float(st["origin"][2]) if len(st["origin"]) == 3 else 0.0
            for st in given["streams"]]


def _validate(c: Checked, src: str) -> None:
    streams = c.given["streams"]
    if not streams:
        raise ScenarioError(src, "streams", "at least one [[streams]] table", streams)
    for k, st in enumerate(streams):
        if st["abreast"] > 1 and not st["spacing"] > 0:
            raise ScenarioError(src, f"streams[{k}].spacing",
                                f"a positive length (streams[{k}].abreast is {st['abreast']})",
                                st["spacing"])
        if st["count"] > 1 and not st["interval"] > 0:
            raise ScenarioError(src, f"streams[{k}].interval",
                                f"a positive time in s (streams[{k}].count is {st['count']})",
                                st["interval"])
    z = _altitudes(c.given)
    k = next((i for i, v in enumerate(z) if v != z[0]), 0)
    three_d = len(set(z)) > 1
    check_model(c, src, three_d, f"streams[{k}].origin is at another altitude")
    speeds = [("uav.speed", c.given["uav"]["speed"], c.si["uav"]["speed"])]
    speeds += [(f"streams[{i}].speed", g["speed"], s["speed"])
               for i, (g, s) in enumerate(zip(c.given["streams"], c.si["streams"], strict=True))
               if g["speed"] is not None]
    check_trim(c, src, three_d, speeds)
    check_avoidance(c, src)
    check_behaviours(c, src)


def _model(sc: Scenario) -> str:
    """The vehicle model: as set, or 3-D for a 3-D law or streams at several altitudes."""
    return vehicle_model(sc.given, len(set(_altitudes(sc.given))) > 1)


def _streams(sc: Scenario) -> list[Stream]:
    uav = sc.si["uav"]
    out = []
    for st in sc.si["streams"]:
        origin = np.zeros(3)
        origin[: len(st["origin"])] = st["origin"]
        out.append(Stream(
            origin=origin, heading=st["heading"], length=st["length"], count=st["count"],
            speed=st["speed"] or uav["speed"], turn_rate_max=uav["turn_rate_max"],
            sensor_range=uav["sensor_range"], abreast=st["abreast"], spacing=st["spacing"],
            interval=st["interval"], start=st["start"], cooperative=st["cooperative"],
            arrival_radius=st["arrival_radius"],
        ))
    return out


def _mean(values: np.ndarray) -> float:
    return float(np.mean(values)) if values.size else math.nan


def build(sc: Scenario) -> Built:
    """Assemble the world of a streams scenario."""
    si = sc.si
    sen = si["sensing"]
    model = MODELS[_model(sc)]()
    world = World(
        dt=sc.dt, seed=sc.seed, model=model,
        sigma_pos=sen["sigma_pos"], sigma_heading=sen["sigma_heading"],
    )
    streams = _streams(sc)
    flights = StreamFlights(streams)
    add_guidance(world, si, model.planar)
    add_behaviours(world, si, sc.source)
    flights.attach(world)
    near = NearMissMonitor(si["metrics"]["near_miss"])
    r_col = si["metrics"]["collision"] or COLLISION_DEFAULT
    collisions = NearMissMonitor(r_col, kind="collision")
    closest = MinSeparation()
    for hook in (near, collisions, closest):
        world.add_hook(hook)

    def summary() -> dict[str, Any]:
        done = flights.arrivals
        out: dict[str, Any] = {
            "near_misses": near.count,
            "collisions": collisions.count,
            "min_separation_m": closest.distance,
            "min_separation_t_s": closest.t,
            "efficiency": efficiency([a.ideal for a in done], [a.actual for a in done]),
            "finished": len(done),
            "spawned": flights.spawned,
            "conflicts": world.trace.count("conflict"),
            "collision_radius_m": r_col,
        }
        stream, z, peak = flights.altitudes(world)
        for k in range(len(streams)):
            mine = stream == k
            out[f"stream{k}_altitude_final_m"] = _mean(z[mine])
            out[f"stream{k}_climb_peak_m"] = _mean(peak[mine])
        return out

    return Built(world=world, until=si["scenario"]["duration"], summary=summary)


def _estimate(sc: Scenario) -> budget.Estimate:
    """UAV-ticks and memory of a streams run (:mod:`desim.scenarios.budget`)."""
    n = sum(st["count"] * st["abreast"] for st in sc.si["streams"])
    duration, dt = sc.si["scenario"]["duration"], sc.dt
    n_ticks = budget.ticks(duration, dt)
    sub = 1
    if _model(sc).startswith("flying_wing"):  # RK4 sub-steps (the module only when flown)
        from desim.agents.vehicles.flying_wing import SUBSTEP

        sub = math.ceil(dt / SUBSTEP)
    every = sc.si["trace"]["sample_every"]
    # every UAV is in the air at most from its entry to the end
    return budget.Estimate(
        work=n * n_ticks * sub, memory=budget.memory(n, 4 * n, budget.samples(n, duration, every)),
        work_key=budget.driver(n, n_ticks, "streams", "scenario.duration", dt),
        memory_key=budget.memory_driver(n, "streams", "scenario.duration", every))


KIND = register(Kind("streams", SCHEMA, build, _validate,
                     doc="streams of UAVs crossing or meeting head-on (2.5.2, 3.6.3-3.6.4)",
                     estimate=_estimate))
