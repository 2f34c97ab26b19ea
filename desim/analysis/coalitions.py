"""Coalition processes of a search-and-prosecute run, one row each, by their ids.

Every protocol row names the request it belongs to (``data.request``, the
request's ``msg``; -1 for a coalition formed alone, S1, or by the global
solution) and, once formed, its coalition (``data.coalition``). A process is a
leader's ``coalition_request`` (S2) or a coalition formed without one (S1 and
the global solution); everything else is joined to it by those ids.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from desim.analysis.floods import accepted_depth
from desim.analysis.rows import data, require_ids
from desim.network.timing import deadline

#: Columns of :func:`coalitions`, in order.
COALITION_COLUMNS = (
    "leader", "target", "alone", "request", "coalition", "msg", "request_t", "go_ahead",
    "required", "proposals", "candidates", "decision_t", "decision", "members",
    "coalition_time", "strike_t", "deadline_met", "go_ahead_t", "members_without_go_ahead",
    "strikes", "struck_by", "first_strike_t", "last_strike_t", "incomplete", "aborts",
    "destroyed_t", "outcome", "succeeded", "reached", "hops",
)


def _by(rows: pd.DataFrame, key: str) -> dict[int, list[tuple[Any, dict[str, Any]]]]:
    out: dict[int, list[tuple[Any, dict[str, Any]]]] = {}
    for r, d in zip(rows.itertuples(), data(rows), strict=True):
        v = d.get(key)
        if v is not None and v >= 0:
            out.setdefault(int(v), []).append((r, d))
    return out


def coalitions(trace: pd.DataFrame) -> pd.DataFrame:
    """One row per coalition process of a search-and-prosecute run.

    Parameters
    ----------
    trace : DataFrame
        A run's trace (:func:`desim.analysis.load`).

    Returns
    -------
    DataFrame
        Columns :data:`COALITION_COLUMNS`, sorted by ``request_t``:

        - ``request`` the request's ``msg`` (-1 for S1 and the global solution;
          ``msg`` is the same, kept for older scripts), ``coalition`` the
          coalition id (-1 when none was formed), ``decision`` the decision
          flood's ``msg``;
        - ``members`` a tuple of UAV ids (empty when infeasible); times in s
          (NaN when the step did not happen);
        - ``deadline_met``: every member other than the leader accepted the
          decision by the go-ahead time (True for S1; None when nothing was
          formed); ``members_without_go_ahead``: members with no ``go_ahead``
          row; ``struck_by`` the UAVs that struck; ``incomplete``: a strike of
          it was marked incomplete (a member never joined);
        - ``outcome`` one of ``destroyed`` (a member's strike destroyed the
          target), ``aborted`` (a member found it destroyed, or withheld its
          strike), ``struck`` (strikes, target still alive), ``committed``
          (formed, no strike by the end), ``cancelled`` (no confirmation),
          ``infeasible`` (empty decision), ``undecided`` (no decision by the
          end); ``succeeded`` is ``outcome == "destroyed"``;
        - ``reached`` the number of UAVs that accepted the request and ``hops``
          the largest depth at which a member other than the leader accepted it
          (0 for S1, -1 when no member was reached).

    Raises
    ------
    TraceError
        For a trace of an older desim, without the ids.
    """
    require_ids(trace)
    kind = trace["kind"]
    rows: list[dict[str, Any]] = []
    req = trace[kind == "coalition_request"]
    for r, d in zip(req.itertuples(), data(req), strict=True):
        rows.append({"leader": int(r.uav), "target": int(r.target), "alone": False,
                     "request": int(r.msg), "coalition": -1, "request_t": float(r.t),
                     "go_ahead": float(d["go_ahead"]),
                     "required": tuple(float(x) for x in d.get("required", ()))})
    dec = trace[kind == "coalition_decision"]
    dec_data = data(dec)
    by_request: dict[int, tuple[Any, dict[str, Any]]] = {}
    by_coalition: dict[int, tuple[Any, dict[str, Any]]] = {}
    for r, d in zip(dec.itertuples(), dec_data, strict=True):
        if d.get("request", -1) >= 0:
            by_request.setdefault(int(d["request"]), (r, d))
        elif d.get("members"):  # formed without a request: S1, or the global solution
            by_coalition[int(d.get("coalition", -1))] = (r, d)
            rows.append({"leader": int(r.uav), "target": int(r.target),
                         "alone": bool(d.get("alone", False)), "request": -1,
                         "coalition": int(d.get("coalition", -1)),
                         "request_t": float(r.t), "go_ahead": float(d.get("go_ahead", 0.0)),
                         "required": ()})
    procs = pd.DataFrame(rows, columns=["leader", "target", "alone", "request", "coalition",
                                        "request_t", "go_ahead", "required"])
    procs = procs.sort_values(["request_t", "alone", "leader"], kind="stable")
    procs = procs.reset_index(drop=True)
    n = len(procs)

    props = trace[kind == "proposal"]
    n_props: dict[int, int] = {}
    for d in data(props):
        n_props[d.get("request", -1)] = n_props.get(d.get("request", -1), 0) + 1

    cols: dict[str, list[Any]] = {c: [] for c in (
        "proposals", "candidates", "decision_t", "decision", "members", "coalition_time",
        "strike_t")}
    coalition_ids = []
    for p in procs.itertuples():
        hit = by_coalition.get(p.coalition) if p.request < 0 else by_request.get(p.request)
        cols["proposals"].append(n_props.get(p.request, 0) if p.request >= 0 else 0)
        if hit is None:
            for c, v in (("candidates", -1), ("decision_t", np.nan), ("decision", -1),
                         ("members", ()), ("coalition_time", np.nan), ("strike_t", np.nan)):
                cols[c].append(v)
            coalition_ids.append(-1)
            continue
        r, d = hit
        cols["candidates"].append(int(d.get("candidates", -1)))
        cols["decision_t"].append(float(r.t))
        cols["decision"].append(int(r.msg))
        cols["members"].append(tuple(int(m) for m in d.get("members", ())))
        ct, st = d.get("coalition_time"), d.get("strike_t")
        cols["coalition_time"].append(np.nan if ct is None else float(ct))
        cols["strike_t"].append(np.nan if st is None else float(st))
        coalition_ids.append(int(d.get("coalition", -1)))
    for c, v in cols.items():
        procs[c] = v if n else pd.Series(dtype=object)
    procs["coalition"] = coalition_ids if n else pd.Series(dtype="int64")

    go = _by(trace[kind == "go_ahead"], "coalition")
    st = _by(trace[kind == "strike"], "coalition")
    ab = _by(trace[kind == "abort"], "coalition")
    dead = _by(trace[kind == "target_destroyed"], "coalition")
    cancelled = set(_by(trace[kind == "coalition_cancel"], "coalition"))
    acc = accepted_depth(trace)
    acc_by_msg = dict(list(acc.groupby("msg")))

    out: dict[str, list[Any]] = {c: [] for c in (
        "deadline_met", "go_ahead_t", "members_without_go_ahead", "strikes", "struck_by",
        "first_strike_t", "last_strike_t", "incomplete", "aborts", "destroyed_t", "outcome",
        "reached", "hops")}
    for p in procs.itertuples():
        cid, members = p.coalition, set(p.members)
        gos = go.get(cid, [])
        strikes = st.get(cid, [])
        times = [float(r.t) for r, _ in strikes]
        out["go_ahead_t"].append(min((float(r.t) for r, _ in gos), default=np.nan))
        out["members_without_go_ahead"].append(
            tuple(sorted(members - {int(r.uav) for r, _ in gos})))
        out["strikes"].append(len(strikes))
        out["struck_by"].append(tuple(int(r.uav) for r, _ in strikes))
        out["first_strike_t"].append(min(times, default=np.nan))
        out["last_strike_t"].append(max(times, default=np.nan))
        out["incomplete"].append(any(d.get("incomplete", False) for _, d in strikes))
        out["aborts"].append(len(ab.get(cid, [])))
        killed = dead.get(cid)
        out["destroyed_t"].append(float(killed[0][0].t) if killed else np.nan)
        if not members:
            out["deadline_met"].append(None)
        elif p.request < 0:  # alone, or the global solution: no message to miss
            out["deadline_met"].append(True)
        else:
            g = acc_by_msg.get(p.decision)
            # on the time grid: with no hop delay the decision is sent at the go-ahead
            due = deadline(p.go_ahead)
            got = set() if g is None else set(g.loc[g["t"] <= due, "uav"].tolist())
            out["deadline_met"].append((members - {p.leader}) <= got)
        if killed:
            outcome = "destroyed"
        elif cid in cancelled:
            outcome = "cancelled"
        elif out["aborts"][-1]:
            outcome = "aborted"
        elif strikes:
            outcome = "struck"
        elif members:
            outcome = "committed"
        else:
            outcome = "infeasible" if not np.isnan(p.decision_t) else "undecided"
        out["outcome"].append(outcome)
        g = acc_by_msg.get(p.request) if p.request >= 0 else None
        out["reached"].append(0 if g is None else len(g))
        if p.request < 0:
            out["hops"].append(0)
        else:
            depth = [] if g is None else g[g["uav"].isin(members - {p.leader})]["depth"]
            out["hops"].append(int(max(depth)) if len(depth) else -1)
    for c, v in out.items():
        procs[c] = v if n else pd.Series(dtype=object)
    procs["msg"] = procs["request"]
    procs["succeeded"] = procs["outcome"] == "destroyed"
    return procs[list(COALITION_COLUMNS)]


__all__ = ["COALITION_COLUMNS", "coalitions"]
