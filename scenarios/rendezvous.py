"""Scenario kind ``rendezvous``: ETA-consensus rendezvous, with or without traffic (Ch. 6).

Figs. 6.2-6.9: a group meets at a point by consensus on its ETAs (global or
limited communication, average or midrange protocol, a fixed or moving point).
Figs. 6.10-6.13 and Table 6.1: the group avoids non-cooperating traffic
crossing a square airspace on its way (RCA-2D over the rendezvous steering).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from desim.agents.behaviours.avoidance import Avoidance
from desim.agents.behaviours.homing import Homing
from desim.agents.rendezvous import PATHS, PROTOCOLS, MovingPoint, Rendezvous
from desim.agents.traffic import CrossTraffic
from desim.agents.vehicles import Kinematic2D
from desim.errors import ScenarioError
from desim.metrics import NearMissMonitor
from desim.scenarios import budget
from desim.scenarios.common import (
    BEHAVIOURS_SLOT,
    TRACE,
    UNITS,
    add_behaviours,
    avoidance_section,
    check_avoidance,
    check_behaviours,
    make_law,
    planar_law_without_destinations,
    scenario_section,
)
from desim.scenarios.kinds import Built, Kind, register
from desim.scenarios.loader import Scenario
from desim.scenarios.schema import REQUIRED, Checked, Field, Section, TableArray
from desim.world import World

#: Members generated at random start at least this many turn radii from the point.
FAR = 3.0

SCHEMA = {
    "scenario": scenario_section(dt=0.1, duration=True),
    "units": UNITS,
    "rendezvous": Section(
        {
            "point": Field("lengths", REQUIRED, length=(2,), doc="rendezvous point [x, y]"),
            "point_speed": Field("speed", 0.0, nonnegative=True,
                                 doc="speed of a moving point (Fig. 6.5)"),
            "point_heading_deg": Field("angle", 0.0, doc="its initial heading, deg"),
            "point_turn_rate_deg": Field("rate", 0.0, doc="its turn rate, deg/s"),
            "protocol": Field("str", "average", choices=PROTOCOLS,
                              doc="consensus: average (Eq. 6.5) or midrange (Eq. 6.13)"),
            "gain": Field("float", 1.0, positive=True,
                          doc="speed change per second per s of ETA difference, (m/s^2)/s "
                              "(SI whatever units.length says)"),
            "v_min": Field("speed", REQUIRED, positive=True, doc="lower speed bound (Eq. 6.6)"),
            "v_max": Field("speed", REQUIRED, positive=True, doc="upper speed bound (Eq. 6.6)"),
            "speed": Field("speed", None, positive=True,
                           doc="start speed of generated members (default: mid-bounds)"),
            "r_min": Field("length", REQUIRED, positive=True, doc="turn radius of the members"),
            "radius": Field("length", 20.0, positive=True,
                            doc="distance to the point that counts as arrival"),
            "comm_range": Field("length", None, positive=True,
                                doc="radio range between members (default: global)"),
            "random_members": Field("int", 0, nonnegative=True,
                                    doc="members placed at random in the box"),
            "box": Field("length", None, positive=True,
                         doc="side of the square, centred on the point, of random starts"),
            "edge_members": Field("bool", False,
                                  doc="one member per edge of the traffic square (Table 6.1)"),
            "homing_gain": Field("float", 1.0, positive=True,
                                 doc="proportional gain near the desired heading, 1/s"),
            "path": Field("str", "shortest", choices=PATHS,
                          doc="steer along and time the shortest turn-then-straight path, "
                              "or Algorithm 2.2 with the ETA of Eqs. 6.7-6.12"),
        },
        doc="the group, its point and its protocol",
        required=True,
    ),
    "members": TableArray(
        {
            "id": Field("int", None, positive=True, doc="UAV id (default: 1, 2, ...)"),
            "pos": Field("lengths", REQUIRED, length=(2,), doc="start position [x, y]"),
            "heading_deg": Field("angle", 0.0, doc="start heading, deg"),
            "speed": Field("speed", None, positive=True,
                           doc="start speed (default rendezvous.speed)"),
        },
        doc="one table per member",
    ),
    "traffic": Section(
        {
            "count": Field("int", 0, nonnegative=True, doc="crossing UAVs in the airspace"),
            "side": Field("length", None, positive=True,
                          doc="side of the square airspace, centred on the point"),
            "speed": Field("speed", None, positive=True, doc="their airspeed"),
            "turn_rate_max_deg": Field("rate", 10.0, positive=True,
                                       doc="their turn limit, deg/s (they never deviate)"),
        },
        doc="non-cooperating traffic crossing the airspace (6.2.2)",
    ),
    "uav": Section(
        {"sensor_range": Field("length", None, positive=True,
                               doc="sensor range (needed with an avoidance law)")},
    ),
    "avoidance": avoidance_section(default="none", doc="avoidance law of the members (6.2: rca2d)",
                                   allow=planar_law_without_destinations),
    "metrics": Section(
        {"near_miss": Field("length", None, positive=True,
                            doc="near-miss radius between a member and traffic")},
    ),
    "trace": Section({**TRACE.fields, "sample_every": Field(
        "time", 1.0, nonnegative=True,
        doc="s between fleet-state samples and member ETA rows; 0 = none")}),
    "behaviours": BEHAVIOURS_SLOT,
}


def _validate(c: Checked, src: str) -> None:
    rv, tr = c.given["rendezvous"], c.given["traffic"]
    if rv["v_min"] > rv["v_max"]:
        raise ScenarioError(src, "rendezvous.v_min",
                            f"at most rendezvous.v_max ({rv['v_max']:g})", rv["v_min"])
    if rv["speed"] is not None and not rv["v_min"] <= rv["speed"] <= rv["v_max"]:
        raise ScenarioError(src, "rendezvous.speed",
                            f"within [{rv['v_min']:g}, {rv['v_max']:g}]", rv["speed"])
    for k, m in enumerate(c.given["members"]):
        if m["speed"] is not None and not rv["v_min"] <= m["speed"] <= rv["v_max"]:
            raise ScenarioError(src, f"members[{k}].speed",
                                f"within [{rv['v_min']:g}, {rv['v_max']:g}]", m["speed"])
    if not c.given["members"] and rv["random_members"] == 0 and not rv["edge_members"]:
        raise ScenarioError(src, "members", "at least one [[members]] table, "
                            "rendezvous.random_members > 0 or rendezvous.edge_members = true")
    if rv["random_members"] and rv["box"] is None:
        raise ScenarioError(src, "rendezvous.box",
                            "a positive length (rendezvous.random_members is set)")
    if rv["random_members"] and rv["box"] <= 2 * FAR * rv["r_min"]:
        raise ScenarioError(src, "rendezvous.box",
                            f"more than {2 * FAR:g} x rendezvous.r_min "
                            f"({2 * FAR * rv['r_min']:g}): random starts lie at least "
                            f"{FAR:g} turn radii from the point", rv["box"])
    if (tr["count"] or rv["edge_members"]) and tr["side"] is None:
        raise ScenarioError(src, "traffic.side", "a positive length (traffic or edge members)")
    if tr["count"] and tr["speed"] is None:
        raise ScenarioError(src, "traffic.speed", "a positive speed (traffic.count is set)")
    if c.given["avoidance"]["method"] != "none":
        if c.given["uav"]["sensor_range"] is None:
            raise ScenarioError(src, "uav.sensor_range",
                                "a positive length (an avoidance law needs it)")
        check_avoidance(c, src)
    check_behaviours(c, src)
    ids = [m["id"] for m in c.given["members"] if m["id"] is not None]
    if len(ids) != len(set(ids)):
        raise ScenarioError(src, "members", "distinct ids", ids)


def _starts(sc: Scenario, rng: np.random.Generator) -> list[tuple[int | None, np.ndarray,
                                                                   float, float]]:
    """(id, position, heading, speed) of every member; ``rng``: the ``members`` stream."""
    rv, tr = sc.si["rendezvous"], sc.si["traffic"]
    point = np.asarray(rv["point"], dtype=float)
    v0 = rv["speed"] or 0.5 * (rv["v_min"] + rv["v_max"])
    out = [(m["id"], np.asarray(m["pos"], dtype=float), m["heading"], m["speed"] or v0)
           for m in sc.si["members"]]
    for _ in range(rv["random_members"]):
        while True:
            p = point + rng.uniform(-0.5, 0.5, 2) * rv["box"]
            if np.hypot(*(p - point)) >= FAR * rv["r_min"]:
                break
        out.append((None, p, float(rng.uniform(-math.pi, math.pi)), v0))
    if rv["edge_members"]:
        h = 0.5 * tr["side"]
        for edge in range(4):
            a = float(rng.uniform(-h, h))
            p = point + np.array({0: (-h, a), 1: (h, a), 2: (a, -h), 3: (a, h)}[edge])
            out.append((None, p, math.atan2(*(point - p)[::-1]), v0))
    return out


def _member_ids(given: list[int | None]) -> list[int]:
    """The ids as given, and for members without one the lowest positive ids no
    member was given, in order.

    >>> _member_ids([None, 1, None])
    [2, 1, 3]
    """
    taken = {u for u in given if u is not None}
    free = (k for k in range(1, len(given) + len(taken) + 1) if k not in taken)
    return [u if u is not None else next(free) for u in given]


def build(sc: Scenario) -> Built:
    """Assemble the world of a rendezvous scenario."""
    si = sc.si
    rv, tr, av = si["rendezvous"], si["traffic"], si["avoidance"]
    world = World(dt=sc.dt, seed=sc.seed, model=Kinematic2D())
    sensor = si["uav"]["sensor_range"] or 1.0
    members = []
    starts = _starts(sc, world.rng.get("members"))
    ids = _member_ids([u for u, *_ in starts])
    for uid, (_, p, psi, v) in zip(ids, starts, strict=True):
        s = world.spawn(id=uid, pos=np.array([p[0], p[1], 0.0]), heading=psi, speed=v,
                        turn_rate_max=v / rv["r_min"], sensor_range=sensor)
        members.append(int(world.fleet.ids[s]))
    point = MovingPoint(np.asarray(rv["point"], dtype=float), rv["point_speed"],
                        rv["point_heading"], rv["point_turn_rate"])
    group = Rendezvous(
        tuple(members), point, protocol=rv["protocol"], gain=rv["gain"], v_min=rv["v_min"],
        v_max=rv["v_max"], r_min=rv["r_min"], radius=rv["radius"],
        comm_range=rv["comm_range"], homing_gain=rv["homing_gain"],
        sample_every=si["trace"]["sample_every"], path=rv["path"],
    )
    if av["method"] != "none":
        world.add_behaviour(Avoidance(make_law(si)))
    add_behaviours(world, si, sc.source)
    group.install(world)
    group.join(world)
    world.add_behaviour(Homing(planar=True))  # the traffic flies to its destinations
    traffic = None
    if tr["count"]:
        traffic = CrossTraffic(tr["count"], np.asarray(rv["point"], dtype=float), tr["side"],
                               tr["speed"], tr["turn_rate_max"], sensor)
        traffic.attach(world)
    member_ids = np.array(members, dtype=np.int64)
    near = None
    if si["metrics"]["near_miss"] is not None:
        def member_and_traffic(world: World, a: np.ndarray, b: np.ndarray) -> np.ndarray:
            ids = world.fleet.ids
            return np.isin(ids[a], member_ids) != np.isin(ids[b], member_ids)

        near = NearMissMonitor(si["metrics"]["near_miss"], select=member_and_traffic)
        world.add_hook(near)

    def everyone_arrived(world: World, t: float) -> None:
        if len(group.arrivals) == len(members):  # the traffic alone is of no interest
            world.stop()

    world.add_hook(everyone_arrived, after_decide=True)

    def summary() -> dict[str, Any]:
        t = [a.t for a in group.arrivals]
        eta0 = np.array(list(group.eta0.values()))
        done = len(t) == len(members)
        return {
            "members": len(members),
            "arrived": len(t),
            "rendezvous_time_s": max(t) if done else math.nan,
            "first_arrival_s": min(t) if t else math.nan,
            "arrival_spread_s": group.spread if done else math.nan,
            "eta_spread_start_s": float(eta0.max() - eta0.min()),
            "eta_start_mean_s": float(eta0.mean()),
            "eta_converged_s": group.converged_at,
            "wanderers": len(group.wandered),
            "near_misses": near.count if near is not None else 0,
            "conflicts": world.trace.count("conflict"),
            "traffic_spawned": traffic.spawned if traffic is not None else 0,
        }

    return Built(world=world, until=si["scenario"]["duration"], summary=summary)


def _estimate(sc: Scenario) -> budget.Estimate:
    """UAV-ticks and memory of a rendezvous run (:mod:`desim.scenarios.budget`)."""
    rv, tr = sc.si["rendezvous"], sc.si["traffic"]
    members = len(sc.si["members"]) + rv["random_members"] + 4 * bool(rv["edge_members"])
    n = members + tr["count"]
    duration, dt = sc.si["scenario"]["duration"], sc.dt
    n_ticks = budget.ticks(duration, dt)
    every = sc.si["trace"]["sample_every"]
    eta_rows = budget.samples(members, duration, every)  # one eta row per member sample
    key = "traffic.count" if tr["count"] > members else "rendezvous.random_members"
    return budget.Estimate(
        work=n * n_ticks * (1 + members),  # the consensus: every member hears every member
        memory=budget.memory(n, eta_rows + 4 * n, budget.samples(n, duration, every)),
        work_key=budget.driver(n, n_ticks, key, "scenario.duration", dt),
        memory_key=budget.memory_driver(n, key, "scenario.duration", every))


KIND = register(Kind("rendezvous", SCHEMA, build, _validate,
                     doc="a group meeting at a point by ETA consensus (Ch. 6)",
                     estimate=_estimate))
