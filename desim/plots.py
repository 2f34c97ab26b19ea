"""Pictures of a run folder (matplotlib, headless).

``plot_run`` draws the trajectories from ``states.parquet`` (a top view; a
side view too when the run leaves the plane) and marks every near miss from
``trace.parquet``. A rendezvous run (``eta`` rows in the trace) also gets the
members' ETAs and speeds against time (Figs. 6.2-6.9).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from desim.atomic import atomic_path
from desim.trace import decode_data
from scenarios.units import LENGTH


def _unit(run_dir: Path) -> tuple[str, float]:
    """The run's length unit (as its scenario file gave it) and metres per unit."""
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
        unit = summary["parameters"]["units"]["length"]
        return unit, LENGTH[unit]
    except (OSError, KeyError, ValueError):
        return "m", 1.0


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
    states = pd.read_parquet(run_dir / "states.parquet")
    if states.empty:
        raise FileNotFoundError(
            f"{run_dir / 'states.parquet'} has no samples (was trace.sample_every 0?)"
        )
    trace = pd.read_parquet(run_dir / "trace.parquet")
    unit, scale = _unit(run_dir)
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
    for ax, (a, b, title) in zip(axes[0][: len(views)], views, strict=True):
        for _, track in states.groupby("uav", sort=True):
            ax.plot(track[a] / scale, track[b] / scale, lw=0.6, alpha=0.7)
        if len(near) and f"data.{a}" in near:
            ax.scatter(near[f"data.{a}"] / scale, near[f"data.{b}"] / scale, s=30,
                       facecolors="none", edgecolors="red", linewidths=1.2,
                       label=f"near miss ({len(near)})", zorder=3)
            ax.legend(loc="upper right")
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
