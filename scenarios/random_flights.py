"""Scenario kind ``random_flights``: the Ch. 2 random-flights test case (2.5.1)."""

from __future__ import annotations

from typing import Any

from agents.avoidance import METHODS
from agents.behaviours.avoidance import Avoidance
from agents.behaviours.homing import Homing
from agents.flights import RandomFlights, UAVTemplate
from desim.metrics import NearMissMonitor, efficiency
from desim.world import World
from scenarios.common import TRACE, UNITS, scenario_section
from scenarios.errors import ScenarioError
from scenarios.kinds import Built, Kind, register
from scenarios.loader import Scenario
from scenarios.schema import REQUIRED, Checked, Field, Section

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
            "altitude_band": Field("length", 0.0, nonnegative=True,
                                   doc="entry and destination altitudes uniform in [0, band] "
                                       "(perturbed random flights, Table 2.7)"),
            "h": Field("length", 0.0,
                       doc="height of the destination plane above the entry plane "
                           "(modified random flights, Fig. 2.17)"),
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
            "sensor_range": Field("length", REQUIRED, positive=True, doc="sensor range"),
            "homing_gain": Field("float", 1.0, positive=True,
                                 doc="proportional homing gain near the desired heading, 1/s"),
            "model": Field("str", "auto", choices=("auto", "kinematic2d", "kinematic3d"),
                           doc="vehicle model; auto: 3-D when the law or the geometry is"),
        },
        required=True,
    ),
    "avoidance": Section(
        {
            "method": Field("str", "rca2d", choices=tuple(sorted(METHODS)),
                            doc="avoidance law"),
            "r_des": Field("length", None, positive=True, doc="desired separation"),
            "lam": Field("float", 0.5, nonnegative=True, doc="gain lambda of Eq. 2.8"),
            "r_nm": Field("length", None, positive=True,
                          doc="near-miss radius the law avoids (sgt; default: metrics.near_miss)"),
        },
    ),
    "sensing": Section(
        {
            "sigma_pos": Field("length", 0.0, nonnegative=True,
                               doc="std. dev. of sensed neighbour x and y"),
            "sigma_heading_deg": Field("angle", 0.0, nonnegative=True,
                                       doc="std. dev. of sensed neighbour heading, deg"),
        },
    ),
    "metrics": Section(
        {"near_miss": Field("length", REQUIRED, positive=True, doc="near-miss radius")},
        required=True,
    ),
    "trace": TRACE,
}


#: Laws that do not use ``avoidance.r_des``.
_NO_R_DES = ("none", "sgt")


#: Laws that command accelerations out of the horizontal plane.
THREE_D_METHODS = ("rca3d_o", "rca3d_i")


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
    if c.given["uav"]["model"] == "kinematic2d" and (rf["altitude_band"] > 0 or rf["h"] != 0):
        key = "random_flights.h" if rf["h"] != 0 else "random_flights.altitude_band"
        raise ScenarioError(src, "uav.model", f'"kinematic3d" or "auto" ({key} is not zero)',
                            "kinematic2d")
    if c.given["uav"]["model"] == "kinematic2d" and c.given["avoidance"]["method"] in (
        THREE_D_METHODS
    ):
        raise ScenarioError(src, "uav.model", '"kinematic3d" or "auto" for a 3-D law',
                            "kinematic2d")
    av = c.given["avoidance"]
    if av["method"] not in _NO_R_DES and av["r_des"] is None:
        raise ScenarioError(src, "avoidance.r_des",
                            f'a positive length (method "{av["method"]}" needs it)')


def _model(sc: Scenario) -> str:
    """The vehicle model: as set, or 3-D when the law or the geometry needs it."""
    choice = sc.given["uav"]["model"]
    if choice != "auto":
        return choice
    rf = sc.si["random_flights"]
    three_d = (sc.given["avoidance"]["method"] in THREE_D_METHODS
               or rf["altitude_band"] > 0 or rf["h"] != 0)
    return "kinematic3d" if three_d else "kinematic2d"


def build(sc: Scenario) -> Built:
    """Assemble the world of a random-flights scenario."""
    si = sc.si
    rf, uav, av, sen = si["random_flights"], si["uav"], si["avoidance"], si["sensing"]
    model = _model(sc)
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
        altitude_band=rf["altitude_band"], h=rf["h"],
    )
    r_nm = av["r_nm"] or si["metrics"]["near_miss"]
    world.add_behaviour(
        Avoidance(av["method"], r_des=av["r_des"] or 1.0, lam=av["lam"], r_nm=r_nm)
    )
    world.add_behaviour(Homing(gain=uav["homing_gain"], planar=model == "kinematic2d"))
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
            "efficiency": efficiency(ideal, actual),
            "efficiency_distance": efficiency(ideal_d, actual),
            "finished": len(done),
            "spawned": flights.spawned,
            "conflicts": world.trace.count("conflict"),
            "t_density_s": flights.t_density,
            "measured_s": measured_s,
            "arrival_radius_m": arrival,
        }

    return Built(world=world, until=flights.t_end, summary=summary)


KIND = register(Kind("random_flights", SCHEMA, build, _validate,
                     doc="UAVs fly from an outer to an inner circle (2.5.1)"))
