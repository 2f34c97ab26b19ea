"""Two-UAV encounters of Fig. 2.1 for the avoidance tests."""

from __future__ import annotations

import math

import numpy as np

from desim.agents.avoidance import METHODS
from desim.agents.behaviours.avoidance import Avoidance
from desim.agents.behaviours.homing import Homing
from desim.agents.vehicles import MODELS
from desim.world import World
from tests.conftest import MILE, V500

W5 = math.radians(5.0)


def pair_world(theta1_deg: float, theta2_deg: float, method: str, *,
               model: str = "kinematic2d", **law: float) -> World:
    """U1 at (0, 0) and U2 at (10 mi, 0) with the engagement angles of Fig. 2.1, at
    500 mph and 5 deg/s, sensing 10 mi, each bound 60 mi ahead; ``law`` goes to the
    avoidance law."""
    w = World(dt=1.0, seed=0, model=MODELS[model]())
    h2 = math.pi - math.radians(theta2_deg)
    for uid, p, h in ((1, (0.0, 0.0, 0.0), math.radians(theta1_deg)),
                      (2, (10 * MILE, 0.0, 0.0), h2)):
        far = np.array(p) + 60 * MILE * np.array([math.cos(h), math.sin(h), 0.0])
        w.spawn(id=uid, pos=p, heading=h, speed=V500, turn_rate_max=W5,
                sensor_range=10 * MILE, dest=far)
    cls = METHODS[method]  # each law takes the keywords it declares (as a scenario's)
    w.add_behaviour(Avoidance(cls(**{k: v for k, v in law.items() if k in cls.params})))
    w.add_behaviour(Homing(planar=model == "kinematic2d"))
    return w


def min_separation(w: World, seconds: float) -> float:
    """Run ``w`` for ``seconds`` and return the least distance of its two UAVs, m."""
    best = math.inf

    def hook(world: World, t: float) -> None:
        nonlocal best
        p = world.fleet.pos[world.fleet.live()]
        best = min(best, float(np.linalg.norm(p[0] - p[1])))

    w.add_hook(hook)
    w.run(seconds)
    return best
