"""Polynomial time coalition formation, PTCFA: Algorithms 4.1 and 4.2 (4.2.1).

Stage 1 (Algorithm 4.1) recruits candidates in ascending ETA until their
summed resources cover the requirement; by Theorem 4.2 no feasible coalition
has a smaller coalition time. Stage 2 (Algorithm 4.2) walks the coalition in
recruitment order and drops every member whose resources the rest can do
without. Complexity ``O(N (log N + m))`` (Theorem 4.4).

:func:`ptcfa_printed` prunes as the pseudo-code of Algorithm 4.2 reads, where
a member found necessary keeps its resources subtracted (see
:func:`prune_as_printed`); the thesis' examples of 4.5.1 and 4.5.3 follow it.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Sequence

import numpy as np

from desim.agents.coalition.resources import Candidate, Coalition, Pool, covers, pool


def min_time_coalition(p: Pool) -> np.ndarray | None:
    """Algorithm 4.1: the shortest ETA-sorted prefix that covers the requirement.

    Parameters
    ----------
    p : Pool
        Candidates from :func:`desim.agents.coalition.resources.pool`.

    Returns
    -------
    ndarray of int or None
        Indices into the pool in recruitment (ascending ETA, then input)
        order, or None when even all candidates fall short.
    """
    order = np.argsort(p.eta, kind="stable")                     # line 2
    if order.size == 0:
        return None
    running = np.cumsum(p.resources[order], axis=0)              # lines 5-6
    enough = np.all(running >= p.required, axis=1)               # line 8
    if not enough.any():
        return None                                              # line 17
    return order[: int(np.argmax(enough)) + 1]                   # line 15


def prune(p: Pool, members: np.ndarray) -> np.ndarray:
    """Algorithm 4.2: drop, in order, each member the others can do without.

    Parameters
    ----------
    p : Pool
    members : ndarray of int
        A covering coalition (indices into the pool), e.g. from Algorithm 4.1.

    Returns
    -------
    ndarray of int
        The kept members, in their original order.
    """
    total = p.resources[members].sum(axis=0)
    keep = []
    for k in members:                                            # line 1
        without = total - p.resources[k]                         # line 3
        if covers(without, p.required):                          # line 4
            total = without                                      # lines 5-6
        else:
            keep.append(k)
    return np.asarray(keep, dtype=int)


def prune_as_printed(p: Pool, members: np.ndarray) -> np.ndarray:
    """Algorithm 4.2 line by line: line 3 takes a member's resources off for good.

    The pseudo-code subtracts ``R^Uk`` from the coalition's resources (line 3)
    whether or not ``Uk`` leaves, and its line 6 restores nothing, so once one
    member is found necessary the running total no longer covers the target and
    every later member stays. The text of 4.2.1 (the Table 4.1 example: "U3 and
    its resources are restored") describes :func:`prune`; both give Table 4.1's
    {U3, U6, U1, U4}. This reading is the one that gives the thesis' coalitions
    in the examples of 4.5.1 ({U2, U3, U4} for T4, Fig. 4.10, where {U3, U4}
    suffices, then {U3, U4} for T3 and {U1, U2} for T2 with what is left) and
    4.5.3 ({U1, U3, U4, U5} for T2, Fig. 4.28, if U5 answered before U4).

    Parameters
    ----------
    p : Pool
    members : ndarray of int
        A covering coalition (indices into the pool), e.g. from Algorithm 4.1.

    Returns
    -------
    ndarray of int
        The kept members, in their original order: those after the first
        member the others cannot do without, and that member.
    """
    total = p.resources[members].sum(axis=0)
    keep = []
    for k in members:                                            # line 1
        total = total - p.resources[k]                           # line 3
        if covers(total, p.required):                            # line 4
            continue                                             # lines 5-6
        keep.append(k)
    return np.asarray(keep, dtype=int)


def ptcfa(
    required: Sequence[float] | np.ndarray,
    candidates: Iterable[Candidate],
    *,
    seed: object = None,
) -> Coalition | None:
    """Two-stage polynomial time coalition formation (PTCFA), Algorithms 4.1 + 4.2.

    Parameters
    ----------
    required : array_like, shape (m,)
        Target requirement ``R^T`` (Eq. 4.2), non-negative.
    candidates : iterable of (uav_id, resources, eta)
        The UAVs that answered: id, resource vector ``R^U`` (Eq. 4.1) and ETA
        to the target in s. Candidates with a non-finite ETA are ignored.
    seed : ignored
        Accepted so every entry of ``ALGORITHMS`` has the same signature.

    Returns
    -------
    (members, coalition_time) or None
        Member ids in recruitment order (ascending ETA) and the coalition time
        ``tau_c`` = the largest member ETA, s; ``([], 0.0)`` when nothing is
        required; None when the candidates together cannot cover the
        requirement.

    Examples
    --------
    Tables 4.1/4.2:

    >>> table = [("U1", (2, 1), 123), ("U2", (1, 3), 47), ("U3", (1, 1), 63),
    ...          ("U4", (2, 0), 172), ("U5", (3, 2), 207), ("U6", (0, 2), 96)]
    >>> ptcfa((5, 3), table)
    (['U3', 'U6', 'U1', 'U4'], 172.0)
    """
    del seed
    return two_stage(required, candidates, prune)


def two_stage(
    required: Sequence[float] | np.ndarray,
    candidates: Iterable[Candidate],
    stage2: Callable[[Pool, np.ndarray], np.ndarray],
) -> Coalition | None:
    """Algorithm 4.1, then ``stage2(pool, stage1)`` on its minimum-time coalition.

    The frame PTCFA (Algorithm 4.2 as stage 2) and OCFA (Algorithm 4.3) share:
    ``([], 0.0)`` when nothing is required, None when the candidates cannot
    cover the requirement, otherwise the kept member ids and the coalition
    time, the largest kept ETA (s).
    """
    p = pool(required, candidates)
    if not p.required.any():
        return [], 0.0
    stage1 = min_time_coalition(p)
    if stage1 is None:
        return None
    members = stage2(p, stage1)
    ids: list[Hashable] = [p.ids[k] for k in members]
    return ids, float(p.eta[members].max())


def ptcfa_printed(
    required: Sequence[float] | np.ndarray,
    candidates: Iterable[Candidate],
    *,
    seed: object = None,
) -> Coalition | None:
    """PTCFA with Algorithm 4.2 as printed (:func:`prune_as_printed`).

    Same parameters and results as :func:`ptcfa`; only the pruning differs.
    Every coalition it returns covers the requirement at PTCFA's coalition
    time, with members PTCFA may have dropped.

    Examples
    --------
    The coalition for T4 in 4.5.1: U3 (the leader), U2 and U4 in ETA order,
    R^T4 = (3, 4, 1):

    >>> cands = [(3, (3, 2, 4), 50.0), (2, (2, 1, 3), 110.4), (4, (2, 2, 0), 113.5)]
    >>> ptcfa((3, 4, 1), cands)[0], ptcfa_printed((3, 4, 1), cands)[0]
    ([3, 4], [3, 2, 4])
    """
    del seed
    return two_stage(required, candidates, prune_as_printed)
