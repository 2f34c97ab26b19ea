"""Roundabout path to a point and its length, Eqs. (4.11)-(4.15).

The roundabout path (Fig. 4.3a) first turns *away* from the target on a circle
of radius ``R`` tangent to the velocity, goes round until the tangent from the
circle points at the target, then flies straight to it. Unlike the shortest
Dubins path, its length grows continuously with ``R``, so any arrival time at
or after the minimum-radius one can be met by widening the turn (4.3).

Conventions
-----------
SI units (m, s, rad); headings counter-clockwise from +x. In the UAV's own
frame (origin at the UAV, +x along the heading) let the target be at
``(a, b)``.

* Case (a), ``b < 0`` (target on the right): counter-clockwise turn, centre
  ``c = p + R (-sin psi, cos psi)`` (Eq. 4.11).
* Case (b), ``b > 0`` (target on the left): clockwise turn, centre
  ``c = p + R (sin psi, -cos psi)`` (Eq. 4.12).
* Dead ahead, ``a > 0`` and ``|b| <= ahead_tol * |T - p|`` (default
  ``AHEAD_TOL = 1e-9``, so that a target placed on the heading line with
  floating-point arithmetic counts as on it): no turn, the path is the
  straight segment (arc 0). Otherwise ``b = 0`` (dead astern): case (a).

With ``d = |T - c|``, ``theta1 = arccos(R / d)`` and ``theta3`` the bearing of
``T - c`` (Eq. 4.13), the straight leg is ``R tan(theta1) = sqrt(d^2 - R^2)``
and the arc swept is

* case (a): ``mod(theta3 - theta1 - psi + pi/2, 2 pi)``,
* case (b): ``mod(psi + pi/2 - theta3 - theta1, 2 pi)``.

These are Eqs. (4.14)/(4.15) in this package's angle convention (the printed
equations measure the angles in the opposite sense, ``theta2 = pi/2 - psi``;
negating ``psi`` and ``theta3`` turns one form into the other, modulo 2 pi).
Off the heading line the arc lies in ``(pi, 2 pi)``; the path length is
``R * arc + sqrt(d^2 - R^2)`` and the ETA is that over the speed (Eq. 4.14).
Since the centre sits on the side away from the target, ``d >= R`` always, so
the path exists for every radius and every target.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from desim.jit import kernel

_TWO_PI = 2.0 * math.pi
#: Lateral offset, relative to the distance, below which a target ahead is dead ahead.
AHEAD_TOL = 1e-9


class RoundaboutPath(NamedTuple):
    """Geometry of a roundabout path; every field broadcasts like the inputs.

    Attributes
    ----------
    turn : ndarray of int
        +1 counter-clockwise (case a), -1 clockwise (case b), 0 straight.
    center : ndarray, shape (..., 2), m
        Centre of the turning circle, Eqs. (4.11)/(4.12).
    arc : ndarray, rad
        Angle swept on the circle, in ``[0, 2 pi]``.
    straight : ndarray, m
        Length of the final straight leg, ``R tan(theta1)``.
    length : ndarray, m
        ``radius * arc + straight``.
    tangent_point : ndarray, shape (..., 2), m
        Where the path leaves the circle.
    exit_heading : ndarray, rad
        Heading on the straight leg (and at the target), wrapped to ``[-pi, pi)``.
    """

    turn: np.ndarray
    center: np.ndarray
    arc: np.ndarray
    straight: np.ndarray
    length: np.ndarray
    tangent_point: np.ndarray
    exit_heading: np.ndarray


def roundabout_path(
    position: np.ndarray,
    heading: np.ndarray | float,
    radius: np.ndarray | float,
    target: np.ndarray,
    *,
    loop_ahead: np.ndarray | bool = False,
    ahead_tol: float = AHEAD_TOL,
) -> RoundaboutPath:
    """Roundabout path from a pose to a point, Eqs. (4.11)-(4.15).

    Parameters
    ----------
    position : array_like, shape (..., 2), m
        UAV position ``(x_i, y_i)``.
    heading : array_like, shape (...), rad
        UAV heading ``psi_i``, counter-clockwise from +x.
    radius : array_like, shape (...), m
        Turn radius ``R > 0``.
    target : array_like, shape (..., 2), m
        Target position ``(x_T, y_T)``.
    loop_ahead : array_like of bool, shape (...), optional
        For a target exactly dead ahead (or at the UAV's position), go once
        round a counter-clockwise circle (arc ``2 pi``) before flying straight.
        This is the limit of the path as the target approaches the heading
        line from either side, so with it the length is continuous in the
        target position (except at the UAV's position) and every longer time
        is reachable by widening the turn. The simultaneous-strike planner uses
        it to lengthen a dead-ahead path, the interception search to follow a
        moving target across the heading line.
    ahead_tol : float
        Lateral offset over distance below which a target ahead counts as
        dead ahead.

    Returns
    -------
    RoundaboutPath
        Broadcast over the leading axes of all inputs.
    """
    p = np.asarray(position, dtype=float)
    t = np.asarray(target, dtype=float)
    psi = np.asarray(heading, dtype=float)
    R = np.asarray(radius, dtype=float)
    if np.any(R <= 0.0):
        raise ValueError("turn radius must be positive")
    shape = np.broadcast_shapes(p.shape[:-1], t.shape[:-1], psi.shape, R.shape,
                                np.shape(loop_ahead))

    def flat(x: np.ndarray, trail: tuple[int, ...] = ()) -> np.ndarray:
        full = (*shape, *trail)
        if x.shape != full:
            x = np.broadcast_to(x, full)
        return np.ascontiguousarray(x).reshape((-1, *trail))

    out = _roundabout(flat(p, (2,)), flat(psi), flat(R), flat(t, (2,)),
                      flat(np.asarray(loop_ahead, dtype=bool)), float(ahead_tol))
    turn, center, arc, straight, length, tangent, exit_heading = (
        x.reshape((*shape, *x.shape[1:])) for x in out)
    return RoundaboutPath(turn, center, arc, straight, length, tangent, exit_heading)


@kernel
def _roundabout(p, psi, R, t, loop, ahead_tol):  # pragma: no cover - compiled
    """:func:`roundabout_path` over flat inputs (compiled loop)."""
    n = psi.size
    turn = np.empty(n, dtype=np.int64)
    center = np.empty((n, 2))
    arc = np.empty(n)
    straight = np.empty(n)
    length = np.empty(n)
    tangent = np.empty((n, 2))
    exit_heading = np.empty(n)
    for k in range(n):
        tr, cx, cy, sweep, st, qx, qy, ex = _roundabout_one(
            p[k, 0], p[k, 1], psi[k], R[k], t[k, 0], t[k, 1], loop[k], ahead_tol)
        turn[k] = tr
        center[k, 0], center[k, 1] = cx, cy
        arc[k] = sweep
        straight[k] = st
        length[k] = R[k] * sweep + st
        tangent[k, 0], tangent[k, 1] = qx, qy
        exit_heading[k] = ex
    return turn, center, arc, straight, length, tangent, exit_heading


@kernel
def _roundabout_one(px, py, psi, r, tx, ty, loop, ahead_tol):  # pragma: no cover - compiled
    """One roundabout path: ``(turn, centre x, centre y, arc, straight, tangent x,
    tangent y, exit heading)``."""
    half_pi = 0.5 * math.pi
    c, s = math.cos(psi), math.sin(psi)
    dx, dy = tx - px, ty - py
    a = c * dx + s * dy  # along the heading
    b = -s * dx + c * dy  # to the left of the heading
    ahead = a > 0.0 and abs(b) <= ahead_tol * math.hypot(a, b)
    if ahead:
        b = 0.0
    tr = -1 if b > 0.0 else 1  # case (b) clockwise, else case (a)
    # in the UAV frame the centre is at (0, tr R); mirror case (b) onto case (a)
    bm = b if tr == 1 else -b  # <= 0: target on the right
    # d^2 - R^2 = a^2 + bm (bm - 2R) >= 0 without cancellation, and
    # theta1 = arccos(R / d) = arctan(straight / R), accurate near the circle
    st = math.sqrt(max(a * a + bm * (bm - 2.0 * r), 0.0))
    theta1 = math.atan2(st, r)
    sweep = (math.atan2(bm - r, a) - theta1 + half_pi) % _TWO_PI
    # off the heading line the arc lies in (pi, 2 pi); near 0 is round-off of 2 pi
    if sweep < half_pi:
        sweep += _TWO_PI
    sweep = min(sweep, _TWO_PI)
    if ahead:
        st = a
        sweep = _TWO_PI if loop else 0.0
        if not loop:
            tr = 0
    if dx == 0.0 and dy == 0.0:  # at the target
        sweep = _TWO_PI if loop else 0.0
        st = 0.0
        if not loop:
            tr = 0
    sg = 1.0 if tr == 0 else float(tr)
    nx, ny = -s * sg, c * sg  # unit vector from the UAV to the centre
    cx, cy = px + r * nx, py + r * ny
    if tr == 0:
        qx, qy = px, py
    else:
        phit = math.atan2(-ny, -nx) + sg * sweep  # UAV's angle from the centre, swept
        qx, qy = cx + r * math.cos(phit), cy + r * math.sin(phit)
    ex = (psi + sg * sweep + math.pi) % _TWO_PI - math.pi
    return tr, cx, cy, sweep, st, qx, qy, ex


def roundabout_length(
    position: np.ndarray,
    heading: np.ndarray | float,
    radius: np.ndarray | float,
    target: np.ndarray,
) -> np.ndarray:
    """Length of the roundabout path, m (the numerator of Eqs. 4.14/4.15).

    Parameters are as in :func:`roundabout_path`.
    """
    return roundabout_path(position, heading, radius, target).length


def roundabout_eta(
    position: np.ndarray,
    heading: np.ndarray | float,
    speed: np.ndarray | float,
    radius: np.ndarray | float,
    target: np.ndarray,
    *,
    loop_ahead: np.ndarray | bool = False,
) -> np.ndarray:
    """Earliest time of arrival along the roundabout path, s, Eqs. (4.14)/(4.15).

    Parameters
    ----------
    position : array_like, shape (..., 2), m
    heading : array_like, shape (...), rad
        Counter-clockwise from +x.
    speed : array_like, shape (...), m/s
        Constant ground speed ``V_i > 0``.
    radius : array_like, shape (...), m
        Turn radius (the minimum turn radius gives the ETA a UAV proposes).
    target : array_like, shape (..., 2), m
    loop_ahead : array_like of bool, shape (...), optional
        As in :func:`roundabout_path`.

    Returns
    -------
    ndarray, shape (...), s
        Path length over speed. Continuous and non-decreasing in ``radius``
        (strictly increasing unless the target is dead ahead, where it is the
        straight-line time ``|T - p| / V``).

    Examples
    --------
    >>> float(roundabout_eta([0.0, 0.0], 0.0, 10.0, 50.0, [1000.0, 0.0]))
    100.0
    """
    v = np.asarray(speed, dtype=float)
    if np.any(v <= 0.0):
        raise ValueError("speed must be positive")
    if (v.ndim == 0 and np.ndim(heading) == 0 and np.ndim(radius) == 0
            and np.ndim(loop_ahead) == 0 and np.shape(position) == (2,)
            and np.shape(target) == (2,)):  # one path: skip the array machinery
        r = float(radius)
        if r <= 0.0:
            raise ValueError("turn radius must be positive")
        px, py = np.asarray(position, dtype=float).tolist()
        tx, ty = np.asarray(target, dtype=float).tolist()
        path = _roundabout_one(px, py, float(heading), r, tx, ty, bool(loop_ahead), AHEAD_TOL)
        return np.float64((r * path[3] + path[4]) / float(v))
    return roundabout_path(position, heading, radius, target, loop_ahead=loop_ahead).length / v


class Pose(NamedTuple):
    """A point on a path: position (..., 2) in m and heading in rad."""

    position: np.ndarray
    heading: np.ndarray


def roundabout_pose(
    position: np.ndarray,
    heading: np.ndarray | float,
    radius: np.ndarray | float,
    target: np.ndarray,
    distance: np.ndarray | float,
    *,
    loop_ahead: np.ndarray | bool = False,
) -> Pose:
    """Pose after flying ``distance`` metres along the roundabout path.

    Parameters
    ----------
    position, heading, radius, target, loop_ahead
        As in :func:`roundabout_path`.
    distance : array_like, shape (...), m
        Distance flown from the start; clipped to ``[0, length]`` (beyond the
        end the pose stays at the target with the exit heading).

    Returns
    -------
    Pose
        Position (..., 2) in m and heading in rad (wrapped to ``[-pi, pi)``).
    """
    path = roundabout_path(position, heading, radius, target, loop_ahead=loop_ahead)
    p = np.broadcast_to(np.asarray(position, dtype=float), path.center.shape)
    psi = np.broadcast_to(np.asarray(heading, dtype=float), path.arc.shape)
    R = np.broadcast_to(np.asarray(radius, dtype=float), path.arc.shape)
    s = np.clip(np.asarray(distance, dtype=float), 0.0, path.length)
    on_arc = s < R * path.arc
    sign = np.where(path.turn == 0, 1.0, path.turn.astype(float))
    swept = np.where(on_arc, s / R, path.arc)
    phi0 = np.arctan2(p[..., 1] - path.center[..., 1], p[..., 0] - path.center[..., 0])
    phi = phi0 + sign * swept
    arc_pos = np.stack([path.center[..., 0] + R * np.cos(phi),
                        path.center[..., 1] + R * np.sin(phi)], axis=-1)
    rest = np.maximum(s - R * path.arc, 0.0)
    hx, hy = np.cos(path.exit_heading), np.sin(path.exit_heading)
    line_pos = np.stack([path.tangent_point[..., 0] + rest * hx,
                         path.tangent_point[..., 1] + rest * hy], axis=-1)
    pos = np.where(on_arc[..., None], arc_pos, line_pos)
    hdg = np.where(on_arc, psi + sign * swept, path.exit_heading)
    return Pose(pos, np.mod(hdg + np.pi, _TWO_PI) - np.pi)
