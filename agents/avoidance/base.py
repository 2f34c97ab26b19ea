"""The avoidance-law interface and the shared threat selection of Algorithm 2.1."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Protocol

import numpy as np

from desim.agents.geometry.conflict import zem_tgo
from desim.jit import kernel
from desim.params import REQUIRED, Param
from desim.sensing import Sensed


@dataclass(frozen=True)
class OwnState:
    """True state of the UAVs a law commands (one row each).

    Attributes
    ----------
    pos, vel : ndarray, shape (n, 3), m and m/s
    heading : ndarray, rad
    speed : ndarray, m/s
    r_min : ndarray, m
        Minimum turn radius.
    cooperative : ndarray of bool
        False: the UAV never deviates.
    dest : ndarray, shape (n, 3), m, optional
        Destination (NaN rows: none).
    t_spawn : ndarray, s, optional
        Time each UAV entered.
    t_expected : ndarray, s, optional
        Flight time to the destination without avoidance (NaN: unknown).
    t : float, s, optional
        Current time.

    The optional fields are for laws that weigh progress to the destination
    (``sgt``); the others ignore them.
    """

    pos: np.ndarray
    vel: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    r_min: np.ndarray
    cooperative: np.ndarray
    dest: np.ndarray | None = None
    t_spawn: np.ndarray | None = None
    t_expected: np.ndarray | None = None
    t: float | None = None


@dataclass(frozen=True)
class AvoidanceResult:
    """What a law decided for each UAV.

    Attributes
    ----------
    accel : ndarray, shape (n, 3), m/s^2
    active : ndarray of bool, shape (n,)
    partner : ndarray of int64, shape (n,)
        Row of the neighbour being avoided, -1 where inactive.
    zem : ndarray, m
        Predicted miss with the partner (NaN where inactive).
    tgo : ndarray, s
        Time to go to that miss (NaN where inactive).
    """

    accel: np.ndarray
    active: np.ndarray
    partner: np.ndarray
    zem: np.ndarray
    tgo: np.ndarray

    @staticmethod
    def idle(n: int) -> AvoidanceResult:
        """No UAV avoiding: no acceleration, no partner (-1), NaN ZEM and tgo."""
        partner, zem, tgo = np.empty(n, np.int64), np.empty(n), np.empty(n)
        partner.fill(-1)
        zem.fill(np.nan)
        tgo.fill(np.nan)
        return AvoidanceResult(np.zeros((n, 3)), np.zeros(n, bool), partner, zem, tgo)


class AvoidanceLaw(Protocol):
    """A collision-avoidance strategy, chosen by ``avoidance.method``.

    A law is a class; the scenario builds it with the parameters it declares
    (``params``, file keys to :class:`~desim.params.Param`; the constructor
    takes their SI names) and calls :meth:`decide` at every tick.

    Attributes
    ----------
    name : str
    params : mapping of str to Param
        What ``[avoidance]`` may set for this law (besides ``method``).
    three_d : bool
        True when the law commands accelerations out of the horizontal plane
        (it then needs a 3-D vehicle model).
    uses_destination : bool
        True when the law reads ``OwnState.dest`` and the progress fields
        (SGT); the kinds whose UAVs have no destination refuse it.
    experiment : bool
        True for a variant that is not the thesis' rule.
    """

    name: str
    params: Mapping[str, Param]
    three_d: bool
    uses_destination: bool
    experiment: bool

    def decide(self, own: OwnState, sensed: Sensed, dt: float) -> AvoidanceResult: ...


class Law:
    """Defaults of the declared properties (see :class:`AvoidanceLaw`).

    A law may subclass this to inherit them: no parameters, planar, no
    destination, the thesis' rule.
    """

    name = "law"
    params: Mapping[str, Param] = MappingProxyType({})
    three_d = False
    uses_destination = False
    experiment = False


#: Parameters of the reactive laws (RCA-2D, RCA-3D-O, RCA-3D-I), file keys.
REACTIVE_PARAMS: Mapping[str, Param] = MappingProxyType({
    "r_des": Param("length", REQUIRED, positive=True, doc="desired separation R_des"),
    "lam": Param("float", 0.5, nonnegative=True, doc="gain lambda of Eq. 2.8"),
})


class ReactiveLaw(Law):
    """Shared parameters of the reactive laws (RCA-2D, RCA-3D-O, RCA-3D-I).

    Parameters
    ----------
    r_des : float, m
        Desired separation ``R_des``.
    lam : float
        Gain ``lambda`` of Eq. (2.8).
    """

    params = REACTIVE_PARAMS

    def __init__(self, r_des: float, lam: float = 0.5) -> None:
        if not r_des > 0:
            raise ValueError("r_des must be positive")
        self.r_des = float(r_des)
        self.lam = float(lam)


@dataclass(frozen=True)
class Threats:
    """The most imminent conflict of each UAV (Algorithm 2.1, Steps 2-3 of 2.4.1).

    Attributes
    ----------
    rows : ndarray of int64
        UAVs with at least one predicted conflict.
    pair : ndarray of int64
        Index into the sensed pairs of the chosen (least ``tgo``) conflict.
    zem, tgo : ndarray
        Of that conflict, m and s.
    """

    rows: np.ndarray
    pair: np.ndarray
    zem: np.ndarray
    tgo: np.ndarray


def most_imminent(
    own: OwnState, sensed: Sensed, r_des: np.ndarray | float, *, planar: bool
) -> Threats:
    """Pick, for every cooperative UAV, the conflict with the least positive time-to-go.

    A neighbour is a threat when its zero-effort miss is at most ``r_des``
    (Step 2) and the closest approach lies ahead (``tgo > 0``); among the
    threats the one with the least ``tgo`` is chosen (Step 3).

    Parameters
    ----------
    own : OwnState
    sensed : Sensed
    r_des : float or ndarray (per UAV), m
        Desired separation.
    planar : bool
        Use only the horizontal components (RCA-2D) or all three.

    Returns
    -------
    Threats
    """
    empty = np.empty(0, np.int64)
    if len(sensed) == 0:
        return Threats(empty, empty, np.empty(0), np.empty(0))
    if not planar:
        return _least_tgo_arrays(own, sensed, r_des)
    n = own.speed.size
    rd = np.asarray(r_des, dtype=np.float64)
    rd = np.full(n, float(rd)) if rd.ndim == 0 else np.ascontiguousarray(
        np.broadcast_to(rd, (n,)))
    rows, pick = np.empty(n, np.int64), np.empty(n, np.int64)
    z, tgo = np.empty(n), np.empty(n)
    k = _least_tgo(sensed.i, sensed.dp, sensed.vj, own.vel, own.cooperative, rd,
                   rows, pick, z, tgo)
    if k == 0:
        return Threats(empty, empty, np.empty(0), np.empty(0))
    return Threats(rows[:k], pick[:k], z[:k], tgo[:k])


def _least_tgo_arrays(own: OwnState, sensed: Sensed, r_des: np.ndarray | float) -> Threats:
    """:func:`most_imminent` in space, as array code.

    The sums of three products of ``einsum`` may be taken in another order than
    a plain loop's (on this machine ``(p0 + p2) + p1``), so the law in space
    keeps the array code its traces were recorded with.
    """
    empty = np.empty(0, np.int64)
    i = sensed.i
    z, tgo = zem_tgo(-sensed.dp, own.vel[i] - sensed.vj)
    rd = np.broadcast_to(np.asarray(r_des, dtype=float), own.speed.shape)[i]
    threat = np.flatnonzero((z <= rd) & (tgo > 0.0) & own.cooperative[i])
    if threat.size == 0:
        return Threats(empty, empty, np.empty(0), np.empty(0))
    order = threat[np.lexsort((tgo[threat], i[threat]))]
    rows, first = np.unique(i[order], return_index=True)
    pick = order[first]
    return Threats(rows.astype(np.int64), pick, z[pick], tgo[pick])


@kernel
def _least_tgo(i, dp, vj, vel, cooperative, r_des, rows, pick, zem, tgo):  # pragma: no cover
    """Steps 2-3 of 2.4.1 over the sensed pairs; returns the number of UAVs with a threat.

    For pair ``q`` (observer ``i[q]``, ``dp[q] = p_j - p_i``, ``vj[q]`` the
    neighbour's velocity) in the horizontal plane (x, y): the time to go of
    Eq. (2.4), ``-dp.dv / |dv|^2`` with ``dp = p_i - p_j`` and ``dv = v_i - v_j``
    (``-inf`` when ``|dv|^2 <= 1e-12``, :data:`~desim.agents.geometry.conflict._STILL`),
    and the zero-effort miss of Eq. (2.5), ``|dp + dv tgo|``. A pair is a threat
    when ``ZEM <= r_des[i]``, ``tgo > 0`` and ``i`` cooperates; each UAV keeps its
    threat of least ``tgo``, the first in pair order among equal ones. Written, in
    ascending order of the UAV, into ``rows``, ``pick`` (the pair), ``zem`` (m)
    and ``tgo`` (s). The sums run over the components in order, as the
    ``einsum`` of :func:`~desim.agents.geometry.conflict.zem_tgo` (a sum of
    two products has one order), so the values are its bits.
    """
    n = vel.shape[0]
    best = np.full(n, -1, np.int64)
    best_z = np.empty(n)
    best_t = np.empty(n)
    for q in range(i.size):
        r = i[q]
        if not cooperative[r]:
            continue
        vv = 0.0
        pv = 0.0
        for c in range(2):
            d = -dp[q, c]
            w = vel[r, c] - vj[q, c]
            vv += w * w
            pv += d * w
        t = -pv / vv if vv > 1e-12 else -np.inf
        h = t if math.isfinite(t) else 0.0
        mm = 0.0
        for c in range(2):
            m = -dp[q, c] + (vel[r, c] - vj[q, c]) * h
            mm += m * m
        z = math.sqrt(mm)
        if z <= r_des[r] and t > 0.0 and (best[r] < 0 or t < best_t[r]):
            best[r] = q
            best_z[r] = z
            best_t[r] = t
    k = 0
    for r in range(n):
        if best[r] >= 0:
            rows[k] = r
            pick[k] = best[r]
            zem[k] = best_z[r]
            tgo[k] = best_t[r]
            k += 1
    return k
