"""The vehicle's servo and relay outputs besides its motors (ArduPilot's ``AP_ServoRelayEvents``):
DO_SET_SERVO, DO_REPEAT_SERVO, DO_SET_RELAY, DO_REPEAT_RELAY, as commands and as mission items.

Channels 1..4 (``mission.items.MOTOR_CHANNELS``) are the motors: a servo command on them is refused as
ArduPilot refuses it ("Channel N is already in use"); 5..16 start unset (SERVO_OUTPUT_RAW shows 0, as a
channel ArduPilot has never driven) and hold the last PWM set. A repeat toggles the channel between the
PWM and its trim (SERVOn_TRIM: 1500 us, ArduPilot's default) ``count`` times, half a ``cycle`` each, or
a relay on and off, and stops at the trim / off; a new command on the channel cancels it. Relays are
numbered from 0 (``mission.items.RELAYS``). Time is simulation time: :meth:`Outputs.step` runs every
navigation tick while a repeat is running (:attr:`busy`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from mission.items import RELAYS, SERVO_CHANNELS, motor_channel
from mission.status import Result

SERVO_TRIM_US = 1500     # ArduPilot's SERVOn_TRIM default: where DO_REPEAT_SERVO returns to
PWM_MAX_US = 3000


@dataclass
class _Repeat:
    """A repeat in progress: ``kind`` "servo" (channel, pwm) or "relay" (relay); ``toggles`` left;
    the next toggle at ``t_next``; ``half`` the half cycle, s."""

    kind: str
    index: int
    pwm: int
    toggles: int
    half: float
    t_next: float


class Outputs:
    def __init__(self):
        self.servo = [0] * SERVO_CHANNELS      # PWM us by channel - 1 (the motors' entries unused: 0)
        self.relay = [False] * RELAYS
        self._repeats: list[_Repeat] = []

    @property
    def busy(self) -> bool:
        """A repeat is running (the navigation tick must run every period)."""
        return bool(self._repeats)

    # ---------------------------------------------------------------------------------- servos
    def _servo_problem(self, channel: int, pwm: int) -> str:
        if not (1 <= channel <= SERVO_CHANNELS):
            return f"ServoRelayEvent: channel {channel} does not exist (1..{SERVO_CHANNELS})"
        if motor_channel(channel):
            return f"ServoRelayEvent: Channel {channel} is already in use"   # ArduPilot's text
        if not (0 <= pwm <= PWM_MAX_US):
            return f"ServoRelayEvent: PWM {pwm} us outside 0..{PWM_MAX_US}"
        return ""

    def set_servo(self, channel: int, pwm: int) -> Result:
        """DO_SET_SERVO: channel ``channel`` (1-based) to ``pwm`` us."""
        why = self._servo_problem(int(channel), int(pwm))
        if why:
            return Result.failed(why)
        self._cancel("servo", int(channel))
        self.servo[int(channel) - 1] = int(pwm)
        return Result.accepted()

    def repeat_servo(self, channel: int, pwm: int, count: int, cycle_s: float, t: float) -> Result:
        """DO_REPEAT_SERVO: ``count`` times ``pwm`` for half of ``cycle_s``, then the trim for the other
        half, from time ``t``."""
        why = self._servo_problem(int(channel), int(pwm))
        if not why and not (count >= 0 and math.isfinite(cycle_s) and cycle_s > 0):
            why = f"ServoRelayEvent: repeat count {count} / cycle {cycle_s:g} s (count >= 0, cycle > 0)"
        if why:
            return Result.failed(why)
        self._cancel("servo", int(channel))
        if count > 0:
            self.servo[int(channel) - 1] = int(pwm)
            self._repeats.append(_Repeat("servo", int(channel), int(pwm), 2 * int(count) - 1, cycle_s / 2.0,
                                         t + cycle_s / 2.0))
        return Result.accepted()

    # ---------------------------------------------------------------------------------- relays
    def set_relay(self, relay: int, state: float) -> Result:
        """DO_SET_RELAY: relay ``relay`` (0-based) off (0), on (1), anything else toggles (ArduPilot)."""
        if not (0 <= int(relay) < RELAYS):
            return Result.failed(f"Relay {int(relay)} does not exist (0..{RELAYS - 1})")
        self._cancel("relay", int(relay))
        r = int(relay)
        self.relay[r] = (not self.relay[r]) if state not in (0.0, 1.0) else bool(state)
        return Result.accepted()

    def repeat_relay(self, relay: int, count: int, cycle_s: float, t: float) -> Result:
        """DO_REPEAT_RELAY: toggle relay ``relay`` ``count`` times, each half of ``cycle_s``, from ``t``."""
        if not (0 <= int(relay) < RELAYS):
            return Result.failed(f"Relay {int(relay)} does not exist (0..{RELAYS - 1})")
        if not (count >= 0 and math.isfinite(cycle_s) and cycle_s > 0):
            return Result.failed(f"Relay: repeat count {count} / cycle {cycle_s:g} s (count >= 0, cycle > 0)")
        self._cancel("relay", int(relay))
        if count > 0:
            r = int(relay)
            self.relay[r] = not self.relay[r]
            self._repeats.append(_Repeat("relay", r, 0, 2 * int(count) - 1, cycle_s / 2.0, t + cycle_s / 2.0))
        return Result.accepted()

    # ---------------------------------------------------------------------------------- time
    def _cancel(self, kind: str, index: int) -> None:
        self._repeats = [r for r in self._repeats if not (r.kind == kind and r.index == index)]

    def step(self, t: float) -> None:
        """Advance the repeats to simulation time ``t`` (s)."""
        for r in list(self._repeats):
            while r.toggles > 0 and t >= r.t_next:
                if r.kind == "servo":
                    i = r.index - 1
                    self.servo[i] = SERVO_TRIM_US if self.servo[i] == r.pwm else r.pwm
                else:
                    self.relay[r.index] = not self.relay[r.index]
                r.toggles -= 1
                r.t_next += r.half
            if r.toggles <= 0:
                self._repeats.remove(r)
