"""Optimal coalition formation, OCFA: Algorithm 4.3 (4.2.2).

Stage 1 is Algorithm 4.1 (the minimum-time coalition ``C``, coalition time
``tau*``). Stage 2 solves Eqs. (4.9)-(4.10), the smallest sub-coalition of
``C`` that still covers the requirement, as a 0-1 integer programme

    minimise  sum_k x_k   subject to  sum_k R^U_k,p x_k >= R^T_p  (all p),  x_k in {0, 1},

with ``scipy.optimize.milp`` (HiGHS branch and bound; the thesis used MATLAB's
``bintprog``). Every sub-coalition that covers the requirement keeps the last
recruit of ``C``, so the coalition time stays ``tau*``.

Choices where the thesis is loose:

* Candidates outside ``C`` whose ETA equals ``tau*`` exactly are also offered
  to stage 2: they do not delay the strike, and with them stage 2 returns a
  smallest coalition among *all* minimum-time coalitions (the claim of 4.2.2),
  not only among the subsets of the ETA-sorted prefix.
* Among smallest coalitions the programme prefers earlier recruits: member
  ``k`` (recruitment rank ``r_k`` of ``K``) costs ``1 + r_k / (K (K + 1))``,
  which breaks ties deterministically without changing the optimal size.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from desim.agents.coalition.ptcfa import two_stage
from desim.agents.coalition.resources import Candidate, Coalition, Pool, covers


def min_size_coalition(p: Pool, members: np.ndarray) -> np.ndarray:
    """Stage 2 of Algorithm 4.3: smallest covering subset, Eqs. (4.9)-(4.10).

    Parameters
    ----------
    p : Pool
    members : ndarray of int
        A covering coalition (pool indices) in recruitment order.

    Returns
    -------
    ndarray of int
        A smallest covering subset, in recruitment order.

    Raises
    ------
    RuntimeError
        HiGHS did not return an optimal solution (it always should: ``members``
        itself is feasible).
    """
    if members.size <= 1:
        return members
    total = p.resources[members].sum(axis=0)
    if not np.any(np.all(total - p.resources[members] >= p.required, axis=1)):
        # No single member is redundant, so no smaller subset covers either
        # (resources are non-negative): the coalition is the unique optimum.
        return members
    from scipy.optimize import LinearConstraint, milp  # here: scipy.optimize takes 0.3 s

    need = p.required > 0.0
    A = p.resources[members][:, need].T
    K = members.size
    cost = 1.0 + np.arange(K) / (K * (K + 1.0))
    res = milp(
        cost,
        constraints=LinearConstraint(A, lb=p.required[need], ub=np.inf),
        integrality=np.ones(K),
        bounds=(0.0, 1.0),
        options={"mip_rel_gap": 0.0},
    )
    if res.status != 0 or res.x is None:
        raise RuntimeError(f"stage 2 integer programme failed: {res.message}")
    chosen = members[np.round(res.x) > 0.5]
    if not covers(p.resources[chosen].sum(axis=0), p.required):
        raise RuntimeError("stage 2 integer programme returned a non-covering coalition")
    return chosen


def ocfa(
    required: Sequence[float] | np.ndarray,
    candidates: Iterable[Candidate],
    *,
    seed: object = None,
) -> Coalition | None:
    """Two-stage optimal coalition formation (OCFA), Algorithm 4.3.

    Parameters
    ----------
    required : array_like, shape (m,)
        Target requirement ``R^T`` (Eq. 4.2), non-negative.
    candidates : iterable of (uav_id, resources, eta)
        As for :func:`desim.agents.coalition.ptcfa`; ETA in s.
    seed : ignored
        Accepted so every entry of ``ALGORITHMS`` has the same signature.

    Returns
    -------
    (members, coalition_time) or None
        A smallest minimum-time coalition, member ids in recruitment order
        (ascending ETA), and its coalition time in s; ``([], 0.0)`` when
        nothing is required; None when infeasible.

    Examples
    --------
    Tables 4.1/4.2:

    >>> table = [("U1", (2, 1), 123), ("U2", (1, 3), 47), ("U3", (1, 1), 63),
    ...          ("U4", (2, 0), 172), ("U5", (3, 2), 207), ("U6", (0, 2), 96)]
    >>> ocfa((5, 3), table)
    (['U2', 'U1', 'U4'], 172.0)
    """
    del seed
    return two_stage(required, candidates, _smallest_of_the_fastest)


def _smallest_of_the_fastest(p: Pool, stage1: np.ndarray) -> np.ndarray:
    """Stage 2 of Algorithm 4.3: the smallest coalition among the stage-1 members
    and every candidate whose ETA ties the coalition time."""
    tau = p.eta[stage1[-1]]
    order = np.argsort(p.eta, kind="stable")
    tied = order[stage1.size:][p.eta[order[stage1.size:]] == tau]
    return min_size_coalition(p, np.concatenate([stage1, tied]))
