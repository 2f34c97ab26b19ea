"""Fig. 5.17 over CSMA with the bitrate matched to each nominal hop delay.

The thesis' radio delivers every copy after exactly ``hop_delay``. To ask whether
its finding ("hmax above 3 hurts", Fig. 5.17) survives a contended channel, each
nominal hop delay is given a CSMA radio whose measured mean hop delay equals it.
The CSMA slot is scaled with the bitrate from its 20 us at 1 Mbit/s (a slower
radio with proportionally longer slots; the contention window stays 32 slots).
The bitrate is calibrated at hmax 3 (the thesis' best) on the missions of
seeds 1..``--cal-seeds`` (default 10; 1 is the calibration on seed 1 alone that
the first version of this bench made, though that one kept an end of the last
bracket, not the nearest of all bitrates tried): by bisection (:func:`calibrate`) on the
mean hop delay of every copy of those missions pooled, upwards of ``8 * mean
frame bytes / hop_delay`` (the mean frame measured from the ``transmit`` rows
of a CSMA mission at 1 Mbit/s), at which the airtime alone would be the hop
delay. Queueing and backoff make the delay grow faster than the airtime, and
more relays (larger hmax) contend more, so at other hmax and seeds the
measured delay differs from the nominal one: the table gives it.
``hop_delay`` keeps setting the protocol's deadlines, as in the thesis.

For each hop delay and hmax 1-5, ``--seeds`` missions of
``scenarios/files/search-prosecute-10x10.toml`` run with ``mac = "csma"`` and
with the ideal radio, in ``--workers`` processes. Reported per cell: mission
time (mean and 95 % CI), missions that destroyed every target, collisions and
aborts per mission, and the measured hop delays: for every copy received, its
``recv`` time minus the time its sender queued the frame (``send`` row of the
sender and message: ``desim.analysis.hop_delays``), mean, median and 90th percentile.

Usage::

    python bench/csma_fig517.py [--seeds 10] [--cal-seeds 10] [--workers 2]
    python bench/csma_fig517.py --calibrate-only [--cal-seeds 10]   # the bitrates alone

The calibrated values go into ``scenarios/files/sweeps/fig-5.17-csma.toml``
(``network.bitrate`` and ``network.slot`` linked to ``network.hop_delay``).
"""

from __future__ import annotations

import desim  # (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import json
import math
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from desim.analysis import hop_delays

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "scenarios" / "files" / "search-prosecute-10x10.toml"
HOPS = (0.1, 0.5, 1.0)
HMAX = (1, 2, 3, 4, 5)
SLOT_AT_1MBPS = 20e-6  # s, the CSMA default slot at network.bitrate = 1e6


def _t_ci(xs: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % t interval."""
    from scipy.stats import t

    m = statistics.fmean(xs)
    if len(xs) < 2:
        return m, math.nan
    return m, float(t.ppf(0.975, len(xs) - 1) * statistics.stdev(xs) / math.sqrt(len(xs)))


def mean_frame_bytes() -> float:
    """Mean size of the frames of one CSMA mission at 1 Mbit/s (seed 1), bytes."""
    run = desim.load(MISSION, {"network.mac": "csma"}).run(seed=1)
    tx = run.trace[run.trace["kind"] == "transmit"]
    return float(np.mean([json.loads(d)["bytes"] for d in tx["data"]]))


def one(case: tuple[str, float, int, int, float]) -> dict:
    """One mission: (mac, hop delay, hmax, seed, bitrate)."""
    mac, hop, hmax, seed, bitrate = case
    over = {"network.hop_delay": hop, "network.hmax": hmax}
    if mac == "csma":
        over |= {"network.mac": "csma", "network.bitrate": bitrate,
                 "network.slot": SLOT_AT_1MBPS * 1e6 / bitrate}
    run = desim.load(MISSION, over).run(seed=seed)
    s = run.summary
    return {"mac": mac, "hop": hop, "hmax": hmax, "seed": seed,
            "mission_time": s["mission_time"], "complete": s["percent_completed"] == 100.0,
            "collisions": s.get("mac_collisions", 0), "aborts": s["aborts"],
            "delays": hop_delays(run.trace)["delay"].tolist()}


def _pooled_means(pool: ProcessPoolExecutor, cases: list[tuple[float, float]],
                  seeds: tuple[int, ...]) -> list[float]:
    """Per (hop delay s, bitrate bit/s): the mean hop delay, s, of every copy of the
    CSMA missions at hmax 3 of ``seeds``, pooled (all missions run in ``pool``)."""
    jobs = [("csma", hop, 3, seed, bitrate) for hop, bitrate in cases for seed in seeds]
    rows = list(pool.map(one, jobs))
    out = []
    for i in range(len(cases)):
        d = np.concatenate([np.asarray(r["delays"], float)
                            for r in rows[i * len(seeds):(i + 1) * len(seeds)]])
        out.append(float(d.mean()) if d.size else math.nan)
    return out


def calibrate(pool: ProcessPoolExecutor, hops: tuple[float, ...], frame: float,
              seeds: tuple[int, ...] = (1,), rounds: int = 6,
              tried: dict[float, list[tuple[float, float]]] | None = None,
              ) -> dict[float, tuple[float, float]]:
    """Per hop delay: the bitrate, bit/s, whose pooled mean hop delay at hmax 3 over
    ``seeds`` is that delay, s; and the mean delay measured there, s.

    Bisection on the logarithm of the bitrate between ``8 * frame / hop`` (the
    airtime alone is then ``hop``, so the delay is longer) and 64 times it
    (widened while the delay there is still longer), ``rounds`` halvings. The
    measured delay is not monotonic in the bitrate at this scale (a change of
    bitrate changes the whole mission), so of every bitrate tried, the one
    whose delay is nearest ``hop`` (in ratio) is returned. The hop delays are
    bisected in step, each round's missions (hop delays x seeds) run together
    in ``pool``.

    Parameters
    ----------
    pool : ProcessPoolExecutor
    hops : tuple of float
        Nominal hop delays, s.
    frame : float
        Mean frame size, bytes.
    seeds : tuple of int
        Run seeds of the calibration missions.
    rounds : int
        Halvings of the bracket.
    tried : dict, optional
        Filled with hop delay -> every (bitrate, mean delay) measured, in order.

    Returns
    -------
    dict of float to (float, float)
        Hop delay, s -> (bitrate, bit/s; its pooled mean hop delay, s).
    """
    tried = {} if tried is None else tried
    for h in hops:
        tried[h] = []

    def means(cases: list[tuple[float, float]]) -> list[float]:
        out = _pooled_means(pool, cases, seeds)
        for (h, b), d in zip(cases, out, strict=True):
            tried[h].append((b, d))
        return out

    lo = {h: 8 * frame / h for h in hops}
    hi = {h: 64 * lo[h] for h in hops}
    d_hi = dict(zip(hops, means([(h, hi[h]) for h in hops]), strict=True))
    while wide := [h for h in hops if d_hi[h] > h]:
        for h in wide:
            lo[h], hi[h] = hi[h], 8 * hi[h]
        d_hi |= zip(wide, means([(h, hi[h]) for h in wide]), strict=True)
    d_lo = dict(zip(hops, means([(h, lo[h]) for h in hops]), strict=True))
    for _ in range(rounds):
        mid = {h: math.sqrt(lo[h] * hi[h]) for h in hops}
        d = dict(zip(hops, means([(h, mid[h]) for h in hops]),
                     strict=True))
        for h in hops:
            if d[h] > h:
                lo[h], d_lo[h] = mid[h], d[h]
            else:
                hi[h], d_hi[h] = mid[h], d[h]
    return {h: min(tried[h], key=lambda bd, h=h: abs(math.log(bd[1] / h))) for h in hops}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--cal-seeds", type=int, default=10,
                    help="calibrate on the missions of seeds 1..N pooled (1: seed 1 alone)")
    ap.add_argument("--calibrate-only", action="store_true",
                    help="print the calibrated bitrates and slots, run no table")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    frame = mean_frame_bytes()
    cal_seeds = tuple(range(1, args.cal_seeds + 1))
    tried: dict[float, list[tuple[float, float]]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        cal = calibrate(pool, HOPS, frame, cal_seeds, tried=tried)
    rate = {hop: cal[hop][0] for hop in HOPS}
    slots = {h: SLOT_AT_1MBPS * 1e6 / rate[h] * 1e3 for h in HOPS}  # ms
    print(f"mean frame {frame:.1f} bytes; calibrated at hmax 3 on seeds 1-{args.cal_seeds}; "
          "bitrate per hop delay: "
          + ", ".join(f"{h} s -> {rate[h]:.0f} bit/s (slot {slots[h]:.4f} ms, calibration "
                      f"mean {cal[h][1]:.3f} s)" for h in HOPS))
    for h in HOPS:
        print(f"  tried at {h} s: " + ", ".join(f"{b:.0f} -> {d:.3f}" for b, d in tried[h]))
    print("  for the sweep file's [[grid.linked]]: \"network.bitrate\" = "
          f"[{', '.join(repr(rate[h]) for h in HOPS)}], \"network.slot\" = "
          f"[{', '.join(repr(SLOT_AT_1MBPS * 1e6 / rate[h]) for h in HOPS)}]")
    if args.calibrate_only:
        return
    cases = [(mac, hop, hmax, seed, rate[hop]) for hop in HOPS for hmax in HMAX
             for mac in ("ideal", "csma") for seed in range(1, args.seeds + 1)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, cases))
    print(f"{args.seeds} seeds per cell\n")
    print("| hop delay s | hmax | mission time s: ideal | csma | complete: ideal / csma "
          "| collisions per mission | aborts per mission: ideal / csma "
          "| measured hop delay s: mean | median | 90th percentile |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for hop in HOPS:
        for hmax in HMAX:
            cell = {mac: [r for r in rows if r["mac"] == mac and r["hop"] == hop
                          and r["hmax"] == hmax] for mac in ("ideal", "csma")}
            mt = {mac: _t_ci([r["mission_time"] for r in rs]) for mac, rs in cell.items()}
            done = {mac: sum(r["complete"] for r in rs) for mac, rs in cell.items()}
            ab = {mac: statistics.fmean(r["aborts"] for r in rs) for mac, rs in cell.items()}
            col = statistics.fmean(r["collisions"] for r in cell["csma"])
            d = np.concatenate([np.asarray(r["delays"]) for r in cell["csma"]])
            mean, med, p90 = ((d.mean(), np.median(d), np.percentile(d, 90)) if d.size
                              else (math.nan, math.nan, math.nan))
            print(f"| {hop} | {hmax} | {mt['ideal'][0]:.0f} ± {mt['ideal'][1]:.0f} | "
                  f"{mt['csma'][0]:.0f} ± {mt['csma'][1]:.0f} | {done['ideal']} / "
                  f"{done['csma']} | {col:.0f} | {ab['ideal']:.1f} / {ab['csma']:.1f} | "
                  f"{mean:.3f} | {med:.3f} | {p90:.3f} |")


if __name__ == "__main__":
    main()
