"""MAVProxy driven through its console on a pipe, as a person would type into it (docs/testing.md).

MAVProxy is not a dependency of slung-sitl: :data:`MAVPROXY` is where ``pip install MAVProxy`` puts
its script beside this interpreter; :func:`mavproxy_available` says whether it is there. Waits are in
wall time (a person types in wall time): at a high speed-up, sim-time behaviour (auto-disarm) can
pass between two lines.
"""
from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
import time

MAVPROXY = os.path.join(os.path.dirname(sys.executable), "mavproxy.py")


def mavproxy_available() -> bool:
    return os.path.exists(MAVPROXY)


class MavproxyConsole:
    """``mavproxy.py --master=<master>`` with its state (and HOME) in ``home``; ``args`` are added.
    :meth:`send` types a line, :meth:`expect` waits for a printed line containing a text."""

    def __init__(self, master: str, home, args=("--source-system=255",)):
        env = dict(os.environ, HOME=str(home), PYTHONUNBUFFERED="1")
        self.p = subprocess.Popen([sys.executable, MAVPROXY, f"--master={master}", f"--state-basedir={home}",
                                   *args], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, env=env, cwd=str(home))
        self.lines: queue.Queue = queue.Queue()
        self.log: list[str] = []           # every line read so far
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.p.stdout:
            self.lines.put(line.rstrip("\n"))

    def send(self, cmd: str) -> None:
        self.p.stdin.write(cmd + "\n")
        self.p.stdin.flush()

    def expect(self, text: str, timeout: float = 20.0) -> str:
        """The first line (from now) containing ``text`` within ``timeout`` wall s; else AssertionError
        with the last lines MAVProxy printed."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            line = self.next_line(0.2)
            if line is not None and text in line:
                return line
        raise AssertionError(f"MAVProxy never printed {text!r}; last lines:\n" + "\n".join(self.log[-40:]))

    def next_line(self, timeout: float) -> str | None:
        """The next printed line within ``timeout`` wall s (kept in :attr:`log`), or None."""
        try:
            line = self.lines.get(timeout=timeout)
        except queue.Empty:
            return None
        self.log.append(line)
        return line

    def close(self) -> None:
        try:
            self.send("exit")
        except (OSError, ValueError):
            pass
        try:
            self.p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait(timeout=5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
