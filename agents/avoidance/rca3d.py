"""RCA-3D-O and RCA-3D-I: reactive collision avoidance in space (2.3.2, 2.4.2-2.4.3).

Both use the *collision plane* of UAV i against its most imminent threat j: the
plane through i, j and j's velocity, with normal ``n = v_j x (p_j - p_i)``
(Step 4 of 2.4.2). RCA-3D-O pulls i out of that plane; RCA-3D-I runs the
RCA-2D rule inside it. Threat selection (Steps 1-3) is shared with RCA-2D but
uses the full 3-D zero-effort miss (Eq. 2.16).
"""

from __future__ import annotations

import numpy as np

from agents.avoidance.base import AvoidanceResult, OwnState, ReactiveLaw, most_imminent
from agents.avoidance.rca2d import turn_radius
from agents.geometry.vectors import cross, norm
from agents.sensing import Sensed

_TINY = 1e-9


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors of the rows of ``v`` and their norms (zero rows stay zero)."""
    n = norm(v)
    return v / np.where(n > 0, n, 1.0)[:, None], n


def collision_plane_normal(vj: np.ndarray, dp: np.ndarray, vi: np.ndarray) -> np.ndarray:
    """Unit normal of the collision plane, Step 4 of 2.4.2: ``n = v_j x (p_j - p_i)``.

    Parameters
    ----------
    vj : ndarray, shape (n, 3), m/s
        Velocity of the threat.
    dp : ndarray, shape (n, 3), m
        ``p_j - p_i``.
    vi : ndarray, shape (n, 3), m/s
        Own velocity (used only where the plane is undefined).

    Returns
    -------
    ndarray, shape (n, 3)
        Unit normal. Where ``v_j`` is parallel to the line of sight (an exact
        head-on or tail chase) every plane through the LOS is a collision
        plane; the one through the LOS and the vertical's normal is taken then
        (for level flight: the horizontal plane, normal +z), or the one through
        the LOS and ``v_i`` when the LOS is vertical.
    """
    n = cross(vj, dp)
    u, size = _unit(n)
    scale = norm(vj) * norm(dp)
    bad = size <= _TINY * np.maximum(scale, 1.0)
    if bad.any():
        d, _ = _unit(dp[bad])
        z = np.array([0.0, 0.0, 1.0])
        alt = z - (d @ z)[:, None] * d  # vertical, made normal to the LOS
        alt_u, alt_n = _unit(alt)
        vertical_los = alt_n <= _TINY
        if vertical_los.any():
            w = cross(vi[bad][vertical_los], d[vertical_los])
            alt_u[vertical_los] = _unit(w)[0]
        u[bad] = alt_u
    return u


def _perp(a: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Part of the rows of ``a`` normal to the unit rows of ``u``."""
    return a - np.einsum("ij,ij->i", a, u)[:, None] * u


def out_of_plane(vi: np.ndarray, vj: np.ndarray, dp: np.ndarray, *,
                 split_ties: bool = False) -> np.ndarray:
    """Unit command direction of RCA-3D-O, Steps 4-6 of 2.4.2.

    With ``n = v_j x (p_j - p_i)`` and ``a`` the part of ``n`` normal to ``v_i``:
    ``+a_hat`` when ``n . v_i > 0``, ``-a_hat`` otherwise. Where ``n`` is parallel
    to ``v_i`` (no normal part) the vertical normal to ``v_i`` is used for ``a``.

    Parameters
    ----------
    vi, vj : ndarray, shape (n, 3), m/s
        Own and threat velocities.
    dp : ndarray, shape (n, 3), m
        ``p_j - p_i``.
    split_ties : bool
        Where the printed sign test ties (``n . v_i`` zero to rounding, which is
        every planar engagement: ``n`` is vertical and ``v_i`` level), send the
        two UAVs of the pair opposite ways instead of both along ``-a``: the one
        with its threat to the west (``dp_x < 0``; north-south pairs: to the
        south) takes ``+a``. ``dp`` is antisymmetric in the pair, so the partner
        takes ``-a``. Not in the thesis (see :class:`RCA3DOSplit`).

    Returns
    -------
    ndarray, shape (n, 3)
        Unit vectors normal to ``v_i``.
    """
    n = collision_plane_normal(vj, dp, vi)
    ui, _ = _unit(vi)
    a, a_norm = _unit(_perp(n, ui))
    flat = a_norm <= _TINY
    if flat.any():
        z = np.broadcast_to([0.0, 0.0, 1.0], ui[flat].shape)
        a[flat] = _unit(_perp(z, ui[flat]))[0]
    nv = np.einsum("ij,ij->i", n, vi)
    sign = np.where(nv > 0.0, 1.0, -1.0)
    if split_ties:
        tie = np.abs(nv) <= _TINY * np.maximum(norm(vi), 1.0)
        if tie.any():
            side = np.where(dp[tie, 0] != 0.0, dp[tie, 0], dp[tie, 1])
            sign[tie] = np.where(side < 0.0, 1.0, -1.0)
    return a * sign[:, None]


def in_plane(vi: np.ndarray, vj: np.ndarray, dp: np.ndarray) -> np.ndarray:
    """Unit command direction of RCA-3D-I, Steps 4-8 of 2.4.3.

    The own velocity is projected on the collision plane, ``v_ic = v_i -
    (n . v_i) n``; the LOS rate in the plane is taken about the plane normal,
    ``theta_dot = ((p_j - p_i) x (v_j - v_ic)) . n / |p_j - p_i|^2``; the
    direction is ``+(v_ic_hat x n)`` (a clockwise turn about ``n``) when
    ``theta_dot >= 0`` and the opposite otherwise.

    Notes
    -----
    Step 6 of 2.4.3 writes the LOS rate as a vector and Step 8 branches on its
    sign; the sign is taken about ``n`` and oriented so that for a planar
    engagement (``n`` vertical) the command is exactly RCA-2D's, which the
    thesis calls the limiting case of this algorithm (2.1.2). The direction is
    normal to both ``v_ic`` and ``v_i``.
    """
    n = collision_plane_normal(vj, dp, vi)
    vic = _perp(vi, n)
    rate = np.einsum("ij,ij->i", cross(dp, vj - vic), n)
    side, side_norm = _unit(cross(vic, n))
    flat = side_norm <= _TINY
    if flat.any():  # v_i normal to the plane: no in-plane velocity; turn about the LOS
        side[flat] = _unit(cross(vi[flat], dp[flat]))[0]
    # as RCA-2D: a rate within rounding of zero (head-on) counts as zero
    scale = norm(dp) * norm(vj - vic)
    sign = np.where(rate >= -1e-12 * scale, 1.0, -1.0)
    return side * sign[:, None]


class CollisionPlaneLaw(ReactiveLaw):
    """A 3-D reactive law: the threat of Algorithm 2.1, a direction, and ``V^2/R``.

    Parameters
    ----------
    r_des : float, m
        Desired separation.
    lam : float
        Gain of Eq. (2.8), on the 3-D ZEM.
    """

    name = "rca3d"
    direction = staticmethod(out_of_plane)

    def decide(self, own: OwnState, sensed: Sensed, dt: float) -> AvoidanceResult:
        """Commands for every UAV in ``own`` against its most imminent threat."""
        th = most_imminent(own, sensed, self.r_des, planar=False)
        result = AvoidanceResult.idle(own.speed.size)
        if th.rows.size == 0:
            return result
        rows = th.rows
        V = own.speed[rows]
        R = turn_radius(own.r_min[rows], th.zem, self.r_des, self.lam)
        d = self.direction(own.vel[rows], sensed.vj[th.pair], sensed.dp[th.pair])
        result.accel[rows] = d * (V * V / R)[:, None]
        result.active[rows] = True
        result.partner[rows] = sensed.j[th.pair]
        result.zem[rows] = th.zem
        result.tgo[rows] = th.tgo
        return result


class RCA3DO(CollisionPlaneLaw):
    """Pull out of the collision plane (RCA-3D-O, 2.4.2); see :func:`out_of_plane`."""

    name = "rca3d_o"
    direction = staticmethod(out_of_plane)


class RCA3DI(CollisionPlaneLaw):
    """Turn inside the collision plane (RCA-3D-I, 2.4.3); see :func:`in_plane`."""

    name = "rca3d_i"
    direction = staticmethod(in_plane)


def _out_of_plane_split(vi: np.ndarray, vj: np.ndarray, dp: np.ndarray) -> np.ndarray:
    return out_of_plane(vi, vj, dp, split_ties=True)


class RCA3DOSplit(CollisionPlaneLaw):
    """RCA-3D-O with the planar tie split (an experiment, not the thesis' rule).

    For a planar pair the printed sign test of Step 6 of 2.4.2 ties (``n . v_i
    = 0``) and sends both UAVs of a nearly head-on pair the same vertical way.
    This variant breaks the tie so that they go opposite ways (see
    :func:`out_of_plane`, ``split_ties``); elsewhere it is RCA-3D-O. It exists to
    measure how much of Table 2.5 that tie explains (docs/RESULTS.md).
    """

    name = "rca3d_o_split"
    direction = staticmethod(_out_of_plane_split)
