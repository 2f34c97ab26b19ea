"""Errors of bad input: one exception type, one line naming the file, key and value.

Every error the user can fix (a scenario, sweep or results file, a run
folder, a command-line value, a plan too large to run) is an
:class:`InputError`; the command line prints its message and exits with 2.
The subclasses say where the input came from.
"""

from __future__ import annotations

import json
from typing import Any


class InputError(ValueError):
    """Bad input, named: the file (or option), the key path, the value and what was expected.

    The message names the file, the key path, the value found and what was
    expected, e.g.::

        table-2.1.toml: avoidance.method = "rca9": expected one of "none", "rca2d"

    Parameters
    ----------
    source : str
        The file (or ``--set``) the value came from.
    key : str
        Dotted key path (``""`` for the file as a whole).
    expected : str
        What would have been accepted.
    value : Any, optional
        The value found; omitted for a missing key.
    """

    _MISSING = object()

    def __init__(self, source: str, key: str, expected: str, value: Any = _MISSING) -> None:
        self.source, self.key, self.expected, self.value = source, key, expected, value
        where = f"{source}: {key}" if key else source
        if value is InputError._MISSING:
            msg = f"{where}: missing: expected {expected}"
            if not key:
                msg = f"{where}: expected {expected}"
        else:
            msg = f"{where} = {_show(value)}: expected {expected}"
        super().__init__(msg)
        self.message = msg
        # the constructor's arguments, so that the error can be made again from them
        # (SimPy re-raises a process's exception as type(exc)(*exc.args))
        self.args = (source, key, expected, value)

    def __str__(self) -> str:
        return self.message

    def __reduce__(self) -> tuple[Any, ...]:  # pickles to sweep workers and back
        missing = self.value is InputError._MISSING
        return (_rebuild, (type(self), self.source, self.key, self.expected,
                           None if missing else self.value, missing))


def _rebuild(cls: type[InputError], source: str, key: str, expected: str, value: Any,
             missing: bool) -> InputError:
    return cls(source, key, expected, InputError._MISSING if missing else value)


def one_line(text: str) -> str:
    """``text`` with every character that is not printable (newlines, NUL, other
    control and separator characters) written as a ``\\uXXXX`` escape.

    >>> one_line("a\\nb")
    'a\\\\u000ab'
    """
    return "".join(c if c.isprintable() else f"\\u{ord(c):04x}" for c in text)


def _show(value: Any) -> str:
    if isinstance(value, str):  # quoted, control characters escaped: the message stays one line
        return one_line(json.dumps(value, ensure_ascii=False))
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a table"
    return repr(value)


class ScenarioError(InputError):
    """Bad input in a scenario or sweep file, or in a ``--set`` override."""


class RunFolderError(InputError):
    """A run or results folder that is missing, corrupt, or mixes two runs."""


class PlanError(InputError):
    """A scenario or sweep whose estimated memory or work exceeds the limits."""
