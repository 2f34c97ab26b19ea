"""The World: one SimPy clock, the fleet, its tick, the trace.

The whole fleet is stepped by **one** SimPy process every ``dt``. A tick at time
``t``:

1. integrates every live UAV from the last tick to ``t`` with the command
   chosen at the last tick (a UAV spawned since then starts from its spawn
   point with no command);
2. runs the post-tick hooks (arrivals, near misses, radio links, samples) on
   the state at ``t``;
3. asks the behaviours for commands on the state at ``t``; per UAV the
   highest-priority active behaviour wins (the arbiter) and its command is
   held until the next tick.

Between ticks, positions are extrapolated with the current velocity
(:meth:`desim.fleet.Fleet.positions_at`), so an event at any instant sees
consistent geometry. A UAV spawned between ticks is stored back-extrapolated
to the last tick, so this holds for it too.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import simpy

from desim.context import TickContext
from desim.fleet import Fleet
from desim.jit import kernel
from desim.protocols import Behaviour, VehicleModel
from desim.rng import Streams
from desim.runfolder import Run
from desim.sampling import StateSampler
from desim.trace import Trace

TickHook = Callable[["World", float], None]


class CannotTurnWarning(UserWarning):
    """A behaviour commands a UAV whose turn-rate limit is zero."""


class World:
    """A simulation: clock, fleet, behaviours, vehicle model, trace and RNG streams.

    Parameters
    ----------
    dt : float, s
        Tick of the fleet process.
    seed : int
        Run seed; every random stream derives from it.
    model : VehicleModel
        Integrates the fleet every tick, e.g.
        :class:`desim.agents.vehicles.Kinematic2D` (the registry
        :data:`desim.agents.vehicles.MODELS` names them all).
    sigma_pos : float, m
        Sensing noise on neighbour positions.
    sigma_heading : float, rad
        Sensing noise on neighbour headings.

    Attributes
    ----------
    env : simpy.Environment
    fleet : Fleet
    trace : Trace
    rng : Streams
    behaviours : list of Behaviour
        Sorted by descending priority.
    timers : dict of str to float
        Wall-clock seconds spent per behaviour, plus ``integrate``, ``hooks``
        and ``sensing`` (the neighbour search, also counted in the behaviour
        that first asked for it).
    uav_seconds : float
        Sum over ticks of live UAVs times ``dt`` (UAV-seconds flown).
    """

    def __init__(
        self,
        dt: float,
        seed: int = 0,
        *,
        model: VehicleModel,
        sigma_pos: float = 0.0,
        sigma_heading: float = 0.0,
    ) -> None:
        if not dt > 0:
            raise ValueError("dt must be positive")
        self.dt = float(dt)
        self.seed = int(seed)
        self.env = simpy.Environment()
        self.fleet = Fleet()
        self.trace = Trace()
        self.rng = Streams(self.seed)
        if isinstance(model, str):
            raise TypeError("model must be a vehicle model object, e.g. "
                            "desim.agents.vehicles.Kinematic2D(); the registry "
                            "desim.agents.vehicles.MODELS resolves names")
        self.model: VehicleModel = model
        self.model.attach(self.fleet)
        self.fleet.add_column("cmd", (3,), np.float64, 0.0)
        self.sigma_pos = float(sigma_pos)
        self.sigma_heading = float(sigma_heading)
        self.behaviours: list[Behaviour] = []
        self.hooks: list[TickHook] = []
        self.late_hooks: list[TickHook] = []
        self._arange = np.arange(0)
        self.timers: dict[str, float] = {"integrate": 0.0, "hooks": 0.0, "sensing": 0.0}
        self.uav_seconds = 0.0
        self.ticks = 0
        self.ctx: TickContext | None = None
        self.sampler: StateSampler | None = None
        self._started = False
        self._rigid = False
        self._stop = self.env.event()
        self.stopped_at: float | None = None

    # -- assembly ----------------------------------------------------------
    def add_behaviour(self, behaviour: Behaviour) -> None:
        """Add a behaviour; the list stays sorted by descending priority.

        A behaviour with an ``attach(fleet)`` method is given the fleet first,
        to register the per-UAV columns it keeps.
        """
        attach = getattr(behaviour, "attach", None)
        if attach is not None:
            attach(self.fleet)
        self.behaviours.append(behaviour)
        self.behaviours.sort(key=lambda b: -b.priority)
        self.timers.setdefault(behaviour.name, 0.0)

    def add_hook(self, hook: TickHook, *, after_decide: bool = False) -> None:
        """Run ``hook(world, t)`` at every tick, in the order added.

        Parameters
        ----------
        hook : callable
        after_decide : bool
            False (default): after the integration, before the behaviours
            decide (arrivals, near misses, radio links). True: after the
            decision, when ``fleet.mode`` says who is in control (samplers).
        """
        (self.late_hooks if after_decide else self.hooks).append(hook)

    def sample_states(self, every: float) -> StateSampler:
        """Record every live UAV every ``every`` s (``states`` of :meth:`result`)."""
        self.sampler = StateSampler(every)
        self.add_hook(self.sampler, after_decide=True)
        return self.sampler

    def result(self, summary: dict[str, Any] | None = None) -> Run:
        """What the world has recorded so far, as a :class:`~desim.runfolder.Run`.

        ``summary`` defaults to the seed, the time reached, the ticks and the
        UAV-seconds flown; the states are those of :meth:`sample_states`.
        """
        base = {"seed": self.seed, "sim_time_s": self.now, "ticks": self.ticks,
                "uav_seconds": self.uav_seconds, "vehicle_model": self.model.name}
        states = self.sampler.to_arrow() if self.sampler is not None else None
        return Run({**base, **(summary or {})}, self.trace.to_arrow(), states, world=self)

    @property
    def now(self) -> float:
        """Simulation time, s."""
        return float(self.env.now)

    # -- fleet changes -----------------------------------------------------
    def spawn(self, *, trace_data: dict[str, Any] | None = None, **values: Any) -> int:
        """Add a UAV now and trace ``spawn``; returns its slot.

        ``pos`` is the position at the current time; it is stored
        back-extrapolated to the last tick (see the module notes).
        ``trace_data`` adds details to the ``spawn`` event's data.
        """
        t = self.now
        f = self.fleet
        s = f.spawn(t, **values)
        if not f.turn_rate_max[s] > 0:
            self._rigid = True  # checked against the commands (see _warn_rigid)
        if t != f.t_tick:
            f.pos[s] -= f.vel[s] * (t - f.t_tick)
        p = f.positions_at(t, np.array([s]))[0]
        self.trace.event(
            t, "spawn", uav=int(f.ids[s]),
            data={"x": float(p[0]), "y": float(p[1]), "z": float(p[2]),
                  "heading": float(f.heading[s]), "speed": float(f.speed[s]),
                  **(trace_data or {})},
        )
        return s

    def remove(self, slots: np.ndarray | int) -> None:
        """Remove UAVs (their slots are reused by later spawns)."""
        self.fleet.remove(slots)

    # -- running -----------------------------------------------------------
    def start(self) -> None:
        """Start the fleet process (done by :meth:`run` when needed)."""
        if not self._started:
            self._started = True
            self.env.process(self._tick_process())

    def run(self, until: float) -> None:
        """Run the simulation up to and including the tick at ``until`` (s), or until
        :meth:`stop` is called."""
        self.start()
        end = self.env.timeout(max(0.0, until + 0.5 * self.dt - self.env.now))
        self.env.run(until=self.env.any_of([end, self._stop]))

    def stop(self) -> None:
        """End the run at the current instant (after the events already due now)."""
        if not self._stop.triggered:
            self.stopped_at = self.now
            self._stop.succeed()

    def _tick_process(self):
        k = 0
        self._after_integration(self.now)
        while True:
            k += 1
            yield self.env.timeout(max(0.0, k * self.dt - self.env.now))
            t = self.now
            self._integrate(t)
            self._after_integration(t)

    def _integrate(self, t: float) -> None:
        f = self.fleet
        t0 = time.perf_counter()
        slots = f.live()
        h = t - f.t_tick
        if slots.size and h > 0:
            self.model.step(f, slots, f.cmd[slots], h)
        f.t_tick = t
        self.timers["integrate"] += time.perf_counter() - t0
        self.uav_seconds += slots.size * h
        self.ticks += 1

    def _after_integration(self, t: float) -> None:
        self._run_hooks(self.hooks, t)
        self._decide(t)
        self._run_hooks(self.late_hooks, t)

    def _run_hooks(self, hooks: list[TickHook], t: float) -> None:
        t0 = time.perf_counter()
        for hook in hooks:
            hook(self, t)
        self.timers["hooks"] += time.perf_counter() - t0

    def _decide(self, t: float) -> None:
        f = self.fleet
        slots = f.live()
        ctx = TickContext(
            t=t, dt=self.dt, fleet=f, slots=slots,
            sensor_rng=self.rng.get("sensor"),
            sigma_pos=self.sigma_pos, sigma_heading=self.sigma_heading,
        )
        self.ctx = ctx
        n = slots.size
        if n == 0:
            return
        accel = np.zeros((n, 3))
        mode = np.zeros(n, dtype=np.int8)  # desim.fleet.MODE_IDLE is 0
        pending = self._rows(n)
        timers, clock = self.timers, time.perf_counter
        for b in self.behaviours:
            t0 = clock()
            cmd, active = b.command(ctx, pending)
            timers[b.name] += clock() - t0
            rest = np.empty(pending.size, np.int64)
            left = _take(accel, mode, pending, np.ascontiguousarray(cmd, dtype=np.float64),
                         np.ascontiguousarray(active, dtype=np.bool_), b.mode, rest)
            if left == 0:  # this behaviour took every UAV left
                break
            if left < pending.size:
                pending = rest[:left]
        self.timers["sensing"] += ctx.sensing_wall
        if self._rigid:
            self._warn_rigid(slots, accel, mode)
        f.cmd[slots] = accel
        f.mode[slots] = mode
        for b in self.behaviours:
            starts = getattr(b, "new_conflicts", None)
            if starts is not None and starts.uav.size:
                self.trace.events(t, "conflict", starts.uav, starts.other,
                                  fields={"zem": starts.zem, "tgo": starts.tgo})

    def _warn_rigid(self, slots: np.ndarray, accel: np.ndarray, mode: np.ndarray) -> None:
        """Warn once when a behaviour commands a turn to a UAV that cannot turn."""
        stuck = (self.fleet.turn_rate_max[slots] <= 0) & np.any(accel != 0.0, axis=1)
        if not stuck.any():
            return
        k = int(np.flatnonzero(stuck)[0])
        who = next((b.name for b in self.behaviours if b.mode == mode[k]), "a behaviour")
        warnings.warn(
            f"UAV {int(self.fleet.ids[slots[k]])} cannot turn (turn_rate_max = 0) but "
            f"{who} commands it at t = {self.now:g} s: it flies straight; give it a "
            "turn-rate limit", CannotTurnWarning, stacklevel=2)
        self._rigid = False

    def _rows(self, n: int) -> np.ndarray:
        """``np.arange(n)``, cached (read-only): the rows of a tick's live slots."""
        rows = self._arange
        if rows.size != n:
            rows = self._arange = np.arange(n)
            rows.setflags(write=False)
        return rows

    @property
    def decision_time(self) -> float:
        """Wall seconds spent choosing commands (all behaviours, sensing included), s.

        This is the thesis' *decision time* (2.5.1): the guidance loop without
        the trajectory update.
        """
        return sum(self.timers[b.name] for b in self.behaviours)


@kernel(interpret_first=True)
def _take(accel, mode, pending, cmd, active, code, rest):  # pragma: no cover - compiled
    """A behaviour's commands for the rows it takes; the rows it leaves, and their count.

    Row ``pending[k]`` takes ``cmd[k]`` and the mode ``code`` where
    ``active[k]``; the others go, in order, into ``rest``.
    """
    m = 0
    for k in range(pending.size):
        r = pending[k]
        if active[k]:
            accel[r, 0] = cmd[k, 0]
            accel[r, 1] = cmd[k, 1]
            accel[r, 2] = cmd[k, 2]
            mode[r] = code
        else:
            rest[m] = r
            m += 1
    return m
