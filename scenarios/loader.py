"""Load a scenario file: parse TOML, apply overrides, validate, convert to SI."""

from __future__ import annotations

import copy
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from desim.errors import ScenarioError
from desim.registry import is_reference
from desim.scenarios.kinds import KINDS, Kind
from desim.scenarios.schema import Checked, Section, check
from desim.scenarios.units import LENGTH

if TYPE_CHECKING:  # pragma: no cover
    from desim.runfolder import Run
    from desim.scenarios.budget import Limits


@dataclass
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    path : Path or None
        The file it came from.
    source : str
        How messages name it (the path as given).
    kind : Kind
    given : dict
        Values as written, defaults filled in (file units).
    si : dict
        The same in SI units; ``_deg`` keys lose the suffix.
    overrides : dict of str to Any
        ``--set`` values applied on top of the file.
    """

    path: Path | None
    source: str
    kind: Kind
    given: dict[str, Any]
    si: dict[str, Any]
    overrides: dict[str, Any]

    @property
    def name(self) -> str:
        """Run name: ``scenario.name`` or the file's stem."""
        n = self.given["scenario"]["name"]
        if n:
            return str(n)
        return self.path.stem if self.path else "scenario"

    @property
    def seed(self) -> int:
        return int(self.given["scenario"]["seed"])

    @property
    def dt(self) -> float:
        """Fleet tick, s."""
        return float(self.si["scenario"]["dt"])

    def run(self, seed: int | None = None, out: str | os.PathLike[str] | None = None, *,
            limits: Limits | None = None) -> Run:
        """Run this scenario (with another ``seed`` if given); write ``out`` if given.

        Parameters
        ----------
        seed : int, optional
            Run seed instead of ``scenario.seed`` (validated like the file's).
        out : path-like, optional
            Run folder to write (atomically, as a whole).
        limits : desim.scenarios.budget.Limits, optional
            Memory and work the run may plan for (default: a quarter of the
            machine's memory, 1e10 UAV-ticks); over them, a ``PlanError``.

        Returns
        -------
        Run
            ``.summary``, ``.trace`` (DataFrame), ``.states`` and ``.path``.
        """
        from desim.scenarios.execute import execute

        sc = self if seed is None else self.with_seed(seed)
        return execute(sc, out, limits=limits)

    def with_seed(self, seed: int) -> Scenario:
        """A copy with another seed (validated like the file's), its overrides kept."""
        return _validate(self._document(), self.source, path=self.path,
                         overrides={**self.overrides, "scenario.seed": seed})

    def _document(self) -> dict[str, Any]:
        return copy.deepcopy(self._doc)  # type: ignore[attr-defined]


def parse_value(text: str) -> Any:
    """Parse a ``--set`` value as a TOML value; a bare word is a string.

    Examples
    --------
    >>> parse_value("3"), parse_value("0.5"), parse_value("rca2d"), parse_value("[1, 2]")
    (3, 0.5, 'rca2d', [1, 2])
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_overrides(items: list[str] | None) -> dict[str, Any]:
    """Turn ``["section.key=value", ...]`` into a dict, checking the form."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key.count(".") != 1 or not all(key.split(".")):
            raise ScenarioError("--set", item, "section.key=value")
        out[key] = parse_value(value.strip())
    return out


def _apply(doc: dict[str, Any], overrides: dict[str, Any], kind: Kind) -> None:
    for key, value in overrides.items():
        sec, _, name = key.partition(".")
        spec = kind.schema.get(sec)
        dynamic = isinstance(spec, Section) and spec.extra is not None  # checked with the table
        if not isinstance(spec, Section) or (name not in spec.fields and not dynamic):
            known = sorted(
                f"{s}.{k}" for s, t in kind.schema.items() if isinstance(t, Section)
                for k in t.fields
            )
            raise ScenarioError("--set", key, "a key of this scenario kind: " + ", ".join(known),
                                value)
        table = doc.setdefault(sec, {})
        if not isinstance(table, dict):
            raise ScenarioError("--set", key, f"[{sec}] to be a table", table)
        table[name] = value


def load_document(
    doc: dict[str, Any],
    source: str,
    *,
    path: Path | None = None,
    overrides: dict[str, Any] | None = None,
) -> Scenario:
    """Validate an already-parsed document (see :func:`load`); ``doc`` is left as it is."""
    return _validate(copy.deepcopy(doc), source, path=path, overrides=overrides)


def _validate(doc: dict[str, Any], source: str, *, path: Path | None = None,
              overrides: dict[str, Any] | None = None) -> Scenario:
    """:func:`load_document` of a document nobody else holds (just parsed, or a copy),
    which the overrides change in place; a copy of it as given is kept."""
    overrides = dict(overrides or {})
    original = copy.deepcopy(doc)
    scen = doc.get("scenario")
    if not isinstance(scen, dict):
        raise ScenarioError(source, "scenario", "a [scenario] table with kind = ...",
                            scen if scen is not None else ScenarioError._MISSING)
    kind_name = overrides.get("scenario.kind", scen.get("kind"))
    if kind_name is None:
        raise ScenarioError(source, "scenario.kind", KINDS.choices())
    if not isinstance(kind_name, str) or KINDS.get(kind_name) is None:
        expected = KINDS.choices()
        if isinstance(kind_name, str) and is_reference(kind_name):
            expected = f"an importable scenario kind ({KINDS.why(kind_name)})"
        raise ScenarioError(source, "scenario.kind", expected, kind_name)
    kind = KINDS[kind_name]
    _apply(doc, overrides, kind)
    units = doc.get("units", {})
    if not isinstance(units, dict):
        raise ScenarioError(source, "units", "a table", units)
    unit = units.get("length", "m")
    if not isinstance(unit, str) or unit not in LENGTH:
        raise ScenarioError(
            source, "units.length", "one of " + ", ".join(f'"{u}"' for u in LENGTH), unit
        )
    checked: Checked = check(doc, kind.schema, source, LENGTH[unit])
    from desim.scenarios.common import check_run_name

    check_run_name(checked.given["scenario"]["name"], source)
    if kind.validate:
        kind.validate(checked, source)
    sc = Scenario(path, source, kind, checked.given, checked.si, overrides)
    sc._doc = original  # type: ignore[attr-defined]
    return sc


def load(
    source: str | os.PathLike[str] | dict[str, Any],
    overrides: dict[str, Any] | list[str] | None = None,
) -> Scenario:
    """Read and validate a scenario: a file, TOML text, or a dict in the file schema.

    Parameters
    ----------
    source : path-like, str or dict
        A path to a TOML scenario file; TOML text (a ``str`` with a newline);
        or a dict shaped as the file (``{"scenario": {"kind": ...}, ...}``,
        lengths in ``units.length``, angles in ``_deg`` keys).
    overrides : dict or list of str, optional
        ``{"section.key": value}`` or ``["section.key=value"]`` applied on top
        of the file and validated like its own values.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        On any unreadable file, TOML syntax error, unknown key, wrong type or
        out-of-range value; the message names the file, the key and what was
        expected. A dict or text names itself ``<dict>`` or ``<toml>``.

    Examples
    --------
    >>> sc = load("[scenario]\\nkind = 'broadcast'\\nduration = 1.0\\n"
    ...           "[network]\\nmode = 'global'\\n[[uavs]]\\nid = 1\\npos = [0, 0]\\n")
    >>> sc.kind.name, sc.si["scenario"]["duration"]
    ('broadcast', 1.0)
    >>> load({"scenario": {"kind": "broadcast"}})
    Traceback (most recent call last):
    ...
    desim.errors.ScenarioError: <dict>: scenario.duration: missing: expected a positive time in s
    """
    if isinstance(overrides, list):
        overrides = parse_overrides(overrides)
    if isinstance(source, dict):
        return load_document(source, "<dict>", overrides=overrides)
    if isinstance(source, str) and "\n" in source:
        return _validate(_parse_toml(source, "<toml>"), "<toml>", overrides=overrides)
    if not isinstance(source, str | os.PathLike):
        raise ScenarioError(repr(source)[:60], "", "a path, TOML text or a dict")
    p = Path(source)
    src = str(source)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ScenarioError(src, "", f"a readable file ({exc.strerror})") from None
    except ValueError as exc:  # an embedded NUL byte in the path
        raise ScenarioError(src.replace("\0", "\\0"), "", f"a file path ({exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(src, "", "a UTF-8 text file") from None
    return _validate(_parse_toml(text, src), src, path=p, overrides=overrides)


def _parse_toml(text: str, src: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(src, "", f"valid TOML ({exc})") from None
