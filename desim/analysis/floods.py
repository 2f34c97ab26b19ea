"""How messages travelled: counts, hop depths, deliveries, drops, violations.

A copy on the air carries ``hops_left`` (:mod:`desim.network.flooding`): the
origin's copy has ``hmax - 1`` and each relay decrements it, so a copy
received with ``hops_left`` has made ``hmax - hops_left`` hops. A message's
``hmax`` is read from the trace itself, as ``1 +`` the ``hops_left`` of the
origin's ``send`` row (so a global radio, where every flood has one hop,
gives ``hmax = 1`` whatever the scenario says).
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pandas as pd

from desim.analysis.rows import NETWORK_KINDS, TraceError, col

#: Columns of :func:`deliveries`, in order.
DELIVERY_COLUMNS = ("uav", "t", "hop", "sender", "accepted", "relayed", "t_accepted",
                    "hop_accepted", "sender_accepted", "drops", "drop_reasons")


def message_hmax(trace: pd.DataFrame) -> pd.Series:
    """Hop limit of each message, from its origin's ``send`` row.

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

    Returns
    -------
    DataFrame
        Columns ``msg, mtype, origin, uav, sender, t, depth``: one row per
        (message, UAV) that accepted it -- a ``relay`` row (its ``hops_left`` is
        already decremented) or a ``drop`` for ``ttl`` before the go-ahead time.
    """
    net = trace[trace["kind"].isin(("relay", "drop"))]
    reason = pd.Series(col(net, "reason", ""), index=net.index)
    late = pd.Series(col(net, "after_go_ahead", False), index=net.index)
    relay = net["kind"] == "relay"
    keep = relay | ((reason == "ttl") & ~late.astype(bool))
    acc = net[keep]
    hl = acc["hops_left"] + relay[keep].astype("int64")  # hops_left of the copy received
    hmax = message_hmax(trace).reindex(acc["msg"]).to_numpy()
    out = acc[["msg", "mtype", "origin", "uav", "other", "t"]].rename(columns={"other": "sender"})
    out["depth"] = (hmax - hl.to_numpy()).astype("int64") if len(acc) else np.array([], int)
    return out.reset_index(drop=True)


def _flood_rows(trace: pd.DataFrame, msg: int) -> pd.DataFrame:
    rows = trace[(trace["msg"] == msg) & trace["kind"].isin(NETWORK_KINDS)]
    if rows.empty:
        if (trace["msg"] == msg).any() or not trace["kind"].isin(NETWORK_KINDS).any():
            raise TraceError("trace", "msg", "a run that traced its copies (it has no send, "
                             "recv, relay or drop rows: trace.network = false?)", msg)
        known = sorted(set(trace.loc[trace["kind"] == "send", "msg"].tolist()))
        shown = ", ".join(map(str, known[:12])) + (", ..." if len(known) > 12 else "")
        raise TraceError("trace", "msg", f"a message id of this run ({shown or 'none'})", msg)
    return rows


def deliveries(trace: pd.DataFrame, msg: int) -> pd.DataFrame:
    """Who received message ``msg``, when, at which hop, from whom, and what they did.

    Works for every message type and both radio modes (a global radio has one
    hop).

    Parameters
    ----------
    trace : DataFrame
    msg : int
        A message id (the ``msg`` of its ``send`` rows; a request's is the
        ``data.request`` of its coalition's rows).

    Returns
    -------
    DataFrame
        One row per UAV that received a copy (not the origin), sorted by ``t``
        then ``uav``: ``t`` the first reception (s), ``hop`` the hops that copy
        had made (1 = a neighbour of the origin), ``sender`` the UAV heard;
        ``accepted`` whether it took the message (relayed it, or kept it with no
        hop left, which is not counted as a drop), and then ``t_accepted``,
        ``hop_accepted``, ``sender_accepted`` of the copy it took (NaN / -1
        otherwise); ``relayed``; ``drops`` the
        copies it dropped or lost, and ``drop_reasons`` them by reason
        (``"duplicate:2,lost:1"``). :func:`drops` lists the UAVs that lost every
        copy.

    Raises
    ------
    TraceError
        For an id the trace does not know, or a run that did not trace copies.
    """
    rows = _flood_rows(trace, msg)
    hmax = message_hmax(rows)
    h = int(hmax.iloc[0]) if len(hmax) else 1
    origin = int(rows["origin"].iloc[0])
    recv = rows[(rows["kind"] == "recv") & (rows["uav"] != origin)]
    first = recv.drop_duplicates("uav")
    out = pd.DataFrame({"uav": first["uav"].to_numpy(), "t": first["t"].to_numpy(),
                        "hop": (h - first["hops_left"].to_numpy()).astype("int64"),
                        "sender": first["other"].to_numpy()})
    acc = accepted_depth(rows).set_index("uav")
    relayed = set(rows.loc[rows["kind"] == "relay", "uav"].tolist())
    out["accepted"] = out["uav"].isin(acc.index)
    out["relayed"] = out["uav"].isin(relayed)
    a = acc.reindex(out["uav"])
    out["t_accepted"] = a["t"].to_numpy()
    out["hop_accepted"] = a["depth"].fillna(-1).astype("int64").to_numpy()
    out["sender_accepted"] = a["sender"].fillna(-1).astype("int64").to_numpy()
    per = _drop_reasons(rows)
    out["drops"] = [sum(per.get(u, Counter()).values()) for u in out["uav"]]
    out["drop_reasons"] = [_reasons(per.get(u)) for u in out["uav"]]
    out = out.sort_values(["t", "uav"], kind="stable").reset_index(drop=True)
    return out[list(DELIVERY_COLUMNS)]


def drops(trace: pd.DataFrame, msg: int) -> pd.DataFrame:
    """Copies of ``msg`` dropped or lost, per UAV and reason.

    Returns
    -------
    DataFrame
        Columns ``uav, reason, copies, received`` (whether the UAV received any
        copy of the message), sorted by UAV and reason. Reasons: ``duplicate``,
        ``ttl``, ``not_invariant`` (dropped after reception), ``out_of_range``,
        ``lost``, ``failed`` (never received).
    """
    rows = _flood_rows(trace, msg)
    per = _drop_reasons(rows)
    got = set(rows.loc[rows["kind"] == "recv", "uav"].tolist())
    recs = [(u, r, n, u in got) for u, c in sorted(per.items()) for r, n in sorted(c.items())]
    return pd.DataFrame(recs, columns=["uav", "reason", "copies", "received"])


def _drop_reasons(rows: pd.DataFrame) -> dict[int, Counter[str]]:
    """Copies dropped per UAV and reason; the copy a UAV kept with no hop left (a
    ``ttl`` drop before the go-ahead) is its accepted copy, not a drop."""
    d = rows[rows["kind"] == "drop"]
    per: dict[int, Counter[str]] = {}
    for u, why, late in zip(d["uav"].tolist(), col(d, "reason", "?"),
                            col(d, "after_go_ahead", False), strict=True):
        if why == "ttl" and not late:
            continue
        per.setdefault(int(u), Counter())[why] += 1
    return per


def _reasons(c: Counter[str] | None) -> str:
    return ",".join(f"{r}:{n}" for r, n in sorted(c.items())) if c else ""


def messages(trace: pd.DataFrame) -> pd.DataFrame:
    """Message counts per type.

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
    for kind, name in (("send", "sent"), ("recv", "received"), ("relay", "relayed")):
        table[name] = net[net["kind"] == kind].groupby("mtype").size()
    dropped = net[net["kind"] == "drop"]
    if len(dropped):
        reason = pd.Series(col(dropped, "reason", ""), index=dropped.index, name="reason")
        counts = dropped.groupby(["mtype", reason]).size().unstack(fill_value=0)
        for c in counts.columns:
            table[f"drop_{c}"] = counts[c]
    table = table.fillna(0).astype("int64")
    table.loc["all"] = table.sum()
    return table


def relay_depth(trace: pd.DataFrame) -> pd.DataFrame:
    """Histogram of the hop depth at which each UAV first received each message.

    The first ``recv`` row of each (message, UAV other than its origin) counts
    (the earliest copy, whichever the UAV then did with it); its depth is
    ``hmax - hops_left``.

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
        "t_used": np.asarray(col(v, "t_used"), dtype=float),
        "go_ahead": np.asarray(col(v, "go_ahead"), dtype=float),
    })


__all__ = ["DELIVERY_COLUMNS", "accepted_depth", "deliveries", "drops", "message_hmax",
           "messages", "relay_depth", "violations"]
