"""The pace of the bulk answers (sans-IO): parameter lists, FTP bursts, log data.

A bulk answer (many frames for one request) goes out from its service's ``poll``, never at once from
the request's handler, and a :class:`Pacer` says how much of it a poll may send: at most ``rate_hz``
frames a wall second and ``per_poll`` a poll (a token bucket of ``per_poll`` tokens refilled at
``rate_hz``), and a frame only while the link it goes to can take ``min_space`` bytes now
(``Outbox.tx_space``: a TCP client's room; unknown, hence unlimited, for UDP). So a request costs a
bounded amount of work per tick whatever it asks for, and telemetry, heartbeats and commands between
two polls are never crowded out (docs/mavlink.md, "Security"). Each service has its own pacer: what
one streams never starves another's.
"""
from __future__ import annotations

from gcs_bridge.admission import TokenBucket

MAX_WAIT_S = 0.02      # the longest a running stream waits for its next poll


class Pacer:
    """``rate_hz`` frames a wall second, at most ``per_poll`` a poll, to a link with ``min_space``
    bytes of room (``outbox``: the shared :class:`gcs_bridge.outbox.Outbox`). A poll calls
    :meth:`refill`, then :meth:`take` before each frame."""

    def __init__(self, outbox, rate_hz: float, per_poll: int, min_space: float):
        self.out = outbox
        self.rate_hz = float(rate_hz)
        self.per_poll = int(per_poll)
        self.min_space = float(min_space)
        self._bucket = TokenBucket(self.rate_hz, self.per_poll)

    def refill(self, wall_time: float) -> None:
        """The tokens accrued up to ``wall_time`` (at the start of a poll)."""
        self._bucket.refill(wall_time)

    @property
    def has_token(self) -> bool:
        """A frame may go out this poll (to a link with room)."""
        return self._bucket.tokens >= 1.0

    def take(self, dest) -> bool:
        """Spend a token for one frame to ``dest``; False (nothing spent) when the poll's tokens are
        spent or the link cannot take ``min_space`` bytes now."""
        if self._bucket.tokens < 1.0 or self.out.tx_space(dest) < self.min_space:
            return False
        self._bucket.tokens -= 1.0
        return True

    def next_wall(self, wall_time: float) -> float:
        """Wall s of the next poll a running stream needs: when about half a poll's tokens have accrued
        since the last refill (``wall_time`` if none yet), at least one frame's worth, at most
        :data:`MAX_WAIT_S`."""
        last = self._bucket.refilled
        wait = max(1.0 / self.rate_hz, min(0.5 * self.per_poll / self.rate_hz, MAX_WAIT_S))
        return (wall_time if last is None else last) + wait
