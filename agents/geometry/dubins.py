"""Length of the shortest turn-then-straight path to a point (Eqs. 6.7-6.12).

A UAV at ``p`` with heading ``psi`` turns on the minimum-radius circle tangent
to its velocity on the side of the target, until the tangent from the circle
points at the target, then flies straight to it (Fig. 6.1). This is the
Dubins path with a free terminal heading, the path Algorithm 2.2 flies.

Conventions
-----------
SI units (m, rad); headings counter-clockwise from +x. Target on the left
(case a of Fig. 6.1): counter-clockwise turn about ``c = p + R (-sin psi, cos
psi)`` (Eq. 6.7), arc ``mod(theta1 - theta2 - psi + pi/2, 2 pi)``. Target on
the right (case b): clockwise turn about ``c = p + R (sin psi, -cos psi)``
(Eq. 6.8), arc ``mod(psi + pi/2 - theta1 - theta2, 2 pi)``. Here ``theta1`` is
the bearing of ``T - c`` and ``theta2 = arccos(R / |T - c|)`` (Eqs. 6.9-6.10);
the length is ``R * arc + sqrt(|T - c|^2 - R^2)`` (Eqs. 6.11-6.12, before the
division by the speed that makes it an ETA).

The thesis assumes the target far enough away that it is outside that circle.
When it is inside (closer than the circle allows), the path turns the other
way instead, on the circle away from the target, which always has the target
outside it, as homing does (C- of Fig. 2.5(b)). A target dead ahead (lateral
offset within ``AHEAD_TOL`` of the distance) has arc 0.
"""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi
#: Lateral offset, relative to the distance, below which a target ahead is dead ahead.
AHEAD_TOL = 1e-9


def turn_straight_length(
    pos: np.ndarray, heading: np.ndarray, target: np.ndarray, r_min: np.ndarray,
    *, side: np.ndarray | None = None, tolerance: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Length of the turn-then-straight path to ``target`` and the sense of its turn.

    Parameters
    ----------
    pos : ndarray, shape (n, 2+), m
    heading : ndarray, shape (n,), rad
    target : ndarray, shape (n, 2+) or (2+,), m
    r_min : ndarray or float, m
        Turn radius.
    side : ndarray of int, optional
        Force the sense of the turn (+1 counter-clockwise, -1 clockwise) instead
        of the target's side; a circle that contains the target then gives
        ``inf``.
    tolerance : float or ndarray, m
        (One per row, or one for all.) A target less than this far inside a
        circle counts as on it: the path
        then goes round that circle and passes the target within
        ``tolerance`` (for a UAV that arrives within that distance). 0: the
        exact rule.

    Returns
    -------
    length : ndarray, shape (n,), m
    turn : ndarray of int, shape (n,)
        +1 counter-clockwise, -1 clockwise, 0 straight.
    """
    pos = np.asarray(pos, dtype=float)
    x, y = pos[:, 0], pos[:, 1]
    target = np.asarray(target, dtype=float)
    tx, ty = target[..., 0], target[..., 1]
    psi = np.asarray(heading, dtype=float)
    R = np.broadcast_to(np.asarray(r_min, dtype=float), psi.shape)
    c, s = np.cos(psi), np.sin(psi)
    dx, dy = tx - x, ty - y
    lateral = c * dy - s * dx  # > 0: target on the left
    dist = np.hypot(dx, dy)
    ahead = (np.abs(lateral) <= AHEAD_TOL * dist) & (c * dx + s * dy > 0)
    turn = np.where(lateral > 0, 1, -1) if side is None else np.asarray(side)
    # circle on the target's side; the other side when the target is inside it
    inside = np.hypot(x - turn * R * s - tx, y + turn * R * c - ty) < R - tolerance
    if side is None:
        turn = np.where(inside, -turn, turn)
    xc, yc = x - turn * R * s, y + turn * R * c
    d = np.hypot(tx - xc, ty - yc)
    theta1 = np.arctan2(ty - yc, tx - xc)
    theta2 = np.arccos(np.clip(R / np.where(d > 0, d, 1.0), -1.0, 1.0))
    arc = np.where(turn > 0, np.mod(theta1 - theta2 - psi + 0.5 * math.pi, _TWO_PI),
                   np.mod(psi + 0.5 * math.pi - theta1 - theta2, _TWO_PI))
    arc = np.where(arc >= _TWO_PI - 1e-9, 0.0, arc)  # a full turn is rounding of none
    straight = np.sqrt(np.maximum(d * d - R * R, 0.0))
    length = np.where(ahead, dist, R * arc + straight)
    if side is not None:
        length = np.where(inside & ~ahead, np.inf, length)
    return length, np.where(ahead, 0, turn).astype(np.int64)


__all__ = ["AHEAD_TOL", "turn_straight_length"]
