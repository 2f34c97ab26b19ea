"""Vector arithmetic with one fixed order of operations.

Every squared distance of the package is :func:`sq_norms`: the squares added
in coordinate order, ``(x^2 + y^2) + z^2``, as the compiled loops add them and
as SciPy's KD-tree adds them. ``np.einsum("ij,ij->i", d, d)`` does not fix the
order (it gives ``(x^2 + z^2) + y^2`` on some machines), so two paths that
decide the same range test with different sums could disagree in the last bit
exactly at the boundary, in 3-D (a planar vector's ``z^2`` is 0 and every order
gives the same bits).
"""

from __future__ import annotations

import numpy as np


def sq_norms(d: np.ndarray) -> np.ndarray:
    """Squared lengths of the vectors along the last axis, m^2: the squares added in
    coordinate order, ``(x^2 + y^2) + z^2`` (the one sum of the package).

    Examples
    --------
    >>> sq_norms(np.array([[3.0, 4.0, 12.0], [1.0, 0.0, 0.0]])).tolist()
    [169.0, 1.0]
    """
    out = d[..., 0] * d[..., 0]
    for c in range(1, d.shape[-1]):
        out += d[..., c] * d[..., c]
    return out


__all__ = ["sq_norms"]
