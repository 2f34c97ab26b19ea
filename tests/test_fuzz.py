"""Hostile input never crashes: every mutation of every shipped scenario and sweep file
ends with exit 0 or 2, one line on stderr for a 2, and no traceback.

The default run draws a small number of mutations (``tests/fuzzing.py``);
``python bench/fuzz.py --examples 5000`` draws many and reports the counts
(docs/RESULTS.md, "Reliability").
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings

from tests.fuzzing import FILES, dumps, mutant, outcome


def test_every_shipped_file_is_fuzzed_and_round_trips():
    import tomllib

    assert len(FILES) >= 40
    for f in FILES:
        doc = tomllib.loads(f.read_text())
        assert tomllib.loads(dumps(doc)) == doc, f.name


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True)
@given(mutant())
def test_a_mutated_file_ends_with_exit_0_or_2(case):
    original, text, what = case
    with tempfile.TemporaryDirectory() as d:
        code, err = outcome(original, text, Path(d))
    assert code in (0, 2), (original.name, what, err[-2000:])
    assert "Traceback" not in err, (original.name, what, err[-2000:])
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("desim: "), (original.name, what, err)
