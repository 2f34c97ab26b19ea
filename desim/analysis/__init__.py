"""Trace analysis: a run folder's trace as tidy pandas tables.

``load(run_dir)`` reads a run folder; the other functions take its trace (the
DataFrame of ``trace.parquet``) and return one DataFrame each:

* :func:`coalitions` -- one row per coalition process: every
  ``coalition_request`` (S2) and every coalition formed without one (S1, the
  global solution), with its proposals, decision, deadline, go-ahead, strikes
  and outcome, joined by the ids the protocol rows carry (``data.request``,
  ``data.coalition``);
* :func:`deliveries` -- who received one message, when, at which hop, from
  whom, and whether they relayed it; :func:`drops` what was dropped or lost;
* :func:`messages` -- counts per message type: floods, copies sent, received,
  relayed, and dropped by reason;
* :func:`relay_depth` -- histogram of the hop depth at which each UAV first
  received each message;
* :func:`violations` -- the invariance violations, one row each;
* :func:`channel` -- a contended channel's work and losses per message type
  (frames, airtime, backoffs, busy senses, collisions, captures) and the hop
  delays it gave; :func:`hop_delays` each received copy's delay;
* :func:`report` and :func:`flood_tree` -- what ``desim trace`` prints.

A copy received with ``hops_left`` has made ``hmax - hops_left`` hops, with a
message's ``hmax`` read from its origin's ``send`` row
(:mod:`desim.analysis.floods`). Bad questions -- an unknown message id, a run
that traced no copies, a trace of an older desim without the ids -- raise
:class:`~desim.analysis.rows.TraceError` (an :class:`desim.InputError`).
"""

from __future__ import annotations

import os

from desim.analysis.channel import CHANNEL_KINDS, HOP_DELAY_COLUMNS, channel, hop_delays
from desim.analysis.coalitions import COALITION_COLUMNS, coalitions
from desim.analysis.floods import (
    DELIVERY_COLUMNS,
    accepted_depth,
    deliveries,
    drops,
    message_hmax,
    messages,
    relay_depth,
    violations,
)
from desim.analysis.report import flood_tree, report
from desim.analysis.rows import NETWORK_KINDS, TraceError
from desim.runfolder import Run, is_run_folder


def is_run_dir(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a run folder (it has ``trace.parquet`` and ``summary.json``)."""
    return is_run_folder(path)


def load(run_dir: str | os.PathLike[str]) -> Run:
    """Read a run folder (:meth:`desim.runfolder.Run.read`): ``.trace``, ``.states``
    (None when the run sampled nothing), ``.summary``, ``.path``.

    Raises
    ------
    RunFolderError
        When a file is missing, unreadable, or from another run than the summary.
    """
    return Run.read(run_dir)


__all__ = ["CHANNEL_KINDS", "COALITION_COLUMNS", "DELIVERY_COLUMNS", "HOP_DELAY_COLUMNS",
           "NETWORK_KINDS", "Run", "TraceError", "accepted_depth", "channel", "coalitions",
           "deliveries", "drops", "flood_tree", "hop_delays", "is_run_dir", "load",
           "message_hmax", "messages", "relay_depth", "report", "violations"]
