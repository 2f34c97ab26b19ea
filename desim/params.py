"""Declared parameters: what a strategy or a scenario key accepts, with units.

A :class:`Param` says what one value may be: its kind (which also fixes its
unit: ``length`` is m in SI, ``time`` s, ``angle`` rad given in degrees), its
default, and its bounds. Scenario schemas are made of them, and every
avoidance law, vehicle model and behaviour declares the parameters it takes
as a ``params`` mapping of them; a scenario file may then set exactly those
(docs/API.md, "Plugins").

>>> Param("length", 0.5, positive=True).expectation()
'a positive length'
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

REQUIRED = object()

#: Field kinds and how they convert to SI. ``length`` and ``speed`` scale by the
#: file's length unit; ``angle``/``rate`` are degrees (per second) -> rad (per s).
PARAM_KINDS = ("int", "float", "str", "bool", "length", "speed", "time", "angle", "rate",
         "lengths", "speeds", "rates", "floats", "ints")

#: List kinds and the kind of their elements.
LIST_ELEMENTS = {"lengths": "length", "speeds": "speed", "rates": "rate", "floats": "float",
          "ints": "int"}

EXPECT = {
    "int": "an integer",
    "float": "a number",
    "str": "a string",
    "bool": "true or false",
    "length": "a length",
    "speed": "a speed (length/s)",
    "time": "a time in s",
    "angle": "an angle in degrees",
    "rate": "a rate in degrees/s",
    "lengths": "a list of lengths",
    "speeds": "a list of speeds (length/s)",
    "rates": "a list of rates in degrees/s",
    "floats": "a list of numbers",
    "ints": "a list of integers",
}


@dataclass(frozen=True)
class Param:
    """One declared value: a key of a scenario section, or a parameter of a strategy.

    Parameters
    ----------
    kind : str
        One of :data:`PARAM_KINDS`.
    default : Any
        Value (in file units) when the key is absent; :data:`REQUIRED` makes it
        mandatory; ``None`` means "not set".
    positive : bool
        Require > 0 (for lists: every element).
    nonnegative : bool
        Require >= 0.
    choices : tuple, optional
        Allowed values (strings).
    maximum : float, optional
        Inclusive upper bound (file units).
    length : tuple of int, optional
        Allowed list lengths.
    doc : str
        One line for the README and ``desim validate``.
    """

    kind: str
    default: Any = REQUIRED
    positive: bool = False
    nonnegative: bool = False
    choices: tuple[str, ...] | None = None
    maximum: float | None = None
    length: tuple[int, ...] | None = None
    doc: str = ""

    def expectation(self) -> str:
        if self.choices:
            return "one of " + ", ".join(f'"{c}"' for c in self.choices)
        base = EXPECT[self.kind]
        word = "positive" if self.positive else "non-negative" if self.nonnegative else ""
        if word and base.startswith("a list of "):
            base = f"a list of {word} " + base[len("a list of "):]
        elif word:
            base = f"a {word} " + base.split(" ", 1)[1]
        if self.maximum is not None:
            base += f" at most {self.maximum:g}"
        if self.length:
            base += " with " + " or ".join(str(n) for n in self.length) + " elements"
        return base


def si_name(key: str) -> str:
    """SI key for a file key (``turn_rate_max_deg`` -> ``turn_rate_max``).

    >>> si_name("turn_rate_max_deg")
    'turn_rate_max'
    """
    return key[:-4] if key.endswith("_deg") else key
