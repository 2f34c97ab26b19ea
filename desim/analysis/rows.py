"""Shared helpers of the trace analysis: the ``data`` column, and what a trace must hold."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pandas as pd

from desim.errors import InputError

#: Trace kinds the radio writes per copy.
NETWORK_KINDS = ("send", "recv", "relay", "drop")


class TraceError(InputError):
    """A trace that cannot answer the question: an unknown message, rows left out,
    or a trace of an older desim without the ids the analysis follows."""


def data(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """The ``data`` column of ``rows``, decoded (one dict per row)."""
    return [json.loads(s) for s in rows["data"]]


def col(rows: pd.DataFrame, key: str, default: Any = np.nan) -> list[Any]:
    """One ``data`` key of each row (``default`` where absent)."""
    return [d.get(key, default) for d in data(rows)]


def require_ids(trace: pd.DataFrame) -> None:
    """Refuse a trace whose protocol rows do not carry ``data.request`` (written by a
    desim before the threaded ids)."""
    proto = trace[trace["kind"].isin(("coalition_request", "coalition_decision", "strike"))]
    if len(proto) and not all("request" in d for d in data(proto.head(50))):
        raise TraceError("trace", "data.request",
                         "a trace written by this desim (this one has no request ids on its "
                         "protocol rows: run the scenario again)")


__all__ = ["NETWORK_KINDS", "TraceError", "col", "data", "require_ids"]
