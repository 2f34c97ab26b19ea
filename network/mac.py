"""Channel access: when a queued frame goes on the air (``network.mac``).

Strategies chosen by name; the channel that runs them is
:class:`desim.network.contention.ContentionChannel` (``"ideal"``, the thesis'
fixed hop delay, keeps :class:`desim.network.channel.Channel`).

``csma``
    Non-persistent CSMA with a random backoff (the IEEE 802.11 DCF without
    acknowledgements, as broadcasts are sent; Ni, Tseng, Chen and Sheu, "The
    broadcast storm problem in a mobile ad hoc network", MobiCom 1999,
    Section 2). A node with a frame to send draws ``k`` uniformly in
    ``[0, cw - 1]`` slots of ``slot`` s, waits ``k`` slots and senses the
    carrier: busy when a frame that started *before* that instant is still on
    the air from a sender within the link model's range of it (the median
    range for ``log_distance``), or, with ``log_distance`` and a carrier-sense
    threshold (``network.cs_threshold_dbm``), when the summed power of the
    frames on the air reaches that threshold there (energy detection, each
    frame over its link's shadowing). Idle: it transmits at once. Busy: the window
    doubles, up to ``cw_max`` slots (``cw_max = cw``, the default, keeps it
    fixed), and it draws again (with a window of one slot, which can only draw
    0, it waits one slot instead: at 0 it would sense the same busy instant
    for ever). The window is back to ``cw`` for each new
    frame. Two nodes whose backoffs end in the same slot both sense idle and
    collide, which is what makes floods storm.
``aloha``
    Pure ALOHA (Abramson 1970): transmit as soon as the frame is queued, no
    carrier sense. With ``slotted = true``, slotted ALOHA (Roberts 1975):
    transmit at the next boundary of the ``slot`` grid (t = k slot).

A node sends one frame at a time, first in first out. Times are whole
nanoseconds (:data:`desim.network.timing.GRID`), so slot boundaries and frame
ends are exact and two frames overlap only if they share a positive interval.

Frame sizes (:func:`frame_bytes`) follow the message's fields: a 28-byte MAC
header and trailer (the 802.11 data-frame header, 24 bytes, and its 4-byte
FCS), a 19-byte flooding header (``msg`` 4, ``origin`` 4, ``mtype`` 1,
``hops_left`` 1, ``go_ahead`` 8, ``hmax`` 1), then per field of the message:
an int 4 bytes, a float 8, a bool 1, ``None`` 1, and a tuple the sum of its
elements. A request with a 3-D target and two resource types is 47 + 4 + 24 +
24 + 16 + 4 + 8 = 127 bytes, 1.016 ms at 1 Mbit/s.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

#: MAC header and FCS of an IEEE 802.11 data frame, bytes.
MAC_HEADER_BYTES = 28
#: The copy's flooding header (``msg``, ``origin``, ``mtype``, ``hops_left``,
#: ``go_ahead``, ``hmax``), bytes.
FLOOD_HEADER_BYTES = 19
_SKIP = ("origin", "go_ahead", "hmax")  # carried in the flooding header


def _value_bytes(v: Any) -> int:
    if v is None or isinstance(v, bool):
        return 1
    if isinstance(v, int):
        return 4
    if isinstance(v, float):
        return 8
    if isinstance(v, tuple | list):
        return sum(_value_bytes(x) for x in v)
    raise TypeError(f"no wire size for a field of type {type(v).__name__}")


def message_bytes(message: Any) -> int:
    """Bytes of a message's own fields (module notes)."""
    return sum(_value_bytes(getattr(message, f.name)) for f in dataclasses.fields(message)
               if f.name not in _SKIP)


def frame_bytes(copy: Any) -> int:
    """Size of the frame carrying ``copy`` (a flooding copy; its ``flood.message``), bytes."""
    flood = getattr(copy, "flood", None)
    body = message_bytes(flood.message) if flood is not None else 0
    return MAC_HEADER_BYTES + FLOOD_HEADER_BYTES + body


class Csma:
    """Carrier sense with random backoff (module notes).

    Parameters
    ----------
    cw : int
        Initial contention window, slots (>= 1).
    cw_max : int, optional
        Largest window the doubling reaches, slots (default ``cw``: fixed).
    slot : float, s
        Slot time (> 0).
    """

    name = "csma"
    senses = True

    def __init__(self, *, cw: int, slot: float, cw_max: int | None = None) -> None:
        cw, cw_max = int(cw), int(cw if cw_max is None else cw_max)
        if cw < 1:
            raise ValueError(f"contention window must be >= 1 slot, got {cw}")
        if cw_max < cw:
            raise ValueError(f"cw_max ({cw_max}) must be >= cw ({cw})")
        if not (math.isfinite(slot) and slot > 0):
            raise ValueError(f"slot must be > 0 s, got {slot}")
        self.cw, self.cw_max, self.slot = cw, cw_max, float(slot)

    def widen(self, cw: int) -> int:
        """The window after the carrier was sensed busy."""
        return min(2 * cw, self.cw_max)


class Aloha:
    """Pure or slotted ALOHA: no carrier sense (module notes).

    Parameters
    ----------
    slotted : bool
    slot : float, s
        Slot time (> 0), used when ``slotted``.
    """

    name = "aloha"
    senses = False

    def __init__(self, *, slotted: bool = False, slot: float = 1e-3) -> None:
        if not (math.isfinite(slot) and slot > 0):
            raise ValueError(f"slot must be > 0 s, got {slot}")
        self.slotted, self.slot = bool(slotted), float(slot)


#: Access strategies by ``network.mac`` name (``"ideal"`` is the fixed hop delay).
ACCESS = {"csma": Csma, "aloha": Aloha}
MACS = ("ideal", *ACCESS)

__all__ = ["ACCESS", "FLOOD_HEADER_BYTES", "MACS", "MAC_HEADER_BYTES", "Aloha", "Csma",
           "frame_bytes", "message_bytes"]
