"""The outgoing side of the protocol core, shared by every microservice: the two encoders (the
vehicle's and the canister's), the signing clock, the queue of frames to send and STATUSTEXT chunking.

A service calls :meth:`Outbox.send` (or :meth:`Outbox.statustext`) with a message built by one of
the encoders and a peer (``None`` = every known peer / output); the router drains the queue in
``MavlinkCore.poll`` (answers to what ``receive`` handled go out with the next poll). No sockets, no clock of its own: the router sets
:attr:`Outbox.wall_time` (Unix seconds) before any service runs, and that time stamps the signature
(10 µs units since 2015-01-01) and every frame handed to ``frame_sink`` (the ``.tlog`` writer).

A message whose value does not fit its field is dropped (counted as ``handler_errors``), never
raised: one bad value must not break the link.
"""
from __future__ import annotations

import logging
import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge import convert as C
from gcs_bridge.signing import SigningState

log = logging.getLogger(__name__)

#: wall seconds an identical STATUSTEXT to the same peer is held back (ArduPilot throttles the texts a
#: stream of external inputs triggers the same way: first at once, repeats suppressed for 5 s)
REPEAT_S = 5.0
MAX_REMEMBERED_TEXTS = 256


def link_of(peer):
    """The link a peer is on, as a peer to send to: for a UDP peer of the adapter (``("udp", output,
    address)``) its output's every GCS (``("udp", output, None)``: the output's HOST:PORT and the
    GCSs learned on it); any other peer (a TCP client, a test's name) is a link of its own."""
    if isinstance(peer, tuple) and len(peer) == 3 and peer[0] == "udp":
        return ("udp", peer[1], None)
    return peer


class _Sink:
    """What a pymavlink encoder writes into: the packed frames of one ``send``."""

    def __init__(self):
        self.frames: list[bytes] = []

    def write(self, b) -> None:
        self.frames.append(bytes(b))


class Outbox:
    """Encoders, signing clock and send queue of one vehicle (and its canister).

    ``enc`` encodes as (``sysid``, ``compid``), ``load_enc`` as (``load_sysid``, ``load_compid``),
    ``winch_enc`` as (``sysid``, MAV_COMP_ID_WINCH); with
    a ``signing_key`` (32 bytes) both sign every frame, stamped by the vehicle's one
    :class:`gcs_bridge.signing.SigningState` (``signing``; made from the key when not given).
    ``stats`` is the router's counter dict (``tx_frames`` and ``handler_errors`` are counted here)."""

    def __init__(self, sysid: int, compid: int, load_sysid: int, load_compid: int,
                 signing_key: bytes | None = None, frame_sink=None, stats: dict | None = None,
                 signing: SigningState | None = None):
        if signing is None and signing_key is not None:
            signing = SigningState(signing_key)
        self.signing = signing
        self.signing_key = signing.key if signing is not None else None
        self.frame_sink = frame_sink
        self.stats = stats if stats is not None else {"tx_frames": 0, "handler_errors": 0}
        self._sink = _Sink()
        self.enc = mav.MAVLink(self._sink, int(sysid), int(compid))
        self.load_enc = mav.MAVLink(self._sink, int(load_sysid), int(load_compid))
        self.winch_enc = mav.MAVLink(self._sink, int(sysid), mav.MAV_COMP_ID_WINCH)   # the winch component's
        for e in (self.enc, self.load_enc, self.winch_enc):
            if self.signing_key is not None:
                e.signing.secret_key = self.signing_key
                e.signing.sign_outgoing = True
                e.signing.link_id = 0
        self._out: list[tuple[object, bytes]] = []
        self._statustext_id = 0
        self._recent: dict = {}    # (peer, severity, text) -> [wall time sent, repeats held back since]
        self.wall_time = 0.0
        #: the adapter's ``peer -> bytes that may still be queued for it`` (a TCP client's room), which
        #: bulk answers (FTP bursts, parameter lists) respect; None: no limit known (UDP)
        self.space_of = None

    def tx_space(self, peer) -> float:
        """Bytes the link to ``peer`` can take now (inf: unknown, as for UDP)."""
        return math.inf if self.space_of is None else self.space_of(peer)

    def _sign_clock(self, enc) -> None:
        """Signing timestamps follow the wall clock and never go backwards (the shared state's)."""
        if self.signing is not None:
            enc.signing.timestamp = self.signing.next_timestamp(self.wall_time)

    def send(self, msg, peer=None, enc=None) -> None:
        """Pack ``msg`` with ``enc`` (default: the vehicle's encoder) and queue it for ``peer``."""
        enc = enc or self.enc
        if self.signing is not None:
            self._sign_clock(enc)
        try:
            enc.send(msg)
        except Exception as e:  # a value that does not fit its field: drop the message, not the link
            self.stats["handler_errors"] += 1
            log.warning("could not encode %s: %s", msg.get_type(), e)
            self._sink.frames.clear()
            return
        if self.signing is not None:   # pymavlink counted on by one per frame it signed
            self.signing.timestamp = max(self.signing.timestamp, enc.signing.timestamp)
        for f in self._sink.frames:
            self._out.append((peer, f))
            self.stats["tx_frames"] += 1
            if self.frame_sink is not None:
                try:
                    self.frame_sink(self.wall_time, f)
                except Exception:  # logging must never break the link
                    pass
        self._sink.frames.clear()

    def statustext(self, text: str, severity: int = mav.MAV_SEVERITY_INFO, peer=None, enc=None,
                   repeat_s: float = 0.0) -> None:
        """Queue ``text`` as STATUSTEXT: 50-character chunks, a chunked text numbered by one id.

        ``repeat_s`` > 0 (texts a stream of GCS input can trigger, e.g. refused position targets): the
        same text to the same peer goes out at most once per ``repeat_s`` wall seconds; the next one
        after that says how many were held back ("... (12 repeats suppressed)")."""
        text = str(text)
        if repeat_s > 0.0:
            key = (peer, int(severity), text)
            seen = self._recent.get(key)
            if seen is not None and self.wall_time - seen[0] < repeat_s:
                seen[1] += 1
                return
            if seen is not None and seen[1]:
                text = f"{text} ({seen[1]} repeats suppressed)"
            self._recent.pop(key, None)
            self._recent[key] = [self.wall_time, 0]
            while len(self._recent) > MAX_REMEMBERED_TEXTS:
                self._recent.pop(next(iter(self._recent)))
        chunks = C.split_statustext(text)
        sid = 0
        if len(chunks) > 1:
            self._statustext_id = (self._statustext_id % 65535) + 1
            sid = self._statustext_id
        for i, chunk in enumerate(chunks):
            self.send(self.enc.statustext_encode(int(severity), chunk.encode("ascii"), sid, i), peer, enc)

    @property
    def pending(self) -> bool:
        """Frames are queued (an answer to input is waiting to go out)."""
        return bool(self._out)

    def drain(self) -> list[tuple[object, bytes]]:
        """The queued ``(peer | None, frame)`` pairs, oldest first; the queue is emptied."""
        out, self._out = self._out, []
        return out
