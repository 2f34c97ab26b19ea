"""The audit's classes of hostile input, each one: exit 2 with one line naming the file,
the key and what was expected, no traceback, before any simulation time is spent."""

from __future__ import annotations

import os
import stat
import time
import tomllib
from pathlib import Path

import pytest

from desim.cli import main
from tests.conftest import SCENARIOS
from tests.fuzzing import dumps

TABLE = SCENARIOS / "table-2.1.toml"
FLOOD = SCENARIOS / "flood.toml"
MISSION = SCENARIOS / "ex-4.5.1.toml"
RENDEZVOUS = SCENARIOS / "fig-6.2.toml"


def _run(capsys, *args: str) -> tuple[int, str]:
    t0 = time.perf_counter()
    code = main(list(args))
    err = capsys.readouterr().err
    assert time.perf_counter() - t0 < 20, "refused late"
    return code, err


def _refused(capsys, *args: str, names: tuple[str, ...] = ()) -> str:
    code, err = _run(capsys, *args)
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("desim: ") and "Traceback" not in err, err
    for n in names:
        assert n in err, (n, err)
    return err


def _file(tmp_path: Path, base: Path, edit) -> Path:
    doc = tomllib.loads(base.read_text())
    edit(doc)
    f = tmp_path / base.name
    f.write_text(dumps(doc))
    return f


# -- 1. type confusion before the type check -----------------------------------------

@pytest.mark.parametrize("edit", [
    lambda d: d["scenario"].update(kind=["random_flights"]),
    lambda d: d.setdefault("units", {}).update(length=["m"]),
    lambda d: d.update(units=["m"]),
    lambda d: d["avoidance"].update(method=["rca2d"]),
    lambda d: d["avoidance"].update(method={"a": 1}),
])
def test_a_list_or_table_where_a_string_belongs(tmp_path, capsys, edit):
    _refused(capsys, "validate", str(_file(tmp_path, TABLE, edit)), names=("table-2.1.toml",))


def test_a_list_as_a_set_kind(capsys):
    _refused(capsys, "validate", str(TABLE), "--set", "scenario.kind=[1]",
             names=("scenario.kind",))


# -- 2. validate passes, then run crashes -------------------------------------------

def test_a_member_without_an_id_beside_one_with_id_1(tmp_path, capsys):
    def edit(d):
        d["members"][0].pop("id", None)
        d["members"][1]["id"] = 1
    f = _file(tmp_path, RENDEZVOUS, edit)
    code, err = _run(capsys, "run", str(f), "--quiet", "--out", str(tmp_path / "r"))
    assert code == 0, err  # the member without an id gets one that is free


@pytest.mark.parametrize(("edit", "key"), [
    (lambda d: [u.update(resources=[]) for u in d["uavs"]] and
     [t.update(requires=[]) for t in d["targets"]], "uavs[0].resources"),
    (lambda d: d["targets"][0].update(requires=[1, 1, 1, 1]), "targets[0].requires"),
    (lambda d: d["targets"][0].update(requires=[0, 0, 0]), "targets[0].requires"),
])
def test_resource_vectors_of_one_length(tmp_path, capsys, edit, key):
    _refused(capsys, "validate", str(_file(tmp_path, MISSION, edit)), names=(key,))


def test_speed_range_ends(capsys):
    _refused(capsys, "validate", str(SCENARIOS / "search-prosecute-10x10.toml"), "--set",
             "random.speed_min=30", names=("random.speed_min", "random.speed_max"))


@pytest.mark.parametrize(("sets", "key"), [
    (["uav.speed=1e300"], "uav.speed"),
    (["random_flights.r_outer=1e306", "units.length=nmi"], "random_flights.r_outer"),
])
def test_values_that_overflow(capsys, sets, key):
    args = [x for s in sets for x in ("--set", s)]
    _refused(capsys, "validate", str(TABLE), *args, names=(key,))


def test_positions_that_overflow(tmp_path, capsys):
    f = _file(tmp_path, FLOOD, lambda d: d["uavs"][0].update(pos=[1e308, 1e308]))
    _refused(capsys, "run", str(f), "--out", str(tmp_path / "r"), names=("uavs[0].pos",))


# -- 3. accepted silently ----------------------------------------------------------

def test_a_broadcast_without_uavs(tmp_path, capsys):
    f = _file(tmp_path, FLOOD, lambda d: (d.__setitem__("uavs", []),
                                          d.__setitem__("broadcasts", [])))
    _refused(capsys, "validate", str(f), names=("uavs",))


# -- 4. no bound on work or memory -------------------------------------------------

@pytest.mark.parametrize(("base", "sets", "key"), [
    (TABLE, ["random_flights.count=1000000000"], "random_flights.count"),
    (TABLE, ["scenario.dt=1e-300"], "scenario.dt"),
    (TABLE, ["random_flights.measure=1e12"], "random_flights.measure"),
    (SCENARIOS / "perpendicular-flow.toml", ["scenario.duration=1e12"], "scenario.duration"),
    (FLOOD, ["scenario.duration=1e12"], "scenario.duration"),
    (SCENARIOS / "search-prosecute-global.toml",
     ["coalition.algorithm=pso", "coalition.pso_iterations=1000000000"],
     "coalition.pso_iterations"),
])
def test_plans_over_the_limits_are_refused(tmp_path, capsys, base, sets, key):
    args = [x for s in sets for x in ("--set", s)]
    err = _refused(capsys, "run", str(base), *args, "--out", str(tmp_path / "r"), names=(key,))
    assert "raises it" in err
    assert not (tmp_path / "r").exists()


def test_streams_and_random_uavs_of_a_billion(tmp_path, capsys):
    f = _file(tmp_path, SCENARIOS / "perpendicular-flow.toml",
              lambda d: d["streams"][0].update(count=10**9))
    _refused(capsys, "run", str(f), "--out", str(tmp_path / "r"), names=("streams",))
    _refused(capsys, "run", str(SCENARIOS / "search-prosecute-10x10.toml"), "--set",
             "random.uavs=1000000000", names=("random.uavs",))


@pytest.mark.parametrize("period", ["1e-300", "1e-6", "0.05"])
def test_target_updates_faster_than_a_tick_are_refused(tmp_path, capsys, period):
    """Each target update is a flood, scheduled between ticks, where the work guard does
    not look: a period of 1e-6 s never reached the next tick. A target moves once a
    tick, so a period below scenario.dt (0.1 s here) is refused; the tick itself runs."""
    avoid = SCENARIOS / "search-prosecute-avoid.toml"
    _refused(capsys, "run", str(avoid), "--set", f"network.update_every={period}",
             "--out", str(tmp_path / "r"), names=("network.update_every", "scenario.dt"))
    code, err = _run(capsys, "validate", str(avoid), "--set", "network.update_every=0.1")
    assert code == 0, err


def test_retries_faster_than_a_tick_are_refused(tmp_path, capsys):
    """With no window and no decision time, a leader asks again every ``retry`` s after
    an infeasible request: at 1e-300 s the run never reached its next tick."""
    _refused(capsys, "run", str(MISSION), "--set", "network.window=0", "--set",
             "network.retry=1e-300", "--out", str(tmp_path / "r"),
             names=("network.retry", "scenario.dt"))


def test_a_mission_with_a_huge_duration_runs_and_is_bounded(tmp_path, capsys):
    code, err = _run(capsys, "run", str(MISSION), "--quiet", "--set",
                     "scenario.duration=1e12", "--out", str(tmp_path / "r"))
    assert code == 0, err  # it ends when every target is destroyed
    # its four UAVs need about 7600 UAV-ticks (190.4 s at 0.1 s): stopped on the way
    err = _refused(capsys, "run", str(MISSION), "--set", "scenario.duration=1e12",
                   "--max-work", "5e3", "--out", str(tmp_path / "s"),
                   names=("scenario.duration", "UAV-ticks"))
    assert "at t =" in err
    assert main(["validate", str(MISSION), "--set", "scenario.duration=1e12",
                 "--max-work", "5e3"]) == 0
    out = capsys.readouterr().out
    # the plan says where the watch stops it: 4 UAVs x (1e13 + 1) ticks, the limit 5e3
    assert "stopped at 5e+03 UAV-ticks if it gets there" in out and "allow 4e+13" in out


def test_the_limits_can_be_raised(capsys):
    code, _ = _run(capsys, "validate", str(TABLE), "--set", "random_flights.count=400",
                   "--max-work", "1e12", "--max-memory", "8G")
    assert code == 0
    _refused(capsys, "validate", str(TABLE), "--max-work", "lots", names=("--max-work",))
    _refused(capsys, "validate", str(TABLE), "--max-memory=-3G", names=("--max-memory",))


def _sweep(tmp_path: Path, seeds: str, grid: str = '"random_flights.count" = [4]') -> Path:
    f = tmp_path / "s.toml"
    f.write_text(f'[sweep]\nscenario = "{TABLE}"\nseeds = {seeds}\nmetrics = ["finished"]\n'
                 f"[grid]\n{grid}\n")
    return f


def test_sweeps_of_a_billion_seeds_or_points(tmp_path, capsys):
    _refused(capsys, "sweep", str(_sweep(tmp_path, "1000000000")), "--out", str(tmp_path),
             names=("sweep.seeds", "runs"))
    grid = "\n".join(f'"random_flights.{k}" = [{", ".join(str(1 + i) for i in range(8))}]'
                     for k in ("count", "measure", "spawn_interval", "r_inner"))
    grid += '\n"avoidance.lam" = [' + ", ".join(f"0.{i}" for i in range(1, 10)) + "]"
    grid += '\n"avoidance.r_des" = [' + ", ".join(str(i) for i in range(1, 10)) + "]"
    _refused(capsys, "sweep", str(_sweep(tmp_path, "1", grid)), "--out", str(tmp_path),
             names=("grid", "points"))


# -- 5. paths and files --------------------------------------------------------------

def test_out_naming_a_file_or_an_unwritable_folder(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _refused(capsys, "run", str(FLOOD), "--out", str(blocker), names=(str(blocker),))
    _refused(capsys, "run", str(FLOOD), "--out", str(blocker / "sub"), names=("file",))
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        _refused(capsys, "run", str(FLOOD), "--out", str(ro / "r"))


@pytest.mark.parametrize("name", ["../../x", "/abs/olute", "a\\u0000b", ".hidden", ""])
def test_names_that_leave_runs(capsys, name):
    _refused(capsys, "validate", str(FLOOD), "--set", f'scenario.name="{name}"',
             names=("scenario.name",))


def test_output_files_respect_the_umask(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        code, err = _run(capsys, "run", str(FLOOD), "--quiet", "--out", str(tmp_path / "r"))
    finally:
        os.umask(old)
    assert code == 0, err
    for p in (tmp_path / "r").iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p.name
    assert stat.S_IMODE((tmp_path / "r").stat().st_mode) == 0o755


# -- 8. the scheduler address ------------------------------------------------------

@pytest.mark.parametrize("address", ["foo://bar", "not an address", "tcp://host",
                                     "tcp://:8786", "tcp://h:0", "tcp://h:99999"])
def test_bad_scheduler_addresses(tmp_path, capsys, address):
    _refused(capsys, "sweep", str(_sweep(tmp_path, "2")), "--out", str(tmp_path),
             "--scheduler", address, names=("--scheduler",))


def test_tls_needs_its_certificates(tmp_path, capsys):
    _refused(capsys, "sweep", str(_sweep(tmp_path, "2")), "--out", str(tmp_path),
             "--scheduler", "tls://127.0.0.1:8786", names=("--tls-ca-file",))
    _refused(capsys, "sweep", str(_sweep(tmp_path, "2")), "--out", str(tmp_path),
             "--scheduler", "tls://127.0.0.1:8786", "--tls-ca-file", str(tmp_path / "none"),
             names=("--tls-ca-file",))


@pytest.mark.parametrize("value", ["rca\nsgt", "rca\u0000", "rca\r2d", "ab\u2028cd"])
def test_a_value_with_control_characters_stays_on_one_line(tmp_path, capsys, value):
    f = _file(tmp_path, TABLE, lambda d: d["avoidance"].update(method=value))
    err = _refused(capsys, "validate", str(f), names=("avoidance.method",))
    assert len(err.splitlines()) == 1 and "\u0000" not in err


# -- found by the fuzzer at its large budget (bench/fuzz.py --examples 3000) ----------

@pytest.mark.parametrize(("base", "sets", "key"), [
    (SCENARIOS / "array-flow-all.toml", ["scenario.dt=1e308"], "scenario.dt"),
    (SCENARIOS / "ex-5.5.1.toml", ["network.decide=1e300"], "network.decide"),
    (SCENARIOS / "fig-3.10.toml", ["uav.speed=1"], "uav.speed"),
    (SCENARIOS / "table-3.6.toml", ["uav.speed=100"], "uav.speed"),
    (SCENARIOS / "table-2.8-case3.toml", ["uav.turn_rate_max_deg=1e308"],
     "uav.turn_rate_max_deg"),
])
def test_times_and_speeds_no_run_can_take(tmp_path, capsys, base, sets, key):
    args = [x for s in sets for x in ("--set", s)]
    _refused(capsys, "validate", str(base), *args, names=(key,))
    _refused(capsys, "run", str(base), *args, "--out", str(tmp_path / "r"), names=(key,))


def test_an_id_beyond_64_bits(tmp_path, capsys):
    f = _file(tmp_path, SCENARIOS / "ex-5.5.2.toml",
              lambda d: d["targets"][0].update(id=10**30))
    _refused(capsys, "run", str(f), "--out", str(tmp_path / "r"), names=("targets[0].id",))


def test_a_sweep_of_1e30_seeds(tmp_path, capsys):
    sweep = SCENARIOS / "sweeps" / "fig-5.14.toml"
    f = _file(tmp_path, sweep, lambda d: d["sweep"].update(
        seeds=10**30, scenario=str((sweep.parent / d["sweep"]["scenario"]).resolve())))
    _refused(capsys, "validate", str(f), names=("sweep.seeds", "runs"))
    _refused(capsys, "sweep", str(f), "--workers", "0", "--out", str(tmp_path / "r"),
             names=("sweep.seeds",))
