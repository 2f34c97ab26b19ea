"""Pictures of a run: valid PNGs of the expected size."""

from __future__ import annotations

import itertools
import struct

import pytest

from desim.cli import main
from desim.plots.runs import plot_run
from desim.scenarios import execute as run
from desim.scenarios import load
from tests.conftest import SCENARIOS


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.mark.parametrize(("name", "width"), [("table-2.1.toml", 840),
                                             ("table-2.8-case1.toml", 1680)])
def test_plot_run_draws_top_and_side_views(tmp_path, name, width):
    over = {"random_flights.count": 8, "random_flights.measure": 300.0,
            "avoidance.method": "none"}
    run(load(SCENARIOS / name, over), tmp_path / "r")
    out = plot_run(tmp_path / "r", dpi=120)
    assert out == tmp_path / "r" / "trajectories.png"
    assert _png_size(out) == (width, 840)  # 7 in per view at 120 dpi


def test_plot_run_cli(tmp_path, capsys):
    run(load(SCENARIOS / "table-2.1.toml", {"random_flights.count": 4,
                                            "random_flights.measure": 100.0}), tmp_path / "r")
    assert main(["plot-run", str(tmp_path / "r"), "--out", str(tmp_path / "x.png")]) == 0
    assert (tmp_path / "x.png").stat().st_size > 1000


def test_plot_run_of_a_non_run_folder_exits_2(tmp_path, capsys):
    assert main(["plot-run", str(tmp_path)]) == 2
    assert "states.parquet" in capsys.readouterr().err


@pytest.mark.parametrize(("model", "height"), [("flying_wing", 984), ("auto", 984)])
def test_plot_uav_draws_one_uavs_state(tmp_path, capsys, model, height):
    # flying wing: 3 x 2 panels (Fig. 3.8); point masses: heading, altitude, speed
    run(load(SCENARIOS / "fig-3.10.toml", {"uav.model": model}), tmp_path / "r")
    out = tmp_path / "u.png"
    assert main(["plot-run", str(tmp_path / "r"), "--uav", "1", "--out", str(out)]) == 0
    assert _png_size(out) == (1320, height)  # 11 in x (2.4 in per row + 1) at 120 dpi
    assert main(["plot-run", str(tmp_path / "r"), "--uav", "9"]) == 2
    err = capsys.readouterr().err
    assert "--uav = 9" in err and "sampled: 1, 2, 3, 4, 5" in err


def test_plot_run_names_the_uavs_and_marks_the_targets(tmp_path):
    import matplotlib.pyplot as plt

    from desim.plots.runs import _mark_targets
    from desim.runfolder import Run

    run(load(SCENARIOS / "ex-5.5.1.toml"), tmp_path / "r")
    assert _png_size(plot_run(tmp_path / "r")) == (840, 840)
    r = Run.read(tmp_path / "r")
    fig, ax = plt.subplots()
    _mark_targets(ax, r, r.trace, 1.0)
    texts = [t.get_text() for t in ax.texts]
    plt.close(fig)
    # each target where it starts, each detection with who and when (5.5.1's first: U3 at 4 s)
    assert texts[:2] == ["T1", "T2"]
    assert texts[2] == "T1 by U3, 4.0 s"
    assert len(texts) == 2 + int((r.trace["kind"] == "detect").sum())


def test_timeline_of_a_run_without_coalitions_exits_2_and_writes_nothing(tmp_path, capsys):
    run(load(SCENARIOS / "table-2.1.toml", {"random_flights.count": 4,
                                            "random_flights.measure": 100.0}), tmp_path / "r")
    assert main(["plot-run", str(tmp_path / "r"), "--timeline"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "trace.parquet" in err and "coalition processes" in err
    assert not (tmp_path / "r" / "timeline.png").exists()


def test_animation_of_a_mission_moves_and_shows_its_floods(tmp_path):
    from PIL import Image, ImageChops

    from desim.plots.timeline import animate_run

    run(load(SCENARIOS / "ex-5.5.1.toml"), tmp_path / "r")
    out = animate_run(tmp_path / "r", tmp_path / "a.gif", frames=20)
    im = Image.open(out)
    assert im.size == (360, 360) and im.n_frames == 20
    frames = []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(im.convert("RGB"))
    assert all(ImageChops.difference(a, b).getbbox() for a, b in itertools.pairwise(frames))
