"""Row-wise 3-vector helpers, cheaper than the general NumPy routines on small arrays.

``numpy.cross`` and ``numpy.linalg.norm`` handle any shape and axis, which costs
tens of microseconds per call; the per-tick laws call them on (n, 3) rows only.
"""

from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (broadcasting a (3,) row is allowed)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def norm(a: np.ndarray) -> np.ndarray:
    """Row-wise Euclidean norm of an (n, d) array."""
    return np.sqrt(np.einsum("ij,ij->i", a, a))


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (n, d) arrays."""
    return np.einsum("ij,ij->i", a, b)
