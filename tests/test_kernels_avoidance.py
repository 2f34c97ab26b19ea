"""Compiled kernels of the Ch. 2 tick: their Python source and the array formulas they replaced.

The array formulas below are the NumPy code each kernel replaced, kept here as
the reference. The planar kernels were written to give the same bits as that
code (checked on whole runs: the Ch. 2 planar traces did not change); here they
are compared to rounding, since NumPy's ``sin`` may differ from the C
library's in the last bit on other machines.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.agents.avoidance.base import OwnState, _least_tgo, _least_tgo_arrays, most_imminent
from desim.agents.avoidance.rca2d import _decide_planar, turn_radius
from desim.agents.avoidance.rca3d import _directions, collision_plane_normal, in_plane, out_of_plane
from desim.agents.behaviours.homing import (
    _home_3d,
    _home_planar,
    dubins_accel_3d,
    dubins_heading_change,
)
from desim.agents.geometry.angles import wrap_pi
from desim.agents.vehicles.kinematic3d import _step

seeds = st.integers(0, 2**32 - 1)
UP = np.array([0.0, 0.0, 1.0])


def py(kernel):
    """The uncompiled source of a kernel (itself when compilation is off)."""
    return getattr(kernel, "py_func", kernel)


def _norm(a):
    return np.sqrt((a * a).sum(axis=1))


def _unit(a):
    n = _norm(a)
    return a / np.where(n > 0, n, 1.0)[:, None], n


def _perp(a, u):
    return a - (a * u).sum(axis=1)[:, None] * u


# -- the array formulas the kernels replaced ---------------------------------------
def ref_heading_change(pos, heading, dest, r_min, wmax, dt, gain):
    dx, dy = dest[:, 0] - pos[:, 0], dest[:, 1] - pos[:, 1]
    c, s = np.cos(heading), np.sin(heading)
    step = wmax * dt
    err = wrap_pi(np.arctan2(dy, dx) - heading)
    D = np.where((c * dy - s * dx) > 0.0, 1.0, -1.0)
    xc, yc = pos[:, 0] - D * r_min * s, pos[:, 1] + D * r_min * c
    inside = np.hypot(xc - dest[:, 0], yc - dest[:, 1]) <= r_min
    return np.where(np.abs(err) <= step, np.clip(gain * err * dt, -step, step),
                    np.where(inside, -D, D) * step)


def ref_accel_3d(pos, vel, dest, r_min, wmax, dt, gain):
    d = dest - pos
    dist, V = _norm(d), _norm(vel)
    u = vel / np.where(V > 0, V, 1.0)[:, None]
    along = (d * u).sum(axis=1)
    perp = d - along[:, None] * u
    pn = _norm(perp)
    psi = np.arctan2(pn, along)  # the angle between v and d (Step 7 of 2.4.2)
    behind = pn <= 1e-9 * np.maximum(dist, 1.0)
    alt = np.cross(UP, u[behind])
    alt[_norm(alt) <= 1e-12] = [1.0, 0.0, 0.0]
    perp[behind], pn[behind] = alt, _norm(alt)
    xc, yc = r_min * np.sin(psi), -r_min * np.cos(psi)
    rate = np.where(np.hypot(xc - dist, yc) <= r_min, -wmax, wmax)
    near = (psi <= wmax * dt) & (along > 0)
    rate = np.where(near, np.minimum(gain * psi, wmax), rate)
    return perp / pn[:, None] * (V * rate)[:, None]


def ref_normal(vj, dp, vi):
    u, size = _unit(np.cross(vj, dp))
    bad = size <= 1e-9 * np.maximum(_norm(vj) * _norm(dp), 1.0)
    d, _ = _unit(dp[bad])
    alt_u, alt_n = _unit(UP - (d @ UP)[:, None] * d)
    vertical = alt_n <= 1e-9
    alt_u[vertical] = _unit(np.cross(vi[bad][vertical], d[vertical]))[0]
    u[bad] = alt_u
    return u


def ref_out(vi, vj, dp, split, miss=False):
    n = ref_normal(vj, dp, vi)
    ui, _ = _unit(vi)
    a, a_norm = _unit(_perp(n, ui))
    flat = a_norm <= 1e-9
    a[flat] = _unit(_perp(np.broadcast_to(UP, ui[flat].shape), ui[flat]))[0]
    nv = (n * vi).sum(axis=1)
    sign = np.where(nv > 0.0, 1.0, -1.0)
    if split:
        tie = np.abs(nv) <= 1e-9 * np.maximum(_norm(vi), 1.0)
        side = np.where(dp[tie, 0] != 0.0, dp[tie, 0], dp[tie, 1])
        climb = np.where(side < 0.0, 1.0, -1.0)  # the final command's vertical sign
        sign[tie] = climb * np.where(a[tie, 2] >= 0.0, 1.0, -1.0)
    out = a * sign[:, None]
    return ref_miss_sign(vi, vj, dp, out) if miss else out


def ref_miss_sign(vi, vj, dp, d):
    """``d`` with each row's sign set so that ``d . m_i > 0`` (kept where that ties)."""
    w = vi - vj
    ww = (w * w).sum(axis=1)
    tgo = np.where(ww > 0.0, (dp * w).sum(axis=1) / np.where(ww > 0.0, ww, 1.0), 0.0)
    m = w * tgo[:, None] - dp
    am = (d * m).sum(axis=1)
    flip = (am < 0.0) & (np.abs(am) > 1e-9 * _norm(m))
    return np.where(flip[:, None], -d, d)


def ref_in(vi, vj, dp, miss=False):
    n = ref_normal(vj, dp, vi)
    vic = _perp(vi, n)
    rate = (np.cross(dp, vj - vic) * n).sum(axis=1)
    side, side_norm = _unit(np.cross(vic, n))
    flat = side_norm <= 1e-9
    side[flat] = _unit(np.cross(vi[flat], dp[flat]))[0]
    sign = np.where(rate >= -1e-12 * _norm(dp) * _norm(vj - vic), 1.0, -1.0)
    out = side * sign[:, None]
    return ref_miss_sign(vi, vj, dp, out) if miss else out


def ref_step3d(pos, vel, speed, wmax, slots, accel, dt):
    v, V = vel[slots], speed[slots]
    u = np.where(V[:, None] > 0, v / np.where(V > 0, V, 1.0)[:, None], 0.0)
    a = _perp(accel, u)
    size = _norm(a)
    n = a / np.where(size > 0, size, 1.0)[:, None]
    ang = np.where(V > 0, np.minimum(size, V * wmax[slots]) * dt / np.where(V > 0, V, 1.0), 0)
    v_new = (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * n) * V[:, None]
    return pos[slots] + v_new * dt, v_new


# -- engagements -------------------------------------------------------------------
def _engagements(rng, n):
    """Random 3-D engagements, with planar, head-on, vertical and degenerate rows mixed in."""
    vi = rng.normal(0.0, 20.0, (n, 3))
    vj = rng.normal(0.0, 20.0, (n, 3))
    dp = rng.normal(0.0, 500.0, (n, 3))
    kind = rng.integers(0, 6, n)
    planar = kind == 1
    vi[planar, 2] = vj[planar, 2] = dp[planar, 2] = 0.0
    head_on = kind == 2  # v_j along the LOS: no collision plane
    vj[head_on] = -dp[head_on] / 25.0
    vertical = kind == 3  # vertical LOS as well
    dp[vertical] = [0.0, 0.0, 300.0]
    vj[vertical] = [0.0, 0.0, -12.0]
    along = kind == 4  # v_i along the plane normal
    vi[along] = np.cross(vj[along], dp[along]) * 1e-4
    return vi, vj, dp


@settings(max_examples=60, deadline=None)
@given(seed=seeds, n=st.integers(1, 30))
def test_collision_plane_kernels_match_their_source_and_the_array_formulas(seed, n):
    vi, vj, dp = _engagements(np.random.default_rng(seed), n)
    np.testing.assert_allclose(collision_plane_normal(vj, dp, vi), ref_normal(vj, dp, vi),
                               atol=1e-12)
    for which, want in ((0, ref_out(vi, vj, dp, False)), (1, ref_out(vi, vj, dp, True)),
                        (2, ref_in(vi, vj, dp)), (3, ref_out(vi, vj, dp, False, miss=True)),
                        (4, ref_in(vi, vj, dp, miss=True))):
        for fn in (_directions, py(_directions)):
            out = np.empty((n, 3))
            fn(vi, vj, dp, which, out)
            np.testing.assert_allclose(out, want, atol=1e-12)
    np.testing.assert_allclose(out_of_plane(vi, vj, dp), ref_out(vi, vj, dp, False), atol=1e-12)
    np.testing.assert_allclose(in_plane(vi, vj, dp), ref_in(vi, vj, dp), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(seed=seeds, n=st.integers(1, 30), gain=st.floats(0.1, 3.0))
def test_homing_kernels_match_their_source_and_the_array_formulas(seed, n, gain):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-2000.0, 2000.0, (n, 3))
    dest = rng.uniform(-2000.0, 2000.0, (n, 3))
    at = rng.random(n) < 0.1  # arrived: no direction to the destination
    dest[at] = pos[at]
    heading = rng.uniform(-np.pi, np.pi, n)
    speed = rng.uniform(5.0, 30.0, n)
    vel = rng.normal(0.0, 1.0, (n, 3))
    vel *= (speed / np.sqrt((vel * vel).sum(axis=1)))[:, None]
    ahead = rng.random(n) < 0.2  # destination dead ahead: the proportional band
    dest[ahead] = pos[ahead] + 50.0 * vel[ahead]
    wmax = rng.uniform(0.02, 0.3, n)
    r_min = speed / wmax
    dt = 0.5
    want = ref_heading_change(pos, heading, dest, r_min, wmax, dt, gain)
    np.testing.assert_allclose(dubins_heading_change(pos, heading, dest, r_min, wmax, dt, gain),
                               want, rtol=0, atol=1e-12)
    want3 = ref_accel_3d(pos, vel, dest, r_min, wmax, dt, gain)
    np.testing.assert_allclose(dubins_accel_3d(pos, vel, dest, r_min, wmax, dt, gain), want3,
                               rtol=0, atol=1e-9)
    # the fleet form: chosen slots, NaN destinations inactive
    dest[rng.random(n) < 0.3] = np.nan
    slots = np.sort(rng.choice(n, size=rng.integers(1, n + 1), replace=False)).astype(np.int64)
    has = ~np.isnan(dest[slots, 0])
    for fn in (_home_planar, py(_home_planar)):
        dpsi, accel, active = np.empty(slots.size), np.empty((slots.size, 3)), np.empty(
            slots.size, bool)
        fn(pos, dest, heading, speed, r_min, wmax, slots, dt, gain, dpsi, accel, active, 0.0)
        assert active.tolist() == has.tolist()
        assert not accel[~has].any()
        s = slots[has]
        d = ref_heading_change(pos[s], heading[s], dest[s], r_min[s], wmax[s], dt, gain)
        a = speed[s] * d / dt
        want_a = np.c_[-np.sin(heading[s]) * a, np.cos(heading[s]) * a]
        # an arrived UAV's destination lies on C+ itself: inside or not is decided by
        # the last bit of hypot (Python's math.hypot and the C library's differ there),
        # and either turn is right; the others must agree
        edge = (dest[s, :2] == pos[s, :2]).all(axis=1)
        np.testing.assert_allclose(accel[has, :2][~edge], want_a[~edge], atol=1e-9)
        np.testing.assert_allclose(np.abs(accel[has, :2][edge]), np.abs(want_a[edge]),
                                   atol=1e-9)
    for fn in (_home_3d, py(_home_3d)):
        accel, active = np.empty((slots.size, 3)), np.empty(slots.size, bool)
        fn(pos, vel, dest, r_min, wmax, slots, dt, gain, accel, active, 0.0)
        assert active.tolist() == has.tolist()
        assert not accel[~has].any()
        s = slots[has]
        np.testing.assert_allclose(
            accel[has], ref_accel_3d(pos[s], vel[s], dest[s], r_min[s], wmax[s], dt, gain),
            atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(seed=seeds, n=st.integers(1, 30), m=st.integers(0, 120))
def test_rca2d_decide_kernel_is_threat_selection_then_step_4(seed, n, m):
    """Steps 2-4 in one pass: the threat of the array code, Eq. (2.8), the turn of Step 4."""
    from desim.sensing import Sensed

    rng = np.random.default_rng(seed)
    i = np.sort(rng.integers(0, n, m)).astype(np.int64)
    j = ((i + rng.integers(1, max(n, 2), m)) % max(n, 2)).astype(np.int64)
    dp = np.c_[rng.normal(0.0, 5000.0, (m, 2)), np.zeros(m)]
    vj = np.c_[rng.normal(0.0, 50.0, (m, 2)), np.zeros(m)]
    vel = np.c_[rng.normal(0.0, 50.0, (n, 2)), np.zeros(n)]
    head_on = rng.random(m) < 0.3  # LOS rate zero to rounding
    vj[head_on] = vel[i[head_on]] - dp[head_on] / 30.0
    heading = rng.uniform(-np.pi, np.pi, n)
    speed, r_min = rng.uniform(5.0, 30.0, n), rng.uniform(100.0, 900.0, n)
    coop = rng.random(n) < 0.8
    r_des, lam = float(rng.uniform(1000.0, 8000.0)), float(rng.uniform(0.0, 1.0))
    own = OwnState(pos=np.zeros((n, 3)), vel=vel, heading=heading, speed=speed, r_min=r_min,
                   cooperative=coop)
    th = _least_tgo_arrays(own, Sensed(i, j, dp, vj), r_des)
    rows, pair = th.rows, th.pair
    R = turn_radius(r_min[rows], th.zem, r_des, lam)
    dv = vj[pair] - vel[rows]
    rate = (dp[pair, 0] * dv[:, 1] - dp[pair, 1] * dv[:, 0]) / (dp[pair, 0] ** 2 + dp[pair, 1] ** 2)
    scale = np.hypot(dv[:, 0], dv[:, 1]) / np.hypot(dp[pair, 0], dp[pair, 1])
    a = np.where(rate >= -1e-12 * scale, -1.0, 1.0) * speed[rows] ** 2 / R
    idle = np.setdiff1d(np.arange(n), rows)
    for fn in (_decide_planar, py(_decide_planar)):
        accel, active = np.full((n, 3), 7.0), np.zeros(n, bool)
        partner, zem, tgo = np.zeros(n, np.int64), np.zeros(n), np.zeros(n)
        k = fn(i, j, dp, vj, vel, heading, speed, r_min, coop, r_des, lam, accel, active,
               partner, zem, tgo)
        assert k == rows.size
        assert np.flatnonzero(active).tolist() == rows.tolist()
        assert partner[rows].tolist() == j[pair].tolist()
        np.testing.assert_array_equal(zem[rows], th.zem)  # the same bits
        np.testing.assert_array_equal(tgo[rows], th.tgo)
        np.testing.assert_allclose(accel[rows, 0], -np.sin(heading[rows]) * a, rtol=1e-13)
        np.testing.assert_allclose(accel[rows, 1], np.cos(heading[rows]) * a, rtol=1e-13)
        assert not accel[rows, 2].any() and not accel[idle].any()
        assert (partner[idle] == -1).all()
        assert np.isnan(zem[idle]).all() and np.isnan(tgo[idle]).all()


@settings(max_examples=60, deadline=None)
@given(seed=seeds, n=st.integers(1, 30))
def test_kinematic3d_kernel_matches_its_source_and_the_array_formula(seed, n):
    rng = np.random.default_rng(seed)
    speed = rng.uniform(0.0, 30.0, n)
    speed[rng.random(n) < 0.2] = 0.0
    vel = rng.normal(0.0, 1.0, (n, 3))
    vel *= (speed / np.sqrt((vel * vel).sum(axis=1)))[:, None]
    pos = rng.uniform(-500.0, 500.0, (n, 3))
    wmax = rng.uniform(0.05, 0.5, n)
    slots = np.sort(rng.choice(n, size=rng.integers(1, n + 1), replace=False)).astype(np.int64)
    accel = rng.normal(0.0, 5.0, (slots.size, 3))
    want_p, want_v = ref_step3d(pos, vel, speed, wmax, slots, accel, 0.2)
    for fn in (_step, py(_step)):
        p, v, h = pos.copy(), vel.copy(), np.zeros(n)
        fn(p, v, h, speed, wmax, slots, accel, 0.2)
        np.testing.assert_allclose(p[slots], want_p, atol=1e-9)
        np.testing.assert_allclose(v[slots], want_v, atol=1e-9)
        np.testing.assert_allclose(h[slots], np.arctan2(want_v[:, 1], want_v[:, 0]), atol=1e-12)
        np.testing.assert_allclose(np.sqrt((v[slots] ** 2).sum(axis=1)), speed[slots], atol=1e-9)
        others = np.setdiff1d(np.arange(n), slots)
        assert np.array_equal(p[others], pos[others])


@settings(max_examples=60, deadline=None)
@given(seed=seeds, n=st.integers(1, 30), m=st.integers(0, 120))
def test_least_tgo_kernel_matches_its_source_and_the_array_formulas(seed, n, m):
    """Steps 2-3 of 2.4.1 in the plane: the kernel gives the array code's bits."""
    from desim.sensing import Sensed

    rng = np.random.default_rng(seed)
    i = np.sort(rng.integers(0, n, m)).astype(np.int64)
    j = ((i + rng.integers(1, max(n, 2), m)) % max(n, 2)).astype(np.int64)
    dp = rng.normal(0.0, 5000.0, (m, 3))
    vj = rng.normal(0.0, 50.0, (m, 3))
    vel = rng.normal(0.0, 50.0, (n, 3))
    still = rng.random(m) < 0.1  # no relative motion: tgo -inf
    vj[still] = vel[i[still]]
    tie = rng.random(m) < 0.2  # equal tgo with another pair of the same UAV
    dp[tie], vj[tie] = dp[np.maximum(np.flatnonzero(tie) - 1, 0)], vj[
        np.maximum(np.flatnonzero(tie) - 1, 0)]
    coop = rng.random(n) < 0.8
    r_des = rng.uniform(1000.0, 8000.0, n)
    own = OwnState(pos=np.zeros((n, 3)), vel=vel, heading=np.zeros(n), speed=np.ones(n),
                   r_min=np.ones(n), cooperative=coop)
    def level(a):
        return np.concatenate([a[:, :2], np.zeros((a.shape[0], 1))], axis=1)

    flat = Sensed(i, j, level(dp), level(vj))
    flat_own = OwnState(pos=own.pos, vel=level(vel), heading=own.heading, speed=own.speed,
                        r_min=own.r_min, cooperative=coop)
    want = _least_tgo_arrays(flat_own, flat, r_des)  # the array code, on the plane
    got = most_imminent(own, Sensed(i, j, dp, vj), r_des, planar=True)
    for fn in (_least_tgo, py(_least_tgo)):
        rows, pick = np.empty(n, np.int64), np.empty(n, np.int64)
        z, t = np.empty(n), np.empty(n)
        k = fn(i, dp, vj, vel, coop, r_des, rows, pick, z, t)
        for a, b in ((rows[:k], want.rows), (pick[:k], want.pair), (z[:k], want.zem),
                     (t[:k], want.tgo), (got.rows, want.rows), (got.zem, want.zem)):
            assert a.tolist() == b.tolist()
