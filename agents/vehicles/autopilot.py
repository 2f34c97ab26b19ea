"""PI autopilot gains and limits of the flying wing (thesis 3.3 and 3.5).

Two autopilots fly the airframe of :mod:`desim.agents.vehicles.airframe`, each a set
of proportional-integral loops closed in succession (outer loops on slow
variables command the inner, faster ones):

``planar`` (3.3, for RCA-2D)
    altitude hold ``h -> theta -> q -> delta_e`` (Fig. 3.2), velocity hold
    ``V -> delta_T`` (Fig. 3.3) and bank hold ``phi -> p -> delta_a``
    (Fig. 3.4). A turn-rate command becomes a bank command by the linear law
    of Eq. 3.14, ``psi' = k phi``.
``spatial`` (3.5, for RCA-3D)
    flight-path angle hold ``gamma -> q -> delta_e`` under an integrated
    pitch-rate demand (Fig. 3.11), course hold ``chi -> phi -> p -> delta_a``
    under an integrated turn-rate demand (Fig. 3.12), the same velocity hold,
    and first-order actuators (Eq. 3.15).

The gains are the thesis'. Where the thesis is silent (reference limits,
integrator anti-windup, the units of the altitude gains and of the actuator
constant) the choices are ours
and are written down in docs/MODEL.md, "The flying wing".
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, fields


@dataclass(frozen=True)
class Gains:
    """Loop gains and reference limits of both autopilots.

    Angle-to-angle gains are dimensionless (the same in degrees or radians).
    ``kp_h`` and ``ki_h`` turn metres of altitude error into pitch: the thesis
    gives 5 and 0.5, read here as degrees per metre (rad/m below). Taken as
    radians per metre, the altitude loop is faster than the pitch loop inside
    it and limit-cycles by about 1.4 m after any bank command, with the
    elevator slamming between its limits and the turn rate swinging from -3
    to 16 deg/s at a 10 deg bank; the smooth turn-rate transient of Fig.
    3.6(b), settled in about 2 s, rules that reading out (docs/MODEL.md, "The
    flying wing"). ``kp_v``, ``ki_v`` are throttle per m/s.

    Attributes
    ----------
    kp_h, ki_h : float, rad/m and rad/(m s)
        Altitude -> pitch (3.3.1: 5 and 0.5 deg/m).
    kp_theta, ki_theta : float, 1/s and 1/s^2
        Pitch -> pitch rate (3.3.1: 5 and 0.5).
    kp_q, ki_q : float, s and 1
        Pitch rate -> elevator (3.3.1 and 3.5.2: 1 and 0.1).
    kp_v, ki_v : float, s/m and 1/m
        Airspeed -> throttle (3.3.2: 5 and 0.5).
    kp_phi, ki_phi : float
        Bank -> roll rate, planar autopilot (3.3.3: 5 and 0.5).
    kp_p, ki_p : float
        Roll rate -> aileron, planar autopilot (3.3.3: 2 and 0.05).
    kp_gamma, ki_gamma : float
        Flight-path angle -> pitch rate (3.5.2: 5 and 0.5).
    kp_chi, ki_chi : float
        Course -> bank, spatial autopilot (3.5.3: 2.5 and 0.1).
    kp_phi3, ki_phi3, kp_p3, ki_p3 : float
        Bank and roll-rate loops of the spatial autopilot (3.5.3: 2.5, 0.1,
        2.5, 0.1).
    turn_per_bank : float
        ``k`` of Eq. 3.14, steady turn rate per bank angle (0.75), found at
        ``turn_per_bank_speed``.
    turn_per_bank_speed : float, m/s
        The airspeed Eq. 3.14 was found at (12 m/s, 3.3.4). At another held
        airspeed ``V`` the planar autopilot uses ``k * 12 / V``, the scaling of
        a coordinated turn (``psi' = g tan(phi) / V``); the airframe's own
        steady slopes at 10, 15 and 18 m/s are 0.88, 0.60 and 0.50 against
        0.90, 0.60 and 0.50 so scaled.
    actuator_tau : float, s
        Time constant of the first-order actuators of Eq. 3.15 in the spatial
        autopilot. The thesis writes ``k = 0.1``; read as a rate of 0.1/s the
        surfaces would take 10 s to move, against the short rise times of
        Figs. 3.13-3.14, so it is read as a 0.1 s time constant. The planar
        autopilot has no actuator model (3.4.1).
    pitch_max : float, rad
        Limit of the commanded pitch about trim (ours: 20 deg).
    rate_max : float, rad/s
        Limit of the commanded pitch and roll rates (ours: 60 deg/s).
    bank_max : float, rad
        Limit of the commanded bank (ours: 45 deg).
    gamma_max : float, rad
        Limit of the integrated flight-path angle demand (ours: 60 deg, above
        the 50 deg that the pitch-rate doublet of Fig. 3.13 asks for).
    chi_lead_max : float, rad
        How far the integrated course demand may run ahead of the course
        (ours: 45 deg); beyond it the demand waits for the aircraft.
    """

    kp_h: float = math.radians(5.0)
    ki_h: float = math.radians(0.5)
    kp_theta: float = 5.0
    ki_theta: float = 0.5
    kp_q: float = 1.0
    ki_q: float = 0.1
    kp_v: float = 5.0
    ki_v: float = 0.5
    kp_phi: float = 5.0
    ki_phi: float = 0.5
    kp_p: float = 2.0
    ki_p: float = 0.05
    kp_gamma: float = 5.0
    ki_gamma: float = 0.5
    kp_chi: float = 2.5
    ki_chi: float = 0.1
    kp_phi3: float = 2.5
    ki_phi3: float = 0.1
    kp_p3: float = 2.5
    ki_p3: float = 0.1
    turn_per_bank: float = 0.75
    actuator_tau: float = 0.1
    pitch_max: float = math.radians(20.0)
    rate_max: float = math.radians(60.0)
    bank_max: float = math.radians(45.0)
    gamma_max: float = math.radians(60.0)
    chi_lead_max: float = math.radians(45.0)
    turn_per_bank_speed: float = 12.0

    def params(self) -> GainsParams:
        """Every gain and limit by name: the record the compiled model reads."""
        return GainsParams(*(float(getattr(self, f.name)) for f in fields(self)))


#: The gains as the compiled model reads them (:meth:`Gains.params`).
GainsParams = namedtuple("GainsParams", [f.name for f in fields(Gains)])

__all__ = ["Gains", "GainsParams"]
