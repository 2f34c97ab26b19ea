"""Time-to-go and ZEM (Eqs. 2.3-2.5, 2.16) and the turning encounter (Eq. 2.14)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.agents.geometry.conflict import (
    los_rate_2d,
    time_to_go,
    turning_min_separation_angle,
    turning_positions,
    zem,
    zem_tgo,
)

finite = st.floats(-1e4, 1e4, allow_nan=False)


@pytest.mark.parametrize(
    ("dp", "dv", "tgo", "miss"),
    [
        # head-on, 10 m apart, closing at 2 m/s: meet in 5 s
        ([-10.0, 0.0], [2.0, 0.0], 5.0, 0.0),
        # passing with 3 m lateral offset
        ([-10.0, 3.0], [2.0, 0.0], 5.0, 3.0),
        # diverging: closest approach was 5 s ago, 4 m apart then
        ([10.0, 4.0], [2.0, 0.0], -5.0, 4.0),
        # right-angle crossing: p1=(0,-4) moving +y at 1, p2=(-3,0) moving +x at 1
        ([3.0, -4.0], [-1.0, 1.0], 3.5, math.sqrt(0.5)),
        # 3-D: vertical offset 2 m on a head-on course
        ([-10.0, 0.0, 2.0], [2.0, 0.0, 0.0], 5.0, 2.0),
    ],
)
def test_hand_computed_cases(dp, dv, tgo, miss):
    dp, dv = np.array(dp), np.array(dv)
    assert time_to_go(dp, dv) == pytest.approx(tgo)
    assert zem(dp, dv) == pytest.approx(miss, abs=1e-12)


def test_zero_relative_velocity_never_closes():
    dp, dv = np.array([5.0, 0.0]), np.zeros(2)
    assert time_to_go(dp, dv) == -np.inf
    assert zem(dp, dv) == pytest.approx(5.0)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6))
def test_zem_is_the_minimum_of_the_sampled_separation(xs):
    dp, dv = np.array(xs[:3]), np.array(xs[3:])
    if np.dot(dv, dv) < 1e-6:
        return
    z, tgo = zem_tgo(dp, dv)
    # closed form of Eq. (2.5)
    closed = math.sqrt(max(0.0, np.dot(dp, dp) * np.dot(dv, dv) - np.dot(dp, dv) ** 2)
                       / np.dot(dv, dv))
    # the closed form loses ~sqrt(eps)|dp| to cancellation; the code's form does not
    assert z == pytest.approx(closed, rel=1e-6, abs=1e-7 * max(1.0, np.linalg.norm(dp)))
    # brute force over tau around tgo: nothing closer
    taus = tgo + np.linspace(-10, 10, 2001) * max(1.0, abs(tgo))
    sep = np.linalg.norm(dp[None] + dv[None] * taus[:, None], axis=1)
    assert sep.min() >= z - 1e-6 * max(1.0, np.linalg.norm(dp))


def test_vectorised_over_pairs():
    dp = np.array([[-10.0, 0.0], [-10.0, 3.0], [10.0, 4.0]])
    dv = np.array([[2.0, 0.0], [2.0, 0.0], [2.0, 0.0]])
    np.testing.assert_allclose(time_to_go(dp, dv), [5, 5, -5])
    np.testing.assert_allclose(zem(dp, dv), [0, 3, 4], atol=1e-12)


def test_los_rate_matches_step4_formula():
    # U_i at origin heading psi_i, U_j at (r cos th, r sin th) heading psi_j
    rng = np.random.default_rng(3)
    for _ in range(50):
        r, th, pi_, pj, V = rng.uniform(1, 10), *rng.uniform(-np.pi, np.pi, 3), 2.0
        dp = np.array([r * np.cos(th), r * np.sin(th)])
        dv = V * np.array([np.cos(pj) - np.cos(pi_), np.sin(pj) - np.sin(pi_)])
        step4 = (V * np.sin(pj - th) - V * np.sin(pi_ - th)) / r
        assert los_rate_2d(dp, dv) == pytest.approx(step4)


@pytest.mark.parametrize(("theta1", "theta2"), [(0.0, 0.0), (15.0, 45.0), (0.0, 45.0),
                                                (-30.0, 60.0), (45.0, 45.0)])
@pytest.mark.parametrize("r_over_R", [2.0, 5.0, 12.0])
def test_eq_2_14_against_numerical_turning(theta1, theta2, r_over_R):
    """The heading change at minimum separation, Eq. (2.14), equals a fine numerical search."""
    R = 1.0
    r = r_over_R * R
    t1, t2 = math.radians(theta1), math.radians(theta2)
    dpsi = np.linspace(0.0, 2.0 * math.pi, 400001)
    p1, p2 = turning_positions(t1, t2, r, R, dpsi)
    sep = np.linalg.norm(p1 - p2, axis=1)
    k = int(np.argmin(sep))
    closed = float(turning_min_separation_angle(t1, t2, r, R))
    assert closed == pytest.approx(dpsi[k], abs=1e-4)


def test_turning_positions_start_where_fig_2_3_puts_them():
    p1, p2 = turning_positions(0.3, -0.2, 7.0, 2.0, np.array([0.0]))
    np.testing.assert_allclose(p1[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(p2[0], [7.0, 0.0], atol=1e-12)
