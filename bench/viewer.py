"""Frame rate of ``desim view`` pages in headless Chromium.

Runs the cases below, writes each run's page with ``desim view``, opens it in
Chromium (Debian's ``chromium``, driven by Playwright, as
``tests/test_viewer.py`` does), presses play and reads the frame rate the page
itself measures and shows (``#fps``: frames drawn per second of wall time,
over each second of playing) for ``--seconds``; prints the median and the
lowest of those readings, and what the page says of downsampling.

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
    """Run the case and write its page; the page's path."""
    run = out / name
    desim = [sys.executable, "-m", "desim"]
    subprocess.run([*desim, "run", *CASES[name], "--out", str(run), "--quiet"], cwd=ROOT,
                   check=True)
    subprocess.run([*desim, "view", str(run)], cwd=ROOT, check=True)
    return run / "view.html"


def frame_rates(page_file: Path, chromium: str, seconds: float) -> tuple[list[float], str]:
    """The page's own frame-rate readings while playing, and its downsampling note."""
    from playwright.sync_api import sync_playwright

    readings: list[float] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1240, "height": 980})
            page.goto(page_file.as_uri())
            page.wait_for_function("() => document.getElementById('map').data")
            note = page.inner_text("body").split("\n")[0]
            page.click("#play")
            end = time.monotonic() + seconds
            last = ""
            while time.monotonic() < end:
                time.sleep(0.25)
                text = page.inner_text("#fps")
                if text and text != last:
                    m = re.match(r"(\d+)", text)
                    if m:
                        readings.append(float(m.group(1)))
                    last = text
        finally:
            browser.close()
    return readings, note


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="s of playing per case")
    ap.add_argument("--chromium", default=os.environ.get("DESIM_CHROMIUM", "/usr/bin/chromium"))
    ap.add_argument("--keep", type=Path, help="keep the runs and pages in this folder")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        print("| case | page MB | readings | median frames/s | lowest frames/s "
              "| the page's title line |")
        print("|---|---|---|---|---|---|")
        for name in CASES:
            page_file = build(name, out)
            rates, note = frame_rates(page_file, args.chromium, args.seconds)
            size = page_file.stat().st_size / 1e6
            med = statistics.median(rates) if rates else float("nan")
            low = min(rates) if rates else float("nan")
            print(f"| {name} | {size:.1f} | {len(rates)} | {med:.0f} | {low:.0f} | {note} |")


if __name__ == "__main__":
    main()
