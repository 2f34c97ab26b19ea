"""PTCFA (Algorithms 4.1 + 4.2): the Table 4.1 example, Theorem 4.2 by brute force.

The input checks shared by every algorithm are tested here too."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.agents.coalition import ocfa, ptcfa, ptcfa_printed
from desim.agents.coalition.ptcfa import min_time_coalition
from desim.agents.coalition.resources import consumption, pool

#: Table 4.1: UAVs that answered, their resources and cost (ETA, s); R^T1 = (5, 3).
TABLE_4_1 = [
    ("U1", (2, 1), 123.0),
    ("U2", (1, 3), 47.0),
    ("U3", (1, 1), 63.0),
    ("U4", (2, 0), 172.0),
    ("U5", (3, 2), 207.0),
    ("U6", (0, 2), 96.0),
]
REQUIRED_T1 = (5, 3)


def test_table_4_1_stage_1_recruits_in_eta_order_until_covered():
    p = pool(REQUIRED_T1, TABLE_4_1)
    stage1 = min_time_coalition(p)
    assert [p.ids[k] for k in stage1] == ["U2", "U3", "U6", "U1", "U4"]
    assert p.resources[stage1].sum(axis=0).tolist() == [6, 7]


def test_table_4_1_ptcfa_gives_four_members_at_172_s():
    assert ptcfa(REQUIRED_T1, TABLE_4_1) == (["U3", "U6", "U1", "U4"], 172.0)


@pytest.mark.parametrize("algorithm", [ptcfa, ocfa])
def test_infeasible_and_trivial_requests(algorithm):
    assert algorithm((1, 1), []) is None
    assert algorithm((10, 9), TABLE_4_1) is None
    assert algorithm((0, 0), TABLE_4_1) == ([], 0.0)


@pytest.mark.parametrize("algorithm", [ptcfa, ocfa])
def test_unreachable_candidates_are_ignored(algorithm):
    cands = [("a", (5, 5), float("inf")), ("b", (1, 0), 10.0), ("c", (0, 1), float("nan"))]
    assert algorithm((1, 1), cands) is None
    assert algorithm((1, 0), cands) == (["b"], 10.0)


def test_vectors_of_different_lengths_are_padded_with_zeros():
    # The target needs two of the three types a UAV may carry (m <= n, 4.1).
    cands = [(1, (1, 0, 7), 5.0), (2, (0, 1), 6.0)]
    assert ptcfa((1, 1), cands) == ([1, 2], 6.0)
    assert ptcfa((1, 1, 1), cands) == ([1, 2], 6.0)
    assert ptcfa((0, 0, 8), cands) is None


@pytest.mark.parametrize(
    ("required", "cands", "match"),
    [
        ((1, -1), [(1, (1, 1), 1.0)], "non-negative"),
        ((1, 1), [(1, (1, -1), 1.0)], "resources of UAV 1"),
        ((1, 1), [(1, (1, 1), -1.0)], "ETA of UAV 1"),
        ((1, 1), [(1, (1, 1), 1.0), (1, (1, 1), 2.0)], "twice"),
        ([[1, 1]], [(1, (1, 1), 1.0)], "1-D"),
    ],
)
def test_malformed_input_is_rejected(required, cands, match):
    with pytest.raises(ValueError, match=match):
        ptcfa(required, cands)


# --- brute force -----------------------------------------------------------------

resource = st.integers(min_value=0, max_value=3)


@st.composite
def instances(draw, max_candidates=7):
    n = draw(st.integers(min_value=1, max_value=3))
    k = draw(st.integers(min_value=0, max_value=max_candidates))
    required = draw(st.lists(resource, min_size=n, max_size=n))
    # Integer ETAs make ties common, which is where optimality is fragile.
    etas = draw(st.lists(st.integers(min_value=0, max_value=6), min_size=k, max_size=k))
    cands = [(i, tuple(draw(st.lists(resource, min_size=n, max_size=n))), float(e))
             for i, e in enumerate(etas)]
    return required, cands


def feasible_subsets(required, cands):
    req = np.asarray(required, dtype=float)
    for size in range(len(cands) + 1):
        for sub in itertools.combinations(cands, size):
            total = np.sum([c[1] for c in sub], axis=0) if sub else np.zeros_like(req)
            if np.all(total >= req):
                yield sub


def covers(required, cands, members):
    chosen = [c for c in cands if c[0] in members]
    total = np.sum([c[1] for c in chosen], axis=0) if chosen else 0
    return bool(np.all(np.asarray(total) >= np.asarray(required)))


@settings(max_examples=300, deadline=None)
@given(instances())
def test_ptcfa_is_time_optimal_theorem_4_2(instance):
    required, cands = instance
    subsets = [s for s in feasible_subsets(required, cands) if s]
    result = ptcfa(required, cands)
    if not any(required):
        assert result == ([], 0.0)
        return
    if not subsets:
        assert result is None
        return
    members, tau = result
    best = min(max(c[2] for c in s) for s in subsets)
    assert tau == best
    assert covers(required, cands, members)
    eta = {c[0]: c[2] for c in cands}
    assert tau == max(eta[m] for m in members)
    assert [eta[m] for m in members] == sorted(eta[m] for m in members)


@settings(max_examples=300, deadline=None)
@given(instances())
def test_ptcfa_stage_2_leaves_no_redundant_member(instance):
    required, cands = instance
    result = ptcfa(required, cands)
    if not result or not result[0]:
        return
    members = result[0]
    for m in members:
        assert not covers(required, cands, [x for x in members if x != m])


@settings(max_examples=200, deadline=None)
@given(instances())
def test_consumption_spends_exactly_the_requirement(instance):
    required, cands = instance
    result = ptcfa(required, cands)
    if not result or not result[0]:
        return
    held = np.array([c[1] for c in cands if c[0] in result[0]], dtype=float)
    spent = consumption(required, held)
    assert np.all(spent >= 0.0)
    assert np.all(spent <= held)
    np.testing.assert_array_equal(spent.sum(axis=0), np.asarray(required, dtype=float))


def test_table_4_1_algorithm_4_2_as_printed_gives_the_same_coalition():
    assert ptcfa_printed(REQUIRED_T1, TABLE_4_1) == (["U3", "U6", "U1", "U4"], 172.0)


@pytest.mark.parametrize(("required", "cands", "explained", "printed"), [
    # 4.5.1, T4 at t = 1 s: U3 (leader), U2, U4 in ETA order; {U3, U4} suffices (OCFA,
    # Fig. 4.11), the thesis' PTCFA keeps U2 (Fig. 4.10)
    ((3, 4, 1), [(3, (3, 2, 4), 30.0), (2, (2, 1, 3), 110.4), (4, (2, 2, 0), 113.5)],
     [3, 4], [3, 2, 4]),
    # 4.5.3, T2: what U5, U4, U3, U1 hold after T1 and T3; the thesis' {U1, U3, U4, U5}
    # (Fig. 4.28) where {U1, U3, U5} suffices
    ((3, 3, 1), [(5, (1, 0, 1), 30.0), (4, (1, 0, 0), 35.0), (3, (1, 2, 0), 60.0),
                 (1, (1, 1, 0), 75.0)],
     [5, 3, 1], [5, 4, 3, 1]),
])
def test_the_examples_of_4_5_need_algorithm_4_2_as_printed(required, cands, explained,
                                                             printed):
    assert ptcfa(required, cands)[0] == explained
    assert ptcfa_printed(required, cands)[0] == printed
    assert ptcfa(required, cands)[1] == ptcfa_printed(required, cands)[1]


@settings(max_examples=300, deadline=None)
@given(instances())
def test_printed_pruning_covers_at_the_same_time_and_keeps_what_ptcfa_keeps(instance):
    required, cands = instance
    a, b = ptcfa(required, cands), ptcfa_printed(required, cands)
    if a is None:
        assert b is None
        return
    assert b[1] == a[1]
    assert covers(required, cands, b[0])
    assert set(a[0]) <= set(b[0])
    assert b[0] == [m for m in min_time_ids(required, cands) if m in b[0]]


def min_time_ids(required, cands):
    p = pool(required, cands)
    stage1 = min_time_coalition(p)
    return [] if stage1 is None else [p.ids[k] for k in stage1]
