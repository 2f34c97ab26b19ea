"""Plugins: laws, vehicle models and behaviours named by reference or by entry point.

The registries are the single source of truth: what each built-in declares
matches its constructor, a scenario may set exactly the declared parameters,
and a class named ``"module:Class"`` in a file is the one that flies.
"""

from __future__ import annotations

import inspect
import os
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest

import desim
from desim.agents.avoidance import METHODS, declared
from desim.agents.behaviours import BEHAVIOURS
from desim.agents.vehicles import MODELS
from desim.errors import ScenarioError
from desim.params import REQUIRED, si_name
from desim.world import CannotTurnWarning
from tests.conftest import SCENARIOS

ROOT = Path(__file__).resolve().parent.parent
PLUGIN = ROOT / "examples" / "plugin"
TABLE = SCENARIOS / "table-2.1.toml"
SHORT = {"random_flights.measure": 200.0, "random_flights.count": 10}

LAW_MODULE = textwrap.dedent('''
    from desim.agents.avoidance import AvoidanceResult, Law, RCA2D
    from desim.params import Param

    class Idle(Law):
        """Never avoids; counts its decisions."""
        name = "idle"
        calls = 0
        def decide(self, own, sensed, dt):
            type(self).calls += 1
            return AvoidanceResult.idle(own.speed.size)

    class Wide(RCA2D):
        """RCA-2D under another name, declaring only r_des."""
        name = "wide"
        params = {"r_des": RCA2D.params["r_des"]}

    class NoDecide:
        params = {}
''')


@pytest.fixture
def law_module(tmp_path, monkeypatch) -> str:
    """A module of laws on sys.path (a fresh name per test)."""
    name = f"laws_{abs(hash(tmp_path)) % 10**8}"
    (tmp_path / f"{name}.py").write_text(LAW_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    return name


def _doc(**avoidance) -> dict:
    doc = tomllib.loads(TABLE.read_text())
    doc["avoidance"] = avoidance
    doc["random_flights"].update(measure=200.0, count=10)
    return doc


# -- what the built-ins declare ------------------------------------------------------

@pytest.mark.parametrize("name", sorted(METHODS.builtin()))
def test_a_laws_declared_parameters_are_its_constructors(name):
    law = METHODS[name]
    props = declared(law)
    sig = inspect.signature(law)
    ctor = {n for n, p in sig.parameters.items() if p.kind is p.KEYWORD_ONLY
            or p.kind is p.POSITIONAL_OR_KEYWORD}
    assert not any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    assert {si_name(k) for k in props["params"]} <= ctor
    required = {n for n in ctor if sig.parameters[n].default is inspect.Parameter.empty}
    assert required <= {si_name(k) for k, f in props["params"].items() if f.default is REQUIRED}
    assert isinstance(props["three_d"], bool) and isinstance(props["experiment"], bool)
    for f in props["params"].values():
        assert f.doc


def test_the_experiments_are_marked_in_the_registry():
    experiments = {n for n in METHODS.builtin() if declared(METHODS[n])["experiment"]}
    assert experiments == {"rca3d_o_split", "rca3d_o_miss", "rca3d_i_miss"}


@pytest.mark.parametrize("name", sorted(MODELS.builtin()))
def test_a_vehicle_model_declares_whether_it_is_planar(name):
    model = MODELS[name]()
    assert model.planar == name.endswith("2d") and model.name == name


def test_the_schema_offers_what_the_registry_holds():
    with pytest.raises(ScenarioError) as ei:
        desim.load(_doc(method="rca9"))
    for name in METHODS.builtin():
        assert f'"{name}"' in str(ei.value)
    assert "package.module:Name" in str(ei.value)


# -- a law by reference --------------------------------------------------------------

def test_a_law_named_by_reference_is_the_law_that_flies(law_module):
    cls = __import__(law_module).Idle
    run = desim.load(_doc(method=f"{law_module}:Idle")).run()
    assert cls.calls > 0
    assert run.summary["conflicts"] == 0
    none = desim.load(TABLE, {**SHORT, "avoidance.method": "none"}).run()
    assert run.summary["near_misses"] == none.summary["near_misses"]
    assert run.trace_table.equals(none.trace_table)  # no avoidance is no avoidance


def test_a_subclass_by_reference_flies_as_its_base(law_module):
    wide = desim.load(_doc(method=f"{law_module}:Wide", r_des=6.0)).run()
    rca2d = desim.load(TABLE, SHORT).run()  # the file's r_des = 6, lam = 0.5
    assert wide.trace_table.equals(rca2d.trace_table)


def test_parameters_a_plugin_does_not_declare_are_refused(law_module):
    with pytest.raises(ScenarioError, match=r"avoidance\.lam = 0\.5: expected one of the "
                                            r"keys method, r_des"):
        desim.load(_doc(method=f"{law_module}:Wide", r_des=6.0, lam=0.5))
    with pytest.raises(ScenarioError, match=r"avoidance\.r_des: missing"):
        desim.load(_doc(method=f"{law_module}:Wide"))


def test_a_built_in_law_still_takes_the_shared_keys():
    """One file can sweep the built-in methods: r_des and lam are fine with "none"."""
    sc = desim.load(TABLE, {"avoidance.method": "none"})
    assert sc.si["avoidance"]["r_des"] > 0


@pytest.mark.parametrize(("method", "why"), [
    ("no_such_module_xyz:Law", r"cannot import no_such_module_xyz \(ModuleNotFoundError"),
    ("{mod}:Missing", "has no Missing"),
    ("{mod}:NoDecide", "no decide"),
])
def test_a_bad_reference_is_one_clear_error(law_module, method, why):
    method = method.format(mod=law_module)
    with pytest.raises(ScenarioError, match=rf"avoidance\.method = \"{method}\": expected an "
                                            rf"importable avoidance law .*{why}"):
        desim.load(_doc(method=method, r_des=6.0))


def test_from_the_command_line_on_pythonpath(tmp_path):
    (tmp_path / "cli_laws.py").write_text(LAW_MODULE)
    doc = TABLE.read_text().replace('method = "rca2d"', 'method = "cli_laws:Wide"')
    good = tmp_path / "good.toml"
    good.write_text(doc.replace("lam = 0.5", ""))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    cmd = [sys.executable, "-m", "desim", "run", "--quiet", "--set", "random_flights.measure=100",
           "--out", str(tmp_path / "run")]
    ok = subprocess.run([*cmd, str(good)], env=env, capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text(doc)
    out = subprocess.run([*cmd, str(bad)], env=env, capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "avoidance.lam" in out.stderr
    assert "Traceback" not in out.stderr


# -- properties the kinds read --------------------------------------------------------

@pytest.mark.parametrize(("method", "why"), [("sgt", "needs no destinations"),
                                             ("rca3d_o", "a planar law")])
def test_a_mission_refuses_a_law_it_cannot_fly(method, why):
    with pytest.raises(ScenarioError, match=rf"avoidance\.method = \"{method}\".*{why}"):
        desim.load(SCENARIOS / "search-prosecute-avoid.toml", {"avoidance.method": method})


def test_a_3d_law_needs_a_3d_model():
    with pytest.raises(ScenarioError, match=r"uav\.model.*for a 3-D law"):
        desim.load(TABLE, {"avoidance.method": "rca3d_o", "uav.model": "kinematic2d"})


def test_a_vehicle_model_by_reference(tmp_path, monkeypatch):
    (tmp_path / "my_models.py").write_text(textwrap.dedent('''
        from desim.agents.vehicles import Kinematic2D
        class Slow(Kinematic2D):
            name = "slow"
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    run = desim.load(TABLE, {**SHORT, "uav.model": "my_models:Slow"}).run()
    assert run.summary["vehicle_model"] == "slow"
    base = desim.load(TABLE, SHORT).run()
    assert run.trace_table.equals(base.trace_table)
    with pytest.raises(ScenarioError, match=r"uav\.model = \"my_models:Nope\""):
        desim.load(TABLE, {"uav.model": "my_models:Nope"})


# -- behaviours -----------------------------------------------------------------------

def _orbit_flood(use: str, **over) -> dict:
    doc = tomllib.loads((PLUGIN / "orbit-flood.toml").read_text())
    doc["behaviours"][0]["use"] = use
    doc["behaviours"][0].update(over)
    return doc


def test_a_behaviour_by_reference_steers_the_uavs(monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGIN / "src"))
    run = desim.load(_orbit_flood("desim_example.behaviours:Orbit")).run()
    st = run.states
    r = np.hypot(st.x, st.y)
    assert np.abs(r - 500.0).max() < 25.0  # on the circle, all the way round
    assert np.ptp(np.arctan2(st.y[st.uav == 1], st.x[st.uav == 1])) > 3.0
    assert (run.trace.kind == "recv").any()


def test_a_behaviours_undeclared_key_is_refused(monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGIN / "src"))
    with pytest.raises(ScenarioError, match=r"behaviours\[0\]\.speed = 3: expected one of the "
                                            r"keys gain, radius, use, x, y"):
        desim.load(_orbit_flood("desim_example.behaviours:Orbit", speed=3))


def test_a_uav_that_cannot_turn_is_reported(monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGIN / "src"))
    doc = _orbit_flood("desim_example.behaviours:Orbit")
    doc["uavs"][2]["turn_rate_max_deg"] = 0.0
    with pytest.warns(CannotTurnWarning, match="UAV 3 cannot turn"):
        desim.load(doc).run()


def test_no_behaviour_is_built_in():
    assert BEHAVIOURS.builtin() == {}
    with pytest.raises(ScenarioError, match="none is installed"):
        desim.load(_orbit_flood("orbit_not_installed"))


# -- the example package, installed: entry points ------------------------------------

def test_the_example_plugin_installs_and_runs_by_name(tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--no-build-isolation", "--target", str(target), str(PLUGIN)],
                   check=True, capture_output=True, cwd=tmp_path)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(target), str(ROOT)])}
    base = [sys.executable, "-m", "desim", "run", "--quiet"]
    orbit = subprocess.run([*base, str(PLUGIN / "orbit-flood.toml"), "--out",
                            str(tmp_path / "orbit")], env=env, capture_output=True, text=True)
    assert orbit.returncode == 0, orbit.stderr
    veer = subprocess.run([*base, str(PLUGIN / "veer.toml"), "--set", "random_flights.measure=300",
                           "--out", str(tmp_path / "veer")], env=env, capture_output=True,
                          text=True)
    assert veer.returncode == 0, veer.stderr
    run = desim.Run.read(tmp_path / "veer")
    assert run.summary["parameters"]["avoidance"] == {"method": "veer", "r_des": 6.0,
                                                      "horizon": 120.0}
    assert run.summary["conflicts"] > 0  # the law that flew avoided


def test_a_scenario_kind_by_reference(tmp_path, monkeypatch):
    (tmp_path / "my_kinds.py").write_text(textwrap.dedent('''
        from dataclasses import replace
        from desim.scenarios.kinds import KINDS
        KIND = replace(KINDS["broadcast"], name="my_broadcast", doc="a flood, by another name")
        NOT_A_KIND = 3
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    doc = tomllib.loads((SCENARIOS / "flood.toml").read_text())
    doc["scenario"]["kind"] = "my_kinds:KIND"
    run = desim.load(doc).run()
    assert run.summary["kind"] == "my_broadcast"
    assert (run.trace.kind == "recv").any()
    doc["scenario"]["kind"] = "my_kinds:NOT_A_KIND"
    expected = (r"scenario\.kind = \"my_kinds:NOT_A_KIND\": expected "
                r"an importable scenario kind .*desim\.scenarios\.Kind")
    with pytest.raises(ScenarioError, match=expected):
        desim.load(doc)
