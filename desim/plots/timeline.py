"""Pictures of a run's protocol: the coalition timeline (PNG) and an animation (GIF).

``plot_timeline`` draws one horizontal lane per coalition process of
:func:`desim.analysis.coalitions`: request -> proposals -> decision ->
go-ahead deadline, go-ahead -> strikes -> target destroyed, with a red cross
at the deadline a member missed. ``animate_run`` draws the UAVs of
``states.parquet`` moving (with a short tail), the radio links between UAVs
within ``network.comm_range`` when the radio is limited, and the targets the
scenario file places (random targets are not in the run folder, so they are
not drawn); a target turns grey once the trace says it was destroyed.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.animation import FuncAnimation, PillowWriter

from desim.analysis import TraceError, coalitions, load
from desim.atomic import atomic_path, write_bytes
from desim.runfolder import TRACE_FILE

#: Marker, colour and label per step of a coalition process.
_STEPS = (
    ("request_t", "o", "tab:blue", "request"),
    ("proposal", "|", "tab:cyan", "proposal"),
    ("decision_t", "s", "tab:purple", "decision"),
    ("go_ahead", "|", "black", "go-ahead deadline"),
    ("go_ahead_t", ">", "tab:orange", "go-ahead"),
    ("strike", "x", "tab:red", "strike"),
    ("destroyed_t", "*", "black", "target destroyed"),
    ("missed", "X", "red", "deadline missed"),
)


def plot_timeline(
    run_dir: str | os.PathLike[str], out: str | os.PathLike[str] | None = None, *,
    dpi: int = 100, width: float = 10.0, max_lanes: int = 60,
) -> Path:
    """Draw the per-coalition timeline of a search-and-prosecute run.

    Parameters
    ----------
    run_dir : path-like
        A run folder.
    out : path-like, optional
        PNG to write (default ``RUN_DIR/timeline.png``); written atomically.
    dpi : int
    width : float, in
        Figure width; the height is 0.25 in per lane plus 1.5 in (at least 3 in).
    max_lanes : int
        At most this many processes are drawn (the first by request time);
        formed coalitions come first when there are more.

    Returns
    -------
    Path
        The PNG written.

    Raises
    ------
    TraceError
        When the run has no coalition process (a run of another kind).
    """
    run = load(run_dir)
    tr = run.trace
    co = coalitions(tr).reset_index(drop=True)
    if not len(co):
        raise TraceError(str(run.path / TRACE_FILE), "", "a run with coalition processes "
                         "(this one has no coalition_request or coalition_decision rows; "
                         "search-and-prosecute runs have them)")
    co["pid"] = np.arange(len(co))
    if len(co) > max_lanes:
        formed = co[co["members"].map(len) > 0]
        co = pd.concat([formed, co.drop(formed.index)]).head(max_lanes).sort_values("pid")
    props = tr[tr["kind"] == "proposal"]
    strikes = tr[tr["kind"] == "strike"]
    planned = [json.loads(d).get("planned_t") for d in strikes["data"]]
    lanes = len(co)
    fig, ax = plt.subplots(figsize=(width, max(3.0, 0.25 * lanes + 1.5)))
    seen: set[str] = set()

    def mark(xs: list[float], y: float, step: tuple[str, str, str, str]) -> None:
        _, marker, colour, label = step
        xs = [x for x in xs if x is not None and np.isfinite(x)]
        if not xs:
            return
        ax.scatter(xs, [y] * len(xs), marker=marker, color=colour, s=40, zorder=3,
                   label=None if label in seen else label)
        seen.add(label)

    for y, r in enumerate(co.itertuples()):
        ends = [r.request_t, r.decision_t, r.go_ahead_t, r.last_strike_t, r.destroyed_t]
        end = np.nanmax(np.asarray(ends, dtype=float))
        colour = "tab:green" if r.succeeded else "0.6"
        ax.plot([r.request_t, end], [y, y], color=colour, lw=2, alpha=0.5, zorder=1)
        own = props[(props["other"] == r.leader) & (props["target"] == r.target)
                    & (props["t"] >= r.request_t) & (props["t"] <= r.go_ahead)]
        struck = [t for t, tg, p in zip(strikes["t"], strikes["target"], planned, strict=True)
                  if tg == r.target and p is not None and r.members and p == r.strike_t]
        for step in _STEPS:
            key = step[0]
            if key == "proposal":
                mark(own["t"].tolist(), y, step)
            elif key == "strike":
                mark(struck, y, step)
            elif key in ("request_t", "go_ahead") and r.alone:
                continue
            elif key == "missed":  # a member had not accepted the decision by the deadline
                if r.deadline_met is not None and not r.deadline_met and r.members:
                    mark([r.go_ahead], y, step)
            else:
                mark([getattr(r, key)], y, step)
    ax.set_yticks(range(lanes))
    ax.set_yticklabels([f"U{r.leader}->T{r.target}{' (S1)' if r.alone else ''}"
                        for r in co.itertuples()], fontsize=7)
    ax.set_ylim(lanes - 0.5, -0.5)
    ax.set_xlabel("t (s)")
    ax.grid(True, axis="x", lw=0.3)
    if seen:
        ax.legend(loc="upper right", fontsize=7, ncols=2)
    ax.set_title(f"{run.path.name}: {len(co)} coalition processes")
    fig.tight_layout()
    dest = Path(out) if out is not None else run.path / "timeline.png"
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    plt.close(fig)
    return dest


def animate_run(
    run_dir: str | os.PathLike[str], out: str | os.PathLike[str] | None = None, *,
    frames: int = 100, fps: int = 10, dpi: int = 60, size: float = 6.0, tail: int = 10,
) -> Path:
    """Write a GIF of a run: UAVs, radio links and the scenario's targets.

    Parameters
    ----------
    run_dir : path-like
        A run folder with fleet samples (``states.parquet``).
    out : path-like, optional
        GIF to write (default ``RUN_DIR/run.gif``); written atomically.
    frames : int
        At most this many frames, evenly spread over the samples.
    fps : int
    dpi : int
    size : float, in
        Figure side (``size * dpi`` pixels).
    tail : int
        Samples of track drawn behind each UAV.

    Returns
    -------
    Path
        The GIF written.

    Raises
    ------
    FileNotFoundError
        When the run has no fleet samples.
    """
    run = load(run_dir)
    st = run.states
    if st is None:
        raise FileNotFoundError(f"{run.path / 'states.parquet'} has no samples")
    times = np.sort(st["t"].unique())
    pick = times[np.unique(np.linspace(0, len(times) - 1, min(frames, len(times))).astype(int))]
    uavs = np.sort(st["uav"].unique())
    xy = {u: g.set_index("t")[["x", "y"]] for u, g in st.groupby("uav")}
    params = run.summary.get("parameters", {})
    net = params.get("network", {})
    comm = net.get("comm_range") if net.get("mode") == "limited" else None
    placed = (run.summary.get("instance") or {}).get("targets") or params.get("targets", [])
    targets = [(int(t["id"]), *map(float, t["pos"][:2])) for t in placed if "pos" in t]
    dead = run.trace[run.trace["kind"] == "target_destroyed"]
    t_dead = dict(zip(dead["target"].astype(int), dead["t"], strict=True))

    fig, ax = plt.subplots(figsize=(size, size))
    lo = st[["x", "y"]].min().to_numpy()
    hi = st[["x", "y"]].max().to_numpy()
    if targets:
        txy = np.array([t[1:] for t in targets])
        lo, hi = np.minimum(lo, txy.min(0)), np.maximum(hi, txy.max(0))
    pad = 0.05 * max(float(np.max(hi - lo)), 1.0)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    colours = plt.cm.tab10(np.arange(len(uavs)) % 10)
    dots = ax.scatter(np.zeros(len(uavs)), np.zeros(len(uavs)), c=colours, s=20, zorder=3)
    tails = [ax.plot([], [], lw=0.8, color=c)[0] for c in colours]
    links = ax.plot([], [], lw=0.4, color="0.5", zorder=1)[0]
    tgt = (ax.scatter([t[1] for t in targets], [t[2] for t in targets], marker="^", s=40,
                      c="tab:red", zorder=2) if targets else None)
    title = ax.set_title("")

    def draw(t: float) -> list:
        pos = np.array([xy[u].loc[:t].iloc[-1].to_numpy() if (xy[u].index <= t).any()
                        else [np.nan, np.nan] for u in uavs])
        dots.set_offsets(pos)
        for line, u in zip(tails, uavs, strict=True):
            seg = xy[u].loc[:t].tail(tail)
            line.set_data(seg["x"], seg["y"])
        if comm:
            i, j = np.triu_indices(len(uavs), 1)
            d = np.hypot(*(pos[i] - pos[j]).T)
            near = d <= comm
            segs = [(pos[a], pos[b], (np.nan, np.nan)) for a, b in zip(i[near], j[near],
                                                                     strict=True)]
            pts = np.array([p for s in segs for p in s]) if segs else np.empty((0, 2))
            links.set_data(pts[:, 0], pts[:, 1])
        if tgt is not None:
            tgt.set_color(["0.7" if t_dead.get(k, np.inf) <= t else "tab:red"
                           for k, _, _ in targets])
        title.set_text(f"{run.path.name}  t = {t:.0f} s")
        return [dots, links, title, *tails]

    anim = FuncAnimation(fig, draw, frames=pick, blit=False)
    dest = Path(out) if out is not None else run.path / "run.gif"
    with tempfile.TemporaryDirectory() as scratch:  # Pillow picks the format by extension
        gif = Path(scratch) / "run.gif"
        anim.save(gif, writer=PillowWriter(fps=fps), dpi=dpi)
        write_bytes(dest, gif.read_bytes())
    plt.close(fig)
    return dest


__all__ = ["animate_run", "plot_timeline"]
