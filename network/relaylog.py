"""Relay logs: which UAV has handled which message, until its go-ahead time.

Section 5.2.1: a relay keeps a log of the messages it re-broadcast and ignores
copies of a logged message; the log entry lives until the message's go-ahead
time (Section 5.2.3: "the go-ahead time also helps the relay nodes in deciding
when to delete the message from its log"). Here a UAV logs every message it
*accepted* (relayed, or kept without relaying because its hop counter ran
out), and the origin logs its own message, so nobody handles a message twice.

All logs are one table keyed by message id; an entry is forgotten at the
message's go-ahead time by an event of priority :data:`desim.network.timing.LATE`,
after every copy arriving at that same instant was handled. Memory is
bounded by the messages whose go-ahead time is still ahead.
"""

from __future__ import annotations

import simpy

from desim.network.timing import LATE, call_at


class RelayLog:
    """Relay logs of all UAVs of one network.

    Parameters
    ----------
    env : simpy.Environment
    """

    def __init__(self, env: simpy.Environment) -> None:
        self.env = env
        self._by_msg: dict[int, set[int]] = {}

    def open(self, msg: int, go_ahead: float) -> set[int]:
        """Start the log of message ``msg``, forgotten at ``go_ahead`` (s).

        Returns
        -------
        set of int
            The (empty) set of UAV ids that handled ``msg``; add to it.
        """
        if msg in self._by_msg:
            raise ValueError(f"message {msg} is logged already")
        handled: set[int] = set()
        self._by_msg[msg] = handled
        call_at(self.env, go_ahead, lambda _ev: self._by_msg.pop(msg, None), priority=LATE)
        return handled

    def handlers(self, msg: int) -> set[int] | None:
        """UAV ids that handled ``msg`` (``None`` once the log was forgotten)."""
        return self._by_msg.get(msg)

    def logged(self, uav: int, msg: int) -> bool:
        """Whether UAV ``uav`` has ``msg`` in its log."""
        handled = self._by_msg.get(msg)
        return handled is not None and int(uav) in handled

    def entries(self, uav: int) -> list[int]:
        """Message ids in UAV ``uav``'s log, ascending."""
        uav = int(uav)
        return sorted(m for m, handled in self._by_msg.items() if uav in handled)

    def __len__(self) -> int:
        """Total number of log entries over all UAVs."""
        return sum(len(h) for h in self._by_msg.values())

    @property
    def messages(self) -> list[int]:
        """Ids of messages with a live log, ascending."""
        return sorted(self._by_msg)


__all__ = ["RelayLog"]
