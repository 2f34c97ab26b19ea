"""Unit conversion at the edge: scenario files may use other length units.

Inside the simulator everything is SI (m, s, rad). A scenario's
``units.length`` applies to every length in the file; speeds are then
length per second.
"""

from __future__ import annotations

import math

#: Metres per unit.
LENGTH = {
    "m": 1.0,
    "km": 1000.0,
    "ft": 0.3048,
    "mi": 1609.344,
    "nmi": 1852.0,
}

DEG = math.pi / 180.0
