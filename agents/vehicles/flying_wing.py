"""The 6-DoF flying wing with its autopilots, integrated by RK4 (thesis Ch. 3).

The aircraft (Eqs. 3.1-3.9, parameters of :mod:`desim.agents.vehicles.airframe`)
and the PI loops of :mod:`desim.agents.vehicles.autopilot` form one closed-loop
system of ordinary differential equations per UAV, which one compiled kernel
integrates with fourth-order Runge-Kutta steps of 0.01 s (3.4: "the 6 DoF UAV
equations along with the controller equations are solved simultaneously using
a fourth order Runge-Kutta integration scheme with a time step of 0.01
seconds"). The guidance (avoidance, homing) runs once per fleet tick, as with
the kinematic models; its command is held over the tick's RK4 sub-steps.

Frames. The aircraft is written in the thesis' north-east-down convention
(body x forward, z down, heading psi clockwise from north, altitude h up). The
fleet's frame has z up and heading counter-clockwise from +x; fleet x is north
and fleet y is west: ``pos = (x_N, -y_E, h)``, ``heading = -chi``.

The closed-loop state of one UAV (the fleet column ``fw_state``):

=====  ==========================================================
0-2    body velocities u, v, w (m/s)
3-5    body rates p, q, r (rad/s)
6-8    Euler angles phi, theta, psi (rad)
9-11   north, east, altitude (m)
12-14  surfaces delta_e, delta_a (rad) and throttle delta_T (spatial
       autopilot: actuator states; planar: last applied values)
15-21  PI integrator states (altitude or flight-path angle, pitch,
       pitch rate, airspeed, course, bank, roll rate)
22-23  integrated flight-path angle and course demands (spatial)
=====  ==========================================================

The reference column ``fw_ref`` holds the airspeed and altitude to hold, the
trim (angle of attack, elevator, throttle) at that airspeed, and the tick's
command: the bank angle (planar) or the flight-path and course rates
(spatial).
"""

from __future__ import annotations

import math

import numpy as np

from desim.agents.vehicles.airframe import Airframe, G, Trim, trim
from desim.agents.vehicles.autopilot import Gains
from desim.fleet import Fleet
from desim.jit import kernel

#: Length of a UAV's closed-loop state.
N_STATE = 24
#: Length of a UAV's reference row.
N_REF = 7
#: Autopilot codes of the kernel.
PLANAR, SPATIAL = 0, 1
#: RK4 step of 3.4, s.
SUBSTEP = 0.01

_G = G


@kernel
def _pi(kp, ki, e, integ, lo, hi):  # pragma: no cover - compiled
    """A PI block saturated to [lo, hi]: (output, integrator rate).

    The integrator stops while the output is saturated and the error would
    drive it further (conditional integration, our anti-windup choice).
    """
    u = kp * e + ki * integ
    if u > hi:
        return hi, (e if e < 0.0 else 0.0)
    if u < lo:
        return lo, (e if e > 0.0 else 0.0)
    return u, e


@kernel
def _wrap(a):  # pragma: no cover - compiled
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@kernel
def derivatives(x, ref, mode, A, K, out, applied):  # pragma: no cover - compiled
    """Time derivative of one UAV's closed-loop state (Eqs. 3.1-3.9, 3.15 and the loops).

    Parameters
    ----------
    x : ndarray, shape (N_STATE,)
        Closed-loop state (module notes).
    ref : ndarray, shape (N_REF,)
        Airspeed and altitude to hold, trim, and the command.
    mode : int
        ``PLANAR`` or ``SPATIAL``.
    A : AirframeParams
        :meth:`Airframe.params`: the airframe and its inertia coefficients.
    K : GainsParams
        :meth:`Gains.params`: the autopilot gains and limits.
    out : ndarray, shape (N_STATE,)
        Receives the derivative.
    applied : ndarray, shape (3,)
        Receives the elevator, aileron and throttle acting on the airframe.

    Notes
    -----
    The inertia coefficients are those of Stevens & Lewis (2003), the
    reference of 3.1: ``p' = G1 pq - G2 qr + G3 L + G4 N``, ``q' = G5 pr -
    G6 (p^2 - r^2) + M / Jy``, ``r' = G7 pq - G1 qr + G4 L + G8 N``. Eq. 3.4
    as printed has ``M`` where ``N`` belongs in the p and r equations, and
    ``G4`` / ``G6`` swapped in the q equation. Rate derivatives are scaled by
    ``c / 2V`` and ``b / 2V``.
    """
    # the airframe (Tables 3.1-3.2) and its inertia coefficients, by name
    mass, S, b, c = A.mass, A.S, A.b, A.c
    s_prop, rho, k_motor, c_prop = A.S_prop, A.rho, A.k_motor, A.C_prop
    CL0, CD0, Cm0, CLa = A.CL0, A.CD0, A.Cm0, A.CLa
    CDa, Cma, CLq, CDq = A.CDa, A.Cma, A.CLq, A.CDq
    Cmq, CLde, CDde, Cmde = A.Cmq, A.CLde, A.CDde, A.Cmde
    CY0, Cl0, Cn0, CYb = A.CY0, A.Cl0, A.Cn0, A.CYb
    Clb, Cnb, CYp, Clp = A.Clb, A.Cnb, A.CYp, A.Clp
    Cnp, CYr, Clr, Cnr = A.Cnp, A.CYr, A.Clr, A.Cnr
    CYda, Clda, Cnda, de_max = A.CYda, A.Clda, A.Cnda, A.elevator_max
    da_max, dt_min, dt_max = A.aileron_max, A.throttle_min, A.throttle_max
    g1, g2, g3, g4, g5, g6, g7, g8 = A.g1, A.g2, A.g3, A.g4, A.g5, A.g6, A.g7, A.g8
    inv_jy = A.inv_jy
    u, v, w = x[0], x[1], x[2]
    p, q, r = x[3], x[4], x[5]
    phi, theta, psi = x[6], x[7], x[8]
    v_ref, h_ref, a_trim, de_trim, dt_trim = ref[0], ref[1], ref[2], ref[3], ref[4]

    V = math.sqrt(u * u + v * v + w * w)
    alpha = math.atan2(w, u)
    beta = math.asin(v / V) if V > 0.0 else 0.0
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    # inertial velocity (Eq. 3.9), north-east-altitude
    vn = cth * cpsi * u + (sphi * sth * cpsi - cphi * spsi) * v + \
        (cphi * sth * cpsi + sphi * spsi) * w
    ve = cth * spsi * u + (sphi * sth * spsi + cphi * cpsi) * v + \
        (cphi * sth * spsi - sphi * cpsi) * w
    vh = sth * u - sphi * cth * v - cphi * cth * w

    # -- autopilot ----------------------------------------------------------
    rate_max = K.rate_max
    if mode == PLANAR:
        # altitude -> pitch -> pitch rate -> elevator (Fig. 3.2)
        pitch_max = K.pitch_max
        th_c, d_ih = _pi(K.kp_h, K.ki_h, h_ref - x[11], x[15], -pitch_max, pitch_max)
        th_c += a_trim
        q_c, d_ith = _pi(K.kp_theta, K.ki_theta, th_c - theta, x[16], -rate_max, rate_max)
        d_e, d_iq = _pi(K.kp_q, K.ki_q, q_c - q, x[17], -de_max - de_trim, de_max - de_trim)
        d_e += de_trim
        # bank -> roll rate -> aileron (Fig. 3.4); the bank command is ref[5]
        p_c, d_iphi = _pi(K.kp_phi, K.ki_phi, ref[5] - phi, x[20], -rate_max, rate_max)
        d_a, d_ip = _pi(K.kp_p, K.ki_p, p_c - p, x[21], -da_max, da_max)
        d_ichi = 0.0
        d_gref = 0.0
        d_cref = 0.0
    else:
        # flight-path angle -> pitch rate -> elevator (Fig. 3.11), gamma = theta - alpha
        q_c, d_ih = _pi(K.kp_gamma, K.ki_gamma, x[22] - (theta - alpha), x[15], -rate_max, rate_max)
        d_ith = 0.0
        d_e, d_iq = _pi(K.kp_q, K.ki_q, q_c - q, x[17], -de_max - de_trim, de_max - de_trim)
        d_e += de_trim
        # course -> bank -> roll rate -> aileron (Fig. 3.12)
        chi = math.atan2(ve, vn)
        bank_max = K.bank_max
        phi_c, d_ichi = _pi(K.kp_chi, K.ki_chi, _wrap(x[23] - chi), x[19], -bank_max, bank_max)
        p_c, d_iphi = _pi(K.kp_phi3, K.ki_phi3, phi_c - phi, x[20], -rate_max, rate_max)
        d_a, d_ip = _pi(K.kp_p3, K.ki_p3, p_c - p, x[21], -da_max, da_max)
        # integrated demands: flight-path angle within +-gamma_max, course within
        # chi_lead_max of the course
        d_gref = ref[5]
        gmax = K.gamma_max
        if (x[22] >= gmax and d_gref > 0.0) or (x[22] <= -gmax and d_gref < 0.0):
            d_gref = 0.0
        d_cref = ref[6]
        lead = _wrap(x[23] - chi)
        lmax = K.chi_lead_max
        if (lead >= lmax and d_cref > 0.0) or (lead <= -lmax and d_cref < 0.0):
            d_cref = 0.0
    # airspeed -> throttle (Fig. 3.3)
    d_t, d_iv = _pi(K.kp_v, K.ki_v, v_ref - V, x[18], dt_min - dt_trim, dt_max - dt_trim)
    d_t += dt_trim

    tau = K.actuator_tau
    if mode == SPATIAL and tau > 0.0:
        out[12] = (d_e - x[12]) / tau
        out[13] = (d_a - x[13]) / tau
        out[14] = (d_t - x[14]) / tau
        d_e, d_a, d_t = x[12], x[13], x[14]
    else:
        out[12] = 0.0
        out[13] = 0.0
        out[14] = 0.0
    out[15], out[16], out[17], out[18] = d_ih, d_ith, d_iq, d_iv
    out[19], out[20], out[21] = d_ichi, d_iphi, d_ip
    out[22], out[23] = d_gref, d_cref

    # -- forces and moments (Eqs. 3.2, 3.3, 3.5) ------------------------------
    ca, sa = math.cos(alpha), math.sin(alpha)
    qbar = 0.5 * rho * V * V * S
    cq = c / (2.0 * V) if V > 0.0 else 0.0
    bq = b / (2.0 * V) if V > 0.0 else 0.0
    cx = (-CD0 * ca + CL0 * sa) + (-CDa * ca + CLa * sa) * alpha + \
        (-CDq * ca + CLq * sa) * cq * q + (-CDde * ca + CLde * sa) * d_e
    cz = (-CD0 * sa - CL0 * ca) + (-CDa * sa - CLa * ca) * alpha + \
        (-CDq * sa - CLq * ca) * cq * q + (-CDde * sa - CLde * ca) * d_e
    cy = CY0 + CYb * beta + CYp * bq * p + CYr * bq * r + CYda * d_a
    fx = -mass * _G * sth + qbar * cx + \
        0.5 * rho * s_prop * (c_prop * (k_motor * d_t) ** 2 - V * V)
    fy = mass * _G * cth * sphi + qbar * cy
    fz = mass * _G * cth * cphi + qbar * cz
    L = qbar * b * (Cl0 + Clb * beta + Clp * bq * p + Clr * bq * r + Clda * d_a)
    M = qbar * c * (Cm0 + Cma * alpha + Cmq * cq * q + Cmde * d_e)
    N = qbar * b * (Cn0 + Cnb * beta + Cnp * bq * p + Cnr * bq * r + Cnda * d_a)
    applied[0], applied[1], applied[2] = d_e, d_a, d_t

    # -- equations of motion (Eqs. 3.1, 3.4, 3.8, 3.9) -----------------------
    out[0] = r * v - q * w + fx / mass
    out[1] = p * w - r * u + fy / mass
    out[2] = q * u - p * v + fz / mass
    out[3] = g1 * p * q - g2 * q * r + g3 * L + g4 * N
    out[4] = g5 * p * r - g6 * (p * p - r * r) + inv_jy * M
    out[5] = g7 * p * q - g1 * q * r + g4 * L + g8 * N
    out[6] = p + (q * sphi + r * cphi) * sth / cth
    out[7] = q * cphi - r * sphi
    out[8] = (q * sphi + r * cphi) / cth
    out[9] = vn
    out[10] = ve
    out[11] = vh


@kernel
def rk4_step(x, ref, mode, A, K, h, k1, k2, k3, k4, tmp, applied):  # pragma: no cover
    """One classical fourth-order Runge-Kutta step of ``h`` s, in place (compiled)."""
    n = x.size
    derivatives(x, ref, mode, A, K, k1, applied)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    derivatives(tmp, ref, mode, A, K, k2, applied)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    derivatives(tmp, ref, mode, A, K, k3, applied)
    for i in range(n):
        tmp[i] = x[i] + h * k3[i]
    derivatives(tmp, ref, mode, A, K, k4, applied)
    for i in range(n):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    x[8] = _wrap(x[8])
    x[6] = _wrap(x[6])
    x[23] = _wrap(x[23])


@kernel
def _advance(state, ref, pos, vel, heading, wmax, slots, accel, mode, A, K, dt,
             n_sub):  # pragma: no cover - compiled
    """Turn each slot's tick command into autopilot demands, integrate ``dt``, write back."""
    h = dt / n_sub
    n = state.shape[1]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    applied = np.empty(3)
    for k in range(slots.size):
        s = slots[k]
        x = state[s]
        rf = ref[s]
        vx, vy, vz = vel[s, 0], vel[s, 1], vel[s, 2]
        V = math.sqrt(vx * vx + vy * vy + vz * vz)
        a0, a1, a2 = accel[k, 0], accel[k, 1], accel[k, 2]
        if V > 0.0:
            u0, u1, u2 = vx / V, vy / V, vz / V
            au = a0 * u0 + a1 * u1 + a2 * u2
            a0, a1, a2 = a0 - au * u0, a1 - au * u1, a2 - au * u2  # the normal part
        chi = math.atan2(vy, vx)
        vxy = math.hypot(vx, vy)
        if mode == PLANAR:
            # lateral acceleration -> turn rate (limited) -> bank (Eq. 3.14)
            a_lat = -math.sin(chi) * a0 + math.cos(chi) * a1
            rate = a_lat / V if V > 0.0 else 0.0
            rate = min(max(rate, -wmax[s]), wmax[s])
            # Eq. 3.14 at the held airspeed; the fleet's turn rate is counter-clockwise,
            # the bank is NED
            bank = -rate / (K.turn_per_bank * K.turn_per_bank_speed / rf[0])
            rf[5] = min(max(bank, -K.bank_max), K.bank_max)
            rf[6] = 0.0
        else:
            amax = V * wmax[s]
            size = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            if size > amax:
                a0, a1, a2 = a0 * amax / size, a1 * amax / size, a2 * amax / size
            gam = math.atan2(vz, vxy)
            sg, cg = math.sin(gam), math.cos(gam)
            # flight-path rate: along the upward normal in the vertical plane of v
            g_rate = (-sg * math.cos(chi) * a0 - sg * math.sin(chi) * a1 + cg * a2) / V \
                if V > 0.0 else 0.0
            c_rate = (-math.sin(chi) * a0 + math.cos(chi) * a1) / (V * cg) \
                if V > 0.0 and cg > 0.0 else 0.0
            rf[5] = g_rate
            rf[6] = -c_rate  # NED course rate
        for _ in range(n_sub):
            rk4_step(x, rf, mode, A, K, h, k1, k2, k3, k4, tmp, applied)
        derivatives(x, rf, mode, A, K, k1, applied)
        if not (mode == SPATIAL and K.actuator_tau > 0.0):
            x[12], x[13], x[14] = applied[0], applied[1], applied[2]  # for the record
        pos[s, 0] = x[9]
        pos[s, 1] = -x[10]
        pos[s, 2] = x[11]
        vel[s, 0] = k1[9]
        vel[s, 1] = -k1[10]
        vel[s, 2] = k1[11]
        heading[s] = math.atan2(-k1[10], k1[9])


def level_state(speed: float, pos: np.ndarray, heading: float, t: Trim,
                gamma: float = 0.0) -> np.ndarray:
    """Closed-loop state of a UAV in trimmed flight at ``pos`` (fleet frame).

    Parameters
    ----------
    speed : float, m/s
    pos : array of 3, m
        Fleet-frame position (z is the altitude).
    heading : float, rad
        Fleet heading (counter-clockwise from +x).
    t : Trim
        The trim at ``speed``.
    gamma : float, rad
        Flight-path angle (0: level; the body is pitched by it on top of trim).
    """
    x = np.zeros(N_STATE)
    x[0] = speed * math.cos(t.alpha)
    x[2] = speed * math.sin(t.alpha)
    x[7] = t.alpha + gamma
    x[8] = -heading
    x[9], x[10], x[11] = pos[0], -pos[1], pos[2]
    x[12], x[13], x[14] = t.elevator, 0.0, t.throttle
    x[22] = gamma
    x[23] = -heading
    return x


class FlyingWing:
    """The Ch. 3 flying wing under a PI autopilot, as a fleet vehicle model.

    Parameters
    ----------
    autopilot : {"planar", "spatial"}
        ``planar`` (3.3): holds the altitude the UAV entered at and its
        airspeed and banks to turn (for RCA-2D and planar homing); ``spatial``
        (3.5): holds its airspeed and follows flight-path and course rate
        demands (for RCA-3D and homing in space).
    airframe : Airframe, optional
        Tables 3.1-3.2 by default.
    gains : Gains, optional
        The thesis' gains by default.
    substep : float, s
        RK4 step (0.01 s in 3.4); a tick is split into equal steps no longer
        than this.

    Notes
    -----
    A new UAV enters in trimmed level flight (Section 3.2) at its fleet
    ``speed``, which the velocity loop then holds; ``speed`` stays the held
    airspeed and ``vel`` is the inertial velocity of Eq. 3.16. The tick
    command is the acceleration the guidance asks for: its part normal to the
    velocity, limited by ``turn_rate_max`` as in the kinematic models, is
    turned into a bank demand (planar, Eq. 3.14) or into flight-path and
    course rate demands (spatial, 3.5.2-3.5.3) held over the tick.
    """

    def __init__(self, autopilot: str = "planar", airframe: Airframe | None = None,
                 gains: Gains | None = None, substep: float = SUBSTEP) -> None:
        if autopilot not in ("planar", "spatial"):
            raise ValueError(f"autopilot must be 'planar' or 'spatial', not {autopilot!r}")
        if not substep > 0:
            raise ValueError("substep must be positive")
        self.autopilot = autopilot
        self.name = "flying_wing2d" if autopilot == "planar" else "flying_wing3d"
        self.planar = autopilot == "planar"
        self.airframe = airframe or Airframe()
        self.gains = gains or Gains()
        self.substep = float(substep)
        self.airframe_params = self.airframe.params()
        self.gains_params = self.gains.params()
        self.code = PLANAR if autopilot == "planar" else SPATIAL  # the kernel's autopilot code
        self._trims: dict[float, Trim] = {}

    def trim(self, speed: float) -> Trim:
        """The level-flight trim at ``speed`` (m/s), computed once per speed."""
        t = self._trims.get(speed)
        if t is None:
            t = self._trims[speed] = trim(speed, self.airframe)
        return t

    def attach(self, fleet: Fleet) -> None:
        """Register the columns ``fw_state`` (closed-loop state), ``fw_ref`` and ``fw_ready``."""
        fleet.add_column("fw_state", (N_STATE,), np.float64, 0.0)
        fleet.add_column("fw_ref", (N_REF,), np.float64, 0.0)
        fleet.add_column("fw_ready", (), np.bool_, False)

    def _enter(self, fleet: Fleet, slots: np.ndarray) -> None:
        """Put newly spawned UAVs in trimmed flight along their fleet velocity."""
        for s in slots:
            V = float(fleet.speed[s])
            t = self.trim(V)
            vel = fleet.vel[s]
            gamma = math.atan2(vel[2], math.hypot(vel[0], vel[1]))
            fleet.fw_state[s] = level_state(V, fleet.pos[s], float(fleet.heading[s]), t, gamma)
            fleet.fw_ref[s] = (V, fleet.pos[s, 2], t.alpha, t.elevator, t.throttle, 0.0, 0.0)
            fleet.fw_ready[s] = True

    def sample(self, fleet: Fleet, slots: np.ndarray) -> dict[str, np.ndarray]:
        """Columns the state samples add for this model (``states.parquet``).

        ``airspeed`` (m/s, the actual one; ``speed`` is the one held),
        ``bank``, ``pitch``, ``alpha`` (rad; bank positive right wing down, as
        in the thesis), ``elevator``, ``aileron`` (rad) and ``throttle``
        acting on the airframe.
        """
        slots = np.ascontiguousarray(slots, dtype=np.int64)
        new = slots[~fleet.fw_ready[slots]]
        if new.size:  # entered since the last tick: the state its first step starts from
            self._enter(fleet, new)
        x = fleet.fw_state[slots]
        return {"airspeed": np.sqrt((x[:, :3] ** 2).sum(axis=1)), "bank": x[:, 6].copy(),
                "pitch": x[:, 7].copy(), "alpha": np.arctan2(x[:, 2], x[:, 0]),
                "elevator": x[:, 12].copy(), "aileron": x[:, 13].copy(),
                "throttle": x[:, 14].copy()}

    def step(self, fleet: Fleet, slots: np.ndarray, accel: np.ndarray, dt: float) -> None:
        """Integrate ``slots`` over ``dt`` s under the commanded ``accel`` (m/s^2)."""
        slots = np.ascontiguousarray(slots, dtype=np.int64)
        new = slots[~fleet.fw_ready[slots]]
        if new.size:
            self._enter(fleet, new)
        n_sub = max(1, math.ceil(dt / self.substep - 1e-9))
        _advance(fleet.fw_state, fleet.fw_ref, fleet.pos, fleet.vel, fleet.heading,
                 fleet.turn_rate_max, slots, np.ascontiguousarray(accel, dtype=np.float64),
                 self.code, self.airframe_params, self.gains_params, float(dt), n_sub)


class FlyingWing2D(FlyingWing):
    """:class:`FlyingWing` with the planar autopilot (3.3)."""

    planar = True

    def __init__(self, **kw) -> None:
        super().__init__("planar", **kw)


class FlyingWing3D(FlyingWing):
    """:class:`FlyingWing` with the spatial autopilot (3.5)."""

    planar = False

    def __init__(self, **kw) -> None:
        super().__init__("spatial", **kw)


__all__ = ["N_REF", "N_STATE", "PLANAR", "SPATIAL", "SUBSTEP", "FlyingWing", "FlyingWing2D",
           "FlyingWing3D", "derivatives", "level_state", "rk4_step"]
