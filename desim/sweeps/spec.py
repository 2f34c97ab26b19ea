"""Sweep files: one scenario run over a grid of overrides and a list of seeds.

A sweep file (TOML)::

    [sweep]
    name = "table-2.1-sweep"          # default: the file's stem; rows go to results/<name>/
    scenario = "../table-2.1.toml"    # relative to this file
    seeds = 20                        # seeds 1..20, or a list of distinct integers
    metrics = ["near_misses", "efficiency"]   # keys of the run's summary to store

    [grid]                            # cartesian product of overrides
    "random_flights.count" = [20, 40, 60]
    "avoidance.method" = ["none", "rca2d"]

Every grid key must be a key of the scenario's kind, and every grid point is
loaded (validated like a ``--set`` value) before anything runs, so a bad value
stops the sweep at once with a :class:`~desim.errors.ScenarioError` naming
the sweep file, the key, the value and what was expected. Metrics are checked
against the summary of the first run that finishes: a name the summary lacks
stops the sweep with the list of keys it has.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from desim.errors import PlanError, ScenarioError

if TYPE_CHECKING:  # pragma: no cover
    from desim.scenarios.budget import Limits

#: Store columns that are not grid keys or metrics; a metric may not take these names.
RESERVED = ("sweep", "seed", "wall_time_s", "error", "version")

_SWEEP_KEYS = ("name", "scenario", "seeds", "metrics")

#: Unit label of a scenario field kind (length-based kinds use the file's unit).
_FIELD_UNITS = {"time": "s", "angle": "deg", "rate": "deg/s", "speed": "{}/s", "length": "{}",
                "lengths": "{}", "speeds": "{}/s", "rates": "deg/s"}


@dataclass(frozen=True)
class Job:
    """One run of a sweep: a grid point and a seed.

    Plain data, so it pickles to worker processes and Dask workers. The
    scenario travels as its parsed document, so workers need no access to the
    sweep's files (unless ``run_dir`` asks them to write a run folder).
    """

    sweep: str
    point: dict[str, Any]
    seed: int
    document: dict[str, Any]
    source: str
    path: str
    metrics: tuple[str, ...]
    run_dir: str | None = None

    @property
    def key(self) -> tuple[Any, ...]:
        """Identity in the results store: the grid values, then the seed."""
        return (*self.point.values(), self.seed)


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file.

    Attributes
    ----------
    path : Path
        The sweep file.
    source : str
        How messages name it (the path as given).
    name : str
        ``sweep.name``: the results folder's name.
    scenario_path : Path
        The scenario file (resolved against the sweep file's folder).
    document : dict
        The scenario file, parsed.
    seeds : sequence of int
        A ``range`` for ``seeds = N``, else the tuple given.
    metrics : tuple of str
    grid : dict of str to tuple
        Override key -> values, in file order.
    units : dict of str to str
        Grid key -> unit label of its values (``""`` when none).
    """

    path: Path
    source: str
    name: str
    scenario_path: Path
    document: dict[str, Any] = field(repr=False)
    seeds: range | tuple[int, ...]
    metrics: tuple[str, ...]
    grid: dict[str, tuple[Any, ...]]
    units: dict[str, str]

    @property
    def keys(self) -> tuple[str, ...]:
        """The grid keys (store columns), in file order."""
        return tuple(self.grid)

    @property
    def n_points(self) -> int:
        """Number of grid points (1 without a grid)."""
        return math.prod(len(v) for v in self.grid.values())

    @property
    def n_jobs(self) -> int:
        """Number of (grid point, seed) runs."""
        return self.n_points * len(self.seeds)

    def points(self) -> Iterator[dict[str, Any]]:
        """Every grid point (one ``{key: value}`` dict each; one ``{}`` without a grid),
        generated as needed."""
        for values in itertools.product(*self.grid.values()):
            yield dict(zip(self.grid, values, strict=True))

    def jobs(self, runs_dir: str | Path | None = None) -> Iterator[Job]:
        """Every (grid point, seed) job, points outermost, generated as needed.

        Parameters
        ----------
        runs_dir : path-like, optional
            When given, each job writes its run folder under it.
        """
        for point in self.points():
            for seed in self.seeds:
                run_dir = None
                if runs_dir is not None:
                    run_dir = str(Path(runs_dir) / run_folder_name(point, seed))
                yield Job(self.name, point, seed, self.document, str(self.scenario_path),
                          str(self.scenario_path), self.metrics, run_dir)

    def manifest(self) -> dict[str, Any]:
        """What the results folder records about the sweep (``sweep.json``)."""
        return {"sweep": self.name, "grid": list(self.keys), "metrics": list(self.metrics),
                "units": self.units, "sweep_file": str(self.path),
                "scenario": str(self.scenario_path)}


def run_folder_name(point: dict[str, Any], seed: int) -> str:
    """Folder name of one run, e.g. ``avoidance.method=none,seed=3``."""
    parts = [f"{k}={v}" for k, v in point.items()] + [f"seed={seed}"]
    return ",".join(parts).replace("/", "_").replace("\\", "_")


#: Most runs one sweep may hold (``sweep.seeds`` times the grid points).
MAX_RUNS = 1_000_000
#: Most grid points (each is loaded and validated before anything runs).
MAX_POINTS = 10_000


def load_sweep(path: str | Path, limits: Limits | None = None) -> Sweep:
    """Read and validate a sweep file, including every grid point.

    Parameters
    ----------
    path : path-like
        A TOML sweep file.
    limits : desim.scenarios.budget.Limits, optional
        What one run, and the whole sweep, may plan for (default limits).

    Returns
    -------
    Sweep

    Raises
    ------
    ScenarioError
        On an unreadable file, an unknown or mistyped ``[sweep]`` key, an empty
        or duplicated list, or a grid value that the scenario refuses.
    PlanError
        When the sweep holds more than :data:`MAX_RUNS` runs or
        :data:`MAX_POINTS` grid points, or a run or the sweep as a whole plans
        for more memory or work than ``limits``.
    """
    p = Path(path)
    src = str(path)
    try:
        doc = tomllib.loads(p.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise ScenarioError(src, "", f"a readable file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(src, "", "a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(src, "", f"valid TOML ({exc})") from None
    unknown = sorted(set(doc) - {"sweep", "grid"})
    if unknown:
        raise ScenarioError(src, unknown[0], "one of the sections grid, sweep", doc[unknown[0]])
    head = doc.get("sweep")
    if not isinstance(head, dict):
        raise ScenarioError(src, "sweep", "a [sweep] table",
                            head if head is not None else ScenarioError._MISSING)
    bad = sorted(set(head) - set(_SWEEP_KEYS))
    if bad:
        raise ScenarioError(src, f"sweep.{bad[0]}", "one of the keys " + ", ".join(_SWEEP_KEYS),
                            head[bad[0]])
    name = _name(head, src, p)
    scen = head.get("scenario")
    if not isinstance(scen, str) or not scen:
        raise ScenarioError(src, "sweep.scenario", "a scenario file path (relative to the sweep "
                            "file)", scen if scen is not None else ScenarioError._MISSING)
    seeds = _seeds(head.get("seeds", ScenarioError._MISSING), src)
    grid = _grid(doc.get("grid", {}), src)
    metrics = _metrics(head.get("metrics", ScenarioError._MISSING), src, grid)
    n_points = math.prod(len(v) for v in grid.values())
    if n_points > MAX_POINTS:
        raise PlanError(src, "grid", f"at most {MAX_POINTS} grid points (this grid has "
                        f"{n_points:.3g}: every point is validated before a run)",
                        ScenarioError._MISSING)
    if n_points * len(seeds) > MAX_RUNS:
        raise PlanError(src, "sweep.seeds", f"at most {MAX_RUNS} runs in one sweep (this one "
                        f"has {n_points * len(seeds):.3g}: {n_points} grid points x "
                        f"{len(seeds)} seeds)", head.get("seeds"))
    scenario_path = p.parent / scen
    document = _scenario(scenario_path, scen, src)
    units = _check_points(document, scenario_path, grid, seeds, src, limits)
    return Sweep(p, src, name, scenario_path, document, seeds, metrics, grid, units)


def _name(head: dict[str, Any], src: str, p: Path) -> str:
    name = head.get("name", p.stem)
    if (not isinstance(name, str) or not name.strip() or name in (".", "..")
            or any(c in name for c in "/\\\0")):
        raise ScenarioError(src, "sweep.name", "a non-empty name usable as a folder name", name)
    return name


def _seeds(v: Any, src: str) -> range | tuple[int, ...]:
    key = "sweep.seeds"
    expect = "a positive integer N (seeds 1..N) or a non-empty list of distinct integers >= 0"
    if v is ScenarioError._MISSING:
        raise ScenarioError(src, key, expect)
    if _is_int(v):
        if v < 1:
            raise ScenarioError(src, key, expect, v)
        if v > MAX_RUNS:  # before range(): len() of a range must fit in 64 bits
            raise PlanError(src, key, f"at most {MAX_RUNS} runs in one sweep (this one "
                            f"has {v:.3g} seeds)", v)
        return range(1, v + 1)  # lazy: len(), min(), max() and iteration, no list
    if not isinstance(v, list) or not v or not all(_is_int(s) and s >= 0 for s in v):
        raise ScenarioError(src, key, expect, v)
    dup = _first_duplicate(v)
    if dup is not None:
        raise ScenarioError(src, key, f"distinct seeds ({dup} appears twice)", v)
    return tuple(v)


def _metrics(v: Any, src: str, grid: dict[str, tuple[Any, ...]]) -> tuple[str, ...]:
    key = "sweep.metrics"
    expect = "a non-empty list of names of run-summary metrics"
    if v is ScenarioError._MISSING:
        raise ScenarioError(src, key, expect)
    if not isinstance(v, list) or not v or not all(isinstance(m, str) and m for m in v):
        raise ScenarioError(src, key, expect, v)
    dup = _first_duplicate(v)
    if dup is not None:
        raise ScenarioError(src, key, f"distinct metrics ({dup!r} appears twice)", v)
    for m in v:
        if m in RESERVED or m in grid:
            raise ScenarioError(src, key, f"metrics other than {', '.join(RESERVED)} and the "
                                f"grid keys (every row has those already; {m!r} is one)", v)
    return tuple(v)


def _grid(table: Any, src: str) -> dict[str, tuple[Any, ...]]:
    if not isinstance(table, dict):
        raise ScenarioError(src, "grid", "a [grid] table of \"section.key\" = [values]", table)
    flat: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, dict):  # unquoted dotted keys: [grid] network.hmax = [...]
            for k2, v2 in v.items():
                flat[f"{k}.{k2}"] = v2
        else:
            flat[k] = v
    out: dict[str, tuple[Any, ...]] = {}
    for k, values in flat.items():
        where = f"grid.{k}"
        sec, _, name = k.partition(".")
        if not sec or not name or "." in name:
            raise ScenarioError(src, where, 'a key of the form "section.key"', values)
        if k == "scenario.seed":
            raise ScenarioError(src, where, "seeds given by sweep.seeds, not in [grid]", values)
        expect = "a non-empty list of values of one type (numbers, strings or booleans)"
        if not isinstance(values, list) or not values:
            raise ScenarioError(src, where, expect, values)
        if not all(_scalar(x) for x in values) or len({_type(x) for x in values}) > 1:
            raise ScenarioError(src, where, expect, values)
        dup = _first_duplicate(values)
        if dup is not None:
            raise ScenarioError(src, where, f"distinct values ({dup!r} appears twice)", values)
        out[k] = tuple(values)
    return out


def _scenario(path: Path, given: str, src: str) -> dict[str, Any]:
    import desim.scenarios

    try:
        desim.scenarios.load(path)
    except ScenarioError as exc:
        raise ScenarioError(src, "sweep.scenario", f"a valid scenario file ({exc})",
                            given) from None
    return tomllib.loads(path.read_text("utf-8"))


def _check_points(document: dict[str, Any], path: Path, grid: dict[str, tuple[Any, ...]],
                  seeds: range | tuple[int, ...], src: str,
                  limits: Limits | None = None) -> dict[str, str]:
    """Load every grid point (with the first seed, and the first point with every
    seed's extremes) so a bad value stops the sweep before any run, check each run's
    and the sweep's plan against ``limits``; return the units."""
    from desim.scenarios import budget
    from desim.scenarios.loader import load_document

    limits = limits or budget.Limits()
    points = (dict(zip(grid, vs, strict=True)) for vs in itertools.product(*grid.values()))
    first = dict(zip(grid, (v[0] for v in grid.values()), strict=True))
    checks = itertools.chain(((pt, seeds[0]) for pt in points),
                             [(first, min(seeds)), (first, max(seeds))])
    sc = None
    total = 0.0
    for point, seed in checks:
        try:
            sc = load_document(document, str(path), path=path,
                               overrides={**point, "scenario.seed": seed})
            est = budget.check(sc, limits)
        except PlanError as exc:
            raise PlanError(src, f"grid.{exc.key}" if exc.key in point else exc.key,
                            exc.expected, point.get(exc.key, exc.value)) from None
        except ScenarioError as exc:
            if exc.key in point:
                raise ScenarioError(src, f"grid.{exc.key}", exc.expected,
                                    point[exc.key]) from None
            shown = ", ".join(f"{k} = {v!r}" for k, v in point.items())
            raise ScenarioError(src, "", f"[grid] points that make valid scenarios; at "
                                f"{shown or 'the scenario as written'}: {exc}") from None
        if seed == seeds[0]:
            total += est.work * len(seeds)
    if total > limits.work:
        raise PlanError(src, "sweep.seeds", f"a sweep of bounded work: its runs would take "
                        f"about {total:.3g} UAV-ticks, the limit is {limits.work:.3g} "
                        "(--max-work raises it)", len(seeds))
    assert sc is not None
    unit = sc.given.get("units", {}).get("length", "m")
    units = {}
    for k in grid:
        sec, _, name = k.partition(".")
        f = sc.kind.schema[sec].fields.get(name)  # None: a strategy's declared parameter
        units[k] = _FIELD_UNITS.get(f.kind, "").format(unit) if f is not None else ""
    return units


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _scalar(v: Any) -> bool:
    if isinstance(v, float):
        return math.isfinite(v)
    return isinstance(v, str | int | bool)


def _type(v: Any) -> str:
    """Type family of a grid value: ints and floats mix (a float column)."""
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, int | float):
        return "number"
    return "str"


def _first_duplicate(values: list[Any]) -> Any:
    seen: set[tuple[str, Any]] = set()
    for v in values:
        tag = (_type(v), v)
        if tag in seen:
            return v
        seen.add(tag)
    return None
