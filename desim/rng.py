"""Named random streams derived from one run seed.

One :class:`numpy.random.Generator` per purpose (``spawn``, ``search``,
``sensor``, ``network``, ``targets``, ...), so adding draws to one purpose
never shifts another's numbers, and the same seed gives the same run.
"""

from __future__ import annotations

import zlib

import numpy as np


def as_generator(seed: int | np.random.Generator | None) -> np.random.Generator:
    """Accept ``None``, an int or a Generator, as NumPy and NetworkX do."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


class Streams:
    """Independent generators keyed by purpose.

    Parameters
    ----------
    seed : int
        The run seed (non-negative).

    Examples
    --------
    >>> a, b = Streams(7), Streams(7)
    >>> bool(a.get("spawn").random() == b.get("spawn").random())
    True
    """

    def __init__(self, seed: int) -> None:
        self.seed = int(seed)
        self._streams: dict[str, np.random.Generator] = {}

    def get(self, purpose: str) -> np.random.Generator:
        """The generator for ``purpose`` (created on first use)."""
        g = self._streams.get(purpose)
        if g is None:
            key = zlib.crc32(purpose.encode())
            g = np.random.default_rng(np.random.SeedSequence([self.seed, key]))
            self._streams[purpose] = g
        return g
