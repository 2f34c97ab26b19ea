"""The run viewer (``desim view``): the page's data, bad run folders, and the page in a
real browser (Chromium driven by Playwright; skipped, with the reason, without them)."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from desim.analysis import deliveries, load
from desim.cli import main
from desim.runfolder import Run
from desim.sampling import StateSampler
from desim.scenarios import execute as run
from desim.scenarios import load as load_scenario
from desim.trace import Trace
from desim.viewer import write_page
from desim.viewer.data import page_data
from tests.conftest import SCENARIOS

CHROMIUM = os.environ.get("DESIM_CHROMIUM", "/usr/bin/chromium")


@pytest.fixture(scope="module")
def mission(tmp_path_factory) -> Path:
    """A coalition mission with a limited-range radio and every network row."""
    out = tmp_path_factory.mktemp("view") / "ex-5.5.1"
    run(load_scenario(SCENARIOS / "ex-5.5.1.toml"), out)
    return out


def _page_json(html: str) -> dict:
    m = re.search(r'<script id="run-data" type="application/json">(.*?)</script>', html, re.S)
    assert m is not None
    return json.loads(m.group(1))


def _unpack(b64: str, dtype: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype=dtype)


def big_run(out: Path, n: int = 200, seconds: int = 3000) -> Path:
    """A run folder of ``n`` UAVs on circles, sampled every second for ``seconds`` s."""
    schema = StateSampler(1.0).to_arrow().schema
    t = np.repeat(np.arange(seconds, dtype=float), n)
    u = np.tile(np.arange(1, n + 1), seconds)
    w, r, ph = 0.01 + 0.0005 * u, 500.0 + 20.0 * u, 0.7 * u
    modes = np.where((t.astype(int) // 100 + u) % 3 == 0, "avoiding", "homing")
    states = pa.table({
        "t": t, "uav": u, "x": 5000 + r * np.cos(w * t + ph), "y": 5000 + r * np.sin(w * t + ph),
        "z": np.zeros_like(t), "heading": w * t + ph + np.pi / 2, "speed": r * w,
        "mode": pa.array(modes).dictionary_encode().cast(schema.field("mode").type),
    }, schema=schema)
    tr = Trace()
    for k in range(1, n + 1):
        tr.event(0.0, "spawn", uav=k)
    tr.event(seconds - 1.0, "mission_end")
    summary = {"seed": 0, "kind": "random_flights",
               "parameters": {"trace": {"sample_every": 1.0}}}
    return Run(summary, tr.to_arrow(), states).write(out)


# -- the page's data -------------------------------------------------------------------

def test_page_carries_every_sample_and_each_flood_as_deliveries_counts_it(mission):
    data = page_data(mission)
    r = load(mission)
    fr = data["frames"]
    assert fr["n"] == len(r.states) and data["notes"] == []
    off = _unpack(fr["offsets"], "<i4")
    assert off[0] == 0 and off[-1] == fr["n"] and np.all(np.diff(off) >= 0)
    x = _unpack(fr["rows"]["x"], "<f4")
    st = r.states.sort_values(["t", "uav"], kind="stable")
    np.testing.assert_allclose(x, st["x"].to_numpy(), rtol=1e-6, atol=1e-3)
    prev = _unpack(fr["rows"]["prev"], "<i4")
    uav = _unpack(fr["rows"]["uav"], "<i4")
    linked = prev >= 0
    assert linked.any() and np.all(uav[prev[linked]] == uav[linked])
    assert data["messages"] and data["comm_range"] == pytest.approx(
        r.summary["instance"]["radio"]["comm_range"])
    for m in data["messages"]:
        d = deliveries(r.trace, m["msg"])
        assert m["hops"] == (int(d["hop"].max()) if len(d) else 0)
        assert m["reached"] == len(d)
        assert m["accepted"] == int(d["accepted"].sum())
        rows = r.trace[(r.trace["msg"] == m["msg"]) & (r.trace["kind"] == "drop")]
        assert sorted(e[4] for e in m["drop"]) == sorted(
            json.loads(x)["reason"] for x in rows["data"])
        hmax = m["hmax"]  # a dropped copy with hops_left had made hmax - hops_left hops
        assert [e[3] for e in m["drop"]] == (hmax - rows["hops_left"]).tolist()
    assert data["coalitions"] and all(c["request_t"] is not None or c["alone"]
                                      for c in data["coalitions"])
    assert len(data["trace"]["t"]) == len(r.trace)


def test_a_large_run_is_downsampled_and_the_page_says_so(tmp_path):
    folder = big_run(tmp_path / "big", n=200, seconds=3000)
    data = page_data(folder)
    assert data["frames"]["n"] <= 200_000
    assert len(data["frames"]["t"]) == 1000  # 1 in 3 of the 3000 sample times
    assert any("downsampled: 1 in 3 sample times" in n for n in data["notes"])
    out = write_page(folder, tmp_path / "big.html")
    assert out.stat().st_size < 12e6


def test_page_is_self_contained(mission, tmp_path):
    out = write_page(mission, tmp_path / "v.html")
    html = out.read_text(encoding="utf-8")
    assert "<script src" not in html and "<link" not in html
    assert "Plotly" in html and _page_json(html)["name"] == "ex-5.5.1"


def test_a_run_without_samples_gets_a_page_that_says_what_is_missing(tmp_path, capsys):
    tr = Trace()
    tr.event(0.0, "spawn", uav=1)
    folder = Run({"seed": 1, "parameters": {"trace": {"sample_every": 0.0}}},
                 tr.to_arrow(), None).write(tmp_path / "r")
    assert main(["view", str(folder), "--out", str(tmp_path / "v.html")]) == 0
    data = _page_json((tmp_path / "v.html").read_text(encoding="utf-8"))
    assert data["frames"]["n"] == 0
    assert "sampled no UAV states" in data["missing"]


# -- bad run folders -----------------------------------------------------------------------

@pytest.mark.parametrize(("name", "damage"), [
    ("trace.parquet", "delete"), ("states.parquet", "delete"), ("summary.json", "delete"),
    ("trace.parquet", "corrupt"), ("states.parquet", "corrupt"), ("summary.json", "corrupt"),
])
def test_a_missing_or_corrupt_file_exits_2_naming_it(mission, tmp_path, capsys, name, damage):
    folder = tmp_path / "r"
    shutil.copytree(mission, folder)
    if damage == "delete":
        (folder / name).unlink()
    else:
        (folder / name).write_bytes(b"\x00not what it should be\x00")
    assert main(["view", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and name in err and "Traceback" not in err
    assert not (folder / "view.html").exists()


def test_a_folder_that_is_not_a_run_exits_2(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nowhere")]) == 2
    assert "nowhere" in capsys.readouterr().err


# -- in a browser ------------------------------------------------------------------------------

def _browser():
    if not Path(CHROMIUM).is_file():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium; or set "
                    "DESIM_CHROMIUM)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("Playwright is not installed (pip install playwright)")
    return sync_playwright


def _open(p, page_file: Path):
    browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
    page = browser.new_page(viewport={"width": 1240, "height": 980})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(page_file.as_uri())
    page.wait_for_function("window.desimViewer !== undefined", timeout=120_000)
    return browser, page, errors


def test_page_in_chromium_plays_and_replays_a_flood(mission, tmp_path):
    sync_playwright = _browser()
    out = write_page(mission, tmp_path / "v.html")
    r = load(mission)
    sends = r.trace[(r.trace["kind"] == "send") & (r.trace["uav"] == r.trace["origin"])]
    depth = {int(m): int(deliveries(r.trace, int(m))["hop"].max())
             for m in sends["msg"].unique() if len(deliveries(r.trace, int(m)))}
    msg = max(depth, key=lambda m: (depth[m], -m))  # a flood of the most hops
    assert depth[msg] >= 2
    with sync_playwright() as p:
        browser, page, errors = _open(p, out)
        try:
            first = page.evaluate("desimViewer.uavPositions()")
            assert len(first) == r.states[r.states["t"] == r.states["t"].min()]["uav"].nunique()
            n = page.evaluate("desimViewer.data.frames.t.length")
            page.locator("#slider").fill(str(n // 2))
            page.wait_for_function(f"desimViewer.state.frame === {n // 2}")
            later = page.evaluate("desimViewer.uavPositions()")
            st = r.states[r.states["t"] == sorted(r.states["t"].unique())[n // 2]]
            want = {int(u): (x, y) for u, x, y in zip(st["uav"], st["x"], st["y"], strict=True)}
            assert {int(u) for u, _, _ in later} == set(want)
            for u, x, y in later:
                assert (x, y) == pytest.approx(want[int(u)], abs=1e-2)
            assert later != first
            page.select_option("#msg-select", str(msg))
            info = page.inner_text("#msg-info")
            assert f"hops: {depth[msg]} " in info
            t0 = float(sends[sends["msg"] == msg]["t"].iloc[0])
            assert page.evaluate("desimViewer.state.t") == pytest.approx(t0)
            # the flood appears hop by hop as the clock passes its copies
            page.keyboard.press("ArrowRight")
            page.keyboard.press("ArrowRight")
            assert page.evaluate("desimViewer.state.t") > t0
            page.evaluate(f"desimViewer.setTime({t0} + 10)")  # past the whole flood
            drawn = page.evaluate("""() => { const I = desimViewer.traces;
                const d = document.getElementById('map').data;
                return d.slice(I.hop0).map((tr) => tr.x.filter((v) => v !== null).length); }""")
            assert len(drawn) >= depth[msg] and all(k > 0 for k in drawn[:depth[msg]])
            # the picture of the docs (DESIM_VIEWER_SCREENSHOT=docs/figures/viewer.png
            # writes it there, in 64 colours)
            shot = tmp_path / "viewer.png"
            page.screenshot(path=str(shot))
            assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            if os.environ.get("DESIM_VIEWER_SCREENSHOT"):
                from PIL import Image

                with Image.open(shot) as im:
                    im.convert("RGB").quantize(colors=64).save(
                        os.environ["DESIM_VIEWER_SCREENSHOT"], optimize=True)
            table = page.inner_text("#table-info")
            assert f"of message #{msg}" in table
            # clicking a coalition lane replays its request; clicking a UAV selects it
            co = page.evaluate("desimViewer.data.coalitions")
            lane = next(k for k, c in enumerate(co) if c["msg"] >= 0 and c["msg"] != msg)
            page.evaluate(f"""document.getElementById('timeline').emit('plotly_click',
                {{points: [{{customdata: {lane}, x: 0}}]}})""")
            assert page.evaluate("desimViewer.state.msg") == co[lane]["msg"]
            assert f"message #{co[lane]['msg']} " in page.inner_text("#msg-info")
            page.click("#clear")
            uav = int(later[0][0])
            page.evaluate(f"""() => {{ const I = desimViewer.traces;
                document.getElementById('map').emit('plotly_click',
                    {{points: [{{curveNumber: I.uavs, customdata: {uav}}}]}}); }}""")
            assert f"selected UAV {uav}" in page.inner_text("#sel-info")
            assert f"of UAV {uav};" in page.inner_text("#table-info")
            ring = page.evaluate("""() => { const I = desimViewer.traces;
                return document.getElementById('map').data[I.circles].x
                    .filter((v) => v !== null).length; }""")
            assert ring == 2 * 49  # the sensor circle and the radio circle
            assert errors == []
        finally:
            browser.close()


def test_a_page_without_samples_says_so_in_chromium(tmp_path):
    sync_playwright = _browser()
    tr = Trace()
    tr.event(0.0, "spawn", uav=1)
    tr.event(5.0, "mission_end")
    folder = Run({"seed": 1, "parameters": {"trace": {"sample_every": 0.0}}},
                 tr.to_arrow(), None).write(tmp_path / "r")
    out = write_page(folder, tmp_path / "v.html")
    with sync_playwright() as p:
        browser, page, errors = _open(p, out)
        try:
            assert "sampled no UAV states" in page.inner_text("#missing")
            assert page.evaluate("desimViewer.uavPositions()") == []
            page.keyboard.press("ArrowRight")  # steps through the event times instead
            assert page.evaluate("desimViewer.state.t") == 5.0
            assert "2 trace rows of the run" in page.inner_text("#table-info")
            assert errors == []
        finally:
            browser.close()


def test_a_large_run_plays_in_chromium(tmp_path):
    sync_playwright = _browser()
    out = write_page(big_run(tmp_path / "big", n=200, seconds=3000), tmp_path / "big.html")
    with sync_playwright() as p:
        browser, page, errors = _open(p, out)
        try:
            assert "downsampled" in page.inner_text("#notes")
            before = page.evaluate("desimViewer.uavPositions()")
            assert len(before) == 200
            page.evaluate("desimViewer.setPlaying(true)")
            page.wait_for_function("desimViewer.state.fps !== null", timeout=30_000)
            page.wait_for_timeout(1500)
            fps = page.evaluate("desimViewer.state.fps")
            page.evaluate("desimViewer.setPlaying(false)")
            after = page.evaluate("desimViewer.uavPositions()")
            assert len(after) == 200 and after != before
            # it plays and measures itself; how fast is bench/viewer.py's to say
            assert fps > 0, f"{fps:.1f} frames/s"
            _check_the_triangles(page, tmp_path / "big")
            assert errors == []
        finally:
            browser.close()


def _check_the_triangles(page, run: Path) -> None:
    """A large planar run's UAVs are filled triangles, one path per mode: each is
    centred on its UAV's sample, points along its heading, sits in its mode's path,
    and hovers and clicks as the UAV."""
    assert page.evaluate("desimViewer.shapes")
    r = load(run)
    t = page.evaluate("desimViewer.data.frames.t")[37]
    page.evaluate(f"desimViewer.setTime({t})")
    st = r.states[r.states["t"] == t].set_index("uav")
    drawn = page.evaluate("""() => { const m = document.getElementById('map');
        return m.data.map((tr, c) => [c, tr.name, tr.fill, tr.x, tr.y, tr.customdata])
            .filter((tr) => tr[2] === 'toself'); }""")
    assert sorted(name for _c, name, *_rest in drawn) == ["UAVs, avoiding", "UAVs, homing"]
    seen = set()
    for _c, name, _fill, xs, ys, ids in drawn:
        for k in range(0, len(xs) - 4, 5):
            uav = ids[k]
            seen.add(uav)
            assert xs[k + 4] is None and ids[k + 1: k + 5] == [uav] * 4
            cx, cy = sum(xs[k:k + 3]) / 3, sum(ys[k:k + 3]) / 3
            assert (cx, cy) == pytest.approx((st.x[uav], st.y[uav]), abs=1e-2)
            h = st.heading[uav]
            tip = np.array([xs[k] - cx, ys[k] - cy])
            assert tip @ [np.cos(h), np.sin(h)] == pytest.approx(np.hypot(*tip), rel=1e-3)
            assert name == f"UAVs, {st['mode'][uav]}"
    assert seen == set(st.index)
    c, _name, _fill, _xs, _ys, ids = drawn[0]
    assert page.evaluate(f"""() => {{ const m = document.getElementById('map');
        Plotly.Fx.hover(m, [{{curveNumber: {c}, pointNumber: 6}}]);
        return m.querySelector('.hoverlayer').textContent; }}""").startswith(f"U{ids[6]} ")
    page.evaluate(f"""document.getElementById('map').emit('plotly_click',
        {{points: [{{curveNumber: {c}, customdata: {ids[6]}}}]}})""")
    assert f"selected UAV {ids[6]}" in page.inner_text("#sel-info")
