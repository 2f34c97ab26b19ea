"""Independent reference implementation of the random-flights test with RCA-2D and RCA-3D-O.

This is a small, plain reimplementation of the thesis text (Manathara, IISc 2011,
Chapter 2), written without reference to the production kernels, so that the
production results can be cross-checked against it. It covers:

* the random-flights test case (Section 2.5.1, "Random flight test case", and
  Section 2.5.2, Table 2.5): starts on a circle of 120 mi, destinations on a circle
  of 100 mi, all in the plane z = 0, a new aircraft every 5 s until N are present,
  then one-for-one replacement on arrival, and 3000 s (50 min) of measurement;
* RCA-2D (Section 2.2, Algorithms 2.1-2.3, Steps 1-6 of Section 2.4.1), with the
  Dubins homing of Algorithm 2.2 / Step 5;
* RCA-3D-O (Section 2.3, Steps 1-8 of Section 2.4.2), with the 3-D Dubins homing of
  Step 7 on the plane through the velocity and the destination;
* a "none" law (homing only) used for validation;
* ``rca3d_o_miss``, RCA-3D-O with the sign of Step 6 taken so that the predicted miss
  grows (``a . m_i > 0``, the printed test where that ties), an experiment that is
  not the thesis' rule (docs/RESULTS.md, Table 2.5).

Conventions (where the thesis leaves a choice):

* units are miles and seconds; V = 500 mph, omega_max = 5 deg/s, Rmin = V/omega_max,
  dt = 1 s; Rsen = 10 mi (3-D distance), Rdes = 6 mi, lambda = 0.5;
* a neighbour is a threat when tgo > 0 (Eq. 2.4/2.16) and ZEM < Rdes (Eq. 2.5); the
  chosen threat is the one of least tgo; all aircraft decide on the start-of-tick
  state, then all are updated;
* RCA-2D turns clockwise when the LOS rate is >= 0 (Step 4 of 2.4.1); a LOS rate
  within 1e-12 rad/s of zero counts as zero, so an exact head-on pair turns right
  whatever the rounding of sin(pi);
* homing turns at the maximum rate and, within one step of the desired heading,
  points straight at the destination (instead of the k = 1, eps = 1e-6 rad
  proportional law, which would chatter at dt = 1 s);
* RCA-3D-O: Delta v = +a V^2/R dt if n . v_i > 0, otherwise -a V^2/R dt (n . v_i = 0,
  the planar case, takes the "otherwise" branch); then |v| is reset to V; if n = 0
  (the threat flies exactly along the line of sight) no manoeuvre is possible and the
  aircraft flies straight for that step;
* arrival: within V dt of the destination (3-D distance); efficiency = mean over the
  aircraft arriving during the window of ideal/actual flight time, with
  ideal = straight-line start-to-destination distance / V (this puts an unobstructed
  flight about 0.1 point above 100 %, since arrival is declared one step early);
* near miss: one count each time a pair comes inside 5 mi (3-D ball); a pair that is
  born inside (an entry within 5 mi of an aircraft present) counts once;
* during the build-up an arriving aircraft is removed without replacement (the 5-s
  schedule continues until N are present); from the N-th entry on it is replaced at
  once, at a fresh random start, in the same tick;
* "clear" entries redraw the start (up to 100 draws, else the last draw is used)
  until it is at least Rsen from every aircraft present.

Usage: python bench/reference_rca.py [--seeds 20] [--sizes 20 40 60]
       [--laws rca2d rca3d_o rca3d_o_miss] [--arrival-radius MI]
"""

from __future__ import annotations

import desim  # noqa: F401  (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import time

import numpy as np

from desim.sweeps.aggregate import ci_half_width  # the statistics only, not the model

# --- parameters (Section 2.5.1 and table-2.1) -----------------------------------------
V = 500.0 / 3600.0  # mi/s (500 mph)
OMEGA = np.deg2rad(5.0)  # rad/s, maximum turn rate
RMIN = V / OMEGA  # = 5/pi mi
DT = 1.0  # s
RSEN = 10.0  # mi, sensor range
RDES = 6.0  # mi, desired separation
LAM = 0.5  # lambda of Eq. (2.8)
RNM = 5.0  # mi, near-miss radius
R_OUT = 120.0  # mi, start circle
R_IN = 100.0  # mi, destination circle
SPAWN_EVERY = 5  # ticks between entries during the build-up
MEASURE = 3000.0  # s of measurement
ARRIVE = V * DT  # arrival radius: one step of travel
LOS_RATE_TOL = 1e-12  # rad/s; |LOS rate| below this counts as exactly zero


def _unit(x: np.ndarray) -> np.ndarray:
    """Row-wise unit vectors; zero rows stay zero."""
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    return np.divide(x, n, out=np.zeros_like(x), where=n > 1e-15)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


# --- Steps 1-3 (common to 2.4.1 and 2.4.2): neighbours, ZEM, least tgo ----------------
def most_threatening(p: np.ndarray, v: np.ndarray):
    """For each aircraft, the index of its threat (-1 if none) and the ZEM with it."""
    n = len(p)
    dp = p[None, :, :] - p[:, None, :]  # dp[i, j] = p_j - p_i
    dv = v[None, :, :] - v[:, None, :]  # dv[i, j] = v_j - v_i
    d2 = np.einsum("ijk,ijk->ij", dp, dp)
    vv = np.einsum("ijk,ijk->ij", dv, dv)
    pv = np.einsum("ijk,ijk->ij", dp, dv)
    moving = vv > 1e-15
    safe_vv = np.where(moving, vv, 1.0)
    tgo = -pv / safe_vv  # Eq. (2.4)/(2.16)
    zem = np.sqrt(np.maximum(d2 - pv * pv / safe_vv, 0.0))  # Eq. (2.5)
    # Step 1: neighbours within Rsen; Step 2: ZEM < Rdes; only positive tgo counts.
    threat = (d2 <= RSEN * RSEN) & ~np.eye(n, dtype=bool) & moving & (tgo > 0.0) & (zem < RDES)
    # Step 3: least time-to-go among the threats.
    tg = np.where(threat, tgo, np.inf)
    j = np.argmin(tg, axis=1)
    rows = np.arange(n)
    has = np.isfinite(tg[rows, j])
    return np.where(has, j, -1), zem[rows, j]


def turn_radius(zem: np.ndarray) -> np.ndarray:
    """Eq. (2.8): R = Rmin exp(lambda ZEM / Rdes)."""
    return RMIN * np.exp(LAM * zem / RDES)


# --- RCA-2D (Section 2.4.1) ----------------------------------------------------------
def dubins_2d(p: np.ndarray, psi: np.ndarray, dest: np.ndarray) -> np.ndarray:
    """Step 5 of 2.4.1 / Algorithm 2.2: heading change for homing."""
    d = dest[:, :2] - p[:, :2]
    c, s = np.cos(psi), np.sin(psi)
    # D_psi = +1 (anticlockwise) when the destination is to the left: sgn_z(v x (pt - p)).
    dpsi_dir = np.where(c * d[:, 1] - s * d[:, 0] > 0.0, 1.0, -1.0)
    # centre of C+ (the turn circle on the destination side)
    centre = p[:, :2] + dpsi_dir[:, None] * RMIN * np.stack([-s, c], axis=1)
    outside = np.linalg.norm(centre - dest[:, :2], axis=1) > RMIN
    # follow C+ unless the destination is strictly inside it, then follow C-
    dpsi = np.where(outside, dpsi_dir, -dpsi_dir) * OMEGA * DT
    # "heading points to D": within one step of the desired heading, point straight at it
    err = _wrap(np.arctan2(d[:, 1], d[:, 0]) - psi)
    return np.where(np.abs(err) <= OMEGA * DT, err, dpsi)


def step_rca2d(p: np.ndarray, v: np.ndarray, dest: np.ndarray, avoid: bool = True):
    psi = np.arctan2(v[:, 1], v[:, 0])
    dpsi = dubins_2d(p, psi, dest)  # Step 5 (used where there is no threat)
    if avoid:
        j, zem = most_threatening(p, v)  # Steps 1-3
        i = np.flatnonzero(j >= 0)
        if i.size:
            jj = j[i]
            # Step 4: LOS rate theta_dot = [V sin(psi_j - theta) - V sin(psi_i - theta)] / r,
            # written as the z component of (p_j - p_i) x (v_j - v_i) / r^2 (same quantity).
            rel_p = p[jj, :2] - p[i, :2]
            rel_v = v[jj, :2] - v[i, :2]
            r2 = np.einsum("ij,ij->i", rel_p, rel_p)
            los_rate = (rel_p[:, 0] * rel_v[:, 1] - rel_p[:, 1] * rel_v[:, 0]) / r2
            los_rate = np.where(np.abs(los_rate) <= LOS_RATE_TOL, 0.0, los_rate)
            rate = V / turn_radius(zem[i])  # <= V/Rmin = omega_max since R >= Rmin
            # clockwise (negative) when the LOS rate is >= 0, anticlockwise otherwise
            dpsi[i] = np.where(los_rate >= 0.0, -rate, rate) * DT
    # Step 6: heading update, then position update with the new heading.
    psi = psi + dpsi
    v_new = np.stack([V * np.cos(psi), V * np.sin(psi), np.zeros_like(psi)], axis=1)
    return p + v_new * DT, v_new


# --- RCA-3D-O (Section 2.4.2) --------------------------------------------------------
def dubins_3d(p: np.ndarray, v: np.ndarray, dest: np.ndarray):
    """Step 7 of 2.4.2: velocity change for homing on the plane of v and pt - p.

    Returns (dv, snap): snap marks aircraft within one step of the desired heading,
    which are pointed straight at the destination instead.
    """
    d = dest - p
    dn = np.linalg.norm(d, axis=1)
    dh = _unit(d)
    vh = _unit(v)
    # heading in the plane's frame (x along d, UAV at the origin)
    psi_t = np.arccos(np.clip(np.einsum("ij,ij->i", vh, dh), -1.0, 1.0))
    # centre of C+ in that frame
    xc, yc = RMIN * np.sin(psi_t), -RMIN * np.cos(psi_t)
    # destination is at (|d|, 0): follow C+ unless it encircles the destination
    outside = np.hypot(xc - dn, yc) > RMIN
    # unit acceleration direction: component of d perpendicular to v, toward d
    d_perp = _unit(dh - np.einsum("ij,ij->i", dh, vh)[:, None] * vh)
    sign = np.where(outside, 1.0, -1.0)
    dv = sign[:, None] * d_perp * (V * V / RMIN) * DT
    snap = psi_t <= OMEGA * DT
    return dv, snap


def step_rca3d_o(p: np.ndarray, v: np.ndarray, dest: np.ndarray, miss_sign: bool = False):
    dv, snap = dubins_3d(p, v, dest)  # Step 7 (used where there is no threat)
    j, zem = most_threatening(p, v)  # Steps 1-3
    i = np.flatnonzero(j >= 0)
    snap[i] = False
    if i.size:
        jj = j[i]
        # Step 4: normal to the collision plane (contains U_i, U_j and v_j)
        n = np.cross(v[jj], p[jj] - p[i])
        nh = _unit(n)
        vh = _unit(v[i])
        # Step 5: component of n_hat perpendicular to v_i, unit length
        a = _unit(nh - np.einsum("ij,ij->i", nh, vh)[:, None] * vh)
        # Step 6: + if n . v_i > 0, otherwise - (n . v_i == 0 exactly takes "otherwise")
        sign = np.where(np.einsum("ij,ij->i", n, v[i]) > 0.0, 1.0, -1.0)
        if miss_sign:
            # m_i: own position relative to the threat at closest approach
            w = v[i] - v[jj]
            ww = np.einsum("ij,ij->i", w, w)
            tg = np.einsum("ij,ij->i", p[i] - p[jj], w) / np.where(ww > 0.0, ww, 1.0)
            m = (p[i] - p[jj]) - w * tg[:, None]
            am = np.einsum("ij,ij->i", a, m)
            decided = np.abs(am) > 1e-9 * np.linalg.norm(m, axis=1)
            sign = np.where(decided, np.sign(am), sign)
        dv[i] = sign[:, None] * a * (V * V / turn_radius(zem[i]))[:, None] * DT
    # Step 8: velocity update (speed held at V), then position update
    v_new = _unit(v + dv) * V
    if snap.any():
        v_new[snap] = _unit(dest[snap] - p[snap]) * V
    return p + v_new * DT, v_new


def step(law: str, p: np.ndarray, v: np.ndarray, dest: np.ndarray):
    if law == "rca2d":
        return step_rca2d(p, v, dest)
    if law == "rca3d_o":
        return step_rca3d_o(p, v, dest)
    if law == "rca3d_o_miss":
        return step_rca3d_o(p, v, dest, miss_sign=True)
    if law == "none":
        return step_rca2d(p, v, dest, avoid=False)
    raise ValueError(law)


# --- random flights (Section 2.5.1) --------------------------------------------------
def run(law: str, n_uav: int, seed: int, clear: bool = False, measure: float = MEASURE,
        arrive: float = ARRIVE):
    """One random-flights run; returns (near misses, efficiency %, arrivals in window).

    ``arrive`` is the arrival radius, mi (default one step of travel).
    """
    rng = np.random.default_rng(seed)
    p = np.zeros((n_uav, 3))
    v = np.zeros((n_uav, 3))
    dest = np.zeros((n_uav, 3))
    t_in = np.zeros(n_uav)
    ideal = np.zeros(n_uav)
    active = np.zeros(n_uav, dtype=bool)
    inside = np.zeros((n_uav, n_uav), dtype=bool)
    upper = np.triu(np.ones((n_uav, n_uav), dtype=bool), 1)

    def spawn(slot: int, t: float) -> None:
        draws = 100 if clear else 1
        for _ in range(draws):
            a = rng.uniform(0.0, 2.0 * np.pi)
            start = np.array([R_OUT * np.cos(a), R_OUT * np.sin(a), 0.0])
            others = p[active]
            if not clear or others.size == 0:
                break
            if np.min(np.linalg.norm(others - start, axis=1)) >= RSEN:
                break
        b = rng.uniform(0.0, 2.0 * np.pi)
        goal = np.array([R_IN * np.cos(b), R_IN * np.sin(b), 0.0])
        p[slot], dest[slot] = start, goal
        v[slot] = _unit((goal - start)[None])[0] * V  # initial heading at the destination
        t_in[slot] = t
        ideal[slot] = np.linalg.norm(goal - start) / V
        active[slot] = True
        inside[slot, :] = False
        inside[:, slot] = False

    t_start = None
    near_misses = 0
    effs: list[float] = []
    k = 0
    while True:
        t = k * DT
        if t_start is None and k % SPAWN_EVERY == 0 and not active.all():
            spawn(int(np.flatnonzero(~active)[0]), t)
        if t_start is None and active.all():
            t_start = t
        # near misses: pairs entering the 5-mi ball
        dp = p[None, :, :] - p[:, None, :]
        now = (np.einsum("ijk,ijk->ij", dp, dp) < RNM * RNM) & upper
        now &= active[:, None] & active[None, :]
        if t_start is not None and t > t_start:
            near_misses += int(np.count_nonzero(now & ~inside))
        inside = now
        if t_start is not None and t >= t_start + measure:
            break
        # guidance and update, all from the start-of-tick state
        idx = np.flatnonzero(active)
        p[idx], v[idx] = step(law, p[idx], v[idx], dest[idx])
        k += 1
        t = k * DT
        arrived = np.flatnonzero(active & (np.linalg.norm(p - dest, axis=1) <= arrive))
        for s in arrived:
            if t_start is not None and t_start < t <= t_start + measure:
                effs.append(ideal[s] / (t - t_in[s]))
            active[s] = False
        if t_start is not None:
            for s in arrived:
                spawn(int(s), t)
    eff = 100.0 * float(np.mean(effs)) if effs else float("nan")
    return near_misses, eff, len(effs)


# --- validation cases ----------------------------------------------------------------
def pair_run(law: str, offset: float, gap: float = 60.0, t_max: float = 1500.0):
    """Two aircraft `gap` apart flying at each other (B displaced by `offset` in y).

    Destinations are 120 mi straight ahead of each start. Returns the minimum 3-D
    separation and the z histories.
    """
    p = np.array([[-gap / 2, 0.0, 0.0], [gap / 2, offset, 0.0]])
    v = np.array([[V, 0.0, 0.0], [-V, 0.0, 0.0]])
    dest = p + np.array([[120.0, 0.0, 0.0], [-120.0, 0.0, 0.0]])
    alive = np.ones(2, dtype=bool)
    min_sep = np.linalg.norm(p[0] - p[1])
    zs, ys = [p[:, 2].copy()], [p[:, 1].copy()]
    t = 0.0
    while alive.all() and t < t_max:
        p, v = step(law, p, v, dest)
        t += DT
        min_sep = min(min_sep, float(np.linalg.norm(p[0] - p[1])))
        zs.append(p[:, 2].copy())
        ys.append(p[:, 1].copy())
        alive = np.linalg.norm(p - dest, axis=1) > ARRIVE
    return min_sep, np.array(zs), np.array(ys), t


def validate() -> None:
    print("## Validation\n")
    res = [run("none", 20, s) for s in (1, 2, 3)]
    nm = ", ".join(str(r[0]) for r in res)
    ef = ", ".join(f"{r[1]:.2f}" for r in res)
    print(f"(a) no avoidance, 20 aircraft, seeds 1-3: near misses {nm}; efficiency {ef} %")

    sep, _zs, ys, t = pair_run("rca2d", 0.0)
    print(
        f"(b) RCA-2D head-on, 60 mi, no offset: min separation {sep:.2f} mi "
        f"(lateral excursion A {ys[:, 0].min():+.2f} mi, B {ys[:, 1].max():+.2f} mi; "
        f"both arrived at t = {t:.0f} s)"
    )
    for off in (1.0, 0.0):
        sep, zs, ys, t = pair_run("rca3d_o", off)
        za, zb = zs[:, 0], zs[:, 1]
        kmax = int(np.argmax(np.abs(za)))
        print(
            f"(c) RCA-3D-O head-on, 60 mi, lateral offset {off:g} mi: min separation "
            f"{sep:.2f} mi; z of A in [{za.min():+.2f}, {za.max():+.2f}], B in "
            f"[{zb.min():+.2f}, {zb.max():+.2f}] mi, max |z_A - z_B| = "
            f"{np.abs(za - zb).max():.2f} mi; peak |z| at t = {kmax} s; lateral y of A "
            f"in [{ys[:, 0].min():+.2f}, {ys[:, 0].max():+.2f}], B in "
            f"[{ys[:, 1].min():+.2f}, {ys[:, 1].max():+.2f}]; final z "
            f"({za[-1]:+.3f}, {zb[-1]:+.3f}) at t = {t:.0f} s"
        )
    print()


# --- sweep ---------------------------------------------------------------------------
def _ci95(x: np.ndarray) -> float:
    """95 % CI half-width of the mean, Student's t (as ``desim results``)."""
    return ci_half_width(x)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds 1..SEEDS")
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 40, 60])
    ap.add_argument("--no-validate", action="store_true", help="skip the validation cases")
    ap.add_argument("--laws", nargs="+", default=["rca2d", "rca3d_o"],
                    choices=["none", "rca2d", "rca3d_o", "rca3d_o_miss"])
    ap.add_argument("--arrival-radius", type=float, default=None,
                    help="arrival radius, mi (default: one step of travel)")
    args = ap.parse_args()

    t0 = time.perf_counter()
    if not args.no_validate:
        validate()
    laws = tuple(args.laws)
    arrive = ARRIVE if args.arrival_radius is None else args.arrival_radius
    rows = []
    for n_uav in args.sizes:
        for entries in ("independent", "clear"):
            out = {
                law: np.array([run(law, n_uav, s, clear=(entries == "clear"), arrive=arrive)
                               for s in range(1, args.seeds + 1)], dtype=float)
                for law in laws
            }
            rows.append((n_uav, entries, out))
            print(f"  done N={n_uav} {entries} ({time.perf_counter() - t0:.0f} s)", flush=True)

    print(f"\n## Random flights, {args.seeds} seeds, {MEASURE:.0f} s window, "
          f"arrival within {arrive:g} mi\n")
    print("| N | entries | " + " | ".join(f"near misses {law}" for law in laws) + " | "
          + " | ".join(f"efficiency {law} (%)" for law in laws) + " |")
    print("|---|---|" + "---|" * (2 * len(laws)))
    for n_uav, entries, out in rows:
        nm = [f"{out[law][:, 0].mean():.2f} ± {_ci95(out[law][:, 0]):.2f}" for law in laws]
        eff = [f"{np.nanmean(out[law][:, 1]):.2f}" for law in laws]
        print(f"| {n_uav} | {entries} | " + " | ".join(nm) + " | " + " | ".join(eff) + " |")
    print("\n(mean ± 95 % t-interval half-width over seeds)")
    print(f"\ntotal run time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
