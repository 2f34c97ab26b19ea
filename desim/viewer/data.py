"""What the run viewer page shows, gathered from a run folder into one JSON-able dict.

:func:`page_data` reads the run folder (:meth:`desim.runfolder.Run.read`) and
returns plain lists, numbers and base64 strings; the page's script
(``viewer.js``) draws from nothing else. The fleet samples travel as packed
little-endian arrays, one entry per sample in frame order:

* ``rows.x``, ``rows.y``, ``rows.z`` -- float32 positions (m);
* ``rows.angle`` -- int16 marker angle in degrees, clockwise from north (Plotly's
  ``marker.angle``), from the sampled heading;
* ``rows.mode`` -- uint8 index into ``modes``;
* ``rows.uav`` -- int32 UAV id; ``rows.prev`` -- int32 index of the same UAV's
  sample in the previous frame (-1 when it has none), so that a tail is a walk
  along ``prev``;
* ``offsets`` -- int32 start of each frame's samples (one more entry than frames).

A run with more samples than ``max_samples`` keeps every k-th sample time
(k the smallest that fits) and says so in ``notes``.
"""

from __future__ import annotations

import base64
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from desim.errors import RunFolderError
from desim.runfolder import STATES_FILE, Run

#: Samples (UAV x sample time) a page carries before it keeps only every k-th time.
MAX_SAMPLES = 200_000
#: Trace rows the page's table carries; the rest are counted in the notes.
MAX_TRACE_ROWS = 60_000
#: Messages whose floods the page can replay (the first by send time).
MAX_MESSAGES = 5_000
#: Kinds of the network rows (one message copy each); the others are "events".
NETWORK_KINDS = ("send", "recv", "relay", "drop")


def _b64(a: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def _num(v: Any) -> Any:
    """A JSON-safe scalar: NaN and infinities as None, numpy scalars as Python ones."""
    if v is None:
        return None
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return round(f, 4) if math.isfinite(f) else None
    return v


def _length_factor(params: dict[str, Any]) -> float:
    """Metres per length unit of the scenario file the run's parameters echo."""
    unit = (params.get("units") or {}).get("length", "m")
    if unit == "m":
        return 1.0
    from desim.scenarios.units import LENGTH

    return float(LENGTH.get(unit, 1.0))


def radio_ranges(summary: dict[str, Any]) -> dict[str, Any]:
    """Sensor range and radio range of a run, in metres.

    Parameters
    ----------
    summary : dict
        The run's ``summary.json``.

    Returns
    -------
    dict
        ``sensor_range``, ``comm_range`` (None unless the radio is limited) and
        ``radio_mode``.
    """
    params = summary.get("parameters") or {}
    scale = _length_factor(params)
    sensor = (params.get("uav") or {}).get("sensor_range")
    radio = (summary.get("instance") or {}).get("radio")
    if radio is not None:  # the instance records the radio in SI
        comm, mode = radio.get("comm_range"), radio.get("mode")
    else:
        net = params.get("network") or {}
        comm, mode = net.get("comm_range"), net.get("mode")
        comm = comm * scale if isinstance(comm, (int, float)) else None
    return {
        "sensor_range": sensor * scale if isinstance(sensor, (int, float)) else None,
        "comm_range": comm if mode == "limited" else None,
        "radio_mode": mode,
    }


def _frames(states: pd.DataFrame | None, max_samples: int) -> tuple[dict[str, Any], list[str]]:
    """The packed fleet samples (module notes) and what was left out."""
    notes: list[str] = []
    if states is None or not len(states):
        return {"n": 0, "t": [], "offsets": _b64(np.zeros(1), "<i4"), "rows": None,
                "modes": [], "three_d": False, "extent": None}, notes
    st = states
    times = np.sort(st["t"].unique())
    n_all = len(st)
    step = max(1, math.ceil(n_all / max_samples)) if max_samples > 0 else 1
    if step > 1:
        keep = times[::step]
        st = st[st["t"].isin(keep)]
        times = keep
        dt = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
        notes.append(f"downsampled: 1 in {step} sample times is shown ({len(times)} of "
                     f"{len(times) * step} frames, {dt:g} s apart; {len(st):,} of {n_all:,} "
                     f"UAV samples) to keep the page small and playing at 30 frames/s")
    st = st.sort_values(["t", "uav"], kind="stable").reset_index(drop=True)
    frame = np.searchsorted(times, st["t"].to_numpy())
    offsets = np.searchsorted(frame, np.arange(len(times) + 1))
    uav = st["uav"].to_numpy(np.int64)
    # index of the same UAV's sample one frame earlier
    order = np.lexsort((frame, uav))
    prev = np.full(len(st), -1, dtype=np.int64)
    same = (uav[order][1:] == uav[order][:-1]) & (frame[order][1:] == frame[order][:-1] + 1)
    prev[order[1:][same]] = order[:-1][same]
    mode = st["mode"]
    modes = [str(m) for m in (mode.cat.categories if isinstance(mode.dtype, pd.CategoricalDtype)
                              else pd.unique(mode.astype(str)))]
    codes = pd.Categorical(mode.astype(str), categories=modes).codes
    heading = st["heading"].to_numpy(float)
    angle = np.rint(np.mod(90.0 - np.degrees(heading), 360.0)).astype(np.int16)
    z = st["z"].to_numpy(float) if "z" in st else np.zeros(len(st))
    three_d = bool(len(z) and float(np.nanmax(z) - np.nanmin(z)) > 1e-6)
    x, y = st["x"].to_numpy(float), st["y"].to_numpy(float)
    rows = {"x": _b64(x, "<f4"), "y": _b64(y, "<f4"), "angle": _b64(angle, "<i2"),
            "mode": _b64(codes, "u1"), "uav": _b64(uav, "<i4"), "prev": _b64(prev, "<i4")}
    if three_d:
        rows["z"] = _b64(z, "<f4")
    extent = [float(np.nanmin(x)), float(np.nanmax(x)), float(np.nanmin(y)), float(np.nanmax(y))]
    if three_d:
        extent += [float(np.nanmin(z)), float(np.nanmax(z))]
    return {"n": len(st), "t": [round(float(v), 4) for v in times],
            "offsets": _b64(offsets, "<i4"), "rows": rows, "modes": modes,
            "three_d": three_d, "extent": extent, "uavs": len(np.unique(uav))}, notes


def run_targets(run: Run) -> list[dict[str, Any]]:
    """The targets whose place the run records, with their motion and fate.

    Parameters
    ----------
    run : Run

    Returns
    -------
    list of dict
        One per target of the run's ``instance`` (mission runs) or, for runs of
        older versions, of the scenario file: ``id``, ``x``, ``y`` (m), ``vx``,
        ``vy`` (m/s; zero unless its motion is constant), ``motion``,
        ``requires``, ``destroyed`` and ``detected`` (first detection) times
        (None when never).
    """
    summary = run.summary
    params = summary.get("parameters") or {}
    scale = _length_factor(params)
    inst = summary.get("instance") or {}
    placed = inst.get("targets")
    si = placed is not None
    if not placed:
        placed = params.get("targets") or []
    tr = run.trace
    dead = tr[tr["kind"] == "target_destroyed"]
    t_dead = dict(zip(dead["target"].astype(int), dead["t"].astype(float), strict=True))
    det = tr[tr["kind"] == "detect"]
    first_seen = det.groupby("target")["t"].min().to_dict() if len(det) else {}
    out = []
    for t in placed:
        if "pos" not in t:
            continue
        k = 1.0 if si else scale
        x, y = float(t["pos"][0]) * k, float(t["pos"][1]) * k
        speed = float(t.get("speed") or 0.0) * k
        motion = str(t.get("motion", "stationary"))
        h = float(t.get("heading") or 0.0)
        moving = motion == "constant" and speed > 0
        out.append({"id": int(t["id"]), "x": x, "y": y,
                    "vx": speed * math.cos(h) if moving else 0.0,
                    "vy": speed * math.sin(h) if moving else 0.0,
                    "motion": motion, "requires": t.get("requires"),
                    "destroyed": _num(t_dead.get(int(t["id"]))),
                    "detected": _num(first_seen.get(int(t["id"])))})
    return out


def target_position(target: dict[str, Any], t: float,
                    region: list[float] | None) -> tuple[float, float]:
    """Where a target of :func:`run_targets` is at ``t``: its constant motion, turned
    back at the region's edges, stopped once destroyed.

    >>> target_position({"x": 90.0, "y": 0.0, "vx": 10.0, "vy": 0.0, "destroyed": None},
    ...                 3.0, [100.0, 100.0])
    (80.0, 0.0)
    """
    stop = target["destroyed"]
    tt = max(0.0, t if stop is None else min(t, stop))
    x, y = target["x"] + target["vx"] * tt, target["y"] + target["vy"] * tt
    if region:
        x, y = _fold(x, region[0]), _fold(y, region[1])
    return x, y


def _fold(v: float, w: float) -> float:
    p = v % (2 * w)
    return 2 * w - p if p > w else p


def run_region(summary: dict[str, Any]) -> list[float] | None:
    """The region ``[width, height]`` (m) of a mission run, or None."""
    reg = (summary.get("instance") or {}).get("region")
    if isinstance(reg, list) and len(reg) == 2:
        return [float(reg[0]), float(reg[1])]
    return None


def floods(trace: pd.DataFrame, limit: int) -> tuple[list[dict[str, Any]], list[str]]:
    """Every flood, hop by hop, from the network rows of the trace.

    Returns one dict per message (its ``msg``, ``origin``, ``mtype``, send time
    ``t``, ``hmax``, ``hops``, ``reached``, ``accepted``; ``recv`` rows
    ``[t, uav, sender, hop]``, ``drop`` rows ``[t, uav, sender, hop, reason]``,
    ``relay`` rows ``[t, uav]``), at most ``limit`` of them, and notes on what
    was left out.

    A copy received with ``hops_left`` has made ``hmax - hops_left`` hops, ``hmax``
    from the origin's ``send`` row (:func:`desim.analysis.message_hmax`); the
    reached UAVs and the hop count are those of :func:`desim.analysis.deliveries`.
    """
    from desim.analysis import accepted_depth, message_hmax

    notes: list[str] = []
    net = trace[trace["kind"].isin(NETWORK_KINDS) & (trace["msg"] >= 0)]
    if not len(net):
        return [], notes
    hmax = message_hmax(trace)
    sends = net[(net["kind"] == "send") & (net["uav"] == net["origin"])].drop_duplicates("msg")
    if len(sends) > limit:
        notes.append(f"{len(sends):,} messages: the first {limit:,} can be replayed")
        sends = sends.head(limit)
    ids = set(sends["msg"].tolist())
    net = net[net["msg"].isin(ids)]
    hop = (net["msg"].map(hmax).fillna(0).astype(int) - net["hops_left"]).to_numpy()
    acc = accepted_depth(net) if (net["kind"] == "recv").any() else None
    accepted = set()
    if acc is not None and len(acc):
        accepted = set(zip(acc["msg"].astype(int), acc["uav"].astype(int), strict=True))
    reasons = [json.loads(d).get("reason", "") if k == "drop" else ""
               for k, d in zip(net["kind"], net["data"], strict=True)]
    by_msg: dict[int, dict[str, list[Any]]] = {}
    for t, kind, u, o, m, h, why in zip(net["t"].to_numpy(float), net["kind"],
                                         net["uav"].to_numpy(int), net["other"].to_numpy(int),
                                         net["msg"].to_numpy(int), hop, reasons, strict=True):
        ent = by_msg.setdefault(int(m), {"recv": [], "drop": [], "relay": []})
        if kind == "recv":
            ent["recv"].append([round(float(t), 4), int(u), int(o), int(h)])
        elif kind == "drop":
            ent["drop"].append([round(float(t), 4), int(u), int(o), int(h), why])
        elif kind == "relay":
            ent["relay"].append([round(float(t), 4), int(u)])
    out = []
    for r in sends.itertuples():
        m = int(r.msg)
        ent = by_msg.get(m, {"recv": [], "drop": [], "relay": []})
        first: dict[int, list[Any]] = {}  # each receiver's first copy, as deliveries()
        for e in ent["recv"]:
            if e[1] != int(r.origin):
                first.setdefault(e[1], e)
        out.append({"msg": m, "origin": int(r.origin), "mtype": str(r.mtype),
                    "t": round(float(r.t), 4), "hmax": int(hmax.get(m, 1)),
                    "hops": max((e[3] for e in first.values()), default=0),
                    "reached": len(first),
                    "accepted": sum((m, u) in accepted for u in first), **ent})
    return out, notes


def _coalitions(trace: pd.DataFrame) -> list[dict[str, Any]]:
    from desim.analysis import coalitions

    if not trace["kind"].isin(["coalition_request", "coalition_decision"]).any():
        return []
    co = coalitions(trace)
    props = trace[trace["kind"] == "proposal"]
    strikes = trace[trace["kind"] == "strike"]
    planned = [json.loads(d).get("planned_t") for d in strikes["data"]]
    out = []
    for r in co.itertuples():
        own = props[(props["other"] == r.leader) & (props["target"] == r.target)
                    & (props["t"] >= r.request_t) & (props["t"] <= r.go_ahead)]
        struck = [float(t) for t, tg, p in zip(strikes["t"], strikes["target"], planned,
                                               strict=True)
                  if tg == r.target and p is not None and r.members and p == r.strike_t]
        out.append({
            "leader": int(r.leader), "target": int(r.target), "alone": bool(r.alone),
            "msg": int(r.msg), "request_t": _num(r.request_t), "window": _num(r.go_ahead),
            "proposals": [float(t) for t in own["t"]], "decision_t": _num(r.decision_t),
            "members": [int(m) for m in r.members], "strike_t": _num(r.strike_t),
            "go_ahead_t": _num(r.go_ahead_t), "deadline_met": _num(r.deadline_met),
            "strikes": struck, "destroyed_t": _num(r.destroyed_t),
            "outcome": str(r.outcome), "succeeded": bool(r.succeeded),
        })
    return out


def _trace_rows(trace: pd.DataFrame, limit: int) -> tuple[dict[str, list[Any]], list[str]]:
    notes: list[str] = []
    tr = trace
    if len(tr) > limit:
        notes.append(f"the table holds the first {limit:,} of {len(tr):,} trace rows")
        tr = tr.head(limit)
    cols: dict[str, list[Any]] = {
        "t": [round(float(v), 4) for v in tr["t"]],
        "kind": tr["kind"].astype(str).tolist(),
    }
    for c in ("uav", "other", "target", "msg", "hops_left"):
        cols[c] = tr[c].astype(int).tolist()
    cols["mtype"] = tr["mtype"].astype(str).tolist()
    cols["data"] = tr["data"].astype(str).tolist()
    return cols, notes


def _near_misses(trace: pd.DataFrame) -> list[list[Any]]:
    nm = trace[trace["kind"] == "near_miss"]
    out = []
    for t, u, o, d in zip(nm["t"], nm["uav"], nm["other"], nm["data"], strict=True):
        obj = json.loads(d)
        if "x" in obj and "y" in obj:
            out.append([float(t), float(obj["x"]), float(obj["y"]), int(u), int(o),
                        _num(obj.get("distance"))])
    return out


def page_data(run_dir: str | os.PathLike[str], *, max_samples: int = MAX_SAMPLES,
              max_trace_rows: int = MAX_TRACE_ROWS,
              max_messages: int = MAX_MESSAGES) -> dict[str, Any]:
    """Everything the viewer page draws, from one run folder.

    Parameters
    ----------
    run_dir : path-like
        A run folder (``summary.json``, ``trace.parquet``, ``states.parquet``).
    max_samples : int
        At most this many UAV samples; beyond, every k-th sample time (module notes).
    max_trace_rows : int
        At most this many trace rows in the page's table.
    max_messages : int
        At most this many floods to replay.

    Returns
    -------
    dict
        JSON-able; ``notes`` lists what was left out or is missing.

    Raises
    ------
    RunFolderError
        When a file of the folder is missing or unreadable (the message names it).
    """
    path = Path(run_dir)
    if path.is_dir() and not (path / STATES_FILE).is_file():
        raise RunFolderError(str(path / STATES_FILE), "", "the run's fleet samples "
                             "(file missing)")
    run = Run.read(path)
    summary = run.summary
    states = run.states
    frames, notes = _frames(states, max_samples)
    missing = None
    if frames["n"] == 0:
        every = ((summary.get("parameters") or {}).get("trace") or {}).get("sample_every")
        missing = (f"This run sampled no UAV states (states.parquet has no rows; "
                   f"trace.sample_every = {every}): the map has no UAVs to draw. Run the "
                   "scenario with trace.sample_every > 0 to see them; the trace, messages "
                   "and coalitions are shown below.")
    trace = run.trace
    msgs, more = floods(trace, max_messages)
    notes += more
    rows, more = _trace_rows(trace, max_trace_rows)
    notes += more
    ev = trace[~trace["kind"].isin(NETWORK_KINDS)]
    events = sorted({round(float(t), 4) for t in ev["t"]})
    return {
        "name": path.name,
        "scenario": (summary.get("scenario") or path.name),
        "kind": summary.get("kind"),
        "seed": summary.get("seed"),
        "frames": frames,
        "targets": run_targets(run),
        "region": run_region(summary),
        "near_misses": _near_misses(trace),
        "messages": msgs,
        "coalitions": _coalitions(trace),
        "trace": rows,
        "events": events,
        "notes": notes,
        "missing": missing,
        **radio_ranges(summary),
    }


__all__ = ["MAX_MESSAGES", "MAX_SAMPLES", "MAX_TRACE_ROWS", "floods", "page_data",
           "radio_ranges", "run_region", "run_targets", "target_position"]
