"""The one table of the onboard log's messages: name, type number, fields (ArduPilot's format
characters, units, multipliers), when each is written; it generates ``docs/logs.md``
(``slung-sitl logs --markdown docs/logs.md``; a test compares them).

Names, fields, formats, units and multipliers are ArduPilot's (``libraries/AP_Logger/LogStructure.h``,
``AP_AHRS``, ``AP_GPS``, ``AP_InertialSensor``, ``AP_Baro``, ``AP_BattMonitor``, ``AC_AttitudeControl``,
``AP_NavEKF3``, ``ArduCopter/Log.cpp``) wherever this vehicle has the quantity; a field it does not have
is written NaN (floats) or 0 (integers) and says so. ``SLNG``, ``WCUR``, ``ADRC``, ``LQRI`` and ``PIDI``
are this vehicle's own. What each field holds is :mod:`gcs_bridge.dataflash.fields`'s.

Rates are ArduCopter 4.5's with the default LOG_BITMASK (``ArduCopter/Copter.cpp``'s scheduler:
``ten_hz_logging_loop``, ``twentyfive_hz_logging``, the 10 Hz ``update_altitude`` and
``update_batt_compass``, the GPS at its 5 Hz): 10 Hz for most, IMU 25 Hz, GPS 5 Hz. ArduCopter's
ATTITUDE_FAST / IMU_FAST log at its loop rate; here at the navigation rate (50 Hz), the fastest the
vehicle sees its state (the controller's 500 Hz ticks run inside one compiled call).
"""
from __future__ import annotations

from gcs_bridge.dataflash.format import FMT, Field as F, MessageType

# ArduCopter's LOG_BITMASK bits (ArduCopter/defines.h), and its default (ArduCopter/config.h)
BITS = {
    "ATTITUDE_FAST": 1 << 0, "ATTITUDE_MED": 1 << 1, "GPS": 1 << 2, "PM": 1 << 3, "CTUN": 1 << 4,
    "NTUN": 1 << 5, "RCIN": 1 << 6, "IMU": 1 << 7, "CMD": 1 << 8, "CURRENT": 1 << 9, "RCOUT": 1 << 10,
    "OPTFLOW": 1 << 11, "PID": 1 << 12, "COMPASS": 1 << 13, "CAMERA": 1 << 15, "MOTBATT": 1 << 17,
    "IMU_FAST": 1 << 18, "IMU_RAW": 1 << 19,
}
DEFAULT_LOG_BITMASK = (BITS["ATTITUDE_MED"] | BITS["GPS"] | BITS["PM"] | BITS["CTUN"] | BITS["NTUN"]
                       | BITS["RCIN"] | BITS["IMU"] | BITS["CMD"] | BITS["CURRENT"] | BITS["RCOUT"]
                       | BITS["OPTFLOW"] | BITS["COMPASS"] | BITS["CAMERA"] | BITS["MOTBATT"])   # 176126

T = F("TimeUS", "Q", "s", "F", "simulation time since boot")
EVENT = "when it happens"
START = "at the start of the log"


def _xyz(prefix: str, fmt: str, unit: str, mult: str, doc: str, axes="XYZ"):
    return tuple(F(f"{prefix}{a}", fmt, unit, mult, f"{doc} ({a})") for a in axes)


def _psc(axis: str, name: str) -> MessageType:
    a = axis
    return (name, (
        T, F(f"TP{a}", "f", "m", "0", f"target position, the input-shaped reference the controller tracks ({a}, from the EKF origin)"),
        F(f"P{a}", "f", "m", "0", f"estimated position ({a}, from the EKF origin)"),
        F(f"DV{a}", "f", "n", "0", f"desired velocity: the speed-limited target's ({a})"),
        F(f"TV{a}", "f", "n", "0", f"target velocity: the reference's, fed forward to the controller ({a})"),
        F(f"V{a}", "f", "n", "0", f"estimated velocity ({a})"),
        F(f"DA{a}", "f", "o", "0", "desired acceleration: not computed here (NaN)"),
        F(f"TA{a}", "f", "o", "0", "target acceleration: not computed here (NaN)"),
        F(f"A{a}", "f", "o", "0", f"acceleration measured by the IMU, in the world frame, gravity removed ({a})")),
        f"position controller, {'North East Down'.split()['NED'.index(a)]} axis", "NTUN", "10 Hz while armed")


_RC = tuple(F(f"C{i}", "H", "Y", "-", f"channel {i}") for i in range(1, 15))

# (name, fields, doc, bit, rate); the type numbers follow in this order (FMT is 128)
_TABLE = [
    # ---- the self-description and the events (always written while a log is open) ----
    ("UNIT", (T, F("Id", "b", doc="character referenced by FMTU"), F("Label", "Z", doc="unit (SI where available)")),
     "a unit character", "", START),
    ("FMTU", (T, F("FmtType", "B", doc="message type"), F("UnitIds", "N", doc="a unit character per field"),
              F("MultIds", "N", doc="a multiplier character per field")),
     "units and multipliers of a message type's fields", "", START),
    ("MULT", (T, F("Id", "b", doc="character referenced by FMTU"), F("Mult", "d", doc="multiplier")),
     "a multiplier character", "", START),
    ("PARM", (T, F("Name", "N", doc="parameter name"), F("Value", "f", doc="value"),
              F("Default", "f", doc="default value")),
     "a parameter: every one at the start of the log, then each change", "", f"{START}; {EVENT}"),
    ("MSG", (T, F("Message", "Z", doc="text")),
     "a text: the firmware and frame at the start, then every STATUSTEXT the vehicle sends", "", f"{START}; {EVENT}"),
    ("MODE", (T, F("Mode", "M", doc="flight mode number (ArduCopter's)"), F("ModeNum", "B", doc="alias of Mode"),
              F("Rsn", "B", doc="reason (ModeReason; 0 unknown: not recorded here)")),
     "the flight mode: at the start of the log and each change", "", f"{START}; {EVENT}"),
    ("EV", (T, F("Id", "B", doc="event (LogEvent): 10 armed, 11 disarmed, 18 land complete, 28 not landed, 25 set home")),
     "an event", "", EVENT),
    ("ERR", (T, F("Subsys", "B", doc="subsystem (LogErrorSubsystem): 6 battery failsafe, 8 GCS failsafe, 9 fence, 12 crash check"),
             F("ECode", "B", doc="code: 1 occurred, 0 resolved")),
     "an error or failsafe", "", EVENT),
    ("CMD", (T, F("CTot", "H", doc="mission items, home included"), F("CNum", "H", doc="this item's number"),
             F("CId", "H", doc="MAV_CMD"), F("Prm1", "f", doc="param 1"), F("Prm2", "f", doc="param 2"),
             F("Prm3", "f", doc="param 3"), F("Prm4", "f", doc="param 4"),
             F("Lat", "L", "D", "G", doc="latitude (or local x)"), F("Lng", "L", "U", "G", doc="longitude (or local y)"),
             F("Alt", "f", "m", "0", doc="altitude"), F("Frame", "B", doc="MAV_FRAME")),
     "a mission item: the whole mission at the start of the log and after an upload, then each item as it starts",
     "CMD", f"{START}; {EVENT}"),
    ("ORGN", (T, F("Type", "B", "#", doc="0 EKF origin, 1 home"), F("Lat", "L", "D", "G", doc="latitude"),
              F("Lng", "L", "U", "G", doc="longitude"), F("Alt", "e", "m", "B", doc="altitude AMSL")),
     "the EKF origin and home", "", f"{START}; when home is set"),
    # ---- the periodic messages ----
    ("ATT", (T, F("DesRoll", "f", "d", "0", "desired roll (the controller's attitude demand)"),
             F("Roll", "f", "d", "0", "estimated roll"),
             F("DesPitch", "f", "d", "0", "desired pitch"), F("Pitch", "f", "d", "0", "estimated pitch"),
             F("DesYaw", "f", "h", "0", "desired yaw (heading)"), F("Yaw", "f", "h", "0", "estimated yaw (heading)"),
             F("AEKF", "B", doc="active estimator (3: EKF3)")),
     "attitude (NED/FRD Euler angles as ArduPilot's)", "ATTITUDE_MED", "10 Hz while armed (ATTITUDE_FAST: 50 Hz)"),
    ("RATE", (T, F("RDes", "f", "k", "?", "desired roll rate (PD-ADRC's rate demand; NaN for the others)"),
              F("R", "f", "k", "?", "roll rate (gyro)"), F("ROut", "f", "T", "0", "roll torque commanded (N m; ArduPilot: normalised)"),
              F("PDes", "f", "k", "?", "desired pitch rate"), F("P", "f", "k", "?", "pitch rate"),
              F("POut", "f", "T", "0", "pitch torque commanded"),
              F("YDes", "f", "k", "?", "desired yaw rate"), F("Y", "f", "k", "?", "yaw rate"),
              F("YOut", "f", "T", "0", "yaw torque commanded"),
              F("ADes", "f", "o", "B", "desired vertical acceleration: not computed here (NaN)"),
              F("A", "f", "o", "B", "vertical acceleration, up (IMU, world frame, gravity removed)"),
              F("AOut", "f", "-", "-", "throttle (mean motor voltage / battery voltage)"),
              F("AOutSlew", "f", "-", "-", "throttle slew rate: not computed here (NaN)")),
     "body rates (FRD) and the controller's outputs", "ATTITUDE_MED", "10 Hz while armed (ATTITUDE_FAST: 50 Hz)"),
    ("CTUN", (T, F("ThI", "f", doc="throttle in (= ThO: no pilot throttle)"), F("ABst", "f", doc="angle boost (0)"),
              F("ThO", "f", doc="throttle out (mean motor voltage / battery voltage)"),
              F("ThH", "f", doc="hover throttle: not estimated here (NaN)"),
              F("DAlt", "f", "m", "0", "desired altitude above home (the reference)"),
              F("Alt", "f", "m", "0", "estimated altitude above home"), F("BAlt", "e", "m", "B", "barometric altitude above home"),
              F("DSAlt", "f", "m", "0", "desired rangefinder altitude: no surface tracking (NaN)"),
              F("SAlt", "f", "m", "0", "rangefinder distance to the ground or water (NaN out of range)"),
              F("TAlt", "f", "m", "0", "terrain height under the quad above home"),
              F("DCRt", "h", "n", "B", "desired climb rate (the reference's)"), F("CRt", "h", "n", "B", "climb rate")),
     "altitude and throttle", "CTUN", "10 Hz while armed"),
    _psc("N", "PSCN"), _psc("E", "PSCE"), _psc("D", "PSCD"),
    ("POS", (T, F("Lat", "L", "D", "G", "estimated latitude"), F("Lng", "L", "U", "G", "estimated longitude"),
             F("Alt", "f", "m", "0", "altitude AMSL"), F("RelHomeAlt", "f", "m", "0", "altitude above home"),
             F("RelOriginAlt", "f", "m", "0", "altitude above the EKF origin")),
     "the estimated position", "", "10 Hz while armed (ATTITUDE_FAST: 25 Hz)"),
    ("XKF1", (T, F("C", "B", "#", doc="core (0)"), F("Roll", "c", "d", "B", "estimated roll"),
              F("Pitch", "c", "d", "B", "estimated pitch"), F("Yaw", "C", "h", "B", "estimated yaw"),
              F("VN", "f", "n", "0", "velocity North"), F("VE", "f", "n", "0", "velocity East"),
              F("VD", "f", "n", "0", "velocity Down"), F("dPD", "f", "n", "0", "derivative of the down position (= VD)"),
              F("PN", "f", "m", "0", "position North of the EKF origin"), F("PE", "f", "m", "0", "position East"),
              F("PD", "f", "m", "0", "position Down"),
              F("GX", "c", "k", "B", "gyro bias X: not estimated here (0)"), F("GY", "c", "k", "B", "gyro bias Y (0)"),
              F("GZ", "c", "k", "B", "gyro bias Z (0)"), F("OH", "e", "m", "B", "height of the origin AMSL")),
     "the estimator's outputs (the sensors step: noisy, biased, delayed truth)", "", "10 Hz while armed (ATTITUDE_FAST: 25 Hz)"),
    ("GPS", (T, F("I", "B", "#", doc="instance (0)"), F("Status", "B", doc="fix: 3 = 3D once the GPS is healthy, else 1"),
             F("GMS", "I", "s", "C", "time of the GPS week (0: no epoch given)"), F("GWk", "H", doc="GPS week (0: no epoch given)"),
             F("NSats", "B", "S", "0", "satellites"), F("HDop", "c", "-", "B", "horizontal dilution"),
             F("Lat", "L", "D", "G", "latitude"), F("Lng", "L", "U", "G", "longitude"), F("Alt", "e", "m", "B", "altitude AMSL"),
             F("Spd", "f", "n", "0", "ground speed"), F("GCrs", "f", "h", "0", "ground course (0 when too slow)"),
             F("VZ", "f", "n", "0", "vertical speed, down"), F("Yaw", "f", "h", "0", "GPS yaw: none (0)"),
             F("U", "B", doc="in use (1)")),
     "the position fix (the estimate, as GPS_RAW_INT sends it)", "GPS", "5 Hz while armed"),
    ("IMU", (T, F("I", "B", "#", doc="instance (0)")) + _xyz("Gyr", "f", "E", "0", "rate gyro, FRD")
     + _xyz("Acc", "f", "o", "0", "accelerometer (specific force), FRD")
     + (F("EG", "I", doc="gyro errors (0)"), F("EA", "I", doc="accelerometer errors (0)"),
        F("T", "f", "O", "0", "temperature"), F("GH", "B", doc="gyro healthy"), F("AH", "B", doc="accelerometer healthy"),
        F("GHz", "H", "z", "0", "gyro rate (the loop rate)"), F("AHz", "H", "z", "0", "accelerometer rate")),
     "the inertial sensors", "IMU", "25 Hz while armed (IMU_FAST: 50 Hz)"),
    ("BARO", (T, F("I", "B", "#", doc="instance (0)"), F("Alt", "f", "m", "0", "altitude above home"),
              F("Press", "f", "P", "0", "pressure (ISA at the altitude AMSL)"), F("Temp", "c", "O", "B", "temperature"),
              F("CRt", "f", "n", "0", "climb rate"), F("SMS", "I", "s", "C", "time of the sample"),
              F("Offset", "f", "m", "0", "offset (0)"), F("GndTemp", "f", "O", "0", "ground temperature"),
              F("Health", "B", doc="healthy (1)")),
     "the barometer (the estimate's altitude)", "IMU", "10 Hz while armed"),
    ("BAT", (T, F("Instance", "B", "#", doc="battery (0)"), F("Volt", "f", "v", "0", "terminal voltage"),
             F("VoltR", "f", "v", "0", "resting voltage (terminal + current x internal resistance)"),
             F("Curr", "f", "A", "0", "current"), F("CurrTot", "f", "i", "!", "charge drawn"),
             F("EnrgTot", "f", "J", "/", "energy drawn"), F("Temp", "c", "O", "?", "temperature"),
             F("Res", "f", "w", "0", "internal resistance (the battery model's)")),
     "the battery", "CURRENT", "10 Hz while armed"),
    ("MOTB", (T, F("LiftMax", "f", doc="lift compensation gain (1: none)"),
              F("BatVolt", "f", doc="battery voltage / full-charge voltage"), F("ThLimit", "f", doc="throttle limit (1)"),
              F("ThrAvMx", "f", doc="average throttle limit (1)"), F("FailFlags", "B", doc="2: motors balanced")),
     "the motor mixer's battery compensation", "MOTBATT", "10 Hz while armed"),
    ("RCIN", (T,) + tuple(F(f.label, f.fmt, f.unit, f.mult, f"{f.doc} input (0: no RC receiver)") for f in _RC),
     "RC inputs (there is no RC receiver: 0)", "RCIN", "10 Hz while armed"),
    ("RCOU", (T,) + tuple(F(f.label, f.fmt, f.unit, f.mult, f"{f.doc} output (motors on 1-4, ArduPilot's order; 0 unused)") for f in _RC),
     "servo outputs (SERVO_OUTPUT_RAW's)", "RCOUT", "10 Hz while armed"),
    ("DSF", (T, F("Dp", "I", doc="blocks of data dropped (the writer fell behind)"), F("Blk", "H", doc="blocks written"),
             F("Bytes", "I", "b", "0", "bytes written"), F("FMn", "I", doc="fewest free slots in the writer's queue"),
             F("FMx", "I", doc="most free slots"), F("FAv", "I", doc="free slots now")),
     "the log writer's statistics", "", "with each block written (about 1 s)"),
    # ---- this vehicle's own ----
    ("SLNG", (T, F("Tens", "f", "N", "0", "cable tension (0 when slack)"),
              F("Sw", "f", "d", "0", "swing: the cable's angle from the vertical"),
              F("SwDir", "f", "h", "0", "direction the canister is off the quad (heading)"),
              F("PN", "f", "m", "0", "canister position relative to the quad, North"), F("PE", "f", "m", "0", "East"),
              F("PD", "f", "m", "0", "Down"), F("Sub", "f", "-", "0", "submerged fraction of the canister (0..1)"),
              F("Fill", "f", "l", "C", "water in the canister"), F("Taut", "B", doc="1 taut, 0 slack"),
              F("LGnd", "B", doc="1 when the canister rests on the ground")),
     "the slung load (the canister's own sensors: truth)", "", "10 Hz while armed"),
    ("WCUR", (T, F("VN", "f", "n", "0", "water current at the canister, North"), F("VE", "f", "n", "0", "East"),
              F("VD", "f", "n", "0", "Down"), F("RVN", "f", "n", "0", "canister velocity relative to the water, North"),
              F("RVE", "f", "n", "0", "East"), F("RVD", "f", "n", "0", "Down"),
              F("Sub", "f", "-", "0", "submerged fraction (the current acts on the wet part)")),
     "the water current at the canister (simulation data)", "", "10 Hz while armed"),
    ("ADRC", (T,) + tuple(F(f"{c}{w}", "f", u, "0", f"{ch} channel's {what}")
                          for c, ch, ur, ud in (("R", "roll", "E", "L"), ("P", "pitch", "E", "L"), ("Y", "yaw", "E", "L"),
                                                ("Z", "altitude", "n", "o"))
                          for w, u, what in (("D", ur, "rate demand x2d"), ("2", ur, "extended-state observer's rate estimate x2^"),
                                             ("3", ud, "total-disturbance estimate x3^")))
     + (F("BZ", "f", doc="Z channel's b0 (1/kg)"),),
     "PD-ADRC's internals (CTRL_TYPE 1): per channel the rate demand, the LESO's rate and disturbance estimates",
     "CTUN", "10 Hz while armed and PD-ADRC flies"),
    ("LQRI", (T, F("IX", "f", "M", "0", "integral of the x position error (world East)"),
              F("IY", "f", "M", "0", "integral of the y position error (North)"),
              F("IZ", "f", "M", "0", "integral of the altitude error"), F("IPsi", "f", "R", "0", "integral of the yaw error")),
     "LQR's integrators (CTRL_TYPE 2)", "CTUN", "10 Hz while armed and LQR flies"),
    ("PIDI", (T, F("IR", "f", "T", "0", "roll PID's integrator"), F("IP", "f", "T", "0", "pitch PID's integrator"),
              F("IY", "f", "T", "0", "yaw PID's integrator"), F("IZ", "f", "o", "0", "altitude loop's integrator"),
              F("IX", "f", "o", "0", "x position loop's integrator"), F("IYp", "f", "o", "0", "y position loop's integrator")),
     "cascade PID's integrators (CTRL_TYPE 0)", "CTUN", "10 Hz while armed and PID flies"),
]


def _build():
    out, t = [FMT], 1
    for name, fields, doc, bit, rate in _TABLE:
        if t == FMT.type:
            t += 1
        out.append(MessageType(t, name, tuple(fields), doc, bit, rate))
        t += 1
    return out


#: every message type of the log, FMT first; :data:`BY_NAME` by name
MESSAGES: list[MessageType] = _build()
BY_NAME: dict[str, MessageType] = {m.name: m for m in MESSAGES}


def markdown() -> str:
    """``docs/logs.md``: the message list with units, generated from the table."""
    from gcs_bridge.dataflash.format import MULTIPLIERS, UNITS
    lines = ["# Onboard log messages", "",
             "<!-- generated by `slung-sitl logs --markdown docs/logs.md` from gcs_bridge/dataflash/messages.py; "
             "do not edit -->", "",
             "Every message of the DataFlash logs the vehicle writes (`STATE_DIR/logs/NNNNNNNN.BIN`, docs/vehicle.md "
             "\"Onboard logs\"), in ArduPilot's binary format: the log describes itself (FMT, UNIT, MULT, FMTU), so "
             "pymavlink's `mavlogdump.py`, MAVExplorer, UAV Log Viewer and Mission Planner read it. Names and fields are "
             "ArduPilot's where the quantity exists; a field this vehicle does not have is NaN (floats) or 0 (integers). "
             "A value is the raw field times its multiplier, in its unit. \"Bit\": the LOG_BITMASK bit that enables the "
             "message (none: written whenever a log is open).", ""]
    for m in MESSAGES:
        lines += [f"## {m.name} ({m.type})", "", f"{m.doc[0].upper()}{m.doc[1:]}. Bit: {m.bit or 'none'}. "
                  f"Written: {m.rate}.", "", "| field | format | unit | multiplier | meaning |", "|---|---|---|---|---|"]
        for f in m.fields:
            mult = "" if f.mult in "-?" else f"{MULTIPLIERS[f.mult]:g}"
            lines.append(f"| {f.label} | `{f.fmt}` | {UNITS[f.unit]} | {mult} | {f.doc} |")
        lines.append("")
    return "\n".join(lines)
