"""Declarative schemas for scenario files, with unit conversion.

A schema maps section names to :class:`Section` objects (tables of
:class:`Field`) or :class:`TableArray` objects (``[[uavs]]``-style arrays of
tables). :func:`check` validates a parsed TOML document against a schema and
returns the SI values; every problem raises :class:`ScenarioError` naming the
file, the key path, the value and what was expected.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from scenarios.errors import ScenarioError
from scenarios.units import DEG

REQUIRED = object()

#: Field kinds and how they convert to SI. ``length`` and ``speed`` scale by the
#: file's length unit; ``angle``/``rate`` are degrees (per second) -> rad (per s).
KINDS = ("int", "float", "str", "bool", "length", "speed", "time", "angle", "rate",
         "lengths", "speeds", "rates", "floats", "ints")

#: List kinds and the kind of their elements.
_LISTS = {"lengths": "length", "speeds": "speed", "rates": "rate", "floats": "float",
          "ints": "int"}

_EXPECT = {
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
class Field:
    """One key of a section.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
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
        base = _EXPECT[self.kind]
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


@dataclass(frozen=True)
class Section:
    """A TOML table: named fields, all optional unless REQUIRED."""

    fields: Mapping[str, Field]
    doc: str = ""
    required: bool = False


@dataclass(frozen=True)
class TableArray:
    """A TOML array of tables (``[[name]]``), each checked against ``fields``."""

    fields: Mapping[str, Field]
    doc: str = ""
    required: bool = False


Schema = Mapping[str, Section | TableArray]


@dataclass
class Checked:
    """Values of one document after validation.

    Attributes
    ----------
    given : dict
        The values as written (file units), defaults filled in.
    si : dict
        The same values in SI units (sections -> keys -> values; table arrays
        -> lists of dicts). Keys ending in ``_deg`` lose the suffix here.
    """

    given: dict[str, Any] = field(default_factory=dict)
    si: dict[str, Any] = field(default_factory=dict)


def si_name(key: str) -> str:
    """SI key for a file key (``turn_rate_max_deg`` -> ``turn_rate_max``)."""
    return key[:-4] if key.endswith("_deg") else key


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _convert(f: Field, v: Any, length_unit: float, src: str, key: str) -> Any:
    bad = ScenarioError(src, key, f.expectation(), v)
    k = f.kind
    if k in _LISTS:
        if not isinstance(v, list):
            raise bad
        elem = _LISTS[k]
        if f.length and len(v) not in f.length:
            raise bad
        sub = Field(elem, positive=f.positive, nonnegative=f.nonnegative, maximum=f.maximum)
        try:
            return [_convert(sub, x, length_unit, src, key) for x in v]
        except ScenarioError:
            raise bad from None
    if k == "str":
        if not isinstance(v, str) or (f.choices and v not in f.choices):
            raise bad
        return v
    if k == "bool":
        if not isinstance(v, bool):
            raise bad
        return v
    if k == "int":
        if not isinstance(v, int) or isinstance(v, bool):
            raise bad
    elif not _is_number(v) or not math.isfinite(v):
        raise bad
    if f.positive and not v > 0:
        raise bad
    if f.nonnegative and not v >= 0:
        raise bad
    if f.maximum is not None and v > f.maximum:
        raise bad
    if k in ("length", "speed"):
        return float(v) * length_unit
    if k in ("angle", "rate"):
        return float(v) * DEG
    if k in ("float", "time"):
        return float(v)
    return v


def _check_table(
    fields: Mapping[str, Field], table: Any, length_unit: float, src: str, prefix: str
) -> tuple[dict[str, Any], dict[str, Any]]:
    if not isinstance(table, dict):
        raise ScenarioError(src, prefix, "a table", table)
    unknown = sorted(set(table) - set(fields))
    if unknown:
        key = unknown[0]
        raise ScenarioError(
            src, f"{prefix}.{key}", "one of the keys " + ", ".join(sorted(fields)), table[key]
        )
    given: dict[str, Any] = {}
    si: dict[str, Any] = {}
    for key, f in fields.items():
        path = f"{prefix}.{key}"
        if key in table:
            v = table[key]
        elif f.default is REQUIRED:
            raise ScenarioError(src, path, f.expectation())
        else:
            v = f.default
        given[key] = v
        si[si_name(key)] = None if v is None else _convert(f, v, length_unit, src, path)
    return given, si


def check(
    doc: Mapping[str, Any],
    schema: Schema,
    src: str,
    length_unit: float,
) -> Checked:
    """Validate ``doc`` against ``schema``.

    Parameters
    ----------
    doc : mapping
        Parsed TOML.
    schema : Schema
    src : str
        File name for messages.
    length_unit : float
        Metres per file length unit.

    Returns
    -------
    Checked

    Raises
    ------
    ScenarioError
    """
    unknown = sorted(set(doc) - set(schema))
    if unknown:
        key = unknown[0]
        raise ScenarioError(src, key, "one of the sections " + ", ".join(sorted(schema)),
                            doc[key])
    out = Checked()
    for name, sec in schema.items():
        if isinstance(sec, TableArray):
            items = doc.get(name, [])
            if name not in doc and sec.required:
                raise ScenarioError(src, name, f"at least one [[{name}]] table")
            if not isinstance(items, list):
                raise ScenarioError(src, name, f"an array of tables ([[{name}]])", items)
            gl, sl = [], []
            for k, item in enumerate(items):
                g, s = _check_table(sec.fields, item, length_unit, src, f"{name}[{k}]")
                gl.append(g)
                sl.append(s)
            out.given[name], out.si[name] = gl, sl
        else:
            if name not in doc and sec.required:
                raise ScenarioError(src, name, f"a [{name}] table")
            g, s = _check_table(sec.fields, doc.get(name, {}), length_unit, src, name)
            out.given[name], out.si[name] = g, s
    return out


Validator = Callable[[Checked, str], None]
