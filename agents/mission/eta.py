"""The ETA a UAV offers for a target (5.3)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from desim.agents.strike.intercept import intercept_point
from desim.agents.strike.roundabout import roundabout_eta
from desim.agents.targets import CONSTANT

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.targets import Targets
    from desim.world import World


def eta(world: World, targets: Targets, uid: int, tid: int, t_start: float,
        target_pos: np.ndarray, target_vel: np.ndarray, t_obs: float) -> float:
    """ETA of ``uid`` to target ``tid`` from its pose extrapolated to ``t_start`` (s).

    ``target_pos`` and ``target_vel`` are what was seen at ``t_obs`` (s); a
    constant-velocity target is extrapolated from then.

    Stationary target: the roundabout path at the minimum radius (4.3);
    constant velocity: the interception of Algorithm 5.1; manoeuvring: the
    roundabout path to the reported position (5.3.3). ``inf`` when no
    interception exists inside the region.
    """
    f = world.fleet
    s = f.slot(uid)
    g = f.positions_at(t_start, np.array([s]))[0, :2]
    psi, v, rmin = float(f.heading[s]), float(f.speed[s]), float(f.r_min[s])
    k = targets.index(tid)
    if targets.motion[k] == CONSTANT:
        lead = target_pos + target_vel * (t_start - t_obs)
        hit = intercept_point(g, psi, v, rmin, lead, target_vel, targets.region.bounds)
        return math.inf if hit is None else float(hit.time)
    return float(roundabout_eta(g, psi, v, rmin, target_pos))
