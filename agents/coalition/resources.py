"""Resource vectors (Eqs. 4.1, 4.2) and the candidate list the coalition algorithms take.

A *requirement* ``R^T`` is a vector of non-negative quantities, one per
resource type; a *candidate* is ``(uav_id, resources, eta)``: a UAV that
answered a coalition request, its resource vector ``R^U`` and its ETA to the
target in seconds. Vectors of different lengths are compared as if the
shorter one were padded with zeros (a target needs ``m <= n`` of the ``n``
types a UAV carries, 4.1).
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Sequence
from typing import NamedTuple

import numpy as np

#: One answer to a coalition request: (uav_id, resource vector, ETA in s).
Candidate = tuple[Hashable, Sequence[float] | np.ndarray, float]
#: What every coalition algorithm returns: members in pick order and the
#: coalition time (max ETA of the members, s), or None when infeasible.
Coalition = tuple[list[Hashable], float]


class Pool(NamedTuple):
    """Validated candidates as arrays, in input order.

    Attributes
    ----------
    ids : list
        UAV ids.
    resources : ndarray, shape (k, n)
        One row per candidate, padded to the requirement's length.
    eta : ndarray, shape (k,), s
    required : ndarray, shape (n,)
    """

    ids: list[Hashable]
    resources: np.ndarray
    eta: np.ndarray
    required: np.ndarray


def as_vector(values: Sequence[float] | np.ndarray, what: str) -> np.ndarray:
    """A 1-D float array of finite, non-negative quantities."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1:
        raise ValueError(f"{what} must be a 1-D vector, got shape {v.shape}")
    if not np.all(np.isfinite(v)) or np.any(v < 0.0):
        raise ValueError(f"{what} must hold finite non-negative numbers, got {v.tolist()}")
    return v


def pool(required: Sequence[float] | np.ndarray, candidates: Iterable[Candidate]) -> Pool:
    """Check and pack a requirement and candidates for the algorithms.

    Candidates whose ETA is not finite (NaN or ``inf``: they cannot reach the
    target) are left out. Ids must be unique.

    Raises
    ------
    ValueError
        Malformed vectors, negative quantities, negative ETAs or repeated ids.
    """
    req = as_vector(required, "required")
    entries = list(candidates)
    ids: list[Hashable] = [entry[0] for entry in entries]
    eta = np.array([float(entry[2]) for entry in entries], dtype=float)
    rows = [entry[1] for entry in entries]
    try:                                     # the usual case: one length for all
        res = np.array(rows, dtype=float)
    except ValueError:                       # ragged
        res = None
    if res is None or res.ndim != 2:
        vectors = [as_vector(r, f"resources of UAV {uav!r}")
                   for uav, r in zip(ids, rows, strict=True)]
        width = max((v.size for v in vectors), default=0)
        res = np.zeros((len(vectors), width))
        for i, v in enumerate(vectors):
            res[i, : v.size] = v
    bad = ~np.all(np.isfinite(res) & (res >= 0.0), axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(f"resources of UAV {ids[k]!r} must hold finite non-negative "
                         f"numbers, got {np.asarray(rows[k]).tolist()}")
    if np.any(eta < 0.0):
        k = int(np.argmax(eta < 0.0))
        raise ValueError(f"ETA of UAV {ids[k]!r} is negative: {eta[k]}")
    if len(set(ids)) != len(ids):
        seen: set[Hashable] = set()
        twice = next(u for u in ids if u in seen or seen.add(u))
        raise ValueError(f"UAV {twice!r} appears twice among the candidates")
    keep = np.isfinite(eta)
    if not keep.all():
        ids = [u for u, k in zip(ids, keep, strict=True) if k]
        res, eta = res[keep], eta[keep]
    n = max(req.size, res.shape[1])
    return Pool(ids, np.pad(res, ((0, 0), (0, n - res.shape[1]))), eta,
                np.pad(req, (0, n - req.size)))


def covers(resources: np.ndarray, required: np.ndarray) -> bool:
    """Eq. (4.6): the summed resources meet the requirement in every type."""
    return bool(np.all(resources >= required))


def consumption(
    required: Sequence[float] | np.ndarray,
    member_resources: Sequence[Sequence[float]] | np.ndarray,
) -> np.ndarray:
    """Resources each member spends on a strike, greedily in member order.

    Each member in turn gives, per type, what is still needed up to what it
    holds: member ``k`` spends ``min(R^U_k, max(0, R^T - sum_{l<k} R^U_l))``.
    The thesis does not say how a coalition shares the cost; this rule spends
    exactly the requirement when the coalition covers it.

    Parameters
    ----------
    required : array_like, shape (n,)
        Target requirement ``R^T``.
    member_resources : array_like, shape (k, n)
        Resource vectors of the members, in coalition order.

    Returns
    -------
    ndarray, shape (k, n)
        Spent quantities; subtract them from the members' resources.

    Examples
    --------
    >>> consumption([5, 3], [[1, 1], [0, 2], [2, 1], [2, 0]]).tolist()
    [[1.0, 1.0], [0.0, 2.0], [2.0, 0.0], [2.0, 0.0]]
    """
    req = as_vector(required, "required")
    res = np.asarray(member_resources, dtype=float)
    if res.size == 0:
        return np.zeros((0, req.size))
    res = np.atleast_2d(res)
    n = max(req.size, res.shape[1])
    req = np.pad(req, (0, n - req.size))
    res = np.pad(res, ((0, 0), (0, n - res.shape[1])))
    before = np.cumsum(res, axis=0) - res
    return np.clip(req - before, 0.0, res)
