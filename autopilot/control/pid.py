"""Cascade PID (thesis chapter 1, with ERRATA 11/12 and §2).

Outer: PIDx, PIDy, PIDz on desired-minus-actual with derivative on the measured velocity
(u = kp e + ki int e + kd (Vd - V) + acc ff); f = M_tot (u + g e3); U1 = |f| and (phi_d, theta_d) from
f (ERRATA §2). With the X/Y loops off (attitude mode) U1 = M_tot (g + u_z)/(c_phi c_theta) (ERRATA 11).

Inner: one PID per Euler angle, errors desired - actual, derivative on the measured Euler rate
(T_Theta omega), output torque U2..U4 (N m):  U = kp e + I - kd x1_dot  (yaw: kd (psi_rate_d - psi_dot)).
Anti-windup: integrators clamped to +-IMAX and frozen while the mixer/battery could not deliver the
command in the direction the error pushes (conditional integration on the achieved command).

The step is ``autopilot.control.fast.update`` (kind 0); the attributes here are views of its state.
"""
from __future__ import annotations

from autopilot.control import fast as F
from autopilot.control.cascade import CascadeBase, _LoopView, _Num, _Vec


class CascadePID(CascadeBase):
    name = "PID"
    _kind = 0
    _xy_keys = ("PID_P_XY", "PID_I_XY", "PID_D_XY", "PID_IMAX_XY")

    kp = _Vec("_G", F.G_KP, 3)
    ki = _Vec("_G", F.G_KI, 3)
    kd = _Vec("_G", F.G_KD, 3)
    imax = _Vec("_G", F.G_IMAX, 3)
    i_att = _Vec("_S", F.S_IATT, 3, "l")
    sat_att = _Vec("_S", F.S_SATATT, 3, "il")
    sat_z = _Num("_S", F.S_SATZ, "i")
    _m_tot = _Num("_S", F.S_MTOT)

    def _init_channels(self):
        self.loop_z = _LoopView(self._S, self._G, F.S_LZ, F.G_LZ)
        self.loop_z.umax = self.loop_z.leash = 1.0

    def _configure(self):
        g = self.g
        self.kp = (g["PID_P_ROLL"], g["PID_P_PITCH"], g["PID_P_YAW"])
        self.ki = (g["PID_I_ROLL"], g["PID_I_PITCH"], g["PID_I_YAW"])
        self.kd = (g["PID_D_ROLL"], g["PID_D_PITCH"], g["PID_D_YAW"])
        self.imax = (g["PID_IMAX_RP"], g["PID_IMAX_RP"], g["PID_IMAX_YAW"])
        lz = self.loop_z
        lz.kp, lz.ki, lz.kd, lz.imax = g["PID_P_Z"], g["PID_I_Z"], g["PID_D_Z"], g["PID_IMAX_Z"]
        lz.umax, lz.leash = g["CTRL_ACC_MAX"], g["CTRL_LEASH"]

    # ---- resets --------------------------------------------------------------------------------
    def _reset_inner(self, est):
        self.i_att = [0.0, 0.0, 0.0]
        self.sat_att = [0, 0, 0]
        self.sat_z = 0

    def _reset_z(self, est):
        self.loop_z.reset()
        self.ztgt = [None]

    def _transfer_z(self, other):
        self.ztgt = list(getattr(other, "ztgt", [None]))
        self.loop_z.reset()
