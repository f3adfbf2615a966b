"""A vehicle for a test or a script: ``slung-sitl run`` in a child process on free loopback ports.

:class:`SitlVehicle` starts the vehicle with its state (parameters, flight reports, log) in one
directory, waits until it answers (and, by default, until it is armable), and stops and reaps it.
It talks to the vehicle only through the command line and MAVLink.

Ports, without races between parallel test processes (pytest-xdist):

* the kit's own client binds a UDP port first (the kernel picks it) and the vehicle sends to it
  (``--out udp:127.0.0.1:PORT``): nobody else can take that port;
* :attr:`~SitlVehicle.url` is a second ``--out`` for the user's own client. Its port is held by a
  placeholder socket until :attr:`~SitlVehicle.url` (or :attr:`~SitlVehicle.port`) is first read, and
  only then released for the user's client to bind;
* ``tcp=True``: the vehicle serves MAVLink on a TCP port it binds itself (``--tcp PORT``); if another
  process took that port first, the vehicle exits at once and the start is retried on another port.
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Mapping
from pathlib import Path

import yaml

from slung_sitl.testing.client import GroundClient, SitlError

START_TIMEOUT_S = 120.0   # wall s to the first heartbeat (a cold numba cache compiles for about a minute)
TCP_START_TRIES = 5
REPORT_TIMEOUT_S = 60.0   # wall s for a flight report: a worker process is spawned, imports matplotlib and
                          # renders the figure (2-4 s idle; over 10 s on a machine busy with other jobs)
SIM_SPEEDUP_MAX = 1000.0  # the SIM_SPEEDUP parameter's range (autopilot/params.py): (0, 1000]


class VehicleStartError(SitlError):
    """The vehicle did not start: its command line or configuration was refused, or it never answered.
    The message carries the CLI's own one-line complaint (:attr:`line`) and exit :attr:`status`
    (2 = bad arguments or configuration; None = it never answered)."""

    def __init__(self, message: str, status: int | None = None, line: str = ""):
        super().__init__(message)
        self.status = status
        self.line = line


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A loopback port that was free a moment ago (bind 0, read, release). Racy between processes:
    only for a server that binds it at once and is retried on a clash (see :class:`SitlVehicle`)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# Run first in the child (no site, ~10 ms): on Linux ask for SIGTERM when the parent dies
# (prctl PR_SET_PDEATHSIG, kept across exec), so a test run that is killed leaves no vehicle behind,
# then exec the vehicle. (A preexec_fn would do it between fork and exec, which is unsafe in a
# process with threads, as a test process with heartbeat threads is.)
_EXEC_SHIM = """\
import os, sys
parent = int(sys.argv[1])
if sys.platform.startswith("linux"):
    import ctypes, signal
    ctypes.CDLL(None).prctl(1, signal.SIGTERM)
    if os.getppid() != parent:
        sys.exit(1)
os.execv(sys.argv[2], sys.argv[2:])
"""


class SitlVehicle:
    """``slung-sitl run`` in a child process; use as a context manager or call :meth:`start` / :meth:`stop`.

    Options (all optional): ``controller`` ("adrc" | "pid"), ``speedup`` (a number or "max"), ``seed``,
    ``home`` ((lat deg, lon deg, alt m AMSL[, heading deg]) or "LAT,LON,ALT,HDG"), ``config`` (a YAML
    path, or a dict written to ``state_dir/config.yaml``), ``params`` ({name: value} set by PARAM_SET
    before the vehicle is handed over), ``tcp`` (also serve TCP: :attr:`tcp_url`), ``wait_armable``
    (return from :meth:`start` only once the pre-arm checks pass), ``args`` (more ``slung-sitl run``
    arguments), ``start_timeout`` (wall s)."""

    def __init__(self, state_dir, *, controller: str = "adrc", speedup="max", seed: int = 0, home=None,
                 config=None, params: dict | None = None, tcp: bool = False, wait_armable: bool = True,
                 report_dir=None, args=(), start_timeout: float = START_TIMEOUT_S):
        self.state_dir = Path(state_dir)
        self.controller = controller
        self.speedup = speedup
        self.seed = seed
        self.home = home
        self.config = config
        self.params = dict(params or {})
        self.tcp = bool(tcp)
        self.wait_armable = wait_armable
        self.report_dir = Path(report_dir) if report_dir is not None else self.state_dir / "reports"
        self.args = list(args)
        self.start_timeout = float(start_timeout)
        self.log_path = self.state_dir / "vehicle.log"
        self.proc: subprocess.Popen | None = None
        self.returncode: int | None = None
        self.tcp_port: int | None = None
        self.start_wall_s: float | None = None   # wall s from start() to ready (heartbeat, params, armable)
        self._client: GroundClient | None = None
        self._user_sock: socket.socket | None = None
        self._user_port: int | None = None
        self._heartbeat_started = False

    # ---- connection strings -------------------------------------------------------------------------
    @property
    def port(self) -> int:
        """The UDP port the vehicle sends to for the user's own client (released on first read)."""
        if self._user_port is None:
            raise SitlError("the vehicle has not been started: no port yet (call start())")
        if self._user_sock is not None:
            self._user_sock.close()
            self._user_sock = None
        return self._user_port

    @property
    def url(self) -> str:
        """pymavlink connection string for your own client: ``udpin:127.0.0.1:PORT`` (MAVProxy
        ``--master=``; MAVSDK ``udp://:PORT``)."""
        return f"udpin:127.0.0.1:{self.port}"

    @property
    def tcp_url(self) -> str:
        """``tcp:127.0.0.1:PORT`` (the vehicle's TCP server, like SITL's 5760); needs ``tcp=True``."""
        if self.tcp_port is None:
            raise SitlError("this vehicle serves no TCP: start it with tcp=True (@pytest.mark.sitl(tcp=True))")
        return f"tcp:127.0.0.1:{self.tcp_port}"

    # ---- life -------------------------------------------------------------------------------------
    def _paced_speedup(self) -> float | None:
        """The requested speed-up when it is a number the SIM_SPEEDUP parameter can take, else None."""
        try:
            v = float(self.speedup)
        except (TypeError, ValueError):
            return None
        return v if 0 < v <= SIM_SPEEDUP_MAX else None

    def _boot_fast(self) -> bool:
        """Boot at max speed and slow down to the requested pace once armable (see :meth:`start`)."""
        return self.wait_armable and self._paced_speedup() is not None and "SIM_SPEEDUP" not in self.params

    def command_line(self, kit_port: int, user_port: int, tcp_port: int | None) -> list[str]:
        speedup = "max" if self._boot_fast() else str(self.speedup)
        cmd = [sys.executable, "-m", "slung_sitl.cli", "run", "--speedup", speedup,
               "--controller", str(self.controller), "--seed", str(self.seed),
               "--out", f"udp:127.0.0.1:{kit_port}", "--out", f"udp:127.0.0.1:{user_port}",
               "--state-dir", str(self.state_dir), "--report-dir", str(self.report_dir)]
        if tcp_port is not None:
            cmd += ["--tcp", str(tcp_port)]
        if self.home is not None:
            home = self.home if isinstance(self.home, str) else ",".join(f"{float(x):.9g}" for x in self.home)
            cmd.append(f"--home={home}")          # (a southern latitude starts with "-")
        if self.config is not None:
            cmd += ["--config", str(self._config_path())]
        return cmd + [str(a) for a in self.args]

    def _config_path(self) -> Path:
        if isinstance(self.config, Mapping):
            path = self.state_dir / "config.yaml"
            path.write_text(yaml.safe_dump(dict(self.config), sort_keys=False))
            return path
        return Path(self.config)

    def start(self) -> SitlVehicle:
        """Start the vehicle; returns when it answers (params set, armable unless ``wait_armable=False``).
        Raises :class:`VehicleStartError` with the CLI's message when it exits or never answers.

        With ``wait_armable`` and a numeric speed-up, the vehicle boots at max speed and is set to the
        requested pace (PARAM_SET SIM_SPEEDUP) as soon as it is armable, so that the half second of
        simulated boot does not cost half a second of wall time at speed-up 1."""
        t0 = time.monotonic()
        self.state_dir.mkdir(parents=True, exist_ok=True)
        try:
            for attempt in range(TCP_START_TRIES if self.tcp else 1):
                tcp_port = free_port(socket.SOCK_STREAM) if self.tcp else None
                try:
                    self._spawn(tcp_port)
                    break
                except VehicleStartError:
                    if tcp_port is not None and "Address already in use" in self.log_text() \
                            and attempt + 1 < TCP_START_TRIES:
                        self.stop()   # another process took the TCP port first: try another
                        continue
                    raise
            self.tcp_port = tcp_port
            c = self._client
            for name, value in self.params.items():
                c.set_param(name, value)
            if self.wait_armable:
                c.wait_armable(timeout=30.0)
            if self._boot_fast():
                c.set_param("SIM_SPEEDUP", self._paced_speedup())
                # the vehicle sends every stream at the change of pace: read up to a message stamped
                # after it, so that the client's sim clock is the vehicle's, not the fast boot's last
                c.drain()
                c.recv({"ATTITUDE"}, 2.0)
        except BaseException:
            self.stop()
            raise
        self.start_wall_s = time.monotonic() - t0
        return self

    def _spawn(self, tcp_port: int | None) -> None:
        self._client = GroundClient("udpin:127.0.0.1:0", alive=self._why_dead)
        kit_port = self._client.conn.port.getsockname()[1]
        self._user_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._user_sock.bind(("127.0.0.1", 0))
        self._user_port = self._user_sock.getsockname()[1]
        cmd = self.command_line(kit_port, self._user_port, tcp_port)
        with open(self.log_path, "w") as log:   # the child keeps its own copy of the descriptor
            self.proc = subprocess.Popen([sys.executable, "-S", "-c", _EXEC_SHIM, str(os.getpid()), *cmd],
                                         stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                         env=dict(os.environ, PYTHONUNBUFFERED="1"))
        deadline = time.monotonic() + self.start_timeout
        while True:
            try:
                self._client.wait_heartbeat(timeout=0.5)
                return
            except SitlError as e:
                why = self._why_dead()
                if why:
                    raise VehicleStartError(why, self.proc.returncode, self.log_tail(1)) from None
                if time.monotonic() > deadline:
                    raise VehicleStartError(f"slung-sitl run sent no HEARTBEAT within {self.start_timeout:g} s "
                                            f"(wall); its log {self.log_path} ends: {self.log_tail(3)}") from e

    def mavlink(self) -> GroundClient:
        """The kit's connected client (:class:`slung_sitl.testing.GroundClient`), beating as a GCS at
        1 Hz from now on. The same client on every call."""
        c = self.client()
        if not self._heartbeat_started:
            c.start_heartbeat()
            self._heartbeat_started = True
        return c

    def client(self) -> GroundClient:
        """The kit's client without starting its GCS heartbeat (for waits and watching only)."""
        if self._client is None:
            raise SitlError("the vehicle is not running (call start())")
        self._client.drain()   # what queued up while nobody read: the state is current again
        return self._client

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` of simulated time pass."""
        self.client().sleep(seconds)

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def _why_dead(self) -> str | None:
        if self.proc is None or self.proc.poll() is None:
            return None
        return f"slung-sitl run exited with status {self.proc.returncode}: {self.log_tail(1)}"

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def log_tail(self, n: int = 20) -> str:
        """The last ``n`` non-empty lines of the vehicle's output."""
        lines = [x for x in self.log_text().splitlines() if x.strip()]
        return "\n".join(lines[-n:]) if lines else "(no output)"

    def stop(self, timeout: float = 10.0) -> int | None:
        """Stop the vehicle (SIGTERM, then SIGKILL after ``timeout`` s) and reap it; returns its exit status."""
        if self._client is not None:
            self._client.close()
            self._client = None
        self._heartbeat_started = False
        if self._user_sock is not None:
            self._user_sock.close()
            self._user_sock = None
        return self._reap(timeout)

    def _reap(self, timeout: float = 10.0) -> int | None:
        proc, self.proc = self.proc, None
        rc = None
        if proc is not None:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(10)
            rc = proc.returncode
            self.returncode = rc
        return rc

    def __enter__(self):
        return self.start() if self.proc is None else self

    def __exit__(self, *exc) -> None:
        self.stop()

    # ---- flight reports -------------------------------------------------------------------------------
    def report_paths(self) -> list[Path]:
        """``flight-N.json`` files the vehicle wrote (one per flight, at disarm), oldest first."""
        if not self.report_dir.exists():
            return []
        return sorted(self.report_dir.glob("flight-*.json"), key=lambda p: int(p.stem.split("-")[1]))

    def reports(self) -> list[dict]:
        return [json.loads(p.read_text()) for p in self.report_paths()]

    def report(self, timeout: float = REPORT_TIMEOUT_S) -> dict:
        """The last flight report (the vehicle writes it when it disarms after a flight: landed, samples,
        phases, failsafes, messages ...); waits up to ``timeout`` wall s for one to appear."""
        deadline = time.monotonic() + timeout
        while True:
            paths = self.report_paths()
            if paths:
                return json.loads(paths[-1].read_text())
            if time.monotonic() > deadline:
                c = self._client
                state = c._state() if c is not None else "vehicle stopped"
                raise SitlError(f"no flight report in {self.report_dir} after {timeout:g} s (one is written "
                                f"when the vehicle disarms after a flight); {state}")
            time.sleep(0.05)
