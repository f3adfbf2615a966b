"""Fault scenarios: a YAML file of faults, each applied when its trigger fires (``slung-sitl run --faults
FILE``, the test kit's ``faults=`` marker option), in simulation time by the vehicle's navigation tick, so
that the same seed and the same scenario fly the same flight at any speed-up.

    faults:
      - at: 12.5                    # s of simulation time since boot
        wind: {speed: 8, direction: 270}
      - phase: fill                 # when a phase starts: a SAMPLE phase (approach, settle, dip, fill,
        after: 10                   #   ascend, abort) or a flight phase (takeoff, hold, fly, land, rtl_...)
        gps: "off"                  #   ... 10 s after it started
      - mode: LOITER                # when the vehicle is armed in a mode
        after: 5
        gps: "off"
      - item: 3                     # when the mission's item 3 becomes the current one
        motor: {motor: 1, thrust: 0}
      - at: 60
        set: {SIM_SLNG_CLOG: 0.9, BATT_LOW_VOLT: 10.8}   # any parameters

Each entry has exactly one trigger (``at``, ``phase``, ``mode``, ``item``), optionally ``after`` (s), and one
or more faults, the names of :data:`autopilot.faults.FAULTS`; each fires once. Errors are
:class:`physics.schema.ConfigError` naming the file, the entry and the key (the CLI's one line, exit 2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from autopilot.faults import FAULTS, fault_params
from autopilot.flight import Phase
from autopilot.modes import Mode
from autopilot.params import ParamStore
from mission.sample import SAMPLE_PHASES
from physics.schema import ConfigError, read_yaml_file

TRIGGERS = ("at", "phase", "mode", "item")
PHASES = tuple(str(p) for p in SAMPLE_PHASES) + tuple(str(p) for p in Phase)


@dataclass
class Entry:
    """One fault of a scenario: its trigger (``kind`` one of :data:`TRIGGERS`, ``value``), ``after`` (s),
    the parameter values it sets (checked), where it came from (``label``); ``due``: when it is to be
    applied (s; None until triggered), ``done``."""

    kind: str
    value: object
    after: float
    values: dict
    label: str
    due: float | None = None
    done: bool = False


@dataclass
class Scenario:
    entries: list[Entry] = field(default_factory=list)
    source: str = "<faults>"

    @classmethod
    def load(cls, path) -> "Scenario":
        return cls.from_data(read_yaml_file(path), str(path))

    @classmethod
    def from_data(cls, data, source: str = "<faults>") -> "Scenario":
        """A scenario from parsed YAML (a mapping with ``faults``: a list of entries, or the list itself)."""
        if isinstance(data, dict):
            unknown = [k for k in data if k != "faults"]
            if unknown:
                raise ConfigError(f"{source}: unknown key {unknown[0]!r} (known: faults)")
            data = data.get("faults")
        if not isinstance(data, list) or not data:
            raise ConfigError(f"{source}: 'faults' must be a list of entries (at/phase/mode/item, faults)")
        check = ParamStore()
        entries = []
        for i, e in enumerate(data):
            where = f"{source}: faults[{i}]"
            if not isinstance(e, dict):
                raise ConfigError(f"{where} must be a mapping, got {e!r}")
            known = set(TRIGGERS) | {"after"} | set(FAULTS)
            unknown = [k for k in e if k not in known]
            if unknown:
                raise ConfigError(f"{where}: unknown key {unknown[0]!r} (triggers: {', '.join(TRIGGERS)}, after; "
                                  f"faults: {', '.join(FAULTS)})")
            trig = [k for k in TRIGGERS if k in e]
            if len(trig) != 1:
                raise ConfigError(f"{where}: needs exactly one trigger of {', '.join(TRIGGERS)} (has "
                                  f"{', '.join(trig) or 'none'})")
            kind = trig[0]
            value = _trigger(kind, e[kind], where)
            after = e.get("after", 0.0)
            if isinstance(after, bool) or not isinstance(after, (int, float)) or not (0 <= after < 1e6) \
                    or not math.isfinite(after):
                raise ConfigError(f"{where}: after must be a number of seconds >= 0, got {after!r}")
            names = [k for k in e if k in FAULTS]
            if not names:
                raise ConfigError(f"{where}: no fault (known: {', '.join(FAULTS)})")
            values: dict = {}
            for name in names:
                try:
                    values.update(fault_params(name, e[name], check))
                except ConfigError as err:
                    raise ConfigError(f"{where}: {err}") from None
            entries.append(Entry(kind, value, float(after), values, f"{source} #{i}"))
        return cls(entries, source)

    # -- the vehicle's navigation tick ------------------------------------------------------------
    def due(self, t: float, phase: str, sample_phase: str, mode: str, item: int, armed: bool = True) -> list[Entry]:
        """The entries to apply at ``t`` (s), given the flight ``phase``, the SAMPLE item's ``sample_phase``
        (""), the ``mode`` name (a trigger only while ``armed``) and the mission's current ``item`` now;
        marks them done."""
        out = []
        for e in self.entries:
            if e.done:
                continue
            if e.due is None and _fires(e, t, phase, sample_phase, mode if armed else "", item):
                e.due = t + e.after if e.kind != "at" else max(float(e.value) + e.after, t)
            if e.due is not None and t + 1e-9 >= e.due:
                e.done = True
                out.append(e)
        return out

    def next_due(self) -> float:
        """s, the earliest time an entry falls due (timed, or triggered and waiting its ``after``); inf none."""
        ts = [e.due if e.due is not None else float(e.value) + e.after
              for e in self.entries if not e.done and (e.due is not None or e.kind == "at")]
        return min(ts, default=math.inf)

    @property
    def pending(self) -> bool:
        return any(not e.done for e in self.entries)


def _trigger(kind: str, v, where: str):
    if kind == "at":
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0 <= v < 1e7) or not math.isfinite(v):
            raise ConfigError(f"{where}: at must be a simulation time in seconds >= 0, got {v!r}")
        return float(v)
    if kind == "item":
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 65535:
            raise ConfigError(f"{where}: item must be a mission item number >= 1, got {v!r}")
        return int(v)
    if kind == "mode":
        try:
            return Mode(str(v).upper()).value
        except ValueError:
            raise ConfigError(f"{where}: mode {v!r} is not an ArduCopter mode name (e.g. LOITER, GUIDED, AUTO)") from None
    if str(v) not in PHASES:
        raise ConfigError(f"{where}: phase {v!r} is not one of {', '.join(PHASES)}")
    return str(v)


def _fires(e: Entry, t: float, phase: str, sample_phase: str, mode: str, item: int) -> bool:
    if e.kind == "at":
        return True
    if e.kind == "phase":
        return e.value in (phase, sample_phase)
    if e.kind == "mode":
        return e.value == mode
    return e.value == item
