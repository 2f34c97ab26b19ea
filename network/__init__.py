"""The UAV radio network of Section 5.2.

Range-limited (unit-disk) or global links, flooding with hop delay, TTL
(``hmax``) and relay logs, the invariant sub-network rule, the messages of
Section 5.2.3, a dynamic graph kept as a change log with an invariance
monitor, and faults (loss, UAV failures); beyond the thesis, link models with
path loss and shadowing (:mod:`~desim.network.pathloss`) and a shared channel
with CSMA or ALOHA access and collisions (:mod:`~desim.network.mac`,
:mod:`~desim.network.contention`). :class:`~desim.network.radio.Radio` puts them
together; see ``docs/NETWORK.md``.
"""

from desim.network.messages import (
    MESSAGE_TYPES,
    Decision,
    Delivery,
    DirectedSearch,
    Message,
    Proposal,
    Request,
    TargetUpdate,
    make_message,
)
from desim.network.radio import Radio

__all__ = [
    "MESSAGE_TYPES",
    "Decision",
    "Delivery",
    "DirectedSearch",
    "Message",
    "Proposal",
    "Radio",
    "Request",
    "TargetUpdate",
    "make_message",
]
