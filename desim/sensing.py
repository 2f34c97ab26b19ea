"""What each UAV perceives of its neighbours (thesis 2.1.1, 2.5.1 noise studies).

Neighbours are found with one :class:`scipy.spatial.cKDTree` per tick, never by
all-pairs loops. Avoidance laws receive *perceived* relative states (with the
optional measurement noise of Tables 2.3-2.4); metrics use the truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Sensed:
    """Directed neighbour pairs ``i -> j`` (``j`` within ``i``'s sensor range).

    All arrays have one entry per pair, sorted by ``i`` then ``j``; ``i`` and
    ``j`` index the ``slots`` array the pairs were computed for (local rows,
    not fleet slots).

    Attributes
    ----------
    i, j : ndarray of int64
        Local row of the observer and of the observed UAV.
    dp : ndarray, shape (n_pairs, 3), m
        Perceived ``p_j - p_i``.
    vj : ndarray, shape (n_pairs, 3), m/s
        Perceived velocity of ``j``.
    """

    i: np.ndarray
    j: np.ndarray
    dp: np.ndarray
    vj: np.ndarray

    def __len__(self) -> int:
        return int(self.i.size)


def directed_pairs(
    pos: np.ndarray, ranges: np.ndarray, tree: cKDTree | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """All ordered pairs ``(i, j)``, ``i != j``, with ``|p_i - p_j| <= ranges[i]``.

    Parameters
    ----------
    pos : ndarray, shape (n, d), m
    ranges : ndarray, shape (n,), m
        Sensor range of each observer.
    tree : cKDTree, optional
        A tree already built on ``pos`` (see :meth:`desim.fleet.Fleet.live_tree`).

    Returns
    -------
    i, j : ndarray of int64
        Sorted by ``i`` then ``j``.
    """
    n = pos.shape[0]
    if n < 2:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty.copy()
    rmax = float(np.max(ranges))
    if tree is None:
        from scipy.spatial import cKDTree
    pairs = (tree if tree is not None else cKDTree(pos)).query_pairs(rmax, output_type="ndarray")
    if pairs.size == 0:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty.copy()
    a, b = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    i = np.concatenate([a, b])
    j = np.concatenate([b, a])
    if not np.all(ranges == rmax):
        d = pos[i] - pos[j]
        keep = np.einsum("ij,ij->i", d, d) <= ranges[i] ** 2
        i, j = i[keep], j[keep]
    order = np.lexsort((j, i))
    return i[order], j[order]


def sense(
    pos: np.ndarray,
    vel: np.ndarray,
    ranges: np.ndarray,
    *,
    sigma_pos: float = 0.0,
    sigma_heading: float = 0.0,
    rng: np.random.Generator | None = None,
    tree: cKDTree | None = None,
) -> Sensed:
    """Perceived neighbour states of every UAV.

    Parameters
    ----------
    pos : ndarray, shape (n, 3), m
        True positions.
    vel : ndarray, shape (n, 3), m/s
        True velocities.
    ranges : ndarray, shape (n,), m
        Sensor range of each UAV.
    sigma_pos : float, m
        Standard deviation of the Gaussian error on each horizontal coordinate
        of a sensed neighbour's position (Table 2.3). 0 gives the truth.
    sigma_heading : float, rad
        Standard deviation of the Gaussian error on a sensed neighbour's
        heading (Table 2.4); the velocity is rotated about the vertical.
    rng : numpy.random.Generator, optional
        Noise stream; required when a sigma is positive.
    tree : cKDTree, optional
        A tree already built on ``pos``.

    Returns
    -------
    Sensed
    """
    i, j = directed_pairs(pos, ranges, tree)
    dp = pos[j] - pos[i]
    vj = vel[j]
    if (sigma_pos > 0 or sigma_heading > 0) and i.size:
        if rng is None:
            raise ValueError("sensing noise needs an rng")
        if sigma_pos > 0:
            dp = dp.copy()
            dp[:, :2] += rng.normal(0.0, sigma_pos, size=(i.size, 2))
        if sigma_heading > 0:
            e = rng.normal(0.0, sigma_heading, size=i.size)
            c, s = np.cos(e), np.sin(e)
            vj = vj.copy()
            vx, vy = vj[:, 0].copy(), vj[:, 1].copy()
            vj[:, 0] = c * vx - s * vy
            vj[:, 1] = s * vx + c * vy
    return Sensed(i=i, j=j, dp=dp, vj=vj)
