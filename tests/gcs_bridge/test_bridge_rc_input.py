"""RC input from a GCS (gcs_bridge.rc_input): RC_CHANNELS_OVERRIDE's and MANUAL_CONTROL's rules as
ArduPilot's, SYSID_MYGCS, RC_OVERRIDE_TIME in wall time; through the router, then the service alone
with the clock fired by hand."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from conftest import as_received, drained, joined_texts
from gcs_bridge import convert as C
from gcs_bridge.rc_input import RcInputService

US = 1e-6
KEEP, NONE = 65535, 0


def override(*chans, target=1):
    ch = list(chans) + [KEEP] * (8 - len(chans)) + [NONE] * (18 - max(8, len(chans)))
    return mav.MAVLink_rc_channels_override_message(target, 1, *ch[:18])


def manual(x=0, y=0, z=500, r=0, target=1, buttons=0):
    return mav.MAVLink_manual_control_message(target, x, y, z, r, buttons)


@pytest.fixture
def svc(vehicle, outbox):
    return RcInputService(vehicle, outbox, sysid=1)


def texts(outbox) -> list[str]:
    """The STATUSTEXTs queued, their 50-byte chunks joined (one id)."""
    return joined_texts(m for _, m in drained(outbox))


def calls(vehicle, kind="rc_override"):
    return [c[1] for c in vehicle.calls if c[0] == kind]


def test_through_the_router_an_override_for_us_reaches_the_vehicle(gcs, vehicle):
    gcs.send(gcs.mav.rc_channels_override_encode(1, 1, 1500, 1500, 1700, 1500, *([KEEP] * 4), *([0] * 10)))
    assert calls(vehicle)[-1] == {1: 1500 * US, 2: 1500 * US, 3: 1700 * US, 4: 1500 * US}
    gcs.send(gcs.mav.rc_channels_override_encode(7, 1, 1600, *([KEEP] * 7), *([0] * 10)))    # another system's
    assert len(calls(vehicle)) == 1
    gcs.send(gcs.mav.manual_control_encode(1, 1000, 0, 500, 0, 0))
    assert calls(vehicle)[-1][2] == 1000 * US                   # pitch full forward: the pitch channel low


def test_channels_one_to_eight_keep_on_uint16_max_and_release_on_zero(svc, vehicle):
    svc.on_override(as_received(override(1100, KEEP, 0, 2000, KEEP, KEEP, KEEP, 1234)), "gcs", 10.0, 0.0)
    assert calls(vehicle) == [{1: 1100 * US, 3: 0.0, 4: 2000 * US, 8: 1234 * US}]


def test_channels_nine_to_sixteen_keep_on_zero_and_uint16_max_and_release_on_uint16_max_minus_one(svc, vehicle):
    chans = [KEEP] * 8 + [0, KEEP, 65534, 1700, 0, 0, 0, 1900, 1800, 1800]    # 17, 18: no such channels
    svc.on_override(as_received(override(*chans)), "gcs", 10.0, 0.0)
    assert calls(vehicle) == [{11: 0.0, 12: 1700 * US, 16: 1900 * US}]


def test_an_override_from_another_system_than_sysid_mygcs_is_ignored_and_said_once(svc, vehicle, outbox):
    for _ in range(50):
        svc.on_override(as_received(override(1600), sysid=245), "gcs", 10.0, 0.0)
        svc.on_manual_control(as_received(manual(), sysid=245), "gcs", 10.0, 0.0)
    assert calls(vehicle) == []
    assert texts(outbox) == ["RC override ignored: from system 245, SYSID_MYGCS is 255",
                     "MANUAL_CONTROL ignored: from system 245, SYSID_MYGCS is 255"]
    vehicle.params.set("SYSID_MYGCS", 245, persist=False)           # MAVSDK's system, as with ArduPilot
    svc.on_manual_control(as_received(manual(), sysid=245), "gcs", 10.0, 0.0)
    assert len(calls(vehicle)) == 1


def test_out_of_range_pulses_are_taken_as_sent_and_said(svc, vehicle, outbox):
    svc.on_override(as_received(override(200, 4100, 300)), "gcs", 10.0, 0.0)     # dronekit's example
    assert calls(vehicle) == [{1: 200 * US, 2: 4100 * US, 3: 300 * US}]
    assert texts(outbox) == ["RC override: channel 1: 200 us, 2: 4100 us, 3: 300 us outside 800..2200 us (taken as sent, "
                     "as ArduPilot)"]


def test_manual_control_maps_the_axes_as_arducopter(svc, vehicle):
    svc.on_manual_control(as_received(manual(x=500, y=-1000, z=250, r=1000)), "gcs", 10.0, 0.0)
    # roll 1000 + 1000 (y + 1000) / 2000, pitch reversed, throttle 1000 + 1000 z / 1000, yaw
    assert calls(vehicle) == [{1: 1000 * US, 2: 1250 * US, 3: 1250 * US, 4: 2000 * US}]
    svc.on_manual_control(as_received(manual(x=32767, y=0, z=500, r=32767)), "gcs", 10.0, 0.0)
    assert calls(vehicle)[-1] == {1: 1500 * US, 2: 0.0, 3: 1500 * US, 4: 0.0}    # INT16_MAX releases
    svc.on_manual_control(as_received(manual(z=-100)), "gcs", 10.0, 0.0)       # no negative thrust: dropped
    svc.on_manual_control(as_received(manual(target=3)), "gcs", 10.0, 0.0)     # not for us
    assert len(calls(vehicle)) == 2
    vehicle.params.set("RCMAP_THROTTLE", 1, persist=False)
    vehicle.params.set("RCMAP_ROLL", 3, persist=False)
    vehicle.params.set("RC1_MIN", 1100, persist=False)
    svc.on_manual_control(as_received(manual(z=1000, y=1000)), "gcs", 10.0, 0.0)
    assert calls(vehicle)[-1][1] == 2000 * US and calls(vehicle)[-1][3] == 2000 * US


def test_manual_axes_to_pulses_round_as_arducopter():
    assert C.manual_axis_to_pulse_us(333, 1000, 2000, 1000, 2000.0) == 1666
    assert C.manual_axis_to_pulse_us(333, 1000, 2000, 1000, 2000.0, reverse=True) == 1333
    assert C.manual_axis_to_pulse_us(999, 1000, 2000, 0, 1000.0) == 1999


def test_overrides_lapse_after_rc_override_time_of_wall_time(svc, vehicle):
    svc.on_override(as_received(override(1500, 1500, 1500, 1500)), "gcs", 10.0, 0.0)
    svc.on_override(as_received(override(KEEP, KEEP, 1600)), "gcs", 11.0, 0.0)    # ch3 refreshed
    assert svc.next_due() == (float("inf"), 13.0)
    svc.poll(12.99, 500.0)                                    # sim time racing: nothing
    assert calls(vehicle, "rc_override_timeout") == []
    svc.poll(13.0, 500.0)
    assert calls(vehicle, "rc_override_timeout") == [(1, 2, 4)]
    svc.poll(14.0, 500.0)
    assert calls(vehicle, "rc_override_timeout") == [(1, 2, 4), (3,)]
    svc.poll(20.0, 500.0)
    assert len(calls(vehicle, "rc_override_timeout")) == 2 and svc.next_due() == (float("inf"), float("inf"))


def test_a_released_channel_does_not_lapse_and_minus_one_never_lapses(svc, vehicle):
    svc.on_override(as_received(override(1500, 1500)), "gcs", 10.0, 0.0)
    svc.on_override(as_received(override(0, 0)), "gcs", 10.5, 0.0)
    svc.poll(20.0, 0.0)
    assert calls(vehicle, "rc_override_timeout") == []
    vehicle.params.set("RC_OVERRIDE_TIME", -1, persist=False)
    svc.on_override(as_received(override(1500)), "gcs", 30.0, 0.0)
    svc.poll(3000.0, 0.0)
    assert calls(vehicle, "rc_override_timeout") == []


def test_rc_override_time_zero_refuses_overrides_with_the_reason(svc, vehicle, outbox):
    vehicle.params.set("RC_OVERRIDE_TIME", 0, persist=False)
    svc.on_override(as_received(override(1500)), "gcs", 10.0, 0.0)
    assert texts(outbox) == ["RC override ignored: RC_OVERRIDE_TIME is 0 (overrides disabled)"]
    svc.poll(100.0, 0.0)
    assert calls(vehicle, "rc_override_timeout") == []


def test_a_500_hz_stream_is_one_update_per_message_and_queues_nothing(svc, vehicle, outbox):
    for k in range(2500):                                     # 5 s at 500 Hz
        svc.on_manual_control(as_received(manual(x=k % 1000)), "gcs", 10.0 + k / 500.0, 0.0)
    assert len(calls(vehicle)) == 2500 and drained(outbox) == []
    assert svc.next_due()[1] == pytest.approx(10.0 + 2499 / 500.0 + 3.0)
