"""Fault injection: ArduPilot SITL's SIM_* parameters (and this vehicle's own, SIM_CURR_*, SIM_SLNG_*), live,
and what each does to the plant, the sensors and the navigation filter.

A SIM_* change (PARAM_SET, a fault file's entry, MAV_CMD_INJECT_FAILURE) applies at once: it writes the
plant's kernel vectors (:mod:`physics.faults`), the sensors' configuration or the navigation filter's
sensor state (:mod:`autopilot.ekf`), all read by the next control tick. Same names, units and meaning as
ArduPilot SITL's (``libraries/SITL/SITL.cpp``, ``SIM_GPS.cpp``, ``SIM_Aircraft.cpp``); where this vehicle
differs, the row says so (docs/vehicle.md, "Faults"):

* the world (wind, current, battery) starts at the configuration's every start (its rows are set from it,
  a ``params:`` entry of the configuration wins); a change replaces the configuration's law by
  ArduPilot's (constant speed and direction, SIM_WIND_TURB as a gust, uniform with height);
* the fault switches (GPS, baro, compass, motors, IMU noise, RC, the canister's) start as stored, as
  ArduPilot SITL keeps them in its eeprom; all default to no fault.

:data:`FAULTS` is the one table of named faults ("gps": "off", "wind": {"speed": 8} ...) -> parameter
values, used by the fault file (:mod:`autopilot.scenario`), the test kit's ``inject`` and the bridge's
MAV_CMD_INJECT_FAILURE. Pure of the wall clock; random numbers from the injected generator.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Callable

import numpy as np

from autopilot.ekf import NOMINAL_HDOP, NavFilter
from mission.items import MOTOR_OF_CHANNEL
from mission.params import P, ParamDef
from mission.status import Severity
from physics.drive import ocv
from physics.environment import FluidLaw
from physics.schema import ConfigError

_WORLD = "; starts at the configuration's every start"
SIM_PARAMS: list[ParamDef] = [
    P("SIM_WIND_SPD", "float", 0, 0, 50, "m/s", "Simulated wind speed (uniform with height: ArduPilot scales it by sqrt(h/60 m) below 60 m; here not)" + _WORLD),
    P("SIM_WIND_DIR", "float", 180, -360, 360, "deg", "Direction the simulated wind comes from (true, clockwise from north)" + _WORLD),
    P("SIM_WIND_TURB", "float", 0, 0, 20, "m/s", "Simulated wind variation: here a gust of three sines of this RMS on the speed (ArduPilot draws filtered noise)"),
    P("SIM_WIND_DIR_Z", "float", 0, -90, 90, "deg", "Vertical direction of the simulated wind: 0 horizontal, 90 a pure updraft" + _WORLD),
    P("SIM_CURR_SPD", "float", 0, 0, 5, "m/s", "Simulated water current speed in the water bodies (ours, in SIM_WIND_SPD's style)" + _WORLD),
    P("SIM_CURR_DIR", "float", 0, -360, 360, "deg", "Direction the simulated current comes from (true, clockwise from north; ours)" + _WORLD),
    P("SIM_GPS_DISABLE", "int", 0, 0, 1, "", "1: the simulated GPS loses its fix (ArduPilot 4.5's name; 4.6: SIM_GPS1_ENABLE 0): it reports no fix and 3 satellites"),
    P("SIM_GPS_GLITCH_X", "float", 0, -1, 1, "deg", "Simulated GPS glitch: latitude offset (ArduPilot's units: 0.001 deg is 111 m)"),
    P("SIM_GPS_GLITCH_Y", "float", 0, -1, 1, "deg", "Simulated GPS glitch: longitude offset"),
    P("SIM_GPS_GLITCH_Z", "float", 0, -1000, 1000, "m", "Simulated GPS glitch: altitude offset"),
    P("SIM_GPS_NUMSATS", "int", 10, 0, 50, "", "Satellites the simulated GPS sees: fewer than 4 no fix; fewer than 6 the EKF will not start using it (pre-arm)"),
    P("SIM_GPS_HDOP", "float", NOMINAL_HDOP, 0.5, 100, "", "HDOP the simulated GPS reports (ours: ArduPilot's reports 1.21); scales the position noise; above GPS_HDOP_GOOD / 100 pre-arm refuses"),
    P("SIM_BATT_VOLTAGE", "float", 12.6, 0, 60, "V", "Simulated battery voltage: a change re-initialises the state of charge to the one of this open-circuit voltage (ArduPilot's); the charge drawn goes on counting" + _WORLD),
    P("SIM_BATT_CAP_AH", "float", 2.2, 0, 100, "Ah", "Simulated battery capacity (0 unlimited: the voltage stays at SIM_BATT_VOLTAGE); a change also re-initialises the state of charge" + _WORLD),
    P("SIM_ENGINE_FAIL", "int", 0, 0, 15, "", "Motors SIM_ENGINE_MUL applies to, a bitmask of ArduPilot's outputs (1 = motor 1 (right), 2 = motor 2 (left), 4 = motor 3 (front), 8 = motor 4 (rear), QUAD-PLUS)"),
    P("SIM_ENGINE_MUL", "float", 0, 0, 1, "", "Fraction of its command a motor of SIM_ENGINE_FAIL gets (0: dead)"),
    P("SIM_RC_FAIL", "int", 0, 0, 2, "", "Simulated RC failure: 0 none, 1 no pulses, 2 all channels neutral, throttle 950 us (the receiver reads it: the radio failsafe)"),
    P("SIM_BARO_DISABLE", "int", 0, 0, 1, "", "1: the barometer fails (the height from the GPS, SYS_STATUS unhealthy, pre-arm refuses)"),
    P("SIM_BARO_DRIFT", "float", 0, -10, 10, "m/s", "Simulated barometer drift rate: the height estimate drifts with it"),
    P("SIM_MAG1_FAIL", "int", 0, 0, 1, "", "1: the compass fails (the yaw estimate drifts at the gyro bias, SYS_STATUS unhealthy, pre-arm refuses)"),
    P("SIM_ACC1_RND", "float", 0, 0, 50, "m/s/s", "Accelerometer noise (sd) added to what it reads (RAW_IMU, VIBRATION; ArduPilot scales it with the throttle: here not)"),
    P("SIM_GYR1_RND", "float", 0, 0, 50, "deg/s", "Gyro noise (sd) added to what the controllers get"),
    P("SIM_SLNG_SNAG", "float", 0, 0, 200, "N", "Snag (ours): the canister is held where it next touches the bottom, the ground or the water until the pull exceeds this breaking force (0 frees it)"),
    P("SIM_SLNG_BREAK", "int", 0, 0, 1, "", "Cable parting (ours): 1 the cable breaks, the canister is lost (nothing re-attaches it: 0 afterwards changes nothing)"),
    P("SIM_SLNG_CLOG", "float", 0, 0, 1, "", "Inlet clogging (ours): the fraction of the canister's inflow blocked (1: no water enters)"),
    P("SYS_FAILURE_EN", "int", 0, 0, 1, "", "PX4's failure-injection enable, for MAVSDK's failure plugin: 1 lets MAV_CMD_INJECT_FAILURE act (SIM_* parameters always do)"),
]
WIND_ROWS = ("SIM_WIND_SPD", "SIM_WIND_DIR", "SIM_WIND_TURB", "SIM_WIND_DIR_Z")
CURRENT_ROWS = ("SIM_CURR_SPD", "SIM_CURR_DIR")
BATTERY_ROWS = ("SIM_BATT_VOLTAGE", "SIM_BATT_CAP_AH")
WORLD_ROWS = WIND_ROWS + CURRENT_ROWS + BATTERY_ROWS
SWITCH_ROWS = tuple(d.name for d in SIM_PARAMS if d.name not in WORLD_ROWS and d.name != "SYS_FAILURE_EN")
TURB_OMEGA = (0.41, 1.13, 2.71)     # rad/s, the gust's sines (incommensurate; phases drawn once)


# ---- the world's laws from the rows, and the rows of a world -------------------------------------
def _from_bearing(deg: float) -> float:
    """Azimuth (deg, from East towards North) of where a fluid coming from the true bearing ``deg`` goes."""
    return -90.0 - deg


def wind_law(params, phases=(0.0, 0.0, 0.0)) -> FluidLaw:
    """ArduPilot's wind from the SIM_WIND_* rows (``phases``: the gust's)."""
    turb = float(params["SIM_WIND_TURB"])
    a = turb / math.sqrt(1.5)                  # three sines of amplitude a: RMS a sqrt(3/2) = SIM_WIND_TURB
    sines = tuple((a, w, ph) for w, ph in zip(TURB_OMEGA, phases)) if turb > 0.0 else ()
    return FluidLaw(speed=float(params["SIM_WIND_SPD"]), speed_sines=sines,
                    azimuth_deg=_from_bearing(float(params["SIM_WIND_DIR"])),
                    polar_deg=90.0 - float(params["SIM_WIND_DIR_Z"]))


def current_law(params) -> FluidLaw:
    return FluidLaw(speed=float(params["SIM_CURR_SPD"]), azimuth_deg=_from_bearing(float(params["SIM_CURR_DIR"])))


def world_values(plant) -> dict[str, float]:
    """The world rows of a plant's configuration: its wind's and current's mean speed and direction, the
    battery's open-circuit voltage at the start and its capacity."""
    env, par = plant.environment, plant.params

    def bearing(law: FluidLaw) -> float:
        return round((-90.0 - law.azimuth_deg) % 360.0, 6)

    soc = par.battery_initial_soc
    return {"SIM_WIND_SPD": env.wind.speed, "SIM_WIND_DIR": bearing(env.wind), "SIM_WIND_TURB": 0.0,
            "SIM_WIND_DIR_Z": 90.0 - env.wind.polar_deg, "SIM_CURR_SPD": env.current.speed,
            "SIM_CURR_DIR": bearing(env.current),
            "SIM_BATT_VOLTAGE": round(float(ocv(soc, par.battery_cells)), 6),
            "SIM_BATT_CAP_AH": par.battery_capacity_mah / 1000.0}


# ---- named faults: one table for the fault file, the test kit and MAV_CMD_INJECT_FAILURE ------------
def _switch(param: str, values: dict) -> Callable[[Any], dict]:
    def f(v):
        key = str(v).lower() if not isinstance(v, bool) else ("on" if v else "off")
        if key not in values:
            raise ConfigError(f"must be one of {', '.join(values)}, got {v!r}")
        return {param: values[key]}
    return f


def _fields(mapping: dict[str, str]) -> Callable[[Any], dict]:
    def f(v):
        if not isinstance(v, dict) or not v:
            raise ConfigError(f"must be a mapping of {', '.join(mapping)}, got {v!r}")
        unknown = [k for k in v if k not in mapping]
        if unknown:
            raise ConfigError(f"unknown key {unknown[0]!r} (known: {', '.join(mapping)})")
        return {mapping[k]: x for k, x in v.items()}
    return f


def _value(param: str) -> Callable[[Any], dict]:
    return lambda v: {param: v}


def _motor(v) -> dict:
    """{"motor": 1..4 (ArduPilot's output numbering) or 0 (all), "thrust": 0..1 (default 0)}, or a motor number."""
    spec = v if isinstance(v, dict) else {"motor": v}
    unknown = [k for k in spec if k not in ("motor", "thrust")]
    if unknown:
        raise ConfigError(f"unknown key {unknown[0]!r} (known: motor, thrust)")
    m = spec.get("motor")
    if isinstance(m, bool) or not isinstance(m, int) or not 0 <= m <= 4:
        raise ConfigError(f"motor must be 1..4 (ArduPilot's output numbering) or 0 (all), got {m!r}")
    return {"SIM_ENGINE_FAIL": 15 if m == 0 else 1 << (m - 1), "SIM_ENGINE_MUL": spec.get("thrust", 0.0)}


def _set(v) -> dict:
    if not isinstance(v, dict) or not v:
        raise ConfigError(f"must be a mapping of parameter names to values, got {v!r}")
    return {str(k): x for k, x in v.items()}


_ON_OFF = {"off": 1, "on": 0}
FAULTS: dict[str, Callable[[Any], dict]] = {
    "gps": _switch("SIM_GPS_DISABLE", _ON_OFF),
    "gps_glitch": _fields({"lat": "SIM_GPS_GLITCH_X", "lon": "SIM_GPS_GLITCH_Y", "alt": "SIM_GPS_GLITCH_Z"}),
    "gps_sats": _value("SIM_GPS_NUMSATS"),
    "gps_hdop": _value("SIM_GPS_HDOP"),
    "wind": _fields({"speed": "SIM_WIND_SPD", "direction": "SIM_WIND_DIR", "turbulence": "SIM_WIND_TURB",
                     "vertical": "SIM_WIND_DIR_Z"}),
    "current": _fields({"speed": "SIM_CURR_SPD", "direction": "SIM_CURR_DIR"}),
    "battery": _fields({"voltage": "SIM_BATT_VOLTAGE", "capacity_ah": "SIM_BATT_CAP_AH"}),
    "motor": _motor,
    "motors_ok": lambda v: {"SIM_ENGINE_FAIL": 0},
    "rc": _switch("SIM_RC_FAIL", {"on": 0, "off": 1, "neutral": 2}),
    "baro": _switch("SIM_BARO_DISABLE", _ON_OFF),
    "baro_drift": _value("SIM_BARO_DRIFT"),
    "compass": _switch("SIM_MAG1_FAIL", _ON_OFF),
    "imu_noise": _fields({"accel": "SIM_ACC1_RND", "gyro": "SIM_GYR1_RND"}),
    "snag": _value("SIM_SLNG_SNAG"),
    "cable": _switch("SIM_SLNG_BREAK", {"break": 1}),
    "clog": _value("SIM_SLNG_CLOG"),
    "set": _set,
}


def fault_params(name: str, value: Any, params) -> dict[str, float]:
    """The parameter values named fault ``name`` = ``value`` sets, each checked against the table
    (``params``: a ParamStore); :class:`ConfigError` with the reason."""
    f = FAULTS.get(name)
    if f is None:
        raise ConfigError(f"unknown fault {name!r} (known: {', '.join(FAULTS)})")
    try:
        out = f(value)
    except ConfigError as e:
        raise ConfigError(f"{name}: {e}") from None
    checked = {}
    for k, v in out.items():
        try:
            checked[k] = params.check(k, v)
        except ConfigError as e:
            raise ConfigError(f"{name}: {e}") from None
    return checked


def rc_signal(pulses: tuple, rc_fail: int, throttle_channel: int = 3) -> tuple:
    """What an RC receiver reads under SIM_RC_FAIL ``rc_fail`` (SITL's SITL_State::_update_rcin): 0 the
    ``pulses`` (s) as they are, 1 none (every channel 0), 2 every channel neutral (1500 us) but the
    throttle (channel ``throttle_channel``) at 950 us. The hook of RC input: its receiver passes what it
    reads through this."""
    if rc_fail == 1:
        return (0.0,) * len(pulses)
    if rc_fail == 2:
        return tuple(950e-6 if i + 1 == throttle_channel else 1500e-6 for i in range(len(pulses)))
    return tuple(pulses)


# ---- the faults of one vehicle -------------------------------------------------------------------------
class Faults:
    """Applies the SIM_* rows of ``params`` to ``loop`` (its plant and sensors) and to the navigation
    filter it makes (:attr:`nav`); ``origin`` (the EKF origin, a LocalFrame) turns glitch degrees into
    metres; ``rng`` draws the gust's phases and the filter's biases; ``say(text, severity)`` tells the
    GCS; ``configured``: the world rows the configuration sets (the others start at its world's values);
    ``nav_dt``: the navigation period (s)."""

    def __init__(self, loop, params, origin, rng: np.random.Generator, say, configured=(), nav_dt: float = 0.02):
        self.loop, self.params, self.origin, self.say = loop, params, origin, say
        plant, sens = loop.plant, loop.sensors
        self.plant, self.sensors = plant, sens
        self._turb = tuple(float(x) for x in rng.uniform(0.0, 2.0 * math.pi, 3))
        self.nav = NavFilter(sens.vector, loop.dt, float(sens.bias[2]), rng, params, nav_dt)
        self._base_cfg = sens.cfg
        self.rc_fail = 0
        self.accel_noise = 0.0
        self.cable_parted = False
        self.plant_faults = False            # a motor weakened or a snag armed (the rules between ticks have work)
        self.snag_watch = False              # a snag was ever armed: its events are watched
        self.log: list[dict] = []            # what was applied when (the flight report's fault log)
        self.source = "parameter"            # who sets the rows now ("parameter", "fault file", "command")
        world = world_values(plant)
        for name, v in world.items():        # the world as configured, unless the configuration's params say
            if name not in configured and name in params:
                try:
                    params.set(name, v, persist=False)
                except ConfigError:              # (a world beyond the row's range: the row cannot show it)
                    say(f"{name}: the configuration's {v:g} is outside the parameter's range; not shown", Severity.WARNING)
        todo = [n for n in WORLD_ROWS if n in configured]
        todo += [n for n in SWITCH_ROWS if n in params and params[n] != params.definition(n).default]
        params.on_change(self._changed)
        for name in dict.fromkeys(todo):
            self._apply(name, at_start=True)

    # -- what the vehicle asks -------------------------------------------------------------------
    @property
    def quiet(self) -> bool:
        """No rule that acts between navigation ticks has work from a fault: the navigation filter is
        nominal and no motor is weakened, no snag armed (the navigation watch may run)."""
        return (self.nav.idle or self.nav.nominal) and not self.plant_faults

    def accel_offset(self, t: float) -> tuple[float, float, float] | None:
        """The accelerometer's added noise at ``t`` (SIM_ACC1_RND, m/s^2), None without: a function of
        the time alone (a counter-based generator), so reading it changes no other draw."""
        if self.accel_noise <= 0.0:
            return None
        g = np.random.Generator(np.random.Philox(key=0x51A1, counter=int(round(t * 1000.0))))
        return tuple(float(x) for x in g.normal(0.0, self.accel_noise, 3))

    def summary(self) -> dict:
        """The flight report's fault log."""
        return {"faults": list(self.log)}

    # -- applying ----------------------------------------------------------------------------------
    def apply(self, values: dict[str, float], source: str) -> None:
        """Set ``values`` (name -> value, already checked) in the table on behalf of ``source``."""
        self.source = source
        try:
            for k, v in values.items():
                self.params.set(k, v, persist=False)
        finally:
            self.source = "parameter"

    def _changed(self, name: str, value: float) -> None:
        if name in WORLD_ROWS or name in SWITCH_ROWS:
            self._apply(name)

    def _apply(self, name: str, at_start: bool = False) -> None:
        p, plant, nav = self.params, self.plant, self.nav
        v = float(p[name])
        t = self.loop.t
        if name in WIND_ROWS:
            plant.set_fluid("wind", wind_law(p, self._turb))
        elif name in CURRENT_ROWS:
            plant.set_fluid("current", current_law(p))
        elif name in BATTERY_ROWS:
            plant.set_battery(float(self.loop.state.charge_drawn), voltage=float(p["SIM_BATT_VOLTAGE"]),
                              capacity_mah=float(p["SIM_BATT_CAP_AH"]) * 1000.0)
        elif name == "SIM_GPS_DISABLE":
            nav.gps_enabled = v == 0.0
        elif name.startswith("SIM_GPS_GLITCH"):
            o = self.origin
            e, n, u = o.to_enu(o.lat0 + float(p["SIM_GPS_GLITCH_X"]), o.lon0 + float(p["SIM_GPS_GLITCH_Y"]),
                               o.alt0 + float(p["SIM_GPS_GLITCH_Z"]))
            nav.glitch = (0.0, 0.0, 0.0) if (p["SIM_GPS_GLITCH_X"], p["SIM_GPS_GLITCH_Y"], p["SIM_GPS_GLITCH_Z"]) \
                == (0.0, 0.0, 0.0) else (float(e), float(n), float(u))
        elif name == "SIM_GPS_NUMSATS":
            nav.numsats = int(v)
        elif name in ("SIM_GPS_HDOP", "SIM_GYR1_RND"):
            nav.hdop = float(p["SIM_GPS_HDOP"])
            base = self._base_cfg
            self.sensors.cfg = replace(base, pos_noise=base.pos_noise * nav.hdop / NOMINAL_HDOP,
                                       gyro_noise=math.hypot(base.gyro_noise, math.radians(float(p["SIM_GYR1_RND"]))))
        elif name in ("SIM_ENGINE_FAIL", "SIM_ENGINE_MUL"):
            mask, mul = int(p["SIM_ENGINE_FAIL"]), float(p["SIM_ENGINE_MUL"])
            muls = [1.0] * 4
            for ch, motor in enumerate(MOTOR_OF_CHANNEL):
                if mask & (1 << ch):
                    muls[motor - 1] = mul
            plant.motor_multipliers = muls
        elif name == "SIM_RC_FAIL":
            self.rc_fail = int(v)
        elif name == "SIM_BARO_DISABLE":
            nav.baro_enabled = v == 0.0
        elif name == "SIM_BARO_DRIFT":
            nav.baro_drift = v
        elif name == "SIM_MAG1_FAIL":
            nav.mag_enabled = v == 0.0
        elif name == "SIM_ACC1_RND":
            self.accel_noise = v
        elif name == "SIM_SLNG_SNAG":
            plant.snag(v)
        elif name == "SIM_SLNG_BREAK":
            if v == 1.0 and not self.cable_parted:
                self.cable_parted = True
                plant.release_load()
            elif v == 0.0 and self.cable_parted:
                self.say("SIM_SLNG_BREAK 0: the cable stays parted (nothing re-attaches the canister)", Severity.WARNING)
        elif name == "SIM_SLNG_CLOG":
            plant.set_inlet_clog(v)
        self.plant_faults = plant.motor_multipliers != (1.0, 1.0, 1.0, 1.0) or float(p["SIM_SLNG_SNAG"]) != 0.0
        self.snag_watch = self.snag_watch or float(p["SIM_SLNG_SNAG"]) != 0.0
        self.log.append({"t": round(t, 3), "param": name, "value": v,
                         "by": "start" if at_start else self.source})
        if self.source != "parameter" and not at_start:
            self.say(f"SIM: {name} {v:g} ({self.source})", Severity.INFO)
