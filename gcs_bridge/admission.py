"""What the router takes from one UDP peer (sans-IO): load is shed by priority, never the keep-alive.

Each frame of a datagram is classed by its message id before it is parsed (a walk over the frame
headers, :func:`split_frames`, a few byte reads per frame):

* **keep-alive** (HEARTBEAT): always taken, up to :data:`KEEPALIVE_HZ` a wall second per peer (a GCS
  and the components behind a router beat once a second each);
* **control** (commands, mode, parameter and mission protocol, position targets, stream requests,
  TIMESYNC): taken while the peer's budget has a token;
* **bulk** (FTP, and every message the vehicle does not act on: the GCS's own telemetry, a companion's
  streams, unknown ids, bytes that are not whole frames): taken only while the budget is at least half
  full, so that a flood of bulk leaves half the burst and the whole refill to control.

The budget is a token bucket of :data:`PEER_RATE_HZ` frames a wall second (burst :data:`PEER_BURST`),
one token a frame. A frame not taken is dropped unparsed (counted by the router). ArduPilot parses
every byte of every link; this vehicle parses what a GCS can usefully send (1,000 frames a second from
one port) and sheds the rest, bulk first, so that one peer's flood costs a bounded amount of work and
the keep-alive of the link it shares with a GCS is never among what is dropped.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

KEEPALIVE, CONTROL, BULK = 0, 1, 2
PEER_RATE_HZ = 1000.0
PEER_BURST = 1000.0
KEEPALIVE_HZ = 20.0

_CONTROL_NAMES = (
    "COMMAND_LONG", "COMMAND_INT", "SET_MODE", "MISSION_SET_CURRENT", "SET_POSITION_TARGET_LOCAL_NED",
    "SET_POSITION_TARGET_GLOBAL_INT", "REQUEST_DATA_STREAM", "TIMESYNC", "PARAM_REQUEST_LIST",
    "PARAM_REQUEST_READ", "PARAM_SET", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM",
    "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_CLEAR_ALL",
)
#: message id -> class (absent: bulk)
CLASS_BY_ID = {mav.MAVLINK_MSG_ID_HEARTBEAT: KEEPALIVE}
CLASS_BY_ID.update({getattr(mav, f"MAVLINK_MSG_ID_{n}"): CONTROL for n in _CONTROL_NAMES})

_V1, _V2 = 0xFE, 0xFD


def split_frames(data: bytes) -> list[tuple[int, int, int]] | None:
    """``(start, end, msgid)`` of each MAVLink frame of a datagram, by its headers alone; None when
    the datagram is not a sequence of whole frames (garbage, a partial frame)."""
    out = []
    i, n = 0, len(data)
    while i < n:
        magic = data[i]
        if magic == _V2:
            if i + 10 > n:
                return None
            end = i + 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)   # + signature
            msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
        elif magic == _V1:
            if i + 6 > n:
                return None
            end = i + 8 + data[i + 1]
            msgid = data[i + 5]
        else:
            return None
        if end > n:
            return None
        out.append((i, end, msgid))
        i = end
    return out


class TokenBucket:
    """``rate`` tokens a wall second, at most ``burst``: :meth:`refill` to a wall time, then take."""

    __slots__ = ("rate", "burst", "tokens", "refilled")

    def __init__(self, rate: float, burst: float):
        self.rate = float(rate)
        self.burst = float(burst)
        self.tokens = self.burst
        self.refilled: float | None = None

    def refill(self, wall_time: float) -> float:
        """The tokens at ``wall_time`` (a clock that goes back adds none)."""
        if self.refilled is not None:
            self.tokens = min(self.burst, self.tokens + max(0.0, wall_time - self.refilled) * self.rate)
        self.refilled = wall_time
        return self.tokens


class PeerBudget:
    """The budget of one peer: :meth:`admit` a frame of a class at a wall time."""

    __slots__ = ("frames", "beats")

    def __init__(self):
        self.frames = TokenBucket(PEER_RATE_HZ, PEER_BURST)
        self.beats = TokenBucket(KEEPALIVE_HZ, KEEPALIVE_HZ)

    def admit(self, cls: int, wall_time: float) -> bool:
        frames = self.frames
        tokens = frames.refill(wall_time)
        if cls == KEEPALIVE:
            if self.beats.refill(wall_time) < 1.0:
                return False
            self.beats.tokens -= 1.0
            frames.tokens = max(0.0, tokens - 1.0)
            return True
        if tokens < (1.0 if cls == CONTROL else 0.5 * PEER_BURST):
            return False
        frames.tokens = tokens - 1.0
        return True
