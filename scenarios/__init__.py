"""Scenario and sweep files and the builders that turn them into a World.

Importing this package registers every scenario kind.
"""

from scenarios import broadcast as _broadcast  # noqa: F401  (registers the kind)
from scenarios import random_flights as _random_flights  # noqa: F401  (registers the kind)
from scenarios import rendezvous as _rendezvous  # noqa: F401  (registers the kind)
from scenarios import search_prosecute as _search_prosecute  # noqa: F401  (registers the kind)
from scenarios import streams as _streams  # noqa: F401  (registers the kind)
from scenarios.errors import ScenarioError
from scenarios.kinds import KINDS, Built, Kind
from scenarios.loader import Scenario, load, load_document, parse_overrides

__all__ = ["KINDS", "Built", "Kind", "Scenario", "ScenarioError", "load", "load_document",
           "parse_overrides"]
