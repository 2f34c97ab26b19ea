"""Sweep files: expansion into jobs and validation before anything runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from desim.cli import main
from desim.scenarios import ScenarioError
from desim.sweeps.spec import load_sweep, run_folder_name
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
