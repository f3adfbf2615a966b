"""Small types every layer above the plant shares: the outcome of a request (:class:`Result`), what the
vehicle tells the ground (:class:`Event`) and message severities (:class:`Severity`, MAV_SEVERITY's
numbers; this package imports no MAVLink)."""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, IntEnum


class Label(str, Enum):
    """A vocabulary of names (flight phases, mission states, event kinds, ...): each member is its
    value as a string (``Phase.IDLE == "idle"``, ``f"{Phase.IDLE}"`` is ``idle``), so that reports,
    telemetry and logs show the name while code compares members."""

    def __str__(self) -> str:
        return str.__str__(self)

    def __format__(self, spec: str) -> str:
        return str.__format__(str.__str__(self), spec)


class EventKind(Label):
    STATUSTEXT = "statustext"        # severity 0..7 (MAV_SEVERITY), text
    ITEM_REACHED = "item_reached"    # seq
    MISSION_CURRENT = "mission_current"   # seq
    MODE = "mode"                    # data["mode"]
    ARMED = "armed"
    DISARMED = "disarmed"


class Severity(IntEnum):
    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


@dataclass(frozen=True)
class Result:
    """Outcome of a command: ``ok`` or refused with a human-readable ``reason`` (for STATUSTEXT)."""

    ok: bool
    reason: str = ""
    # "accepted" | "denied" | "failed" | "unsupported" | "temporarily_rejected" | "in_progress", or the
    # lower-case name of a MAV_MISSION_RESULT (e.g. "invalid_param5_x") for mission refusals
    code: str = "accepted"

    @staticmethod
    def accepted() -> "Result":
        return Result(True, "", "accepted")

    @staticmethod
    def denied(reason: str) -> "Result":
        return Result(False, reason, "denied")

    @staticmethod
    def failed(reason: str) -> "Result":
        return Result(False, reason, "failed")

    @staticmethod
    def temporarily_rejected(reason: str) -> "Result":
        return Result(False, reason, "temporarily_rejected")

    @staticmethod
    def unsupported(reason: str = "unsupported") -> "Result":
        return Result(False, reason, "unsupported")


@dataclass(frozen=True)
class Event:
    """Something the bridge should tell the GCS about.

    kind: an :class:`EventKind` (statustext: severity 0..7 as MAV_SEVERITY, text; item_reached,
    mission_current: seq; mode: data["mode"]; armed; disarmed)
    """

    kind: EventKind
    text: str = ""
    severity: int = Severity.INFO
    seq: int = -1
    data: dict = field(default_factory=dict)
