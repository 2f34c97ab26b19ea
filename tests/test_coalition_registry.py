"""The registry of coalition algorithms: one name, one signature."""

from __future__ import annotations

import pytest

from desim.agents.coalition import ALGORITHMS, form_coalition
from tests.test_coalition_ptcfa import REQUIRED_T1, TABLE_4_1


def test_registry_names():
    assert set(ALGORITHMS) == {"ptcfa", "ptcfa-printed", "ocfa", "pso"}


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_registry_entries_share_one_signature(name):
    members, tau = ALGORITHMS[name](REQUIRED_T1, TABLE_4_1, seed=3)
    assert tau == 172.0
    assert set(members) <= {"U1", "U2", "U3", "U4", "U5", "U6"}
    assert form_coalition(name, REQUIRED_T1, TABLE_4_1, seed=3) == (members, tau)


def test_unknown_algorithm_is_named_in_the_error():
    with pytest.raises(KeyError, match="greedy"):
        form_coalition("greedy", REQUIRED_T1, TABLE_4_1)
