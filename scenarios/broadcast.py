"""Scenario kind ``broadcast``: flooding studies without a mission (thesis 5.2).

UAVs fly straight at constant velocity; scheduled UAVs flood messages over the
radio of ``[network]``; the trace records every ``send``, ``recv``, ``relay``
and ``drop``. For studies of ``hmax``, ``hop_delay``, range, loss and failures
on their own.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from desim.agents.vehicles import Kinematic2D, Kinematic3D
from desim.errors import ScenarioError
from desim.jit import load as load_numba
from desim.network.messages import MESSAGE_TYPES, make_message
from desim.network.radio import Radio
from desim.scenarios import budget
from desim.scenarios import radio as radio_models
from desim.scenarios.common import (
    BEHAVIOURS_SLOT,
    TRACE,
    UNITS,
    add_behaviours,
    check_behaviours,
    scenario_section,
)
from desim.scenarios.kinds import Built, Kind, register
from desim.scenarios.loader import Scenario
from desim.scenarios.schema import REQUIRED, Checked, Field, Section, TableArray
from desim.world import World

NETWORK = Section(
    {
        "mode": Field("str", "limited", choices=("limited", "global"),
                      doc="limited: unit-disk links; global: all pairs, one hop"),
        "comm_range": Field("length", None, positive=True,
                            doc="communication range (required when limited with the "
                                "unit-disk link)"),
        "hmax": Field("int", 1, positive=True, doc="hop limit of a flood (TTL)"),
        "hop_delay": Field("time", 0.0, nonnegative=True, doc="delay per hop, s"),
        "loss": Field("float", 0.0, nonnegative=True, maximum=1.0,
                      doc="drop probability of each delivered copy"),
        **radio_models.FIELDS,
    },
    doc="the radio (5.2.1)",
    required=True,
)

SCHEMA = {
    "scenario": scenario_section(dt=0.1, duration=True),
    "units": UNITS,
    "network": NETWORK,
    "uavs": TableArray(
        {
            "id": Field("int", REQUIRED, nonnegative=True, doc="UAV id"),
            "pos": Field("lengths", REQUIRED, length=(2, 3), doc="start position [x, y(, z)]"),
            "heading_deg": Field("angle", 0.0, doc="heading, counter-clockwise from +x"),
            "climb_deg": Field("angle", 0.0, doc="flight-path angle above the horizontal"),
            "speed": Field("speed", 0.0, nonnegative=True, doc="constant speed"),
            "turn_rate_max_deg": Field("rate", 0.0, nonnegative=True,
                                       doc="turn-rate limit, deg/s (0: straight whatever a "
                                           "[[behaviours]] entry commands)"),
        },
        doc="the UAVs, flying straight unless a [[behaviours]] entry steers them",
        required=True,
    ),
    "broadcasts": TableArray(
        {
            "t": Field("time", REQUIRED, nonnegative=True, doc="when, s"),
            "uav": Field("int", REQUIRED, nonnegative=True, doc="the origin's id"),
            "mtype": Field("str", "request", choices=tuple(MESSAGE_TYPES), doc="message type"),
            "go_ahead_after": Field("time", REQUIRED, nonnegative=True,
                                    doc="go-ahead time after t, s (relay logs clear then)"),
            "hmax": Field("int", None, positive=True, doc="hop limit (default network.hmax)"),
            "target": Field("int", 0, nonnegative=True, doc="target id carried"),
        },
        doc="who floods what, when",
    ),
    "failures": TableArray(
        {
            "uav": Field("int", REQUIRED, nonnegative=True, doc="UAV id"),
            "t": Field("time", REQUIRED, nonnegative=True, doc="failure time, s"),
        },
        doc="UAVs that fail (neither send nor receive from then on)",
    ),
    "trace": TRACE,
    "behaviours": BEHAVIOURS_SLOT,
}


def _validate(c: Checked, src: str) -> None:
    check_behaviours(c, src)
    if not c.given["uavs"]:
        raise ScenarioError(src, "uavs", "at least one [[uavs]] table", c.given["uavs"])
    net = c.given["network"]
    radio_models.validate(c, src)
    if net["mode"] == "limited" and net["comm_range"] is None and net["link"] == "unit_disk":
        raise ScenarioError(src, "network.comm_range",
                            'a positive length (network.mode = "limited" needs it)')
    ids: dict[int, int] = {}
    for k, u in enumerate(c.given["uavs"]):
        if u["id"] in ids:
            raise ScenarioError(src, f"uavs[{k}].id",
                                f"an id not used by uavs[{ids[u['id']]}]", u["id"])
        ids[u["id"]] = k
    duration = c.given["scenario"]["duration"]
    for name in ("broadcasts", "failures"):
        for k, b in enumerate(c.given[name]):
            if b["uav"] not in ids:
                raise ScenarioError(src, f"{name}[{k}].uav", "the id of one of the [[uavs]]",
                                    b["uav"])
            if b["t"] > duration:
                raise ScenarioError(src, f"{name}[{k}].t",
                                    f"a time within scenario.duration ({duration:g} s)", b["t"])
    uavs = c.si["uavs"]
    radio_models.warn_unreachable(c, src, np.array([[*u["pos"], 0.0][:3] for u in uavs]),
                                  moving=any(u["speed"] > 0 for u in uavs))


#: Frames (UAVs x floods) from which a broadcast over a contending MAC loads Numba
#: before its run. Each UAV sends each flood's copy at most once, so a study has
#: at most that many frames. Each frame makes a few compiled calls (its receivers,
#: carrier sense, the links' invariance), which as Python cost about 0.3 ms a
#: frame against about 10 us compiled; some 2,000 frames then cost what Numba's
#: import and set-up do (about 0.55 s), and larger studies would only lose the
#: interpreted budget of :mod:`desim.jit` before it loads Numba anyway
#: (docs/RESULTS.md, "Cost of the contending MAC"). Smaller ones keep to it.
COMPILED_FRAMES = 2000


def at_rest(si: dict[str, Any]) -> bool:
    """Whether a broadcast study's fleet never moves (its SI values): every UAV's speed
    is zero and no behaviour flies one. Its radio then computes its links once
    (:class:`~desim.network.adjacency.StaticLinks`)."""
    return not si["behaviours"] and all(u["speed"] == 0 for u in si["uavs"])


def compiled_from_start(si: dict[str, Any]) -> bool:
    """Whether a broadcast study (its SI values) should load Numba before it runs: a
    contending MAC over a range-limited network (in global mode a frame makes no
    compiled call; nor does it over the unit disk with a fleet at rest, whose links
    are computed once) and at least :data:`COMPILED_FRAMES` frames at most."""
    net = si["network"]
    if net["link"] == "unit_disk" and at_rest(si):
        return False
    return (net["mac"] != "ideal" and net["mode"] == "limited"
            and len(si["uavs"]) * len(si["broadcasts"]) >= COMPILED_FRAMES)


def _message(mtype: str, origin: int, go_ahead: float, hmax: int | None, target: int):
    extra: dict[str, Any] = {"target": target}
    if mtype == "proposal":
        extra["leader"] = origin
    return make_message(mtype, origin=origin, go_ahead=go_ahead, hmax=hmax, **extra)


def build(sc: Scenario) -> Built:
    """Assemble the world of a broadcast study."""
    si = sc.si
    three_d = any(len(u["pos"]) == 3 or u["climb"] for u in si["uavs"])
    world = World(dt=sc.dt, seed=sc.seed, model=Kinematic3D() if three_d else Kinematic2D())
    for u in si["uavs"]:
        p = [*u["pos"], 0.0][:3]
        h, g, v = u["heading"], u["climb"], u["speed"]
        vel = [v * math.cos(g) * math.cos(h), v * math.cos(g) * math.sin(h), v * math.sin(g)]
        world.spawn(id=u["id"], pos=p, heading=h, speed=v, vel=vel,
                    turn_rate_max=u["turn_rate_max"], sensor_range=0.0)
    net = si["network"]
    radio = Radio(
        world.env, world.fleet, mode=net["mode"],
        comm_range=net["comm_range"] if net["comm_range"] is not None else math.inf,
        hop_delay=net["hop_delay"], hmax=net["hmax"], loss=net["loss"],
        failures=[(f["uav"], f["t"]) for f in si["failures"]],
        seed=world.rng.get("network"), trace=world.trace, static=at_rest(si),
        **radio_models.radio_options(net, world),
    )
    world.add_hook(lambda w, t: radio.on_tick(t))
    add_behaviours(world, si, sc.source)
    if compiled_from_start(si):
        load_numba()

    def flood(b: dict[str, Any]):
        yield world.env.timeout(b["t"])
        radio.broadcast(b["uav"], _message(b["mtype"], b["uav"], b["t"] + b["go_ahead_after"],
                                           b["hmax"], b["target"]))

    for b in si["broadcasts"]:
        world.env.process(flood(b))

    def summary() -> dict[str, Any]:
        drops = radio.drops()  # equal to the drop rows' reasons (tests/test_mission.py)
        reach, latency = _reach_latency(world.trace.to_arrow())
        out: dict[str, Any] = {k: v for k, v in radio.stats().items() if k != "dropped"}
        out.update({
            "uavs": len(si["uavs"]),
            "mean_reach": float(reach.mean()) if len(reach) else 0.0,  # receivers per flood
            "mean_latency_s": float(np.mean(latency)) if latency.size else float("nan"),
            "max_latency_s": float(np.max(latency)) if latency.size else float("nan"),
        })
        for reason in ("duplicate", "ttl", "not_invariant", "out_of_range", "lost", "failed"):
            out[f"dropped_{reason}"] = int(drops.get(reason, 0))
        out["dropped_total"] = int(sum(drops.values()))
        out.update(radio_models.mac_summary(radio, net))
        return out

    return Built(world=world, until=si["scenario"]["duration"], summary=summary)


def _reach_latency(table: Any) -> tuple[np.ndarray, np.ndarray]:
    """Receivers per flood and first-reception latencies, from a trace table.

    A UAV's first reception of a message is its earliest ``recv`` row of it (the
    origin's own aside); its latency is that time minus the origin's first
    ``send`` of the message (NaN without one), hop delays and relays included
    (Section 5.2.1).

    Parameters
    ----------
    table : pyarrow.Table
        The run's trace (:meth:`desim.trace.Trace.to_arrow`).

    Returns
    -------
    reach : ndarray of int64
        Per message that anyone received, ascending ``msg``: how many UAVs received it.
    latency : ndarray of float64, s
        Per (message, receiver), ascending ``msg`` then ``uav``: first-reception latency.
    """
    from desim.columns import equals_text, numpy_column  # Arrow's to_numpy imports pandas

    kind = table.column("kind")
    is_recv, is_send = equals_text(kind, "recv"), equals_text(kind, "send")
    t, uav, msg, origin = (numpy_column(table.column(c)) for c in ("t", "uav", "msg", "origin"))
    r = np.flatnonzero(is_recv & (uav != origin))
    r = r[np.lexsort((t[r], uav[r], msg[r]))]  # by message, receiver, then time
    new = np.ones(len(r), dtype=bool)
    new[1:] = (msg[r][1:] != msg[r][:-1]) | (uav[r][1:] != uav[r][:-1])
    first = r[new]  # the earliest reception of each (message, receiver)
    s = np.flatnonzero(is_send & (uav == origin))
    s = s[np.lexsort((t[s], msg[s]))]
    keep = np.ones(len(s), dtype=bool)
    keep[1:] = msg[s][1:] != msg[s][:-1]
    s = s[keep]  # the origin's first send of each message, ascending msg
    sent = np.full(len(first), np.nan)
    at = np.searchsorted(msg[s], msg[first])
    hit = at < len(s)
    hit[hit] = msg[s][at[hit]] == msg[first][hit]
    sent[hit] = t[s][at[hit]]
    latency = t[first] - sent
    _msgs, reach = np.unique(msg[first], return_counts=True)
    return reach, latency


def _estimate(sc: Scenario) -> budget.Estimate:
    """UAV-ticks and memory of a broadcast run (:mod:`desim.scenarios.budget`)."""
    n = len(sc.si["uavs"])
    duration, dt = sc.si["scenario"]["duration"], sc.dt
    n_ticks = budget.ticks(duration, dt)
    floods = len(sc.si["broadcasts"])
    copies = floods * n * min(n, 16)  # every UAV relays to its neighbours, once per flood
    every = sc.si["trace"]["sample_every"]
    state_rows = budget.samples(n, duration, every)
    return budget.Estimate(
        work=n * n_ticks + copies,
        memory=budget.memory(n, 3 * copies, state_rows),
        work_key=budget.driver(n, n_ticks, "uavs", "scenario.duration", dt),
        memory_key="broadcasts" if 3 * copies * budget.TRACE_ROW_BYTES > state_rows
        * budget.STATE_ROW_BYTES else budget.memory_driver(n, "uavs", "scenario.duration", every))


KIND = register(Kind("broadcast", SCHEMA, build, _validate,
                     doc="flooding over the radio without a mission (5.2)",
                     estimate=_estimate))
