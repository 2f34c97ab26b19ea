"""The coalition protocol of a search-and-prosecute mission (Fig. 4.2, 5.2.2-5.4).

Event-driven SimPy logic on the world's clock, per UAV only where a protocol
event happens. :class:`Mission` holds what the roles share and hands each
event to the role it concerns, one module each:

* detection (:mod:`~desim.agents.mission.detection`, a tick hook): who leads
  a target it sees, who points searchers at one;
* the leader (:mod:`~desim.agents.mission.leader`, a process per detection):
  S1 alone, or S2 request, proposals, decision and retries;
* the members (:mod:`~desim.agents.mission.member`): answering a request,
  hearing the decision, the go-ahead;
* tracking (:mod:`~desim.agents.mission.tracking`): the leader's updates on a
  manoeuvring target (5.4.3), the follow near the boundary (5.5.3);
* strikes (:mod:`~desim.agents.mission.strikes`, a tick hook);
* the global solution (:mod:`~desim.agents.mission.global_plan`, 4.4);
* what each UAV knows of taken targets (:mod:`~desim.agents.mission.knowledge`).

Every phase change goes through the functions of
:mod:`~desim.agents.mission.state`; messages reach their role through
:attr:`Mission.handlers`, one handler per message type.

ETA (5.3): stationary target — roundabout path at the minimum radius from the
go-ahead pose; constant velocity — Algorithm 5.1 interception; manoeuvring —
roundabout path to the detection point (5.3.3). Strikes on stationary and
constant-velocity targets are simultaneous (4.3, 5.4.2): each member flies the
roundabout path whose radius makes it arrive at the coalition time.
Manoeuvring targets are struck one member after another as each arrives
(5.4.3), the aim point following the ``target_update`` messages the leader
floods every ``update_every`` seconds while it sees the target.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from desim.agents.mission.detection import Detection
from desim.agents.mission.eta import eta
from desim.agents.mission.global_plan import plan_globally
from desim.agents.mission.knowledge import TakenTargets
from desim.agents.mission.leader import Leader
from desim.agents.mission.member import Member
from desim.agents.mission.plans import Plan
from desim.agents.mission.state import SEARCH
from desim.agents.mission.strikes import Striker
from desim.agents.mission.timing import Timing
from desim.agents.mission.tracking import Tracker
from desim.agents.targets import Targets
from desim.network.messages import (
    Ack,
    Confirm,
    Decision,
    Delivery,
    DirectedSearch,
    Message,
    Proposal,
    Request,
    TargetUpdate,
)

if TYPE_CHECKING:  # pragma: no cover
    from desim.network.radio import Radio
    from desim.world import World


class Mission:
    """Search-and-prosecute mission logic on a world and its radio.

    Parameters
    ----------
    world : World
    radio : Radio
    targets : Targets
    algorithm : str
        ``ptcfa``, ``ocfa`` or ``pso``.
    timing : Timing
    rng : numpy.random.Generator
        Stream for the algorithms that draw (PSO).
    margin : float, m
        Moving targets whose course reaches the boundary within this are
        followed before a request (5.5.3).
    """

    def __init__(self, world: World, radio: Radio, targets: Targets, algorithm: str,
                 timing: Timing, rng: np.random.Generator, *, margin: float = 0.0) -> None:
        self.world, self.radio, self.targets = world, radio, targets
        self.margin = float(margin)
        self.algorithm, self.timing, self.rng = algorithm, timing, rng
        self.knowledge = TakenTargets(grace=timing.retry)
        self.leading: dict[int, int] = {}  # leader id -> target id
        # leaders that offered themselves to their own coalition, until its decision
        self.offered: set[int] = set()
        self.plans: dict[int, Plan] = {}  # request id -> plan
        self.member_plan: dict[int, Plan] = {}
        self.tracking: dict[int, Plan] = {}  # leader id -> plan of the target it follows
        self.watching: dict[int, int] = {}  # leader id -> target near the boundary
        self.proposals: dict[int, list[Proposal]] = {}  # request id -> proposals heard
        self.last_seen: dict[int, np.ndarray] = {}  # target id -> last reported position
        self.queue: dict[int, list[Plan]] = {}  # the global solution's later assignments
        self.attempts = 0
        self.formed = 0
        self.cancelled = 0
        self._plan_ids = 0
        self.compute_s: list[float] = []
        self.mission_time: float | None = None
        self.global_plan = False
        self.detection = Detection(self)
        self.leader = Leader(self)
        self.member = Member(self)
        self.tracker = Tracker(self)
        self.striker = Striker(self)
        #: What a delivery of each message type does, by the message's class.
        self.handlers: dict[type[Message], Callable[[Delivery], None]] = {
            Request: self.member.heard_request,
            Proposal: self.member.heard_proposal,
            Decision: self.member.heard_decision,
            TargetUpdate: self._heard_update,
            DirectedSearch: self._heard_directed_search,
            Ack: self.member.heard_ack,
            Confirm: self.member.heard_confirm,
        }

    # -- wiring ----------------------------------------------------------------
    def attach(self) -> None:
        """Register the tick hook and the radio subscription."""
        self.world.add_hook(self._tick)
        self.radio.subscribe(None, self._on_delivery)

    def plan_globally(self, *, max_iter: int = 5000) -> None:
        """Assign every known stationary target at once (4.4); see
        :func:`~desim.agents.mission.global_plan.plan_globally`."""
        plan_globally(self, max_iter=max_iter)

    def new_plan_id(self) -> int:
        """The next coalition id (1, 2, ...)."""
        self._plan_ids += 1
        return self._plan_ids

    def trace(self, kind: str, **kw: Any) -> None:
        """Add a trace row at the current time."""
        self.world.trace.event(self.world.now, kind, **kw)

    # -- per tick ---------------------------------------------------------------
    def _tick(self, world: World, t: float) -> None:
        tg = self.targets
        if t > 0:
            tg.step(world.dt)
        self.striker(t)
        if not np.count_nonzero(tg.alive):
            if self.mission_time is None:
                self.mission_time = t
                world.stop()
            return
        if not self.global_plan:
            self.detection(t)

    # -- shared knowledge ----------------------------------------------------------
    def taken(self, uid: int, tid: int) -> bool:
        """Whether ``uid`` knows a coalition is (still) on its way to ``tid``: it is in it,
        it is tracking the target for one, or it heard of one due to strike no more than
        ``retry`` s ago."""
        f = self.world.fleet
        if f.task[f.slot(uid)] == tid:
            return True
        plan = self.tracking.get(uid)
        if plan is not None and plan.target == tid:
            return True
        return self.knowledge.heard(uid, tid, self.world.now)

    def sees(self, uid: int, tid: int) -> bool:
        """Whether ``uid`` has the live target ``tid`` within its sensor range now."""
        f, tg = self.world.fleet, self.targets
        k = tg.index(tid)
        if not tg.alive[k]:
            return False
        s = f.slot(uid)
        tx, ty = tg.pos[k].tolist()
        x, y = f.pos[s, :2].tolist()
        return math.hypot(tx - x, ty - y) <= float(f.sensor_range[s])

    def eta(self, uid: int, tid: int, t_start: float, target_pos: np.ndarray,
            target_vel: np.ndarray, t_obs: float) -> float:
        """ETA of ``uid`` to ``tid`` from its pose at ``t_start``, the target seen at
        ``t_obs`` (:func:`~.eta.eta`)."""
        return eta(self.world, self.targets, uid, tid, t_start, target_pos, target_vel, t_obs)

    # -- messages ------------------------------------------------------------------
    def _on_delivery(self, d: Delivery) -> None:
        handler = self.handlers.get(type(d.message))
        if handler is not None:
            handler(d)

    def _heard_update(self, d: Delivery) -> None:
        m: TargetUpdate = d.message  # type: ignore[assignment]
        self.last_seen[m.target] = np.asarray(m.target_pos[:2], dtype=float)
        # a coalition is still prosecuting it (strikes on a manoeuvring target come
        # one by one, often after the planned time)
        self.knowledge.extend(d.uav, m.target, d.t + 2 * self.timing.update_every)

    def _heard_directed_search(self, d: Delivery) -> None:
        m: DirectedSearch = d.message  # type: ignore[assignment]
        if self.taken(d.uav, m.target):
            return
        f = self.world.fleet
        s = f.slot(d.uav)
        if f.phase[s] == SEARCH:  # steer the search to where the target was seen
            f.waypoint[s] = m.target_pos[:2]

    # -- metrics -------------------------------------------------------------------
    def summary(self, duration: float) -> dict[str, Any]:
        """Mission metrics."""
        tg = self.targets
        n = len(tg)
        done = int((~tg.alive).sum())
        tr = self.world.trace
        return {
            "mission_time": self.mission_time if self.mission_time is not None else duration,
            "targets_destroyed": done,
            "targets_total": n,
            "percent_completed": 100.0 * done / n if n else 100.0,
            "coalitions_formed": self.formed,
            "coalition_attempts": self.attempts,
            "mean_coalition_compute_s": float(np.mean(self.compute_s)) if self.compute_s
            else float("nan"),
            "strikes": tr.count("strike"),
            "aborts": tr.count("abort"),
            "incomplete_strikes": self.striker.incomplete,
            "coalitions_cancelled": self.cancelled,
            "declines": tr.count("decline"),
        }


__all__ = ["Mission", "Plan", "Timing"]
