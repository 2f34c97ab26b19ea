"""Frame rate of ``desim view`` pages in headless Chromium.

Runs the cases below, writes each run's page with ``desim view``, opens it in
Chromium (Debian's ``chromium``, driven by Playwright, as
``tests/test_viewer.py`` does), presses play and reads the frame rates the page
itself measures and shows (``#fps``, over each second of playing) for
``--seconds``: the frames drawn per second of wall time (each one the map as of
the clock), and of those the frames in which the map changed (a new sample, a
target moved half a pixel, ...), as a frame that shows nothing new costs next
to nothing. Prints the median and the lowest of those readings, the
renderer's main-thread time per frame over the whole playing (steadier than
the rates on a machine whose speed drifts), and what the page says of
downsampling.

Each case plays twice: at the page's default speed (the whole run in about a
minute), and at the speed at which each frame up to 60 frames/s passes at
least one sample time (60 sample intervals a second), so that every frame
draws new samples -- the heaviest playing; the run starts again when it ends.

Cases:

* ``search-prosecute-10x10``: the 10 x 10 mission with every network row;
* ``random-flights-200``: Table 2.1's random flights at 200 UAVs, 50 measured
  minutes, states sampled every second.

Usage::

    python bench/viewer.py [--seconds 10] [--chromium /usr/bin/chromium] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = {
    "search-prosecute-10x10": ["scenarios/files/search-prosecute-10x10.toml"],
    "random-flights-200": ["scenarios/files/table-2.1.toml", "--set",
                           "random_flights.count=200", "--set", "trace.sample_every=1"],
}


def build(name: str, out: Path) -> Path:
    """Run the case (unless ``out`` holds its run already) and write its page; the page's
    path."""
    run = out / name
    desim = [sys.executable, "-m", "desim"]
    if not (run / "summary.json").is_file():
        subprocess.run([*desim, "run", *CASES[name], "--out", str(run), "--quiet"],
                       cwd=ROOT, check=True)
    subprocess.run([*desim, "view", str(run)], cwd=ROOT, check=True)
    return run / "view.html"


def frame_rates(page_file: Path, chromium: str, seconds: float,
                fast: bool) -> tuple[list[float], list[float], float, str, float]:
    """The page's own readings while playing.

    Returns the frames/s readings, the readings of frames with a change on the map,
    the speed played at (simulated s per s), the page's downsampling note, and the
    renderer's main-thread time per animation frame while playing (ms; Chromium's
    ``TaskDuration`` over the frames counted by a ``requestAnimationFrame`` loop:
    steadier than the rate on a machine whose speed drifts); ``fast`` plays 60
    sample intervals a second (every frame new samples).
    """
    from playwright.sync_api import sync_playwright

    frames: list[float] = []
    changed: list[float] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1240, "height": 980})
            page.goto(page_file.as_uri())
            page.wait_for_function("() => document.getElementById('map').data")
            note = page.inner_text("body").split("\n")[0]
            if fast:
                page.evaluate("""() => { const t = desimViewer.data.frames.t;
                    const d = t.slice(1).map((v, i) => v - t[i]).sort((a, b) => a - b);
                    desimViewer.state.speed = 60 * d[d.length >> 1]; }""")
            speed = page.evaluate("desimViewer.state.speed")
            page.evaluate("() => { window.benchFrames = 0; (function count() { "
                          "window.benchFrames++; requestAnimationFrame(count); })(); }")
            cdp = page.context.new_cdp_session(page)
            cdp.send("Performance.enable")

            def task_s() -> float:
                return next(m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]
                            if m["name"] == "TaskDuration")

            page.click("#play")
            busy0, frames0 = task_s(), page.evaluate("window.benchFrames")
            end = time.monotonic() + seconds
            last = ""
            while time.monotonic() < end:
                time.sleep(0.25)
                text = page.inner_text("#fps")
                if text and text != last:
                    # (pages of earlier versions show the frames/s only)
                    m = re.match(r"(\d+) frames/s(?:, (\d+) with a change)?", text)
                    if m:
                        frames.append(float(m.group(1)))
                        changed.append(float(m.group(2) or "nan"))
                    last = text
                if not page.evaluate("desimViewer.state.playing"):  # at the end: again
                    page.evaluate("desimViewer.setTime(0); desimViewer.setPlaying(true)")
            busy = task_s() - busy0
            ms_per_frame = 1000 * busy / max(1, page.evaluate("window.benchFrames") - frames0)
        finally:
            browser.close()
    return frames, changed, speed, note, ms_per_frame


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="s of playing per case")
    ap.add_argument("--chromium", default=os.environ.get("DESIM_CHROMIUM", "/usr/bin/chromium"))
    ap.add_argument("--keep", type=Path, help="keep the runs and pages in this folder (a run "
                    "already there is not run again; its page is written again)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        print("| case | page MB | speed (s/s) | readings | frames/s median | lowest "
              "| with a change on the map: median | lowest | main thread ms/frame "
              "| the page's title line |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for name in CASES:
            page_file = build(name, out)
            size = page_file.stat().st_size / 1e6
            for fast in (False, True):
                rates, changed, speed, note, cost = frame_rates(page_file, args.chromium,
                                                                args.seconds, fast)
                med = statistics.median(rates) if rates else float("nan")
                low = min(rates) if rates else float("nan")
                cmed = statistics.median(changed) if changed else float("nan")
                clow = min(changed) if changed else float("nan")
                how = f"{speed:g}" + (" (every frame new samples)" if fast else "")
                print(f"| {name} | {size:.1f} | {how} | {len(rates)} | {med:.0f} | {low:.0f} "
                      f"| {cmed:.0f} | {clow:.0f} | {cost:.1f} | {note} |", flush=True)

if __name__ == "__main__":
    main()
