"""What a run will cost, estimated before it starts, and the limits it must keep.

Every scenario kind estimates, from its checked values alone, the **work** of a
run (in UAV-ticks: one UAV integrated and commanded for one tick; a 6-DoF UAV
counts its RK4 sub-steps, a global PSO its particle evaluations) and the
**memory** it will hold (fleet arrays, trace rows, fleet samples). A plan over
a limit is refused before any simulation time is spent, with one message that
names the key that drives the estimate (:class:`~desim.errors.PlanError`, exit
2); ``--max-memory`` and ``--max-work`` raise the limits.

Default limits: a quarter of this machine's memory, and :data:`WORK_LIMIT`
UAV-ticks. The cost of a UAV-tick measured here is 2-20 µs (docs/RESULTS.md,
"Speed and scaling"), so the default allows runs of roughly 6 to 60 hours on
one core: anything bigger is far more likely a slip of a key than a study.

A mission whose ``scenario.duration`` is only an upper bound (it ends when
every target is destroyed) is not refused for that bound; it is watched while
it runs instead (:func:`guard`), and stops with the same kind of message when
its trace or its work outgrows the limits.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from desim.errors import PlanError

if TYPE_CHECKING:  # pragma: no cover
    from desim.scenarios.loader import Scenario
    from desim.world import World

#: Default work limit, UAV-ticks.
WORK_LIMIT = 1e10
#: Bytes one trace row holds in memory while a run goes (a tuple of ten fields, its
#: JSON text, and its share of the Arrow table written at the end).
TRACE_ROW_BYTES = 400
#: Bytes one fleet sample holds (eight columns, and the table written at the end).
STATE_ROW_BYTES = 160
#: Bytes one UAV holds in the fleet, its models and the tick's temporary arrays.
UAV_BYTES = 4000


def machine_memory() -> int:
    """Physical memory of this machine, bytes (8 GiB when it cannot be read)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 8 << 30


@dataclass(frozen=True)
class Limits:
    """Largest memory (bytes) and work (UAV-ticks) a run may plan for.

    ``Limits()`` gives the defaults (module notes).
    """

    memory: float = 0.0
    work: float = 0.0

    def __post_init__(self) -> None:
        if not self.memory:
            object.__setattr__(self, "memory", machine_memory() / 4)
        if not self.work:
            object.__setattr__(self, "work", WORK_LIMIT)


@dataclass(frozen=True)
class Estimate:
    """What a run is expected to cost.

    Attributes
    ----------
    work : float
        UAV-ticks (module notes).
    memory : float
        Bytes.
    work_key, memory_key : str
        The scenario key that drives each estimate most, for messages.
    bounded : bool
        True when ``scenario.duration`` is only an upper bound (missions): the
        run is then watched while it goes (:func:`guard`) rather than refused
        for its duration.
    worst : float
        For a bounded run, the UAV-ticks its whole upper bound of duration would
        take (``desim validate`` shows it beside the limit the run is held to).
    """

    work: float
    memory: float
    work_key: str
    memory_key: str
    bounded: bool = False
    worst: float = 0.0


def parse_size(text: str, what: str) -> float:
    """``"4G"``, ``"500M"``, ``"2e9"`` -> bytes (K, M, G, T: powers of 1024).

    >>> parse_size("1.5G", "--max-memory"), parse_size("2e9", "--max-memory")
    (1610612736.0, 2000000000.0)
    """
    m = re.fullmatch(r"\s*([0-9.]+(?:e[+-]?\d+)?)\s*([kmgt]?)i?b?\s*", str(text), re.I)
    try:
        value = float(m.group(1)) if m else math.nan
    except ValueError:
        value = math.nan
    if m is None or not math.isfinite(value) or value <= 0:
        raise PlanError(what, "", "a positive size such as 4G, 500M or 2e9 (bytes)", text)
    unit = m.group(2).lower()
    return value * (1024 ** ("kmgt".index(unit) + 1) if unit else 1.0)


def parse_work(text: str, what: str) -> float:
    """``"1e11"`` -> UAV-ticks."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise PlanError(what, "", "a positive number of UAV-ticks such as 1e11", text)
    return value


def estimate(scenario: Scenario) -> Estimate:
    """The scenario kind's estimate of one run."""
    est = scenario.kind.estimate
    if est is None:  # a plugin kind that estimates nothing: only the fleet of nobody
        return Estimate(0.0, 0.0, "scenario.kind", "scenario.kind")
    return est(scenario)


def check(scenario: Scenario, limits: Limits | None = None) -> Estimate:
    """Refuse ``scenario`` when its estimate exceeds ``limits``; returns the estimate.

    Raises
    ------
    PlanError
        Naming the key that drives the estimate, the estimate and the limit.
    """
    limits = limits or Limits()
    e = estimate(scenario)
    src, given = scenario.source, scenario.given
    if e.memory > limits.memory:
        raise PlanError(src, e.memory_key, f"a run that fits in memory: it would hold about "
                        f"{human_bytes(e.memory)}, the limit is {human_bytes(limits.memory)} "
                        "(--max-memory raises it)", _value(given, e.memory_key))
    if e.work > limits.work and not e.bounded:
        raise PlanError(src, e.work_key, f"a run of bounded work: it would take about "
                        f"{e.work:.3g} UAV-ticks, the limit is {limits.work:.3g} "
                        "(--max-work raises it)", _value(given, e.work_key))
    return e


def guard(world: World, scenario: Scenario, limits: Limits | None = None,
          every: int = 64) -> None:
    """Watch a run whose duration is only an upper bound: stop it with a
    :class:`PlanError` when its trace or its work outgrows ``limits``.

    Checked every ``every`` ticks (a length and a product: nothing on the tick path).
    """
    limits = limits or Limits()
    rows_max = limits.memory / TRACE_ROW_BYTES
    dt = world.dt

    def hook(w: World, t: float) -> None:
        if w.ticks % every:
            return
        what = None
        if len(w.trace) > rows_max:
            size = human_bytes(len(w.trace) * TRACE_ROW_BYTES)
            what = (f"a run that fits in memory: its trace reached {len(w.trace)} rows "
                    f"(about {size}) at t = {t:g} s, over the limit of "
                    f"{human_bytes(limits.memory)} (--max-memory raises it)")
        elif w.uav_seconds / dt > limits.work:
            what = (f"a run of bounded work: it reached {w.uav_seconds / dt:.3g} UAV-ticks "
                    f"at t = {t:g} s, over the limit of {limits.work:.3g} "
                    "(--max-work raises it)")
        if what:
            raise PlanError(scenario.source, "scenario.duration", what,
                            scenario.given["scenario"]["duration"])

    world.add_hook(hook)


# -- helpers of the kinds' estimators ------------------------------------------------

def ticks(duration: float, dt: float) -> float:
    """Ticks of a run of ``duration`` s at ``dt`` s."""
    return duration / dt + 1.0


def driver(uavs: float, n_ticks: float, uav_key: str, time_key: str,
           dt: float) -> str:
    """The key to blame for a large ``uavs x ticks``: the fleet when it is the larger
    factor against a run of 10^4 ticks, else the tick (a tiny ``dt``) or the length."""
    if uavs * 1e4 >= n_ticks * 100:
        return uav_key
    return "scenario.dt" if dt < 1e-2 else time_key


def memory_driver(uavs: float, uav_key: str, time_key: str, every: float) -> str:
    """The key to blame for a large memory: the fleet when it is large, a tiny
    sampling period, or else the length of the run."""
    if uavs > 1e5:
        return uav_key
    if every and every < 1e-2:
        return "trace.sample_every"
    return time_key


def memory(uavs: float, trace_rows: float, state_rows: float) -> float:
    """Bytes of a run with this fleet, trace and fleet samples."""
    return uavs * UAV_BYTES + trace_rows * TRACE_ROW_BYTES + state_rows * STATE_ROW_BYTES


def samples(uavs: float, duration: float, every: float) -> float:
    """Fleet-sample rows of ``uavs`` UAVs over ``duration`` s every ``every`` s."""
    return uavs * (duration / every + 1.0) if every and every > 0 else 0.0


def _value(given: dict[str, Any], key: str) -> Any:
    sec, _, name = key.partition(".")
    section = given.get(sec)
    if not name and isinstance(section, list):  # an array of tables, as a whole
        return f"{len(section)} tables" if len(section) != 1 else "1 table"
    if isinstance(section, dict) and name in section:
        return section[name]
    return PlanError._MISSING


def human_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover


__all__ = ["WORK_LIMIT", "Estimate", "Limits", "check", "estimate", "guard", "human_bytes",
           "machine_memory", "parse_size", "parse_work"]
