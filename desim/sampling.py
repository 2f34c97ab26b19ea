"""Periodic samples of the fleet state (``states.parquet``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa

from desim.columns import arrow_array, arrow_table
from desim.fleet import MODE_NAMES

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World

STATE_SCHEMA = pa.schema(
    [
        ("t", pa.float64()),
        ("uav", pa.int64()),
        ("x", pa.float64()),
        ("y", pa.float64()),
        ("z", pa.float64()),
        ("heading", pa.float64()),
        ("speed", pa.float64()),
        ("mode", pa.dictionary(pa.int8(), pa.string())),
    ]
)


class StateSampler:
    """A tick hook that records every live UAV every ``every`` seconds.

    Columns: ``t`` (s), ``uav``, ``x, y, z`` (m), ``heading`` (rad), ``speed``
    (m/s), ``mode`` (the behaviour in control: ``homing``, ``avoiding``, ...),
    then any columns the vehicle model adds: a model with a ``sample(fleet,
    slots)`` method returning a dict of float arrays (the flying wing's
    attitude, airspeed and surfaces) gets them appended, in its order.

    Parameters
    ----------
    every : float, s
        Sampling period; samples are taken at the first tick at or after each
        multiple of it.
    """

    def __init__(self, every: float) -> None:
        if not every > 0:
            raise ValueError("every must be positive")
        self.every = float(every)
        self._next = 0.0
        self._chunks: list[dict[str, np.ndarray]] = []
        self._extra: tuple[str, ...] = ()

    def __call__(self, world: World, t: float) -> None:
        if t + 1e-9 < self._next:
            return
        self._next = (np.floor(t / self.every + 1e-9) + 1.0) * self.every
        f = world.fleet
        s = f.live()
        sample = getattr(world.model, "sample", None)
        extra = sample(f, s) if sample is not None else {}
        self._extra = tuple(extra)
        self._chunks.append(
            {
                **extra,
                "t": np.full(s.size, t),
                "uav": f.ids[s].copy(),
                "x": f.pos[s, 0].copy(),
                "y": f.pos[s, 1].copy(),
                "z": f.pos[s, 2].copy(),
                "heading": f.heading[s].copy(),
                "speed": f.speed[s].copy(),
                "mode": f.mode[s].copy(),
            }
        )

    def to_arrow(self) -> pa.Table:
        """The samples as a table with :data:`STATE_SCHEMA` and the model's columns."""
        names = [MODE_NAMES[k] for k in sorted(MODE_NAMES)]
        schema = STATE_SCHEMA
        for name in self._extra:
            schema = schema.append(pa.field(name, pa.float64()))
        cols: list[pa.Array] = []  # built without pandas (desim.columns)
        for name in schema.names:
            if name == "mode":
                codes = (np.concatenate([c["mode"] for c in self._chunks])
                         if self._chunks else np.empty(0, np.int8))
                cols.append(pa.DictionaryArray.from_arrays(
                    arrow_array(codes.astype(np.int8), pa.int8()),
                    arrow_array(names, pa.string())))
            else:
                typ = schema.field(name).type
                vals = (np.concatenate([c[name] for c in self._chunks])
                        if self._chunks else np.empty(0))
                cols.append(arrow_array(vals, typ))
        return arrow_table(cols, schema)
