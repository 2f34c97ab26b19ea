"""The flying-wing airframe of thesis Ch. 3 and its trim for steady level flight.

Parameters are those of Tables 3.1 and 3.2 (the Aviones flying wing, a
Zagi-like UAV of 1.4224 m span and 1.56 kg). The equations of motion that use
them (Eqs. 3.1-3.9) are compiled in :mod:`desim.agents.vehicles.flying_wing`; this
module holds the numbers, the inertia coefficients of Eq. 3.6 and the trim of
Section 3.2 (Eqs. 3.11-3.13), which are plain Python.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, fields

#: Standard gravity, m/s^2 (with 9.81 the trim angles of Table 3.8 come out
#: 0.005 deg higher; the thesis' figures round those of 9.80665).
G = 9.80665


@dataclass(frozen=True)
class Airframe:
    """Geometric, inertial and aerodynamic data of the UAV (Tables 3.1, 3.2).

    Lengths in m, areas in m^2, mass in kg, inertias in kg m^2, density in
    kg/m^3, angles in rad; the aerodynamic coefficients are per radian and
    dimensionless. Rudder derivatives are absent: the thesis does not use the
    rudder. ``elevator_max`` and ``aileron_max`` are the +-40 deg deflection
    limits of 3.1; ``throttle_min`` and ``throttle_max`` the 0.5-2.0 range of
    3.6.5.
    """

    mass: float = 1.56
    Jx: float = 0.1147
    Jy: float = 0.0576
    Jz: float = 0.1712
    Jxz: float = 0.0015
    S: float = 0.2589
    b: float = 1.4224
    c: float = 0.3302
    S_prop: float = 0.0314
    rho: float = 1.2682
    k_motor: float = 20.0
    C_prop: float = 1.0  # C_X,deltaT of Table 3.1
    CL0: float = 0.28
    CD0: float = 0.03
    Cm0: float = 0.0
    CLa: float = 3.45
    CDa: float = 0.30
    Cma: float = -0.38
    CLq: float = 0.0
    CDq: float = 0.0
    Cmq: float = -3.6
    CLde: float = -0.36
    CDde: float = 0.0
    Cmde: float = 0.5
    CY0: float = 0.0
    Cl0: float = 0.0
    Cn0: float = 0.0
    CYb: float = -0.98
    Clb: float = -0.12
    Cnb: float = 0.25
    CYp: float = 0.0
    Clp: float = -0.26
    Cnp: float = 0.022
    CYr: float = 0.0
    Clr: float = 0.14
    Cnr: float = -0.35
    CYda: float = 0.0
    Clda: float = 0.08
    Cnda: float = 0.06
    elevator_max: float = math.radians(40.0)
    aileron_max: float = math.radians(40.0)
    throttle_min: float = 0.5
    throttle_max: float = 2.0

    def gammas(self) -> tuple[float, ...]:
        """The inertia coefficients Gamma_1 ... Gamma_8 of Eqs. 3.6-3.7.

        Gamma_6 is ``Jxz / Jy`` as in Stevens & Lewis (2003), the reference the
        thesis follows; the thesis prints ``1 / Jy``, which is the coefficient
        of the pitching moment in the q equation (kept apart here as
        ``1 / Jy``, see :func:`desim.agents.vehicles.flying_wing.derivatives`).
        """
        jx, jy, jz, jxz = self.Jx, self.Jy, self.Jz, self.Jxz
        g = jx * jz - jxz**2
        return (
            jxz * (jx - jy + jz) / g,
            (jz * (jz - jy) + jxz**2) / g,
            jz / g,
            jxz / g,
            (jz - jx) / jy,
            jxz / jy,
            ((jx - jy) * jx + jxz**2) / g,
            jx / g,
        )

    def params(self) -> AirframeParams:
        """Every field by name, with Gamma_1..8 (``g1`` .. ``g8``) and ``inv_jy = 1/Jy``:
        the record the compiled model reads (a named tuple of floats)."""
        values = [float(getattr(self, f.name)) for f in fields(self)]
        return AirframeParams(*values, *(float(g) for g in self.gammas()), 1.0 / self.Jy)


#: The airframe as the compiled model reads it (:meth:`Airframe.params`).
AirframeParams = namedtuple(
    "AirframeParams",
    [f.name for f in fields(Airframe)] + [f"g{k}" for k in range(1, 9)] + ["inv_jy"],
)


@dataclass(frozen=True)
class Trim:
    """A steady level flight condition (Section 3.2).

    Attributes
    ----------
    speed : float, m/s
    alpha : float, rad
        Angle of attack (= pitch angle in level flight).
    elevator : float, rad
        Elevator deflection delta_e (Eq. 3.12).
    throttle : float
        Throttle setting delta_T (Eq. 3.13).
    """

    speed: float
    alpha: float
    elevator: float
    throttle: float


def _x_coeffs(a: float, af: Airframe) -> tuple[float, float, float]:
    """C_X0, C_Xalpha, C_Xdelta_e at angle of attack ``a`` (Eq. 3.3)."""
    ca, sa = math.cos(a), math.sin(a)
    return (-af.CD0 * ca + af.CL0 * sa, -af.CDa * ca + af.CLa * sa,
            -af.CDde * ca + af.CLde * sa)


def _z_coeffs(a: float, af: Airframe) -> tuple[float, float, float]:
    """C_Z0, C_Zalpha, C_Zdelta_e at angle of attack ``a`` (Eq. 3.3)."""
    ca, sa = math.cos(a), math.sin(a)
    return (-af.CD0 * sa - af.CL0 * ca, -af.CDa * sa - af.CLa * ca,
            -af.CDde * sa - af.CLde * ca)


def trim_elevator(alpha: float, af: Airframe) -> float:
    """Elevator deflection that zeroes the pitching moment, Eq. 3.12, rad."""
    return -(af.Cm0 + af.Cma * alpha) / af.Cmde


def trim_throttle(speed: float, alpha: float, af: Airframe) -> float:
    """Throttle that zeroes the axial force at ``alpha`` in level flight, Eq. 3.13.

    Returns NaN when no throttle can (the square root of Eq. 3.13 of a
    negative number).
    """
    de = trim_elevator(alpha, af)
    cx0, cxa, cxde = _x_coeffs(alpha, af)
    q = af.rho * speed**2
    num = (2.0 * af.mass * G * math.sin(alpha) - q * af.S * (cx0 + cxa * alpha + cxde * de)
           + q * af.S_prop)
    arg = num / (af.rho * af.S_prop * af.C_prop)
    return math.sqrt(arg) / af.k_motor if arg >= 0 else math.nan


def _normal_force(alpha: float, speed: float, af: Airframe) -> float:
    """Body-z force in level flight at ``alpha`` with the trim elevator, N (Eq. 3.2)."""
    de = trim_elevator(alpha, af)
    cz0, cza, czde = _z_coeffs(alpha, af)
    return (af.mass * G * math.cos(alpha)
            + 0.5 * af.rho * speed**2 * af.S * (cz0 + cza * alpha + czde * de))


def trim(speed: float, af: Airframe | None = None) -> Trim:
    """Trim for steady level flight at ``speed`` (m/s), Section 3.2.

    With ``delta_a = 0``, ``p = q = r = 0``, ``phi = psi = 0``, ``theta =
    alpha`` and ``beta = 0``, Eqs. 3.12 and 3.13 give the elevator and
    throttle as functions of ``alpha``; the trim ``alpha`` is the root of the
    w equation of Eq. 3.1 (the thesis minimises its square, the same point),
    found by Brent's method on [-10, 30] deg.

    Raises
    ------
    ValueError
        If the speed cannot be trimmed in that range (too slow to carry the
        weight, or beyond the throttle limits).
    """
    af = af or Airframe()
    lo, hi = math.radians(-10.0), math.radians(30.0)
    f_lo, f_hi = _normal_force(lo, speed, af), _normal_force(hi, speed, af)
    if not f_lo * f_hi < 0:
        raise ValueError(f"no level-flight trim at {speed:g} m/s between -10 and 30 deg "
                         "angle of attack")
    from scipy.optimize import brentq  # here, not at import: scipy.optimize takes 0.6 s

    alpha = float(brentq(_normal_force, lo, hi, args=(speed, af), xtol=1e-14, rtol=1e-14))
    throttle = trim_throttle(speed, alpha, af)
    if not af.throttle_min <= throttle <= af.throttle_max:
        raise ValueError(f"trim at {speed:g} m/s needs throttle {throttle:.3f}, outside "
                         f"[{af.throttle_min:g}, {af.throttle_max:g}]")
    return Trim(float(speed), alpha, trim_elevator(alpha, af), throttle)


__all__ = [
    "Airframe",
    "AirframeParams",
    "G",
    "Trim",
    "trim",
    "trim_elevator",
    "trim_throttle",
]
