"""Plots of runs and sweeps (matplotlib, written atomically).

:mod:`~desim.plots.runs` draws a run's tracks and one UAV's state,
:mod:`~desim.plots.timeline` the coalition timeline and the animation,
:mod:`~desim.plots.sweeps` a sweep metric against a grid key.
"""
