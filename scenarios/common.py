"""Sections every scenario kind shares: [scenario], [units], [trace]; the
[uav], [avoidance] and [sensing] keys of the kinds that fly UAVs to
destinations; and the ``[[behaviours]]`` slot for plugin behaviours.

What a law, a vehicle model or a behaviour accepts comes from its registry
(:data:`desim.agents.avoidance.METHODS`, :data:`desim.agents.vehicles.MODELS`,
:data:`desim.agents.behaviours.BEHAVIOURS`): each declares its own parameters
and properties, and nothing here repeats them.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from desim.agents.avoidance import METHODS, declared
from desim.agents.behaviours import BEHAVIOURS
from desim.agents.behaviours.avoidance import Avoidance
from desim.agents.behaviours.homing import Homing
from desim.agents.vehicles import FAMILIES, MODELS, resolve
from desim.errors import ScenarioError
from desim.params import si_name
from desim.registry import Registry, UnknownNameError, is_reference
from desim.scenarios.schema import REQUIRED, Checked, Field, Section, TableArray
from desim.scenarios.units import LENGTH

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World


def check_run_name(name: str | None, src: str) -> None:
    """A ``scenario.name`` names a folder beside the others (``runs/<name>-<seed>``): a
    plain, visible file name, no path."""
    if name is None:
        return
    bad = (not name or name in (".", "..") or name.startswith(".") or len(name) > 200
           or any(c in name for c in "/\\") or any(ord(c) < 32 or ord(c) == 127 for c in name))
    if bad:
        shown = name.encode("unicode_escape").decode("ascii")
        raise ScenarioError(src, "scenario.name", "a plain file name of at most 200 "
                            "characters (no path separator, no control character, not "
                            "starting with a dot)", shown)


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


# -- registries -------------------------------------------------------------------

def lookup(registry: Registry[Any], name: str, src: str, key: str) -> Any:
    """``registry[name]``, or a :class:`ScenarioError` naming ``key``."""
    try:
        return registry[name]
    except UnknownNameError as exc:
        expected = (registry.choices() if not is_reference(name)
                    else f"an importable {registry.what} ({exc.message.partition(': ')[2]})")
        raise ScenarioError(src, key, expected, name) from None


def declared_fields(params: Mapping[str, Field], src: str, key: str) -> dict[str, Field]:
    """A strategy's declared parameters as schema fields (checked to be :class:`Field`)."""
    if not isinstance(params, Mapping) or not all(isinstance(f, Field) for f in params.values()):
        raise ScenarioError(src, key, "a strategy whose params map names to desim.params.Param",
                            "its params")
    return dict(params)


def construct(cls: type, params: Mapping[str, Field], si: Mapping[str, Any], src: str,
              key: str, name: str, **fixed: Any) -> Any:
    """``cls(**values)``: the declared parameters that are set (SI names), and ``fixed``.

    A constructor that refuses the values (ValueError, TypeError) is bad input:
    the error names ``key`` and says why.
    """
    kwargs = {si_name(k): si[si_name(k)] for k in params if si.get(si_name(k)) is not None}
    kwargs.update(fixed)
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ScenarioError(src, key, f"parameters {name} accepts ({exc})", name) from None


# -- [avoidance] -------------------------------------------------------------------

def _shared_vocabulary() -> dict[str, Field]:
    """The parameters of all built-in laws, optional: a file may hold them whatever
    built-in law it names, so one file can sweep ``avoidance.method``."""
    out: dict[str, Field] = {}
    for law in METHODS.builtin().values():
        for k, f in law.params.items():
            out.setdefault(k, f if f.default is not REQUIRED else replace(f, default=None))
    return out


LawCheck = Callable[[type], "str | None"]


def avoidance_section(*, default: str = "rca2d", doc: str = "avoidance law",
                      fixed: Mapping[str, Field] | None = None,
                      allow: LawCheck | None = None, section_doc: str = "") -> Section:
    """The [avoidance] table: ``method`` and the parameters the chosen law declares.

    A built-in law also accepts the other built-in laws' parameters (unused;
    see :func:`_shared_vocabulary`); a plugin law accepts only its own.
    ``allow(law) -> reason | None`` refuses laws the kind cannot fly.
    """

    def law_fields(given: Mapping[str, Any], checked: Checked, src: str,
                   prefix: str) -> Mapping[str, Field]:
        name = given["method"]
        law = lookup(METHODS, name, src, f"{prefix}.method")
        fields = declared_fields(declared(law)["params"], src, f"{prefix}.method")
        reason = allow(law) if allow else None
        if reason:
            raise ScenarioError(src, f"{prefix}.method", reason, name)
        if METHODS.is_builtin(name):
            for k, f in _shared_vocabulary().items():
                fields.setdefault(k, f)
        return fields

    return Section({"method": Field("str", default, doc=doc), **(fixed or {})},
                   doc=section_doc, extra=law_fields)


def planar_law_without_destinations(law: type) -> str | None:
    """Why a kind whose UAVs fly in the plane, with no destinations, cannot fly ``law``."""
    props = declared(law)
    if props["three_d"]:
        return "a planar law (this kind flies in the plane)"
    if props["uses_destination"]:
        return "a law that needs no destinations (this kind's UAVs have none)"
    return None


def make_law(si: Mapping[str, Any], src: str = "") -> Any:
    """The law object of a checked scenario's [avoidance] (``avoidance.r_nm``
    defaults to ``metrics.near_miss``)."""
    av = si["avoidance"]
    law = METHODS[av["method"]]
    params = declared(law)["params"]
    values = dict(av)
    if "r_nm" in params and values.get("r_nm") is None:
        values["r_nm"] = (si.get("metrics") or {}).get("near_miss")
    return construct(law, params, values, src, "avoidance.method", av["method"])


def check_avoidance(c: Checked, src: str) -> None:
    """Build the law once, so that what its constructor refuses is refused here."""
    make_law(c.si, src)


# -- [[behaviours]]: plugin behaviours --------------------------------------------

def _behaviour_fields(given: Mapping[str, Any], checked: Checked, src: str,
                      prefix: str) -> Mapping[str, Field]:
    cls = lookup(BEHAVIOURS, given["use"], src, f"{prefix}.use")
    return declared_fields(getattr(cls, "params", {}), src, f"{prefix}.use")


#: ``[[behaviours]]``: behaviours a plugin provides, added to every UAV's arbiter.
BEHAVIOURS_SLOT = TableArray(
    {"use": Field("str", REQUIRED,
                  doc='the behaviour: an entry point of desim.behaviours or '
                      '"package.module:ClassName"; its declared parameters follow')},
    doc="extra behaviours from plugins, by priority with the kind's own",
    extra=_behaviour_fields,
)


def add_behaviours(world: World, si: Mapping[str, Any], src: str = "") -> None:
    """Add the ``[[behaviours]]`` of a checked scenario to ``world``."""
    for k, b in enumerate(si.get("behaviours", ())):
        cls = BEHAVIOURS[b["use"]]
        world.add_behaviour(construct(cls, getattr(cls, "params", {}), b, src,
                                      f"behaviours[{k}].use", b["use"]))


def check_behaviours(c: Checked, src: str) -> None:
    """Build each ``[[behaviours]]`` entry once (what its constructor refuses is bad input)."""
    for k, b in enumerate(c.si.get("behaviours", ())):
        cls = BEHAVIOURS[b["use"]]
        construct(cls, getattr(cls, "params", {}), b, src, f"behaviours[{k}].use", b["use"])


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
                   doc="vehicle model; auto: kinematic, 3-D when the law or the geometry is; "
                       "flying_wing: the 6-DoF UAV of Ch. 3, spatial autopilot when the law "
                       "or the geometry is 3-D"),
}

AVOIDANCE = avoidance_section()

SENSING = Section(
    {
        "sigma_pos": Field("length", 0.0, nonnegative=True,
                           doc="std. dev. of sensed neighbour x and y"),
        "sigma_heading_deg": Field("angle", 0.0, nonnegative=True,
                                   doc="std. dev. of sensed neighbour heading, deg"),
    },
)

def model_choices() -> str:
    """What ``uav.model`` accepts, for messages."""
    names = [*FAMILIES, *MODELS.names()]
    return "one of " + ", ".join(f'"{n}"' for n in names) + ' or a reference "package.module:Name"'


def model_class(c: Checked, src: str, three_d_geometry: bool) -> type:
    """The vehicle-model class ``uav.model`` names (resolved as :func:`vehicle_model`)."""
    choice = c.given["uav"]["model"]
    name = vehicle_model(c.given, three_d_geometry)
    if choice not in FAMILIES and not is_reference(choice) and choice not in MODELS:
        raise ScenarioError(src, "uav.model", model_choices(), choice)
    return lookup(MODELS, name, src, "uav.model")


def law_is_3d(given: Mapping[str, Any]) -> bool:
    """True when the scenario's avoidance law commands out of the plane."""
    return bool(declared(METHODS[given["avoidance"]["method"]])["three_d"])


def check_model(c: Checked, src: str, three_d_geometry: bool, why_3d: str) -> None:
    """Refuse a planar ``uav.model`` with a 3-D law or geometry (``why_3d`` says which key)."""
    model = model_class(c, src, three_d_geometry)
    if not model.planar:
        return

    def spatial() -> str:  # for the message only: it imports every built-in model
        return ", ".join(f'"{n}"' for n in (*FAMILIES, *(m for m in MODELS.builtin()
                                                         if not MODELS[m].planar)))

    if three_d_geometry:
        raise ScenarioError(src, "uav.model", f"one of {spatial()} ({why_3d})",
                            c.given["uav"]["model"])
    if law_is_3d(c.given):
        raise ScenarioError(src, "uav.model", f"one of {spatial()} for a 3-D law",
                            c.given["uav"]["model"])


def check_trim(c: Checked, src: str, three_d_geometry: bool,
               speeds: list[tuple[str, Any, float]]) -> None:
    """Refuse a speed the 6-DoF flying wing cannot trim at in level flight (3.2).

    ``speeds`` holds ``(key, value as written, value in m/s)`` for every airspeed
    a UAV of the scenario may fly; checked only when the model is a flying wing.
    """
    model = model_class(c, src, three_d_geometry)
    # a flying wing (or a subclass) exists only once its module is imported
    flying_wing = sys.modules.get("desim.agents.vehicles.flying_wing")
    if flying_wing is None or not (isinstance(model, type)
                                   and issubclass(model, flying_wing.FlyingWing)):
        return
    from desim.agents.vehicles.airframe import trim

    for key, given, v in speeds:
        try:
            trim(v)
        except ValueError:
            raise ScenarioError(src, key, "an airspeed the flying wing can trim at in level "
                                "flight (Section 3.2; the Table 3.2 airframe trims from "
                                "about 7 to 38 m/s)", given) from None


def vehicle_model(given: Mapping[str, Any], three_d_geometry: bool) -> str:
    """``uav.model`` as set; for a family ("auto": kinematic, "flying_wing": 6-DoF),
    its 3-D member when the law or the geometry needs it."""
    choice = given["uav"]["model"]
    if choice not in FAMILIES:
        return choice
    return resolve(choice, three_d=law_is_3d(given) or three_d_geometry)


def add_guidance(world: World, si: Mapping[str, Any], planar: bool) -> None:
    """Give ``world`` the avoidance law of [avoidance] over Dubins homing."""
    world.add_behaviour(Avoidance(make_law(si)))
    world.add_behaviour(Homing(gain=si["uav"]["homing_gain"], planar=planar,
                               tolerance=si["uav"]["homing_tolerance"]))
