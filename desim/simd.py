"""The same floating-point results on every x86-64 machine: NumPy's AVX-512 paths off.

NumPy picks the code of its ufuncs by the CPU it runs on. On a CPU with
AVX-512, ``sin``, ``cos``, ``arctan2``, ``exp`` and other float64 functions
run vectorised approximations that differ from the AVX2 and scalar code (which
call the C library) in the last bit of some results. A run's state samples,
and from them its metrics, then depend on the machine: the same scenario and
seed gave other bits on an AVX-512 machine than on an AVX2 one.

:func:`pin` asks NumPy, before it is first imported, not to use its AVX-512
paths (the ``NPY_DISABLE_CPU_FEATURES`` variable NumPy reads at import), so a
run gives the same bits on every x86-64 machine with AVX2. Importing
:mod:`desim` calls it; the environment is inherited by the processes a sweep
starts. Nothing is changed when

- NumPy was imported before :mod:`desim` (the process keeps NumPy's choice;
  :func:`pinned` then says whether the AVX-512 paths are in use, and
  :func:`warn_unpinned` warns, :class:`SimdWarning`, when they are: runs in
  that process can differ in the last bits from ``desim run`` of the same
  file, and a sweep job refuses to run in a worker so started when its client
  is pinned),
- ``NPY_DISABLE_CPU_FEATURES`` is already set (the user's choice stands),
- ``DESIM_NATIVE_SIMD`` is set to anything but ``0`` or empty (the machine's
  fastest code, results tied to the CPU),
- the CPU has no AVX-512, or is not x86-64.

On a CPU with AVX-512 the pinned code is also the faster one for fleets of
tens of UAVs: with NumPy's AVX-512 paths on, a tick of 20 UAVs took a third
longer here (docs/RESULTS.md, "Scale at constant density").

Per-tick code that would go through BLAS (whose kernels are chosen by CPU too,
``numpy.linalg.norm`` of a vector is a ``dot``) is written as element-wise
array code instead.
"""

from __future__ import annotations

import os
import platform
import sys
import warnings
from importlib.metadata import PackageNotFoundError, version

#: NumPy's names of the AVX-512 dispatch targets, from 2.4 on and before it.
_TARGETS_2_4 = "X86_V4 AVX512_ICL AVX512_SPR"
_TARGETS_OLD = ("AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL "
                "AVX512_ICL AVX512_SPR")


def _cpu_has_avx512() -> bool:
    """Whether the CPU reports AVX-512F (read from ``/proc/cpuinfo``; False elsewhere)."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    return "avx512f" in line.split()
    except OSError:
        return False
    return False


def _targets() -> str:
    try:
        major, minor = (int(x) for x in version("numpy").split(".")[:2])
    except (PackageNotFoundError, ValueError):
        return _TARGETS_2_4
    return _TARGETS_2_4 if (major, minor) >= (2, 4) else _TARGETS_OLD


def _user_chose() -> bool:
    """Whether ``NPY_DISABLE_CPU_FEATURES`` or ``DESIM_NATIVE_SIMD`` says what to run."""
    return ("NPY_DISABLE_CPU_FEATURES" in os.environ
            or os.environ.get("DESIM_NATIVE_SIMD", "0") not in ("", "0"))


def pin() -> bool:
    """Turn NumPy's AVX-512 paths off for this process and its children, if still possible.

    Returns
    -------
    bool
        True if the variable was set now.
    """
    if "numpy" in sys.modules or _user_chose() or not _cpu_has_avx512():
        return False
    os.environ["NPY_DISABLE_CPU_FEATURES"] = _targets()
    return True


def pinned() -> bool:
    """Whether this process's NumPy runs without its AVX-512 paths (imports NumPy).

    True on a CPU without AVX-512 too: NumPy then has no such path to take.
    """
    import numpy as np

    try:
        features = np._core._multiarray_umath.__cpu_features__
    except AttributeError:  # NumPy before 2.0
        features = np.core._multiarray_umath.__cpu_features__
    return not any(features.get(name, False) for name in _targets().split())


class SimdWarning(RuntimeWarning):
    """NumPy was imported before :mod:`desim` and runs its AVX-512 routines."""


def setting() -> str:
    """The environment setting that pins a process started by someone else (a Dask
    worker, a notebook kernel): ``NPY_DISABLE_CPU_FEATURES='...'``."""
    return f"NPY_DISABLE_CPU_FEATURES={_targets()!r}"


def warn_unpinned() -> bool:
    """Warn (:class:`SimdWarning`) when NumPy came first and runs its AVX-512 paths.

    Silent when NumPy is not loaded yet, when the user set
    ``NPY_DISABLE_CPU_FEATURES`` or ``DESIM_NATIVE_SIMD``, and on CPUs without
    AVX-512. Called by ``import desim``.

    Returns
    -------
    bool
        True if it warned.
    """
    if "numpy" not in sys.modules or _user_chose() or not _cpu_has_avx512() or pinned():
        return False
    warnings.warn(
        "NumPy was imported before desim and runs its AVX-512 routines on this CPU: runs "
        "in this process can differ in the last bits from `desim run` of the same file "
        "and from other machines, and small fleets run slower. Import desim before NumPy, "
        f"or start Python with {setting()} (DESIM_NATIVE_SIMD=1 keeps the CPU's own code and "
        "silences this).", SimdWarning, stacklevel=3)
    return True


__all__ = ["SimdWarning", "pin", "pinned", "setting", "warn_unpinned"]
