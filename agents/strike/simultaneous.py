"""Simultaneous strike: the turn radius that makes the ETA equal the coalition time (4.3).

Each coalition member widens its roundabout path until its length over its
speed equals the coalition time ``tau_c`` broadcast by the leader; no member
talks to another. The radius has no closed form in Eqs. (4.14)/(4.15), so it
is found by bisection between two radii that give a shorter and a longer
arrival time than ``tau_c``.

Behaviour at the edges
----------------------
* ``tau_c`` shorter than the minimum-radius ETA (by more than ``tol``): the
  plan is the minimum radius; the UAV flies its fastest roundabout path and
  arrives ``eta - tau_c`` seconds late (``on_time`` is False, ``error > 0``).
* Target exactly dead ahead (or at the UAV's position): the straight path
  cannot be lengthened by a wider turn. If ``tau_c`` is longer than the straight-line time, the plan
  loops once round a counter-clockwise circle (``loop`` True) whose radius is
  found by bisection; if ``tau_c`` falls between the straight-line time and the
  one-loop time at the minimum radius, the nearer of the two is taken and
  ``on_time`` is False.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from desim.agents.strike.roundabout import roundabout_path

#: Doublings of the upper bracket before giving up (radius grows by 2**60).
_MAX_DOUBLINGS = 60
#: Bisection steps; each halves the radius bracket.
_MAX_BISECTIONS = 200


class StrikePlan(NamedTuple):
    """Turn radius for a simultaneous strike; fields broadcast like the inputs.

    Attributes
    ----------
    radius : ndarray, m
        Turn radius of the roundabout path to fly (``>= min_radius``).
    eta : ndarray, s
        Arrival time on that path (path length / speed).
    error : ndarray, s
        ``eta - coalition_time``; positive means late.
    on_time : ndarray of bool
        ``|error| <= tol``.
    loop : ndarray of bool
        The target is dead ahead and the path loops once before going straight
        (pass it as ``loop_ahead`` to :func:`~desim.agents.strike.roundabout_path`).
    """

    radius: np.ndarray
    eta: np.ndarray
    error: np.ndarray
    on_time: np.ndarray
    loop: np.ndarray


def strike_radius(
    position: np.ndarray,
    heading: np.ndarray | float,
    speed: np.ndarray | float,
    min_radius: np.ndarray | float,
    target: np.ndarray,
    coalition_time: np.ndarray | float,
    *,
    tol: float = 0.01,
) -> StrikePlan:
    """Turn radius whose roundabout-path ETA equals the coalition time (4.3).

    Parameters
    ----------
    position : array_like, shape (..., 2), m
        UAV position when it starts the manoeuvre (its go-ahead location).
    heading : array_like, shape (...), rad
        Counter-clockwise from +x.
    speed : array_like, shape (...), m/s
    min_radius : array_like, shape (...), m
        Minimum turn radius ``R_min = V / omega_max``.
    target : array_like, shape (..., 2), m
        Strike point (for a moving target, its predicted position at the
        coalition time, 5.4.2).
    coalition_time : array_like, shape (...), s
        Time from the start of the manoeuvre to the strike, ``tau_c``.
    tol : float, s
        Accepted ``|eta - tau_c|``.

    Returns
    -------
    StrikePlan
        See the module docstring for times shorter than the minimum ETA and
        for a target dead ahead.

    Examples
    --------
    >>> plan = strike_radius([0.0, 0.0], 0.0, 10.0, 50.0, [0.0, -400.0], 120.0)
    >>> bool(plan.on_time), round(float(plan.eta), 1)
    (True, 120.0)
    """
    if tol <= 0.0:
        raise ValueError("tol must be positive")
    p = np.asarray(position, dtype=float)
    t = np.asarray(target, dtype=float)
    psi = np.asarray(heading, dtype=float)
    v = np.asarray(speed, dtype=float)
    rmin = np.asarray(min_radius, dtype=float)
    tau = np.asarray(coalition_time, dtype=float)
    if np.any(v <= 0.0) or np.any(rmin <= 0.0):
        raise ValueError("speed and min_radius must be positive")
    if not np.all(np.isfinite(tau)):
        raise ValueError("coalition_time must be finite")
    shape = np.broadcast_shapes(p.shape[:-1], t.shape[:-1], psi.shape, v.shape,
                                rmin.shape, tau.shape)
    p = np.broadcast_to(p, (*shape, 2))
    t = np.broadcast_to(t, (*shape, 2))
    psi, v, rmin, tau = (np.broadcast_to(x, shape) for x in (psi, v, rmin, tau))

    def eta(radius: np.ndarray, loop: np.ndarray) -> np.ndarray:
        return roundabout_path(p, psi, radius, t, loop_ahead=loop).length / v

    no_loop = np.zeros(shape, dtype=bool)
    first = roundabout_path(p, psi, rmin, t)
    eta_min = first.length / v
    flat = first.turn == 0          # dead ahead or at the target: R has no effect
    eta_loop = eta(rmin, ~no_loop)
    # Errors are always formed as eta - tau so that the tests below and
    # ``on_time`` round the same way.
    loop = flat & (eta_min - tau < -tol) & (eta_loop - tau < tau - eta_min)
    lo = rmin.copy()
    eta_lo = np.where(loop, eta_loop, eta_min)
    need = (eta_lo - tau < -tol) & (~flat | loop)

    # Upper bracket: double the radius until the ETA passes tau_c.
    hi = rmin.copy()
    short = need.copy()
    for _ in range(_MAX_DOUBLINGS):
        if not short.any():
            break
        hi = np.where(short, 2.0 * hi, hi)
        short = need & (eta(hi, loop) < tau)
    # Bisection (the ETA is continuous and increasing in R off the heading line).
    radius = np.where(need, 0.5 * (lo + hi), rmin)
    for _ in range(_MAX_BISECTIONS):
        e = eta(radius, loop)
        open_ = need & (np.abs(e - tau) > tol)
        if not open_.any():
            break
        late = e > tau
        hi = np.where(open_ & late, radius, hi)
        lo = np.where(open_ & ~late, radius, lo)
        radius = np.where(open_, 0.5 * (lo + hi), radius)
    e = eta(radius, loop)
    err = e - tau
    return StrikePlan(radius[()], e[()], err[()], (np.abs(err) <= tol)[()], loop[()])
