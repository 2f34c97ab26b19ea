"""Messages broadcast over the UAV network (Section 5.2.3).

A *message* is what a UAV says; it is immutable and carries the fields of the
thesis' message structures. The radio wraps it, per transmission, in a copy
with a unique message id ``msg``, the transmitter and the hop counter
``hops_left`` (the thesis' ``H``; see :mod:`desim.network.flooding`), so the hop
counter is not a field of the message itself.

Every message names its ``origin`` (the UAV that created it) and a go-ahead
time ``go_ahead`` (``tau_G``): relays use it to decide whether the link they
heard the message on stays up long enough (the invariant sub-network rule of
Section 5.2.2) and forget the message at that time. ``hmax`` (the thesis'
``H_max``) is the hop limit of the flood; ``None`` uses the radio's.

========================  ==========================================  ===================
message                   thesis form                                 ``mtype``
========================  ==========================================  ===================
:class:`Request`          ``<U_i, T_j, tau_G, H, H_max>``             ``request``
:class:`Proposal`         ``<U_k, U_i, R_Uk, tau_Uk, tau_G, H>``      ``proposal``
:class:`Decision`         ``<U_i, C(U_i, T_j), tau_G, H>``            ``decision``
:class:`TargetUpdate`     tracker's periodic position (5.4.3)         ``target_update``
:class:`DirectedSearch`   target seen by a busy UAV (5.5.2)           ``directed_search``
:class:`Ack`              a member acknowledges a decision (not in    ``ack``
                          the thesis: ``coalition.confirm``)
:class:`Confirm`          the leader confirms or cancels (idem)       ``confirm``
========================  ==========================================  ===================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

Vector = tuple[float, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class Message:
    """Fields every broadcast message carries.

    Parameters
    ----------
    origin : int
        UAV id of the creator (``U_i`` for a leader's messages, ``U_k`` for a
        member's proposal).
    go_ahead : float, s
        Go-ahead time ``tau_G`` (Section 5.2.2); for messages outside a
        coalition process, the time after which the message is stale.
    hmax : int, optional
        Hop limit ``H_max`` of the flood; ``None`` uses the radio's.
    """

    mtype: ClassVar[str] = ""
    origin: int
    go_ahead: float
    hmax: int | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Request(Message):
    """Coalition participation request ``<U_i, T_j, tau_G, H, H_max>`` (Section 5.2.3).

    ``origin`` is the coalition leader ``U_i``; ``hmax`` is ``H_max`` so that a
    member can set the hop counter of its proposal.

    Parameters
    ----------
    target : int
        Target id ``T_j``.
    target_pos : tuple of float, m
        Target position when the request was made.
    target_vel : tuple of float, m/s
        Target velocity estimate.
    required : tuple of float
        Resource vector the target needs (Section 4.1).
    token : int
        The leader's token number; a member answers the highest (Section 4.2).
    t_detect : float, s
        Detection time ``t0``.
    """

    mtype: ClassVar[str] = "request"
    target: int
    target_pos: Vector = (0.0, 0.0, 0.0)
    target_vel: Vector = (0.0, 0.0, 0.0)
    required: Vector = ()
    token: int = 0
    t_detect: float = 0.0

    @property
    def leader(self) -> int:
        """``U_i``, the coalition leader."""
        return self.origin


@dataclass(frozen=True, slots=True, kw_only=True)
class Proposal(Message):
    """Response ``<U_k, U_i, R_Uk, tau_Uk, tau_G, H>`` to a request (Section 5.2.3).

    ``origin`` is the potential member ``U_k``.

    Parameters
    ----------
    leader : int
        ``U_i``, the leader whose request this answers.
    target : int
        Target id ``T_j``.
    resources : tuple of float
        ``R_Uk``, the member's resource vector.
    eta : float, s
        ``tau_Uk``: earliest time of arrival at the target from the member's
        go-ahead location (Section 5.3).
    request : int
        The ``msg`` id of the request this answers (-1: none given).
    """

    mtype: ClassVar[str] = "proposal"
    leader: int
    target: int
    resources: Vector = ()
    eta: float = float("inf")
    request: int = -1

    @property
    def member(self) -> int:
        """``U_k``, the potential member."""
        return self.origin


@dataclass(frozen=True, slots=True, kw_only=True)
class Decision(Message):
    """Coalition decision ``<U_i, C(U_i, T_j), tau_G, H>`` (Section 5.2.3).

    ``origin`` is the leader ``U_i``. ``members`` is empty when no feasible
    coalition was found.

    Parameters
    ----------
    target : int
        Target id ``T_j``.
    members : tuple of int
        The coalition ``C(U_i, T_j)``.
    coalition_time : float, s, optional
        Strike time for a simultaneous strike, when one is planned.
    request : int
        The ``msg`` id of the request it decides (-1: none given).
    """

    mtype: ClassVar[str] = "decision"
    target: int
    members: tuple[int, ...] = ()
    coalition_time: float | None = None
    request: int = -1

    @property
    def leader(self) -> int:
        """``U_i``, the coalition leader."""
        return self.origin


@dataclass(frozen=True, slots=True, kw_only=True)
class TargetUpdate(Message):
    """Periodic position of a manoeuvring target from the UAV tracking it (Section 5.4.3).

    Parameters
    ----------
    target : int
    target_pos : tuple of float, m
    target_vel : tuple of float, m/s
    t_obs : float, s
        Time of the observation.
    """

    mtype: ClassVar[str] = "target_update"
    target: int
    target_pos: Vector = (0.0, 0.0, 0.0)
    target_vel: Vector = (0.0, 0.0, 0.0)
    t_obs: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class DirectedSearch(Message):
    """A target seen by a UAV busy elsewhere, to draw searchers to it (Section 5.5.2).

    Parameters
    ----------
    target : int
    target_pos : tuple of float, m
    t_obs : float, s
    """

    mtype: ClassVar[str] = "directed_search"
    target: int
    target_pos: Vector = (0.0, 0.0, 0.0)
    t_obs: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Ack(Message):
    """A member's acknowledgement of a decision that names it (``coalition.confirm``).

    ``origin`` is the member. Not in the thesis: the confirmation round of
    docs/COALITION.md, "Confirmed coalitions".

    Parameters
    ----------
    leader : int
    target : int
    request : int
        The ``msg`` id of the request the decision answered.
    """

    mtype: ClassVar[str] = "ack"
    leader: int
    target: int
    request: int = -1


@dataclass(frozen=True, slots=True, kw_only=True)
class Confirm(Message):
    """The leader's final word after the acknowledgements (``coalition.confirm``).

    ``members`` is the coalition that strikes (every member acknowledged);
    empty: the coalition is cancelled.

    Parameters
    ----------
    target : int
    members : tuple of int
    coalition_time : float, s, optional
    request : int
    """

    mtype: ClassVar[str] = "confirm"
    target: int
    members: tuple[int, ...] = ()
    coalition_time: float | None = None
    request: int = -1


#: Message classes by ``mtype``.
MESSAGE_TYPES: dict[str, type[Message]] = {
    cls.mtype: cls for cls in (Request, Proposal, Decision, TargetUpdate, DirectedSearch, Ack,
                               Confirm)
}


def make_message(mtype: str, **fields: Any) -> Message:
    """Build a message of type ``mtype`` (``request``, ``proposal``, ...).

    Raises
    ------
    KeyError
        For an unknown ``mtype``.
    """
    try:
        cls = MESSAGE_TYPES[mtype]
    except KeyError:
        raise KeyError(f"unknown message type {mtype!r}; one of {sorted(MESSAGE_TYPES)}") from None
    return cls(**fields)


@dataclass(frozen=True, slots=True)
class Delivery:
    """A message as handed to a receiving UAV's protocol code.

    Parameters
    ----------
    t : float, s
        Reception time.
    uav : int
        Receiver id.
    sender : int
        Id of the UAV the copy was heard from (the origin or a relay).
    msg : int
        Unique message id.
    hops_left : int
        Hops the copy could still make.
    message : Message
        The payload.
    """

    t: float
    uav: int
    sender: int
    msg: int
    hops_left: int
    message: Message

    @property
    def mtype(self) -> str:
        return self.message.mtype


__all__ = [
    "MESSAGE_TYPES",
    "Ack",
    "Confirm",
    "Decision",
    "Delivery",
    "DirectedSearch",
    "Message",
    "Proposal",
    "Request",
    "TargetUpdate",
    "make_message",
]
