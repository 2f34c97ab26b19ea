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
* ``tau_U - tau_T`` need not be monotone along the track (the roundabout path
  jumps by a full turn as the target crosses the UAV's heading line), so a
  bisection on the whole segment may find a later crossing. The track is first
  sampled at ``scan`` equal steps and the bisection starts from the first
  sampled step where interception becomes possible.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from agents.strike.roundabout import roundabout_eta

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
        Minimum-radius roundabout time of the UAV to ``point`` (``<= time`` up
        to the tolerance); the ETA the UAV proposes.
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
    p = np.asarray(position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    lo = np.array(region[:2], dtype=float)
    hi = np.array(region[2:], dtype=float)
    if np.any(hi <= lo):
        raise ValueError(f"region {region} must be (x_min, y_min, x_max, y_max) with max > min")
    if np.any(p < lo) or np.any(p > hi):
        return 0.0
    t = np.inf
    for k in range(2):
        if v[k] > 0.0:
            t = min(t, (hi[k] - p[k]) / v[k])
        elif v[k] < 0.0:
            t = min(t, (lo[k] - p[k]) / v[k])
    return float(t)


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

    def tau_u(points: np.ndarray) -> np.ndarray:
        return roundabout_eta(g, uav_heading, uav_speed, min_radius, points)

    if not _inside(i0, region):
        return None
    t_exit = region_exit(i0, v, region)
    if not np.isfinite(t_exit):
        e = float(tau_u(i0))
        return Interception(i0.copy(), e, e, np.inf)
    if t_exit <= 0.0:
        return None

    times = np.linspace(0.0, t_exit, scan + 1)
    gap = tau_u(i0 + times[:, None] * v) - times
    hits = np.flatnonzero(gap <= 0.0)
    if hits.size == 0:
        return None
    k = int(hits[0])
    if k == 0:
        return Interception(i0.copy(), 0.0, float(gap[0]), t_exit)

    # Algorithm 5.1 on the bracket [I(t_{k-1}), I(t_k)], with times along the track.
    speed_t = float(np.hypot(*v))
    near, far = times[k - 1], times[k]
    while (far - near) * speed_t >= tol:
        mid = 0.5 * (near + far)
        if tau_u(i0 + mid * v) < mid:
            far = mid
        else:
            near = mid
    t_hit = 0.5 * (near + far)
    point = i0 + t_hit * v
    return Interception(point, float(t_hit), float(tau_u(point)), t_exit)


def _inside(p: np.ndarray, region: Region) -> bool:
    return bool(region[0] <= p[0] <= region[2] and region[1] <= p[1] <= region[3])
