"""Per-UAV mission state, registered as fleet columns."""

from __future__ import annotations

import numpy as np

from desim.fleet import Fleet

#: Mission phases in ``fleet.phase`` (the order matters: STRIKE and TRACK are the
#: phases that steer at ``fleet.aim``, every phase but SEARCH belongs to prosecution).
SEARCH = 0  # random search (4.5.1)
HOLD = 1  # answered a request: fly straight to the go-ahead location (5.2.2)
COMMITTED = 2  # chosen for a coalition, before its go-ahead time: still straight
STRIKE = 3  # on the strike path after the go-ahead time (4.3, 5.4)
TRACK = 4  # a leader following a manoeuvring target until a member sees it (5.4.3)
PHASE_NAMES = {SEARCH: "search", HOLD: "hold", COMMITTED: "committed", STRIKE: "strike",
               TRACK: "track"}


def attach_mission_columns(fleet: Fleet, n_resources: int) -> None:
    """Register the mission's per-UAV columns (once per fleet).

    Columns: ``resources`` (n_resources,), ``phase``, ``task`` (target id or -1),
    ``go_ahead`` and ``strike_t`` (s), ``aim`` (m, 2), ``turn_r`` (m),
    ``turn_dir`` (+1 counter-clockwise, -1 clockwise, 0 straight), ``waypoint``
    (m, 2), ``hold_until`` (s).
    """
    if "phase" in fleet.columns:
        return
    fleet.add_column("resources", (n_resources,), np.float64, 0.0)
    fleet.add_column("phase", (), np.int8, SEARCH)
    fleet.add_column("task", (), np.int64, -1)
    fleet.add_column("go_ahead", (), np.float64, np.nan)
    fleet.add_column("strike_t", (), np.float64, np.nan)
    fleet.add_column("aim", (2,), np.float64, np.nan)
    fleet.add_column("turn_r", (), np.float64, np.nan)
    fleet.add_column("turn_dir", (), np.int8, 0)
    fleet.add_column("waypoint", (2,), np.float64, np.nan)
    fleet.add_column("hold_until", (), np.float64, np.nan)

