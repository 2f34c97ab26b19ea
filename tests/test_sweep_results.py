"""Reading, aggregating and plotting sweep results."""

from __future__ import annotations

import math
import struct

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from desim.cli import main
from desim.plots.sweeps import metric_unit
from desim.sweeps.aggregate import aggregate, ci_half_width, to_long
from desim.sweeps.runner import run_sweep
from desim.sweeps.spec import load_sweep
from desim.sweeps.store import read_results
from tests.sweep_files import write_sweep


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A finished 2 x 2 x 3-seed sweep; returns its results folder."""
    tmp = tmp_path_factory.mktemp("sweep")
    run_sweep(load_sweep(write_sweep(tmp, seeds=3, grid={
        "random_flights.count": [4, 6], "avoidance.method": ["none", "rca2d"],
        "random_flights.measure": [200.0]})), tmp, workers=0)
    return tmp / "short"


def test_ci_is_the_t_interval():
    x = [3.0, 5.0, 4.0, 8.0]
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=np.mean(x), scale=stats.sem(x))
    assert ci_half_width(x) == pytest.approx((hi - lo) / 2)
    assert math.isnan(ci_half_width([1.0, float("nan")]))


def test_aggregate_per_point(results):
    df = read_results(results)
    assert df.attrs["grid"] == ["random_flights.count", "avoidance.method",
                                "random_flights.measure"]
    agg = aggregate(df, ["near_misses", "conflicts"])
    assert len(agg) == 4
    assert (agg["n_runs"] == 3).all() and (agg["n_failed"] == 0).all()
    one = df[(df["random_flights.count"] == 6) & (df["avoidance.method"] == "rca2d")]
    row = agg[(agg["random_flights.count"] == 6) & (agg["avoidance.method"] == "rca2d")].iloc[0]
    assert row["conflicts_mean"] == pytest.approx(one["conflicts"].mean())
    assert row["conflicts_std"] == pytest.approx(one["conflicts"].std(ddof=1))
    assert row["conflicts_ci95"] == pytest.approx(ci_half_width(one["conflicts"]))
    long = to_long(agg, ["near_misses", "conflicts"])
    assert len(long) == 8 and set(long["metric"]) == {"near_misses", "conflicts"}


def test_aggregate_counts_failures_apart():
    df = pd.DataFrame({"k.a": [1, 1, 1, 2], "seed": [1, 2, 3, 1], "m": [1.0, 3.0, None, None],
                       "error": [None, None, "RuntimeError: x", "RuntimeError: x"]})
    agg = aggregate(df, ["m"], by=["k.a"])
    assert agg["n_runs"].tolist() == [2, 0] and agg["n_failed"].tolist() == [1, 1]
    assert agg["m_mean"].iloc[0] == 2.0 and math.isnan(agg["m_mean"].iloc[1])


def test_results_command_prints_the_means(results, capsys):
    assert main(["results", str(results)]) == 0
    out = capsys.readouterr().out
    df = read_results(results)
    assert "short: 12 runs, 4 grid points, 0 failed" in out
    for m in ("conflicts", "spawned"):
        for mean in df.groupby(["random_flights.count", "avoidance.method"])[m].mean():
            assert f"{mean:.4g}" in out
    assert main(["results", str(results), "--metric", "conflicts", "--csv"]) == 0
    csv = capsys.readouterr().out.splitlines()
    assert csv[0] == ("random_flights.count,avoidance.method,random_flights.measure,n_runs,"
                      "n_failed,conflicts_mean,conflicts_std,conflicts_ci95")
    assert len(csv) == 5


def test_results_of_a_folder_that_is_not_one(tmp_path, capsys):
    assert main(["results", str(tmp_path)]) == 2
    assert "expected a sweep results folder" in capsys.readouterr().err


def _png_size(path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def test_plot_writes_a_png_of_the_expected_size(results, tmp_path, capsys):
    out = tmp_path / "p.png"
    assert main(["plot", str(results), "--x", "random_flights.count", "--y", "conflicts",
                 "--hue", "avoidance.method", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert _png_size(out) == (800, 500)
    assert not list(tmp_path.glob(".*.tmp"))


def test_plot_default_name_and_where(results):
    from desim.plots.sweeps import plot_sweep

    png = plot_sweep(results, "random_flights.count", "near_misses",
                     where={"avoidance.method": "rca2d"}, width=640, height=480)
    assert png == results / "near_misses-vs-random_flights.count.png"
    assert _png_size(png) == (640, 480)


@pytest.mark.parametrize(("args", "expected"), [
    (["--x", "uav.speed", "--y", "conflicts"], "--x = \"uav.speed\": expected one of the grid"),
    (["--x", "random_flights.count", "--y", "wall"], "--y = \"wall\": expected one of the"),
    (["--x", "random_flights.count", "--y", "conflicts"], "give avoidance.method (values none, "
                                                          "rca2d) as --hue or --where"),
])
def test_plot_refuses_bad_keys(results, capsys, args, expected):
    assert main(["plot", str(results), *args]) == 2
    assert expected in capsys.readouterr().err


def test_metric_units():
    assert metric_unit("decision_time_s") == "s"
    assert metric_unit("miss_distance_m") == "m"
    assert metric_unit("efficiency") == "%"
    assert metric_unit("near_misses") == ""


def test_plot_dodges_the_hue_lines_and_gives_n(results, tmp_path, monkeypatch):
    import matplotlib.figure

    from desim.plots.sweeps import plot_sweep

    seen = []
    save = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda fig, *a, **k: (seen.append(fig), save(fig, *a, **k))[1])
    plot_sweep(results, "random_flights.count", "conflicts", hue="avoidance.method",
               out=tmp_path / "p.png")
    ax = seen[0].axes[0]
    xs = [np.asarray(c.lines[0].get_xdata()) for c in ax.containers]  # the errorbar lines
    assert len(xs) == 2  # one line per method, at counts 4 and 6 but set apart
    left, right = xs
    assert np.all(left < right) and np.all(np.abs(left - right) <= 0.3 * 2 + 1e-9)
    assert np.allclose((left + right) / 2, [4, 6])
    assert "n = 3 runs per point" in ax.get_title()


@pytest.fixture(scope="module")
def linked_results(tmp_path_factory):
    """A finished sweep: method x (count, measure) linked, 2 seeds; its results folder."""
    tmp = tmp_path_factory.mktemp("linked")
    run_sweep(load_sweep(write_sweep(tmp, seeds=2, grid={"avoidance.method": ["none", "rca2d"]},
                                     linked=[{"random_flights.count": [4, 6],
                                              "random_flights.measure": [100.0, 150.0]}])),
              tmp, workers=0)
    return tmp / "short"


def test_linked_keys_are_grid_columns(linked_results, capsys):
    df = read_results(linked_results)
    assert df.attrs["grid"] == ["avoidance.method", "random_flights.count",
                                "random_flights.measure"]
    assert df.attrs["linked"] == [["random_flights.count", "random_flights.measure"]]
    assert len(df) == 8
    agg = aggregate(df)
    assert len(agg) == 4 and (agg["n_runs"] == 2).all()
    assert set(zip(agg["random_flights.count"], agg["random_flights.measure"],
                   strict=True)) == {(4, 100.0), (6, 150.0)}
    assert main(["results", str(linked_results), "--csv"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("avoidance.method,random_flights.count,random_flights.measure,"
                             "n_runs,n_failed,")
    assert len(out) == 5


def test_plot_hue_on_a_linked_key_needs_no_where_for_its_partner(linked_results, tmp_path,
                                                                 monkeypatch, capsys):
    import matplotlib.axes

    from desim.plots.sweeps import plot_sweep

    labels = []
    legend = matplotlib.axes.Axes.legend
    monkeypatch.setattr(matplotlib.axes.Axes, "legend", lambda ax, *a, **k: (
        labels.extend(ax.get_legend_handles_labels()[1]), legend(ax, *a, **k))[1])
    png = plot_sweep(linked_results, "avoidance.method", "conflicts",
                     hue="random_flights.count", out=tmp_path / "a.png")
    assert png.is_file()
    assert labels == ["4 (measure = 100)", "6 (measure = 150)"]  # the partner in the legend
    assert main(["plot", str(linked_results), "--x", "random_flights.measure", "--y",
                 "conflicts", "--hue", "avoidance.method", "--out",
                 str(tmp_path / "b.png")]) == 0
    # fixing one linked key fixes the other
    assert main(["plot", str(linked_results), "--x", "avoidance.method", "--y", "conflicts",
                 "--where", "random_flights.count=6", "--out", str(tmp_path / "c.png")]) == 0
    capsys.readouterr()
    # an unlinked key that varies still has to be plotted or fixed
    assert main(["plot", str(linked_results), "--x", "random_flights.count", "--y",
                 "conflicts", "--out", str(tmp_path / "d.png")]) == 2
    assert "give avoidance.method" in capsys.readouterr().err
