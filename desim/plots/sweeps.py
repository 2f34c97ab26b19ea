"""Plot sweep results: a metric's mean and 95% CI against a grid key (matplotlib, headless)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from desim.atomic import atomic_path
from desim.errors import ScenarioError
from desim.sweeps.aggregate import aggregate
from desim.sweeps.store import read_results

#: Units of metrics whose names carry none.
METRIC_UNITS = {"efficiency": "%", "efficiency_distance": "%", "percent_completed": "%",
                "mission_time": "s"}

#: Name suffix -> unit, longest first.
SUFFIX_UNITS = (("_percent", "%"), ("_pct", "%"), ("_deg", "deg"), ("_rad", "rad"),
                ("_mps", "m/s"), ("_m", "m"), ("_s", "s"))


def metric_unit(name: str) -> str:
    """Unit of a metric from its name (``wall_time_s`` -> ``s``); ``""`` when unknown.

    Examples
    --------
    >>> metric_unit("wall_time_s"), metric_unit("efficiency"), metric_unit("near_misses")
    ('s', '%', '')
    """
    if name in METRIC_UNITS:
        return METRIC_UNITS[name]
    for suffix, unit in SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return ""


def _label(name: str, unit: str) -> str:
    return f"{name} ({unit})" if unit else name


def grid_ticks(values: Any, max_ticks: int = 12, min_gap: float = 0.04) -> np.ndarray | None:
    """A tick at every grid value, or ``None`` to leave the ticks to matplotlib.

    ``None`` for more than ``max_ticks`` values, or when two neighbours are
    closer than ``min_gap`` of the axis span (their labels would overlap).

    Examples
    --------
    >>> grid_ticks([1, 2, 3, 4, 5]).tolist()
    [1.0, 2.0, 3.0, 4.0, 5.0]
    >>> grid_ticks([0.0, 0.1, 0.5, 1.0, 2.0, 5.0]) is None
    True
    """
    ticks = np.sort(np.asarray(values, dtype=float))
    if not 1 < ticks.size <= max_ticks:
        return None
    if np.diff(ticks).min() < min_gap * (ticks[-1] - ticks[0]):
        return None
    return ticks


def dodge(groups: int, gap: float, width: float = 0.3) -> np.ndarray:
    """Horizontal offsets that set ``groups`` series apart at each x, so that their error
    bars do not overlap: spread evenly over ``width`` of the smallest ``gap`` between
    x values, centred on the true x.

    Examples
    --------
    >>> dodge(1, 10.0).tolist()
    [0.0]
    >>> dodge(3, 10.0).tolist()
    [-1.0, 0.0, 1.0]
    """
    if groups <= 1:
        return np.zeros(max(groups, 1))
    step = width * gap / groups
    return (np.arange(groups) - (groups - 1) / 2.0) * step


def _min_gap(values: Any) -> float:
    v = np.unique(np.asarray(values, dtype=float))
    if v.size < 2:
        return max(abs(float(v[0])) if v.size else 1.0, 1.0) * 0.1
    return float(np.diff(v).min())


def plot_sweep(
    folder: str | os.PathLike[str],
    x: str,
    y: str,
    *,
    hue: str | None = None,
    where: dict[str, Any] | None = None,
    out: str | os.PathLike[str] | None = None,
    width: int = 800,
    height: int = 500,
    dpi: int = 100,
) -> Path:
    """Draw mean and 95% CI of metric ``y`` against grid key ``x``, one line per ``hue``.

    The ``hue`` lines are dodged (:func:`dodge`) so that their error bars stand
    apart; the number of runs behind each point is in the title when it is the
    same for all, else beside each point.

    Parameters
    ----------
    folder : path-like
        A results folder (``results/<name>/``).
    x : str
        A grid key (the horizontal axis).
    y : str
        A metric.
    hue : str, optional
        Another grid key: one line per value, with a legend.
    where : dict, optional
        Fix other grid keys (``{"avoidance.method": "rca2d"}``); every grid key
        that varies must be ``x``, ``hue``, fixed here, or linked
        (``[[grid.linked]]``) to one of them.
    out : path-like, optional
        PNG to write (default ``FOLDER/<y>-vs-<x>[-by-<hue>].png``); written atomically.
    width, height : int, px
    dpi : int

    Returns
    -------
    Path

    Raises
    ------
    ScenarioError
        On a key that is not a grid key, a metric that is not stored, or a
        varying grid key that is neither plotted nor fixed.
    """
    folder = Path(folder)
    df = read_results(folder)
    grid, metrics, units = df.attrs["grid"], df.attrs["metrics"], df.attrs["units"]
    src = str(folder)
    for opt, key in (("--x", x), ("--hue", hue), *((f"--where {k}", k) for k in where or {})):
        if key is not None and key not in grid:
            raise ScenarioError(src, opt, "one of the grid keys " + ", ".join(grid), key)
    if y not in metrics:
        raise ScenarioError(src, "--y", "one of the metrics " + ", ".join(metrics), y)
    if hue == x:
        raise ScenarioError(src, "--hue", "a grid key other than --x", hue)
    for k, v in (where or {}).items():
        df = df[df[k] == v]
        if df.empty:
            raise ScenarioError(src, f"--where {k}", "a value of the grid", v)
    shown = {x, hue, *(where or {})}
    # a key linked to a plotted or fixed key is fixed by it ([[grid.linked]])
    tied = {k for g in df.attrs.get("linked", []) if shown & set(g) for k in g}
    for k in grid:
        if k not in shown and k not in tied and df[k].nunique() > 1:
            vals = ", ".join(str(v) for v in sorted(df[k].unique()))
            raise ScenarioError(src, "", f"every grid key that varies plotted or fixed: give "
                                f"{k} (values {vals}) as --hue or --where {k}=VALUE")
    by = [x] if hue is None else [hue, x]
    agg = aggregate(df, [y], by=by)
    fig, ax = plt.subplots(figsize=(width / dpi, height / dpi), dpi=dpi)
    series = [(None, agg)] if hue is None else list(agg.groupby(hue, sort=True))
    categorical = not pd.api.types.is_numeric_dtype(df[x]) or pd.api.types.is_bool_dtype(df[x])
    cats = sorted(df[x].astype(str).unique()) if categorical else []
    offsets = dodge(len(series), 1.0 if categorical else _min_gap(df[x].unique()))
    counts = agg["n_runs"].to_numpy()
    same_n = len(np.unique(counts)) <= 1
    for (value, g), shift in zip(series, offsets, strict=True):
        g = g.sort_values(x)
        at = (g[x].astype(str).map(cats.index) if categorical else g[x]).to_numpy(float)
        label = None if hue is None else f"{value}" + _partners(df, hue, value, {x, hue})
        bars = ax.errorbar(at + shift, g[f"{y}_mean"], yerr=g[f"{y}_ci95"].fillna(0.0),
                           marker="o", capsize=4, lw=1.2, label=label)
        if not same_n:  # each point's n beside it, in its line's colour
            for xv, yv, n in zip(at + shift, g[f"{y}_mean"], g["n_runs"], strict=True):
                if np.isfinite(yv):
                    ax.annotate(f"n={n}", (xv, yv), xytext=(4, 4), textcoords="offset points",
                                fontsize=7, color=bars[0].get_color())
    if categorical:
        ax.set_xticks(range(len(cats)))
        ax.set_xticklabels(cats)
    ticks = None if categorical else grid_ticks(df[x].unique())
    if ticks is not None:
        ax.set_xticks(ticks)
    ax.set_xlabel(_label(x, units.get(x, "")))
    ax.set_ylabel(_label(y, metric_unit(y)))
    fixed = "".join(f", {k} = {v}" for k, v in (where or {}).items())
    n_text = f", n = {counts[0]} runs per point" if same_n and len(counts) else ""
    ax.set_title(f"{df.attrs['sweep']}: {y}, mean ± 95% CI{fixed}{n_text}", fontsize=10)
    if hue is not None:
        ax.legend(title=_label(hue, units.get(hue, "")), fontsize=8)
    ax.grid(True, lw=0.3)
    fig.tight_layout()
    name = f"{y}-vs-{x}" + (f"-by-{hue}" if hue else "") + ".png"
    dest = Path(out) if out is not None else folder / name
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    plt.close(fig)
    return dest


def _partners(df: pd.DataFrame, key: str, value: Any, shown: set[str | None]) -> str:
    """``" (bitrate = 8644, slot = 0.0023)"``: the values of the keys linked to ``key``
    that go with ``value`` (``[[grid.linked]]``; short names), or ``""``."""
    group = next((g for g in df.attrs.get("linked", []) if key in g), [])
    rows = df[df[key] == value]
    parts = [f"{k.partition('.')[2]} = {_short(rows[k].iloc[0])}"
             for k in group if k not in shown and len(rows)]
    return f" ({', '.join(parts)})" if parts else ""


def _short(v: Any) -> str:
    """A legend's value: whole floats as integers (27423), others to 4 digits."""
    if isinstance(v, float | np.floating):
        return f"{int(v)}" if float(v).is_integer() and abs(v) < 1e15 else f"{v:.4g}"
    return str(v)
