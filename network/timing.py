"""Exact event times on the SimPy clock.

SimPy schedules an event at ``env.now + delay``. Relayed messages would
accumulate rounding (``((t + d) + d) + d`` is not ``t + 3*d`` in floating
point), so the network computes every arrival time from the flood's start
(``t0 + h * hop_delay``, Section 5.2.1) and asks for the delay that lands on
exactly that float.

Deadlines and arrivals are also put on a grid of :data:`GRID` (1 ns) with
:func:`on_grid`, so that two times that are equal as sums of the protocol's
delays are equal as floats. Without it a decision sent at
``(t0 + 2 hmax hop_delay + window) + decide`` and arriving ``hmax`` hops later
lands one ulp after ``tau_G = t0 + 3 hmax hop_delay + window + decide``, and
the farthest member, due to hear it exactly at its go-ahead time, finds it
stale (a coalition then strikes without it).

Events scheduled with priority :data:`LATE` run after every ordinary event of
the same instant; the network uses it to forget relay-log entries *at* the
go-ahead time, after all copies arriving at that instant were handled.
:data:`LAST` runs after those, and after the ordinary events they schedule for
the same instant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import simpy
from simpy.events import URGENT, Event, EventPriority

#: Priority of bookkeeping that must follow every ordinary event of an instant.
LATE: EventPriority = EventPriority(2)

#: Priority of what must follow even the :data:`LATE` events of an instant, and the
#: ordinary events these schedule for the same instant (a message sent by a
#: :data:`LATE` event over links with no hop delay).
LAST: EventPriority = EventPriority(3)

#: Resolution of protocol times, s.
GRID = 1e-9
_PER_S = 1e9  # 1 / GRID, exact in binary


def on_grid(t: float) -> float:
    """``t`` rounded to the nearest multiple of :data:`GRID` (1 ns).

    Examples
    --------
    >>> 0.1 + 0.2 == 0.3, on_grid(0.1 + 0.2) == on_grid(0.3)
    (False, True)
    """
    ns = t * _PER_S
    if not math.isfinite(ns):  # beyond any grid (|t| > 1.8e299 s): left as it is
        return t
    return round(ns) / _PER_S


def exact_delay(now: float, t: float) -> float:
    """The delay ``d >= 0`` for which ``now + d == t`` exactly in floating point.

    Parameters
    ----------
    now : float, s
        Current simulation time.
    t : float, s
        Target time, ``t >= now``.

    Returns
    -------
    float, s

    Examples
    --------
    >>> now, t = 0.1, 0.1 + 3 * 0.1
    >>> now + exact_delay(now, t) == t
    True
    """
    if t < now:
        raise ValueError(f"target time {t} is before now ({now})")
    d = t - now
    while now + d < t:
        d = math.nextafter(d, math.inf)
    while d > 0.0 and now + d > t:
        d = math.nextafter(d, -math.inf)
    return d


class _Scheduled(Event):
    """An event triggered at creation and processed at a chosen time and priority."""

    def __init__(
        self, env: simpy.Environment, delay: float, priority: EventPriority, value: Any
    ) -> None:
        # Initialised like simpy.events.Timeout, with a chosen priority.
        self.env = env
        self.callbacks = []
        self._value = value
        self._ok = True
        env.schedule(self, priority, delay)


def deadline(t: float) -> float:
    """A deadline ``t`` (s): its grid point plus 0.4 of a grid step, never earlier
    than ``t``. Every time that equals ``t`` up to rounding -- an arrival on the grid
    (:func:`arrival`), or a sum of the same delays taken in another order, a few ulps
    off -- is at or before it; no time half a step later is."""
    return max(t, on_grid(t) + 0.4 * GRID)


def arrival(now: float, t: float) -> float:
    """An arrival due at ``t`` (s) on the grid, never before ``now``."""
    return max(now, on_grid(t))


def call_at(
    env: simpy.Environment,
    t: float,
    callback: Callable[[Event], None],
    *,
    value: Any = None,
    priority: EventPriority | None = None,
) -> Event:
    """Run ``callback(event)`` at exactly time ``t``.

    Parameters
    ----------
    env : simpy.Environment
    t : float, s
        Absolute time, ``t >= env.now``.
    callback : callable
        Called with the event; ``event.value`` is ``value``.
    value : object, optional
    priority : EventPriority, optional
        ``None`` for an ordinary timeout; :data:`LATE` to run after all ordinary
        events of that instant; :data:`LAST` after those too;
        ``simpy.events.URGENT`` to run before them.

    Returns
    -------
    simpy.events.Event
    """
    delay = exact_delay(env.now, t)
    ev = env.timeout(delay, value) if priority is None else _Scheduled(env, delay, priority, value)
    ev.callbacks.append(callback)
    return ev


__all__ = [
    "GRID", "LAST", "LATE", "URGENT", "arrival", "call_at", "deadline", "exact_delay", "on_grid",
]
