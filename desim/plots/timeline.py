"""Pictures of a run's protocol: the coalition timeline (PNG) and an animation (GIF).

``plot_timeline`` draws one horizontal lane per coalition process of
:func:`desim.analysis.coalitions`: request -> proposals -> decision ->
go-ahead deadline, go-ahead -> strikes -> target destroyed, with a red cross
at the deadline a member missed. ``animate_run`` draws the UAVs of
``states.parquet`` moving (with their ids and a short tail), the radio links
between UAVs within ``network.comm_range`` when the radio is limited, the
copies of messages received between frames (coloured by hop), and the targets
the run's instance (or scenario file) places, moving as the viewer moves them,
pale until detected and grey once destroyed.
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
from matplotlib.collections import LineCollection, PathCollection
from matplotlib.path import Path as MplPath
from matplotlib.textpath import TextPath
from matplotlib.transforms import IdentityTransform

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
    labels: int = 30,
) -> Path:
    """Write a GIF of a run: UAVs, radio links, targets and the messages on the air.

    The frames are blitted: the axes, grid and region are drawn once, and each
    frame restores them and draws only what moves (UAVs with their ids and
    tails, links, targets, the copies received since the previous frame
    coloured by hop). Targets and floods come from the same data as the viewer
    page (:mod:`desim.viewer.data`).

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
    labels : int
        UAV ids are written while a frame has at most this many UAVs.

    Returns
    -------
    Path
        The GIF written.

    Raises
    ------
    FileNotFoundError
        When the run has no fleet samples.
    """
    from PIL import Image, ImageDraw

    from desim.viewer.data import floods, radio_ranges, run_region, run_targets, target_position

    run = load(run_dir)
    st = run.states
    if st is None:
        raise FileNotFoundError(f"{run.path / 'states.parquet'} has no samples")
    times = np.sort(st["t"].unique())
    pick = np.unique(np.linspace(0, len(times) - 1, min(frames, len(times))).astype(int))
    X = st.pivot_table(index="t", columns="uav", values="x", aggfunc="last").reindex(times)
    Y = st.pivot_table(index="t", columns="uav", values="y", aggfunc="last").reindex(times)
    uavs = X.columns.to_numpy()
    X, Y = X.to_numpy(float), Y.to_numpy(float)
    comm = radio_ranges(run.summary)["comm_range"]
    region = run_region(run.summary)
    targets = run_targets(run)
    msgs, _ = floods(run.trace, limit=10_000)
    recv = np.array([(e[0], e[1], e[2], e[3]) for m in msgs for e in m["recv"]], dtype=float)
    recv = recv[np.argsort(recv[:, 0], kind="stable")] if len(recv) else np.empty((0, 4))
    col = {int(u): k for k, u in enumerate(uavs)}

    fig, ax = plt.subplots(figsize=(size, size), dpi=dpi)
    lo = np.array([np.nanmin(X), np.nanmin(Y)])
    hi = np.array([np.nanmax(X), np.nanmax(Y)])
    if targets:
        txy = np.array([[t["x"], t["y"]] for t in targets])
        lo, hi = np.minimum(lo, txy.min(0)), np.maximum(hi, txy.max(0))
    if region:
        lo, hi = np.minimum(lo, 0.0), np.maximum(hi, region)
        ax.plot([0, region[0], region[0], 0, 0], [0, 0, region[1], region[1], 0],
                lw=0.6, ls=":", color="0.6")
    pad = 0.05 * max(float(np.max(hi - lo)), 1.0)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{run.path.name}", fontsize=9)
    colours = plt.cm.tab10(np.arange(len(uavs)) % 10)
    hop_colours = plt.cm.Dark2(np.arange(8))
    moving = []  # every artist drawn per frame, animated so the background leaves them out

    def anim(artist):
        artist.set_animated(True)
        moving.append(artist)
        return artist

    tails = anim(LineCollection([], linewidths=0.8, colors=colours))
    ax.add_collection(tails)
    links = anim(ax.plot([], [], lw=0.4, color="0.5", zorder=1)[0])
    spread = anim(LineCollection([], linewidths=1.6, zorder=2))
    ax.add_collection(spread)
    dots = anim(ax.scatter([], [], s=20, zorder=3))
    tgt = anim(ax.scatter([], [], marker="D", s=28, zorder=2, edgecolors="darkred",
                          linewidths=0.6))
    names = anim(_labels([str(u) for u in uavs], 6.5 * dpi / 72.0, "k", ax))
    tnames = anim(_labels([f"T{t['id']}" for t in targets], 6.5 * dpi / 72.0, "darkred", ax))
    shift = np.array([0.02, 0.015]) * (hi - lo + 2 * pad)  # labels beside their glyphs
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    t_prev = -np.inf
    for i in pick:
        t = float(times[i])
        px, py = X[i], Y[i]
        here = np.isfinite(px) & np.isfinite(py)
        dots.set_offsets(np.column_stack([px[here], py[here]]))
        dots.set_color(colours[here])
        a = max(0, i - tail)
        segs = [np.column_stack([X[a:i + 1, k], Y[a:i + 1, k]]) for k in range(len(uavs))]
        tails.set_segments([sg[np.isfinite(sg).all(1)] for sg in segs])
        show = here.sum() <= labels
        names.set_visible(bool(show))
        names.set_offsets(np.column_stack([px, py]) + shift)  # NaN: that UAV is not drawn
        if comm and here.sum() > 1:
            p = np.column_stack([px[here], py[here]])
            u, v = np.triu_indices(len(p), 1)
            near = np.hypot(*(p[u] - p[v]).T) <= comm
            pts = np.stack([p[u[near]], p[v[near]], np.full((near.sum(), 2), np.nan)], 1)
            links.set_data(pts[..., 0].ravel(), pts[..., 1].ravel())
        # copies received since the previous frame, sender -> receiver, by hop
        now = recv[(recv[:, 0] > t_prev) & (recv[:, 0] <= t)] if len(recv) else recv
        lines, cs = [], []
        for _, rx, tx, h in now:
            a_, b_ = col.get(int(tx)), col.get(int(rx))
            if a_ is None or b_ is None or not (here[a_] and here[b_]):
                continue
            lines.append([(px[a_], py[a_]), (px[b_], py[b_])])
            cs.append(hop_colours[(max(int(h), 1) - 1) % len(hop_colours)])
        spread.set_segments(lines)
        spread.set_color(cs if cs else "k")
        if targets:
            pos = [target_position(tg, t, region) for tg in targets]
            tgt.set_offsets(pos)
            tgt.set_facecolor(["0.75" if tg["destroyed"] is not None and tg["destroyed"] <= t
                               else ("tab:red" if tg["detected"] is not None
                                     and tg["detected"] <= t else "mistyrose")
                               for tg in targets])
            tnames.set_offsets(np.asarray(pos) + shift * (1.0, -1.5))
        canvas.restore_region(background)
        for artist in moving:
            ax.draw_artist(artist)
        canvas.blit(fig.bbox)
        rgb = Image.frombuffer("RGBA", canvas.get_width_height(),
                               bytes(canvas.buffer_rgba())).convert("RGB")
        # the clock by Pillow, in the frame's corner: a text artist would cost more
        # than everything else of the frame
        ImageDraw.Draw(rgb).text((4, 2), f"t = {t:.0f} s" + (
            f"  {len(lines)} copies received" if lines else ""), fill=(0, 0, 0))
        images.append(rgb.quantize(colors=64, method=Image.Quantize.FASTOCTREE))
        t_prev = t
    plt.close(fig)
    dest = Path(out) if out is not None else run.path / "run.gif"
    with tempfile.TemporaryDirectory() as scratch:  # Pillow picks the format by extension
        gif = Path(scratch) / "run.gif"
        images[0].save(gif, save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0)
        write_bytes(dest, gif.read_bytes())
    return dest


def _labels(texts: list[str], px: float, colour: str, ax) -> PathCollection:
    """One collection of text-shaped paths (``px`` pixels high, in polygons), placed by
    their offsets in data coordinates: each frame draws it as one artist, much faster
    than as many text artists."""
    paths = []
    for text in texts:
        tp = TextPath((0.0, 0.0), text, size=px)
        parts = [MplPath(p) for p in tp.to_polygons(closed_only=True)]
        paths.append(MplPath.make_compound_path(*parts) if parts
                     else MplPath(np.zeros((1, 2))))
    coll = PathCollection(paths, facecolors=colour, edgecolors="none", zorder=4,
                          offsets=np.full((len(paths), 2), np.nan),
                          offset_transform=ax.transData)
    coll.set_transform(IdentityTransform())
    ax.add_collection(coll, autolim=False)
    return coll


__all__ = ["animate_run", "plot_timeline"]
