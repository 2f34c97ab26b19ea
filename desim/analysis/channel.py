"""A contended channel read from the trace: access, losses, and the hop delays it gave.

Under ``network.mac = "csma"`` or ``"aloha"`` the hop delay is not a parameter
but what the channel's events give (docs/NETWORK.md, "Channel access"). These
functions read it back from the rows the channel writes: ``backoff`` (a draw,
``data.busy`` when the carrier was sensed busy), ``transmit`` (a frame on the
air, ``data.bytes`` and ``data.end``), ``collision`` and ``capture`` (per
receiver, ``other`` the frame's sender), and ``drop`` with reason
``transmitting`` (half duplex) or ``suppressed`` (counter-based relays). The
ideal radio writes none of these, and every copy's delay is its ``hop_delay``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from desim.analysis.floods import messages
from desim.analysis.rows import col

#: The rows a contending channel writes beyond those of every radio.
CHANNEL_KINDS = ("backoff", "transmit", "collision", "capture")

#: Columns of :func:`hop_delays`.
HOP_DELAY_COLUMNS = ("t", "uav", "sender", "msg", "mtype", "t_sent", "delay")


def hop_delays(trace: pd.DataFrame) -> pd.DataFrame:
    """Per copy received: how long it took from its sender queuing it to its arrival.

    The delay of a ``recv`` row is its time minus that of the sender's ``send`` row of
    the same message (a UAV sends a message once: as its origin, or as a relay). Under
    the ideal radio it is the fixed ``hop_delay``; under a contending MAC it holds the
    backoffs, the queueing behind the sender's earlier frames and the airtime.

    Returns
    -------
    DataFrame
        One row per ``recv`` row whose sender's ``send`` is in the trace, in trace
        order: :data:`HOP_DELAY_COLUMNS` (``uav`` the receiver; times in s).
    """
    send = trace.loc[trace["kind"] == "send", ["uav", "msg", "t"]]
    send = send.groupby(["uav", "msg"], as_index=False)["t"].min()
    send = send.rename(columns={"uav": "sender", "t": "t_sent"})
    recv = trace.loc[trace["kind"] == "recv", ["t", "uav", "other", "msg", "mtype"]]
    recv = recv.rename(columns={"other": "sender"}).reset_index(drop=True)
    out = recv.merge(send, on=["sender", "msg"], how="inner", sort=False)
    out["delay"] = out["t"] - out["t_sent"]
    return out[list(HOP_DELAY_COLUMNS)]


def channel(trace: pd.DataFrame) -> pd.DataFrame:
    """The channel's work and losses per message type, and the hop delays it gave.

    Returns
    -------
    DataFrame
        Indexed by ``mtype``, a last row ``all`` for every type: ``frames`` put on
        the air, ``airtime_s`` they held the channel (a frame cut by its sender's
        failure counts in full here), ``backoffs`` drawn, ``busy`` (backoffs drawn
        after sensing the carrier busy), ``collisions`` and ``captures`` (copies),
        ``transmitting`` (copies a receiver missed while on the air itself),
        ``suppressed`` (relays the counter-based scheme cancelled), and the hop
        delays of the copies received (:func:`hop_delays`), s: ``copies``,
        ``delay_mean``, ``delay_median``, ``delay_p90``, ``delay_max``. Empty when
        the trace holds no ``transmit`` row (the ideal radio).
    """
    tx = trace[trace["kind"] == "transmit"]
    if not len(tx):
        return pd.DataFrame(columns=["frames"]).rename_axis("mtype")
    types = sorted(trace.loc[trace["kind"].isin((*CHANNEL_KINDS, "send")), "mtype"].unique())
    table = pd.DataFrame(index=pd.Index(types, name="mtype"))
    table["frames"] = tx.groupby("mtype").size()
    air = pd.Series(np.asarray(col(tx, "end"), dtype=float) - tx["t"].to_numpy(),
                    index=tx.index)
    table["airtime_s"] = air.groupby(tx["mtype"]).sum()
    bo = trace[trace["kind"] == "backoff"]
    table["backoffs"] = bo.groupby("mtype").size()
    busy = pd.Series(col(bo, "busy", False), index=bo.index, dtype=bool)
    table["busy"] = bo[busy].groupby("mtype").size()
    for kind, name in (("collision", "collisions"), ("capture", "captures")):
        table[name] = trace[trace["kind"] == kind].groupby("mtype").size()
    drops = messages(trace)  # the drop reasons, per type
    for r in ("transmitting", "suppressed"):
        table[r] = drops.get(f"drop_{r}", 0)
    counts = [c for c in table.columns if c != "airtime_s"]
    table[counts] = table[counts].fillna(0).astype("int64")
    table["airtime_s"] = table["airtime_s"].fillna(0.0)
    table.loc["all"] = table.sum()
    table[counts] = table[counts].astype("int64")
    hd = hop_delays(trace)
    stats = []
    for m in table.index:
        d = (hd["delay"] if m == "all" else hd.loc[hd["mtype"] == m, "delay"]).to_numpy()
        stats.append((len(d), d.mean(), np.median(d), np.quantile(d, 0.9), d.max()) if len(d)
                     else (0, np.nan, np.nan, np.nan, np.nan))
    delays = pd.DataFrame(stats, index=table.index, columns=["copies", "delay_mean",
                                                             "delay_median", "delay_p90",
                                                             "delay_max"])
    return table.join(delays)


__all__ = ["CHANNEL_KINDS", "HOP_DELAY_COLUMNS", "channel", "hop_delays"]
