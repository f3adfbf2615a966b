"""The onboard log's encoding: the vehicle's rows (:mod:`autopilot.logrow`) and events
(:mod:`autopilot.onboard_log`) turned into the messages of :mod:`gcs_bridge.dataflash.messages`, one
log at a time (:class:`Session`: the header, the events, the blocks of rows).

A block of rows is encoded at once: for each period the rows that start a new slot of it (the
message's rate), the quantities of :data:`gcs_bridge.dataflash.fields.PER_ROW` computed once for the
rows that need them, every field of a group of messages due together (:data:`fields.FIELDS`) gathered
in one indexing and packed by one :class:`~gcs_bridge.dataflash.format.RowPacker` call, the groups
then put in time order.
"""
from __future__ import annotations

import math

import numpy as np

from autopilot.logrow import LR
from autopilot.ticks import MODE_OFF
from gcs_bridge import convert as C
from gcs_bridge.dataflash import format as fmt
from gcs_bridge.dataflash.fields import (BLOCKWIDE_FNS, BLOCKWIDE_WIDTH, CRASH_CHECK, EVENT_IDS, FAILSAFE_SUBSYS,
                                         FIELDS, FRAME_CLASSES, FRAME_TYPES, PER_ROW_FNS, PER_ROW_WIDTH, PERIODIC)
from gcs_bridge.dataflash.format import RowPacker
from gcs_bridge.dataflash.messages import BITS, BY_NAME, MESSAGES
from gcs_bridge.identity import VERSION_TEXT
from physics.drive import ocv

NAN = math.nan

SLOT_EPS = 1e-6          # s: a row at t counts in the slot of t + SLOT_EPS (rows sit on the 20 ms grid)
_ZERO = LR.SIZE + PER_ROW_WIDTH + BLOCKWIDE_WIDTH    # the zeros column of a block's source matrix
_BASE = {"R": 0, "V": LR.SIZE, "B": LR.SIZE + PER_ROW_WIDTH, "0": _ZERO}


class _Group:
    """Messages due at the same rows (the same period, the same controller): their fields gathered
    from a block's source matrix in one indexing, packed in one call."""

    def __init__(self, period: float, ctrl, names, session: "Session"):
        self.period, self.ctrl = period, ctrl
        self.packer = RowPacker([BY_NAME[n] for n in names])
        terms = [t for n in names for t in FIELDS[n]]
        self.per_row = any(src == "V" for src, *_ in terms)
        self.terms = terms
        self.cols = np.array([_BASE[src] + col for src, col, _, _ in terms])
        self.rebase(session)

    def rebase(self, s: "Session") -> None:
        """The multipliers and offsets with the session's values (home, origin, the loop rate ...)."""
        self.mul = np.array([s.resolve(m) for _, _, m, _ in self.terms])
        self.add = np.array([s.resolve(a) for _, _, _, a in self.terms])

    def values(self, A: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return A[np.ix_(idx, self.cols)] * self.mul + self.add


# ---- one log -----------------------------------------------------------------------------------------
class Session:
    """One log being encoded: what it knows besides the rows (``start``: the vehicle's
    :class:`autopilot.onboard_log.LogStart`; ``epoch``: the UTC time of simulation time 0, s since
    1970, or None: no GPS time) and in which slot of its period each group last went out."""

    def __init__(self, start, epoch: float | None = None):
        self.start = start
        self.origin = start.origin
        self.home = tuple(start.home)
        self.plant = start.plant
        self.params = {name: value for name, value, _ in start.params}
        self.epoch = epoch
        pp = self.plant.params
        self.r_int = float(pp.battery_internal_resistance)
        self.v_full = float(ocv(1.0, pp.battery_cells))
        self.mission = list(start.mission)
        self.last_t = float(start.t)
        self._slot: dict[float, float] = {}
        self._groups = None

    def resolve(self, x) -> float:
        """A term's multiplier or offset: a number, or one of the session's values by name."""
        if not isinstance(x, str):
            return float(x)
        return {"-home_z": -self.home[2], "origin_alt": self.origin.alt0, "r_int": self.r_int,
                "1/v_full": 1.0 / self.v_full, "loop_hz": float(self.params.get("SCHED_LOOP_RATE", 0))}[x]

    def gps_time(self, t: float) -> tuple[int, float]:
        """(GPS week, seconds into it) at simulation time ``t`` ((0, 0.0) without an epoch)."""
        if self.epoch is None:
            return 0, 0.0
        return C.unix_to_gps_week_s(self.epoch + t)

    def groups(self) -> list[_Group]:
        """The periodic messages LOG_BITMASK enables, grouped by (period, controller), in table order."""
        if self._groups is None:
            mask = int(self.params.get("LOG_BITMASK", 0))
            by: dict = {}
            for name, (bits, period, fast, fast_period, ctrl) in PERIODIC.items():
                if mask == 0 or (bits and not (mask & bits)):
                    continue
                p = fast_period if (fast and mask & fast) else period
                by.setdefault((p, ctrl), []).append(name)
            self._groups = [_Group(p, ctrl, names, self) for (p, ctrl), names in by.items()]
        return self._groups

    def rows(self, R: np.ndarray) -> bytes:
        """The messages due at the rows ``R`` (time order), in time order."""
        n = len(R)
        if n == 0:
            return b""
        t = R[:, LR.T]
        groups = self.groups()
        starts = {}
        for p in {g.period for g in groups}:
            k = np.floor((t + SLOT_EPS) / p)
            prev = np.concatenate(([self._slot.get(p, -1.0)], k[:-1]))
            starts[p] = np.flatnonzero(k != prev)
            self._slot[p] = float(k[-1])
        sel = []
        for g in groups:
            idx = starts[g.period]
            if g.ctrl is not None:
                idx = idx[(R[idx, LR.KIND] == g.ctrl) & (R[idx, LR.MODE] > MODE_OFF)]
            sel.append(idx)
        self.last_t = float(t[-1])
        if not any(len(i) for i in sel):
            return b""
        V = np.full((n, PER_ROW_WIDTH), NAN)
        slow = [i for g, i in zip(groups, sel) if g.per_row and len(i)]
        if slow:
            for i in (np.unique(np.concatenate(slow)) if len(slow) > 1 else slow[0]).tolist():
                row = ()
                for _, fn, _ in PER_ROW_FNS:
                    row += fn(R, i, self)
                V[i] = row
        A = np.concatenate([R, V] + [fn(R, self) for _, fn, _ in BLOCKWIDE_FNS] + [np.zeros((n, 1))], axis=1)
        pieces, keys = [], []
        for gi, (g, idx) in enumerate(zip(groups, sel)):
            if len(idx):
                pieces.append(g.packer.pack(g.values(A, idx)).reshape(len(idx), g.packer.record))
                keys.append(idx * len(groups) + gi)
        return pieces[0].tobytes() if len(pieces) == 1 else _interleave(pieces, keys)

    # ---- the events ------------------------------------------------------------------------------
    def event(self, t: float, kind: str, data) -> bytes:
        self.last_t = t
        if kind == "MSG":
            return message(t, data[1])
        if kind == "MODE":
            return BY_NAME["MODE"].pack(t, data, data, 0)
        if kind == "EV":
            return BY_NAME["EV"].pack(t, EVENT_IDS[data])
        if kind == "ERR":
            what, name, code = data
            sub = CRASH_CHECK if what == "crash" else FAILSAFE_SUBSYS.get(name, 0)
            return BY_NAME["ERR"].pack(t, sub, code)
        if kind == "PARM":
            name, value, default = data
            self.params[name] = value
            if name == "LOG_BITMASK":
                self._groups = None
            elif name == "SCHED_LOOP_RATE" and self._groups is not None:
                for g in self._groups:
                    g.rebase(self)
            return BY_NAME["PARM"].pack(t, name, value, default)
        if kind == "HOME":
            self.home = tuple(data)
            for g in self._groups or ():
                g.rebase(self)
            return BY_NAME["EV"].pack(t, EVENT_IDS["set_home"]) + self.origin_message(t, 1, self.home)
        if kind == "MISSION":
            self.mission = list(data)
            return self.mission_messages(t)
        if kind == "CMD":
            seq, items = data
            self.mission = list(items)
            if int(self.params.get("LOG_BITMASK", 0)) & BITS["CMD"] and 0 <= seq < len(items):
                return self.command(t, items[seq])
            return b""
        raise ValueError(f"unknown log event {kind!r}")

    def command(self, t: float, item) -> bytes:
        return BY_NAME["CMD"].pack(t, len(self.mission), item.seq, item.command, item.param1, item.param2,
                                   item.param3, item.param4, item.x, item.y, item.z, item.frame)

    def mission_messages(self, t: float) -> bytes:
        """ArduPilot's Write_EntireMission: "New mission", then a CMD per item."""
        out = bytearray(message(t, "New mission"))
        for item in self.mission:
            out += self.command(t, item)
        return bytes(out)

    def origin_message(self, t: float, kind: int, enu) -> bytes:
        lat, lon, alt = self.origin.to_geodetic(*enu)
        return BY_NAME["ORGN"].pack(t, kind, lat, lon, alt)

    def header(self) -> bytes:
        """The start of the log: the self-description, every parameter, the firmware, the mission,
        then the vehicle's start-up messages (frame, mode, origin and home), as ArduCopter's."""
        s, t = self.start, self.start.t
        out = bytearray(fmt.header(MESSAGES, BY_NAME["UNIT"], BY_NAME["MULT"], BY_NAME["FMTU"], t))
        parm = BY_NAME["PARM"]
        for name, value, default in s.params:
            out += parm.pack(t, name, value, default)
        out += message(t, VERSION_TEXT)
        if s.meta.get("controller"):
            out += message(t, f"Controller: {s.meta['controller']}")
        out += self.mission_messages(t)
        cls = FRAME_CLASSES.get(int(self.params.get("FRAME_CLASS", 1)), "UNKNOWN")
        typ = FRAME_TYPES.get(int(self.params.get("FRAME_TYPE", 0)), "UNKNOWN")
        out += message(t, f"Frame: {cls}/{typ}")
        out += BY_NAME["MODE"].pack(t, s.mode, s.mode, 0)
        out += self.origin_message(t, 0, (0.0, 0.0, 0.0))
        out += self.origin_message(t, 1, self.home)
        return bytes(out)


def _interleave(pieces, keys) -> bytes:
    """The records of several groups (``pieces[g]``: one record per row, ``keys[g]`` their order
    keys) in key order."""
    lengths = np.concatenate([np.full(len(k), p.shape[1]) for p, k in zip(pieces, keys)])
    src = np.concatenate([p.reshape(-1) for p in pieces])
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    order = np.argsort(np.concatenate(keys), kind="stable")
    ln = lengths[order]
    out_starts = np.concatenate(([0], np.cumsum(ln)[:-1]))
    gather = np.repeat(starts[order] - out_starts, ln) + np.arange(int(ln.sum()))
    return src[gather].tobytes()


def message(t: float, text: str) -> bytes:
    return BY_NAME["MSG"].pack(t, text)


def dsf(t: float, dropped: int, blocks: int, nbytes: int, free_min: int, free_max: int, free_now: int) -> bytes:
    return BY_NAME["DSF"].pack(t, dropped, blocks, nbytes, free_min, free_max, free_now)
