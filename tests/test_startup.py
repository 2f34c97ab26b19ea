"""Start-up loads only what a run needs (no timings: which modules a process imports).

A broadcast study imports neither pandas, SciPy's optimiser or KD-tree, NetworkX
nor Numba; loading a scenario imports the module of its kind only; the
flying wing is imported when a scenario flies it. And ``desim compile``
(:func:`desim.scenarios.warmup.warm_up`) leaves no kernel signature for the
bundled scenarios to compile.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
FLOOD = ROOT / "scenarios" / "files" / "flood.toml"

#: Heavy modules a broadcast run must not import.
HEAVY = ("pandas", "scipy.optimize", "scipy.spatial", "networkx", "numba", "matplotlib",
         "dask", "rich")

KIND_MODULES = [f"desim.scenarios.{k}" for k in
                ("broadcast", "random_flights", "rendezvous", "search_prosecute", "streams")]


def _imported(code: str, names: list[str] | tuple[str, ...], cwd: Path) -> dict[str, bool]:
    """Run ``code`` in a fresh interpreter; which of ``names`` it left in ``sys.modules``."""
    probe = (f"{code}\nimport json, sys\n"
             f"print(json.dumps({{n: n in sys.modules for n in {list(names)!r}}}))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=cwd, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


def test_a_broadcast_run_imports_no_heavy_module(tmp_path):
    out = str(tmp_path / "run")
    code = (f"from desim.cli import main\n"
            f"assert main(['run', {str(FLOOD)!r}, '--quiet', '--out', {out!r}]) == 0")
    found = _imported(code, HEAVY, ROOT)
    assert not any(found.values()), found
    assert (tmp_path / "run" / "trace.parquet").is_file()


def test_the_api_run_of_a_broadcast_imports_pandas_only_for_its_frames(tmp_path):
    code = (f"import desim\nrun = desim.load({str(FLOOD)!r}).run(out={str(tmp_path / 'r')!r})\n"
            "assert run.summary['mean_reach'] == 3\n")
    assert not any(_imported(code, HEAVY, ROOT).values())
    code += "assert len(run.trace)\n"  # the DataFrame view imports pandas, on demand
    assert _imported(code, ("pandas",), ROOT) == {"pandas": True}


def test_a_small_mission_imports_no_scipy_optimiser_or_kd_tree(tmp_path):
    """The 10 x 10 mission (PTCFA, ten targets) needs neither the MILP of OCFA nor a
    KD-tree for its sightings; a path-loss flood's reach check needs no KD-tree."""
    names = ("scipy.optimize", "scipy.spatial", "pandas", "networkx")
    for name in ("search-prosecute-10x10.toml", "flood-csma.toml"):
        path = ROOT / "scenarios" / "files" / name
        out = str(tmp_path / name)
        code = (f"from desim.cli import main\n"
                f"assert main(['run', {str(path)!r}, '--quiet', '--out', {out!r}]) == 0")
        assert not any(_imported(code, names, ROOT).values()), name


def test_loading_a_scenario_imports_its_kind_only():
    code = f"import desim.scenarios\ndesim.scenarios.load({str(FLOOD)!r})"
    found = _imported(code, KIND_MODULES, ROOT)
    assert found == {m: m.endswith("broadcast") for m in KIND_MODULES}


def test_every_kind_is_listed_without_importing_one():
    code = ("from desim.scenarios import KINDS\n"
            "assert set(KINDS.builtin_names()) == {'broadcast', 'random_flights', 'rendezvous', "
            "'search_prosecute', 'streams'}\n"
            "assert all(KINDS.is_builtin(n) for n in KINDS.names())")
    assert not any(_imported(code, KIND_MODULES, ROOT).values())


def test_the_flying_wing_is_imported_when_a_scenario_flies_it():
    kinematic = ROOT / "scenarios" / "files" / "table-2.1.toml"
    wing = ROOT / "scenarios" / "files" / "table-3.4.toml"
    names = ("desim.agents.vehicles.flying_wing", "scipy.optimize")
    code = f"import desim\ndesim.load({str(kinematic)!r})"
    assert _imported(code, names, ROOT) == dict.fromkeys(names, False)
    code = f"import desim\ndesim.load({str(wing)!r})"  # validation trims it (scipy.optimize)
    assert _imported(code, names, ROOT) == dict.fromkeys(names, True)
    code = ("from desim.agents.vehicles import MODELS, FlyingWing3D\n"
            "assert MODELS['flying_wing3d'] is FlyingWing3D")
    assert _imported(code, names[:1], ROOT) == {names[0]: True}


def test_after_the_warm_up_no_bundled_scenario_compiles_a_new_signature():
    """Every kernel signature the bundled scenarios need (run shortened, as in
    tests/golden) is one :data:`~desim.scenarios.warmup.WARM_UP` already made."""
    code = """
from desim import jit
from desim.scenarios.loader import load
from desim.scenarios.warmup import FILES, shortened, warm_up
from tests.golden import scenario_files

def signatures():
    return {(k.__module__, k.__qualname__, str(s)) for k in jit.kernels()
            if k._dispatcher is not None for s in k._dispatcher.signatures}

warm_up()
made = signatures()
for path in scenario_files():
    load(path, shortened(load(path))).run()
    new = signatures() - made
    assert not new, (path.name, sorted(new))
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=1200)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split()[-1] == "ok"


# -- the kernels a small run interprets give the compiled bits -----------------------

def _interpreted_kernels():
    from desim import (
        jit,
        world,  # noqa: F401  (the merge of the behaviours' commands)
    )
    from desim.agents.vehicles import kinematic2d  # noqa: F401  (defines its kernels)
    from desim.network import dyngraph, links, offsets  # noqa: F401

    return {k.__name__: k for k in jit.kernels() if k.interpret_first}


def test_the_interpreted_kernels_are_those_of_a_broadcast_study():
    # those of network/offsets.py are checked in tests/test_network_offsets.py
    assert sorted(_interpreted_kernels()) == [
        "_at", "_dense_keys", "_dense_pairs", "_fleet_keys", "_hits", "_meets", "_near",
        "_receivers", "_sorted_diff", "_sq_dists", "_stays", "_step", "_take"]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40), three_d=st.booleans())
def test_interpreted_and_compiled_kernels_agree_to_the_bit(seed, n, three_d):
    """A run may switch from a kernel's Python source to its compiled form mid-run
    (desim.jit, "Small runs stay interpreted"): both must give the same bits."""
    ks = _interpreted_kernels()
    rng = np.random.default_rng(seed)
    heading = rng.uniform(-4.0, 4.0, n)
    speed = rng.uniform(0.0, 30.0, n)
    speed[rng.random(n) < 0.2] = 0.0
    wmax = rng.uniform(0.0, 0.5, n)
    pos = rng.uniform(-500.0, 500.0, (n, 3))
    if not three_d:
        pos[:, 2] = 0.0
    vel = rng.normal(0.0, 10.0, (n, 3))
    slots = np.sort(rng.choice(n, size=rng.integers(1, n + 1), replace=False)).astype(np.int64)
    accel = rng.normal(0.0, 5.0, (slots.size, 3))
    dt = float(rng.choice([0.1, 1.0, 0.05]))
    step = []
    for fn in (ks["_step"].py_func, ks["_step"]):
        h, p, v = heading.copy(), pos.copy(), vel.copy()
        fn(h, speed, wmax, p, v, slots, accel, dt)
        step.append((h, p, v))
    for a, b in zip(*step, strict=True):
        np.testing.assert_array_equal(a, b)
    r = float(rng.uniform(10.0, 600.0))
    ids = np.arange(slots.size, dtype=np.int64) * 3 + 1
    h = float(rng.uniform(0.0, 1.0))
    py = ks["_fleet_keys"].py_func(pos, vel, h, slots, ids, r)
    np.testing.assert_array_equal(py, ks["_fleet_keys"](pos, vel, h, slots, ids, r))
    p = np.ascontiguousarray(pos[slots] + vel[slots] * h)  # what _fleet_keys hands on
    np.testing.assert_array_equal(ks["_dense_pairs"].py_func(p, r), ks["_dense_pairs"](p, r))
    a = np.unique(rng.integers(0, 50, rng.integers(0, 30)))
    b = np.unique(rng.integers(0, 50, rng.integers(0, 30)))
    for x, y in zip(ks["_sorted_diff"].py_func(a, b), ks["_sorted_diff"](a, b), strict=True):
        np.testing.assert_array_equal(x, y)
    active = rng.random(slots.size) < 0.5
    took = []
    for fn in (ks["_take"].py_func, ks["_take"]):
        acc, mode, rest = np.zeros((n, 3)), np.zeros(n, np.int8), np.empty(slots.size, np.int64)
        m = fn(acc, mode, slots, accel, active, 3, rest)
        took.append((acc, mode, rest[:m]))
    for x, y in zip(*took, strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(took[0][0][slots[active]], accel[active])
    assert took[0][2].tolist() == slots[~active].tolist()


def test_a_kernel_calling_an_imported_kernel_that_calls_its_neighbour_compiles(tmp_path):
    """Kernels swap in for their dispatchers module by module on first use; a kernel
    imported from a module none of whose kernels ran yet still finds its neighbours."""
    (tmp_path / "kb.py").write_text(
        "from desim.jit import kernel\n\n@kernel\ndef inner(x):\n    return x + 1.0\n\n"
        "@kernel\ndef middle(x):\n    return inner(x) * 2.0\n")
    (tmp_path / "ka.py").write_text(
        "from desim.jit import kernel\nfrom kb import middle\n\n"
        "@kernel\ndef outer(x):\n    return middle(x) - 1.0\n")
    code = ("import sys\nsys.path.insert(0, '.')\nimport ka\nprint(ka.outer(2.0))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300,
                         env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")})
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["5.0"]


def test_a_large_contended_broadcast_loads_numba_before_its_run_a_small_one_never(tmp_path):
    """The grid's 900 UAVs x 40 floods under CSMA, flying, would spend the interpreted
    budget and then load Numba anyway: it is loaded when the world is built. At rest
    (the file as shipped) its frames make no compiled call. The 25 UAVs x 2 floods
    of flood-csma.toml run interpreted to the end; the ideal grid needs no kernel."""
    from desim.scenarios import load
    from desim.scenarios.broadcast import COMPILED_FRAMES, compiled_from_start

    files = ROOT / "scenarios" / "files"
    grid, small = files / "flood-grid.toml", files / "flood-csma.toml"
    moving = tmp_path / "moving.toml"  # the grid with its UAVs flying at 0.1 m/s
    moving.write_text(grid.read_text().replace("] },", "], speed = 0.1 },"))
    assert compiled_from_start(load(moving, {"network.mac": "csma"}).si)
    assert compiled_from_start(load(moving, {"network.mac": "aloha"}).si)
    # at rest over the unit disk, a frame makes no compiled call: its links are kept
    assert not compiled_from_start(load(grid, {"network.mac": "csma"}).si)
    assert not compiled_from_start(load(grid).si)
    assert not compiled_from_start(load(moving, {"network.mac": "csma", "network.mode": "global",
                                                 "network.comm_range": None}).si)
    sc = load(small)
    assert len(sc.si["uavs"]) * len(sc.si["broadcasts"]) < COMPILED_FRAMES
    assert not compiled_from_start(sc.si)
    build = ("from desim.scenarios import load\n"
             "sc = load({!r}, {{'network.mac': 'csma'}})\nsc.kind.build(sc)")
    assert _imported(build.format(str(moving)), ("numba",), ROOT) == {"numba": True}
    assert _imported(build.format(str(grid)), ("numba",), ROOT) == {"numba": False}
    run = (f"import desim\n"
           f"desim.load({str(small)!r}).run(out={str(tmp_path / 'run')!r})")
    assert _imported(run, ("numba",), ROOT) == {"numba": False}
