"""The controllers' section of the parameter table (:data:`CONTROL_PARAMS`) and :func:`gains`, which
reads the values a controller needs from any ``name -> value`` mapping (a :class:`ParamStore`, a
dict of overrides, or nothing for the defaults).

Gains are in SI and in the units of the law they multiply (docs/control.md): the PID's attitude gains
give torque (N m per rad, per rad s, per rad/s), the position gains acceleration (m/s^2 per m ...),
the PD-ADRC's k1, k2 are in 1/s and Td in s, omega_0 in rad/s, b0 in the channel's input gain.
The defaults come from ``slung_sitl/experiments/tuning.py`` (docs/control.md, "Tuning").
"""
from __future__ import annotations

import math

from mission.params import ParamDef

P = ParamDef

CONTROL_PARAMS: list[ParamDef] = [
    P("CTRL_TYPE", "int", 1, 0, 2, "", "Flight controller: 0 cascade PID (thesis ch. 1), 1 PD-ADRC (ch. 3), 2 LQR (slung-load model); switchable in flight (bumpless)"),
    P("SCHED_LOOP_RATE", "int", 500, 50, 1000, "Hz", "Controller rate, read at start (like ArduCopter); must divide the physics rate (sim.physics_hz, 500 Hz by default) and be a multiple of 50 Hz"),
    P("CTRL_LOAD_MASS", "float", 0.1, 0.0, 5.0, "kg", "Hanging load mass assumed when the estimate does not report it"),
    P("CTRL_ACC_MAX", "float", 6.0, 0.5, 20.0, "m/s/s", "Limit on the position loop's acceleration command (each axis)"),
    P("CTRL_LEASH", "float", 1.0, 0.1, 20.0, "m", "Velocity mode: the virtual target stays within this of the vehicle"),
    P("CTRL_RATE_RP_MAX", "float", 4.0, 0.5, 20.0, "rad/s", "Limit on the roll/pitch rate demand (ADRC x2d; PID: its implied (kp/kd) e)"),
    P("CTRL_RATE_Y_MAX", "float", 2.0, 0.2, 10.0, "rad/s", "Limit on the yaw rate demand (both controllers, as roll/pitch)"),
    P("CTRL_MOT_FF", "float", 0.0, 0.0, 1.0, "", "Fraction of the rotor-acceleration term J_TP R/(K_M eta N) dOmega/dt in the motor inverse"),
    # cascade PID: attitude (torque out), altitude and position (acceleration out)
    P("PID_P_ROLL", "float", 0.971, 0.0, 20.0, "N m/rad", "PID roll proportional gain"),
    P("PID_I_ROLL", "float", 0.902, 0.0, 50.0, "N m/rad/s", "PID roll integral gain"),
    P("PID_D_ROLL", "float", 0.131, 0.0, 5.0, "N m s/rad", "PID roll derivative gain (on the measured rate)"),
    P("PID_P_PITCH", "float", 0.971, 0.0, 20.0, "N m/rad", "PID pitch proportional gain"),
    P("PID_I_PITCH", "float", 0.902, 0.0, 50.0, "N m/rad/s", "PID pitch integral gain"),
    P("PID_D_PITCH", "float", 0.131, 0.0, 5.0, "N m s/rad", "PID pitch derivative gain (on the measured rate)"),
    P("PID_P_YAW", "float", 0.696, 0.0, 20.0, "N m/rad", "PID yaw proportional gain"),
    P("PID_I_YAW", "float", 0.869, 0.0, 50.0, "N m/rad/s", "PID yaw integral gain"),
    P("PID_D_YAW", "float", 0.044, 0.0, 5.0, "N m s/rad", "PID yaw derivative gain (on the measured rate)"),
    P("PID_IMAX_RP", "float", 0.15, 0.0, 2.0, "N m", "PID roll/pitch integrator limit"),
    P("PID_IMAX_YAW", "float", 0.1, 0.0, 2.0, "N m", "PID yaw integrator limit"),
    P("PID_P_Z", "float", 13.6, 0.0, 100.0, "1/s/s", "PID altitude proportional gain"),
    P("PID_I_Z", "float", 30.4, 0.0, 100.0, "1/s/s/s", "PID altitude integral gain"),
    P("PID_D_Z", "float", 4.45, 0.0, 50.0, "1/s", "PID altitude derivative gain (on the measured climb rate)"),
    P("PID_IMAX_Z", "float", 6.0, 0.0, 20.0, "m/s/s", "PID altitude integrator limit"),
    P("PID_P_XY", "float", 6.2, 0.0, 50.0, "1/s/s", "PID horizontal position proportional gain (PIDx, PIDy)"),
    P("PID_I_XY", "float", 0.217, 0.0, 50.0, "1/s/s/s", "PID horizontal position integral gain"),
    P("PID_D_XY", "float", 2.57, 0.0, 50.0, "1/s", "PID horizontal position derivative gain (on the measured velocity)"),
    P("PID_IMAX_XY", "float", 3.0, 0.0, 20.0, "m/s/s", "PID horizontal integrator limit"),
    # PD-ADRC (ERRATA §2): x2d = k2[(x1d - x1) + Td(x1d' - x2)], u = (k1(x2d - x2^) - x3^)/b0
    P("ADRC_K1_RP", "float", 12.2, 0.1, 500.0, "1/s", "PD-ADRC roll/pitch inner gain k1"),
    P("ADRC_K2_RP", "float", 2.84, 0.0, 200.0, "1/s", "PD-ADRC roll/pitch outer PD gain k2"),
    P("ADRC_TD_RP", "float", 0.0, 0.0, 5.0, "s", "PD-ADRC roll/pitch derivative time Td"),
    P("ADRC_W0_RP", "float", 28.9, 1.0, 2000.0, "rad/s", "PD-ADRC roll/pitch observer bandwidth omega_0"),
    P("ADRC_B0_ROLL", "float", 123.0, 1.0, 10000.0, "1/(kg m^2)", "PD-ADRC roll input gain b0 (1/I_XX)"),
    P("ADRC_B0_PITCH", "float", 123.0, 1.0, 10000.0, "1/(kg m^2)", "PD-ADRC pitch input gain b0 (1/I_YY)"),
    P("ADRC_K1_YAW", "float", 5.6, 0.1, 500.0, "1/s", "PD-ADRC yaw inner gain k1"),
    P("ADRC_K2_YAW", "float", 4.5, 0.0, 200.0, "1/s", "PD-ADRC yaw outer PD gain k2"),
    P("ADRC_TD_YAW", "float", 0.0, 0.0, 5.0, "s", "PD-ADRC yaw derivative time Td"),
    P("ADRC_W0_YAW", "float", 19.7, 1.0, 2000.0, "rad/s", "PD-ADRC yaw observer bandwidth omega_0"),
    P("ADRC_B0_YAW", "float", 70.4, 1.0, 10000.0, "1/(kg m^2)", "PD-ADRC yaw input gain b0 (1/I_ZZ)"),
    P("ADRC_K1_Z", "float", 4.79, 0.1, 500.0, "1/s", "PD-ADRC altitude inner gain k1"),
    P("ADRC_K2_Z", "float", 2.52, 0.0, 200.0, "1/s", "PD-ADRC altitude outer PD gain k2"),
    P("ADRC_TD_Z", "float", 0.0, 0.0, 5.0, "s", "PD-ADRC altitude derivative time Td"),
    P("ADRC_W0_Z", "float", 11.3, 0.5, 2000.0, "rad/s", "PD-ADRC altitude observer bandwidth omega_0"),
    P("ADRC_B0_Z", "float", 0.0, 0.0, 100.0, "1/kg", "PD-ADRC altitude b0 (0 = 1/M_tot from the masses, i.e. c_phi c_theta/M_tot with tilt compensation)"),
    P("ADRC_VFF", "float", 1.0, 0.0, 1.0, "", "PD-ADRC reference-rate feed-forward: x2d += ADRC_VFF * (reference climb rate / yaw rate)"),
    P("ADRC_DISC", "int", 1, 0, 1, "", "LESO discretisation: 0 forward Euler, 1 zero-order-hold exact"),
    P("ADRC_ESO_IN", "int", 1, 0, 1, "", "What the LESO is fed: 0 the saturated command, 1 the torque of the motor model (what the rotors deliver)"),
    P("ADRC_P_XY", "float", 4.31, 0.0, 50.0, "1/s/s", "PD-ADRC scheme's PIDx/PIDy proportional gain (Fig. 3.2)"),
    P("ADRC_I_XY", "float", 0.162, 0.0, 50.0, "1/s/s/s", "PD-ADRC scheme's PIDx/PIDy integral gain"),
    P("ADRC_D_XY", "float", 4.04, 0.0, 50.0, "1/s", "PD-ADRC scheme's PIDx/PIDy derivative gain"),
    P("ADRC_IMAX_XY", "float", 3.0, 0.0, 20.0, "m/s/s", "PD-ADRC scheme's horizontal integrator limit"),
    # LQR (autopilot/control/lqr.py): diagonal weights of the discrete LQR on the linearised slung-load model
    P("LQR_Q_POS", "float", 78.4, 0.0, 1e5, "1/m^2", "LQR weight on the horizontal position error"),
    P("LQR_Q_VEL", "float", 4.48, 0.0, 1e5, "s^2/m^2", "LQR weight on the horizontal velocity error"),
    P("LQR_Q_ANG", "float", 24.8, 0.0, 1e5, "1/rad^2", "LQR weight on the roll/pitch error (1 % of it on their rates)"),
    P("LQR_Q_SWING", "float", 16.4, 0.0, 1e5, "1/m^2", "LQR weight on the load's offset from the attachment point (a quarter on its rate)"),
    P("LQR_Q_INT", "float", 17.8, 0.0, 1e5, "1/(m s)^2", "LQR weight on the integral of the horizontal position error"),
    P("LQR_R_TORQUE", "float", 21.6, 1e-3, 1e5, "1/(N m)^2", "LQR weight on the roll/pitch/yaw torque"),
    P("LQR_Q_Z", "float", 60.0, 0.0, 1e5, "1/m^2", "LQR weight on the altitude error (input: vertical acceleration, weight 1)"),
    P("LQR_Q_VZ", "float", 9.08, 0.0, 1e5, "s^2/m^2", "LQR weight on the climb-rate error"),
    P("LQR_Q_IZ", "float", 19.8, 0.0, 1e5, "1/(m s)^2", "LQR weight on the integral of the altitude error"),
    P("LQR_Q_YAW", "float", 15.2, 0.0, 1e5, "1/rad^2", "LQR weight on the yaw error (1 % on its rate)"),
    P("LQR_Q_IYAW", "float", 13.7, 0.0, 1e5, "1/(rad s)^2", "LQR weight on the integral of the yaw error"),
    P("LQR_LOAD_MASS", "float", 0.617, 0.0, 5.0, "kg", "LQR design model's load mass (default: the full canister)"),
    P("LQR_IMAX", "float", 2.0, 0.0, 100.0, "m s", "LQR integrator limit (each)"),
    # sensors step (what the estimate differs from the truth by)
    P("SENS_GYRO_NOISE", "float", 0.005, 0.0, 1.0, "rad/s", "Gyro (body rate) white noise, standard deviation per tick"),
    P("SENS_GYRO_BIAS", "float", 0.002, 0.0, 0.5, "rad/s", "Gyro bias: standard deviation of a constant per-axis bias drawn at start"),
    P("SENS_ATT_NOISE", "float", 0.002, 0.0, 0.5, "rad", "Attitude estimate white noise, standard deviation"),
    P("SENS_POS_NOISE", "float", 0.01, 0.0, 5.0, "m", "Position estimate white noise, standard deviation"),
    P("SENS_VEL_NOISE", "float", 0.02, 0.0, 5.0, "m/s", "Velocity estimate white noise, standard deviation"),
    P("SENS_BATT_NOISE", "float", 0.02, 0.0, 1.0, "V", "Battery voltage measurement noise"),
    P("SENS_LATENCY", "int", 1, 0, 50, "ticks", "Estimate latency in control ticks"),
]


def _get(src, name: str) -> float:
    if src is not None:
        try:
            v = src.get(name) if hasattr(src, "get") else src[name]
        except KeyError:
            v = None
        if v is not None:
            return float(v)
    for d in CONTROL_PARAMS:
        if d.name == name:
            return float(d.default)
    if name == "ANGLE_MAX":
        return 3000.0
    raise KeyError(name)


def gains(src=None) -> dict[str, float]:
    """All controller values by parameter name (from ``src`` where given, else the defaults), plus
    ``ANGLE_MAX`` (cdeg, from the core table) as ``max_tilt`` in rad."""
    out = {d.name: _get(src, d.name) for d in CONTROL_PARAMS}
    out["max_tilt"] = math.radians(_get(src, "ANGLE_MAX") / 100.0)
    return out


def defaults() -> dict[str, float]:
    return gains(None)
