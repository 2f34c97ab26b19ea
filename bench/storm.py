"""The broadcast storm of plain flooding over CSMA, against node density.

Ni, Tseng, Chen and Sheu, "The broadcast storm problem in a mobile ad hoc
network", MobiCom 1999: with plain flooding every host rebroadcasts once, and
the denser the network, the more of those rebroadcasts are redundant (their
neighbours have the message already), the more hosts contend for the channel
at once and the more copies collide; reachability falls with density once
collisions eat the rebroadcasts that would have reached the last hosts.

Setup, as the paper's (Section 4.1): ``--nodes`` hosts (100) uniformly at random
in a square of side ``m`` radio ranges (``m`` = 1..11 here as in its Fig. 5),
static, one broadcast from a random host per run, unit-disk links of 500 m, 1
Mbit/s, CSMA with a fixed window of 32 slots of 20 us (the paper's 802.11
backoff before each rebroadcast, no acknowledgements), plain flooding (every
host that receives the message rebroadcasts it once, no hop limit).

Per density, over ``--runs`` runs, the mean of:

- ``reach``: hosts that received the message over hosts connected to the
  source in the link graph (the paper's RE);
- ``redundant``: of the copies decoded, the fraction that brought a host a
  message it had (1 - first copies / decoded copies);
- ``busy/frame``: carrier sensed busy per frame sent (contention);
- ``collided``: of the copies a receiver could decode alone, the fraction lost
  to an overlapping frame;
- ``latency``: time of the last first reception, ms;
- ``saved``: hosts that received the message but did not rebroadcast it, over
  hosts that received it (the paper's SRB; 0 for plain flooding).

``--relay probabilistic --p P`` and ``--relay counter --c C`` run the paper's
probabilistic and counter-based schemes (its Sections 3.1-3.2) instead of plain
flooding.

Run from the repository root::

    PYTHONPATH=. python bench/storm.py                 # 11 densities x 20 runs
    PYTHONPATH=. python bench/storm.py --runs 5        # quicker
    PYTHONPATH=. python bench/storm.py --relay counter --c 3
"""

from __future__ import annotations

import desim  # noqa: F401  (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import time

import numpy as np
import simpy

from desim.fleet import Fleet
from desim.network.links import unit_disk_pairs
from desim.network.mac import Csma
from desim.network.messages import Request
from desim.network.radio import Radio

RANGE = 500.0  # m


def connected_to(pos: np.ndarray, source: int) -> int:
    """Hosts connected to ``source`` in the unit-disk graph, itself excluded."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    pairs = unit_disk_pairs(pos, RANGE)
    n = len(pos)
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _k, label = connected_components(g, directed=False)
    return int(np.count_nonzero(label == label[source])) - 1


def one_run(side: float, n: int, seed: int, relay: str = "flood", p: float = 1.0,
            c: int = 3) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, side, size=(n, 2))
    env, fleet = simpy.Environment(), Fleet()
    for i, xy in enumerate(pos):
        fleet.spawn(0.0, id=i + 1, pos=[xy[0], xy[1], 0.0])
    radio = Radio(env, fleet, comm_range=RANGE, hmax=n, access=Csma(cw=32, slot=20e-6),
                  bitrate=1e6, mac_seed=rng, relay_seed=rng,
                  relay_p=p if relay == "probabilistic" else 1.0,
                  relay_counter=c if relay == "counter" else None)
    first: dict[int, float] = {}
    radio.subscribe(None, lambda d: first.setdefault(d.uav, d.t))
    source = int(rng.integers(n))
    radio.broadcast(source + 1, Request(origin=source + 1, target=0, go_ahead=1e3))
    env.run()
    st, mac = radio.stats(), radio.mac_stats()
    e = connected_to(pos, source)
    decoded = st["received"]
    return {
        "reach": len(first) / e if e else float("nan"),
        "redundant": 1.0 - len(first) / decoded if decoded else 0.0,
        "busy_per_frame": mac["busy"] / mac["frames"],
        "collided": mac["collisions"] / (mac["collisions"] + decoded)
        if mac["collisions"] + decoded else 0.0,
        "latency_ms": 1e3 * max(first.values()) if first else float("nan"),
        "frames": mac["frames"],
        "saved": 1.0 - (mac["frames"] - 1) / len(first) if first else float("nan"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nodes", type=int, default=100)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--sides", type=str, default="1,2,3,4,5,6,7,8,9,10,11",
                    help="square sides, in radio ranges")
    ap.add_argument("--relay", choices=("flood", "probabilistic", "counter"), default="flood")
    ap.add_argument("--p", type=float, default=0.5, help="probabilistic: rebroadcast probability")
    ap.add_argument("--c", type=int, default=3, help="counter: threshold")
    a = ap.parse_args()
    t0 = time.process_time()
    scheme = {"flood": "plain flooding", "probabilistic": f"probabilistic p = {a.p:g}",
              "counter": f"counter-based C = {a.c}"}[a.relay]
    print(f"{scheme}, {a.nodes} hosts, range {RANGE:g} m, CSMA cw 32 x 20 us, "
          f"1 Mbit/s, {a.runs} runs per density (mean +- 95% CI)")
    print(f"{'side':>5} {'hosts/range^2':>13} {'reach':>14} {'redundant':>14} "
          f"{'busy/frame':>14} {'collided':>14} {'latency ms':>14} {'saved':>14}")
    for m in [int(s) for s in a.sides.split(",")]:
        rows = [one_run(m * RANGE, a.nodes, 1000 * m + k, a.relay, a.p, a.c)
                for k in range(a.runs)]

        def cell(key: str, rows=rows) -> str:
            v = np.array([r[key] for r in rows], dtype=float)
            v = v[np.isfinite(v)]
            ci = 1.96 * v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else float("nan")
            return f"{v.mean():7.3f} +-{ci:5.3f}"

        print(f"{m:>5} {a.nodes / m ** 2:>13.2f} {cell('reach'):>14} {cell('redundant'):>14} "
              f"{cell('busy_per_frame'):>14} {cell('collided'):>14} {cell('latency_ms'):>14} "
              f"{cell('saved'):>14}")
    print(f"CPU time {time.process_time() - t0:.1f} s")


if __name__ == "__main__":
    main()
