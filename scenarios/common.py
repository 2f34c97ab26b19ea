"""Sections every scenario kind shares: [scenario], [units], [trace]."""

from __future__ import annotations

from scenarios.schema import REQUIRED, Field, Section
from scenarios.units import LENGTH


def scenario_section(*, dt: float = 1.0, duration: bool = False) -> Section:
    """The [scenario] table; ``duration`` adds a required run length.

    ``kind`` is checked against the registry by the loader, before the schema.
    """
    fields = {
        "kind": Field("str", REQUIRED, doc="scenario kind"),
        "name": Field("str", None, doc="run name (default: the file name)"),
        "seed": Field("int", 0, nonnegative=True, doc="run seed"),
        "dt": Field("time", dt, positive=True, doc="fleet tick, s"),
    }
    if duration:
        fields["duration"] = Field("time", REQUIRED, positive=True, doc="simulated time, s")
    return Section(fields, doc="what to run", required=True)


UNITS = Section(
    {"length": Field("str", "m", choices=tuple(LENGTH), doc="unit of every length in the file")},
    doc="units of the file's values",
)

TRACE = Section(
    {
        "sample_every": Field(
            "time", 10.0, nonnegative=True, doc="s between fleet-state samples; 0 = none"
        ),
    },
    doc="what the run records",
)
