"""The coalition protocol of a search-and-prosecute mission (Fig. 4.2, 5.2.2-5.4).

Event-driven SimPy logic on the world's clock, per UAV only where a protocol
event happens:

* **Detection** (a tick hook): a UAV that sees a live target it does not know
  to be taken becomes its leader (one target at a time; the lowest id first
  when several appear together).
* **Leader** (a process): S1 — it holds every required resource and is free:
  it strikes alone at once. S2 — it floods a request with the go-ahead time
  ``tau_G = t0 + 3 hmax hop_delay + window + decide`` (docs/MODEL.md), collects
  proposals until ``t0 + 2 hmax hop_delay + window``, adds itself when it can
  help, runs the coalition algorithm, and ``decide`` seconds later floods the
  decision (empty when infeasible, then it retries after ``retry`` s while it
  still sees the target, and forgets it otherwise).
* **Member** (on receiving a request): a free UAV with any required resource
  that predicts staying in range of the sender until ``tau_G`` waits
  ``window`` seconds after first hearing a request, answers the leader with
  the highest token (its id) with its ETA from its go-ahead location and its
  resources, and flies straight until the decision. Chosen: it keeps straight
  until ``tau_G`` and then flies the strike path; not chosen or no decision by
  ``tau_G``: it goes back to searching. A UAV in a coalition can lead another
  but not join it.
* **Strike** (a tick hook): a member that reaches its aim point strikes,
  spends its share of the requirement (:func:`desim.agents.coalition.consumption`),
  and searches again; the target is destroyed when its requirement is met.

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
import time
from collections import defaultdict
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial import cKDTree

from desim.agents.coalition import consumption, form_coalition
from desim.agents.mission.state import COMMITTED, HOLD, SEARCH, STRIKE, TRACK
from desim.agents.strike.intercept import intercept_point, region_exit
from desim.agents.strike.roundabout import roundabout_eta, roundabout_path
from desim.agents.strike.simultaneous import strike_radius
from desim.agents.targets import CONSTANT, MANOEUVRING, STATIONARY, Targets
from desim.jit import kernel
from desim.network.messages import (
    Decision,
    Delivery,
    DirectedSearch,
    Proposal,
    Request,
    TargetUpdate,
)
from desim.network.timing import LATE, call_at, exact_delay

if TYPE_CHECKING:  # pragma: no cover
    from desim.network.radio import Radio
    from desim.world import World


#: Above this many UAV-target pairs detection uses a k-d tree instead of a dense distance table.
_DENSE_PAIRS = 4096


def _sightings(uav_xy: np.ndarray, ranges: np.ndarray, target_xy: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(uav row, target row)`` with the target within the UAV's sensor range,
    by UAV row, then target row."""
    if uav_xy.shape[0] * target_xy.shape[0] <= _DENSE_PAIRS:
        return _dense_sightings(np.ascontiguousarray(uav_xy), np.ascontiguousarray(ranges),
                                np.ascontiguousarray(target_xy))
    # candidates of the largest range from one tree-to-tree query, then the exact test
    reach = float(ranges.max()) * (1.0 + 1e-9) + 1e-9
    cand = cKDTree(uav_xy).sparse_distance_matrix(cKDTree(target_xy), reach,
                                                  output_type="ndarray")
    rows, cols = cand["i"].astype(np.int64), cand["j"].astype(np.int64)
    d = uav_xy[rows] - target_xy[cols]
    keep = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= ranges[rows] * ranges[rows]
    rows, cols = rows[keep], cols[keep]
    order = np.lexsort((cols, rows))
    return rows[order], cols[order]


@kernel
def _dense_sightings(uav_xy, ranges, target_xy):  # pragma: no cover - compiled
    """:func:`_sightings` over all pairs (compiled loop)."""
    n, m = uav_xy.shape[0], target_xy.shape[0]
    rows = np.empty(n * m, dtype=np.int64)
    cols = np.empty(n * m, dtype=np.int64)
    k = 0
    for i in range(n):
        r2 = ranges[i] * ranges[i]
        for j in range(m):
            dx = uav_xy[i, 0] - target_xy[j, 0]
            dy = uav_xy[i, 1] - target_xy[j, 1]
            if dx * dx + dy * dy <= r2:
                rows[k] = i
                cols[k] = j
                k += 1
    return rows[:k].copy(), cols[:k].copy()


#: Answers of :func:`_closest_approach`.
_FLY_ON, _STRIKE_NOW, _PURSUE = 0, 1, 2


@kernel
def _closest_approach(pos, vel, speed, turn_dir, aim, slots, rows, tpos, tvel, tspeed, dt
                      ):  # pragma: no cover - compiled
    """Per striking member (slot, target row): strike now at the closest approach
    (within a step of the target, and the next step would not bring it closer, so
    each member is off by half a step at most); or, on the straight leg at its aim
    point without the target there, pursue the target; or fly on."""
    out = np.zeros(slots.size, dtype=np.int8)
    for i in range(slots.size):
        s, k = slots[i], rows[i]
        reach = (speed[s] + tspeed[k]) * dt
        gx, gy = pos[s, 0] - tpos[k, 0], pos[s, 1] - tpos[k, 1]
        vx, vy = vel[s, 0] - tvel[k, 0], vel[s, 1] - tvel[k, 1]
        d_now = math.hypot(gx, gy)
        if d_now <= reach and math.hypot(gx + vx * dt, gy + vy * dt) >= d_now:
            out[i] = _STRIKE_NOW
        elif turn_dir[s] == 0 and math.hypot(pos[s, 0] - aim[s, 0], pos[s, 1] - aim[s, 1]) \
                <= reach:
            out[i] = _PURSUE
    return out


def _late(env, t: float):
    """An event at ``t`` processed after every ordinary event of that instant."""
    return call_at(env, t, _noop, priority=LATE)


def _noop(_event: object) -> None:
    return None


@dataclass
class Timing:
    """Protocol timing parameters (5.2.2), s."""

    hmax: int
    hop_delay: float
    window: float
    decide: float
    retry: float = 5.0
    update_every: float = 1.0

    def go_ahead(self, t0: float) -> float:
        """``tau_G = t0 + 3 hmax hop_delay + window + decide``."""
        return t0 + 3 * self.hmax * self.hop_delay + self.window + self.decide

    def close(self, t0: float) -> float:
        """Deadline for proposals, ``t0 + 2 hmax hop_delay + window``."""
        return t0 + 2 * self.hmax * self.hop_delay + self.window


@dataclass
class _Plan:
    """A coalition as its members fly it."""

    target: int
    leader: int
    go_ahead: float
    strike_t: float
    spend: dict[int, np.ndarray]
    members: tuple[int, ...]
    struck: set[int] = field(default_factory=set)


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
    seed : numpy.random.Generator
        Stream for the algorithms that draw (PSO).
    """

    def __init__(self, world: World, radio: Radio, targets: Targets, algorithm: str,
                 timing: Timing, rng: np.random.Generator, *, margin: float = 0.0) -> None:
        self.world, self.radio, self.targets = world, radio, targets
        self.margin = float(margin)
        self._pointed: set[tuple[int, int]] = set()  # (uav, target) directed searches sent
        self.algorithm, self.timing, self.rng = algorithm, timing, rng
        self.leading: dict[int, int] = {}  # leader id -> target id
        # uav -> {target: until when it counts as taken}; a coalition that has not
        # destroyed its target by then (a member never heard the decision, a link
        # broke) lets the target be led again, for what it still requires
        self.known_taken: defaultdict[int, dict[int, float]] = defaultdict(dict)
        self.plans: dict[tuple[int, float], _Plan] = {}  # (target, go_ahead) -> plan
        self.member_plan: dict[int, _Plan] = {}
        self.tracking: dict[int, _Plan] = {}  # leader id -> plan of the target it follows
        self._watching: dict[int, int] = {}  # leader id -> target near the boundary
        self._proposals: dict[tuple[int, int, float], list[Proposal]] = {}
        self._pending: defaultdict[int, list[Delivery]] = defaultdict(list)
        self._last_seen: dict[int, np.ndarray] = {}  # target id -> last reported position
        self.attempts = 0
        self.formed = 0
        self.compute_s: list[float] = []
        self.mission_time: float | None = None
        self.global_plan = False
        self._queue: dict[int, list[_Plan]] = {}  # the global solution's later assignments

    # -- wiring ----------------------------------------------------------------
    def attach(self) -> None:
        """Register the tick hook and the radio subscription."""
        self.world.add_hook(self._tick)
        self.radio.subscribe(None, self._on_delivery)

    def _trace(self, kind: str, **kw: Any) -> None:
        self.world.trace.event(self.world.now, kind, **kw)

    # -- the global solution (4.4) ----------------------------------------------------
    def plan_globally(self, *, max_iter: int = 5000) -> None:
        """Assign every (known, stationary) target at once with the PSO of Algorithm 4.4.

        Every UAV then flies its assignments in sequence: each coalition strikes at
        the coalition time the global solution gives, each member leaving for its
        next target right after its strike. No detection or request is needed, so
        none is traced; each coalition is traced as a ``coalition_decision`` with
        ``data.global = true`` at t = 0.
        """
        from desim.agents.coalition import GlobalProblem, solve_global

        f, tg = self.world.fleet, self.targets
        slots = f.live()
        ids = [int(u) for u in f.ids[slots]]
        problem = GlobalProblem.from_geometry(
            f.pos[slots, :2], f.heading[slots], f.speed[slots], f.r_min[slots],
            f.resources[slots], tg.pos, tg.requires, uav_ids=ids,
            target_ids=[int(t) for t in tg.ids])
        c0 = time.perf_counter()
        sol = solve_global(problem, seed=self.rng, max_iter=max_iter)
        self.compute_s.append(time.perf_counter() - c0)
        if not sol.feasible:
            self._trace("coalition_decision", data={"members": [], "global": True,
                                                    "coalition_time": None})
            return
        left = {u: f.resources[f.slot(u)].copy() for u in ids}
        for a in sol.assignments:  # in strike order
            members = [int(m) for m in a.members]
            k = tg.index(int(a.target))
            spend = consumption(tg.requires[k], np.array([left[m] for m in members]))
            for i, m in enumerate(members):
                left[m] = left[m] - spend[i]
            plan = _Plan(int(a.target), members[0], 0.0, float(a.coalition_time),
                         {m: spend[i] for i, m in enumerate(members)}, tuple(members))
            self.plans[(plan.target, float(a.sequence))] = plan
            self.formed += 1
            for m in members:
                self._queue.setdefault(m, []).append(plan)
            self._trace("coalition_decision", target=plan.target,
                        data={"members": members, "coalition_time": plan.strike_t,
                              "strike_t": plan.strike_t, "sequence": int(a.sequence),
                              "global": True})
        self.global_plan = True
        for m, queue in self._queue.items():
            self._commit(m, queue.pop(0))

    # -- per tick -----------------------------------------------------------------
    def _tick(self, world: World, t: float) -> None:
        tg = self.targets
        if t > 0:
            tg.step(world.dt)
        self._strikes(t)
        if not np.count_nonzero(tg.alive):
            if self.mission_time is None:
                self.mission_time = t
                world.stop()
            return
        if not self.global_plan:
            self._detect(t)

    def _detect(self, t: float) -> None:
        f, tg = self.world.fleet, self.targets
        slots = f.live()
        live_t = tg.alive.nonzero()[0]
        if slots.size == 0 or live_t.size == 0:
            return
        # by UAV, then target row (id order)
        rows, cols = _sightings(f.pos[slots, :2], f.sensor_range[slots], tg.pos[live_t])
        if rows.size == 0:
            return
        seer = slots[rows]
        leading, pointed = self.leading, self._pointed
        for uid, phase, col, tid in zip(f.ids[seer].tolist(), f.phase[seer].tolist(),
                                        cols.tolist(), tg.ids[live_t[cols]].tolist(),
                                        strict=True):
            if uid in leading and (phase == SEARCH or (uid, tid) in pointed):
                continue  # nothing below would happen (the common case)
            if self._taken(uid, tid):
                continue
            if phase != SEARCH and (uid, tid) not in self._pointed:
                self._pointed.add((uid, tid))  # 5.5.2: a busy UAV draws searchers to it
                p = tg.pos[live_t[col]]
                msg = self.radio.broadcast(uid, DirectedSearch(
                    origin=uid, go_ahead=t + 3 * self.timing.hmax * self.timing.hop_delay
                    + self.timing.update_every, target=tid, target_pos=(*p, 0.0), t_obs=t))
                self._trace("directed_search", uav=uid, target=tid, msg=msg, origin=uid,
                            mtype="directed_search", data={"x": float(p[0]), "y": float(p[1])})
            if uid in self.leading:
                continue
            self.leading[uid] = tid
            self._trace("detect", uav=uid, target=tid)
            self.world.env.process(self._lead(uid, tid))

    def _taken(self, uid: int, tid: int) -> bool:
        """Whether ``uid`` knows a coalition is (still) on its way to ``tid``: it is in it,
        it is tracking the target for one, or it heard of one due to strike no more than
        ``retry`` s ago."""
        f = self.world.fleet
        if f.task[f.slot(uid)] == tid:
            return True
        plan = self.tracking.get(uid)
        if plan is not None and plan.target == tid:
            return True
        until = self.known_taken[uid].get(tid)
        return until is not None and self.world.now <= until

    def _mark_taken(self, uid: int, tid: int, strike_t: float) -> None:
        """``uid`` learnt of a coalition for ``tid`` striking at ``strike_t`` (s)."""
        grace = self.timing.retry  # late members still count as on their way
        self._taken_until(uid, tid, strike_t + grace)

    def _taken_until(self, uid: int, tid: int, until: float) -> None:
        self.known_taken[uid][tid] = max(self.known_taken[uid].get(tid, -math.inf), until)

    def _sees(self, uid: int, tid: int) -> bool:
        f, tg = self.world.fleet, self.targets
        k = tg.index(tid)
        if not tg.alive[k]:
            return False
        s = f.slot(uid)
        tx, ty = tg.pos[k].tolist()
        x, y = f.pos[s, :2].tolist()
        return math.hypot(tx - x, ty - y) <= float(f.sensor_range[s])

    # -- ETA (5.3) ---------------------------------------------------------------
    def _eta(self, uid: int, tid: int, t_start: float, target_pos: np.ndarray,
             target_vel: np.ndarray) -> float:
        """ETA of ``uid`` to target ``tid`` from its pose extrapolated to ``t_start`` (s)."""
        f, tg = self.world.fleet, self.targets
        s = f.slot(uid)
        g = f.positions_at(t_start, np.array([s]))[0, :2]
        psi, v, rmin = float(f.heading[s]), float(f.speed[s]), float(f.r_min[s])
        k = tg.index(tid)
        if tg.motion[k] == CONSTANT:
            lead = target_pos + target_vel * (t_start - self.world.now)
            hit = intercept_point(g, psi, v, rmin, lead, target_vel, tg.region.bounds)
            return math.inf if hit is None else float(hit.time)
        return float(roundabout_eta(g, psi, v, rmin, target_pos))

    # -- leader --------------------------------------------------------------------
    def _lead(self, uid: int, tid: int):  # a SimPy process
        env, f, tg, tm = self.world.env, self.world.fleet, self.targets, self.timing
        try:
            while True:
                k = tg.index(tid)
                if not tg.alive[k] or self._taken(uid, tid):
                    return
                t0 = env.now
                req = tg.remaining[k].copy()
                s = f.slot(uid)
                pos, vel = tg.pos[k].copy(), tg.vel[k].copy()
                if (tg.motion[k] != STATIONARY and self.margin > 0
                        and tg.speed[k] * region_exit(pos, vel, tg.region.bounds)
                        < self.margin):
                    # 5.5.3: a moving target about to reach the boundary turns at random
                    # there; follow it until its course keeps it `margin` m inside
                    if f.phase[s] == SEARCH:
                        f.phase[s] = TRACK
                        f.turn_dir[s] = 0
                        self._watching[uid] = tid
                    yield env.timeout(exact_delay(env.now, env.now + tm.update_every))
                    if not self._sees(uid, tid):
                        return
                    continue
                self._stop_watching(uid)
                if f.phase[s] == SEARCH and np.all(f.resources[s, : req.size] >= req):
                    eta = self._eta(uid, tid, t0, pos, vel)
                    if math.isfinite(eta):
                        self._decided(uid, tid, t0, [uid], eta, 1, s1=True)
                        return
                go_ahead = tm.go_ahead(t0)
                msg = self.radio.broadcast(uid, Request(
                    origin=uid, go_ahead=go_ahead, hmax=tm.hmax, target=tid,
                    target_pos=(*pos, 0.0), target_vel=(*vel, 0.0), required=tuple(req),
                    token=uid, t_detect=t0))
                self.attempts += 1
                self._trace("coalition_request", uav=uid, target=tid, msg=msg, origin=uid,
                            mtype="request", data={"go_ahead": go_ahead,
                                                   "required": req.tolist()})
                key = (uid, tid, go_ahead)
                self._proposals[key] = []
                # LATE: proposals arriving exactly at the deadline are still counted
                yield _late(env, tm.close(t0))
                cands = [(p.origin, p.resources, p.eta) for p in self._proposals.pop(key)]
                if f.phase[s] == SEARCH and np.any((f.resources[s, : req.size] > 0) & (req > 0)):
                    own = self._eta(uid, tid, go_ahead, pos, vel)
                    cands.append((uid, tuple(f.resources[s]), own))
                c0 = time.perf_counter()
                result = form_coalition(self.algorithm, req, cands, **self._algo_kwargs())
                self.compute_s.append(time.perf_counter() - c0)
                yield env.timeout(exact_delay(env.now, env.now + tm.decide))
                members, ctime = (list(result[0]), float(result[1])) if result else ([], None)
                self.radio.broadcast(uid, Decision(
                    origin=uid, go_ahead=go_ahead, hmax=tm.hmax, target=tid,
                    members=tuple(int(m) for m in members), coalition_time=ctime))
                if result:
                    self._decided(uid, tid, go_ahead, members, ctime, len(cands))
                    return
                self._trace("coalition_decision", uav=uid, target=tid, origin=uid,
                            data={"members": [], "coalition_time": None,
                                  "candidates": len(cands)})
                yield env.timeout(tm.retry)
                if not self._sees(uid, tid):
                    return  # out of sensor range: forget the target
        finally:
            self.leading.pop(uid, None)
            self._stop_watching(uid)

    def _algo_kwargs(self) -> dict[str, Any]:
        return {"seed": self.rng} if self.algorithm == "pso" else {}

    def _decided(self, leader: int, tid: int, go_ahead: float, members: list[int],
                 ctime: float, n_cands: int, *, s1: bool = False) -> None:
        """Record a feasible coalition and commit the members the leader can reach locally.

        (Wall-clock compute times stay out of the trace, which must be the same
        for the same seed; they are summarised in ``mean_coalition_compute_s``.)
        """
        f, tg = self.world.fleet, self.targets
        k = tg.index(tid)
        res = np.array([f.resources[f.slot(m)] for m in members])
        spend = consumption(tg.remaining[k], res)
        plan = _Plan(tid, leader, go_ahead, go_ahead + ctime,
                     {int(m): spend[i] for i, m in enumerate(members)}, tuple(members))
        self.plans[(tid, go_ahead)] = plan
        self.formed += 1
        self._mark_taken(leader, tid, plan.strike_t)
        self._trace("coalition_decision", uav=leader, target=tid, origin=leader,
                    data={"members": [int(m) for m in members], "coalition_time": ctime,
                          "go_ahead": go_ahead, "strike_t": plan.strike_t,
                          "candidates": n_cands, "alone": s1})
        if leader in plan.members:
            self._commit(leader, plan)
        if tg.motion[k] == MANOEUVRING:
            s = self.world.fleet.slot(leader)
            if leader not in plan.members and self.world.fleet.phase[s] == SEARCH:
                self.world.fleet.phase[s] = TRACK  # follow it until a member sees it
                self.world.fleet.turn_dir[s] = 0
                self.world.fleet.aim[s] = tg.pos[k]
                self.tracking[leader] = plan
            self.world.env.process(self._track(leader, plan))

    # -- members -------------------------------------------------------------------
    def _on_delivery(self, d: Delivery) -> None:
        m = d.message
        if isinstance(m, Request):
            self._heard_request(d)
        elif isinstance(m, Proposal):
            box = self._proposals.get((m.leader, m.target, m.go_ahead))
            if box is not None and d.uav == m.leader:
                box.append(m)
        elif isinstance(m, Decision):
            self._heard_decision(d)
        elif isinstance(m, TargetUpdate):
            self._last_seen[m.target] = np.asarray(m.target_pos[:2], dtype=float)
            # a coalition is still prosecuting it (strikes on a manoeuvring target come
            # one by one, often after the planned time)
            self._taken_until(d.uav, m.target, d.t + 2 * self.timing.update_every)
        elif isinstance(m, DirectedSearch) and not self._taken(d.uav, m.target):
            f = self.world.fleet
            s = f.slot(d.uav)
            if f.phase[s] == SEARCH:  # steer the search to where the target was seen
                f.waypoint[s] = m.target_pos[:2]

    def _free_helper(self, uid: int, req: np.ndarray) -> bool:
        f = self.world.fleet
        try:
            s = f.slot(uid)
        except KeyError:
            return False
        return bool(f.phase[s] == SEARCH
                    and np.any((f.resources[s, : req.size] > 0) & (req > 0)))

    def _heard_request(self, d: Delivery) -> None:
        m: Request = d.message  # type: ignore[assignment]
        if d.uav == m.origin or not self._free_helper(d.uav, np.asarray(m.required)):
            return
        if not self.radio.predicts_in_range(d.uav, d.sender, m.go_ahead):
            return
        first = not self._pending[d.uav]
        self._pending[d.uav].append(d)
        if first:
            self.world.env.process(self._answer(d.uav))

    def _answer(self, uid: int):  # a SimPy process
        env, f = self.world.env, self.world.fleet
        yield env.timeout(self.timing.window)
        heard = [d for d in self._pending.pop(uid, []) if d.message.go_ahead >= env.now]
        if not heard or not self._free_helper(uid, np.asarray(heard[0].message.required)):
            return
        best: Request = max((d.message for d in heard), key=lambda r: r.token)  # type: ignore
        pos = np.asarray(best.target_pos[:2])
        vel = np.asarray(best.target_vel[:2])
        eta = self._eta(uid, best.target, best.go_ahead, pos, vel)
        if not math.isfinite(eta):
            return
        s = f.slot(uid)
        res = tuple(float(x) for x in f.resources[s])
        msg = self.radio.broadcast(uid, Proposal(
            origin=uid, go_ahead=best.go_ahead, hmax=best.hmax, leader=best.origin,
            target=best.target, resources=res, eta=eta))
        self._trace("proposal", uav=uid, other=best.origin, target=best.target, msg=msg,
                    origin=uid, mtype="proposal", data={"eta": eta, "resources": list(res)})
        f.phase[s] = HOLD
        f.hold_until[s] = best.go_ahead
        f.task[s] = best.target
        yield _late(env, best.go_ahead)  # after a decision arriving exactly then
        if f.alive[s] and f.ids[s] == uid and f.phase[s] == HOLD:
            f.phase[s] = SEARCH  # no decision by the go-ahead time
            f.task[s] = -1

    def _heard_decision(self, d: Delivery) -> None:
        m: Decision = d.message  # type: ignore[assignment]
        if m.members:
            self._mark_taken(d.uav, m.target, m.go_ahead + (m.coalition_time or 0.0))
        f = self.world.fleet
        try:
            s = f.slot(d.uav)
        except KeyError:
            return
        plan = self.plans.get((m.target, m.go_ahead))
        if plan is not None and d.uav in plan.members and f.phase[s] == HOLD:
            self._commit(d.uav, plan)
        elif f.phase[s] == HOLD and f.task[s] == m.target:
            f.phase[s] = SEARCH  # rejected: back to the search
            f.task[s] = -1

    def _commit(self, uid: int, plan: _Plan) -> None:
        f = self.world.fleet
        s = f.slot(uid)
        f.phase[s] = COMMITTED
        f.task[s] = plan.target
        f.go_ahead[s] = plan.go_ahead
        f.strike_t[s] = plan.strike_t
        self.member_plan[uid] = plan
        self.world.env.process(self._go(uid, plan))

    def _go(self, uid: int, plan: _Plan):  # a SimPy process
        env, f, tg = self.world.env, self.world.fleet, self.targets
        yield env.timeout(max(0.0, plan.go_ahead - env.now))
        s = f.slot(uid)
        if f.phase[s] != COMMITTED:
            return
        k = tg.index(plan.target)
        self._trace("go_ahead", uav=uid, target=plan.target,
                    data={"strike_t": plan.strike_t})
        xy = f.positions_at(env.now, np.array([s]))[0, :2]
        psi, v, rmin = float(f.heading[s]), float(f.speed[s]), float(f.r_min[s])
        if tg.motion[k] == CONSTANT:
            aim = tg.pos[k] + tg.vel[k] * (plan.strike_t - env.now)
        else:
            aim = self._last_seen.get(plan.target, tg.pos[k]).copy()
        if tg.motion[k] == MANOEUVRING:
            radius, turn = rmin, int(roundabout_path(xy, psi, rmin, aim).turn)
        else:
            sp = strike_radius(xy, psi, v, rmin, aim, max(plan.strike_t - env.now, 1e-9))
            radius = float(sp.radius)
            turn = 1 if bool(sp.loop) else int(roundabout_path(xy, psi, radius, aim).turn)
        f.aim[s] = aim
        f.turn_r[s] = radius
        f.turn_dir[s] = turn
        f.phase[s] = STRIKE

    def _member_sees(self, plan: _Plan) -> bool:
        f = self.world.fleet
        return any(f.phase[f.slot(m)] == STRIKE and self._sees(m, plan.target)
                   for m in plan.members if m not in plan.struck)

    def _track(self, leader: int, plan: _Plan):  # a SimPy process
        """5.4.3: the leader floods the target's position every ``update_every`` s."""
        env, tg, tm = self.world.env, self.targets, self.timing
        k = tg.index(plan.target)
        while tg.alive[k] and len(plan.struck) < len(plan.members):
            if self._sees(leader, plan.target) or self._member_sees(plan):
                p, v = tg.pos[k], tg.vel[k]
                self._last_seen[plan.target] = p.copy()
                self._taken_until(leader, plan.target, env.now + 2 * tm.update_every)
                self.radio.broadcast(leader, TargetUpdate(
                    origin=leader, go_ahead=env.now + tm.update_every, target=plan.target,
                    target_pos=(*p, 0.0), target_vel=(*v, 0.0), t_obs=env.now))
            yield env.timeout(tm.update_every)

    # -- strikes -------------------------------------------------------------------
    def _stop_watching(self, uid: int) -> None:
        """End the follow of a target near the boundary (back to the search)."""
        if self._watching.pop(uid, None) is not None:
            s = self.world.fleet.slot(uid)
            if self.world.fleet.phase[s] == TRACK:
                self.world.fleet.phase[s] = SEARCH

    def _follow(self) -> None:
        """Tracking leaders aim at their target; they stop once a member sees it."""
        f, tg = self.world.fleet, self.targets
        if self._watching:
            f.aim[[f.slot(u) for u in self._watching]] = tg.pos[
                [tg.index(t) for t in self._watching.values()]]
        for leader, plan in list(self.tracking.items()):
            s = f.slot(leader)
            k = tg.index(plan.target)
            if not tg.alive[k] or self._member_sees(plan) or f.phase[s] != TRACK:
                if f.phase[s] == TRACK:
                    f.phase[s] = SEARCH
                del self.tracking[leader]
            else:
                f.aim[s] = tg.pos[k]

    def _strikes(self, t: float) -> None:
        if self.tracking or self._watching:
            self._follow()
        f, tg = self.world.fleet, self.targets
        slots = f.live()
        striking = slots[f.phase[slots] == STRIKE]
        if striking.size == 0:
            return
        uids = f.ids[striking].tolist()
        plans = [self.member_plan[u] for u in uids]
        rows = np.array([tg.index(p.target) for p in plans], dtype=np.int64)
        dt = self.world.dt
        # what each member would do on the state at the start of the loop; a strike
        # changes no other member's answer except by destroying the target (then
        # they abort) or by hitting a manoeuvring one (handled one by one below)
        act = _closest_approach(f.pos, f.vel, f.speed, f.turn_dir, f.aim, striking, rows,
                                tg.pos, tg.vel, tg.speed, dt)
        for s, uid, plan, k, a in zip(striking.tolist(), uids, plans, rows.tolist(),
                                      act.tolist(), strict=True):
            if not tg.alive[k]:  # destroyed by another coalition: nothing to spend
                self._release(uid, s)
                self._trace("abort", uav=uid, target=plan.target,
                            data={"reason": "target_destroyed"})
                continue
            if tg.motion[k] == MANOEUVRING:
                f.aim[s] = self._last_seen.get(plan.target, tg.pos[k])
                if self._sees(uid, plan.target):
                    f.aim[s] = tg.pos[k]
                a = int(_closest_approach(f.pos, f.vel, f.speed, f.turn_dir, f.aim,
                                          np.array([s]), np.array([k]), tg.pos, tg.vel,
                                          tg.speed, dt)[0])
            if a == _STRIKE_NOW:
                self._strike(uid, s, plan, k, t)
            elif a == _PURSUE:
                f.aim[s] = tg.pos[k]  # at the aim point without the target: pursue it

    def _release(self, uid: int, s: int) -> None:
        """Back to the search after a strike or an aborted one (or on to the next target
        of a global plan)."""
        f = self.world.fleet
        f.phase[s] = SEARCH
        f.task[s] = -1
        f.turn_dir[s] = 0
        self.member_plan.pop(uid, None)
        queue = self._queue.get(uid)
        if queue:
            plan = queue.pop(0)
            plan_now = _Plan(plan.target, plan.leader, self.world.now, plan.strike_t,
                             plan.spend, plan.members, plan.struck)
            self._commit(uid, plan_now)

    def _strike(self, uid: int, s: int, plan: _Plan, k: int, t: float) -> None:
        f, tg = self.world.fleet, self.targets
        spend = plan.spend.get(uid, np.zeros(f.resources.shape[1]))
        f.resources[s, : spend.size] = np.maximum(f.resources[s, : spend.size] - spend, 0.0)
        plan.struck.add(uid)
        self._release(uid, s)
        alive = bool(tg.alive[k])
        self._trace("strike", uav=uid, target=int(tg.ids[k]),
                    data={"spent": spend.tolist(), "planned_t": plan.strike_t})
        if alive and tg.hit(k, spend):
            tg.alive[k] = False
            tg.t_destroyed[k] = t
            self._trace("target_destroyed", target=int(tg.ids[k]), uav=uid)

    # -- metrics -------------------------------------------------------------------
    def summary(self, duration: float) -> dict[str, Any]:
        """Mission metrics (issue-level names)."""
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
        }
