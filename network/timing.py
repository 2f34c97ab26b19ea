"""Exact event times on the SimPy clock.

SimPy schedules an event at ``env.now + delay``. Relayed messages would
accumulate rounding (``((t + d) + d) + d`` is not ``t + 3*d`` in floating
point), so the network computes every arrival time from the flood's start
(``t0 + h * hop_delay``, Section 5.2.1) and asks for the delay that lands on
exactly that float.

Events scheduled with priority :data:`LATE` run after every ordinary event of
the same instant; the network uses it to forget relay-log entries *at* the
go-ahead time, after all copies arriving at that instant were handled.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import simpy
from simpy.events import URGENT, Event, EventPriority

#: Priority of bookkeeping that must follow every ordinary event of an instant.
LATE: EventPriority = EventPriority(2)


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
        events of that instant; ``simpy.events.URGENT`` to run before them.

    Returns
    -------
    simpy.events.Event
    """
    delay = exact_delay(env.now, t)
    ev = env.timeout(delay, value) if priority is None else _Scheduled(env, delay, priority, value)
    ev.callbacks.append(callback)
    return ev


__all__ = ["LATE", "URGENT", "call_at", "exact_delay"]
