"""Homing to a destination by the Dubins path with free terminal heading.

Algorithm 2.2 and Step 5 of 2.4.1 (planar), Step 7 of 2.4.2 (in space), as
compiled loops over the fleet (:mod:`desim.jit`).

The planar law takes the bearing to the destination from the C library's
``atan2`` inside the kernel. That is what NumPy's ``arctan2`` gives once
:mod:`desim.simd` has kept NumPy off its AVX-512 routines (whose last bit can
differ), so planar trajectories stay exactly those of the array code this
replaced (and of the Ch. 2 tables in docs/RESULTS.md). The law in space uses only the C
library (``acos``, ``sin``, ``cos``, ``hypot``) and sums in a fixed order, so a
UAV's command does not depend on how many other UAVs share the call (MODEL.md,
"Determinism and the compiled kernels").
"""

from __future__ import annotations

import math

import numpy as np

from desim.agents.behaviours.priority import PRIORITY
from desim.context import TickContext
from desim.fleet import MODE_HOMING
from desim.jit import kernel


def dubins_heading_change(
    pos: np.ndarray,
    heading: np.ndarray,
    dest: np.ndarray,
    r_min: np.ndarray,
    turn_rate_max: np.ndarray,
    dt: float,
    gain: float = 1.0,
    tolerance: float = 0.0,
) -> np.ndarray:
    """Heading change over one step that follows the free-terminal Dubins path.

    Step 5 of 2.4.1: turn at the maximum rate along ``C+`` (the minimum-radius
    circle tangent to the velocity on the side of the destination), or along
    ``C-`` when the destination lies strictly inside ``C+`` (Fig. 2.5(b)).
    Within one step of the desired heading a proportional law
    ``Delta psi = gain (psi_d - psi) dt`` takes over (the thesis uses gain 1
    and a band of 1e-6 rad; a band of one step of turn avoids chattering at
    ``dt = 1 s`` - docs/MODEL.md).

    Parameters
    ----------
    pos : ndarray, shape (n, 2+), m
    heading : ndarray, shape (n,), rad
    dest : ndarray, shape (n, 2+), m
    r_min : ndarray, shape (n,), m
    turn_rate_max : ndarray, shape (n,), rad/s
    dt : float, s
    gain : float, 1/s
        Gain of the proportional law near the desired heading.
    tolerance : float, m
        A destination less than this inside ``C+`` counts as on it
        (:class:`Homing`).

    Returns
    -------
    ndarray, shape (n,), rad
        Heading change over ``dt``, ``|.| <= turn_rate_max * dt``.
    """
    pos, dest = _f64(pos), _f64(dest)
    heading = _f64(heading)
    n = heading.size
    r_min = _f64(np.broadcast_to(r_min, (n,)))
    wmax = _f64(np.broadcast_to(turn_rate_max, (n,)))
    dpsi = np.empty(n)
    accel = np.zeros((n, 3))
    active = np.ones(n, dtype=np.bool_)
    _home_planar(pos, dest, heading, np.zeros(n), r_min, wmax, np.arange(n),
                 float(dt), float(gain), dpsi, accel, active, float(tolerance))
    return dpsi


def dubins_accel_3d(
    pos: np.ndarray,
    vel: np.ndarray,
    dest: np.ndarray,
    r_min: np.ndarray,
    turn_rate_max: np.ndarray,
    dt: float,
    gain: float = 1.0,
    tolerance: float = 0.0,
) -> np.ndarray:
    """Acceleration that follows the Dubins path in the plane of velocity and destination.

    Step 7 of 2.4.2: in the plane through the UAV, its velocity and the
    destination, with x along ``d = p_t - p``, the heading is
    ``psi = arccos(v . d / (|v| |d|))`` (computed as ``atan2(|d_perp|, v . d / |v|)``,
    which keeps its precision near dead ahead) and C+ is centred at
    ``(Rmin sin psi, -Rmin cos psi)``. The UAV turns at ``V^2 / Rmin`` toward the
    destination (along ``d_perp``, the part of ``d`` normal to ``v``) unless the
    destination lies strictly inside C+, when it turns away (C-). Within one
    step of turn of the destination's direction the proportional law of
    :func:`dubins_heading_change` applies. (The thesis writes the C+ test as
    ``|(x_c, y_c - |d|)| > Rmin``; the destination is at ``(|d|, 0)``, so the
    distance ``|(x_c - |d|, y_c)|`` is used.) For planar motion this is the
    2-D law.

    Parameters
    ----------
    pos, vel, dest : ndarray, shape (n, 3)
        m, m/s, m.
    r_min : ndarray, m
    turn_rate_max : ndarray, rad/s
    dt : float, s
    gain : float, 1/s
    tolerance : float, m
        A destination less than this inside C+ counts as on it (:class:`Homing`).

    Returns
    -------
    ndarray, shape (n, 3), m/s^2
    """
    pos, vel, dest = _f64(pos), _f64(vel), _f64(dest)
    n = pos.shape[0]
    accel = np.zeros((n, 3))
    active = np.ones(n, dtype=np.bool_)
    _home_3d(pos, vel, dest, _f64(np.broadcast_to(r_min, (n,))),
             _f64(np.broadcast_to(turn_rate_max, (n,))), np.arange(n), float(dt),
             float(gain), accel, active, float(tolerance))
    return accel


def _f64(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


@kernel
def _home_planar(pos, dest, heading, speed, r_min, wmax, slots, dt, gain,
                 dpsi, accel, active, tol):  # pragma: no cover - compiled
    """Step 5 of 2.4.1 for ``slots`` of the arrays.

    The bearing of the destination is ``math.atan2(dy, dx)``, the C library's,
    as NumPy's ``arctan2`` (:mod:`desim.simd`).

    Writes, per row ``k``: the heading change ``dpsi[k]``, the lateral
    acceleration ``speed * dpsi / dt`` along the left normal ``accel[k]``
    and ``active[k]`` (False, and nothing else, where the destination is NaN).
    """
    two_pi = 2.0 * math.pi
    for k in range(slots.size):
        s = slots[k]
        tx = dest[s, 0]
        if tx != tx:  # no destination
            active[k] = False
            dpsi[k] = 0.0
            accel[k, 0] = 0.0
            accel[k, 1] = 0.0
            accel[k, 2] = 0.0
            continue
        active[k] = True
        ty = dest[s, 1]
        x = pos[s, 0]
        y = pos[s, 1]
        dx = tx - x
        dy = ty - y
        psi = heading[s]
        c = math.cos(psi)
        sn = math.sin(psi)
        step = wmax[s] * dt
        err = (math.atan2(dy, dx) - psi + math.pi) % two_pi - math.pi
        D = 1.0 if (c * dy - sn * dx) > 0.0 else -1.0  # C+ on the left
        xc = x - D * r_min[s] * sn
        yc = y + D * r_min[s] * c
        inside = math.hypot(xc - tx, yc - ty) <= r_min[s] - tol
        if abs(err) <= step:
            d = min(max(gain * err * dt, -step), step)
        else:
            d = (-D if inside else D) * step
        dpsi[k] = d
        a = speed[s] * d / dt
        accel[k, 0] = -sn * a
        accel[k, 1] = c * a
        accel[k, 2] = 0.0


@kernel
def _home_3d(pos, vel, dest, r_min, wmax, slots, dt, gain, accel, active,
             tol):  # pragma: no cover - compiled
    """Step 7 of 2.4.2 for ``slots`` of the arrays, into ``accel`` and ``active``."""
    for k in range(slots.size):
        s = slots[k]
        accel[k, 0] = 0.0
        accel[k, 1] = 0.0
        accel[k, 2] = 0.0
        if dest[s, 0] != dest[s, 0]:  # no destination
            active[k] = False
            continue
        active[k] = True
        d0 = dest[s, 0] - pos[s, 0]
        d1 = dest[s, 1] - pos[s, 1]
        d2 = dest[s, 2] - pos[s, 2]
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        v0 = vel[s, 0]
        v1 = vel[s, 1]
        v2 = vel[s, 2]
        V = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        if V > 0.0:
            u0 = v0 / V
            u1 = v1 / V
            u2 = v2 / V
        else:
            u0 = v0
            u1 = v1
            u2 = v2
        along = d0 * u0 + d1 * u1 + d2 * u2
        p0 = d0 - along * u0
        p1 = d1 - along * u1
        p2 = d2 - along * u2
        pn = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
        # the angle between v and d: atan2 of the normal and along parts keeps every
        # digit near dead ahead and behind, where acos(along / dist) keeps half of them
        psi = math.atan2(pn, along)
        if pn <= 1e-9 * max(dist, 1.0):
            # destination dead ahead or behind: the horizontal normal z x u
            p0 = -u1
            p1 = u0
            p2 = 0.0
            pn = math.sqrt(p0 * p0 + p1 * p1)
            if pn <= 1e-12:  # flying vertically
                p0 = 1.0
                p1 = 0.0
                pn = 1.0
        w = wmax[s]
        rm = r_min[s]
        xc = rm * math.sin(psi)
        yc = -rm * math.cos(psi)
        # frame: x along d, heading psi above the x axis; C+ (turning toward the
        # axis) is centred on the right of the velocity; the destination is at (dist, 0)
        if psi <= w * dt and along > 0.0:
            rate = min(gain * psi, w)
        elif math.hypot(xc - dist, yc) <= rm - tol:
            rate = -w
        else:
            rate = w
        g = V * rate / pn
        accel[k, 0] = p0 * g
        accel[k, 1] = p1 * g
        accel[k, 2] = p2 * g


class Homing:
    """Fly to ``fleet.dest`` along the Dubins path (Algorithm 2.2).

    Active for every UAV that has a destination. The command is the lateral
    acceleration ``V * Delta psi / dt`` along the left normal of the velocity.

    Parameters
    ----------
    gain : float, 1/s
        Proportional gain near the desired heading (thesis: 1).
    planar : bool
        True: the heading law of Step 5 of 2.4.1 (horizontal plane). False: the
        3-D law of Step 7 of 2.4.2, in the plane of velocity and destination.
    tolerance : float, m
        A destination less than this inside the near turning circle C+ counts
        as on it, so the UAV keeps turning toward it. With 0 (the thesis'
        "strictly inside") a destination on the boundary of C+ is drifted
        across it and back by the discrete step, the choice of circle flips
        every tick, and the UAV circles the destination at about ``2 Rmin``
        (a sliding orbit) until the geometry happens to let it out. Following
        C+ with the destination up to the arrival radius inside passes within
        the arrival radius of it, so the arrival radius is the natural value.
    """

    name = "homing"
    priority = PRIORITY["homing"]
    mode = MODE_HOMING

    def __init__(self, gain: float = 1.0, *, planar: bool = True,
                 tolerance: float = 0.0) -> None:
        if not tolerance >= 0:
            raise ValueError("tolerance must be non-negative")
        self.gain = float(gain)
        self.planar = bool(planar)
        self.tolerance = float(tolerance)

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands for ``rows``."""
        f = ctx.fleet
        s = np.ascontiguousarray(ctx.slots[rows], dtype=np.int64)
        accel = np.empty((s.size, 3))
        active = np.empty(s.size, dtype=np.bool_)
        if self.planar:
            _home_planar(f.pos, f.dest, f.heading, f.speed, ctx.r_min, f.turn_rate_max, s,
                         ctx.dt, self.gain, np.empty(s.size), accel, active, self.tolerance)
        else:
            _home_3d(f.pos, f.vel, f.dest, ctx.r_min, f.turn_rate_max, s, ctx.dt, self.gain,
                     accel, active, self.tolerance)
        return accel, active
