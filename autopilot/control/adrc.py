"""PD-ADRC (thesis chapter 3, as corrected in ERRATA §2, 16-18) for phi, theta, psi and Z.

Per channel (x1 the coordinate, x2 = x1_dot measured; Euler rates from T_Theta omega):

    PD    x2d = k2 [(x1d - x1) + Td (x1d_dot - x2)]            (limited to the rate limits)
    LESO  x2^' = x3^ + beta1 (x2 - x2^) + b0 u,  x3^' = beta2 (x2 - x2^),  beta = (2 w0, w0^2)
    LSEF  u = (k1 (x2d - x2^) - x3^) / b0

Inputs: u = U2, U3, U4 (N m) with b0 = 1/I (123, 123, 70.4); for Z the LESO input is the vertical
force U1 c_phi c_theta with b0 = 1/M_tot (ERRATA: b0 = c_phi c_theta / M_tot with u = U1), so x3^
absorbs -g and U1 = u / (c_phi c_theta). The LESO is fed the *achieved* input: either what the mixer
and battery allowed (ADRC_ESO_IN = 0) or the output of the controller's motor model, which also has
the rotors' 44 ms lag (ADRC_ESO_IN = 1, default). X/Y: the PIDx/PIDy of Fig. 3.2 (ERRATA §2).
Discretisation: :mod:`autopilot.control.eso` (ADRC_DISC).
"""
from __future__ import annotations

import math

from autopilot.control.cascade import CascadeBase, z_target
from autopilot.control.eso import LESO
from autopilot.control.common import wrap_pi


class PDADRC(CascadeBase):
    name = "ADRC"
    _xy_keys = ("ADRC_P_XY", "ADRC_I_XY", "ADRC_D_XY", "ADRC_IMAX_XY")

    def __init__(self, frame=None, params=None, **overrides):
        self.eso = [LESO(1, 1), LESO(1, 1), LESO(1, 1), LESO(1, 1)]  # phi, theta, psi, Z
        self.ztgt = [None]
        self._x2d = [0.0] * 4
        self._cc = 1.0
        self._bz = 1.0
        self._uprev = (0.0, 0.0, 0.0)
        self._uz_prev = 0.0
        super().__init__(frame, params, **overrides)

    def _configure(self):
        g = self.g
        m = int(g["ADRC_DISC"])
        self.k1 = (g["ADRC_K1_RP"], g["ADRC_K1_RP"], g["ADRC_K1_YAW"], g["ADRC_K1_Z"])
        self.k2 = (g["ADRC_K2_RP"], g["ADRC_K2_RP"], g["ADRC_K2_YAW"], g["ADRC_K2_Z"])
        self.td = (g["ADRC_TD_RP"], g["ADRC_TD_RP"], g["ADRC_TD_YAW"], g["ADRC_TD_Z"])
        w0 = (g["ADRC_W0_RP"], g["ADRC_W0_RP"], g["ADRC_W0_YAW"], g["ADRC_W0_Z"])
        b0 = [g["ADRC_B0_ROLL"], g["ADRC_B0_PITCH"], g["ADRC_B0_YAW"], self._b0z()]
        for k in range(4):
            self.eso[k].configure(w0[k], b0[k], m)
        self.rate_max = (g["CTRL_RATE_RP_MAX"], g["CTRL_RATE_RP_MAX"], g["CTRL_RATE_Y_MAX"], 1e9)
        self.eso_in = int(g["ADRC_ESO_IN"])

    def _b0z(self, m_tot=None):
        v = self.g["ADRC_B0_Z"]
        if v > 0.0:
            return v
        if m_tot is None:
            m_tot = self.frame.mass + self.g["CTRL_LOAD_MASS"]
        return 1.0 / m_tot

    # ---- resets --------------------------------------------------------------------------------
    def _reset_inner(self, est):
        phi, th, _ = est.euler.tolist()
        from autopilot.control.common import euler_rates

        rates = euler_rates(phi, th, *est.omega.tolist())
        vz = float(est.vel[2])
        x2 = (rates[0], rates[1], rates[2], vz)
        u = self._pending
        self._cc = max(math.cos(phi) * math.cos(th), 0.5)
        self._uprev = tuple(u[1:])
        self._uz_prev = u[0] * self._cc
        b0z = self._b0z(self.frame.mass + self._load_mass(est))
        self.eso[3].configure(self.eso[3].w0, b0z, self.eso[3].method)
        ins = (u[1], u[2], u[3], self._uz_prev)
        for k in range(4):
            # bumpless: x2^ = measured rate, x3^ = -b0 u_trim (refined in _bumpless at the first update)
            self.eso[k].reset(x2[k], -self.eso[k].b0 * ins[k])

    def _reset_z(self, est):
        self.ztgt = [None]

    def _transfer_z(self, other):
        self.ztgt = list(getattr(other, "ztgt", [None]))

    # ---- channels ------------------------------------------------------------------------------
    def _channel_x2d(self, k, e, de):
        x2d = self.k2[k] * (e + self.td[k] * de)
        m = self.rate_max[k]
        x2d = -m if x2d < -m else (m if x2d > m else x2d)
        self._x2d[k] = x2d
        return x2d

    def _vertical(self, z, vz, zd, vzd, azd, m_tot, phi, th, dt):
        esz = self.eso[3]
        b0 = self._b0z(m_tot)
        if b0 != esz.b0:
            esz.configure(esz.w0, b0, esz.method)
        self._bz = b0
        self._cc = max(math.cos(phi) * math.cos(th), 0.5)
        esz.step(vz, self._uz_prev, dt)
        zt, vt = z_target(self.ztgt, z, zd, vzd, dt, self.g["CTRL_LEASH"])
        x2d = self._channel_x2d(3, zt - z, vt - vz)
        u0 = self.k1[3] * (x2d - esz.x2) + azd
        fz = (u0 - esz.x3) / b0
        return max(fz, 0.0)

    def _thrust_attitude_mode(self, fz, phi, th):
        return fz / self._cc

    def _thrust_position_mode(self, U1f, fz, phi, th):
        return fz / self._cc

    def _attitude(self, phi, th, psi, dphi, dth, dpsi, phi_d, th_d, psi_d, yaw_rate, dt):
        x1 = (phi, th, psi)
        x2 = (dphi, dth, dpsi)
        e = (phi_d - phi, th_d - th, wrap_pi(psi_d - psi))
        de = (-dphi, -dth, yaw_rate - dpsi)
        up = self._uprev
        out = []
        for k in range(3):
            es = self.eso[k]
            es.step(x2[k], up[k], dt)
            x2d = self._channel_x2d(k, e[k], de[k])
            out.append((self.k1[k] * (x2d - es.x2) - es.x3) / es.b0)
        return out

    def _feedback(self, U, Ua, Um, phi, th):
        src = Um if self.eso_in == 1 else Ua
        self._uprev = (src[1], src[2], src[3])
        self._uz_prev = src[0] * self._cc

    def _bumpless(self, target, raw, phi, th):
        # choose x3^ so that this output equals ``target`` exactly (x2^ = measured rate already)
        for k in range(3):
            es = self.eso[k]
            es.x3 = self.k1[k] * (self._x2d[k] - es.x2) - es.b0 * target[k + 1]
        esz = self.eso[3]
        esz.x3 = self.k1[3] * (self._x2d[3] - esz.x2) - esz.b0 * target[0] * self._cc
        self._uprev = tuple(target[1:])
        self._uz_prev = target[0] * self._cc
        return target
