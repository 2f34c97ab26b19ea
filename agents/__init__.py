"""Vehicles and behaviours: fleet state, vehicle models, collision avoidance,
homing, search, prosecution, coalition algorithms and targets."""
