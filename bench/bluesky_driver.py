"""Random flights in BlueSky, driven headless (run by ``bench/side_by_side.py``).

This script runs inside BlueSky's own environment: it imports BlueSky, NumPy
and SciPy only, never desim. It reads a job (JSON) written by
``bench/side_by_side.py``: the circles, the speed, the density, the spawn interval,
the measurement window, the arrival and near-miss radii, and the sequence of
entry points and destinations drawn from desim's ``spawn`` stream for the run
seed. It flies that traffic by desim's rules (2.5.1):

- one aircraft enters every ``spawn_interval`` until ``count`` fly;
- each aircraft flies to its destination as the one waypoint of its route
  (LNAV); one within ``arrival_radius`` of it, or whose route BlueSky reports
  finished (LNAV off: it passed the waypoint), is removed, and the next entry
  of the sequence enters at once;
- a near miss is a pair's entry into the ``near_miss`` disc inside the
  measurement window, counted once per entry (desim's ``NearMissMonitor``).

Positions are metres on a plane mapped to latitude and longitude about
(0, 0), all aircraft at one flight level (a B744 at 25,000 ft at the true
airspeed of the job). The step is the job's ``dt`` (``DT``): desim's step,
or BlueSky's own default of 0.05 s. ``reso = "none"`` runs no conflict
detection at all; ``"mvp"`` runs BlueSky's state-based detection and the
modified voltage potential resolution, with the protected zone set to the
near-miss radius and the default look-ahead.

Prints one JSON line: the time to import and initialise BlueSky, the loop's
time and the part of it inside BlueSky's own ``step`` (the rest is this
script's spawning, arrival and near-miss bookkeeping), arrivals and near
misses in the window.
"""

from __future__ import annotations

import json
import sys
import time

T_START = time.perf_counter()

import bluesky as bs  # noqa: E402
import numpy as np  # noqa: E402
from bluesky.tools import aero  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

#: Metres per degree of latitude (and of longitude at the equator), spherical Earth.
M_PER_DEG = aero.Rearth * np.pi / 180.0
ALTITUDE = 25000.0 * aero.ft
NM = 1852.0


def xy(lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    """Plane coordinates (m) of latitudes and longitudes (deg) about (0, 0)."""
    return np.column_stack((lon * M_PER_DEG * np.cos(np.radians(lat)), lat * M_PER_DEG))


def latlon(p: np.ndarray) -> tuple[float, float]:
    """Latitude and longitude (deg) of a plane point (m) about (0, 0)."""
    lat = p[1] / M_PER_DEG
    return float(lat), float(p[0] / (M_PER_DEG * np.cos(np.radians(lat))))


def main(path: str) -> None:
    with open(path) as fh:
        job = json.load(fh)
    starts = np.asarray(job["starts"], dtype=float)
    dests = np.asarray(job["dests"], dtype=float)
    dt, count, interval = job["dt"], job["count"], job["spawn_interval"]
    t_density = (count - 1) * interval
    t_end = t_density + job["measure"]
    r_arr, r_nm = job["arrival_radius"], job["near_miss"]

    bs.init(mode="sim", detached=True, workdir=job["workdir"])
    t_init = time.perf_counter()
    bs.stack.stack(f"DT {dt}")
    if job["reso"] == "mvp":
        for cmd in ("ASAS ON", "RESO MVP", f"ZONER {r_nm / NM}", "ZONEDH 1000"):
            bs.stack.stack(cmd)
    else:
        bs.stack.stack("ASAS OFF")
    bs.sim.step()  # apply the settings before any traffic
    cas = float(aero.tas2cas(job["speed"], ALTITUDE))

    dest = np.empty((0, 2))  # destinations, m, aligned with bs.traf's rows
    ids = np.empty(0, np.int64)  # entry number of each row
    spawned = 0

    def spawn() -> None:
        nonlocal spawned, dest, ids
        s, d = starts[spawned], dests[spawned]
        lat, lon = latlon(s)
        hdg = float(np.degrees(np.arctan2(d[0] - s[0], d[1] - s[1])) % 360.0)
        acid = f"U{spawned + 1}"
        bs.traf.cre(acid, "B744", lat, lon, hdg, ALTITUDE, cas)
        dlat, dlon = latlon(d)  # the destination as the route's one waypoint (LNAV)
        bs.stack.stack(f"ADDWPT {acid} {dlat:.8f} {dlon:.8f}")
        dest = np.vstack((dest, d))
        spawned += 1
        ids = np.append(ids, spawned)

    arrivals = near = 0
    inside = np.empty(0, np.int64)  # pair keys inside the near-miss disc
    next_entry = 0.0
    entered = 0  # entries of the build-up (one per spawn_interval), respawns aside
    steps = 0
    in_step = 0.0  # s inside BlueSky's own step
    t_loop = time.perf_counter()
    while bs.sim.simt < t_end - 1e-9:
        now = bs.sim.simt
        while entered < count and now >= next_entry - 1e-9:
            spawn()
            entered += 1
            next_entry += interval
        t0 = time.perf_counter()
        bs.sim.step()
        in_step += time.perf_counter() - t0
        steps += 1
        t = bs.sim.simt
        if bs.traf.ntraf == 0:
            continue
        p = xy(bs.traf.lat, bs.traf.lon)
        gone = (np.hypot(*(p - dest).T) <= r_arr) | ~np.asarray(bs.traf.swlnav, bool)
        # near misses: pairs entering the disc, keyed by entry numbers
        pairs = cKDTree(p).query_pairs(r_nm, output_type="ndarray")
        a, b = ids[pairs[:, 0]], ids[pairs[:, 1]]
        now_in = np.unique((np.minimum(a, b) << 32) | np.maximum(a, b))
        if t_density <= t <= t_end:
            near += int(np.setdiff1d(now_in, inside, assume_unique=True).size)
        inside = now_in
        done = np.flatnonzero(gone)
        if done.size:
            if t_density <= t <= t_end:
                arrivals += done.size
            bs.traf.delete(done)
            dest = np.delete(dest, done, axis=0)
            ids = np.delete(ids, done)
            if t < t_end:
                for _ in range(done.size):
                    spawn()
    t_done = time.perf_counter()
    print(json.dumps({
        "start_s": t_init - T_START, "loop_s": t_done - t_loop, "step_s": in_step,
        "process_s": t_done - T_START, "steps": steps, "sim_time_s": bs.sim.simt,
        "arrivals": arrivals, "near_misses": near, "spawned": spawned,
    }))


if __name__ == "__main__":
    main(sys.argv[1])
