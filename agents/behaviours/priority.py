"""The fixed priority order of the thesis' behaviours (6.3).

Larger wins: collision avoidance > prosecution > rendezvous > search > homing.
A behaviour of a plugin chooses its own ``priority`` and fits in anywhere.
"""

#: Priority of each behaviour of :mod:`desim.agents`, by its ``name``.
PRIORITY = {
    "avoidance": 60,
    "prosecution": 50,
    "rendezvous": 40,
    "search": 20,
    "homing": 10,
}
