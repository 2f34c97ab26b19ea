"""Trace analysis: a run folder's trace as tidy pandas tables.

``load(run_dir)`` reads a run folder; the other functions take its trace (the
DataFrame of ``trace.parquet``) and return one DataFrame each:

* :func:`coalitions` -- one row per coalition process: every
  ``coalition_request`` (S2) and every coalition a leader formed alone (S1),
  with its proposals, decision, go-ahead, strikes and outcome;
* :func:`messages` -- counts per message type: floods, copies sent, received,
  relayed, and dropped by reason;
* :func:`relay_depth` -- histogram of the hop depth at which each UAV first
  received each message;
* :func:`violations` -- the invariance violations, one row each.

Hop depth
---------
A copy on the air carries ``hops_left`` (:mod:`desim.network.flooding`): the origin's
copy has ``hmax - 1`` and each relay decrements it, so a copy received with
``hops_left`` has made ``hmax - hops_left`` hops. A message's ``hmax`` is read
from the trace itself, as ``1 +`` the ``hops_left`` of the origin's ``send``
row (so a global radio, where every flood has one hop, gives ``hmax = 1``
whatever the scenario says). The *hops used* by a coalition is the largest
depth at which one of its members (other than the leader) accepted the
leader's request -- the copy that was relayed on, or dropped only because its
``hops_left`` was 0; copies dropped as duplicate or ``not_invariant`` do not
count.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np
import pandas as pd

from desim.runfolder import Run, is_run_folder

NETWORK_KINDS = ("send", "recv", "relay", "drop")

#: Columns of :func:`coalitions`, in order.
COALITION_COLUMNS = (
    "leader", "target", "alone", "msg", "request_t", "go_ahead", "required", "proposals",
    "candidates", "decision_t", "members", "coalition_time", "strike_t", "go_ahead_t",
    "strikes", "first_strike_t", "last_strike_t", "aborts", "destroyed_t", "outcome",
    "succeeded", "reached", "hops",
)


def is_run_dir(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a run folder (it has ``trace.parquet`` and ``summary.json``)."""
    return is_run_folder(path)


def load(run_dir: str | os.PathLike[str]) -> Run:
    """Read a run folder (:meth:`desim.runfolder.Run.read`): ``.trace``, ``.states``
    (None when the run sampled nothing), ``.summary``, ``.path``.

    Raises
    ------
    RunFolderError
        When a file is missing, unreadable, or from another run than the summary.
    """
    return Run.read(run_dir)


def _data(rows: pd.DataFrame) -> list[dict[str, Any]]:
    return [json.loads(s) for s in rows["data"]]


def _col(rows: pd.DataFrame, key: str, default: Any = np.nan) -> list[Any]:
    return [d.get(key, default) for d in _data(rows)]


def message_hmax(trace: pd.DataFrame) -> pd.Series:
    """Hop limit of each message, from its origin's ``send`` row.

    Parameters
    ----------
    trace : DataFrame

    Returns
    -------
    Series of int
        ``hmax`` indexed by message id (``1 + hops_left`` of the origin's copy).
    """
    sends = trace[(trace["kind"] == "send") & (trace["uav"] == trace["origin"])]
    first = sends.drop_duplicates("msg")
    return pd.Series(first["hops_left"].to_numpy() + 1, index=first["msg"].to_numpy(),
                     name="hmax", dtype="int64")


def accepted_depth(trace: pd.DataFrame) -> pd.DataFrame:
    """The copy each UAV accepted of each message, and its hop depth.

    Parameters
    ----------
    trace : DataFrame

    Returns
    -------
    DataFrame
        Columns ``msg, mtype, origin, uav, t, depth``: one row per (message,
        UAV) that accepted it -- a ``relay`` row (its ``hops_left`` is already
        decremented) or a ``drop`` for ``ttl`` before the go-ahead time.
    """
    net = trace[trace["kind"].isin(("relay", "drop"))]
    reason = pd.Series(_col(net, "reason", ""), index=net.index)
    late = pd.Series(_col(net, "after_go_ahead", False), index=net.index)
    relay = net["kind"] == "relay"
    keep = relay | ((reason == "ttl") & ~late.astype(bool))
    acc = net[keep]
    hl = acc["hops_left"] + relay[keep].astype("int64")  # hops_left of the copy received
    hmax = message_hmax(trace).reindex(acc["msg"]).to_numpy()
    out = acc[["msg", "mtype", "origin", "uav", "t"]].copy()
    out["depth"] = (hmax - hl.to_numpy()).astype("int64") if len(acc) else np.array([], int)
    return out.reset_index(drop=True)


def coalitions(trace: pd.DataFrame) -> pd.DataFrame:
    """One row per coalition process of a search-and-prosecute run.

    A process is a leader's ``coalition_request`` (S2) or a coalition it formed
    alone at once (S1, ``alone`` True, no request: ``msg`` -1, ``request_t``
    the decision time). Proposals and decisions are matched to the latest
    request of the same leader and target at or before them; go-ahead and
    strike events to the formed coalition of the same target whose
    ``strike_t`` they carry; aborts to the latest coalition of that target the
    UAV was a member of.

    Parameters
    ----------
    trace : DataFrame
        A run's trace (:func:`load`).

    Returns
    -------
    DataFrame
        Columns :data:`COALITION_COLUMNS`, sorted by ``request_t``. ``members``
        is a tuple of UAV ids (empty when infeasible); times in s (NaN when the
        step did not happen); ``outcome`` one of ``destroyed`` (a member's
        strike destroyed the target), ``aborted`` (a member found it already
        destroyed), ``struck`` (strikes, target still alive), ``committed``
        (formed, no strike by the end), ``infeasible`` (empty decision),
        ``undecided`` (no decision by the end); ``succeeded`` is
        ``outcome == "destroyed"``; ``reached`` the number of UAVs that
        accepted the request and ``hops`` the hops used (module docstring;
        0 for S1, -1 when no member was reached by the request).
    """
    req = trace[trace["kind"] == "coalition_request"]
    dec = trace[trace["kind"] == "coalition_decision"]
    dec_alone = np.array(_col(dec, "alone", False), dtype=bool)
    s1 = dec[dec_alone]
    s2_dec = dec[~dec_alone]

    rows: list[dict[str, Any]] = []
    for (_, r), d in zip(req.iterrows(), _data(req), strict=True):
        rows.append({"leader": int(r["uav"]), "target": int(r["target"]), "alone": False,
                     "msg": int(r["msg"]), "request_t": float(r["t"]),
                     "go_ahead": float(d["go_ahead"]),
                     "required": tuple(float(x) for x in d.get("required", ()))})
    for (_, r), d in zip(s1.iterrows(), _data(s1), strict=True):
        rows.append({"leader": int(r["uav"]), "target": int(r["target"]), "alone": True,
                     "msg": -1, "request_t": float(r["t"]), "go_ahead": float(d["go_ahead"]),
                     "required": ()})
    procs = pd.DataFrame(rows, columns=["leader", "target", "alone", "msg", "request_t",
                                        "go_ahead", "required"])
    procs = procs.sort_values(["request_t", "alone", "leader"], kind="stable")
    procs = procs.reset_index(drop=True)
    procs["pid"] = np.arange(len(procs))
    n = len(procs)

    def _match(events: pd.DataFrame, left_on: str, base: pd.DataFrame) -> np.ndarray:
        """Process id of the latest ``base`` row (same leader, target) at or before each event."""
        if events.empty or base.empty:
            return np.full(len(events), -1)
        ev = pd.DataFrame({"t": events["t"].to_numpy(), "leader": events[left_on].to_numpy(),
                           "target": events["target"].to_numpy(), "i": np.arange(len(events))})
        m = pd.merge_asof(ev.sort_values("t"), base[["request_t", "leader", "target", "pid"]]
                          .sort_values("request_t"), left_on="t", right_on="request_t",
                          by=["leader", "target"], direction="backward")
        return m.sort_values("i")["pid"].fillna(-1).astype("int64").to_numpy()

    s2 = procs[~procs["alone"]]
    props = trace[trace["kind"] == "proposal"]
    prop_pid = _match(props, "other", s2)
    procs["proposals"] = np.bincount(prop_pid[prop_pid >= 0], minlength=n)[:n]

    procs["candidates"] = -1
    procs["decision_t"] = np.nan
    procs["members"] = [() for _ in range(n)]
    procs["coalition_time"] = np.nan
    procs["strike_t"] = np.nan
    dec_pid = np.concatenate([_match(s2_dec, "uav", s2), _match(s1, "uav", procs[procs["alone"]])])
    dec_rows = pd.concat([s2_dec, s1])
    for pid, (_, r), d in zip(dec_pid, dec_rows.iterrows(), _data(dec_rows), strict=True):
        if pid < 0 or not np.isnan(procs.at[pid, "decision_t"]):
            continue
        procs.at[pid, "decision_t"] = float(r["t"])
        procs.at[pid, "candidates"] = int(d.get("candidates", -1))
        procs.at[pid, "members"] = tuple(int(m) for m in d.get("members", ()))
        if d.get("coalition_time") is not None:
            procs.at[pid, "coalition_time"] = float(d["coalition_time"])
        if d.get("strike_t") is not None:
            procs.at[pid, "strike_t"] = float(d["strike_t"])

    formed = {(int(r.target), float(r.strike_t)): int(r.pid)
              for r in procs.itertuples() if r.members}
    go = trace[trace["kind"] == "go_ahead"]
    go_t: dict[int, float] = {}
    for (_, r), st in zip(go.iterrows(), _col(go, "strike_t"), strict=True):
        pid = formed.get((int(r["target"]), float(st)))
        if pid is not None:
            go_t.setdefault(pid, float(r["t"]))
    procs["go_ahead_t"] = [go_t.get(p, np.nan) for p in procs["pid"]]

    destroyed = trace[trace["kind"] == "target_destroyed"]
    killer = {(float(r.t), int(r.uav), int(r.target)) for r in destroyed.itertuples()}
    strikes: dict[int, list[float]] = {}
    destroyed_t: dict[int, float] = {}
    st_rows = trace[trace["kind"] == "strike"]
    for (_, r), pt in zip(st_rows.iterrows(), _col(st_rows, "planned_t"), strict=True):
        pid = formed.get((int(r["target"]), float(pt)))
        if pid is None:
            continue
        strikes.setdefault(pid, []).append(float(r["t"]))
        if (float(r["t"]), int(r["uav"]), int(r["target"])) in killer:
            destroyed_t[pid] = float(r["t"])
    procs["strikes"] = [len(strikes.get(p, ())) for p in procs["pid"]]
    procs["first_strike_t"] = [min(strikes[p]) if p in strikes else np.nan for p in procs["pid"]]
    procs["last_strike_t"] = [max(strikes[p]) if p in strikes else np.nan for p in procs["pid"]]

    aborts: dict[int, int] = {}
    for r in trace[trace["kind"] == "abort"].itertuples():
        mine = [p for (tg, _), p in formed.items() if tg == r.target
                and r.uav in procs.at[p, "members"] and procs.at[p, "decision_t"] <= r.t]
        if mine:
            p = max(mine, key=lambda q: procs.at[q, "decision_t"])
            aborts[p] = aborts.get(p, 0) + 1
    procs["aborts"] = [aborts.get(p, 0) for p in procs["pid"]]
    procs["destroyed_t"] = [destroyed_t.get(p, np.nan) for p in procs["pid"]]

    def _outcome(r: Any) -> str:
        if r.pid in destroyed_t:
            return "destroyed"
        if r.aborts:
            return "aborted"
        if r.strikes:
            return "struck"
        if r.members:
            return "committed"
        return "infeasible" if not np.isnan(r.decision_t) else "undecided"

    procs["outcome"] = [_outcome(r) for r in procs.itertuples()]
    procs["succeeded"] = procs["outcome"] == "destroyed"

    acc = accepted_depth(trace)
    by_msg = dict(list(acc.groupby("msg")))
    reached, hops = [], []
    for r in procs.itertuples():
        g = by_msg.get(r.msg)
        reached.append(0 if g is None else len(g))
        if r.alone:
            hops.append(0)
            continue
        got = [] if g is None else g[g["uav"].isin(set(r.members) - {r.leader})]["depth"]
        hops.append(int(max(got)) if len(got) else -1)
    procs["reached"] = reached
    procs["hops"] = hops
    return procs[list(COALITION_COLUMNS)]


def messages(trace: pd.DataFrame) -> pd.DataFrame:
    """Message counts per type.

    Parameters
    ----------
    trace : DataFrame

    Returns
    -------
    DataFrame
        Indexed by ``mtype``; columns ``messages`` (floods started), ``sent``
        (copies transmitted, the origin's included), ``received``,
        ``relayed``, and one ``drop_<reason>`` column per drop reason found
        (``duplicate``, ``ttl``, ``not_invariant``, ``out_of_range``, ``lost``,
        ``failed``). A last row ``all`` holds the totals.
    """
    net = trace[trace["kind"].isin(NETWORK_KINDS)]
    table = pd.DataFrame(index=pd.Index(sorted(net["mtype"].unique()), name="mtype"))
    sends = net[net["kind"] == "send"]
    table["messages"] = sends.groupby("mtype")["msg"].nunique()
    for kind, col in (("send", "sent"), ("recv", "received"), ("relay", "relayed")):
        table[col] = net[net["kind"] == kind].groupby("mtype").size()
    drops = net[net["kind"] == "drop"]
    if len(drops):
        reason = pd.Series(_col(drops, "reason", ""), index=drops.index, name="reason")
        counts = drops.groupby(["mtype", reason]).size().unstack(fill_value=0)
        for c in counts.columns:
            table[f"drop_{c}"] = counts[c]
    table = table.fillna(0).astype("int64")
    table.loc["all"] = table.sum()
    return table


def relay_depth(trace: pd.DataFrame) -> pd.DataFrame:
    """Histogram of the hop depth at which each UAV first received each message.

    The first ``recv`` row of each (message, UAV other than its origin) counts
    (the earliest copy, whichever the UAV then did with it); its depth is
    ``hmax - hops_left`` (module docstring).

    Parameters
    ----------
    trace : DataFrame

    Returns
    -------
    DataFrame
        Columns ``mtype, depth, copies`` (number of (message, UAV) pairs first
        reached at that depth), sorted by type and depth.
    """
    recv = trace[(trace["kind"] == "recv") & (trace["uav"] != trace["origin"])]
    recv = recv.drop_duplicates(["msg", "uav"])
    hmax = message_hmax(trace).reindex(recv["msg"]).to_numpy()
    depth = pd.Series(hmax - recv["hops_left"].to_numpy(), index=recv.index)
    out = (pd.DataFrame({"mtype": recv["mtype"], "depth": depth})
           .groupby(["mtype", "depth"]).size().rename("copies").reset_index())
    out["depth"] = out["depth"].astype("int64")
    return out


def violations(trace: pd.DataFrame) -> pd.DataFrame:
    """Invariance violations: links of a running flood that went down before its go-ahead.

    Parameters
    ----------
    trace : DataFrame

    Returns
    -------
    DataFrame
        Columns ``t, receiver, sender, msg, origin, mtype, t_used, go_ahead``
        (s for times), one row per violation.
    """
    v = trace[trace["kind"] == "invariance_violation"]
    return pd.DataFrame({
        "t": v["t"].to_numpy(), "receiver": v["uav"].to_numpy(), "sender": v["other"].to_numpy(),
        "msg": v["msg"].to_numpy(), "origin": v["origin"].to_numpy(),
        "mtype": v["mtype"].to_numpy(),
        "t_used": np.asarray(_col(v, "t_used"), dtype=float),
        "go_ahead": np.asarray(_col(v, "go_ahead"), dtype=float),
    })


__all__ = ["COALITION_COLUMNS", "Run", "accepted_depth", "coalitions", "is_run_dir", "load",
           "message_hmax", "messages", "relay_depth", "report", "violations"]


def report(run: Run) -> str:
    """The analysis of a run as compact text tables (what ``desim trace`` prints).

    Parameters
    ----------
    run : Run
        From :func:`load`.

    Returns
    -------
    str
        Sections: coalitions, messages, relay depth, invariance violations.
    """
    tr = run.trace
    s = run.summary
    head = (f"{run.path}: {len(tr)} events, t = {tr['t'].min() if len(tr) else 0:.1f}-"
            f"{tr['t'].max() if len(tr) else 0:.1f} s")
    if "targets_total" in s:
        head += f", {s.get('targets_destroyed')}/{s['targets_total']} targets destroyed"
    parts = [head]
    co = coalitions(tr)
    if len(co):
        formed = co[co["members"].map(len) > 0]
        parts.append(f"\ncoalitions: {len(co)} processes, {len(formed)} formed "
                     f"({int(co['alone'].sum())} alone), {int(co['succeeded'].sum())} destroyed "
                     "their target")
        show = co[["leader", "target", "alone", "request_t", "proposals", "decision_t",
                   "members", "strike_t", "strikes", "destroyed_t", "outcome", "hops"]].copy()
        show["members"] = show["members"].map(lambda m: ",".join(map(str, m)) or "-")
        parts.append(show.to_string(index=False, float_format=lambda v: f"{v:.1f}",
                                    na_rep="-"))
    msgs = messages(tr)
    parts.append("\nmessages (copies per type; drops by reason):")
    parts.append(msgs.to_string() if len(msgs) > 1 else "  (none)")
    depth = relay_depth(tr)
    parts.append("\nfirst reception depth (hops: UAVs reached):")
    if len(depth):
        wide = depth.pivot(index="mtype", columns="depth", values="copies").fillna(0)
        parts.append(wide.astype("int64").to_string())
    else:
        parts.append("  (none)")
    v = violations(tr)
    parts.append(f"\ninvariance violations: {len(v)}")
    if len(v):
        parts.append(v.head(20).to_string(index=False, float_format=lambda x: f"{x:.2f}"))
        if len(v) > 20:
            parts.append(f"  ... {len(v) - 20} more")
    return "\n".join(parts)
