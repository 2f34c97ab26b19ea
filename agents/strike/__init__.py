"""Strike geometry as pure functions: roundabout-path ETA (Eqs. 4.11-4.15),
the simultaneous-strike turn radius (4.3) and the earliest interception point
of a constant-velocity target (Algorithm 5.1)."""

from desim.agents.strike.intercept import Interception, intercept_point, region_exit
from desim.agents.strike.roundabout import (
    Pose,
    RoundaboutPath,
    roundabout_eta,
    roundabout_length,
    roundabout_path,
    roundabout_pose,
)
from desim.agents.strike.simultaneous import StrikePlan, strike_radius

__all__ = [
    "Interception",
    "Pose",
    "RoundaboutPath",
    "StrikePlan",
    "intercept_point",
    "region_exit",
    "roundabout_eta",
    "roundabout_length",
    "roundabout_path",
    "roundabout_pose",
    "strike_radius",
]
