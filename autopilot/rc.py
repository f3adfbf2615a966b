"""RC input: ArduCopter's radio parameters, the receiver, the GCS's overrides and what each channel
reads (ArduPilot's ``RC_Channel`` / ``RC_Channels``; ArduCopter's ``radio.cpp`` for the throttle failsafe).

The receiver is ArduPilot SITL's without a transmitter (:data:`SITL_IDLE_PULSES_US`: roll, pitch, yaw
at 1500 µs, throttle at its minimum); a GCS overrides channels with RC_CHANNELS_OVERRIDE or
MANUAL_CONTROL (the bridge maps both to :meth:`Radio.override`). A channel reads its override while it
has one, else the receiver's pulse (ArduPilot's ``radio_in``); :meth:`Radio.read` takes the reading
once per navigation tick. The GCS that overrides a stick channel (``RCMAP_*``) is the pilot
(:attr:`Radio.pilot`): without one the stick-flown modes fly as with centred sticks (the receiver is
not a pilot; docs/vehicle.md "RC input").

The throttle failsafe (ArduCopter's ``set_throttle_and_failsafe`` and ``read_radio``), when
``FS_THR_ENABLE`` is not 0: the throttle channel below ``FS_THR_VALUE`` for :data:`FS_COUNTER`
consecutive reads; no new input (receiver or override) for :data:`FS_RADIO_TIMEOUT_S`
(:data:`FS_RADIO_OVERRIDE_TIMEOUT_S` while overrides are active); and, this vehicle's own rule, the
pilot's stick overrides timing out (``RC_OVERRIDE_TIME``, counted by the bridge in the GCS's wall
time: :meth:`Radio.expire`). It clears on three good reads with the pilot back.

The fault-injection hook: :attr:`Radio.signal` False is a receiver without pulses (SITL's
``SIM_RC_FAIL`` 1: it trips the failsafe after FS_RADIO_TIMEOUT_S unless a GCS's overrides keep
coming); :meth:`Radio.set_receiver` changes what it outputs (``SIM_RC_FAIL`` 2: every channel at
1500 µs).

Rows: ``RCMAP_ROLL/PITCH/THROTTLE/YAW`` (read at start), ``RC1..RC16_MIN/TRIM/MAX/REVERSED/DZ/OPTION``
(SITL's values: channels 1-8 1000/1500/2000, RC7_OPTION 7; ArduCopter's stick dead zones 20/20/30/20 µs),
``FLTMODE1..6`` (SITL's: CIRCLE, LAND, RTL, AUTO, LOITER, STABILIZE), ``FLTMODE_CH`` and
``RC_OVERRIDE_TIME``. Parameter values in the table's units (µs); pulses inside are seconds.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from mission.params import P, ParamDef
from physics.schema import to_si

RC_CHANNELS = 16            # ArduPilot's NUM_RC_CHANNELS (RC_CHANNELS reports 18 fields, 17-18 are 0)
STICKS = ("ROLL", "PITCH", "THROTTLE", "YAW")   # RCMAP_* in the order of their default channels 1-4

#: the pulses ArduPilot SITL's receiver reads with no transmitter (``SITL_State::init``: channels 1, 2, 4
#: at 1500 µs, 3, 6, 7 at 1000, 5 and 8 at 1800; 9-16 carry no pulses), µs
SITL_IDLE_PULSES_US = (1500, 1500, 1000, 1500, 1800, 1000, 1000, 1800) + (0,) * 8

US = 1e-6                    # s per µs
RC_MIN_LIMIT_S = 800 * US    # a switch reads nothing at or beyond these (RC_MIN_LIMIT_PWM, RC_MAX_LIMIT_PWM)
RC_MAX_LIMIT_S = 2200 * US
AUX_LOW_S, AUX_HIGH_S = 1200 * US, 1800 * US   # 3-position switch thresholds (AUX_SWITCH_PWM_TRIGGER_*)
MODE_BANDS_S = tuple(x * US for x in (1231, 1361, 1491, 1621, 1750))   # read_6pos_switch's band edges
SWITCH_DEBOUNCE_S = 0.2      # SWITCH_DEBOUNCE_TIME_MS
FS_COUNTER = 3               # low-throttle reads before the throttle failsafe (radio.cpp FS_COUNTER)
FS_RADIO_TIMEOUT_S = 0.5     # no RC input this long: the radio failsafe (FS_RADIO_TIMEOUT_MS)
FS_RADIO_OVERRIDE_TIMEOUT_S = 2.0   # ... while overrides are active (FS_RADIO_RC_OVERRIDE_TIMEOUT_MS)
LOW, MIDDLE, HIGH = 0, 1, 2  # 3-position switch (RC_Channel::AuxSwitchPos)

_SITL_CALIBRATED = range(1, 9)                 # copter.parm: RC1..8 at 1000 / 1500 / 2000
_STICK_DEAD_ZONE = {1: 20, 2: 20, 3: 30, 4: 20}   # µs, Copter::default_dead_zones (default RCMAP)
_SITL_OPTIONS = {7: 7}                          # copter.parm: RC7_OPTION 7 (Save WP)
_SITL_FLTMODES = (7, 9, 6, 3, 5, 0)             # copter.parm: CIRCLE, LAND, RTL, AUTO, LOITER, STABILIZE


def _channel_rows(n: int) -> list[ParamDef]:
    sitl = n in _SITL_CALIBRATED
    lo, hi = (1000, 2000) if sitl else (1100, 1900)
    return [
        P(f"RC{n}_MIN", "int", lo, 800, 2200, "PWM", f"RC{n} minimum pulse width"),
        P(f"RC{n}_TRIM", "int", 1500, 800, 2200, "PWM", f"RC{n} trim (neutral) pulse width"),
        P(f"RC{n}_MAX", "int", hi, 800, 2200, "PWM", f"RC{n} maximum pulse width"),
        P(f"RC{n}_REVERSED", "int", 0, 0, 1, "", f"RC{n} input reversed (0 normal, 1 reversed)"),
        P(f"RC{n}_DZ", "int", _STICK_DEAD_ZONE.get(n, 0), 0, 200, "PWM", f"RC{n} dead zone around trim (or above minimum)"),
        P(f"RC{n}_OPTION", "int", _SITL_OPTIONS.get(n, 0), 0, 32767, "",
          f"RC{n} auxiliary function (ArduCopter RCx_OPTION numbering; 0 nothing; docs/vehicle.md lists those "
          f"flown here, others say so when switched)"),
    ]


RC_PARAMS: list[ParamDef] = [
    *(P(f"RCMAP_{stick}", "int", i + 1, 1, RC_CHANNELS, "", f"RC channel of the {stick.lower()} stick",
        reboot=True) for i, stick in enumerate(STICKS)),
    *(row for n in range(1, RC_CHANNELS + 1) for row in _channel_rows(n)),
    *(P(f"FLTMODE{i}", "int", mode, 0, 28, "",
        f"Flight mode of switch position {i} (ArduCopter mode number; SITL's)")
      for i, mode in enumerate(_SITL_FLTMODES, start=1)),
    P("FLTMODE_CH", "int", 5, 0, 16, "", "RC channel of the flight-mode switch (0 none; the position at boot is "
      "not applied: the vehicle boots in LOITER)"),
    P("RC_OVERRIDE_TIME", "float", 3.0, -1, 120, "s", "A GCS's RC override (RC_CHANNELS_OVERRIDE, MANUAL_CONTROL) "
      "lapses this long after its last message (wall-clock seconds of the GCS; -1 never, 0 overrides ignored); "
      "a pilot's stick override lapsing is RC loss (FS_THR_ENABLE)"),
]


def idle_pulses() -> tuple[float, ...]:
    """The receiver's pulse widths (s, 0 = no pulses) on channels 1..16: SITL's without a transmitter."""
    return tuple(to_si(us, "us") for us in SITL_IDLE_PULSES_US)


# ---- one channel's reading (RC_Channel) -------------------------------------------------------------

class Calibration(NamedTuple):
    """RCn_MIN/TRIM/MAX/DZ (s) and RCn_REVERSED of one channel."""

    lo: float
    trim: float
    hi: float
    dz: float
    reversed: bool

    @classmethod
    def of(cls, params, n: int) -> "Calibration":
        return cls(to_si(params[f"RC{n}_MIN"], "us"), to_si(params[f"RC{n}_TRIM"], "us"),
                   to_si(params[f"RC{n}_MAX"], "us"), to_si(params[f"RC{n}_DZ"], "us"),
                   bool(params[f"RC{n}_REVERSED"]))


def angle_input(pulse: float, c: Calibration) -> float:
    """-1..1: a stick around its trim with its dead zone, as ArduPilot's ``pwm_to_angle`` (/ 4500);
    the pulse constrained to MIN..MAX first."""
    r = min(max(pulse, c.lo), c.hi)
    top, bottom = c.trim + c.dz, c.trim - c.dz
    sign = -1.0 if c.reversed else 1.0
    if r > top and c.hi != top:
        return sign * (r - top) / (c.hi - top)
    if r < bottom and bottom != c.lo:
        return sign * (r - bottom) / (bottom - c.lo)
    return 0.0


def range_input(pulse: float, c: Calibration) -> float:
    """0..1: a throttle above its minimum and dead zone, as ArduPilot's ``pwm_to_range`` (/ 1000)."""
    r = min(max(pulse, c.lo), c.hi)
    if c.reversed:
        r = c.hi - (r - c.lo)
    low = c.lo + c.dz
    return (r - low) / (c.hi - low) if r > low and c.hi != low else 0.0


def range_mid(c: Calibration) -> float:
    """0..1: where mid-stick reads on a range channel (ArduPilot's ``get_control_mid`` / 1000)."""
    low = c.lo + c.dz
    return ((c.lo + c.hi) / 2.0 - low) / (c.hi - low) if c.hi != low else 0.5


def mode_position(pulse: float) -> int | None:
    """0..5: the flight-mode switch's position (``read_6pos_switch``); None at or beyond 800/2200 µs."""
    if not (RC_MIN_LIMIT_S < pulse < RC_MAX_LIMIT_S):
        return None
    return sum(pulse >= edge for edge in MODE_BANDS_S)


def switch_position(pulse: float) -> int | None:
    """LOW, MIDDLE or HIGH (``read_3pos_switch``: below 1200, above 1800 µs); None at or beyond 800/2200."""
    if not (RC_MIN_LIMIT_S < pulse < RC_MAX_LIMIT_S):
        return None
    return LOW if pulse < AUX_LOW_S else (HIGH if pulse > AUX_HIGH_S else MIDDLE)


class Debounce:
    """A switch's position, changed only once a new one has held SWITCH_DEBOUNCE_S (``debounce_completed``).
    ``current`` None: the next position that holds counts as a change (``reset_mode_switch``)."""

    def __init__(self, position):
        self.current = position
        self._seen = position
        self._since = 0.0
        self._reset = False            # reset since the last read: the next read has work

    def update(self, position, t: float) -> bool:
        """True when ``position`` (read at ``t``, s) has become the switch's position."""
        self._reset = False
        if position is None or position == self.current:
            self._seen = self.current
            return False
        if position != self._seen:
            self._seen, self._since = position, t
            return False
        if t - self._since >= SWITCH_DEBOUNCE_S - 1e-9:
            self.current = position
            return True
        return False

    @property
    def settled(self) -> bool:
        """Nothing counts at the next read (no new position being debounced, no reset to read)."""
        return not self._reset and self._seen == self.current

    def reset(self) -> None:
        self.current = self._seen = None
        self._reset = True


class Sticks(NamedTuple):
    """The pilot's sticks as ArduCopter's modes read them: ``roll``, ``pitch``, ``yaw`` -1..1 (right,
    back (nose up), clockwise positive; dead zones applied), ``throttle`` 0..1 above its minimum and
    ``throttle_mid`` where mid-stick reads (ArduPilot's control_in / 4500 and / 1000)."""

    roll: float
    pitch: float
    throttle: float
    yaw: float
    throttle_mid: float


# ---- the radio --------------------------------------------------------------------------------------

class Radio:
    """The vehicle's RC input (one per vehicle; ``params`` the ParamStore). See the module doc."""

    def __init__(self, params):
        self.params = params
        self.receiver: list[float] = list(idle_pulses())   # s, what the receiver outputs
        self.signal = True                # the receiver has pulses (fault injection: False, SIM_RC_FAIL 1)
        self._override = [0.0] * RC_CHANNELS          # s, 0 = none
        self._fresh = False                           # overrides arrived since the last read
        self._dirty = False                           # what the channels read must be merged again
        self._merged_live = True                      # ... was merged with the receiver's pulses
        self.pulses: tuple[float, ...] = tuple(self.receiver)   # s, what each channel read last (radio_in)
        self.channels = {s: int(params[f"RCMAP_{s}"]) for s in STICKS}   # stick -> channel (read at start)
        self.pilot_lost = ""              # why the pilot's stick overrides stopped ("" they did not)
        self.failsafe = False             # the radio (throttle) failsafe is on
        self.failsafe_why = ""
        self._low = 0                     # consecutive low-throttle reads
        self._last_input = 0.0            # s, the last read with new input
        self.present = False              # input has been seen (ArduCopter's rc_receiver_present)
        self._t = 0.0
        fm = int(params["FLTMODE_CH"])
        self.mode_switch = Debounce(mode_position(self.pulses[fm - 1]) if 1 <= fm <= RC_CHANNELS else None)
        self.switches = {n: Debounce(switch_position(self.pulses[n - 1])) for n in range(1, RC_CHANNELS + 1)}

    # -- input -------------------------------------------------------------------------------------
    def override(self, pulses: dict[int, float]) -> bool:
        """A GCS's overrides: channel (1..16) -> pulse (s; 0 releases it to the receiver). False (nothing
        changes) while RC_OVERRIDE_TIME is 0 (overrides disabled, as ArduPilot)."""
        if float(self.params["RC_OVERRIDE_TIME"]) == 0.0:
            return False
        sticks = set(self.channels.values())
        for ch, p in pulses.items():
            if 1 <= ch <= RC_CHANNELS:
                p = float(p) if math.isfinite(p) and p > 0.0 else 0.0
                self._override[ch - 1] = p
                if p and ch in sticks:
                    self.pilot_lost = ""
        self._fresh = self._dirty = True
        return True

    def expire(self, channels) -> None:
        """The GCS's overrides of ``channels`` lapsed (RC_OVERRIDE_TIME without a new one): they read
        the receiver again; a pilot's stick channel among them is RC loss."""
        lost = sorted(ch for ch in channels if 1 <= ch <= RC_CHANNELS and self._override[ch - 1])
        for ch in lost:
            self._override[ch - 1] = 0.0
        sticks = sorted(set(lost) & set(self.channels.values()))
        if sticks:
            self.pilot_lost = (f"RC override of channel{'s' * (len(sticks) > 1)} {', '.join(map(str, sticks))} "
                               f"stopped for RC_OVERRIDE_TIME {float(self.params['RC_OVERRIDE_TIME']):g} s")
        self._fresh = self._dirty = True

    def clear_overrides(self) -> None:
        """Every override released at once (ArduCopter's GCS failsafe: ``RC_Channels::clear_overrides``);
        not RC loss."""
        self._override = [0.0] * RC_CHANNELS
        self.pilot_lost = ""
        self._fresh = self._dirty = True

    def set_receiver(self, pulses) -> None:
        """What the receiver outputs (s per channel 1..16; fault injection)."""
        self.receiver = [float(p) for p in pulses][:RC_CHANNELS] + [0.0] * max(0, RC_CHANNELS - len(pulses))
        self._dirty = True

    @property
    def overridden(self) -> tuple[int, ...]:
        """The channels a GCS overrides now."""
        return tuple(i + 1 for i, p in enumerate(self._override) if p)

    @property
    def pilot(self) -> bool:
        """A GCS overrides a stick channel: a pilot is flying (and the radio failsafe is off)."""
        return not self.failsafe and any(self._override[c - 1] for c in self.channels.values())

    # -- the navigation tick's read ----------------------------------------------------------------
    def read(self, t: float, armed: bool) -> str | None:
        """Read every channel at ``t`` (s), once per navigation tick, and run the throttle failsafe
        (only once input has been seen, or while ``armed``, as ArduCopter): "on" / "off" when it trips
        / clears (``failsafe_why`` says why), else None."""
        self._t = t
        new = self.signal or self._fresh
        self._fresh = False
        p = self.params
        if new:
            if self._dirty or not (self.signal and self._merged_live):   # (else the same as the last read)
                rx = self.receiver if self.signal else self.pulses
                self.pulses = tuple(o or r for o, r in zip(self._override, rx))
                self._dirty, self._merged_live = False, self.signal
            self._last_input = t
            self.present = True
        if int(p["FS_THR_ENABLE"]) == 0:
            self._low = 0
            if self.failsafe:
                self.failsafe, self.failsafe_why = False, ""
                return "off"
            return None
        if not (self.present or armed):
            return None
        if new:
            thr = self.pulses[self.channels["THROTTLE"] - 1]
            limit = to_si(p["FS_THR_VALUE"], "us")
            if thr < limit:
                if not self.failsafe:
                    self._low = min(FS_COUNTER, self._low + 1)
                    if self._low >= FS_COUNTER:
                        return self._trip(f"throttle {thr * 1e6:.0f} us below FS_THR_VALUE {p['FS_THR_VALUE']:g} us")
            else:
                self._low = max(0, self._low - 1)
                if self._low == 0 and self.failsafe and not self.pilot_lost:
                    self.failsafe, self.failsafe_why = False, ""
                    return "off"
        elif not self.failsafe:
            timeout = FS_RADIO_OVERRIDE_TIMEOUT_S if self.overridden else FS_RADIO_TIMEOUT_S
            if t - self._last_input >= timeout - 1e-9:
                return self._trip(f"no RC input for {timeout:g} s")
        if self.pilot_lost and not self.failsafe:
            return self._trip(self.pilot_lost)
        return None

    def _trip(self, why: str) -> str:
        self.failsafe, self.failsafe_why = True, why
        return "on"

    def sticks(self) -> Sticks:
        """The sticks as read last (each channel's RCn_* calibration)."""
        ch, p, pulses = self.channels, self.params, self.pulses
        cal = {s: Calibration.of(p, ch[s]) for s in STICKS}
        thr = cal["THROTTLE"]
        return Sticks(angle_input(pulses[ch["ROLL"] - 1], cal["ROLL"]), angle_input(pulses[ch["PITCH"] - 1], cal["PITCH"]),
                      range_input(pulses[ch["THROTTLE"] - 1], thr), angle_input(pulses[ch["YAW"] - 1], cal["YAW"]),
                      range_mid(thr))

    @property
    def valid(self) -> bool:
        """The switches are read (ArduPilot's ``has_valid_input``: not in the radio failsafe)."""
        return not self.failsafe

    # -- the watch (autopilot.watch) -----------------------------------------------------------------
    @property
    def settled(self) -> bool:
        """Nothing counts at the next reads: no low-throttle count, no switch being debounced, no
        lapsed pilot waiting for the failsafe (the navigation watch may run)."""
        if self._low not in (0, FS_COUNTER) or self.pilot_lost and not self.failsafe:
            return False
        return self.mode_switch.settled and all(d.settled for d in self.switches.values())

    def next_due(self) -> float:
        """s, when the no-input timeout would trip the failsafe (inf: it cannot)."""
        if self.signal or self.failsafe or int(self.params["FS_THR_ENABLE"]) == 0:
            return math.inf
        return self._last_input + (FS_RADIO_OVERRIDE_TIMEOUT_S if self.overridden else FS_RADIO_TIMEOUT_S)
