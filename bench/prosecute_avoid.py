"""Fig. 6.14: two UAVs on crossing prosecution paths, with and without RCA-2D (6.3.1).

Usage::

    python bench/prosecute_avoid.py [--out docs/figures/fig-6.14.png]

Runs ``scenarios/files/fig-6.14.toml`` as written (RCA-2D among the UAVs) and with
``avoidance.method = "none"``, prints, for each, when each target was struck, the mission
time, the least separation of the two UAVs and the near misses (a Markdown table, the
form of docs/RESULTS.md), and draws both runs in one top view as the thesis does (solid:
without avoidance, dashed: with it).
"""

from __future__ import annotations

import desim  # (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import desim.scenarios  # noqa: E402
from desim.scenarios import execute as run  # noqa: E402

FILE = ROOT / "scenarios" / "files" / "fig-6.14.toml"


def _separation(states) -> tuple[float, float]:
    """Least distance between UAVs 1 and 2 over the samples (m) and when (s)."""
    a = states[states["uav"] == 1].set_index("t")[["x", "y"]]
    b = states[states["uav"] == 2].set_index("t")[["x", "y"]]
    both = a.merge(b, left_index=True, right_index=True, suffixes=("1", "2"))
    d = np.hypot(both["x1"] - both["x2"], both["y1"] - both["y2"])
    return float(d.min()), float(d.idxmin())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "fig-6.14.png")
    a = p.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from desim.atomic import atomic_path

    fig, ax = plt.subplots(figsize=(7, 7))
    print("| avoidance | T1 struck at s | T2 struck at s | mission s | least U1-U2 "
          "separation m (at s) | near misses | conflicts |")
    print("|---|---|---|---|---|---|---|")
    for method, style in (("none", "-"), ("rca2d", "--")):
        res = run(desim.scenarios.load(FILE, {"avoidance.method": method}))
        st, tr, s = res.states, res.trace, res.summary
        for k, (uav, track) in enumerate(st.groupby("uav", sort=True)):
            ax.plot(track["x"], track["y"], style, color=f"C{k}", lw=1.3,
                    label=f"U{uav} {'with' if method == 'rca2d' else 'without'} avoidance")
        hit = tr[tr["kind"] == "target_destroyed"].groupby("target")["t"].min()
        d, t = _separation(st)
        print(f"| {method} | {hit.get(1, float('nan')):.1f} | {hit.get(2, float('nan')):.1f} | "
              f"{s['mission_time']:.1f} | {d:.1f} ({t:.1f}) | {s['near_misses']} | "
              f"{s['conflicts']} |")
    for tgt in res.summary["instance"]["targets"]:
        x, y = tgt["pos"]
        ax.plot(x, y, "k^", ms=9)
        ax.annotate(f"T{tgt['id']}", (x, y), textcoords="offset points", xytext=(6, 6))
    ax.plot(240, 300, "kx", ms=9)
    ax.annotate("conflict point", (240, 300), textcoords="offset points", xytext=(6, -14))
    ax.set_aspect("equal")
    ax.set_xlim(0, 600)
    ax.set_ylim(0, 600)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Fig. 6.14: prosecution paths crossing; solid: without avoidance, "
                 "dashed: RCA-2D", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(True, lw=0.3)
    with atomic_path(a.out) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    plt.close(fig)
    print(f"\n{a.out}")


if __name__ == "__main__":
    main()
