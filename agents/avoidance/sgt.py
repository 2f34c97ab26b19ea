"""SGT: the simplified satisficing-game-theory conflict resolution of 2.4.4 (Steps 1-8).

The baseline of Tables 2.1-2.4 (Hill et al. 2005, Archibald et al. 2008, as
implemented in the thesis). Every UAV picks one of five heading rates by
``argmax_u P_S(u) - P_R(u)``: the rejectability ``P_R`` (Step 3) penalises
choices that bring it near the neighbours that have priority over it; the
selectability ``P_S`` (Steps 4-6) mixes its own wish to head for its
destination with what leaves room for those neighbours' preferred choices.

Everything runs on arrays of directed neighbour pairs; the five (Step 3) and
five-by-five (Step 5) closest-approach predictions are computed for every pair
at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from desim.agents.avoidance.base import AvoidanceResult, Law, OwnState, most_imminent
from desim.agents.geometry.angles import wrap_pi
from desim.agents.geometry.conflict import time_to_go, zem_tgo
from desim.params import Param
from desim.sensing import Sensed

MILE = 1609.344
FOOT = 0.3048

#: The decision set U of 2.4.4 as fractions of the maximum turn rate, in the
#: thesis' order: turn 5 deg/s left, 2.5 left, straight, 2.5 right, 5 right
#: (left = counter-clockwise = positive heading change).
CHOICES = np.array([1.0, 0.5, 0.0, -0.5, -1.0])
#: Index of "fly straight" in :data:`CHOICES`.
STRAIGHT = 2

#: Unnormalised weights behind the five mass functions sigma_S1..sigma_S5 of
#: Step 5: row k is the assumed choice distribution of a neighbour whose most
#: selectable choice is ``CHOICES[k]``. Each row is what the rule of Step 4
#: gives for one desired turn (4.5, 2, -0.5, -3 and -10 deg for dt = 1 s).
_SIGMA_WEIGHTS = np.array([
    [3.0, 2.0, 2.0, 1.0, 1.0],
    [2.0, 3.0, 2.0, 1.1, 1.0],
    [1.0, 2.0, 3.0, 2.0, 1.1],
    [1.0, 1.0, 2.0, 3.0, 2.0],
    [1.0, 1.0, 1.1, 2.0, 3.0],
])
#: sigma_S1..sigma_S5 of Step 5 (the thesis prints them rounded to 4 digits).
SIGMA_S = _SIGMA_WEIGHTS / _SIGMA_WEIGHTS.sum(axis=1, keepdims=True)

#: Default resolution at which delays are compared in the priority list (Step 2), s.
DELAY_RESOLUTION = 1.0


def _dubins_side(
    pos: np.ndarray, heading: np.ndarray, dest: np.ndarray, r_min: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Turn direction ``D`` towards the destination, the centre of C+, and whether
    the destination lies strictly inside C+ (Step 5 of 2.4.1)."""
    dx = dest[:, 0] - pos[:, 0]
    dy = dest[:, 1] - pos[:, 1]
    c, s = np.cos(heading), np.sin(heading)
    D = np.where((c * dy - s * dx) > 0.0, 1.0, -1.0)
    centre = np.stack([pos[:, 0] - D * r_min * s, pos[:, 1] + D * r_min * c], axis=1)
    inside = np.hypot(centre[:, 0] - dest[:, 0], centre[:, 1] - dest[:, 1]) < r_min
    return D, centre, inside


def dubins_length(
    pos: np.ndarray, heading: np.ndarray, dest: np.ndarray, r_min: np.ndarray
) -> np.ndarray:
    """Length of the free-terminal-heading Dubins path of Algorithm 2.2, m (d_Dubins).

    Outside the turn circle C+ on the destination's side the path is an arc of
    C+ and a tangent (CS). With the destination strictly inside C+, Step 5 of
    2.4.1 turns the other way, along C-, until the destination lies on the
    turn circle of its side, then follows that circle (CC). (Homing flies this
    path up to its time step; riding the edge of a circle it can loop once
    more.)

    Parameters
    ----------
    pos : ndarray, shape (n, 2+), m
    heading : ndarray, shape (n,), rad
    dest : ndarray, shape (n, 2+), m
    r_min : ndarray, shape (n,), m
        Minimum turn radius.

    Returns
    -------
    ndarray, shape (n,), m
        NaN where ``dest`` is NaN.
    """
    R = np.asarray(r_min, dtype=float)
    D, c_plus, inside = _dubins_side(pos, heading, dest, R)
    two_pi = 2.0 * np.pi
    tiny = 1e-9
    # CS on C+: the tangent from the arc reaches the destination.
    q = dest[:, :2] - c_plus
    rho = np.hypot(q[:, 0], q[:, 1])
    tangent = np.sqrt(np.maximum(rho * rho - R * R, 0.0))
    theta0 = np.arctan2(pos[:, 1] - c_plus[:, 1], pos[:, 0] - c_plus[:, 0])
    theta_t = np.arctan2(q[:, 1], q[:, 0]) - D * np.arctan2(tangent, R)
    arc = np.mod(D * (theta_t - theta0) + tiny, two_pi) - tiny
    cs = R * np.maximum(arc, 0.0) + tangent
    # CC: along C- (centre c_minus, direction -D) to the switch point, where the
    # circle of the destination's side, centre c2 = c_minus + 2R e(theta1), passes
    # through the destination; then along that circle.
    c_minus = 2.0 * np.asarray(pos)[:, :2] - c_plus
    qm = dest[:, :2] - c_minus
    rm = np.hypot(qm[:, 0], qm[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_g = np.clip((3.0 * R * R + rm * rm) / (4.0 * R * rm), -1.0, 1.0)
    theta_m0 = np.arctan2(pos[:, 1] - c_minus[:, 1], pos[:, 0] - c_minus[:, 0])
    theta1 = np.arctan2(qm[:, 1], qm[:, 0]) - D * np.arccos(cos_g)
    phi1 = np.mod(D * (theta_m0 - theta1) + tiny, two_pi) - tiny
    c2 = c_minus + 2.0 * R[:, None] * np.stack([np.cos(theta1), np.sin(theta1)], axis=1)
    a_dest = np.arctan2(dest[:, 1] - c2[:, 1], dest[:, 0] - c2[:, 0])
    phi2 = np.mod(D * (a_dest - (theta1 + np.pi)) + tiny, two_pi) - tiny
    cc = R * (np.maximum(phi1, 0.0) + np.maximum(phi2, 0.0))
    out = np.where(inside, cc, cs)
    return np.where(np.isnan(dest[:, 0]), np.nan, out)


def desired_turn(
    pos: np.ndarray, heading: np.ndarray, dest: np.ndarray, r_min: np.ndarray
) -> np.ndarray:
    """The heading change that points the UAV at its destination, rad (u-bar of Step 4).

    The bearing error ``wrap(psi_d - psi)``; when the destination lies inside
    the turn circle on its side, homing turns away from it, so the same bearing
    is taken the long way round (``|.| > pi``). 0 where there is no destination.
    """
    has = ~np.isnan(dest[:, 0])
    d = np.where(has[:, None], dest[:, :2], pos[:, :2] + np.stack(
        [np.cos(heading), np.sin(heading)], axis=1))
    err = wrap_pi(np.arctan2(d[:, 1] - pos[:, 1], d[:, 0] - pos[:, 0]) - heading)
    D, _, inside = _dubins_side(pos, heading, d, np.asarray(r_min, dtype=float))
    err = np.where(inside, err - D * 2.0 * np.pi, err)
    return np.where(has, err, 0.0)


def base_selectability(u_bar: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Base selectability sigma_S of Step 4, normalised over the five choices.

    The choices are ranked 1-5 by ``|u - u_bar|`` (ties in the order of
    :data:`CHOICES`) and weighted 3 (rank 1), 2 (rank 2), 2 or 1.1 (rank 3,
    ``|u - u_bar|`` within one full step of turn or beyond), 1.1 or 1 (ranks 4
    and 5, likewise). One full step is 5 deg at dt = 1 s.

    Parameters
    ----------
    u_bar : ndarray, shape (n,), rad
        Desired heading change (:func:`desired_turn`).
    step : ndarray, shape (n,), rad
        Largest heading change of one step (``turn_rate_max * dt``).

    Returns
    -------
    ndarray, shape (n, 5)
    """
    u = CHOICES[None, :] * step[:, None]
    dist = np.abs(u - u_bar[:, None])
    order = np.argsort(dist, axis=1, kind="stable")
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.broadcast_to(np.arange(5), order.shape), axis=1)
    within = dist <= step[:, None] * (1.0 + 1e-9)
    w = np.where(rank == 0, 3.0,
                 np.where(rank == 1, 2.0,
                          np.where(rank == 2, np.where(within, 2.0, 1.1),
                                   np.where(within, 1.1, 1.0))))
    return w / w.sum(axis=1, keepdims=True)


def priority_rank(
    dist_to_dest: np.ndarray,
    delay: np.ndarray,
    flight_time: np.ndarray,
    r_near: float,
    delay_resolution: float = DELAY_RESOLUTION,
) -> np.ndarray:
    """Place of each UAV in the priority list of Step 2 (0 = highest priority).

    UAVs within ``r_near`` of their destination come first; within each group a
    larger estimated delay ranks higher, then a longer flight time, then the
    lower row. Delays are compared rounded to ``delay_resolution`` (s), so that
    "the same delay" of Step 2 means something for floats. NaN delays and
    flight times count as 0; a NaN distance as far.
    """
    n = dist_to_dest.size
    near = np.nan_to_num(dist_to_dest, nan=np.inf) <= r_near
    dq = np.round(np.nan_to_num(delay, nan=0.0) / delay_resolution)
    order = np.lexsort((np.arange(n), -np.nan_to_num(flight_time, nan=0.0), -dq, ~near))
    rank = np.empty(n, np.int64)
    rank[order] = np.arange(n)
    return rank


def _closest(dp: np.ndarray, dv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance and time of the closest approach from now on (Eqs. 2.2, 2.4), m and s.

    For a pair already separating (``tgo <= 0``) the closest approach is now.
    """
    tgo = time_to_go(dp, dv)
    t = np.where(tgo > 0.0, tgo, 0.0)
    miss = dp + dv * t[..., None]
    return np.sqrt(np.einsum("...i,...i->...", miss, miss)), t


def _rotate(v: np.ndarray, ang: np.ndarray) -> np.ndarray:
    """Rotate planar vectors ``v`` (..., 2) by angles ``ang`` (...)."""
    c, s = np.cos(ang), np.sin(ang)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def _joint_sigma() -> np.ndarray:
    """sigma_S1(u1) ... sigma_S5(u5) over U^5, shape (5, 5, 5, 5, 5)."""
    s = SIGMA_S
    return np.einsum("a,b,c,d,e->abcde", s[0], s[1], s[2], s[3], s[4])


_JOINT = _joint_sigma()


def marginal_selectability(
    weights: np.ndarray, counts: np.ndarray, method: str = "enumerate"
) -> np.ndarray:
    """Marginal selectability rho_S of Step 5, normalised.

    Parameters
    ----------
    weights : ndarray, shape (m, 5, 5, 5)
        ``W_k(u, v)`` per UAV: ``[., k, u, v]``, each column (over ``u``)
        normalised.
    counts : ndarray, shape (m, 5)
        ``W_g(k)``, the size of each ``S_k``; every row has a positive sum.
    method : {"enumerate", "factored"}
        ``"enumerate"`` sums ``rho(u | u1..u5) sigma_S1(u1)...sigma_S5(u5)`` over
        all 5^5 joint choices, as Step 5 is written. ``"factored"`` uses that,
        with normalised columns, the conditional's normaliser is ``sum_k W_g(k)``
        whatever ``u1..u5`` are, so the sum splits into
        ``sum_k W_g(k) sum_v W_k(u, v) sigma_Sk(v)``: the same numbers, 5^4
        times less work.

    Returns
    -------
    ndarray, shape (m, 5)
    """
    m = weights.shape[0]
    if method == "factored":
        rho = np.einsum("mk,mkuv,kv->mu", counts, weights, SIGMA_S)
    elif method == "enumerate":
        cond = np.zeros((m, 5) + (5,) * 5)
        for k in range(5):
            shape = [m, 5, 1, 1, 1, 1, 1]
            shape[2 + k] = 5
            cond += (counts[:, k, None, None] * weights[:, k]).reshape(shape)
        cond /= cond.sum(axis=1, keepdims=True)
        rho = np.tensordot(cond, _JOINT, axes=([2, 3, 4, 5, 6], [0, 1, 2, 3, 4]))
    else:
        raise ValueError(f"unknown marginal method {method!r}")
    return rho / rho.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class Satisficing:
    """The SGT decision of every UAV (one row each).

    Attributes
    ----------
    choice : ndarray of int64, shape (n,)
        Index into :data:`CHOICES` of ``argmax P_S - P_R`` (Step 7).
    turn : ndarray, shape (n,), rad
        The heading change of that choice over the step.
    selectability : ndarray, shape (n, 5)
        ``P_S`` of Step 6.
    rejectability : ndarray, shape (n, 5)
        ``P_R`` of Step 3 (all zero when no prioritised neighbour threatens).
    base : ndarray, shape (n, 5)
        ``sigma_S`` of Step 4.
    rank : ndarray of int64, shape (n,)
        Place in the priority list of Step 2 (0 = highest).
    """

    choice: np.ndarray
    turn: np.ndarray
    selectability: np.ndarray
    rejectability: np.ndarray
    base: np.ndarray
    rank: np.ndarray


def _column(x: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
    return np.full(shape, np.nan) if x is None else np.asarray(x, dtype=float)


class SGT(Law):
    """Simplified satisficing game theory collision avoidance (2.4.4, Steps 1-8).

    Each UAV, at each step:

    1. takes its neighbours within sensor range (the sensed pairs);
    2. ranks all UAVs (Step 2): those within ``r_near`` (5 mi) of their
       destination first, then larger estimated delay
       ``t + d_Dubins / V - (t_spawn + t_expected)``, then longer flight time
       ``t - t_spawn``; ``P_i`` are the neighbours ranked above it;
    3. rejectability (Step 3): for each choice ``u`` with every ``j`` in
       ``P_i`` flying straight, ``W_R = 2 alpha`` if ``d_min <= r_c``,
       ``alpha`` if ``d_min <= r_nm``, else 0, with
       ``alpha = [1 + (r_nm - d_min) / r_nm] d^-beta`` when ``d <= 3 r_nm``
       and ``d^-beta`` beyond (``d = V tgo``, at least one step of travel);
       summed over ``P_i`` and normalised;
    4. base selectability ``sigma_S`` by the ranks of the choices around the
       desired turn (:func:`base_selectability`);
    5. marginal selectability ``rho_S`` from the 5 x 5 no-conflict matrices
       ``W_k(u, v)`` of the members of ``P_i`` grouped by their most
       selectable choice ``k``, weighted by ``sigma_S1..sigma_S5``
       (:func:`marginal_selectability`);
    6. ``P_S = eta sigma_S + (1 - eta) rho_S``;
    7. turns by ``argmax_u P_S(u) - P_R(u)`` (first of equal maxima);
    8. the vehicle model integrates the turn (Step 6 of 2.4.1).

    **When SGT is in control.** 2.4.4 runs the steps for every UAV at every
    step and has no homing step of its own (RCA-2D's Step 5 and RCA-3D's
    Step 9 have one). With no neighbour, ``P_R`` and ``rho_S`` are empty, and
    the decision reduces to the most selectable base choice: the choice
    nearest the desired turn, i.e. homing on a 2.5 deg/s grid. So the law is
    *active* (outranks homing) exactly for the cooperative UAVs with at least
    one sensed neighbour, and leaves the others to the Dubins homing
    behaviour, which flies the same path without the grid. A UAV with
    neighbours but none above it in the list is active and flies its base
    choice. The reported partner is the most imminent neighbour with
    ``ZEM <= r_nm`` and ``tgo > 0``, or else the nearest neighbour.

    What a UAV knows about a neighbour: its *sensed* position and velocity for
    every closest-approach prediction; its priority keys (distance to
    destination, delay, flight time), turn-rate limit and most selectable
    choice as that neighbour computes them itself (broadcast values, so all
    UAVs agree on one priority list).

    The choices are fractions ``1, 1/2, 0, -1/2, -1`` of each UAV's turn-rate
    limit ``V / Rmin`` (5 deg/s in Ch. 2, giving +-5, +-2.5, 0 deg/s), and the
    thresholds of Step 4 scale with it.

    Parameters
    ----------
    r_nm : float, m
        Near-miss radius Rnm (5 mi in Ch. 2).
    r_c : float, m
        Collision radius Rc (300 ft).
    beta : float
        Exponent of the distance weight (2/3, after Archibald et al. 2008).
    eta : float
        Weight of the base selectability in ``P_S`` (0.001).
    r_near : float, m
        Distance to destination of the first priority group (5 mi).
    delay_resolution : float, s
        Delays are compared rounded to this in the priority list (1 s: one
        step of the Ch. 2 runs). The thesis compares them exactly; but a UAV
        that turns away for two steps is then "more delayed" than the one it
        avoids, takes priority and turns back, and the roles swap mid-encounter
        (docs/SGT.md: near misses fall from about 13 to 2 at 20 aircraft as
        the resolution goes from 1 ms to 30 s).
    marginal : {"enumerate", "factored"}
        How Step 5's marginal is computed (same result; see
        :func:`marginal_selectability`).
    """

    name = "sgt"
    uses_destination = True
    params = MappingProxyType({
        "r_nm": Param("length", None, positive=True,
                      doc="near-miss radius Rnm the law avoids (default: metrics.near_miss)"),
        "r_c": Param("length", None, positive=True, doc="collision radius Rc (300 ft)"),
        "beta": Param("float", None, positive=True, doc="distance-weight exponent (2/3)"),
        "eta": Param("float", None, nonnegative=True, maximum=1.0,
                     doc="weight of the base selectability (0.001)"),
        "r_near": Param("length", None, positive=True,
                        doc="distance to destination of the first priority group (5 mi)"),
        "delay_resolution": Param("time", DELAY_RESOLUTION, positive=True,
                                  doc="delays closer than this rank as equal, s"),
    })

    def __init__(
        self,
        r_nm: float = 5.0 * MILE,
        r_c: float = 300.0 * FOOT,
        beta: float = 2.0 / 3.0,
        eta: float = 1e-3,
        r_near: float = 5.0 * MILE,
        delay_resolution: float = DELAY_RESOLUTION,
        marginal: str = "enumerate",
    ) -> None:
        if not 0 < r_c < r_nm:
            raise ValueError("need 0 < r_c < r_nm")
        if not 0 <= eta <= 1:
            raise ValueError("eta must lie in [0, 1]")
        if not delay_resolution > 0:
            raise ValueError("delay_resolution must be positive")
        if marginal not in ("enumerate", "factored"):
            raise ValueError(f"unknown marginal method {marginal!r}")
        self.r_nm = float(r_nm)
        self.r_c = float(r_c)
        self.beta = float(beta)
        self.eta = float(eta)
        self.r_near = float(r_near)
        self.delay_resolution = float(delay_resolution)
        self.marginal = marginal

    # -- Steps 2-7 ---------------------------------------------------------
    def satisfice(self, own: OwnState, sensed: Sensed, dt: float) -> Satisficing:
        """Steps 2-7 for every UAV in ``own`` (also those without neighbours)."""
        n = own.speed.size
        pos = own.pos[:, :2]
        V, psi, r_min = own.speed, own.heading, own.r_min
        step = V / r_min * dt
        dest = _column(own.dest, (n, 3))
        t = np.nan if own.t is None else float(own.t)
        t_spawn = _column(own.t_spawn, (n,))
        # Step 4: own base selectability and most selectable choice
        sigma = base_selectability(desired_turn(pos, psi, dest, r_min), step)
        best = np.argmax(sigma, axis=1)
        # Step 2: priority list
        with np.errstate(invalid="ignore"):
            to_go = np.hypot(dest[:, 0] - pos[:, 0], dest[:, 1] - pos[:, 1])
            delay = (t + dubins_length(pos, psi, dest, r_min) / V
                     - (t_spawn + _column(own.t_expected, (n,))))
        rank = priority_rank(to_go, delay, t - t_spawn, self.r_near, self.delay_resolution)
        p_r = np.zeros((n, 5))
        rho = sigma.copy()
        keep = rank[sensed.j] < rank[sensed.i] if len(sensed) else np.zeros(0, bool)
        if keep.any():
            i, j = sensed.i[keep], sensed.j[keep]
            dp = -sensed.dp[keep, :2]  # p_i - p_j, perceived
            vj = sensed.vj[keep, :2]
            heads = psi[i, None] + CHOICES[None, :] * step[i, None]
            vi = V[i, None, None] * np.stack([np.cos(heads), np.sin(heads)], axis=-1)
            # Step 3: i follows u, j keeps its heading
            dmin, tgo = _closest(dp[:, None, :], vi - vj[:, None, :])
            d = np.maximum(V[i, None] * tgo, V[i, None] * dt)
            alpha = np.where(d <= 3.0 * self.r_nm, 1.0 + (self.r_nm - dmin) / self.r_nm, 1.0)
            alpha = alpha * d ** (-self.beta)
            w_r = np.where(dmin <= self.r_c, 2.0 * alpha,
                           np.where(dmin <= self.r_nm, alpha, 0.0))
            np.add.at(p_r, i, w_r)
            tot = p_r.sum(axis=1, keepdims=True)
            p_r = np.divide(p_r, tot, out=np.zeros_like(p_r), where=tot > 0)
            # Step 5: i follows u, j follows v
            vjv = _rotate(vj[:, None, :], CHOICES[None, :] * step[j, None])
            dmin2, _ = _closest(dp[:, None, None, :], vi[:, :, None, :] - vjv[:, None, :, :])
            w_s = (dmin2 > self.r_nm).astype(float)
            k = best[j]
            W = np.zeros((n, 5, 5, 5))
            np.add.at(W, (i, k), w_s)
            counts = np.zeros((n, 5))
            np.add.at(counts, (i, k), 1.0)
            col = W.sum(axis=2, keepdims=True)
            W = np.where(col > 0, W / np.where(col > 0, col, 1.0), 0.2)
            rows = np.flatnonzero(counts.sum(axis=1) > 0)
            rho[rows] = marginal_selectability(W[rows], counts[rows], self.marginal)
        # Steps 6-7
        p_s = self.eta * sigma + (1.0 - self.eta) * rho
        choice = np.argmax(p_s - p_r, axis=1).astype(np.int64)
        return Satisficing(choice, CHOICES[choice] * step, p_s, p_r, sigma, rank)

    def decide(self, own: OwnState, sensed: Sensed, dt: float) -> AvoidanceResult:
        """Turn commands for every UAV in ``own``; see the class notes."""
        n = own.speed.size
        result = AvoidanceResult.idle(n)
        if len(sensed) == 0:
            return result
        dec = self.satisfice(own, sensed, dt)
        active = np.zeros(n, bool)
        active[sensed.i] = True
        active &= own.cooperative
        rows = np.flatnonzero(active)
        if rows.size == 0:
            return result
        a = own.speed[rows] * dec.turn[rows] / dt
        psi = own.heading[rows]
        result.accel[rows, 0] = -np.sin(psi) * a
        result.accel[rows, 1] = np.cos(psi) * a
        result.active[rows] = True
        self._partners(own, sensed, result)
        return result

    def _partners(self, own: OwnState, sensed: Sensed, result: AvoidanceResult) -> None:
        """Most imminent neighbour within ``r_nm``, else the nearest one."""
        dist = np.hypot(sensed.dp[:, 0], sensed.dp[:, 1])
        order = np.lexsort((dist, sensed.i))
        rows, first = np.unique(sensed.i[order], return_index=True)
        pick = order[first]
        act = result.active[rows]
        rows, pick = rows[act], pick[act]
        z, tgo = zem_tgo(-sensed.dp[pick, :2], own.vel[rows, :2] - sensed.vj[pick, :2])
        result.partner[rows] = sensed.j[pick]
        result.zem[rows] = z
        result.tgo[rows] = tgo
        th = most_imminent(own, sensed, self.r_nm, planar=True)
        sel = result.active[th.rows]
        r = th.rows[sel]
        result.partner[r] = sensed.j[th.pair[sel]]
        result.zem[r] = th.zem[sel]
        result.tgo[r] = th.tgo[sel]
