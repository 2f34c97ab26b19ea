"""Protocol timing (5.2.2): the go-ahead and proposal deadlines, and late events."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from desim.network.timing import LAST, LATE, call_at


@dataclass
class Timing:
    """Protocol timing parameters (5.2.2), s."""

    hmax: int
    hop_delay: float
    window: float
    decide: float
    retry: float = 5.0
    update_every: float = 1.0
    confirm: bool = False

    def go_ahead(self, t0: float) -> float:
        """``tau_G = t0 + 3 hmax hop_delay + window + decide`` (5.2.2); with the
        confirmation round (``confirm``), ``t0 + 5 hmax hop_delay + window + decide``:
        the acknowledgements travel back and the confirmation out again."""
        floods = 5 if self.confirm else 3
        return t0 + floods * self.hmax * self.hop_delay + self.window + self.decide

    def close(self, t0: float) -> float:
        """Deadline for proposals, ``t0 + 2 hmax hop_delay + window``."""
        return t0 + 2 * self.hmax * self.hop_delay + self.window

    def acks_due(self, t0: float) -> float:
        """Deadline for acknowledgements (``confirm``): the decision, sent at
        ``close + decide``, and the answers each take ``hmax hop_delay``."""
        return self.close(t0) + self.decide + 2 * self.hmax * self.hop_delay


def late(env: Any, t: float) -> Any:
    """An event at ``t`` processed after every ordinary event of that instant."""
    return call_at(env, t, _noop, priority=LATE)


def last(env: Any, t: float) -> Any:
    """An event at ``t`` processed after every :data:`late` event of that instant and
    what these send at that instant: a member's hold ends after the leaders whose
    rounds close then have flooded their decisions or confirmations, even over links
    with no hop delay."""
    return call_at(env, t, _noop, priority=LAST)


def _noop(_event: object) -> None:
    return None
