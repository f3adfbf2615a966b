"""MAVLink 2 signing of one vehicle, per the specification (mavlink.io, "Message Signing"): the key,
the local timestamp, the replay check per signing stream and its persistence. Sans-IO: wall time is
passed in; the only file is the persisted timestamp (``path``), written atomically.

* **One local timestamp** (10 µs units since 2015-01-01 GMT) for every link of the vehicle: outgoing
  frames are stamped with max(wall clock, last timestamp + 1), and every accepted incoming frame
  raises it to its own timestamp (as the spec and pymavlink do).
* **Replay check per signing stream** ``(link id, system, component)``, shared by every socket and
  peer (not per UDP source): a frame is accepted only if its signature is right and its timestamp is
  greater than the last accepted one of its stream; a stream not seen before is accepted only if its
  timestamp is at most :data:`NEW_STREAM_WINDOW` (1 minute) behind the local timestamp. The
  signature is checked *before* the stream's timestamp moves (pymavlink moves it first, so a forged
  frame with a far-future timestamp would lock the real GCS out).
* **Persistence and the restart rule**: the local timestamp is saved to ``path`` every
  :data:`SAVE_PERIOD_S` wall seconds while it changes and at :meth:`SigningState.flush` (exit). At
  start the local timestamp is max(wall clock, saved + :data:`RESTART_LEAP`); with the 1-minute
  new-stream window this refuses every frame recorded before the last save (ArduPilot starts 1 minute
  past its stored timestamp likewise). After a hard kill the frames of the last save period are the
  window left open.
* **Unsigned traffic** (a documented choice, ArduPilot's list): RADIO_STATUS and RADIO (3DR/SiK
  radios cannot sign) are accepted unsigned; everything else unsigned or badly signed is dropped and
  counted. There is no "secure channel" exception (ArduPilot's USB): every link here is a socket.
"""
from __future__ import annotations

import hashlib
import json
import logging
import struct
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mav

from mission.fileio import atomic_write_text

log = logging.getLogger(__name__)

SIGNING_EPOCH = 1420070400           # 2015-01-01 in Unix seconds
UNITS_PER_S = 100_000                # signing timestamps count 10 µs
NEW_STREAM_WINDOW = 60 * UNITS_PER_S  # a new stream may be this far behind the local timestamp
RESTART_LEAP = 60 * UNITS_PER_S      # at start: saved timestamp + this (>= the save period)
SAVE_PERIOD_S = 10.0                 # wall seconds between saves of a changed timestamp
MAX_STREAMS = 256                    # streams remembered; the oldest is forgotten beyond this
UNSIGNED_OK = frozenset({mav.MAVLINK_MSG_ID_RADIO_STATUS, mav.MAVLINK_MSG_ID_RADIO})

_TS = struct.Struct("<IH")


def signing_key_from_passphrase(text: str) -> bytes:
    """The 32-byte signing key of a passphrase: sha256(text), as MAVProxy's ``signing setup TEXT``."""
    return hashlib.sha256(text.encode("utf-8")).digest()


def wall_to_timestamp(wall_time: float) -> int:
    """Unix seconds -> signing timestamp (10 µs units since 2015-01-01)."""
    return max(0, int((float(wall_time) - SIGNING_EPOCH) * UNITS_PER_S))


class SigningState:
    """Key, local timestamp and stream table of one vehicle (all its links share it).

    ``key``: 32 bytes; ``path``: where the timestamp persists (None: not persisted); ``wall_time``:
    Unix seconds now (the start of the restart rule)."""

    def __init__(self, key: bytes, path: str | Path | None = None, wall_time: float = 0.0):
        self.key = bytes(key)
        if len(self.key) != 32:
            raise ValueError("signing key must be 32 bytes")
        self.path = Path(path) if path else None
        self.streams: dict[tuple[int, int, int], int] = {}
        self.rejected = {"bad_signature": 0, "replay": 0, "old_stream": 0, "unsigned": 0}
        self.warnings: list[str] = []
        stored = self._load()
        self.timestamp = max(wall_to_timestamp(wall_time), stored + RESTART_LEAP if stored else 0)
        self._saved = stored
        self._last_save_wall: float | None = None
        self.save_error: str | None = None    # why the last save failed (the vehicle's storage health)

    # -- persistence ---------------------------------------------------------------------------
    def _load(self) -> int:
        if self.path is None or not self.path.exists():
            return 0
        try:
            d = json.loads(self.path.read_text(encoding="utf-8"))
            ts = d["timestamp"] if isinstance(d, dict) else None
            if isinstance(ts, bool) or not isinstance(ts, int) or not 0 <= ts < 1 << 48:
                raise ValueError("no valid 'timestamp'")
            return ts
        except (OSError, ValueError, RecursionError) as e:
            # unreadable: start from the wall clock (and say so); the file is rewritten at the next save
            self.warnings.append(f"{self.path}: unreadable signing timestamp ignored ({e})")
            return 0

    def save(self) -> bool:
        """Write the local timestamp now (atomically). False (and a log line) if it could not be."""
        if self.path is None:
            return True
        try:
            atomic_write_text(self.path, json.dumps({"timestamp": int(self.timestamp)}) + "\n")
        except OSError as e:
            if self.save_error is None:
                log.error("could not save the signing timestamp to %s: %s", self.path, e)
            self.save_error = f"{self.path.name}: {e.strerror or e}"
            return False
        self._saved = self.timestamp
        self.save_error = None
        return True

    def poll(self, wall_time: float) -> None:
        """Follow the wall clock; save a changed timestamp at most every :data:`SAVE_PERIOD_S` wall seconds."""
        self.timestamp = max(self.timestamp, wall_to_timestamp(wall_time))
        if self.path is None or self.timestamp == self._saved:
            return
        if self._last_save_wall is None or wall_time - self._last_save_wall >= SAVE_PERIOD_S:
            self._last_save_wall = float(wall_time)
            self.save()

    def flush(self) -> None:
        """Save at exit (a clean stop leaves no replay window)."""
        if self.timestamp != self._saved:
            self.save()

    # -- outgoing --------------------------------------------------------------------------------
    def next_timestamp(self, wall_time: float) -> int:
        """The timestamp to sign the next outgoing frame with (never goes backwards)."""
        self.timestamp = max(self.timestamp + 1, wall_to_timestamp(wall_time))
        return self.timestamp

    # -- incoming --------------------------------------------------------------------------------
    def check(self, msgbuf, src_system: int, src_component: int) -> bool:
        """True if the signed frame ``msgbuf`` (whole, with its 13-byte signature) is authentic and
        new on its stream; the stream's timestamp and the local timestamp then move forward."""
        buf = bytes(msgbuf)
        if len(buf) < 13:
            self.rejected["bad_signature"] += 1
            return False
        link_id = buf[-13]
        lo, hi = _TS.unpack(buf[-12:-6])
        ts = lo + (hi << 32)
        if hashlib.sha256(self.key + buf[:-6]).digest()[:6] != buf[-6:]:
            self.rejected["bad_signature"] += 1
            return False
        stream = (link_id, int(src_system), int(src_component))
        last = self.streams.get(stream)
        if last is not None:
            if ts <= last:
                self.rejected["replay"] += 1
                return False
        elif ts + NEW_STREAM_WINDOW < self.timestamp:
            self.rejected["old_stream"] += 1
            return False
        self.streams.pop(stream, None)
        self.streams[stream] = ts
        while len(self.streams) > MAX_STREAMS:
            self.streams.pop(next(iter(self.streams)))
        self.timestamp = max(self.timestamp, ts)
        return True

    def allow_unsigned(self, msg_id: int) -> bool:
        """The unsigned-traffic rule: only :data:`UNSIGNED_OK` message ids."""
        if msg_id in UNSIGNED_OK:
            return True
        self.rejected["unsigned"] += 1
        return False

    def install(self, parser) -> None:
        """Make a pymavlink parser check signatures with this state (shared by every peer)."""
        parser.signing.secret_key = self.key
        parser.signing.allow_unsigned_callback = lambda _mav, msg_id: self.allow_unsigned(msg_id)
        parser.check_signature = self.check   # pymavlink calls self.check_signature(msgbuf, sys, comp)
