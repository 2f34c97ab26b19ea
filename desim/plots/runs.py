"""Pictures of a run folder (matplotlib, headless).

``plot_run`` draws the trajectories from ``states.parquet`` (a top view; a
side view too when the run leaves the plane) and marks every near miss from
``trace.parquet``; with ten UAVs or fewer it names them at their starts, and it
marks a search-and-prosecute run's targets where they start and where they are
detected (Figs. 5.7-5.13). A rendezvous run (``eta`` rows in the trace) also gets the
members' ETAs and speeds against time (Figs. 6.2-6.9). ``plot_uav`` draws one
UAV's sampled state against time: for the flying wing its bank, altitude,
airspeed and control surfaces (Fig. 3.8).
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from desim.atomic import atomic_path
from desim.runfolder import Run
from desim.scenarios.units import LENGTH
from desim.trace import decode_data


def _unit(run: Run) -> tuple[str, float]:
    """The run's length unit (as its scenario file gave it) and metres per unit."""
    try:
        unit = run.summary["parameters"]["units"]["length"]
        return unit, LENGTH[unit]
    except (KeyError, TypeError):
        return "m", 1.0


def _states(run: Run) -> pd.DataFrame:
    if run.states is None:
        raise FileNotFoundError(
            f"{run.path / 'states.parquet'} has no samples (was trace.sample_every 0?)")
    return run.states


def _mark_targets(ax, run: Run, trace: pd.DataFrame, scale: float) -> None:
    """A search-and-prosecute run's targets: an ``x`` where each starts (from the
    summary's ``instance``) and a star where each is detected (``detect`` rows), named
    with the detecting UAV and the time when there are six detections or fewer."""
    instance = run.summary.get("instance")
    targets = instance.get("targets", []) if isinstance(instance, dict) else []
    for k, tgt in enumerate(targets):
        x, y = tgt["pos"][0] / scale, tgt["pos"][1] / scale
        ax.plot(x, y, "kx", ms=6, mew=1.2, label="target start" if k == 0 else None)
        ax.annotate(f"T{tgt['id']}", (x, y), xytext=(4, 4), textcoords="offset points",
                    fontsize=8)
    seen = trace[trace["kind"] == "detect"]
    if not len(seen):
        return
    seen = decode_data(seen)
    ax.scatter(seen["data.x"] / scale, seen["data.y"] / scale, marker="*", s=60,
               color="k", label="detection", zorder=3)
    if len(seen) <= 6:
        for _, r in seen.iterrows():
            ax.annotate(f"T{r['target']} by U{r['uav']}, {r['t']:.1f} s",
                        (r["data.x"] / scale, r["data.y"] / scale), xytext=(4, -10),
                        textcoords="offset points", fontsize=7)


def plot_run(
    run_dir: str | os.PathLike[str], out: str | os.PathLike[str] | None = None, *,
    dpi: int = 120,
) -> Path:
    """Draw a run's trajectories with its near misses marked.

    Parameters
    ----------
    run_dir : path-like
        A run folder (``states.parquet``, ``trace.parquet``, ``summary.json``).
    out : path-like, optional
        PNG to write (default ``RUN_DIR/trajectories.png``); written atomically.
    dpi : int

    Returns
    -------
    Path
        The PNG written.

    Raises
    ------
    FileNotFoundError
        When the folder has no ``states.parquet`` (sampling was off).
    """
    run_dir = Path(run_dir)
    run = Run.read(run_dir)
    states = _states(run)
    trace = run.trace
    unit, scale = _unit(run)
    near = trace[trace["kind"] == "near_miss"]
    near = decode_data(near) if len(near) else near
    three_d = float(np.ptp(states["z"].to_numpy())) > 1e-6
    eta = trace[trace["kind"] == "eta"]
    eta = decode_data(eta) if len(eta) else eta
    ncols = (2 if three_d else 1) + (2 if len(eta) else 0)
    fig, axes = plt.subplots(1, ncols, figsize=(7 * ncols, 7), squeeze=False)
    if len(eta):
        for uav, rows in eta.groupby("uav", sort=True):
            axes[0, -2].plot(rows["t"], rows["data.eta"], lw=0.9, label=f"U{uav}")
            axes[0, -1].plot(rows["t"], rows["data.speed"], lw=0.9)
        for ax, what in ((axes[0, -2], "ETA (s)"), (axes[0, -1], "speed (m/s)")):
            ax.set_xlabel("time (s)")
            ax.set_ylabel(what)
            ax.grid(True, lw=0.3)
        axes[0, -2].set_title("ETA to the rendezvous point")
        axes[0, -1].set_title("speed")
        if eta["uav"].nunique() <= 10:
            axes[0, -2].legend(loc="upper right")
    views = [("x", "y", "top view")] + ([("x", "z", "side view")] if three_d else [])
    named = states["uav"].nunique() <= 10
    for ax, (a, b, title) in zip(axes[0][: len(views)], views, strict=True):
        for uav, track in states.groupby("uav", sort=True):
            (line,) = ax.plot(track[a] / scale, track[b] / scale, lw=0.6, alpha=0.7)
            if named:
                x0, y0 = track[a].iloc[0] / scale, track[b].iloc[0] / scale
                ax.plot(x0, y0, "o", ms=3, color=line.get_color())
                ax.annotate(f"U{uav}", (x0, y0), xytext=(3, -9), textcoords="offset points",
                            fontsize=8, color=line.get_color())
        if b == "y":
            _mark_targets(ax, run, trace, scale)
        if len(near) and f"data.{a}" in near:
            ax.scatter(near[f"data.{a}"] / scale, near[f"data.{b}"] / scale, s=30,
                       facecolors="none", edgecolors="red", linewidths=1.2,
                       label=f"near miss ({len(near)})", zorder=3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
        ax.set_xlabel(f"{a} ({unit})")
        ax.set_ylabel(f"{b} ({unit})")
        ax.set_title(title)
        if b == "y":
            ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, lw=0.3)
    n_uav = states["uav"].nunique()
    fig.suptitle(f"{run_dir.name}: {n_uav} UAVs, t = {states['t'].min():.0f}-"
                 f"{states['t'].max():.0f} s")
    fig.tight_layout()
    dest = Path(out) if out is not None else run_dir / "trajectories.png"
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    plt.close(fig)
    return dest


#: Panels of :func:`plot_uav`, column by column: (column, label, factor; None: length
#: unit), for the flying wing (True) and for point masses.
_UAV_PANELS = {
    True: (("bank", "bank (deg)", 180 / np.pi), ("z", "altitude ({unit})", None),
           ("airspeed", "airspeed (m/s)", 1.0), ("aileron", "aileron (deg)", 180 / np.pi),
           ("elevator", "elevator (deg)", 180 / np.pi), ("throttle", "throttle", 1.0)),
    False: (("heading", "heading (deg)", 180 / np.pi), ("z", "altitude ({unit})", None),
            ("speed", "speed (m/s)", 1.0)),
}


def plot_uav(
    run_dir: str | os.PathLike[str], uav: int, out: str | os.PathLike[str] | None = None, *,
    dpi: int = 120,
) -> Path:
    """Draw one UAV's sampled state against time, shaded where it was avoiding.

    A flying-wing run (its samples have ``bank``, ``elevator``, ...) gets the
    six panels of Fig. 3.8: bank, altitude and airspeed, and aileron, elevator
    and throttle; a point-mass run gets heading, altitude and speed.

    Parameters
    ----------
    run_dir : path-like
        A run folder.
    uav : int
        The UAV's id.
    out : path-like, optional
        PNG to write (default ``RUN_DIR/uav-<id>.png``); written atomically.

    Raises
    ------
    KeyError
        When the run has no samples of that UAV.
    """
    run_dir = Path(run_dir)
    run = Run.read(run_dir)
    states = _states(run)
    track = states[states["uav"] == uav].sort_values("t")
    if track.empty:
        have = sorted(states["uav"].unique().tolist())
        shown = ", ".join(map(str, have[:10])) + (", ..." if len(have) > 10 else "")
        raise KeyError(f"no samples of UAV {uav} (sampled: {shown or 'none'})")
    unit, scale = _unit(run)
    panels = _UAV_PANELS["bank" in track]
    cols = 2 if len(panels) > 3 else 1
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(11, 2.4 * rows + 1), sharex=True,
                             squeeze=False)
    order = axes.T.ravel()
    t = track["t"].to_numpy()
    avoiding = (track["mode"].astype(str) == "avoiding").to_numpy()
    for ax, (col, label, factor) in zip(order, panels, strict=False):
        y = track[col].to_numpy() * (1.0 / scale if factor is None else factor)
        ax.plot(t, y, lw=1.0)
        if avoiding.any():
            lo, hi = np.nanmin(y), np.nanmax(y)
            ax.fill_between(t, lo, hi, where=avoiding, color="orange", alpha=0.2, lw=0,
                            step="mid", label="avoiding")
        ax.set_ylabel(label.format(unit=unit))
        ax.grid(True, lw=0.3)
    for ax in order[len(panels):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    if avoiding.any():
        order[0].legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{run_dir.name}: UAV {uav}")
    fig.tight_layout()
    dest = Path(out) if out is not None else run_dir / f"uav-{uav}.png"
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    plt.close(fig)
    return dest
