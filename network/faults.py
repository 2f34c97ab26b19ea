"""Network faults: independent loss of delivered copies and UAV failures.

The thesis assumes a reliable broadcast MAC (Section 5.2.1); these faults let
a study relax it. Neither is retried by the radio: the protocol above has to
live with a lost message by its deadlines.

- **Loss**: each copy that reaches a receiver in range is dropped with
  probability ``loss``, independently, drawn from a dedicated random stream
  (trace ``drop``, reason ``lost``).
- **Failure**: from its failure time on a UAV neither sends nor receives
  (trace ``failure`` once, then ``drop`` with reason ``failed`` for every copy
  it would have sent or received). The flag lives in the fleet column
  ``failed`` so other behaviours can see it, and the callbacks registered with
  :meth:`Faults.on_failure` are told at the failure instant (a contending MAC
  cuts the UAV's frame on the air and drops its queue then).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np
import simpy

from desim.network.timing import URGENT, call_at

SeedLike = int | np.random.Generator | None


def as_generator(seed: SeedLike) -> np.random.Generator:
    """A :class:`numpy.random.Generator` from ``None``, an int or a Generator (returned as is)."""
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def parse_failures(failures: Iterable[Any]) -> list[tuple[float, int]]:
    """Failure times as ``(t, uav)`` pairs sorted by time, then id.

    Parameters
    ----------
    failures : iterable
        ``(uav, t)`` pairs or mappings with keys ``uav`` and ``t``
        (as in a scenario's ``[[failures]]`` tables).
    """
    out = []
    for f in failures:
        uav, t = (f["uav"], f["t"]) if isinstance(f, Mapping) else f
        t = float(t)
        if not np.isfinite(t) or t < 0:
            raise ValueError(f"failure time of UAV {uav} must be finite and >= 0, got {t}")
        out.append((t, int(uav)))
    return sorted(out)


class Faults:
    """Loss probability and failure schedule of one radio.

    Parameters
    ----------
    env : simpy.Environment
    fleet : desim.fleet.Fleet
        Gets a boolean column ``failed`` (if it has none yet).
    loss : float
        Drop probability of each delivered copy, in ``[0, 1]``.
    failures : iterable, optional
        ``(uav, t)`` pairs or ``{"uav": ..., "t": ...}`` mappings, t in s.
    seed : None, int or numpy.random.Generator
        The network-loss random stream.
    trace : desim.trace.Trace, optional
    """

    def __init__(
        self,
        env: simpy.Environment,
        fleet: Any,
        *,
        loss: float = 0.0,
        failures: Iterable[Any] = (),
        seed: SeedLike = None,
        trace: Any = None,
    ) -> None:
        loss = float(loss)
        if not 0.0 <= loss <= 1.0:
            raise ValueError(f"loss must be a probability in [0, 1], got {loss}")
        self.env = env
        self.fleet = fleet
        self.loss = loss
        self.rng = as_generator(seed)
        self.trace = trace
        if "failed" not in fleet.columns:
            fleet.add_column("failed", (), np.bool_, False)
        self.failed_ids: set[int] = set()
        self._listeners: list[Callable[[int, int], None]] = []
        for t, uav in parse_failures(failures):
            self.schedule(uav, t)

    def lost(self, n: int) -> np.ndarray:
        """Draw which of ``n`` delivered copies are lost (bool array)."""
        if self.loss == 0.0 or n == 0:
            return np.zeros(n, dtype=bool)
        return self.rng.random(n) < self.loss

    def schedule(self, uav: int, t: float) -> None:
        """Fail UAV ``uav`` at time ``t`` (s), before any other event of that instant."""
        call_at(self.env, max(float(t), self.env.now), lambda _ev: self.fail(uav), priority=URGENT)

    def fail(self, uav: int) -> None:
        """Fail UAV ``uav`` now: from now on it neither sends nor receives."""
        uav = int(uav)
        if uav in self.failed_ids:
            return
        self.failed_ids.add(uav)
        flying = True
        try:
            slot = self.fleet.slot(uav)
            self.fleet.failed[slot] = True
        except KeyError:
            flying = False
        if self.trace is not None:
            self.trace.event(self.env.now, "failure", uav=uav, data={"flying": flying})
        if flying:
            for fn in self._listeners:
                fn(uav, slot)

    def on_failure(self, fn: Callable[[int, int], None]) -> None:
        """Call ``fn(uav, slot)`` when a flying UAV fails, after its ``failure`` row."""
        self._listeners.append(fn)

    def is_failed(self, uav: int) -> bool:
        """Whether UAV ``uav`` has failed."""
        return int(uav) in self.failed_ids


__all__ = ["Faults", "SeedLike", "as_generator", "parse_failures"]
