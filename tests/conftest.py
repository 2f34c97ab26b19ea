"""Shared fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

import desim  # noqa: F401  (before NumPy: it keeps NumPy off its AVX-512 paths, desim/simd.py)

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios" / "files"

MILE = 1609.344
V500 = 500 * MILE / 3600.0  # 500 mph in m/s


@pytest.fixture
def scenario_dir() -> Path:
    return SCENARIOS
