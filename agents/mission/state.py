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



# -- phase changes: every one the protocol makes, in one place --------------------

def to_search(fleet: Fleet, s: int, *, drop_task: bool = True, straight: bool = False) -> None:
    """Back to the search; ``drop_task`` forgets the target, ``straight`` ends a turn."""
    fleet.phase[s] = SEARCH
    if drop_task:
        fleet.task[s] = -1
    if straight:
        fleet.turn_dir[s] = 0


def to_hold(fleet: Fleet, s: int, target: int, until: float) -> None:
    """Answered a request for ``target``: fly straight until the go-ahead ``until`` (s)."""
    fleet.phase[s] = HOLD
    fleet.hold_until[s] = until
    fleet.task[s] = target


def to_committed(fleet: Fleet, s: int, target: int, go_ahead: float, strike_t: float) -> None:
    """Chosen for a coalition: straight until ``go_ahead``, strike at ``strike_t`` (s)."""
    fleet.phase[s] = COMMITTED
    fleet.task[s] = target
    fleet.go_ahead[s] = go_ahead
    fleet.strike_t[s] = strike_t


def to_strike(fleet: Fleet, s: int, aim: np.ndarray, radius: float, turn: int) -> None:
    """On the strike path: turn at ``radius`` (m) in ``turn``, then straight at ``aim``."""
    fleet.aim[s] = aim
    fleet.turn_r[s] = radius
    fleet.turn_dir[s] = turn
    fleet.phase[s] = STRIKE


def to_track(fleet: Fleet, s: int, aim: np.ndarray | None = None) -> None:
    """Follow a target (a leader's, 5.4.3 and 5.5.3): straight at ``aim``."""
    fleet.phase[s] = TRACK
    fleet.turn_dir[s] = 0
    if aim is not None:
        fleet.aim[s] = aim
