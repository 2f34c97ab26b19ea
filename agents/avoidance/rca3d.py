"""RCA-3D-O and RCA-3D-I: reactive collision avoidance in space (2.3.2, 2.4.2-2.4.3).

Both use the *collision plane* of UAV i against its most imminent threat j: the
plane through i, j and j's velocity, with normal ``n = v_j x (p_j - p_i)``
(Step 4 of 2.4.2). RCA-3D-O pulls i out of that plane; RCA-3D-I runs the
RCA-2D rule inside it. Threat selection (Steps 1-3) is shared with RCA-2D but
uses the full 3-D zero-effort miss (Eq. 2.16).
"""

from __future__ import annotations

import math

import numpy as np

from desim.agents.avoidance.base import AvoidanceResult, OwnState, ReactiveLaw, most_imminent
from desim.agents.avoidance.rca2d import turn_radius
from desim.jit import kernel
from desim.sensing import Sensed

_TINY = 1e-9

#: Which command :func:`_directions` computes.
_OUT, _OUT_SPLIT, _IN, _OUT_MISS, _IN_MISS = 0, 1, 2, 3, 4


def _rows(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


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
    vi, vj, dp = _rows(vi), _rows(vj), _rows(dp)
    out = np.empty(vi.shape)
    _normals(vi, vj, dp, out)
    return out


def out_of_plane(vi: np.ndarray, vj: np.ndarray, dp: np.ndarray, *,
                 split_ties: bool = False, miss_sign: bool = False) -> np.ndarray:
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
        south) climbs, the other dives. ``dp`` is antisymmetric in the pair, so
        the partner takes the other way. Not in the thesis (see
        :class:`RCA3DOSplit`).
    miss_sign : bool
        Take the sign of ``a`` that makes the predicted miss grow: ``+a`` when
        ``a . m_i > 0``, with ``m_i = (p_i - p_j) + (v_i - v_j) t_go`` the
        position of i relative to j at closest approach; the printed test where
        ``a . m_i`` is zero to rounding (the planar tie). Not in the thesis (see
        :class:`RCA3DOMiss`).

    Returns
    -------
    ndarray, shape (n, 3)
        Unit vectors normal to ``v_i``.
    """
    vi, vj, dp = _rows(vi), _rows(vj), _rows(dp)
    out = np.empty(vi.shape)
    which = _OUT_MISS if miss_sign else _OUT_SPLIT if split_ties else _OUT
    _directions(vi, vj, dp, which, out)
    return out


def in_plane(vi: np.ndarray, vj: np.ndarray, dp: np.ndarray, *,
             miss_sign: bool = False) -> np.ndarray:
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
    normal to both ``v_ic`` and ``v_i``. As in RCA-2D, a rate within rounding
    of zero (head-on) counts as zero.

    With ``miss_sign`` the sign is that of ``a . m_i`` instead, as for
    :func:`out_of_plane` (the printed test where it ties). Not in the thesis
    (see :class:`RCA3DIMiss`).
    """
    vi, vj, dp = _rows(vi), _rows(vj), _rows(dp)
    out = np.empty(vi.shape)
    _directions(vi, vj, dp, _IN_MISS if miss_sign else _IN, out)
    return out


@kernel
def _unit3(x, y, z):  # pragma: no cover - compiled
    """``(x, y, z)`` scaled to unit length (a zero vector stays zero), and its norm."""
    size = math.sqrt(x * x + y * y + z * z)
    if size > 0.0:
        return x / size, y / size, z / size, size
    return x, y, z, size


@kernel
def _normal(vi0, vi1, vi2, vj0, vj1, vj2, d0, d1, d2):  # pragma: no cover - compiled
    """One row of :func:`collision_plane_normal`."""
    n0, n1, n2, size = _unit3(vj1 * d2 - vj2 * d1, vj2 * d0 - vj0 * d2, vj0 * d1 - vj1 * d0)
    scale = math.sqrt(vj0 * vj0 + vj1 * vj1 + vj2 * vj2) * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if size > _TINY * max(scale, 1.0):
        return n0, n1, n2
    e0, e1, e2, _ = _unit3(d0, d1, d2)
    # the vertical, made normal to the LOS
    a0, a1, a2, alt = _unit3(-e2 * e0, -e2 * e1, 1.0 - e2 * e2)
    if alt > _TINY:
        return a0, a1, a2
    w0, w1, w2, _ = _unit3(vi1 * e2 - vi2 * e1, vi2 * e0 - vi0 * e2, vi0 * e1 - vi1 * e0)
    return w0, w1, w2


@kernel
def _normals(vi, vj, dp, out):  # pragma: no cover - compiled
    """:func:`collision_plane_normal` for every row, into ``out``."""
    for k in range(vi.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = _normal(
            vi[k, 0], vi[k, 1], vi[k, 2], vj[k, 0], vj[k, 1], vj[k, 2],
            dp[k, 0], dp[k, 1], dp[k, 2])


@kernel
def _by_miss(vi0, vi1, vi2, vj0, vj1, vj2, d0, d1, d2, a0, a1, a2, sign):  # pragma: no cover
    """The sign of ``a . m_i`` (``m_i``: i relative to j at closest approach), else ``sign``."""
    w0, w1, w2 = vi0 - vj0, vi1 - vj1, vi2 - vj2
    ww = w0 * w0 + w1 * w1 + w2 * w2
    tgo = (d0 * w0 + d1 * w1 + d2 * w2) / ww if ww > 0.0 else 0.0
    m0, m1, m2 = w0 * tgo - d0, w1 * tgo - d1, w2 * tgo - d2
    am = a0 * m0 + a1 * m1 + a2 * m2
    if abs(am) > _TINY * math.sqrt(m0 * m0 + m1 * m1 + m2 * m2):
        return 1.0 if am > 0.0 else -1.0
    return sign


@kernel
def _directions(vi, vj, dp, which, out):  # pragma: no cover - compiled
    """Unit commands of RCA-3D-O (``which`` 0; 1: ties split; 3: sign by the miss) or
    RCA-3D-I (2; 4: sign by the miss), into ``out``."""
    for k in range(vi.shape[0]):
        vi0, vi1, vi2 = vi[k, 0], vi[k, 1], vi[k, 2]
        vj0, vj1, vj2 = vj[k, 0], vj[k, 1], vj[k, 2]
        d0, d1, d2 = dp[k, 0], dp[k, 1], dp[k, 2]
        n0, n1, n2 = _normal(vi0, vi1, vi2, vj0, vj1, vj2, d0, d1, d2)
        if which == _IN or which == _IN_MISS:  # noqa: SIM109 (compiled: no tuple tests)
            # v_ic: the own velocity projected on the collision plane
            nv = vi0 * n0 + vi1 * n1 + vi2 * n2
            c0, c1, c2 = vi0 - nv * n0, vi1 - nv * n1, vi2 - nv * n2
            r0, r1, r2 = vj0 - c0, vj1 - c1, vj2 - c2
            rate = ((d1 * r2 - d2 * r1) * n0 + (d2 * r0 - d0 * r2) * n1
                    + (d0 * r1 - d1 * r0) * n2)
            s0, s1, s2, side = _unit3(c1 * n2 - c2 * n1, c2 * n0 - c0 * n2, c0 * n1 - c1 * n0)
            if side <= _TINY:  # v_i normal to the plane: turn about the LOS
                s0, s1, s2, _ = _unit3(vi1 * d2 - vi2 * d1, vi2 * d0 - vi0 * d2,
                                       vi0 * d1 - vi1 * d0)
            scale = (math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
                     * math.sqrt(r0 * r0 + r1 * r1 + r2 * r2))
            sign = 1.0 if rate >= -1e-12 * scale else -1.0
            if which == _IN_MISS:
                sign = _by_miss(vi0, vi1, vi2, vj0, vj1, vj2, d0, d1, d2, s0, s1, s2, sign)
            out[k, 0], out[k, 1], out[k, 2] = sign * s0, sign * s1, sign * s2
            continue
        u0, u1, u2, V = _unit3(vi0, vi1, vi2)
        nu = n0 * u0 + n1 * u1 + n2 * u2
        a0, a1, a2, size = _unit3(n0 - nu * u0, n1 - nu * u1, n2 - nu * u2)
        if size <= _TINY:  # n along v_i: the vertical normal to v_i
            a0, a1, a2, _ = _unit3(-u2 * u0, -u2 * u1, 1.0 - u2 * u2)
        nv = n0 * vi0 + n1 * vi1 + n2 * vi2
        sign = 1.0 if nv > 0.0 else -1.0
        if which == _OUT_SPLIT and abs(nv) <= _TINY * max(V, 1.0):
            # climb (a_z > 0 after the sign) when the threat is to the west
            side = d0 if d0 != 0.0 else d1
            sign = (1.0 if side < 0.0 else -1.0) * (1.0 if a2 >= 0.0 else -1.0)
        elif which == _OUT_MISS:
            sign = _by_miss(vi0, vi1, vi2, vj0, vj1, vj2, d0, d1, d2, a0, a1, a2, sign)
        out[k, 0], out[k, 1], out[k, 2] = sign * a0, sign * a1, sign * a2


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
    three_d = True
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
    experiment = True
    direction = staticmethod(_out_of_plane_split)


def _out_of_plane_miss(vi: np.ndarray, vj: np.ndarray, dp: np.ndarray) -> np.ndarray:
    return out_of_plane(vi, vj, dp, miss_sign=True)


class RCA3DOMiss(CollisionPlaneLaw):
    """RCA-3D-O with the sign taken from the predicted miss (an experiment, not the thesis' rule).

    Step 6 of 2.4.2 takes ``+a`` when ``n . v_i > 0``: it pushes i along the
    out-of-plane part of its predicted miss, ``m_i . n = t_go (v_i . n)``. The
    command ``a`` is normal to ``v_i``, not to the collision plane, so it also
    turns the in-plane part of ``v_i``; the first-order change of the miss is
    ``t_go (a . m_i)``, and ``a . m_i = n . m_i - (n . u_i)(u_i . m_i)`` can have
    the other sign once ``v_i`` is well out of the plane (``n . u_i`` large).
    The printed rule then shrinks the miss it means to open. This variant takes
    the sign of ``a . m_i`` (the printed test where it ties, as in every planar
    engagement); direction and magnitude are RCA-3D-O's. See
    :func:`out_of_plane`, ``miss_sign``, and docs/RESULTS.md (Table 2.5).
    """

    name = "rca3d_o_miss"
    experiment = True
    direction = staticmethod(_out_of_plane_miss)


def _in_plane_miss(vi: np.ndarray, vj: np.ndarray, dp: np.ndarray) -> np.ndarray:
    return in_plane(vi, vj, dp, miss_sign=True)


class RCA3DIMiss(CollisionPlaneLaw):
    """RCA-3D-I with the sign taken from the predicted miss (an experiment, not the thesis' rule).

    Step 8 of 2.4.3 signs the in-plane command by the LOS rate in the
    collision plane, computed with the projected velocity ``v_ic``; the
    first-order change of the 3-D miss is ``t_go (a . m_i)``, which that test
    does not always make positive once the engagement is out of the plane. As
    :class:`RCA3DOMiss`, this variant takes the sign of ``a . m_i`` (the
    printed test where it ties); direction and magnitude are RCA-3D-I's. For a
    planar engagement it is RCA-2D, whose sign always agrees with the miss's.
    """

    name = "rca3d_i_miss"
    experiment = True
    direction = staticmethod(_in_plane_miss)
