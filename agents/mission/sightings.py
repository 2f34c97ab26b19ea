"""Which UAV sees which target: pairs within sensor range, on arrays."""

from __future__ import annotations

import numpy as np

from desim.jit import kernel

#: Above this many UAV-target pairs detection uses a k-d tree instead of a dense distance table.
_DENSE_PAIRS = 4096


def sightings(uav_xy: np.ndarray, ranges: np.ndarray, target_xy: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(uav row, target row)`` with the target within the UAV's sensor range,
    by UAV row, then target row."""
    if uav_xy.shape[0] * target_xy.shape[0] <= _DENSE_PAIRS:
        return dense_sightings(np.ascontiguousarray(uav_xy), np.ascontiguousarray(ranges),
                               np.ascontiguousarray(target_xy))
    from scipy.spatial import cKDTree  # here: a small mission needs no SciPy

    # candidates of the largest range from one tree-to-tree query, then the exact test
    reach = float(ranges.max()) * (1.0 + 1e-9) + 1e-9
    cand = cKDTree(uav_xy).sparse_distance_matrix(cKDTree(target_xy), reach,
                                                  output_type="ndarray")
    rows, cols = cand["i"].astype(np.int64), cand["j"].astype(np.int64)
    d = uav_xy[rows] - target_xy[cols]
    keep = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= ranges[rows] * ranges[rows]
    rows, cols = rows[keep], cols[keep]
    order = np.lexsort((cols, rows))
    return rows[order], cols[order]


@kernel
def dense_sightings(uav_xy, ranges, target_xy):  # pragma: no cover - compiled
    """:func:`sightings` over all pairs (compiled loop)."""
    n, m = uav_xy.shape[0], target_xy.shape[0]
    rows = np.empty(n * m, dtype=np.int64)
    cols = np.empty(n * m, dtype=np.int64)
    k = 0
    for i in range(n):
        r2 = ranges[i] * ranges[i]
        for j in range(m):
            dx = uav_xy[i, 0] - target_xy[j, 0]
            dy = uav_xy[i, 1] - target_xy[j, 1]
            if dx * dx + dy * dy <= r2:
                rows[k] = i
                cols[k] = j
                k += 1
    return rows[:k].copy(), cols[:k].copy()
