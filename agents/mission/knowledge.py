"""What each UAV knows of the targets others have taken (5.2.2, 5.4.3).

A UAV that hears of a coalition for a target counts it taken until the strike
time plus a grace of ``retry`` seconds: a coalition that has not destroyed its
target by then (a member never heard the decision, a link broke) lets the
target be led again, for what it still requires.
"""

from __future__ import annotations

import math
from collections import defaultdict


class TakenTargets:
    """Per UAV: target id -> until when it counts as taken (s).

    Parameters
    ----------
    grace : float, s
        Late members still count as on their way this long after the strike time.
    """

    def __init__(self, grace: float) -> None:
        self.grace = float(grace)
        self.until: defaultdict[int, dict[int, float]] = defaultdict(dict)

    def heard(self, uid: int, tid: int, now: float) -> bool:
        """Whether ``uid`` heard of a coalition for ``tid`` that is still due at ``now``."""
        until = self.until[uid].get(tid)
        return until is not None and now <= until

    def mark(self, uid: int, tid: int, strike_t: float) -> None:
        """``uid`` learnt of a coalition for ``tid`` striking at ``strike_t`` (s)."""
        self.extend(uid, tid, strike_t + self.grace)

    def forget(self, uid: int, tid: int) -> None:
        """``uid`` learnt that the coalition for ``tid`` was cancelled."""
        self.until[uid].pop(tid, None)

    def extend(self, uid: int, tid: int, until: float) -> None:
        """``tid`` counts as taken for ``uid`` at least until ``until`` (s)."""
        self.until[uid][tid] = max(self.until[uid].get(tid, -math.inf), until)
