"""What the cascade PID and the PD-ADRC have in common around their inner loops: reading the
estimate, the set-point modes (position, velocity, attitude; yaw hold/angle/rate), the PIDx/PIDy
position loop (ERRATA §2), the mixer with saturation and the motor inverse, the bookkeeping of the
achieved command, and bumpless transfer.

A subclass provides ``_vertical`` (the Z channel -> U1 or the vertical force) and ``_attitude``
(-> U2, U3, U4), ``_feedback`` (what the saturation left of the command) and ``_bumpless``.
"""
from __future__ import annotations

import math

import numpy as np

from autopilot.control import params as cparams
from autopilot.control.base import ControlOutput, Estimate, Setpoint
from autopilot.control.common import (Frame, MotorModel, PositionLoop, attitude_from_force,
                                      euler_rates, limit_tilt, mixer_forward, mixer_saturating,
                                      motor_speed, motor_voltage, wrap_pi)


class CascadeBase:
    name = "base"
    _xy_keys = ("PID_P_XY", "PID_I_XY", "PID_D_XY", "PID_IMAX_XY")

    def __init__(self, frame: Frame | None = None, params=None, **overrides):
        self.frame = frame or Frame.from_plant()
        src = dict(cparams.gains(params))
        src.update(overrides)
        self.g: dict[str, float] = src
        self.loop_x = PositionLoop(0, 0, 0, 0, 1, 1)
        self.loop_y = PositionLoop(0, 0, 0, 0, 1, 1)
        self.motor = MotorModel(self.frame, self.frame.hover_speed(self.frame.mass + self.frame.canister_mass))
        self._om_prev = [0.0] * 4
        self.yaw_tgt: float | None = None
        self.last_U = (0.0, 0.0, 0.0, 0.0)       # commanded
        self.last_Ua = (0.0, 0.0, 0.0, 0.0)      # achieved (after mixer / voltage saturation)
        self.last_volts = (0.0, 0.0, 0.0, 0.0)
        self._pending: tuple | None = None       # U to match at the next update (bumpless)
        self._sat_xy = (0, 0)
        self._started = False
        self.configure({})

    # ---- parameters ----------------------------------------------------------------------------
    def configure(self, changes: dict) -> None:
        """Apply parameter changes (names as in CONTROL_PARAMS) in flight."""
        self.g.update({k: float(v) for k, v in changes.items()})
        g = self.g
        kp, ki, kd, im = (g[k] for k in self._xy_keys)
        for lp in (self.loop_x, self.loop_y):
            lp.kp, lp.ki, lp.kd, lp.imax = kp, ki, kd, im
            lp.umax, lp.leash = g["CTRL_ACC_MAX"], g["CTRL_LEASH"]
        self._configure()

    def _configure(self) -> None:
        pass

    # ---- interface -----------------------------------------------------------------------------
    def reset(self, est: Estimate, u_init=None, outer: "CascadeBase | None" = None) -> None:
        """Bumpless start from ``est``: integrators/observers are set so that the first output equals
        ``u_init`` (U1..U4; default: hover trim of the current mass, zero torques). ``outer`` (another
        controller) hands over the position-loop integrators, virtual targets and yaw target."""
        m_tot = self.frame.mass + self._load_mass(est)
        if u_init is None:
            c = max(math.cos(est.euler[0]) * math.cos(est.euler[1]), 0.5)
            u_init = (m_tot * self.frame.g / c, 0.0, 0.0, 0.0)
        self._pending = tuple(float(u) for u in u_init)
        if outer is not None:
            self.loop_x.transfer_from(outer.loop_x)
            self.loop_y.transfer_from(outer.loop_y)
            self.yaw_tgt = outer.yaw_tgt
            self.motor.set(outer.motor.om)
            self._transfer_z(outer)
        else:
            self.loop_x.reset()
            self.loop_y.reset()
            self.yaw_tgt = float(est.euler[2])
            rs = getattr(est, "rotor_speeds", None)
            if rs is not None:
                self.motor.set(rs)
            else:
                w2 = _mix_nominal(self.frame, *self._pending)
                self.motor.set([math.sqrt(w) for w in w2])
            self._reset_z(est)
        self._reset_inner(est)
        self.last_U = self.last_Ua = self._pending
        self._started = True

    def update(self, est: Estimate, sp: Setpoint, dt: float) -> ControlOutput:
        if not self._started:
            self.reset(est)
        fr, g = self.frame, self.g
        x, y, z = est.pos.tolist()
        vx, vy, vz = est.vel.tolist()
        phi, th, psi = est.euler.tolist()
        p, q, r = est.omega.tolist()
        m_tot = fr.mass + self._load_mass(est)
        vbus = est.battery_voltage
        dphi, dth, dpsi = euler_rates(phi, th, p, q, r)
        max_tilt = sp.max_tilt if sp.max_tilt is not None else g["max_tilt"]

        # yaw target: angle, rate (integrated) or hold
        if self.yaw_tgt is None:
            self.yaw_tgt = psi
        yaw_rate = sp.yaw_rate or 0.0
        if sp.yaw is not None:
            self.yaw_tgt = float(sp.yaw)
        elif sp.yaw_rate is not None:
            self.yaw_tgt = wrap_pi(self.yaw_tgt + yaw_rate * dt)
        psi_d = self.yaw_tgt

        pos, vel, acc = sp.pos, sp.vel, sp.acc
        zd = None if pos is None else float(pos[2])
        vzd = None if vel is None else float(vel[2])
        azd = 0.0 if acc is None else float(acc[2])

        # vertical channel first (PID: acceleration command; ADRC: vertical force incl. disturbance)
        fz = self._vertical(z, vz, zd, vzd, azd, m_tot, phi, th, dt)

        if sp.attitude is not None:
            phi_d, th_d = limit_tilt(float(sp.attitude[0]), float(sp.attitude[1]), max_tilt)
            U1 = self._thrust_attitude_mode(fz, phi, th)
            tilt_sat = False
            self.loop_x.active = self.loop_y.active = False
        else:
            sx, sy = self._sat_xy
            ux = self.loop_x.update(x, vx, None if pos is None else float(pos[0]),
                                    None if vel is None else float(vel[0]),
                                    0.0 if acc is None else float(acc[0]), dt, sx)
            uy = self.loop_y.update(y, vy, None if pos is None else float(pos[1]),
                                    None if vel is None else float(vel[1]),
                                    0.0 if acc is None else float(acc[1]), dt, sy)
            fx, fy = m_tot * ux, m_tot * uy
            U1f, phi_d, th_d = attitude_from_force(fx, fy, fz, psi_d, max_tilt)
            h2 = fx * fx + fy * fy
            tilt_sat = h2 > 0.0 and h2 > (fz * math.tan(max_tilt)) ** 2 * (1 + 1e-9)
            self._sat_xy = ((1 if ux > 0 else -1) if tilt_sat else 0, (1 if uy > 0 else -1) if tilt_sat else 0)
            U1 = self._thrust_position_mode(U1f, fz, phi, th)

        U2, U3, U4 = self._attitude(phi, th, psi, dphi, dth, dpsi, phi_d, th_d, psi_d, yaw_rate, dt)
        if self._pending is not None:
            U1, U2, U3, U4 = self._bumpless(self._pending, (U1, U2, U3, U4), phi, th)
            self._pending = None

        # mixer (attitude priority) inside what the battery allows, then the motor inverse
        wmax = motor_speed(fr, vbus)
        w2 = mixer_saturating(fr, U1, U2, U3, U4, wmax * wmax)
        oms = [math.sqrt(w) for w in w2]
        ff = g["CTRL_MOT_FF"]
        volts = []
        for i in range(4):
            dom = ff * (oms[i] - self._om_prev[i]) / dt if ff > 0.0 else 0.0
            v = motor_voltage(fr, oms[i], dom)
            volts.append(0.0 if v < 0.0 else (vbus if v > vbus else v))
        self._om_prev = oms
        Ua = mixer_forward(fr, *w2)
        U_before = self.motor.U()
        self.motor.step(volts, dt)
        U_after = self.motor.U()
        Um = tuple(0.5 * (a + b) for a, b in zip(U_before, U_after))
        self._feedback((U1, U2, U3, U4), Ua, Um, phi, th)
        self.last_U, self.last_Ua, self.last_volts = (U1, U2, U3, U4), Ua, volts
        return ControlOutput(np.array(volts), np.array((U1, U2, U3, U4)), np.array((phi_d, th_d, psi_d)))

    # ---- helpers -------------------------------------------------------------------------------
    def _load_mass(self, est: Estimate) -> float:
        m = est.payload_mass
        return self.g["CTRL_LOAD_MASS"] if m is None else float(m)

    def _thrust_attitude_mode(self, fz, phi, th):
        c = math.cos(phi) * math.cos(th)
        return fz / max(c, 0.5)

    def _thrust_position_mode(self, U1f, fz, phi, th):
        return U1f

    # subclass hooks
    def _reset_inner(self, est): ...
    def _reset_z(self, est): ...
    def _transfer_z(self, other): ...
    def _vertical(self, z, vz, zd, vzd, azd, m_tot, phi, th, dt) -> float: ...
    def _attitude(self, phi, th, psi, dphi, dth, dpsi, phi_d, th_d, psi_d, yaw_rate, dt): ...
    def _feedback(self, U, Ua, Um, phi, th): ...
    def _bumpless(self, target, raw, phi, th): return target


def _mix_nominal(fr: Frame, U1, U2, U3, U4):
    from autopilot.control.common import mixer_inverse

    return mixer_inverse(fr, U1, U2, U3, U4)


def z_target(state: list, z: float, zd, vzd, dt: float, leash: float):
    """Virtual altitude target for climb-rate mode (``zd`` None); ``state`` = [target or None]."""
    if zd is not None:
        state[0] = None
        return zd, (0.0 if vzd is None else vzd)
    vzd = 0.0 if vzd is None else vzd
    t = z if state[0] is None else state[0]
    t += vzd * dt
    t = min(max(t, z - leash), z + leash)
    state[0] = t
    return t, vzd
