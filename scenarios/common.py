"""Sections every scenario kind shares: [scenario], [units], [trace]; and the
[uav], [avoidance] and [sensing] keys of the kinds that fly UAVs to destinations."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from agents.avoidance import METHODS
from agents.behaviours.avoidance import Avoidance
from agents.behaviours.homing import Homing
from scenarios.errors import ScenarioError
from scenarios.schema import REQUIRED, Checked, Field, Section
from scenarios.units import LENGTH

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World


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


# -- shared by the kinds that fly UAVs to destinations under an avoidance law --

#: Keys of [uav] every such kind has (each kind adds its own speed keys first).
UAV_FIELDS = {
    "sensor_range": Field("length", REQUIRED, positive=True, doc="sensor range"),
    "homing_gain": Field("float", 1.0, positive=True,
                         doc="proportional homing gain near the desired heading, 1/s"),
    "model": Field("str", "auto", choices=("auto", "kinematic2d", "kinematic3d"),
                   doc="vehicle model; auto: 3-D when the law or the geometry is"),
}

AVOIDANCE = Section(
    {
        "method": Field("str", "rca2d", choices=tuple(sorted(METHODS)), doc="avoidance law"),
        "r_des": Field("length", None, positive=True, doc="desired separation"),
        "lam": Field("float", 0.5, nonnegative=True, doc="gain lambda of Eq. 2.8"),
        "r_nm": Field("length", None, positive=True,
                      doc="near-miss radius the law avoids (sgt; default: metrics.near_miss)"),
        "delay_resolution": Field("time", 1.0, positive=True,
                                  doc="sgt: delays closer than this count as equal, s"),
    },
)

SENSING = Section(
    {
        "sigma_pos": Field("length", 0.0, nonnegative=True,
                           doc="std. dev. of sensed neighbour x and y"),
        "sigma_heading_deg": Field("angle", 0.0, nonnegative=True,
                                   doc="std. dev. of sensed neighbour heading, deg"),
    },
)

#: Laws that do not use ``avoidance.r_des``.
NO_R_DES = ("none", "sgt")

#: Laws that command accelerations out of the horizontal plane.
THREE_D_METHODS = ("rca3d_o", "rca3d_i", "rca3d_o_split")


def check_planar_law(c: Checked, src: str) -> None:
    """Refuse ``uav.model = "kinematic2d"`` with a 3-D avoidance law."""
    if c.given["uav"]["model"] == "kinematic2d" and c.given["avoidance"]["method"] in (
        THREE_D_METHODS
    ):
        raise ScenarioError(src, "uav.model", '"kinematic3d" or "auto" for a 3-D law',
                            "kinematic2d")


def check_r_des(c: Checked, src: str) -> None:
    """Require ``avoidance.r_des`` for the laws that use it."""
    av = c.given["avoidance"]
    if av["method"] not in NO_R_DES and av["r_des"] is None:
        raise ScenarioError(src, "avoidance.r_des",
                            f'a positive length (method "{av["method"]}" needs it)')


def vehicle_model(given: dict[str, Any], three_d_geometry: bool) -> str:
    """``uav.model`` as set, or, for "auto", 3-D when the law or the geometry needs it."""
    choice = given["uav"]["model"]
    if choice != "auto":
        return choice
    three_d = given["avoidance"]["method"] in THREE_D_METHODS or three_d_geometry
    return "kinematic3d" if three_d else "kinematic2d"


def add_guidance(world: World, si: dict[str, Any], model: str) -> None:
    """Give ``world`` the avoidance law of [avoidance] over Dubins homing.

    ``avoidance.r_nm`` defaults to ``metrics.near_miss``.
    """
    av, uav = si["avoidance"], si["uav"]
    r_nm = av["r_nm"] or si["metrics"]["near_miss"]
    world.add_behaviour(
        Avoidance(av["method"], r_des=av["r_des"] or 1.0, lam=av["lam"], r_nm=r_nm,
                  delay_resolution=av["delay_resolution"])
    )
    world.add_behaviour(Homing(gain=uav["homing_gain"], planar=model == "kinematic2d"))
