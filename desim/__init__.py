"""desim — a discrete-event simulator for multi-UAV missions.

The kernel: :class:`~desim.world.World` (one SimPy clock, the fleet tick and
the trace), :func:`~desim.run.run`, the command line and the sweeps.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("desim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
