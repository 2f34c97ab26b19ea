"""What ``desim trace`` prints: a run's analysis, and one message's flood as a tree."""

from __future__ import annotations

import pandas as pd

from desim.analysis.channel import channel
from desim.analysis.coalitions import coalitions
from desim.analysis.floods import deliveries, drops, message_hmax, messages, relay_depth, violations
from desim.analysis.rows import NETWORK_KINDS
from desim.runfolder import Run


def report(run: Run) -> str:
    """The analysis of a run as compact text tables.

    Sections: coalitions, messages, the contended channel (only under a contending
    MAC), relay depth, invariance violations.
    """
    tr = run.trace
    s = run.summary
    head = (f"{run.path}: {len(tr)} events, t = {tr['t'].min() if len(tr) else 0:.1f}-"
            f"{tr['t'].max() if len(tr) else 0:.1f} s")
    if "targets_total" in s:
        head += f", {s.get('targets_destroyed')}/{s['targets_total']} targets destroyed"
    parts = [head]
    co = coalitions(tr) if (tr["kind"] == "coalition_decision").any() else pd.DataFrame()
    if len(co):
        formed = co[co["members"].map(len) > 0]
        parts.append(f"\ncoalitions: {len(co)} processes, {len(formed)} formed "
                     f"({int(co['alone'].sum())} alone), {int(co['succeeded'].sum())} destroyed "
                     f"their target, {int(co['incomplete'].sum())} struck incomplete")
        show = co[["leader", "target", "request", "request_t", "proposals", "decision_t",
                   "members", "strike_t", "deadline_met", "struck_by", "destroyed_t",
                   "outcome", "hops"]].copy()
        for c in ("members", "struck_by"):
            show[c] = show[c].map(lambda m: ",".join(map(str, m)) or "-")
        parts.append(show.to_string(index=False, float_format=lambda v: f"{v:.1f}",
                                    na_rep="-"))
    msgs = messages(tr)
    parts.append("\nmessages (copies per type; drops by reason):")
    parts.append(msgs.to_string() if len(msgs) > 1 else "  (none)")
    ch = channel(tr)
    if len(ch):
        parts.append("\nchannel (frames on the air, access and losses; hop delay s: from "
                     "the sender's send to the copy's arrival):")
        parts.append(ch.to_string(float_format=lambda v: f"{v:.4g}"))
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


def flood_tree(trace: pd.DataFrame, msg: int) -> str:
    """Message ``msg``'s flood as a tree: each UAV under the UAV whose copy it took,
    with hop, time and what it did; then those that heard it but took no copy,
    and those that lost every copy.

    Raises
    ------
    TraceError
        For an id the trace does not know, or a run that did not trace copies.
    """
    dl = deliveries(trace, msg)
    rows = trace[(trace["msg"] == msg) & trace["kind"].isin(NETWORK_KINDS)]
    send = rows[rows["kind"] == "send"].iloc[0]
    origin, mtype = int(send["origin"]), str(send["mtype"])
    hmax = int(message_hmax(rows).iloc[0])
    lines = [f"msg {msg}: {mtype} from U{origin}, hmax {hmax}, sent {send['t']:.3f} s; "
             f"{int(dl['accepted'].sum())} UAVs took it, {int(dl['relayed'].sum())} relayed"]
    took = dl[dl["accepted"]]
    children: dict[int, list[pd.Series]] = {}
    for _, r in took.iterrows():
        children.setdefault(int(r["sender_accepted"]), []).append(r)

    def what(r: pd.Series) -> str:
        did = "relayed" if r["relayed"] else "kept (no hop left)"
        extra = f"; dropped {r['drop_reasons']}" if r["drop_reasons"] else ""
        return (f"U{int(r['uav'])}  hop {int(r['hop_accepted'])}  {r['t_accepted']:.3f} s  "
                f"{did}{extra}")

    def walk(uav: int, prefix: str) -> None:
        kids = sorted(children.get(uav, []), key=lambda r: (r["t_accepted"], r["uav"]))
        for i, r in enumerate(kids):
            last = i == len(kids) - 1
            lines.append(f"{prefix}{'└─' if last else '├─'} {what(r)}")
            walk(int(r["uav"]), prefix + ("   " if last else "│  "))

    lines.append(f"U{origin} (origin)  {send['t']:.3f} s")
    walk(origin, "")
    heard = dl[~dl["accepted"]]
    if len(heard):
        lines.append("heard it, took no copy:")
        for _, r in heard.iterrows():
            lines.append(f"  U{int(r['uav'])}  first {r['t']:.3f} s from U{int(r['sender'])} "
                         f"(hop {int(r['hop'])}): {r['drop_reasons'] or '-'}")
    lost = drops(trace, msg)
    lost = lost[~lost["received"]]
    if len(lost):
        lines.append("never received (every copy lost):")
        for uav, g in lost.groupby("uav"):
            why = ",".join(f"{r}:{c}" for r, c in zip(g["reason"], g["copies"], strict=True))
            lines.append(f"  U{int(uav)}: {why}")
    return "\n".join(lines)


__all__ = ["flood_tree", "report"]
