"""A small pymavlink ground client (used by ``slung-sitl demo`` and the system tests).

It does what a ground station does over a real UDP socket: waits for the vehicle's heartbeat, beats
itself at 1 Hz (wall clock), uploads a mission with the MAVLink mission protocol, changes modes with
MAV_CMD_DO_SET_MODE (ArduCopter numbering), arms, starts the mission, and collects STATUSTEXT.
Every wait is bounded in wall-clock seconds.
"""
from __future__ import annotations

import threading
import time
from typing import Callable, Sequence

from pymavlink import mavutil

from autopilot.modes import MODE_NUMBERS, Mode

mavlink = mavutil.mavlink



class GroundClientError(RuntimeError):
    pass


class GroundClient:
    def __init__(self, url: str, source_system: int = 255, heartbeat: bool = True):
        self.conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=190,
                                               dialect="ardupilotmega", autoreconnect=True)
        self.target_system = 1
        self.target_component = 1
        self.texts: list[tuple[float, int, str]] = []
        self.last: dict[str, object] = {}
        self._lock = threading.Lock()
        self._beat = heartbeat
        self._stop = threading.Event()
        self._hb_thread: threading.Thread | None = None
        self.on_text: Callable[[int, str], None] | None = None

    # ---- plumbing -----------------------------------------------------------------------------
    def start_heartbeat(self) -> None:
        if self._hb_thread is None:
            self._hb_thread = threading.Thread(target=self._hb_loop, daemon=True)
            self._hb_thread.start()

    def pause_heartbeat(self, paused: bool) -> None:
        self._beat = not paused

    def _hb_loop(self) -> None:
        while not self._stop.wait(1.0):
            if self._beat:
                try:
                    with self._lock:
                        self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                except OSError:
                    pass

    def close(self) -> None:
        self._stop.set()
        try:
            self.conn.close()
        except OSError:
            pass

    def _record(self, m) -> None:
        t = m.get_type()
        self.last[t] = m
        if t == "STATUSTEXT":
            self.texts.append((time.monotonic(), m.severity, m.text))
            if self.on_text:
                self.on_text(m.severity, m.text)

    def recv(self, types=None, timeout: float = 1.0, cond=None):
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.conn.recv_match(blocking=True, timeout=min(left, 0.2))
            if m is None:
                continue
            if m.get_type() == "BAD_DATA":
                continue
            self._record(m)
            if self.target_system is not None and m.get_srcSystem() != self.target_system:
                continue
            if types is None or m.get_type() in types:
                if cond is None or cond(m):
                    return m

    def wait_heartbeat(self, timeout: float = 10.0):
        """The first autopilot HEARTBEAT (component 1) of any system: that system is flown from now on."""
        prev, self.target_system = self.target_system, None
        m = self.recv({"HEARTBEAT"}, timeout, cond=lambda m: m.get_srcComponent() == 1)
        if m is None:
            self.target_system = prev
            raise GroundClientError("no heartbeat from the vehicle")
        self.target_system = m.get_srcSystem()
        self.conn.target_system = self.target_system
        self.conn.target_component = 1
        with self._lock:
            self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        return m

    def command(self, cmd: int, *params: float, timeout: float = 3.0, retries: int = 3) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        for attempt in range(retries):
            with self._lock:
                self.conn.mav.command_long_send(self.target_system, self.target_component, cmd, attempt, *p)
            ack = self.recv({"COMMAND_ACK"}, timeout, cond=lambda m: m.command == cmd)
            if ack is not None:
                return int(ack.result)
        raise GroundClientError(f"no COMMAND_ACK for command {cmd}")

    def set_mode(self, name: str, timeout: float = 5.0) -> None:
        num = MODE_NUMBERS[Mode(name)]
        res = self.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, num)
        if res != mavlink.MAV_RESULT_ACCEPTED:
            raise GroundClientError(f"mode {name} refused (result {res})")
        if self.recv({"HEARTBEAT"}, timeout, cond=lambda m: m.get_srcComponent() == 1 and m.custom_mode == num) is None:
            raise GroundClientError(f"heartbeat never showed mode {name}")

    def wait_armable(self, timeout: float = 10.0) -> None:
        bit = mavlink.MAV_SYS_STATUS_PREARM_CHECK
        if self.recv({"SYS_STATUS"}, timeout, cond=lambda m: m.onboard_control_sensors_health & bit) is None:
            raise GroundClientError("vehicle never reported pre-arm checks healthy")

    def arm(self) -> None:
        res = self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if res != mavlink.MAV_RESULT_ACCEPTED:
            raise GroundClientError(f"arming refused (result {res}): {self.texts[-1][2] if self.texts else ''}")

    # ---- missions -----------------------------------------------------------------------------
    def upload_mission(self, items: Sequence, timeout: float = 5.0) -> int:
        """Upload ``mission.items.MissionItem``s (seq 0 = home) with MISSION_ITEM_INT; returns the ACK type."""
        n = len(items)
        with self._lock:
            self.conn.mav.mission_count_send(self.target_system, self.target_component, n,
                                             mavlink.MAV_MISSION_TYPE_MISSION)
        deadline = time.monotonic() + timeout + 0.5 * n
        while time.monotonic() < deadline:
            m = self.recv({"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"}, 2.0)
            if m is None:
                continue
            if m.get_type() == "MISSION_ACK":
                return int(m.type)
            it = items[m.seq]
            with self._lock:
                self.conn.mav.mission_item_int_send(
                    self.target_system, self.target_component, it.seq, int(it.frame), int(it.command),
                    1 if it.seq == 0 else 0, int(it.autocontinue), it.param1, it.param2, it.param3, it.param4,
                    int(round(it.x * 1e7)), int(round(it.y * 1e7)), float(it.z), mavlink.MAV_MISSION_TYPE_MISSION)
        raise GroundClientError("mission upload timed out")

    # ---- parameters ---------------------------------------------------------------------------
    def set_param(self, name: str, value: float, timeout: float = 3.0, retries: int = 3) -> float:
        """PARAM_SET and wait for the PARAM_VALUE echo; returns the value in force."""
        for _ in range(retries):
            with self._lock:
                self.conn.mav.param_set_send(self.target_system, self.target_component, name.encode(),
                                             float(value), mavlink.MAV_PARAM_TYPE_REAL32)
            m = self.recv({"PARAM_VALUE"}, timeout, cond=lambda m: m.param_id == name)
            if m is not None:
                return float(m.param_value)
        raise GroundClientError(f"no PARAM_VALUE for {name}")
