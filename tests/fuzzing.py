"""Mutations of the shipped scenario and sweep files, for the fuzz test and ``bench/fuzz.py``.

:func:`mutant` draws (with hypothesis) one mutation of one shipped file: a value
swapped for another type, NaN, +-inf, a huge, tiny or negative number, an empty
string or list, a key dropped, a key given twice, an array emptied, a list one
element longer or shorter. :func:`outcome` writes it to a folder and runs the
command line on it as a user would (``desim validate``, then ``desim run`` or
``desim sweep`` with small limits on memory and work, so that every run is
short): the contract is exit 0 or 2, never 1. A valid sweep of more than
:data:`SWEEP_RUNS` runs is validated (every grid point) but not run: its missions
are bounded while they run, not before, and a shipped sweep of 1800 missions
would take one mutant ten minutes.
"""

from __future__ import annotations

import copy
import io
import json
import math
import tomllib
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

from desim.cli import main
from desim.jit import COMPILING

ROOT = Path(__file__).resolve().parent.parent
FILES = sorted((ROOT / "scenarios" / "files").glob("**/*.toml"))
#: Limits of every fuzzed run: whatever the mutation, a run stays this small.
WORK, MEMORY = 3e5, 256 * 2**20  # UAV-ticks, bytes
LIMITS = ["--max-work", f"{WORK:g}", "--max-memory", f"{MEMORY // 2**20}M"]
#: A valid sweep mutant with more runs than this is validated, not run.
SWEEP_RUNS = 8

REPLACEMENTS = [
    math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, 1e9, 1e-300, 10**30, -(10**30),
    0, -1, -0.5, 0.0, 1, 2**63 - 1, True, False, "", "x", "rca9", [], [1, 2], ["a"], {},
    {"k": 1},
    "../../escape", "a\u0000b",
]


def _paths(doc: dict[str, Any]) -> list[tuple[Any, ...]]:
    """Every (section, key) and (array, index, key) path to a value of ``doc``."""
    out: list[tuple[Any, ...]] = []
    for sec, body in doc.items():
        if isinstance(body, dict):
            out += [(sec, k) for k in body]
        elif isinstance(body, list) and all(isinstance(x, dict) for x in body):
            out += [(sec, i, k) for i, item in enumerate(body) for k in item]
    return out


def _get(doc: dict[str, Any], path: tuple[Any, ...]) -> Any:
    node: Any = doc
    for p in path:
        node = node[p]
    return node


def _set(doc: dict[str, Any], path: tuple[Any, ...], value: Any) -> None:
    node: Any = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


@st.composite
def mutant(draw: Any, files: list[Path] | None = None) -> tuple[Path, str, str]:
    """``(original file, mutated TOML text, what was done)``."""
    path = draw(st.sampled_from(files or FILES))
    doc = tomllib.loads(path.read_text())
    doc = copy.deepcopy(doc)
    paths = _paths(doc)
    how = draw(st.sampled_from(["replace", "drop", "duplicate", "empty", "length", "section"]))
    what = how
    dup_line = None
    if how == "section" or not paths:
        sec = draw(st.sampled_from(sorted(doc)))
        choice = draw(st.sampled_from(["drop", "scalar", "empty"]))
        if choice == "drop":
            del doc[sec]
        elif choice == "scalar":
            doc[sec] = draw(st.sampled_from(REPLACEMENTS))
        else:
            doc[sec] = [] if isinstance(doc[sec], list) else {}
        what = f"section {sec}: {choice}"
    else:
        p = draw(st.sampled_from(paths))
        value = _get(doc, p)
        if how == "replace":
            new = draw(st.sampled_from(REPLACEMENTS))
            _set(doc, p, new)
            what = f"{p} = {new!r}"
        elif how == "drop":
            node = _get(doc, p[:-1])
            del node[p[-1]]
            what = f"drop {p}"
        elif how == "duplicate":
            dup_line = p
            what = f"duplicate {p}"
        elif how == "empty":
            _set(doc, p, [] if isinstance(value, list) else "" if isinstance(value, str) else 0)
            what = f"empty {p}"
        else:  # length
            if isinstance(value, list):
                new = value[:-1] if value and draw(st.booleans()) else [*value, *value[:1], 0][
                    : len(value) + 1]
            else:
                new = [value, value]
            _set(doc, p, new)
            what = f"length of {p}: {new!r}"
    if "sweep" in doc and isinstance(doc["sweep"], dict) and isinstance(
            doc["sweep"].get("scenario"), str):
        scen = doc["sweep"]["scenario"]
        if not scen.startswith("../../") and "\0" not in scen:  # keep the hostile ones
            doc["sweep"]["scenario"] = str((path.parent / scen).resolve())
    text = dumps(doc)
    if dup_line is not None:
        text = _duplicate(text, dup_line)
    return path, text, what


def outcome(original: Path, text: str, folder: Path) -> tuple[int, str]:
    """Run the command line on the mutant as a user would; ``(exit code, stderr)``."""
    folder.mkdir(parents=True, exist_ok=True)
    f = folder / original.name
    f.write_text(text)
    err = io.StringIO()
    with redirect_stdout(io.StringIO()), redirect_stderr(err):
        try:
            is_sweep = "sweep" in tomllib.loads(text)
        except tomllib.TOMLDecodeError:
            is_sweep = False
        if is_sweep:
            code = main(["validate", str(f), *LIMITS])
            if code == 0 and _runs(f) <= SWEEP_RUNS:
                code = main(["sweep", str(f), "--workers", "0", "--out",
                             str(folder / "results"), *LIMITS])
        else:
            code = main(["validate", str(f), *LIMITS])
            if code == 0:
                code = main(["run", str(f), "--quiet", "--out", str(folder / "run"), *LIMITS])
    text = err.getvalue()
    notice = COMPILING + "\n"  # a cold kernel cache says so once: not part of the outcome
    return code, text[len(notice):] if text.startswith(notice) else text


def _runs(sweep_file: Path) -> int:
    """How many runs a (valid) sweep file holds."""
    from desim.sweeps.spec import load_sweep

    return load_sweep(sweep_file, _limits()).n_jobs


def _limits():
    from desim.scenarios.budget import Limits

    return Limits(memory=MEMORY, work=WORK)


# -- a TOML writer for the mutants (tomllib reads only) ------------------------------

def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string: \\, \", \n, \uXXXX escapes as JSON's
    if isinstance(v, list):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_scalar(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else '"' + k + '"'


def dumps(doc: dict[str, Any]) -> str:
    """TOML text of ``doc`` (tables, arrays of tables, scalars, lists, inline tables)."""
    lines = []
    for sec, body in doc.items():
        if isinstance(body, dict):
            lines.append(f"[{_key(sec)}]")
            lines += [f"{_key(k)} = {_scalar(v)}" for k, v in body.items()]
        elif isinstance(body, list) and body and all(isinstance(x, dict) for x in body):
            for item in body:
                lines.append(f"[[{_key(sec)}]]")
                lines += [f"{_key(k)} = {_scalar(v)}" for k, v in item.items()]
        else:
            lines.insert(0, f"{_key(sec)} = {_scalar(body)}")
        lines.append("")
    return "\n".join(lines)


def _duplicate(text: str, path: tuple[Any, ...]) -> str:
    """Give the key at ``path`` twice (TOML refuses that)."""
    key = _key(str(path[-1]))
    out, done = [], False
    for line in text.splitlines():
        out.append(line)
        if not done and line.startswith(f"{key} = "):
            out.append(line)
            done = True
    return "\n".join(out) + "\n"


__all__ = ["FILES", "LIMITS", "dumps", "mutant", "outcome"]
