"""Earliest interception point of a constant-velocity target, Algorithm 5.1 (5.3.2).

The UAV starts at its go-ahead location ``G`` at the time origin; the target
is at ``I_0`` then and moves with constant velocity until it leaves the region
of interest at ``I_B``. With ``tau_U(P)`` the minimum-radius roundabout time of
the UAV to ``P`` (Eqs. 4.14/4.15) and ``tau_T(P)`` the target's time from
``I_0`` to ``P``, a point ``P`` of the track can be intercepted when
``tau_U(P) <= tau_T(P)``.

* If ``tau_U(I_B) > tau_T(I_B)`` and no earlier point can be intercepted
  either, the UAV cannot catch the target inside the region: the answer is
  ``None`` (the UAV does not answer the request, 5.3.2).
* Otherwise Algorithm 5.1 bisects the track segment: where the UAV is earlier
  than the target at the midpoint, the far end moves to the midpoint, else the
  near end does, until the segment is shorter than ``tol``.

Choices where the thesis is loose:

* Algorithm 5.1 compares ``tau_U`` with the target's time from the *current*
  near end of the segment; here it is the time from ``I_0`` (the target's time
  since the origin), which is what makes the test an interception test.
* ``tau_U`` counts a point dead ahead as reached after one loop
  (``loop_ahead`` of :func:`~desim.agents.strike.roundabout_path`), the limit from
  either side of the heading line. A straight shot arrives at a given time
  and cannot be delayed, so ``tau_U <= tau_T`` would not make it an
  interception; with the loop, ``tau_U`` is continuous along the track and
  every time after it is reachable by widening the turn. Flying straight
  meets the target only if its track runs along the heading line (a chase, a
  head-on pass, or being overtaken): that meeting time is solved in closed
  form and taken when it is earlier.
* ``tau_U - tau_T`` need not be monotone along the track, so a bisection on
  the whole segment may find a later crossing. The track is first sampled at
  ``scan`` equal steps and the bisection starts from the first sampled step
  where interception becomes possible.
* Algorithm 5.1 returns the midpoint of the last segment; here it is the far
  end, the one where the UAV is not later than the target. The two are less
  than ``tol`` apart, and the far end stays a reachable point even where
  ``tau_U`` jumps inside the segment.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from desim.agents.strike.roundabout import AHEAD_TOL, _roundabout_one
from desim.jit import kernel

Region = tuple[float, float, float, float]


class Interception(NamedTuple):
    """Earliest interception of a moving target.

    Attributes
    ----------
    point : ndarray, shape (2,), m
        Interception point on the target's track.
    time : float, s
        Time from the origin at which the target reaches ``point``.
    eta : float, s
        Minimum-radius roundabout time of the UAV to ``point`` (dead ahead
        counted with one loop), ``<= time``; the ETA the UAV proposes.
    exit_time : float, s
        Time at which the target leaves the region (``inf`` if it is still).
    """

    point: np.ndarray
    time: float
    eta: float
    exit_time: float


def region_exit(position: np.ndarray, velocity: np.ndarray, region: Region) -> float:
    """Time at which a constant-velocity point leaves an axis-aligned rectangle.

    Parameters
    ----------
    position : array_like, shape (2,), m
    velocity : array_like, shape (2,), m/s
    region : (x_min, y_min, x_max, y_max), m

    Returns
    -------
    float, s
        ``0`` if the point is already outside (or on the edge and moving out),
        ``inf`` if it does not move.
    """
    px, py = np.asarray(position, dtype=float).reshape(2).tolist()
    vx, vy = np.asarray(velocity, dtype=float).reshape(2).tolist()
    x_min, y_min, x_max, y_max = (float(b) for b in region)
    if not (x_max > x_min and y_max > y_min):
        raise ValueError(f"region {region} must be (x_min, y_min, x_max, y_max) with max > min")
    if px < x_min or px > x_max or py < y_min or py > y_max:
        return 0.0
    t = math.inf  # float division by a tiny velocity component gives inf, no error
    for p, v, lo, hi in ((px, vx, x_min, x_max), (py, vy, y_min, y_max)):
        if v > 0.0:
            t = min(t, (hi - p) / v)
        elif v < 0.0:
            t = min(t, (lo - p) / v)
    return t


def intercept_point(
    uav_position: np.ndarray,
    uav_heading: float,
    uav_speed: float,
    min_radius: float,
    target_position: np.ndarray,
    target_velocity: np.ndarray,
    region: Region,
    *,
    tol: float = 0.1,
    scan: int = 64,
) -> Interception | None:
    """Earliest point where a UAV can intercept a constant-velocity target, Algorithm 5.1.

    Parameters
    ----------
    uav_position : array_like, shape (2,), m
        Go-ahead location ``G`` of the UAV.
    uav_heading : float, rad
        Counter-clockwise from +x.
    uav_speed : float, m/s
    min_radius : float, m
        Minimum turn radius (the roundabout path uses it, 5.3.2).
    target_position : array_like, shape (2,), m
        Target position ``I_0`` at the time origin.
    target_velocity : array_like, shape (2,), m/s
    region : (x_min, y_min, x_max, y_max), m
        Region of interest; the target is of no interest once outside.
    tol : float, m
        Length of the track segment at which the bisection stops.
    scan : int
        Number of equal steps the track is sampled at before the bisection.

    Returns
    -------
    Interception or None
        ``None`` when the target is outside the region or leaves it before the
        UAV can reach it. A still target is intercepted where it stands.

    Examples
    --------
    A target 500 m dead ahead running away at 5 m/s from a 20 m/s UAV is caught
    after 500 / 15 s:

    >>> hit = intercept_point([0, 0], 0.0, 20.0, 50.0, [500, 0], [5, 0], (0, -1e3, 2e3, 1e3))
    >>> round(hit.time, 2), round(float(hit.point[0]), 1)
    (33.33, 666.7)
    """
    if tol <= 0.0 or scan < 1:
        raise ValueError("tol must be positive and scan at least 1")
    g = np.asarray(uav_position, dtype=float)
    i0 = np.asarray(target_position, dtype=float)
    v = np.asarray(target_velocity, dtype=float)

    if not _inside(i0, region):
        return None
    if np.array_equal(g, i0):
        return Interception(i0.copy(), 0.0, 0.0, region_exit(i0, v, region))
    t_exit = region_exit(i0, v, region)
    gx, gy = g.tolist()
    ix, iy = i0.tolist()
    vx, vy = v.tolist()
    args = (gx, gy, float(uav_heading), float(uav_speed), float(min_radius))
    if not np.isfinite(t_exit):
        e = _tau_u(*args, ix, iy)
        return Interception(i0.copy(), e, e, np.inf)
    if t_exit <= 0.0:
        return None
    t_hit, eta = _intercept(*args, ix, iy, vx, vy, t_exit, float(tol), int(scan), AHEAD_TOL)
    if not np.isfinite(t_hit):
        return None
    return Interception(i0 + t_hit * v, t_hit, eta, t_exit)


@kernel
def _tau_u(gx, gy, psi, speed, rmin, px, py):  # pragma: no cover - compiled
    """Minimum-radius roundabout time to ``(px, py)``, a point dead ahead after one loop."""
    path = _roundabout_one(gx, gy, psi, rmin, px, py, True, AHEAD_TOL)
    return (rmin * path[3] + path[4]) / speed


@kernel
def _intercept(gx, gy, psi, speed, rmin, ix, iy, vx, vy, t_exit, tol, scan, ahead_tol
               ):  # pragma: no cover - compiled
    """Interception time and ETA along a finite track: the scan, the bisection of
    Algorithm 5.1 from the first sampled step that can be intercepted, and the
    closed-form straight meeting; ``(inf, nan)`` when none."""
    t_hit = math.inf
    step = t_exit / scan
    for k in range(scan + 1):
        tk = k * step if k < scan else t_exit  # np.linspace(0, t_exit, scan + 1)
        if _tau_u(gx, gy, psi, speed, rmin, ix + tk * vx, iy + tk * vy) - tk <= 0.0:
            # Algorithm 5.1 on the bracket [I(t_{k-1}), I(t_k)], times along the track
            near = max(k - 1, 0) * step
            far = tk
            speed_t = math.hypot(vx, vy)
            while (far - near) * speed_t >= tol:
                mid = 0.5 * (near + far)
                if _tau_u(gx, gy, psi, speed, rmin, ix + mid * vx, iy + mid * vy) < mid:
                    far = mid
                else:
                    near = mid
            t_hit = far
            break
    # flying straight meets the target only if its track runs along the heading line
    hx, hy = math.cos(psi), math.sin(psi)
    rx, ry = ix - gx, iy - gy
    if (abs(hx * ry - hy * rx) <= ahead_tol * math.hypot(rx, ry)
            and abs(hx * vy - hy * vx) <= ahead_tol * math.hypot(vx, vy)):
        closing = speed - (hx * vx + hy * vy)
        if closing != 0.0:
            t_line = (hx * rx + hy * ry) / closing
            if t_line > 0.0 and t_line <= min(t_hit, t_exit):
                return t_line, t_line
    if not math.isfinite(t_hit):
        return math.inf, math.nan
    return t_hit, _tau_u(gx, gy, psi, speed, rmin, ix + t_hit * vx, iy + t_hit * vy)


def _inside(p: np.ndarray, region: Region) -> bool:
    return bool(region[0] <= p[0] <= region[2] and region[1] <= p[1] <= region[3])
