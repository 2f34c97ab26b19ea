"""NumPy's float64 functions give the C library's bits under desim (desim/simd.py)."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from desim import simd

FUNCTIONS = [(np.sin, math.sin), (np.cos, math.cos), (np.arctan, math.atan), (np.exp, math.exp)]


def test_the_test_session_runs_numpy_without_its_avx512_paths():
    assert simd.pinned(), "NumPy was imported before desim: state digests would follow the CPU"


@pytest.mark.parametrize(("fn", "ref"), FUNCTIONS, ids=lambda f: getattr(f, "__name__", ""))
def test_numpy_functions_give_the_c_library_bits(fn, ref):
    x = np.random.default_rng(1).uniform(-10.0, 10.0, 20_000)
    assert np.array_equal(fn(x), np.array([ref(v) for v in x]))


def test_arctan2_gives_the_c_library_bits():
    rng = np.random.default_rng(2)
    y, x = rng.uniform(-10.0, 10.0, (2, 20_000))
    ref = np.array([math.atan2(a, b) for a, b in zip(y, x, strict=True)])
    assert np.array_equal(np.arctan2(y, x), ref)


def _env_after_import(**env: str) -> str:
    base = {k: v for k, v in os.environ.items()
            if k not in ("NPY_DISABLE_CPU_FEATURES", "DESIM_NATIVE_SIMD")}
    code = "import os, desim; print(os.environ.get('NPY_DISABLE_CPU_FEATURES', ''))"
    return subprocess.run([sys.executable, "-c", code], env={**base, **env}, check=True,
                          capture_output=True, text=True).stdout.strip()


@pytest.mark.skipif(not simd._cpu_has_avx512(), reason="the CPU has no AVX-512")
def test_import_sets_the_variable_and_the_user_can_opt_out():
    assert "X86_V4" in _env_after_import() or "AVX512F" in _env_after_import()
    assert _env_after_import(DESIM_NATIVE_SIMD="1") == ""
    assert _env_after_import(NPY_DISABLE_CPU_FEATURES="AVX512_SPR") == "AVX512_SPR"


def _stderr_of(code: str, **env: str) -> str:
    base = {k: v for k, v in os.environ.items()
            if k not in ("NPY_DISABLE_CPU_FEATURES", "DESIM_NATIVE_SIMD")}
    return subprocess.run([sys.executable, "-c", code], env={**base, **env}, check=True,
                          capture_output=True, text=True).stderr


@pytest.mark.skipif(not simd._cpu_has_avx512(), reason="the CPU has no AVX-512")
def test_numpy_imported_first_gets_one_warning_unless_the_user_chose():
    first = _stderr_of("import numpy, desim")
    assert "SimdWarning" in first and "NPY_DISABLE_CPU_FEATURES=" in first
    assert "Import desim before NumPy" in first
    assert _stderr_of("import desim, numpy") == ""
    assert _stderr_of("import numpy, desim", DESIM_NATIVE_SIMD="1") == ""
    assert _stderr_of("import numpy, desim", NPY_DISABLE_CPU_FEATURES=simd._targets()) == ""


def test_no_warning_when_numpy_runs_pinned():
    # this session imported desim first (tests/conftest.py)
    assert simd.warn_unpinned() is False


def test_a_worker_running_other_simd_code_refuses_the_sweeps_jobs(tmp_path, monkeypatch):
    from desim.sweeps.executors import run_job
    from desim.sweeps.spec import load_sweep
    from tests.sweep_files import write_sweep

    job = next(load_sweep(write_sweep(tmp_path)).jobs())
    assert job.pinned  # made in this (pinned) session
    assert run_job(job).row["error"] is None
    monkeypatch.setattr(simd, "pinned", lambda: False)  # a worker that imported NumPy first
    error = run_job(job).row["error"]
    assert error.startswith("RuntimeError: this worker's NumPy runs its AVX-512 routines")
    assert "NPY_DISABLE_CPU_FEATURES=" in error
    unpinned_client = type(job)(**{**job.__dict__, "pinned": False})
    assert run_job(unpinned_client).row["error"] is None  # the client chose NumPy's own code
