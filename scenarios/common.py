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
    "homing_tolerance": Field("length", 0.0, nonnegative=True,
                              doc="a destination less than this inside the near turning "
                                  "circle counts as on it (0: Algorithm 2.2 as printed; "
                                  "the arrival radius removes its sliding orbit)"),
    "model": Field("str", "auto",
                   choices=("auto", "kinematic2d", "kinematic3d", "flying_wing", "flying_wing2d",
                            "flying_wing3d"),
                   doc="vehicle model; auto: kinematic, 3-D when the law or the geometry is; "
                       "flying_wing: the 6-DoF UAV of Ch. 3, spatial autopilot when the law "
                       "or the geometry is 3-D"),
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
THREE_D_METHODS = ("rca3d_o", "rca3d_i", "rca3d_o_split", "rca3d_o_miss", "rca3d_i_miss")

#: Vehicle models that keep a UAV at the altitude it entered at.
PLANAR_MODELS = ("kinematic2d", "flying_wing2d")

#: What to set instead of a planar model when the law or the geometry is 3-D.
SPATIAL_CHOICES = '"kinematic3d", "flying_wing3d", "flying_wing" or "auto"'


def check_planar_law(c: Checked, src: str) -> None:
    """Refuse a planar ``uav.model`` with a 3-D avoidance law."""
    model = c.given["uav"]["model"]
    if model in PLANAR_MODELS and c.given["avoidance"]["method"] in THREE_D_METHODS:
        raise ScenarioError(src, "uav.model", f"{SPATIAL_CHOICES} for a 3-D law", model)


def check_r_des(c: Checked, src: str) -> None:
    """Require ``avoidance.r_des`` for the laws that use it."""
    av = c.given["avoidance"]
    if av["method"] not in NO_R_DES and av["r_des"] is None:
        raise ScenarioError(src, "avoidance.r_des",
                            f'a positive length (method "{av["method"]}" needs it)')


def vehicle_model(given: dict[str, Any], three_d_geometry: bool) -> str:
    """``uav.model`` as set; for "auto" (kinematic) and "flying_wing" (6-DoF), the
    3-D variant when the law or the geometry needs it."""
    choice = given["uav"]["model"]
    if choice not in ("auto", "flying_wing"):
        return choice
    three_d = given["avoidance"]["method"] in THREE_D_METHODS or three_d_geometry
    base = "kinematic" if choice == "auto" else "flying_wing"
    return f"{base}3d" if three_d else f"{base}2d"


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
    world.add_behaviour(Homing(gain=uav["homing_gain"], planar=model in PLANAR_MODELS,
                               tolerance=uav["homing_tolerance"]))
