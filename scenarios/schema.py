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

from desim.errors import ScenarioError
from desim.params import LIST_ELEMENTS, REQUIRED, Param, si_name
from desim.scenarios.units import DEG

#: A key of a section is a declared parameter (:class:`desim.params.Param`).
Field = Param

#: Largest magnitude of a value of these kinds, in SI (m, m/s, s, rad/s): beyond any vehicle,
#: region or mission this simulator models, and far from where squares of positions
#: and speeds, or times on the 1 ns protocol grid, overflow or lose all precision.
#: ``README``, "Reliability".
SI_LIMITS = {"length": 1e9, "speed": 1e5, "time": 1e13, "rate": 100.0}
#: Largest magnitude of an integer value (ids, counts): what a 64-bit integer holds.
INT_LIMIT = 2**63 - 1


#: ``extra(given, checked, src, key) -> fields``: the keys a table may hold
#: beyond its fixed ones, from the fixed ones' values (``given``, file units)
#: and the sections checked before it (``checked``, a :class:`Checked`). The
#: keys a strategy declares (an avoidance law's parameters) come in this way.
Extra = Callable[[Mapping[str, Any], "Checked", str, str], Mapping[str, Field]]


@dataclass(frozen=True)
class Section:
    """A TOML table: named fields, all optional unless REQUIRED.

    ``extra``, when set, adds the fields that depend on the fixed ones'
    values (:data:`Extra`); they are checked after the fixed fields.
    """

    fields: Mapping[str, Field]
    doc: str = ""
    required: bool = False
    extra: Extra | None = None


@dataclass(frozen=True)
class TableArray:
    """A TOML array of tables (``[[name]]``), each checked against ``fields``
    (and ``extra``, as for :class:`Section`)."""

    fields: Mapping[str, Field]
    doc: str = ""
    required: bool = False
    extra: Extra | None = None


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


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _convert(f: Field, v: Any, length_unit: float, src: str, key: str) -> Any:
    def bad() -> ScenarioError:  # made only when raised (a large file converts many values)
        return ScenarioError(src, key, f.expectation(), v)

    k = f.kind
    if k in LIST_ELEMENTS:
        if not isinstance(v, list):
            raise bad()
        elem = LIST_ELEMENTS[k]
        if f.length and len(v) not in f.length:
            raise bad()
        sub = Field(elem, positive=f.positive, nonnegative=f.nonnegative, maximum=f.maximum)
        try:
            return [_convert(sub, x, length_unit, src, key) for x in v]
        except ScenarioError:
            raise bad() from None
    if k == "str":
        if not isinstance(v, str) or (f.choices and v not in f.choices):
            raise bad()
        return v
    if k == "bool":
        if not isinstance(v, bool):
            raise bad()
        return v
    if k == "int":
        if not isinstance(v, int) or isinstance(v, bool):
            raise bad()
        if abs(v) > INT_LIMIT:
            raise ScenarioError(src, key, f"{f.expectation()} of magnitude at most 2**63 - 1",
                                v)
    elif not _is_number(v) or not math.isfinite(v):
        raise bad()
    if f.positive and not v > 0:
        raise bad()
    if f.nonnegative and not v >= 0:
        raise bad()
    if f.maximum is not None and v > f.maximum:
        raise bad()
    if k in ("length", "speed"):
        out = float(v) * length_unit
    elif k in ("angle", "rate"):
        out = float(v) * DEG
    elif k in ("float", "time"):
        out = float(v)
    else:
        return v
    if not math.isfinite(out):  # finite as written, not once in SI (1e306 nmi)
        raise bad()
    limit = SI_LIMITS.get(k)
    if limit is not None and abs(out) > limit:
        scale = (length_unit if k in ("length", "speed") else DEG if k in ("angle", "rate")
                 else 1.0)
        raise ScenarioError(src, key, f"{f.expectation()} of magnitude at most "
                            f"{limit / scale:.6g}", v)
    return out


def _check_table(
    sec: Section | TableArray, table: Any, length_unit: float, src: str, prefix: str,
    checked: Checked,
) -> tuple[dict[str, Any], dict[str, Any]]:
    if not isinstance(table, dict):
        raise ScenarioError(src, prefix, "a table", table)
    given: dict[str, Any] = {}
    si: dict[str, Any] = {}

    def fill(fields: Mapping[str, Field]) -> None:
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

    fields: dict[str, Field] = dict(sec.fields)
    if sec.extra is None:
        _refuse_unknown(table, fields, src, prefix)
        fill(fields)
    else:
        fill(fields)
        more = sec.extra(given, checked, src, prefix)
        fields.update((k, f) for k, f in more.items() if k not in fields)
        _refuse_unknown(table, fields, src, prefix)
        fill({k: f for k, f in fields.items() if k not in given})
    return given, si


def _refuse_unknown(table: dict[str, Any], fields: Mapping[str, Field], src: str,
                    prefix: str) -> None:
    unknown = sorted(set(table) - set(fields), key=str)
    if unknown:
        key = unknown[0]
        raise ScenarioError(
            src, f"{prefix}.{key}", "one of the keys " + ", ".join(sorted(fields)), table[key]
        )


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
                g, s = _check_table(sec, item, length_unit, src, f"{name}[{k}]", out)
                gl.append(g)
                sl.append(s)
            out.given[name], out.si[name] = gl, sl
        else:
            if name not in doc and sec.required:
                raise ScenarioError(src, name, f"a [{name}] table")
            g, s = _check_table(sec, doc.get(name, {}), length_unit, src, name, out)
            out.given[name], out.si[name] = g, s
    return out


Validator = Callable[[Checked, str], None]
