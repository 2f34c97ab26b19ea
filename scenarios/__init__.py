"""Scenario and sweep files and the builders that turn them into a World.

Every built-in scenario kind is registered here by reference: its module (and
whatever it flies: missions, the radio, the flying wing) is imported when a
scenario first names the kind, so loading a broadcast study does not import
the mission code, and the other way round.
"""

from desim.errors import ScenarioError
from desim.scenarios.execute import execute
from desim.scenarios.kinds import KINDS, Built, Kind
from desim.scenarios.loader import Scenario, load, load_document, parse_overrides

for _kind in ("broadcast", "random_flights", "rendezvous", "search_prosecute", "streams"):
    KINDS.register_lazy(_kind, f"desim.scenarios.{_kind}:KIND")

__all__ = ["KINDS", "Built", "Kind", "Scenario", "ScenarioError", "execute", "load",
           "load_document", "parse_overrides"]
