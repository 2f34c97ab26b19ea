"""The registry of scenario kinds.

A kind names a schema (what its file may hold), an optional cross-field
validator and a builder that turns a loaded :class:`~scenarios.loader.Scenario`
into a ready-to-run :class:`Built`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from scenarios.schema import Checked, Schema

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World
    from scenarios.loader import Scenario


@dataclass
class Built:
    """A world ready to run.

    Attributes
    ----------
    world : World
    until : float, s
        Last tick to simulate.
    summary : callable
        Returns the kind's metrics (a flat dict of numbers) after the run.
    """

    world: World
    until: float
    summary: Callable[[], dict[str, Any]]


@dataclass(frozen=True)
class Kind:
    """One scenario kind."""

    name: str
    schema: Schema
    build: Callable[[Scenario], Built]
    validate: Callable[[Checked, str], None] | None = None
    doc: str = ""


KINDS: dict[str, Kind] = {}


def register(kind: Kind) -> Kind:
    """Add ``kind`` to :data:`KINDS`."""
    KINDS[kind.name] = kind
    return kind


def kind_names() -> tuple[str, ...]:
    """Names of all registered kinds (import :mod:`scenarios` first)."""
    return tuple(sorted(KINDS))
