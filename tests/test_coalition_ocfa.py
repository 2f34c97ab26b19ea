"""OCFA (Algorithm 4.3): the Table 4.1 example and minimum size by brute force."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings

from desim.agents.coalition import ocfa, ptcfa
from desim.agents.coalition.ocfa import min_size_coalition
from desim.agents.coalition.resources import pool
from tests.test_coalition_ptcfa import (
    REQUIRED_T1,
    TABLE_4_1,
    covers,
    feasible_subsets,
    instances,
)


def test_table_4_1_ocfa_gives_three_members_at_172_s():
    assert ocfa(REQUIRED_T1, TABLE_4_1) == (["U2", "U1", "U4"], 172.0)


def test_stage_2_keeps_an_irreducible_coalition_whole():
    p = pool((2, 2), [("a", (1, 1), 1.0), ("b", (1, 1), 2.0), ("c", (5, 5), 3.0)])
    members = np.array([0, 1])
    np.testing.assert_array_equal(min_size_coalition(p, members), members)


def test_ties_at_the_coalition_time_may_join_stage_2():
    # Algorithm 4.1 stops at "b" (t = 5); "c" arrives at the same time and alone
    # covers what "a" and "b" cover together.
    cands = [("a", (1, 0), 1.0), ("b", (0, 1), 5.0), ("c", (1, 1), 5.0)]
    assert ptcfa((1, 1), cands) == (["a", "b"], 5.0)
    assert ocfa((1, 1), cands) == (["c"], 5.0)


@settings(max_examples=300, deadline=None)
@given(instances())
def test_ocfa_is_time_optimal_and_smallest(instance):
    required, cands = instance
    subsets = [s for s in feasible_subsets(required, cands) if s]
    result = ocfa(required, cands)
    if not any(required):
        assert result == ([], 0.0)
        return
    if not subsets:
        assert result is None
        return
    members, tau = result
    best_time = min(max(c[2] for c in s) for s in subsets)
    fastest = [s for s in subsets if max(c[2] for c in s) == best_time]
    assert tau == best_time
    assert len(members) == min(len(s) for s in fastest)
    assert covers(required, cands, members)
    assert len(members) <= len(ptcfa(required, cands)[0])
