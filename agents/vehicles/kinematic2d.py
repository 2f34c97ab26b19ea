"""Planar kinematic UAV, Eq. (2.1), integrated as in Step 6 of 2.4.1."""

from __future__ import annotations

import functools
import math

import numpy as np

from desim.fleet import Fleet
from desim.jit import kernel, numba_loaded

#: Fewest slots for which a tick takes the array form while Numba is not loaded:
#: below it the Python loop of ``_step`` costs less than the array calls.
ARRAY_SLOTS = 16


class Kinematic2D:
    """Constant-speed planar UAV with a turn-rate limit.

    ``x' = V cos psi, y' = V sin psi, psi' = a / V`` (Eq. 2.1) with
    ``|a| <= V^2 / Rmin``, i.e. ``|psi'| <= turn_rate_max``. One tick updates
    the heading first and then moves along the new heading (Step 6 of 2.4.1):
    ``psi += psi' dt; x += V cos(psi) dt; y += V sin(psi) dt``.

    Only the component of the commanded acceleration along the left normal
    ``(-sin psi, cos psi)`` is used; altitude stays constant.
    """

    name = "kinematic2d"
    planar = True

    def attach(self, fleet: Fleet) -> None:
        """Nothing to register: the model's state is the fleet's heading and speed."""

    def step(self, fleet: Fleet, slots: np.ndarray, accel: np.ndarray, dt: float) -> None:
        """Advance ``slots`` by ``dt`` s under lateral acceleration ``accel`` (m/s^2).

        The compiled kernel once Numba is loaded; before, a fleet of
        :data:`ARRAY_SLOTS` or more takes the same step as array expressions
        (:func:`step_arrays`, the same bits, when NumPy runs the C library's
        ``sin`` and ``cos``), and a smaller one the kernel's source.
        """
        if len(slots) >= ARRAY_SLOTS and not numba_loaded() and _libm_numpy():
            step_arrays(fleet.heading, fleet.speed, fleet.turn_rate_max, fleet.pos, fleet.vel,
                        np.asarray(slots, dtype=np.int64), np.asarray(accel, dtype=np.float64),
                        float(dt))
            return
        _step(fleet.heading, fleet.speed, fleet.turn_rate_max, fleet.pos, fleet.vel,
              np.ascontiguousarray(slots, dtype=np.int64),
              np.ascontiguousarray(accel, dtype=np.float64), float(dt))


@kernel(interpret_first=True)
def _step(heading, speed, wmax, pos, vel, slots, accel, dt):  # pragma: no cover - compiled
    """Step 6 of 2.4.1 for each slot, in place (compiled; see :mod:`desim.jit`)."""
    two_pi = 2.0 * math.pi
    for k in range(slots.size):
        s = slots[k]
        psi = heading[s]
        v = speed[s]
        a_lat = -math.sin(psi) * accel[k, 0] + math.cos(psi) * accel[k, 1]
        rate = a_lat / v if v > 0 else 0.0
        w = wmax[s]
        rate = min(max(rate, -w), w)
        psi = (psi + rate * dt + math.pi) % two_pi - math.pi
        vx = v * math.cos(psi)
        vy = v * math.sin(psi)
        heading[s] = psi
        vel[s, 0] = vx
        vel[s, 1] = vy
        vel[s, 2] = 0.0
        pos[s, 0] += vx * dt
        pos[s, 1] += vy * dt


@functools.cache
def _libm_numpy() -> bool:
    """Whether NumPy's float64 ``sin`` and ``cos`` are the C library's here: NumPy
    without its AVX-512 paths (:func:`desim.simd.pinned`; a process that imported
    NumPy before desim on an AVX-512 CPU keeps the Python loop)."""
    from desim.simd import pinned

    return pinned()


def step_arrays(heading: np.ndarray, speed: np.ndarray, wmax: np.ndarray, pos: np.ndarray,
                vel: np.ndarray, slots: np.ndarray, accel: np.ndarray, dt: float) -> None:
    """``_step`` written with array expressions, in place: the same operations in the
    same order on each slot, so the same bits (tested; ``slots`` distinct).

    NumPy's ``sin``, ``cos`` and ``remainder`` of float64 give the C library's
    values and Python's ``%``, as the kernel's ``math`` calls do; ``minimum`` and
    ``maximum`` keep the first operand on a tie, as ``min`` and ``max`` do. For a
    large fleet in a process that has not loaded Numba (a short broadcast run of
    900 hovering UAVs: 0.1 ms a tick against 3 ms for the Python loop).
    """
    psi = heading[slots]
    v = speed[slots]
    a_lat = -np.sin(psi) * accel[:, 0] + np.cos(psi) * accel[:, 1]
    moving = v > 0
    rate = np.zeros(len(slots))
    np.divide(a_lat, v, out=rate, where=moving)
    w = wmax[slots]
    rate = np.minimum(np.maximum(rate, -w), w)
    psi = np.remainder(psi + rate * dt + math.pi, 2.0 * math.pi) - math.pi
    vx = v * np.cos(psi)
    vy = v * np.sin(psi)
    heading[slots] = psi
    vel[slots, 0] = vx
    vel[slots, 1] = vy
    vel[slots, 2] = 0.0
    pos[slots, 0] += vx * dt
    pos[slots, 1] += vy * dt
