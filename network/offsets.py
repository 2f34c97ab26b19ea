"""Squared distances between a few fleet slots between ticks, compiled.

The contending channel decides each frame on its own: its sender's
neighbours, the senders of the frames it overlapped, the senders on the air
when a node senses the carrier, the invariance of each accepted copy's link.
Each is a handful of UAVs, where a NumPy expression costs its fixed overhead
per call (a dozen calls, some 13 us) and the arithmetic nothing. These
kernels compute the same values in one call (about 2 us).

**The same bits as the array code.** Positions are extrapolated as
:meth:`desim.fleet.Fleet.positions_at` does (``pos`` at the tick, else
``pos + vel * h``), offsets are the same differences, their squares are added
in coordinate order as :func:`desim.vectors.sq_norms` adds them, and the
link test is :func:`desim.network.links.within`. Neither NumPy's products and
sums nor the kernels' are fused (no fast-math). Tested with hypothesis against
the array expressions, compiled and as Python.

The kernels are short loops of exact arithmetic, so a process that has not
loaded Numba runs their Python source, with the same bits, until the
interpreted budget of :mod:`desim.jit` is spent (a long contended run then
loads Numba, a short one never pays for it).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from desim.jit import kernel, numba_loaded


@kernel(interpret_first=True)
def _at(pos, vel, h, s):  # pragma: no cover - compiled
    """Slot ``s``'s position ``h`` s after the tick, as ``Fleet.positions_at``."""
    if h == 0.0:
        return pos[s, 0], pos[s, 1], pos[s, 2]
    return pos[s, 0] + vel[s, 0] * h, pos[s, 1] + vel[s, 1] * h, pos[s, 2] + vel[s, 2] * h


@kernel(interpret_first=True)
def _sq_dists(pos, vel, h, a, b):  # pragma: no cover - compiled
    """``|p[b[j]] - p[a[i]]|^2`` for every ``i, j`` at ``h`` s after the tick."""
    d2 = np.empty((a.size, b.size))
    q = np.empty((b.size, 3))
    for j in range(b.size):
        q[j, 0], q[j, 1], q[j, 2] = _at(pos, vel, h, b[j])
    for i in range(a.size):
        px, py, pz = _at(pos, vel, h, a[i])
        for j in range(b.size):
            dx = q[j, 0] - px
            dy = q[j, 1] - py
            dz = q[j, 2] - pz
            d2[i, j] = (dx * dx + dy * dy) + dz * dz
    return d2


@kernel(interpret_first=True)
def _hits(pos, vel, h, a, b, r):  # pragma: no cover - compiled
    """Whether each ``a[i]`` is within ``r`` of any ``b[j]`` at ``h`` s after the
    tick (:func:`~desim.network.links.within`)."""
    hit = np.zeros(a.size, dtype=np.bool_)
    d2 = _sq_dists(pos, vel, h, a, b)
    r2 = r * r
    for i in range(a.size):
        for j in range(b.size):
            if d2[i, j] <= r2:
                hit[i] = True
                break
    return hit


@kernel(interpret_first=True)
def _meets(pos, vel, h, a, b, r):  # pragma: no cover - compiled
    """Per slot of ``a``: 1 when it is one of ``b``, else 2 when it is within ``r`` of
    one of them at ``h`` s after the tick, else 0."""
    out = np.zeros(a.size, dtype=np.int64)
    hit = _hits(pos, vel, h, a, b, r)
    for i in range(a.size):
        for j in range(b.size):
            if a[i] == b[j]:
                out[i] = 1
                break
        if out[i] == 0 and hit[i]:
            out[i] = 2
    return out


@kernel(interpret_first=True)
def _near(pos, vel, h, slot, cand, r):  # pragma: no cover - compiled
    """The slots of ``cand`` within ``r`` of ``slot`` (in order) and their squared
    distances."""
    one = np.empty(1, dtype=np.int64)
    one[0] = slot
    d2 = _sq_dists(pos, vel, h, one, cand)
    keep = np.empty(cand.size, dtype=np.int64)
    kept = np.empty(cand.size)
    r2 = r * r
    m = 0
    for j in range(cand.size):
        if d2[0, j] <= r2:
            keep[m] = cand[j]
            kept[m] = d2[0, j]
            m += 1
    return keep[:m], kept[:m]


@kernel(interpret_first=True)
def _receivers(pos, vel, h, alive, failed, slot, cand, r, over):  # pragma: no cover - compiled
    """A unit-disk frame's receivers: the slots of ``cand`` within ``r`` of ``slot``
    (as :func:`_near`), their squared distances, and each one's code by the
    reception rules 1, 3 and 4 against the senders ``over`` of the overlapping
    frames: 2 not flying, 1 failed, 4 itself one of ``over``, 5 within ``r`` of
    one of them, else 0 (the codes of :mod:`desim.network.contention`)."""
    nbrs, d2 = _near(pos, vel, h, slot, cand, r)
    met = _meets(pos, vel, h, nbrs, over, r)
    code = np.zeros(nbrs.size, dtype=np.int64)
    for i in range(nbrs.size):
        q = nbrs[i]
        if not alive[q]:
            code[i] = 2
        elif failed[q]:
            code[i] = 1
        elif met[i] == 1:
            code[i] = 4
        elif met[i] == 2:
            code[i] = 5
    return nbrs, d2, code


@kernel(interpret_first=True)
def _stays(pos, vel, h, slot, b, duration, r):  # pragma: no cover - compiled
    """:func:`desim.network.links.stays_in_range` of the links ``slot``--``b[j]``
    over ``duration`` s."""
    out = np.empty(b.size, dtype=np.bool_)
    r2 = r * r
    px, py, pz = _at(pos, vel, h, slot)
    for j in range(b.size):
        q = b[j]
        qx, qy, qz = _at(pos, vel, h, q)
        dx, dy, dz = qx - px, qy - py, qz - pz
        ex = dx + (vel[q, 0] - vel[slot, 0]) * duration
        ey = dy + (vel[q, 1] - vel[slot, 1]) * duration
        ez = dz + (vel[q, 2] - vel[slot, 2]) * duration
        out[j] = ((dx * dx + dy * dy) + dz * dz <= r2
                  and (ex * ex + ey * ey) + ez * ez <= r2)
    return out


@kernel
def _abs_max(a):  # pragma: no cover - compiled
    """``np.abs(a).max()`` of a 2-D array (``nan`` if any element is)."""
    m = 0.0
    for i in range(a.shape[0]):
        for c in range(a.shape[1]):
            v = abs(a[i, c])
            if v != v:
                return v
            if v > m:
                m = v
    return m


def sq_dists(fleet: Any, t: float, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared distances between slots ``a[i]`` and ``b[j]`` at ``t`` (s), m^2, shape
    ``(len(a), len(b))``: ``sq_norms`` of the offsets of ``positions_at``."""
    return _sq_dists(fleet.pos, fleet.vel, float(t - fleet.t_tick), a, b)


def hits(fleet: Any, t: float, a: np.ndarray, b: np.ndarray, comm_range: float,
         ) -> np.ndarray:
    """Whether each slot of ``a`` is linked at ``t`` (s) to any slot of ``b``, by
    :func:`~desim.network.links.within`."""
    return _hits(fleet.pos, fleet.vel, float(t - fleet.t_tick), a, b, comm_range)


def near(fleet: Any, t: float, slot: int, cand: np.ndarray, comm_range: float,
         ) -> tuple[np.ndarray, np.ndarray]:
    """The slots of ``cand`` linked to ``slot`` at ``t`` (s) by
    :func:`~desim.network.links.within`, in order, and their squared distances, m^2."""
    return _near(fleet.pos, fleet.vel, float(t - fleet.t_tick), slot, cand, comm_range)


def receivers(fleet: Any, t: float, slot: int, cand: np.ndarray, comm_range: float,
              over: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit-disk frame's receivers at ``t`` (s) among ``cand``, their squared
    distances (m^2) and their codes against the overlapping senders ``over``, in
    one call (:func:`_receivers`)."""
    return _receivers(fleet.pos, fleet.vel, float(t - fleet.t_tick), fleet.alive,
                      fleet.failed, slot, cand, comm_range, over)


def stays(fleet: Any, t: float, slot: int, b: np.ndarray, duration: float,
          comm_range: float) -> np.ndarray:
    """:func:`~desim.network.links.stays_in_range` of the links ``slot``--``b`` from
    ``t`` (s) for ``duration`` s (not negative)."""
    return _stays(fleet.pos, fleet.vel, float(t - fleet.t_tick), slot, b, float(duration),
                  comm_range)


def abs_max(a: np.ndarray) -> float:
    """``float(np.abs(a).max())`` of a non-empty 2-D array, one call once Numba is loaded."""
    if numba_loaded():
        return float(_abs_max(a))
    return float(np.abs(a).max())


__all__ = ["abs_max", "hits", "near", "receivers", "sq_dists", "stays"]
