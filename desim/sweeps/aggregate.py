"""Per-grid-point statistics of sweep results: mean, std and 95% confidence interval.

The confidence interval is the half-width ``t(0.975, n - 1) * std / sqrt(n)``
(Student's t, sample standard deviation), over the runs that finished without
error. A metric's missing values (NaN, e.g. an efficiency when no UAV arrived)
are left out of its statistics.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats

from desim.sweeps.store import failed


def ci_half_width(values: Sequence[float] | np.ndarray, confidence: float = 0.95) -> float:
    """Half-width of the t-distribution confidence interval of the mean.

    Examples
    --------
    >>> round(ci_half_width([1.0, 2.0, 3.0]), 4)   # t(0.975, 2) * 1 / sqrt(3)
    2.4841
    >>> ci_half_width([5.0])
    nan
    """
    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    n = len(x)
    if n < 2:
        return float("nan")
    t = stats.t.ppf(0.5 + confidence / 2, n - 1)
    return float(t * x.std(ddof=1) / math.sqrt(n))


def aggregate(df: pd.DataFrame, metrics: Sequence[str] | None = None, *,
              by: Sequence[str] | None = None, confidence: float = 0.95) -> pd.DataFrame:
    """One row per grid point with the statistics of each metric.

    Parameters
    ----------
    df : pandas.DataFrame
        From :func:`desim.sweeps.store.read_results`.
    metrics : sequence of str, optional
        Default: the sweep's metrics (``df.attrs["metrics"]``).
    by : sequence of str, optional
        Columns that make a point; default the grid keys (``df.attrs["grid"]``).
    confidence : float
        Level of the interval.

    Returns
    -------
    pandas.DataFrame
        Columns: the ``by`` keys, ``n_runs`` (runs without error), ``n_failed``,
        then ``<metric>_mean``, ``<metric>_std``, ``<metric>_ci95`` per metric.
    """
    metrics = list(metrics if metrics is not None else df.attrs.get("metrics", []))
    by = list(by if by is not None else df.attrs.get("grid", []))
    bad = [m for m in metrics if m not in df.columns]
    if bad:
        raise KeyError(f"no column {bad[0]!r} in the results")
    fail = failed(df) if "error" in df.columns else pd.Series(False, index=df.index)
    tag = f"ci{round(confidence * 100):d}"
    groups = df.groupby(by, sort=True, dropna=False) if by else [((), df)]
    rows = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        ok = g[~fail.loc[g.index]]
        row = dict(zip(by, key, strict=True))
        row["n_runs"] = len(ok)
        row["n_failed"] = int(fail.loc[g.index].sum())
        for m in metrics:
            x = pd.to_numeric(ok[m], errors="coerce").astype(float).dropna().to_numpy()
            row[f"{m}_mean"] = float(x.mean()) if len(x) else float("nan")
            row[f"{m}_std"] = float(x.std(ddof=1)) if len(x) > 1 else float("nan")
            row[f"{m}_{tag}"] = ci_half_width(x, confidence)
        rows.append(row)
    cols = [*by, "n_runs", "n_failed",
            *(f"{m}_{s}" for m in metrics for s in ("mean", "std", tag))]
    out = pd.DataFrame(rows, columns=cols)
    out.attrs.update(df.attrs)
    out.attrs["ci"] = tag
    return out


def to_long(agg: pd.DataFrame, metrics: Sequence[str] | None = None) -> pd.DataFrame:
    """The output of :func:`aggregate` with one row per (grid point, metric).

    Columns: the grid keys, ``metric``, ``n_runs``, ``n_failed``, ``mean``, ``std``
    and the interval column (``ci95``).
    """
    metrics = list(metrics if metrics is not None else agg.attrs.get("metrics", []))
    stat_names = ["mean", "std", agg.attrs.get("ci", "ci95")]
    keys = list(agg.columns[: list(agg.columns).index("n_runs")])
    rows = []
    for _, r in agg.iterrows():
        for m in metrics:
            rows.append({**{k: r[k] for k in keys}, "metric": m, "n_runs": r["n_runs"],
                         "n_failed": r["n_failed"],
                         **{s: r[f"{m}_{s}"] for s in stat_names}})
    return pd.DataFrame(rows, columns=[*keys, "metric", "n_runs", "n_failed", *stat_names])
