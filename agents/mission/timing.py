"""Protocol timing (5.2.2): the go-ahead and proposal deadlines, and late events."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from desim.network.timing import LATE, call_at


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


def late(env: Any, t: float) -> Any:
    """An event at ``t`` processed after every ordinary event of that instant."""
    return call_at(env, t, _noop, priority=LATE)


def _noop(_event: object) -> None:
    return None
