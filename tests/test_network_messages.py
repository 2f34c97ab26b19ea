"""Messages of Section 5.2.3."""

import dataclasses

import pytest

from desim.network import (
    MESSAGE_TYPES,
    Decision,
    DirectedSearch,
    Proposal,
    Request,
    TargetUpdate,
    make_message,
)


def test_message_types_and_thesis_fields():
    assert sorted(MESSAGE_TYPES) == [
        "ack", "confirm", "decision", "directed_search", "proposal", "request", "target_update",
    ]
    req = Request(origin=3, target=7, go_ahead=12.5, hmax=4, target_pos=(1.0, 2.0, 0.0))
    assert (req.leader, req.target, req.go_ahead, req.hmax, req.mtype) == (3, 7, 12.5, 4, "request")
    prop = Proposal(origin=5, go_ahead=12.5, leader=3, target=7, resources=(1.0, 0.0), eta=40.0)
    assert (prop.member, prop.leader, prop.resources, prop.eta) == (5, 3, (1.0, 0.0), 40.0)
    dec = Decision(origin=3, go_ahead=12.5, target=7, members=(5, 8))
    assert (dec.leader, dec.members, dec.coalition_time) == (3, (5, 8), None)
    assert Decision(origin=3, go_ahead=1.0, target=7).members == ()  # no feasible coalition
    assert TargetUpdate(origin=2, go_ahead=3.0, target=7, t_obs=2.0).mtype == "target_update"
    assert DirectedSearch(origin=2, go_ahead=3.0, target=7).mtype == "directed_search"


def test_messages_are_immutable_and_keyword_only():
    req = Request(origin=3, target=7, go_ahead=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        req.go_ahead = 2.0
    with pytest.raises(TypeError):
        Request(3, 7, 1.0)
    assert "mtype" not in {f.name for f in dataclasses.fields(req)}


def test_make_message_by_type_name():
    m = make_message("proposal", origin=1, go_ahead=2.0, leader=4, target=9, eta=3.0)
    assert isinstance(m, Proposal)
    with pytest.raises(KeyError, match="unknown message type"):
        make_message("hello", origin=1, go_ahead=2.0)
