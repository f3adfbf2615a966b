"""A dronekit (dronekit2) script overriding RC channels as dronekit's documentation writes it, run in its
own process by tests/system/test_rc_clients.py (the protocol path of dronekit's ``channel_overrides``
example, kept here so that CI without the example's checkout tests it).

    python dronekit_rc_client.py UDP_PORT

The channels as the vehicle reports them (RC_CHANNELS), ``channels.overrides`` set, the channels read
back until they show the overrides (held a second: channel 5 is the flight-mode switch), the overrides
cleared, read back again. One line per step, "DONE" last.
"""
from __future__ import annotations

import json
import sys
import time

from dronekit import connect
from dronekit_client import say, wait


def channels(vehicle):
    return {k: vehicle.channels[k] for k in "12345678"}


def main(port: int) -> int:
    vehicle = connect(f"udpin:127.0.0.1:{port}", wait_ready=True, timeout=60, heartbeat_timeout=30)
    wait(lambda: vehicle.channels["1"] is not None, 10, "channels")
    say("BEFORE", json.dumps(channels(vehicle)))
    vehicle.channels.overrides = {"1": 1600, "3": 1200, "5": 1295}
    wait(lambda: channels(vehicle)["1"] == 1600 and channels(vehicle)["3"] == 1200, 5, "overridden")
    say("OVERRIDDEN", json.dumps(channels(vehicle)))
    time.sleep(1.0)                                  # (the flight-mode switch is debounced: 200 ms)
    vehicle.channels.overrides = {}
    wait(lambda: channels(vehicle)["1"] == 1500 and channels(vehicle)["3"] == 1000, 5, "released")
    say("RELEASED", json.dumps(channels(vehicle)))
    vehicle.close()
    say("DONE")
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1])))
