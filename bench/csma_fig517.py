"""Fig. 5.17 over CSMA with the bitrate matched to each nominal hop delay.

The thesis' radio delivers every copy after exactly ``hop_delay``. To ask whether
its finding ("hmax above 3 hurts", Fig. 5.17) survives a contended channel, each
nominal hop delay is given a CSMA radio whose measured mean hop delay equals it.
The CSMA slot is scaled with the bitrate from its 20 us at 1 Mbit/s (a slower
radio with proportionally longer slots; the contention window stays 32 slots).
The bitrate is calibrated on one mission (seed 1, hmax 3, the thesis' best)
by bisection (:func:`calibrate`), upwards of ``8 * mean frame bytes /
hop_delay`` (the mean frame measured from the ``transmit`` rows of a CSMA
mission at 1 Mbit/s), at which the airtime alone would be the hop delay.
Queueing and backoff make the delay grow faster than the airtime, and more
relays (larger hmax) contend more, so at other hmax and seeds the measured
delay differs from the nominal one: the table gives it. ``hop_delay`` keeps setting the protocol's
deadlines, as in the thesis.

For each hop delay and hmax 1-5, ``--seeds`` missions of
``scenarios/files/search-prosecute-10x10.toml`` run with ``mac = "csma"`` and
with the ideal radio, in ``--workers`` processes. Reported per cell: mission
time (mean and 95 % CI), missions that destroyed every target, collisions and
aborts per mission, and the measured hop delays: for every copy received, its
``recv`` time minus the time its sender queued the frame (``send`` row of the
sender and message), mean, median and 90th percentile.

Usage::

    python bench/csma_fig517.py [--seeds 10] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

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
    import desim

    run = desim.load(MISSION, {"network.mac": "csma"}).run(seed=1)
    tx = run.trace[run.trace["kind"] == "transmit"]
    return float(np.mean([json.loads(d)["bytes"] for d in tx["data"]]))


def hop_delays(trace) -> np.ndarray:
    """Per received copy: its ``recv`` time minus its sender's ``send`` of the message, s."""
    send = trace[trace["kind"] == "send"][["uav", "msg", "t"]]
    send = send.groupby(["uav", "msg"], as_index=False)["t"].min()
    recv = trace[trace["kind"] == "recv"][["other", "msg", "t"]]
    joined = recv.merge(send, left_on=["other", "msg"], right_on=["uav", "msg"],
                        suffixes=("", "_sent"))
    return (joined["t"] - joined["t_sent"]).to_numpy()


def one(case: tuple[str, float, int, int, float]) -> dict:
    """One mission: (mac, hop delay, hmax, seed, bitrate)."""
    import desim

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
            "delays": hop_delays(run.trace).tolist()}


def calibrate(hop: float, frame: float, rounds: int = 6) -> tuple[float, float]:
    """The bitrate whose mean hop delay at hmax 3, seed 1, is ``hop``; and that delay.

    Bisection on the logarithm of the bitrate between ``8 * frame / hop`` (the
    airtime alone is then ``hop``, so the delay is longer) and 64 times it
    (widened while the delay there is still longer), ``rounds`` halvings; the
    end of the last bracket whose delay is nearer ``hop`` is returned.
    """
    def delay(bitrate: float) -> float:
        return float(np.mean(one(("csma", hop, 3, 1, bitrate))["delays"]))

    lo = 8 * frame / hop
    hi, d_hi = 64 * lo, delay(64 * lo)
    while d_hi > hop:
        lo, hi = hi, 8 * hi
        d_hi = delay(hi)
    d_lo = delay(lo)
    for _ in range(rounds):
        mid = math.sqrt(lo * hi)
        d = delay(mid)
        if d > hop:
            lo, d_lo = mid, d
        else:
            hi, d_hi = mid, d
    return (lo, d_lo) if abs(math.log(d_lo / hop)) < abs(math.log(d_hi / hop)) else (hi, d_hi)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    frame = mean_frame_bytes()
    with ProcessPoolExecutor(args.workers) as pool:
        cal = dict(zip(HOPS, pool.map(calibrate, HOPS, [frame] * len(HOPS)), strict=True))
    rate = {hop: cal[hop][0] for hop in HOPS}
    cases = [(mac, hop, hmax, seed, rate[hop]) for hop in HOPS for hmax in HMAX
             for mac in ("ideal", "csma") for seed in range(1, args.seeds + 1)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, cases))
    slots = {h: SLOT_AT_1MBPS * 1e6 / rate[h] * 1e3 for h in HOPS}  # ms
    print(f"mean frame {frame:.1f} bytes; bitrate per hop delay: "
          + ", ".join(f"{h} s -> {rate[h]:.0f} bit/s (slot {slots[h]:.2f} ms, calibration "
                      f"mean {cal[h][1]:.3f} s)" for h in HOPS)
          + f"; {args.seeds} seeds per cell\n")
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
