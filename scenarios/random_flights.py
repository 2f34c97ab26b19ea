"""Scenario kind ``random_flights``: the Ch. 2 random-flights test case (2.5.1)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from desim.agents.flights import ARRIVAL_RULES, RandomFlights, UAVTemplate
from desim.agents.vehicles import MODELS
from desim.errors import ScenarioError
from desim.metrics import NearMissMonitor, efficiency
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
from desim.scenarios.schema import REQUIRED, Checked, Field, Section
from desim.world import World

SCHEMA = {
    "scenario": scenario_section(dt=1.0),
    "units": UNITS,
    "random_flights": Section(
        {
            "count": Field("int", REQUIRED, positive=True, doc="aircraft density (UAVs at once)"),
            "r_outer": Field("length", REQUIRED, positive=True, doc="entry circle radius"),
            "r_inner": Field("length", REQUIRED, positive=True, doc="destination circle radius"),
            "spawn_interval": Field("time", 5.0, positive=True, doc="s between entries"),
            "measure": Field("time", REQUIRED, positive=True,
                             doc="measured s after the density is reached"),
            "arrival_radius": Field("length", None, positive=True,
                                    doc="distance that counts as arrival (default: one step)"),
            "arrival": Field("str", "sphere", choices=ARRIVAL_RULES,
                             doc="arrival_radius measured in space (sphere) or in the "
                                 "horizontal plane (horizontal)"),
            "altitude_band": Field("length", 0.0, nonnegative=True,
                                   doc="entry and destination altitudes uniform in [0, band] "
                                       "(perturbed random flights, Table 2.7)"),
            "h": Field("length", 0.0,
                       doc="height of the destination plane above the entry plane "
                           "(modified random flights, Fig. 2.17)"),
            "spawn_clearance": Field("length", 0.0, nonnegative=True,
                                     doc="redraw an entry closer than this to a flying UAV "
                                         "(0: the thesis' independent entries)"),
        },
        doc="the test case of 2.5.1",
        required=True,
    ),
    "uav": Section(
        {
            "speed": Field("speed", None, positive=True, doc="airspeed (or give speeds)"),
            "speeds": Field("speeds", None, positive=True,
                            doc="airspeeds drawn uniformly per UAV (heterogeneous fleet)"),
            "turn_rates_max_deg": Field("rates", None, positive=True,
                                        doc="turn-rate limit matching each of speeds, deg/s"),
            "turn_rate_max_deg": Field("rate", None, positive=True,
                                       doc="maximum turn rate, deg/s"),
            **UAV_FIELDS,
        },
        required=True,
    ),
    "avoidance": AVOIDANCE,
    "sensing": SENSING,
    "metrics": Section(
        {"near_miss": Field("length", REQUIRED, positive=True, doc="near-miss radius")},
        required=True,
    ),
    "trace": TRACE,
    "behaviours": BEHAVIOURS_SLOT,
}


def _validate(c: Checked, src: str) -> None:
    rf = c.given["random_flights"]
    if rf["r_inner"] >= rf["r_outer"]:
        raise ScenarioError(src, "random_flights.r_inner",
                            f"less than random_flights.r_outer ({rf['r_outer']:g})",
                            rf["r_inner"])
    u = c.given["uav"]
    if (u["speed"] is None) == (u["speeds"] is None):
        raise ScenarioError(src, "uav.speed", "exactly one of uav.speed and uav.speeds",
                            u["speed"] if u["speed"] is not None else ScenarioError._MISSING)
    if u["speeds"] is not None and len(u["speeds"]) == 0:
        raise ScenarioError(src, "uav.speeds", "at least one speed", u["speeds"])
    if (u["turn_rate_max_deg"] is None) == (u["turn_rates_max_deg"] is None):
        raise ScenarioError(
            src, "uav.turn_rate_max_deg",
            "exactly one of uav.turn_rate_max_deg and uav.turn_rates_max_deg",
            u["turn_rate_max_deg"] if u["turn_rate_max_deg"] is not None
            else ScenarioError._MISSING,
        )
    if u["turn_rates_max_deg"] is not None and (
        u["speeds"] is None or len(u["turn_rates_max_deg"]) != len(u["speeds"])
    ):
        n = "uav.speeds" if u["speeds"] is not None else "a uav.speeds list"
        raise ScenarioError(src, "uav.turn_rates_max_deg", f"one rate for each of {n}",
                            u["turn_rates_max_deg"])
    key = "random_flights.h" if rf["h"] != 0 else "random_flights.altitude_band"
    three_d = rf["altitude_band"] > 0 or rf["h"] != 0
    check_model(c, src, three_d, f"{key} is not zero")
    si_u = c.si["uav"]
    speeds = ([("uav.speed", u["speed"], si_u["speed"])] if u["speed"] is not None else
              [(f"uav.speeds[{i}]", g, v) for i, (g, v) in
               enumerate(zip(u["speeds"], si_u["speeds"], strict=True))])
    check_trim(c, src, three_d, speeds)
    check_avoidance(c, src)
    check_behaviours(c, src)


def _model(sc: Scenario) -> str:
    """The vehicle model: as set, or 3-D when the law or the geometry needs it."""
    rf = sc.si["random_flights"]
    return vehicle_model(sc.given, rf["altitude_band"] > 0 or rf["h"] != 0)


def build(sc: Scenario) -> Built:
    """Assemble the world of a random-flights scenario."""
    si = sc.si
    rf, uav, sen = si["random_flights"], si["uav"], si["sensing"]
    model = MODELS[_model(sc)]()
    world = World(
        dt=sc.dt, seed=sc.seed, model=model,
        sigma_pos=sen["sigma_pos"], sigma_heading=sen["sigma_heading"],
    )
    template = UAVTemplate(
        tuple(uav["speeds"]) if uav["speeds"] else uav["speed"],
        tuple(uav["turn_rates_max"]) if uav["turn_rates_max"] else uav["turn_rate_max"],
        uav["sensor_range"],
    )
    arrival = rf["arrival_radius"] or template.fastest * sc.dt
    flights = RandomFlights(
        count=rf["count"], r_outer=rf["r_outer"], r_inner=rf["r_inner"],
        spawn_interval=rf["spawn_interval"], measure=rf["measure"], arrival_radius=arrival,
        uav=template,
        altitude_band=rf["altitude_band"], h=rf["h"], spawn_clearance=rf["spawn_clearance"],
        arrival=rf["arrival"],
    )
    add_guidance(world, si, model.planar)
    add_behaviours(world, si, sc.source)
    flights.attach(world)
    near = NearMissMonitor(si["metrics"]["near_miss"], (flights.t_density, flights.t_end))
    world.add_hook(near)

    def summary() -> dict[str, Any]:
        done = flights.measured()
        ideal = [a.ideal for a in done]
        ideal_d = [a.ideal_distance for a in done]
        actual = [a.actual for a in done]
        measured_s = flights.measure
        return {
            "near_misses": near.count,
            "near_misses_total": near.total,
            "near_misses_at_entry": int(np.count_nonzero(
                np.isin(near.window_keys(), flights.entered_close()))),
            "crowded_entries": flights.crowded,
            "efficiency": efficiency(ideal, actual),
            "efficiency_distance": efficiency(ideal_d, actual),
            "finished": len(done),
            "spawned": flights.spawned,
            "conflicts": world.trace.count("conflict"),
            "t_density_s": flights.t_density,
            "measured_s": measured_s,
            "arrival_radius_m": arrival,
            "arrival": rf["arrival"],
        }

    return Built(world=world, until=flights.t_end, summary=summary)


def _estimate(sc: Scenario) -> budget.Estimate:
    """UAV-ticks and memory of a random-flights run (:mod:`desim.scenarios.budget`)."""
    rf, uav = sc.si["random_flights"], sc.si["uav"]
    n, dt = rf["count"], sc.dt
    t_end = (n - 1) * rf["spawn_interval"] + rf["measure"]
    n_ticks = budget.ticks(t_end, dt)
    v = min(uav["speeds"]) if uav["speeds"] else uav["speed"]
    flights = n * (1.0 + t_end * v / (rf["r_outer"] + rf["r_inner"]))  # entries over the run
    sub = 1
    if _model(sc).startswith("flying_wing"):  # RK4 sub-steps (the module only when flown)
        from desim.agents.vehicles.flying_wing import SUBSTEP

        sub = math.ceil(dt / SUBSTEP)
    rows = flights * 4  # spawn, arrive, conflicts and near misses, roughly
    every = sc.si["trace"]["sample_every"]
    return budget.Estimate(
        work=n * n_ticks * sub,
        memory=budget.memory(n, rows, budget.samples(n, t_end, every)),
        work_key=budget.driver(n, n_ticks, "random_flights.count", "random_flights.measure",
                               dt),
        memory_key=budget.memory_driver(n, "random_flights.count", "random_flights.measure",
                                        every))


KIND = register(Kind("random_flights", SCHEMA, build, _validate,
                     doc="UAVs fly from an outer to an inner circle (2.5.1)",
                     estimate=_estimate))
