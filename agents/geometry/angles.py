"""Angle helpers (rad)."""

from __future__ import annotations

import numpy as np


def wrap_pi(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return np.mod(np.asarray(a, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
