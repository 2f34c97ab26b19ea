"""Conflict prediction by time-to-go and zero-effort miss (thesis 2.2.1).

All functions are pure and vectorised: the leading axes of the inputs are
pairs, the last axis is the space dimension (2 or 3). They work the same in the
plane and in space (Eq. 2.16 is Eq. 2.5 with three components).
"""

from __future__ import annotations

import numpy as np

#: Relative speed below which two UAVs are treated as not closing (m/s).
_STILL = 1e-12


def time_to_go(dp: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Time to the closest approach of two constant-velocity UAVs, Eq. (2.4).

    Parameters
    ----------
    dp : ndarray, shape (..., d), m
        Relative position ``p1 - p2``.
    dv : ndarray, shape (..., d), m/s
        Relative velocity ``v1 - v2``.

    Returns
    -------
    ndarray, shape (...), s
        ``-dp.dv / |dv|^2``; negative when the pair is diverging, and ``-inf``
        when the relative velocity is zero (the separation never changes, so
        no future closest approach exists).

    Examples
    --------
    Head-on at 10 m, closing at 2 m/s: closest approach in 5 s.

    >>> float(time_to_go(np.array([-10.0, 0.0]), np.array([2.0, 0.0])))
    5.0
    """
    dp = np.asarray(dp, dtype=float)
    dv = np.asarray(dv, dtype=float)
    vv = np.einsum("...i,...i->...", dv, dv)
    pv = np.einsum("...i,...i->...", dp, dv)
    with np.errstate(divide="ignore", invalid="ignore"):
        tgo = -pv / vv
    return np.where(vv > _STILL, tgo, -np.inf)


def zem(dp: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Zero-effort miss: the predicted distance of closest approach, Eq. (2.5).

    Computed as ``|dp + dv * tgo|``, which equals
    ``sqrt(|dp|^2 |dv|^2 - (dp.dv)^2) / |dv|`` but does not lose precision when
    the pair is nearly on a collision course. For a pair that is not closing
    (zero relative velocity) the miss is the current separation.

    Parameters
    ----------
    dp : ndarray, shape (..., d), m
        Relative position ``p1 - p2``.
    dv : ndarray, shape (..., d), m/s
        Relative velocity ``v1 - v2``.

    Returns
    -------
    ndarray, shape (...), m

    Examples
    --------
    Crossing at right angles, 3 m off the collision point in each direction:

    >>> float(zem(np.array([-3.0, 4.0]), np.array([1.0, -1.0]))).__round__(6)
    0.707107
    """
    dp = np.asarray(dp, dtype=float)
    dv = np.asarray(dv, dtype=float)
    tgo = time_to_go(dp, dv)
    t = np.where(np.isfinite(tgo), tgo, 0.0)
    miss = dp + dv * t[..., None]
    return np.sqrt(np.einsum("...i,...i->...", miss, miss))


def zem_tgo(dp: np.ndarray, dv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both :func:`zem` and :func:`time_to_go` in one pass.

    Returns
    -------
    zem : ndarray, m
    tgo : ndarray, s
    """
    dp = np.asarray(dp, dtype=float)
    dv = np.asarray(dv, dtype=float)
    tgo = time_to_go(dp, dv)
    t = np.where(np.isfinite(tgo), tgo, 0.0)
    miss = dp + dv * t[..., None]
    return np.sqrt(np.einsum("...i,...i->...", miss, miss)), tgo


def los_rate_2d(dp: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Rotation rate of the line of sight from UAV i to UAV j (Eq. 2.6).

    Parameters
    ----------
    dp : ndarray, shape (..., 2+), m
        ``p_j - p_i`` (only x and y are used).
    dv : ndarray, shape (..., 2+), m/s
        ``v_j - v_i``.

    Returns
    -------
    ndarray, rad/s
        Positive when the LOS rotates counter-clockwise. Equals
        ``(V_j sin(psi_j - theta) - V_i sin(psi_i - theta)) / r`` of Step 4 in 2.4.1.
    """
    dp = np.asarray(dp, dtype=float)
    dv = np.asarray(dv, dtype=float)
    cross = dp[..., 0] * dv[..., 1] - dp[..., 1] * dv[..., 0]
    r2 = dp[..., 0] ** 2 + dp[..., 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(r2 > 0, cross / r2, 0.0)


def turning_min_separation_angle(
    theta1: np.ndarray, theta2: np.ndarray, r: np.ndarray, R: np.ndarray
) -> np.ndarray:
    """Heading change at which two turning UAVs are closest, Eq. (2.14).

    U1 starts at (0, 0) and U2 at (r, 0), with the engagement angles of
    Fig. 2.3; both turn with the same radius ``R`` and speed along the circles
    of Eqs. (2.9)-(2.12).

    Parameters
    ----------
    theta1, theta2 : array_like, rad
        Engagement angles of Fig. 2.1.
    r : array_like, m
        Initial separation.
    R : array_like, m
        Common turn radius.

    Returns
    -------
    ndarray, rad
        ``Delta psi_min`` in [0, 2 pi); the time to the minimum separation is
        ``R / V * Delta psi_min``.

    Notes
    -----
    Differentiating the separation of Eqs. (2.11)-(2.13) gives

    ``tan(Delta psi) = r (cos th1 + cos th2) / (2 R (1 + cos(th1 + th2)) + r (sin th1 - sin th2))``.

    The thesis prints the last term as ``r (sin th2 - sin th1)``; with the
    positions of Eqs. (2.11)-(2.12) as printed that sign only agrees for
    symmetric engagements (``th1 = th2``, e.g. head-on), and a numerical search
    of the separation confirms the form above (``tests/test_conflict_geometry.py``).
    The tangent has two solutions in a turn, a minimum and a maximum of the
    separation, ``pi`` apart; the minimum is returned.
    """
    theta1, theta2, r, R = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (theta1, theta2, r, R))
    )
    num = r * (np.cos(theta1) + np.cos(theta2))
    den = 2.0 * R * (1.0 + np.cos(theta1 + theta2)) + r * (np.sin(theta1) - np.sin(theta2))
    a = np.mod(np.arctan2(num, den), np.pi)
    b = a + np.pi

    def sep2(dpsi: np.ndarray) -> np.ndarray:
        dx = (-R * np.sin(theta1) - r + R * np.sin(theta2)
              + R * (np.sin(dpsi + theta1) + np.sin(dpsi - theta2)))
        dy = (R * np.cos(theta1) + R * np.cos(theta2)
              - R * (np.cos(dpsi + theta1) + np.cos(dpsi - theta2)))
        return dx * dx + dy * dy

    return np.where(sep2(a) <= sep2(b), a, b)


def turning_positions(
    theta1: float, theta2: float, r: float, R: float, dpsi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Positions of the two turning UAVs of Fig. 2.3 after a heading change, Eqs. (2.9)-(2.12).

    Returns
    -------
    p1, p2 : ndarray, shape (len(dpsi), 2), m
    """
    dpsi = np.asarray(dpsi, dtype=float)
    xc1, yc1 = -R * np.sin(theta1), R * np.cos(theta1)
    xc2, yc2 = r - R * np.sin(theta2), -R * np.cos(theta2)
    p1 = np.stack([xc1 + R * np.sin(dpsi + theta1), yc1 - R * np.cos(dpsi + theta1)], axis=-1)
    p2 = np.stack([xc2 - R * np.sin(dpsi - theta2), yc2 + R * np.cos(dpsi - theta2)], axis=-1)
    return p1, p2
