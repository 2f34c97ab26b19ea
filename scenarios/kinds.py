"""The registry of scenario kinds.

A kind names a schema (what its file may hold), an optional cross-field
validator and a builder that turns a loaded :class:`~desim.scenarios.loader.Scenario`
into a ready-to-run :class:`Built`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from desim.registry import Registry
from desim.scenarios.schema import Checked, Schema

if TYPE_CHECKING:  # pragma: no cover
    from desim.scenarios.loader import Scenario
    from desim.world import World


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
    #: ``estimate(scenario) -> desim.scenarios.budget.Estimate``: the cost of a run.
    estimate: Callable[[Scenario], Any] | None = None


def _check_kind(obj: Any) -> str | None:
    return None if isinstance(obj, Kind) else "expected a desim.scenarios.Kind"


#: The scenario kinds, by name (``scenario.kind``). Installed packages add
#: theirs under the entry-point group ``desim.kinds`` (a :class:`Kind` object).
KINDS: Registry[Kind] = Registry("scenario kind", "desim.kinds", check=_check_kind)


def register(kind: Kind) -> Kind:
    """Add ``kind`` to :data:`KINDS`."""
    return KINDS.register(kind.name, kind)
