"""Fuzz the command line with mutations of every shipped file, many of them.

Usage::

    python bench/fuzz.py [--examples 5000] [--seed 1]

Draws mutations as ``tests/test_fuzz.py`` does (``tests/fuzzing.py``: types
swapped, NaN, +-inf, huge and negative values, keys dropped or given twice,
arrays emptied, lists one longer or shorter), runs each as a user would, and
prints the count of each exit code and the first mutations that broke the
contract (exit 1, a traceback, or a 2 with more than one line). The worst run
time and peak memory (resident) are reported too.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hypothesis import HealthCheck, given, settings  # noqa: E402

from tests.fuzzing import mutant, outcome  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--examples", type=int, default=5000)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    counts: Counter[str] = Counter()
    bad: list[tuple[str, str, str]] = []
    worst = [0.0, ""]

    @settings(max_examples=a.examples, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(mutant())
    def one(case):
        original, text, what = case
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as d:
            code, err = outcome(original, text, Path(d))
        dt = time.perf_counter() - t0
        if dt > worst[0]:
            worst[:] = [dt, f"{original.name}: {what}"]
        counts[str(code)] += 1
        if code not in (0, 2) or "Traceback" in err or (code == 2 and err.count("\n") != 1):
            counts["broken"] += 1
            if len(bad) < 20:
                bad.append((original.name, what, err[-600:]))

    import random

    random.seed(a.seed)
    t0 = time.perf_counter()
    one()
    total = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{sum(v for k, v in counts.items() if k != 'broken')} mutations in {total:.0f} s: "
          + ", ".join(f"exit {k}: {v}" for k, v in sorted(counts.items()) if k != "broken")
          + f"; broken: {counts['broken']}")
    print(f"slowest: {worst[0]:.2f} s ({worst[1]}); peak resident memory {peak:.0f} MiB")
    for name, what, err in bad:
        print(f"\n{name}: {what}\n{err}")


if __name__ == "__main__":
    main()
