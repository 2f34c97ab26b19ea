"""Scenario kind ``search_prosecute``: the mission of Ch. 4 (global) and Ch. 5 (limited radio)."""

from __future__ import annotations

import inspect
import math
from typing import Any

import numpy as np

from desim.agents.behaviours.avoidance import Avoidance
from desim.agents.coalition import ALGORITHMS, solve_global
from desim.agents.mission.prosecution import Prosecution
from desim.agents.mission.protocol import Mission, Timing
from desim.agents.mission.search import RandomSearch
from desim.agents.mission.state import COMMITTED, HOLD, STRIKE, TRACK, attach_mission_columns
from desim.agents.targets import MOTIONS, Region, Targets
from desim.agents.vehicles import Kinematic2D
from desim.errors import ScenarioError
from desim.metrics import NearMissMonitor
from desim.network.radio import Radio
from desim.scenarios import budget
from desim.scenarios import radio as radio_models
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

#: ``avoidance.stand_on``: the mission phases whose UAVs keep their course.
STAND_ON = {"none": (), "striking": (STRIKE, TRACK), "busy": (HOLD, COMMITTED, STRIKE, TRACK)}

SCHEMA = {
    "scenario": scenario_section(dt=0.1, duration=True),
    "units": UNITS,
    "region": Section({"size": Field("lengths", REQUIRED, positive=True, length=(2,),
                                     doc="[width, height] of the region [0, w] x [0, h]"),
                       "margin": Field("length", 0.0, nonnegative=True,
                                       doc="a moving target whose course reaches the boundary "
                                           "within this distance is watched before a "
                                           "request (5.5.3)")},
                      required=True),
    "network": Section(
        {
            "mode": Field("str", "global", choices=("global", "limited"),
                          doc="global: all-to-all, one hop (Ch. 4); limited: unit disk (Ch. 5)"),
            "comm_range": Field("length", None, positive=True, doc="communication range"),
            "hmax": Field("int", 1, positive=True, doc="hop limit of every flood"),
            "hop_delay": Field("time", 0.0, nonnegative=True, doc="delay per hop, s"),
            "window": Field("time", 0.1, nonnegative=True,
                            doc="s a member waits after first hearing a request"),
            "decide": Field("time", 0.0, nonnegative=True,
                            doc="s the leader takes to decide"),
            "retry": Field("time", 5.0, positive=True,
                           doc="s before an infeasible request is repeated"),
            "loss": Field("float", 0.0, nonnegative=True, maximum=1.0,
                          doc="drop probability of each delivered copy"),
            "update_every": Field("time", 1.0, positive=True,
                                  doc="s between target updates on a manoeuvring target"),
            **radio_models.FIELDS,
        },
    ),
    "coalition": Section({
        "algorithm": Field("str", "ptcfa", choices=tuple(sorted(ALGORITHMS)),
                           doc="coalition formation algorithm; pso with stationary "
                               "targets plans the whole mission at once (4.4)"),
        "pso_iterations": Field("int", 5000, positive=True,
                                doc="iterations of the global PSO (Algorithm 4.4)"),
        "confirm": Field("bool", False,
                         doc="members acknowledge the decision and the leader confirms, "
                             "re-plans or cancels before the go-ahead, and members strike "
                             "only when the coalition is assembled (not the thesis' "
                             "protocol; docs/COALITION.md)"),
    }),
    "uav": Section(
        {
            "speed": Field("speed", None, positive=True, doc="default speed of [[uavs]]"),
            "r_min": Field("length", None, positive=True, doc="minimum turn radius"),
            "turn_rate_max_deg": Field("rate", None, positive=True,
                                       doc="maximum turn rate (instead of r_min), deg/s"),
            "sensor_range": Field("length", REQUIRED, positive=True, doc="sensor range"),
            "heading_gain": Field("float", 1.0, positive=True, doc="k of Eq. 4.7, 1/s"),
        },
        required=True,
    ),
    "uavs": TableArray(
        {
            "id": Field("int", REQUIRED, positive=True, doc="UAV id = token number"),
            "pos": Field("lengths", REQUIRED, length=(2,), doc="start position [x, y]"),
            "heading_deg": Field("angle", 0.0, doc="start heading"),
            "speed": Field("speed", None, positive=True, doc="speed (default uav.speed)"),
            "resources": Field("floats", REQUIRED, nonnegative=True, doc="resource vector"),
        },
    ),
    "targets": TableArray(
        {
            "id": Field("int", REQUIRED, positive=True, doc="target id"),
            "pos": Field("lengths", REQUIRED, length=(2,), doc="position [x, y]"),
            "motion": Field("str", "stationary", choices=tuple(MOTIONS), doc="target motion"),
            "speed": Field("speed", 0.0, nonnegative=True, doc="speed"),
            "heading_deg": Field("angle", 0.0, doc="heading"),
            "requires": Field("floats", REQUIRED, nonnegative=True, doc="requirement vector"),
        },
    ),
    "random": Section(
        {
            "uavs": Field("int", None, positive=True, doc="number of random UAVs"),
            "targets": Field("int", None, positive=True, doc="number of random targets"),
            "resource_types": Field("int", 3, positive=True, doc="resource types"),
            "max_required": Field("int", 3, nonnegative=True,
                                  doc="each required quantity uniform in 0..max (4.5.2)"),
            "speed_min": Field("speed", None, positive=True, doc="UAV speeds uniform from"),
            "speed_max": Field("speed", None, positive=True, doc="... to (default uav.speed)"),
            "motion": Field("str", "stationary", choices=tuple(MOTIONS), doc="target motion"),
            "target_speed": Field("speed", 0.0, nonnegative=True,
                                  doc="target speed (the lower end with target_speed_max)"),
            "target_speed_max": Field("speed", None, nonnegative=True,
                                      doc="target speeds uniform up to this (5.5.3)"),
            "top_up": Field("bool", True,
                            doc="add the fleet's shortfall of each resource type to a random "
                                "UAV, so that its totals cover every target (ours: 4.5.2 has "
                                "no top-up and scores such a mission incomplete)"),
        },
        doc="a random instance (4.5.2, 5.5.3) drawn from the seed",
    ),
    "avoidance": avoidance_section(
        default="none",
        doc="collision avoidance among the UAVs, above prosecution and search (6.3)",
        fixed={"stand_on": Field("str", "none", choices=tuple(STAND_ON),
                                 doc="who keeps its course while the others avoid it: none "
                                     "(everyone avoids, the thesis' priority), striking "
                                     "(UAVs on their strike path) or busy (also those "
                                     "holding or committed for a coalition)")},
        allow=planar_law_without_destinations,
        section_doc="collision avoidance among the UAVs (6.3); they sense each other within "
                    "uav.sensor_range",
    ),
    "metrics": Section(
        {"near_miss": Field("length", None, positive=True,
                            doc="near-miss radius between two UAVs (counted when set)")},
    ),
    "trace": Section(
        {
            **TRACE.fields,
            "network": Field(
                "bool", True,
                doc="trace the network's rows per copy (send, recv, relay, drop); false "
                    "keeps every other event and the summary's message counts in a far "
                    "smaller trace"),
        },
        doc=TRACE.doc,
    ),
    "behaviours": BEHAVIOURS_SLOT,
}


def _validate(c: Checked, src: str) -> None:
    check_avoidance(c, src)
    check_behaviours(c, src)
    g = c.given
    net, uav, rnd = g["network"], g["uav"], g["random"]
    radio_models.validate(c, src)
    dt = c.si["scenario"]["dt"]
    if c.si["network"]["update_every"] < dt:  # a flood per update: below a tick, without end
        raise ScenarioError(src, "network.update_every", f"a period of at least scenario.dt "
                            f"({dt:g} s): a target moves once a tick, so updates sent "
                            "faster repeat its position", net["update_every"])
    if c.si["network"]["retry"] < dt:  # with no window nor decision time, a request per retry
        raise ScenarioError(src, "network.retry", f"a period of at least scenario.dt "
                            f"({dt:g} s): a leader asks again at most once a tick",
                            net["retry"])
    if net["mode"] == "limited" and net["comm_range"] is None and net["link"] == "unit_disk":
        raise ScenarioError(src, "network.comm_range",
                            'a positive length (network.mode = "limited" needs it)')
    if (uav["r_min"] is None) == (uav["turn_rate_max_deg"] is None):
        raise ScenarioError(src, "uav.r_min", "exactly one of uav.r_min and uav.turn_rate_max_deg",
                            uav["r_min"] if uav["r_min"] is not None else ScenarioError._MISSING)
    random_mode = rnd["uavs"] is not None or rnd["targets"] is not None
    if random_mode:
        for key in ("uavs", "targets"):
            if rnd[key] is None:
                raise ScenarioError(src, f"random.{key}", "a positive integer with random.*")
            if g[key]:
                raise ScenarioError(src, key, f"no [[{key}]] tables with a [random] section",
                                    "a table")
    elif not g["uavs"] or not g["targets"]:
        key = "uavs" if not g["uavs"] else "targets"
        raise ScenarioError(src, key, f"at least one [[{key}]] table (or a [random] section)")
    if uav["speed"] is None and (random_mode or any(u["speed"] is None for u in g["uavs"])):
        raise ScenarioError(src, "uav.speed", "a positive speed (some UAV has none of its own)")
    for name in ("uavs", "targets"):
        seen: dict[int, int] = {}
        for k, item in enumerate(g[name]):
            if item["id"] in seen:
                raise ScenarioError(src, f"{name}[{k}].id",
                                    f"an id not used by {name}[{seen[item['id']]}]", item["id"])
            seen[item["id"]] = k
    if not random_mode:  # one resource type count for every vector (4.1)
        lengths = [(f"uavs[{k}].resources", u["resources"]) for k, u in enumerate(g["uavs"])]
        lengths += [(f"targets[{k}].requires", t["requires"])
                    for k, t in enumerate(g["targets"])]
        key0, first = lengths[0]
        for key, vec in lengths:
            if not vec:
                raise ScenarioError(src, key, "a list of at least one quantity per resource "
                                    "type", vec)
            if len(vec) != len(first):
                raise ScenarioError(src, key, f"{len(first)} quantities, one per resource type "
                                    f"(as {key0})", vec)
        for k, t in enumerate(g["targets"]):
            if not sum(t["requires"]) > 0:
                raise ScenarioError(src, f"targets[{k}].requires",
                                    "a requirement with some quantity above 0", t["requires"])
    if (rnd["speed_min"] is not None and rnd["speed_max"] is not None
            and rnd["speed_min"] > rnd["speed_max"]):
        raise ScenarioError(src, "random.speed_min", f"at most random.speed_max "
                            f"({rnd['speed_max']:g})", rnd["speed_min"])
    if (rnd["target_speed_max"] is not None
            and rnd["target_speed"] > rnd["target_speed_max"]):
        raise ScenarioError(src, "random.target_speed", f"at most random.target_speed_max "
                            f"({rnd['target_speed_max']:g})", rnd["target_speed"])
    w, h = g["region"]["size"]
    for name in ("uavs", "targets"):
        for k, item in enumerate(g[name]):
            x, y = item["pos"]
            if not (0 <= x <= w and 0 <= y <= h):
                raise ScenarioError(src, f"{name}[{k}].pos", f"a point in [0, {w:g}] x [0, {h:g}]",
                                    item["pos"])


def _random_instance(sc: Scenario, rng: np.random.Generator) -> tuple[list, list]:
    """UAVs and targets of 4.5.2: requirements uniform in 0..3 per type, UAV resources
    uniform in 0..targets/2 per type, then (``random.top_up``, ours) topped up so that the
    fleet's totals cover every target. The draws are the same either way, so a seed gives
    the same positions with and without the top-up."""
    si = sc.si
    rnd, w, h = si["random"], *si["region"]["size"]
    n_u, n_t, m = rnd["uavs"], rnd["targets"], rnd["resource_types"]
    req = rng.integers(0, rnd["max_required"] + 1, size=(n_t, m)).astype(float)
    empty = req.sum(axis=1) == 0
    req[empty, rng.integers(0, m, size=int(empty.sum()))] = 1.0
    res = rng.integers(0, n_t // 2 + 1, size=(n_u, m)).astype(float)
    short = np.maximum(req.sum(axis=0) - res.sum(axis=0), 0.0)
    for p in np.flatnonzero(short):  # top-up: the totals must cover the targets
        who = rng.integers(0, n_u)
        if rnd["top_up"]:
            res[who, p] += short[p]
    v_max = rnd["speed_max"] or si["uav"]["speed"]
    v_min = rnd["speed_min"] or v_max
    uavs = [{"id": i + 1, "pos": [float(rng.uniform(0, w)), float(rng.uniform(0, h))],
             "heading": float(rng.uniform(-math.pi, math.pi)),
             "speed": float(rng.uniform(v_min, v_max)), "resources": res[i].tolist()}
            for i in range(n_u)]
    t_lo = rnd["target_speed"]
    t_hi = rnd["target_speed_max"] if rnd["target_speed_max"] is not None else t_lo
    targets = [{"id": j + 1, "pos": [float(rng.uniform(0, w)), float(rng.uniform(0, h))],
                "motion": rnd["motion"], "speed": float(rng.uniform(t_lo, t_hi)),
                "heading": float(rng.uniform(-math.pi, math.pi)), "requires": req[j].tolist()}
               for j in range(n_t)]
    return uavs, targets


def build(sc: Scenario) -> Built:
    """Assemble a search-and-prosecute world."""
    si = sc.si
    world = World(dt=sc.dt, seed=sc.seed, model=Kinematic2D())
    if si["random"]["uavs"] is not None:
        uavs, tgts = _random_instance(sc, world.rng.get("spawn"))
    else:
        uavs, tgts = si["uavs"], si["targets"]
    n_res = max(len(u["resources"]) for u in uavs)
    n_res = max(n_res, max(len(t["requires"]) for t in tgts))
    attach_mission_columns(world.fleet, n_res)
    u = si["uav"]
    for spec in uavs:
        v = spec["speed"] or u["speed"]
        rate = u["turn_rate_max"] if u["r_min"] is None else v / u["r_min"]
        res = np.zeros(n_res)
        res[: len(spec["resources"])] = spec["resources"]
        world.spawn(id=spec["id"], pos=[*spec["pos"], 0.0], heading=spec["heading"], speed=v,
                    turn_rate_max=rate, sensor_range=u["sensor_range"], resources=res,
                    trace_data={"resources": res.tolist()})
    w, h = si["region"]["size"]
    region = Region(0.0, 0.0, w, h)
    req = np.zeros((len(tgts), n_res))
    for k, t in enumerate(tgts):
        req[k, : len(t["requires"])] = t["requires"]
    targets = Targets([t["id"] for t in tgts], [t["pos"] for t in tgts],
                      [MOTIONS[t["motion"]] for t in tgts], [t["speed"] for t in tgts],
                      [t["heading"] for t in tgts], req, region, rng=world.rng.get("targets"))
    net = si["network"]
    glob = net["mode"] == "global"
    radio = Radio(world.env, world.fleet, mode=net["mode"],
                  comm_range=math.inf if glob else net["comm_range"],
                  hop_delay=net["hop_delay"], hmax=1 if glob else net["hmax"], loss=net["loss"],
                  seed=world.rng.get("network"), trace=world.trace,
                  trace_copies=si["trace"]["network"], **radio_models.radio_options(net, world))
    if not glob:  # the link log only changes with positions in limited mode
        world.add_hook(lambda wd, t: radio.on_tick(t))
    timing = Timing(hmax=1 if glob else net["hmax"], hop_delay=net["hop_delay"],
                    window=net["window"], decide=net["decide"], retry=net["retry"],
                    update_every=net["update_every"], confirm=si["coalition"]["confirm"])
    mission = Mission(world, radio, targets, si["coalition"]["algorithm"], timing,
                      world.rng.get("coalition"), margin=si["region"]["margin"])
    mission.attach()
    if si["coalition"]["algorithm"] == "pso" and all(t["motion"] == "stationary" for t in tgts):
        mission.plan_globally(max_iter=si["coalition"]["pso_iterations"])
    world.add_behaviour(Prosecution())
    world.add_behaviour(RandomSearch(region, world.rng.get("search"), gain=u["heading_gain"]))
    av = si["avoidance"]
    watch = av["method"] != "none" or si["metrics"]["near_miss"] is not None
    if watch:
        world.fleet.add_column("group", (), np.int64, -1)
        world.add_hook(_strike_groups if av["stand_on"] == "none" else
                       lambda wd, t, keep=STAND_ON[av["stand_on"]]: _stand_on_groups(wd, t, keep))
    if av["method"] != "none":
        world.add_behaviour(Avoidance(make_law(si)))
    add_behaviours(world, si, sc.source)
    near = None
    if si["metrics"]["near_miss"] is not None:
        near = NearMissMonitor(si["metrics"]["near_miss"], select=_other_groups)
        world.add_hook(near)
    duration = si["scenario"]["duration"]
    instance = _instance(uavs, tgts, u, net, glob, (w, h))

    def summary() -> dict[str, Any]:
        out = mission.summary(duration)
        out["instance"] = instance
        stats, drops = radio.stats(), radio.drops()
        # the counters equal the counts of the trace's rows (tested), trace or not
        out["messages_sent"] = stats["origin_transmissions"]
        out["messages_relayed"] = stats["relays"]
        for reason in ("duplicate", "ttl", "not_invariant", "out_of_range", "lost", "failed"):
            out[f"dropped_{reason}"] = int(drops.get(reason, 0))
        out.update(radio_models.mac_summary(radio, net))
        out["uavs"] = len(uavs)
        if near is not None:  # only when metrics.near_miss is set
            out["near_misses"] = near.count
        out["conflicts"] = world.trace.count("conflict")
        return out

    return Built(world=world, until=duration, summary=summary)



def _instance(uavs: list, tgts: list, u: dict, net: dict, glob: bool,
              size: tuple[float, float]) -> dict[str, Any]:
    """What the run was given, drawn or not (SI): ``summary.json``'s ``instance``."""
    def speed(spec: dict) -> float:
        return float(spec["speed"] or u["speed"])

    return {
        "region": [float(size[0]), float(size[1])],
        "uavs": [{"id": int(x["id"]), "pos": [float(v) for v in x["pos"]],
                  "heading": float(x["heading"]), "speed": speed(x),
                  "resources": [float(v) for v in x["resources"]]} for x in uavs],
        "targets": [{"id": int(t["id"]), "pos": [float(v) for v in t["pos"]],
                     "motion": t["motion"], "speed": float(t["speed"]),
                     "heading": float(t["heading"]),
                     "requires": [float(v) for v in t["requires"]]} for t in tgts],
        "radio": {"mode": net["mode"], "comm_range": None if glob else net["comm_range"],
                  "hmax": 1 if glob else net["hmax"], "hop_delay": net["hop_delay"],
                  "loss": net["loss"]},
    }


def _strike_groups(world: World, t: float) -> None:
    """Members of one coalition, committed to or striking one target, do not avoid one
    another (they converge on it together, as a rendezvous group does, 6.1)."""
    f = world.fleet
    s = f.live()
    busy = np.isin(f.phase[s], (COMMITTED, STRIKE, TRACK)) & (f.task[s] >= 0)
    f.group[s] = np.where(busy, f.task[s], -1)


def _stand_on_groups(world: World, t: float, phases: tuple[int, ...]) -> None:
    """:func:`_strike_groups`, and UAVs in ``phases`` do not deviate (they stand on)."""
    _strike_groups(world, t)
    f = world.fleet
    s = f.live()
    f.cooperative[s] = ~np.isin(f.phase[s], phases)


def _other_groups(world: World, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Near-miss pairs (fleet slots) that count: not two members striking one target together."""
    g_a, g_b = world.fleet.group[a], world.fleet.group[b]
    return (g_a < 0) | (g_a != g_b)


def _estimate(sc: Scenario) -> budget.Estimate:
    """Memory of the fleet and, for the global PSO, its work; the duration is an upper
    bound, watched while the mission runs (:func:`desim.scenarios.budget.guard`)."""
    rnd = sc.si["random"]
    n = rnd["uavs"] if rnd["uavs"] is not None else len(sc.si["uavs"])
    m = rnd["targets"] if rnd["targets"] is not None else len(sc.si["targets"])
    co = sc.si["coalition"]
    work = 0.0
    if co["algorithm"] == "pso":
        swarm = inspect.signature(solve_global).parameters["swarm"].default
        work = co["pso_iterations"] * swarm * m * n  # particle evaluations, each O(m n)
    key = "random.uavs" if rnd["uavs"] is not None else "uavs"
    worst = n * budget.ticks(sc.si["scenario"]["duration"], sc.dt)
    return budget.Estimate(
        work=work, memory=budget.memory(n + m, 100 * (n + m), 0.0),
        work_key="coalition.pso_iterations" if work else "scenario.duration",
        memory_key=key, bounded=not work, worst=worst)


KIND = register(Kind("search_prosecute", SCHEMA, build, _validate,
                     doc="search and prosecute with coalitions (Ch. 4-5)",
                     estimate=_estimate))
