"""Flight recorder: samples the vehicle at a fixed simulation-time rate for the flight report.

Pure bookkeeping in simulation time; the report (``slung_sitl.report``) turns a recording into JSON,
Markdown and a PNG figure.
"""
from __future__ import annotations

import math

import numpy as np

from autopilot.logrow import LR
from autopilot.watch import NW_EPS_T
from physics.layout import AUX, X
from physics.plant import Outputs
from physics.state import State

FIELDS = ("t", "x", "y", "z", "vx", "vy", "vz", "lx", "ly", "lz", "swing", "tension", "taut", "fill_ml",
          "submerged", "batt_v", "batt_a", "energy_wh", "mah", "armed", "landed", "load_ground",
          "goal_x", "goal_y")     # the commanded position (the navigation target's goal), local ENU m


#: samples kept as taken (the state and the plant's outputs, both read-only) before their rows are made:
#: a sample costs little in the real-time loop's wake, and the rows are made a batch at a time
BATCH = 50


class FlightRecorder:
    def __init__(self, rate_hz: float = 10.0):
        self.dt = 1.0 / rate_hz
        self._next = 0.0
        self._rows: list[tuple] = []
        self._taken: list[tuple] = []      # (t, state, truth, armed, goal x, goal y) not yet in _rows
        self.phases: list[tuple[float, str]] = []   # (t, phase label) changes
        self.modes: list[tuple[float, str]] = []
        self.messages: list[tuple[float, int, str]] = []
        self.failsafes: list[tuple[float, str]] = []
        self._last_phase = None
        self._last_mode = None
        self._fs_seen: set[str] = set()

    @property
    def next_due(self) -> float:
        """s, the time from which :meth:`sample` takes the next sample (at ``t + NW_EPS_T >= next_due``)."""
        return self._next

    def sample(self, vehicle, force: bool = False) -> bool:
        """Take a sample of ``vehicle`` if one is due (``force``: now, as at the disarm); True if it did
        (SMART_RTL's path is sampled then too: :mod:`autopilot.srtl`)."""
        t = vehicle.time_s
        if t + NW_EPS_T < self._next and not force:
            return False
        self._take(t, vehicle.loop.state, vehicle.truth, vehicle)
        return True

    def _labels(self, t: float, vehicle) -> None:
        """The changes of the phase label, the mode and the failsafes since the last sample."""
        ex = vehicle.executor
        phase = (ex.sample_phase if ex is not None else "") or vehicle.flight.phase
        mode = vehicle.mode.value
        label = f"{mode}:{phase}"
        if label != self._last_phase:
            self.phases.append((t, label))
            self._last_phase = label
        if mode != self._last_mode:
            self.modes.append((t, mode))
            self._last_mode = mode
        for fs in sorted(vehicle.failsafes):
            if fs not in self._fs_seen:
                self._fs_seen.add(fs)
                self.failsafes.append((t, fs))

    def sample_rows(self, rows: np.ndarray, vehicle) -> int:
        """The samples due at the navigation boundaries of ``rows`` (onboard-log rows,
        :data:`autopilot.logrow.LR`, oldest first) that a watched run passed (:mod:`autopilot.watch`):
        what :meth:`sample` would have taken at each of them (the mode, the phase and the failsafes
        cannot change inside a watched run: they are the vehicle's now). Returns the number taken."""
        n = 0
        plant = vehicle.loop.plant
        for r in rows:
            t = float(r[LR.T])
            if t + NW_EPS_T >= self._next:
                x = r[LR.X:LR.X + X.SIZE].copy()
                self._take(t, State(t, x), Outputs(t, x, r[LR.AUX:LR.AUX + AUX.SIZE].copy(), plant), vehicle)
                n += 1
        return n

    def _take(self, t: float, state, truth, vehicle) -> None:
        self._next = t + self.dt
        self._labels(t, vehicle)
        goal = vehicle.shaper.goal
        self._taken.append((t, state, truth, float(vehicle.armed), float(goal[0]), float(goal[1])))
        if len(self._taken) >= BATCH:
            self._make_rows()

    def _make_rows(self) -> None:
        for t, st, tr, armed, gx, gy in self._taken:
            self._rows.append((
                t, *map(float, st.pos), *map(float, st.vel), *map(float, tr.load_pos), float(tr.cable_angle),
                float(tr.tension), float(tr.taut), float(tr.fill_ml), float(tr.submerged_fraction),
                float(tr.battery_voltage), float(tr.battery_current), float(tr.energy_drawn_wh),
                float(tr.charge_drawn_mah), armed, float(st.landed), float(tr.load_on_ground), gx, gy,
            ))
        self._taken.clear()

    @property
    def rows(self) -> list[tuple]:
        """The samples, one tuple of :data:`FIELDS` each, oldest first."""
        if self._taken:
            self._make_rows()
        return self._rows

    def note(self, t: float, severity: int, text: str) -> None:
        self.messages.append((t, severity, text))

    def arrays(self) -> dict[str, np.ndarray]:
        if not self.rows:
            return {k: np.zeros(0) for k in FIELDS}
        a = np.array(self.rows)
        return {k: a[:, i] for i, k in enumerate(FIELDS)}

    def summary(self, home=(0.0, 0.0, 0.0), sample_phases=("approach", "settle", "dip", "fill", "ascend")) -> dict:
        a = self.arrays()
        if a["t"].size == 0:
            return {"duration_s": 0.0}
        t = a["t"]
        out: dict = {"duration_s": float(t[-1] - t[0])}
        # phase durations
        spans = []
        for i, (t0, label) in enumerate(self.phases):
            t1 = self.phases[i + 1][0] if i + 1 < len(self.phases) else float(t[-1])
            spans.append({"phase": label, "start_s": round(t0, 2), "duration_s": round(t1 - t0, 2)})
        out["phases"] = spans
        out["sample_volume_ml"] = float(a["fill_ml"][-1])
        fill_t = [s for s in spans if s["phase"].endswith(":fill")]
        out["fill_time_s"] = round(sum(s["duration_s"] for s in fill_t), 2)
        # station keeping during the fill: the horizontal error from the commanded point (the sample
        # point: the navigation target's goal), and separately its spread about its own mean
        mask = np.zeros_like(t, dtype=bool)
        for s in fill_t:
            mask |= (t >= s["start_s"] - 1e-9) & (t < s["start_s"] + s["duration_s"] - 1e-9)   # (the next phase starts there)
        if mask.any():
            x, y = a["x"][mask], a["y"][mask]
            err = np.hypot(x - a["goal_x"][mask], y - a["goal_y"][mask])
            out["fill_station_rms_m"] = float(np.sqrt(np.mean(err ** 2)))
            out["fill_station_max_m"] = float(np.max(err))
            spread = np.hypot(x - np.mean(x), y - np.mean(y))
            out["fill_station_spread_m"] = float(np.sqrt(np.mean(spread ** 2)))
        dip_start = min((s["start_s"] for s in spans if s["phase"].endswith(":dip")), default=None)
        swing = np.degrees(a["swing"])
        taut = a["taut"] > 0.5
        air = taut & (a["landed"] < 0.5)
        # the phase label of every row (phases are change points)
        label = np.empty(t.size, dtype=object)
        for i, (t0, lab) in enumerate(self.phases):
            label[t >= t0 - 1e-9] = lab
        moving = np.array([str(x).split(":")[-1] in ("approach", "fly", "rtl_climb", "rtl_return")
                           for x in label], dtype=bool)
        lifted = np.flatnonzero(air)
        if lifted.size:
            t_lift = t[lifted[0]]
            first = air & (t <= t_lift + 5.0)
            out["max_swing_liftoff_deg"] = float(np.max(swing[first]))   # the canister swings in under the quad
        before = air & moving & ((t < dip_start) if dip_start is not None else True)
        out["max_swing_transit_deg"] = float(np.max(swing[before])) if before.any() else 0.0
        if dip_start is not None:
            after = air & moving & (t > dip_start) & (a["submerged"] <= 0.0)
            out["max_swing_after_dip_deg"] = float(np.max(swing[after])) if after.any() else 0.0
        out["max_tension_n"] = float(np.max(a["tension"]))
        out["energy_wh"] = float(a["energy_wh"][-1] - a["energy_wh"][0])
        out["charge_mah"] = float(a["mah"][-1] - a["mah"][0])
        out["min_battery_v"] = float(np.min(a["batt_v"]))
        out["final_distance_from_home_m"] = float(math.hypot(a["x"][-1] - home[0], a["y"][-1] - home[1]))
        out["landed"] = bool(a["landed"][-1] > 0.5)
        out["disarmed"] = bool(a["armed"][-1] < 0.5)
        out["canister_on_ground"] = bool(a["load_ground"][-1] > 0.5)
        out["failsafes"] = [{"t": round(tt, 2), "name": n} for tt, n in self.failsafes]
        return out
