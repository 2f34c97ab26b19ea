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

    [[grid.linked]]                   # keys that step together (one axis of the product)
    "uav.sensor_range" = [8.0, 10.0, 12.0]
    "avoidance.r_des" = [5.0, 6.0, 7.0]

The keys of one ``[[grid.linked]]`` table take their i-th values together: they
are one axis of the product, as long as each of their lists (equal lengths
required), so the file above has 3 x 2 x 3 points, not 3 x 2 x 3 x 3. There
may be several such tables; a key is in ``[grid]`` or in one of them. Within a
linked key values may repeat, but the tuples of one table must be distinct.
Linked keys are ordinary grid keys everywhere else (store columns, aggregation,
plots); the manifest records the groups (``linked``).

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
    #: Whether the process that made the job runs NumPy without its AVX-512 paths
    #: (:func:`desim.simd.pinned`); a worker that does not then refuses the job, so
    #: that one sweep never mixes runs whose last bits follow different code.
    pinned: bool = False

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
        Override key -> values, in file order (linked keys included).
    units : dict of str to str
        Grid key -> unit label of its values (``""`` when none).
    linked : tuple of tuple of str
        Groups of grid keys that step together (``[[grid.linked]]`` tables), in
        file order; empty without any.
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
    linked: tuple[tuple[str, ...], ...] = ()

    @property
    def keys(self) -> tuple[str, ...]:
        """The grid keys (store columns), in file order."""
        return tuple(self.grid)

    @property
    def axes(self) -> tuple[tuple[str, ...], ...]:
        """The axes of the product: each plain grid key alone, each linked group as one."""
        return _axes(self.grid, self.linked)

    @property
    def n_points(self) -> int:
        """Number of grid points (1 without a grid)."""
        return _n_points(self.grid, self.linked)

    @property
    def n_jobs(self) -> int:
        """Number of (grid point, seed) runs."""
        return self.n_points * len(self.seeds)

    def points(self) -> Iterator[dict[str, Any]]:
        """Every grid point (one ``{key: value}`` dict each; one ``{}`` without a grid),
        generated as needed."""
        yield from _points(self.grid, self.linked)

    def contains(self, values: tuple[Any, ...]) -> bool:
        """Whether ``values`` (one per grid key, in order) is a point of this grid.

        Each plain key's value must be one of its values, and each linked
        group's values one of the group's tuples (not any mix of them).
        """
        if len(values) != len(self.grid):
            return False
        point = dict(zip(self.grid, values, strict=True))
        return all(_on_axis(self.grid, axis, point) for axis in self.axes)

    def jobs(self, runs_dir: str | Path | None = None) -> Iterator[Job]:
        """Every (grid point, seed) job, points outermost, generated as needed.

        Parameters
        ----------
        runs_dir : path-like, optional
            When given, each job writes its run folder under it.
        """
        from desim.simd import pinned

        here = pinned()
        for point in self.points():
            for seed in self.seeds:
                run_dir = None
                if runs_dir is not None:
                    run_dir = str(Path(runs_dir) / run_folder_name(point, seed))
                yield Job(self.name, point, seed, self.document, str(self.scenario_path),
                          str(self.scenario_path), self.metrics, run_dir, here)

    def manifest(self) -> dict[str, Any]:
        """What the results folder records about the sweep (``sweep.json``)."""
        out = {"sweep": self.name, "grid": list(self.keys), "metrics": list(self.metrics),
               "units": self.units, "sweep_file": str(self.path),
               "scenario": str(self.scenario_path)}
        if self.linked:
            out["linked"] = [list(g) for g in self.linked]
        return out


def _axes(grid: dict[str, tuple[Any, ...]],
          linked: tuple[tuple[str, ...], ...]) -> tuple[tuple[str, ...], ...]:
    """Axes of the product in grid order: a linked group sits where its first key is."""
    group = {k: g for g in linked for k in g}
    out: list[tuple[str, ...]] = []
    for k in grid:
        g = group.get(k, (k,))
        if g[0] == k:
            out.append(g)
    return tuple(out)


def _n_points(grid: dict[str, tuple[Any, ...]], linked: tuple[tuple[str, ...], ...]) -> int:
    """Number of grid points: the product of the axes' lengths (1 without a grid)."""
    return math.prod(len(grid[axis[0]]) for axis in _axes(grid, linked))


def _points(grid: dict[str, tuple[Any, ...]],
            linked: tuple[tuple[str, ...], ...]) -> Iterator[dict[str, Any]]:
    """Every point of the grid, the last axis fastest; keys in grid order."""
    axes = _axes(grid, linked)
    steps = [list(zip(*(grid[k] for k in axis), strict=True)) for axis in axes]
    for combo in itertools.product(*steps):
        point = {k: v for axis, vs in zip(axes, combo, strict=True)
                 for k, v in zip(axis, vs, strict=True)}
        yield {k: point[k] for k in grid}


def _on_axis(grid: dict[str, tuple[Any, ...]], axis: tuple[str, ...],
             point: dict[str, Any]) -> bool:
    if len(axis) == 1:
        return point[axis[0]] in grid[axis[0]]
    return tuple(point[k] for k in axis) in zip(*(grid[k] for k in axis), strict=True)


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
    grid, linked = _grid(doc.get("grid", {}), src)
    metrics = _metrics(head.get("metrics", ScenarioError._MISSING), src, grid)
    n_points = _n_points(grid, linked)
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
    units = _check_points(document, scenario_path, grid, linked, seeds, src, limits)
    return Sweep(p, src, name, scenario_path, document, seeds, metrics, grid, units, linked)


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


#: The ``[grid]`` key holding the tables of linked keys (``[[grid.linked]]``).
LINKED = "linked"


def _flatten(table: dict[str, Any]) -> dict[str, Any]:
    """``{"network": {"hmax": [...]}}`` (unquoted dotted keys) -> ``{"network.hmax": [...]}``."""
    flat: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, dict):  # unquoted dotted keys: [grid] network.hmax = [...]
            for k2, v2 in v.items():
                flat[f"{k}.{k2}"] = v2
        else:
            flat[k] = v
    return flat


def _grid(table: Any, src: str) -> tuple[dict[str, tuple[Any, ...]], tuple[tuple[str, ...], ...]]:
    """The grid (every key, linked ones included, in file order) and the linked groups."""
    if not isinstance(table, dict):
        raise ScenarioError(src, "grid", "a [grid] table of \"section.key\" = [values]", table)
    out: dict[str, tuple[Any, ...]] = {}
    groups: list[tuple[str, ...]] = []
    where: dict[str, str] = {}
    for k, v in table.items():
        if k != LINKED:
            for k2, v2 in _flatten({k: v}).items():
                _add(out, where, k2, v2, f"grid.{k2}", src)
            continue
        expect = ("[[grid.linked]] tables of \"section.key\" = [values], the keys of each "
                  "stepping together")
        if isinstance(v, dict):
            raise ScenarioError(src, "grid.linked", expect + " (an array of tables: write "
                                "[[grid.linked]], not [grid.linked])", v)
        if not isinstance(v, list) or not v or not all(isinstance(g, dict) for g in v):
            raise ScenarioError(src, "grid.linked", expect, v)
        for g in v:
            flat = _flatten(g)
            if not flat:
                raise ScenarioError(src, "grid.linked", "[[grid.linked]] tables of at least "
                                    "one \"section.key\" = [values]", g)
            for k2, v2 in flat.items():
                _add(out, where, k2, v2, f"grid.linked.{k2}", src, linked=True)
            keys = tuple(flat)
            n = len(out[keys[0]])
            for k2 in keys[1:]:
                if len(out[k2]) != n:
                    raise ScenarioError(src, f"grid.linked.{k2}", f"a list of {n} values, as "
                                        f"many as {keys[0]} (the keys of one [[grid.linked]] "
                                        "table step together)", list(out[k2]))
            tuples = [tuple((_type(x), x) for x in xs)
                      for xs in zip(*(out[k2] for k2 in keys), strict=True)]
            for i, t in enumerate(tuples):
                if t in tuples[:i]:
                    shown = ", ".join(f"{k2} = {out[k2][i]!r}" for k2 in keys)
                    raise ScenarioError(src, f"grid.linked.{keys[0]}", "distinct points of "
                                        f"the linked keys ({shown} appears twice)",
                                        list(out[keys[0]]))
            groups.append(keys)
    return out, tuple(groups)


def _add(out: dict[str, tuple[Any, ...]], where: dict[str, str], k: str, values: Any,
         here: str, src: str, *, linked: bool = False) -> None:
    """Check one grid key's list of values and add it to ``out``."""
    sec, _, name = k.partition(".")
    if not sec or not name or "." in name:
        raise ScenarioError(src, here, 'a key of the form "section.key"', values)
    if k == "scenario.seed":
        raise ScenarioError(src, here, "seeds given by sweep.seeds, not in [grid]", values)
    if k in where:
        raise ScenarioError(src, here, "a key either in [grid] or in one [[grid.linked]] "
                            f"table, once (it is also {where[k]})", values)
    expect = "a non-empty list of values of one type (numbers, strings or booleans)"
    if not isinstance(values, list) or not values:
        raise ScenarioError(src, here, expect, values)
    if not all(_scalar(x) for x in values) or len({_type(x) for x in values}) > 1:
        raise ScenarioError(src, here, expect, values)
    if not linked:  # a linked key may repeat a value; its table's tuples must be distinct
        dup = _first_duplicate(values)
        if dup is not None:
            raise ScenarioError(src, here, f"distinct values ({dup!r} appears twice)", values)
    where[k] = here
    out[k] = tuple(values)


def _scenario(path: Path, given: str, src: str) -> dict[str, Any]:
    import desim.scenarios

    try:
        desim.scenarios.load(path)
    except ScenarioError as exc:
        raise ScenarioError(src, "sweep.scenario", f"a valid scenario file ({exc})",
                            given) from None
    return tomllib.loads(path.read_text("utf-8"))


def _check_points(document: dict[str, Any], path: Path, grid: dict[str, tuple[Any, ...]],
                  linked: tuple[tuple[str, ...], ...], seeds: range | tuple[int, ...], src: str,
                  limits: Limits | None = None) -> dict[str, str]:
    """Load every grid point (with the first seed, and the first point with every
    seed's extremes) so a bad value stops the sweep before any run, check each run's
    and the sweep's plan against ``limits``; return the units."""
    from desim.scenarios import budget
    from desim.scenarios.loader import load_document

    limits = limits or budget.Limits()
    in_group = {k for g in linked for k in g}
    here = {k: f"grid.linked.{k}" if k in in_group else f"grid.{k}" for k in grid}
    points = _points(grid, linked)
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
            raise PlanError(src, here[exc.key] if exc.key in point else exc.key,
                            exc.expected, point.get(exc.key, exc.value)) from None
        except ScenarioError as exc:
            if exc.key in point:
                raise ScenarioError(src, here[exc.key], exc.expected,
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
