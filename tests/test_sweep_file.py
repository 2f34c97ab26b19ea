"""Sweep files: expansion into jobs and validation before anything runs."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.cli import main
from desim.scenarios import ScenarioError
from desim.sweeps.spec import Sweep, _grid, _points, load_sweep, run_folder_name
from tests.conftest import SCENARIOS
from tests.sweep_files import SHORT, write_sweep


def test_grid_is_a_cartesian_product_with_seeds(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, seeds=3))
    assert sw.name == "short" and tuple(sw.seeds) == (1, 2, 3)
    assert list(sw.points()) == [
        {"random_flights.count": 4, "avoidance.method": "none"},
        {"random_flights.count": 4, "avoidance.method": "rca2d"},
        {"random_flights.count": 6, "avoidance.method": "none"},
        {"random_flights.count": 6, "avoidance.method": "rca2d"},
    ]
    jobs = list(sw.jobs())
    assert len(jobs) == 12
    assert len({j.key for j in jobs}) == 12
    assert jobs[0].key == (4, "none", 1)


def test_seed_list_name_default_and_units(tmp_path):
    path = tmp_path / "my-study.toml"
    path.write_text(f'[sweep]\nscenario = "{SHORT}"\nseeds = [7, 3]\nmetrics = ["near_misses"]\n'
                    '[grid]\nrandom_flights.measure = [30, 60.5]\nuav.sensor_range = [5.0]\n')
    sw = load_sweep(path)
    assert sw.name == "my-study" and sw.seeds == (7, 3)
    assert sw.keys == ("random_flights.measure", "uav.sensor_range")  # dotted keys work too
    assert sw.units == {"random_flights.measure": "s", "uav.sensor_range": "mi"}


def test_no_grid_is_one_point(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, grid={}))
    assert list(sw.points()) == [{}] and sw.n_jobs == len(list(sw.jobs())) == 2


def test_scenario_path_is_relative_to_the_sweep_file(tmp_path):
    sub = tmp_path / "sweeps"
    sub.mkdir()
    (tmp_path / "s.toml").write_text(SHORT.read_text())
    sw = load_sweep(write_sweep(sub, scenario="../s.toml"))
    assert sw.scenario_path.resolve() == (tmp_path / "s.toml").resolve()


def test_run_folder_names():
    assert run_folder_name({"avoidance.method": "none", "x.y": 2}, 3) == \
        "avoidance.method=none,x.y=2,seed=3"


def test_the_example_sweep_file_validates():
    path = SCENARIOS / "sweeps" / "table-2.1-sweep.toml"
    sw = load_sweep(path)
    assert sw.keys == ("random_flights.count", "avoidance.method")
    assert sw.n_jobs == len(list(sw.jobs())) == 3 * 2 * 20


def _error(path: Path) -> str:
    with pytest.raises(ScenarioError) as ei:
        load_sweep(path)
    msg = str(ei.value)
    assert msg.startswith(str(path)), msg
    return msg


@pytest.mark.parametrize(("kwargs", "expected"), [
    ({"extra": "workers = 2"}, "sweep.workers = 2: expected one of the keys"),
    ({"seeds": "many"}, 'sweep.seeds = "many": expected a positive integer N'),
    ({"seeds": 0}, "sweep.seeds = 0: expected a positive integer N"),
    ({"seeds": [1, 2, 2]}, "sweep.seeds = [1, 2, 2]: expected distinct seeds (2 appears twice)"),
    ({"seeds": []}, "sweep.seeds = []: expected"),
    ({"seeds": [1, -1]}, "sweep.seeds = [1, -1]: expected"),
    ({"metrics": []}, "sweep.metrics"),
    ({"metrics": ["seed"]}, "sweep.metrics = ['seed']: expected metrics other than"),
    ({"metrics": ["a", "a"]}, "distinct metrics"),
    ({"grid": {"random_flights.count": []}}, "grid.random_flights.count = []: expected a "
                                             "non-empty list"),
    ({"grid": {"random_flights.count": [1, 1]}}, "distinct values (1 appears twice)"),
    ({"grid": {"random_flights.count": [1, "two"]}}, "values of one type"),
    ({"grid": {"random_flights.count": 4}}, "grid.random_flights.count = 4: expected a non-empty"),
    ({"grid": {"count": [4]}}, 'grid.count = [4]: expected a key of the form "section.key"'),
    ({"grid": {"scenario.seed": [1, 2]}}, "grid.scenario.seed = [1, 2]: expected seeds given by "
                                          "sweep.seeds"),
    ({"grid": {"uav.sped": [1.0]}}, "grid.uav.sped = 1.0: expected a key of this scenario kind"),
    ({"grid": {"random_flights.count": [4, -3]}},
     "grid.random_flights.count = -3: expected"),
    ({"grid": {"avoidance.method": ["none", "rca9"]}},
     'grid.avoidance.method = "rca9": expected one of "none"'),
    ({"grid": {"random_flights.r_inner": [10.0, 30.0]}},
     "grid.random_flights.r_inner = 30.0: expected less than random_flights.r_outer"),
    ({"grid": {"random_flights.r_outer": [30.0, 10.0]}},
     "short.toml: expected [grid] points that make valid scenarios; at "
     "random_flights.r_outer = 10.0: "),
    ({"scenario": "nope.toml"}, 'sweep.scenario = "nope.toml": expected a valid scenario file'),
])
def test_bad_sweep_files_are_refused(tmp_path, kwargs, expected):
    msg = _error(write_sweep(tmp_path, **kwargs))
    assert expected in msg


def test_unknown_section_and_bad_toml(tmp_path):
    path = write_sweep(tmp_path, extra="[grdi]\nx = 1")
    assert "grdi" in _error(path)
    path.write_text("[sweep\n")
    assert "valid TOML" in _error(path)
    assert "readable file" in _error(tmp_path / "missing.toml")


def test_sweep_command_exits_2_with_one_line(tmp_path, capsys):
    path = write_sweep(tmp_path, grid={"random_flights.count": [4, 0]})
    assert main(["sweep", str(path), "--out", str(tmp_path / "res")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "short.toml: grid.random_flights.count = 0: expected" in err[0]
    assert not (tmp_path / "res").exists()  # nothing ran, nothing written


@pytest.mark.parametrize("path", sorted((SCENARIOS / "sweeps").glob("*.toml")),
                         ids=lambda p: p.name)
def test_every_shipped_sweep_file_validates(path):
    sweep = load_sweep(path)
    assert len(list(sweep.jobs())) > 0


# --- linked keys ([[grid.linked]]) -------------------------------------------------------

LINKED = {"random_flights.count": [4, 6], "random_flights.measure": [30.0, 60.0]}


def test_linked_keys_step_together_and_cross_the_others(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, grid={"avoidance.method": ["none", "rca2d"]},
                                linked=[LINKED]))
    assert sw.keys == ("avoidance.method", "random_flights.count", "random_flights.measure")
    assert sw.linked == (("random_flights.count", "random_flights.measure"),)
    assert sw.axes == (("avoidance.method",), sw.linked[0])
    assert sw.n_points == 4 and sw.n_jobs == len(list(sw.jobs())) == 8
    assert list(sw.points()) == [
        {"avoidance.method": "none", "random_flights.count": 4, "random_flights.measure": 30.0},
        {"avoidance.method": "none", "random_flights.count": 6, "random_flights.measure": 60.0},
        {"avoidance.method": "rca2d", "random_flights.count": 4, "random_flights.measure": 30.0},
        {"avoidance.method": "rca2d", "random_flights.count": 6, "random_flights.measure": 60.0},
    ]
    assert sw.contains(("none", 6, 60.0)) and not sw.contains(("none", 6, 30.0))
    assert not sw.contains(("none", 6))
    assert sw.units["random_flights.measure"] == "s"
    assert sw.manifest()["linked"] == [["random_flights.count", "random_flights.measure"]]
    assert "linked" not in load_sweep(write_sweep(tmp_path, name="plain")).manifest()


def test_linked_tables_with_dotted_keys_inline_and_several_groups(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(f'[sweep]\nscenario = "{SHORT}"\nseeds = 1\nmetrics = ["near_misses"]\n'
                    '[grid]\navoidance.method = ["none", "rca2d"]\n'
                    '[[grid.linked]]\nrandom_flights.count = [4, 6, 5]\n'
                    'random_flights.measure = [30, 30, 60]\n'  # a linked key may repeat
                    '[[grid.linked]]\nuav.sensor_range = [5.0, 8.0]\n'
                    'avoidance.r_des = [4.0, 6.0]\n')
    sw = load_sweep(path)
    assert sw.linked == (("random_flights.count", "random_flights.measure"),
                         ("uav.sensor_range", "avoidance.r_des"))
    assert sw.n_points == 2 * 3 * 2 == len(list(sw.points()))
    pairs = {(p["uav.sensor_range"], p["avoidance.r_des"]) for p in sw.points()}
    assert pairs == {(5.0, 4.0), (8.0, 6.0)}


def _text(tmp_path, grid: str) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(f'[sweep]\nscenario = "{SHORT}"\nseeds = 1\nmetrics = ["near_misses"]\n'
                    + grid)
    return path


@pytest.mark.parametrize(("grid", "expected"), [
    ('[[grid.linked]]\n"random_flights.count" = [4, 6]\n"random_flights.measure" = [30.0]\n',
     "grid.linked.random_flights.measure = [30.0]: expected a list of 2 values, as many as "
     "random_flights.count (the keys of one [[grid.linked]] table step together)"),
    ('[grid]\n"random_flights.count" = [4]\n[[grid.linked]]\n"random_flights.count" = [4, 6]\n'
     '"random_flights.measure" = [30.0, 60.0]\n',
     "grid.linked.random_flights.count = [4, 6]: expected a key either in [grid] or in one "
     "[[grid.linked]] table, once (it is also grid.random_flights.count)"),
    ('[[grid.linked]]\n"random_flights.count" = [4, 6]\n"random_flights.measure" = [30, 60]\n'
     '[[grid.linked]]\n"random_flights.count" = [5, 7]\n"uav.sensor_range" = [5.0, 8.0]\n',
     "grid.linked.random_flights.count = [5, 7]: expected a key either in [grid] or in one "
     "[[grid.linked]] table, once (it is also grid.linked.random_flights.count)"),
    ('[[grid.linked]]\n"random_flights.count" = [4, 6]\n"uav.sped" = [1.0, 2.0]\n',
     "grid.linked.uav.sped = 1.0: expected a key of this scenario kind"),
    ('[[grid.linked]]\n"random_flights.count" = [4, -3]\n"uav.sensor_range" = [5.0, 8.0]\n',
     "grid.linked.random_flights.count = -3: expected"),
    ('[[grid.linked]]\n"count" = [4, 6]\n', 'grid.linked.count = [4, 6]: expected a key of the '
                                           'form "section.key"'),
    ('[[grid.linked]]\n"random_flights.count" = [4, 4]\n"uav.sensor_range" = [5.0, 5.0]\n',
     "grid.linked.random_flights.count = [4, 4]: expected distinct points of the linked keys "
     "(random_flights.count = 4, uav.sensor_range = 5.0 appears twice)"),
    ('[[grid.linked]]\n"random_flights.count" = []\n"uav.sensor_range" = []\n',
     "grid.linked.random_flights.count = []: expected a non-empty list"),
    ('[[grid.linked]]\n"random_flights.count" = [4, "six"]\n',
     "values of one type"),
    ('[grid.linked]\n"random_flights.count" = [4, 6]\n',
     "grid.linked = a table: expected [[grid.linked]] tables of \"section.key\" = [values], "
     "the keys of each stepping together (an array of tables: write [[grid.linked]], not "
     "[grid.linked])"),
    ('[grid]\nlinked = [1, 2]\n', "grid.linked = [1, 2]: expected [[grid.linked]] tables"),
    ('[[grid.linked]]\n', "grid.linked = a table: expected [[grid.linked]] tables of at least one"),
])
def test_bad_linked_keys_are_refused(tmp_path, grid, expected):
    msg = _error(_text(tmp_path, grid))
    assert expected in msg, msg


def test_unequal_linked_lengths_exit_2_with_one_line(tmp_path, capsys):
    path = _text(tmp_path, '[[grid.linked]]\n"random_flights.count" = [4, 6, 8]\n'
                           '"uav.sensor_range" = [5.0, 8.0]\n')
    for cmd in ("sweep", "validate"):
        assert main([cmd, str(path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "Traceback" not in err[0]
        assert err[0].startswith(f"desim: {path}: grid.linked.uav.sensor_range = [5.0, 8.0]: "
                                 "expected a list of 3 values"), err[0]


def test_validate_prints_the_linked_keys_together(tmp_path, capsys):
    path = write_sweep(tmp_path, grid={"avoidance.method": ["none", "rca2d"]}, linked=[LINKED])
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "4 grid points x 2 seeds = 8 runs" in out[0]
    assert out[1:5] == ["  avoidance.method = none, rca2d",
                        "  linked, 2 values stepping together:",
                        "    random_flights.count = 4, 6",
                        "    random_flights.measure [s] = 30, 60"]


def test_the_csma_sweep_links_bitrate_and_slot_to_the_hop_delay():
    sw = load_sweep(SCENARIOS / "sweeps" / "fig-5.17-csma.toml")
    assert sw.linked == (("network.hop_delay", "network.bitrate", "network.slot"),)
    assert sw.n_points == 15 and sw.n_jobs == 1500
    for hop, bitrate, slot in zip(*(sw.grid[k] for k in sw.linked[0]), strict=True):
        assert slot == pytest.approx(20.0 / bitrate, rel=1e-4)  # 20 us at 1 Mbit/s
        assert 8 * 90 / hop < bitrate < 8 * 90 / hop * 64  # the bench's bracket


# --- linked keys, properties --------------------------------------------------------------

_names = st.sampled_from([f"s.k{i}" for i in range(8)])


@st.composite
def _grids(draw):
    """A grid table: plain keys and linked tables over distinct keys, distinct values."""
    keys = draw(st.lists(_names, unique=True, min_size=0, max_size=6))
    table: dict = {}
    groups = []
    i = 0
    while i < len(keys):
        size = draw(st.integers(1, min(3, len(keys) - i)))
        n = draw(st.integers(1, 4))
        vals = {k: list(range(j * 10, j * 10 + n)) for j, k in enumerate(keys[i:i + size])}
        if size > 1 and draw(st.booleans()):
            groups.append(vals)
        else:
            table.update({k: v[:draw(st.integers(1, n))] for k, v in vals.items()})
        i += size
    if groups:
        table["linked"] = groups
    return table


@settings(max_examples=200, deadline=None)
@given(_grids())
def test_points_are_the_product_of_the_axes(table):
    grid, linked = _grid(table, "f.toml")
    sw = Sweep(Path("f.toml"), "f.toml", "f", Path("s.toml"), {}, range(1, 3), ("m",),
               grid, dict.fromkeys(grid, ""), linked)
    points = list(sw.points())
    plain = [v for k, v in table.items() if k != "linked"]
    assert len(points) == sw.n_points == math.prod(len(v) for v in plain) * math.prod(
        len(next(iter(g.values()))) for g in table.get("linked", []))
    assert len({tuple(p.values()) for p in points}) == len(points)  # no point twice
    for p in points:
        assert list(p) == list(grid)
        assert sw.contains(tuple(p.values()))
        for g in linked:  # a linked group's values are one of its columns' rows
            i = grid[g[0]].index(p[g[0]])
            assert all(p[k] == grid[k][i] for k in g)
    for g in linked:  # mixing two rows of a group is not a point
        if len(grid[g[0]]) > 1 and points:
            mixed = {**points[0], g[0]: grid[g[0]][1 if points[0][g[0]] == grid[g[0]][0] else 0]}
            assert not sw.contains(tuple(mixed.values()))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.integers(1, 5), min_size=2, max_size=4))
def test_linked_lists_of_unequal_lengths_are_refused(lengths):
    table = {"linked": [{f"s.k{j}": list(range(n)) for j, n in enumerate(lengths)}]}
    if len(set(lengths)) == 1:
        assert len(list(_points(*_grid(table, "f.toml")))) == lengths[0]
        return
    with pytest.raises(ScenarioError) as ei:
        _grid(table, "f.toml")
    bad = next(j for j, n in enumerate(lengths) if n != lengths[0])
    assert str(ei.value).startswith(f"f.toml: grid.linked.s.k{bad} = ")
    assert f"expected a list of {lengths[0]} values" in str(ei.value)
