"""Socket adapter around :class:`gcs_bridge.core.MavlinkCore`: UDP outputs and a TCP server.

* Each ``--out udp:HOST:PORT`` gets its own UDP socket bound to an ephemeral port on the address of
  the interface that reaches HOST (the loopback for a loopback HOST; never 0.0.0.0); broadcasts go
  to HOST:PORT, and each GCS is answered on the socket its frames came in on, at the address they
  came from. Defaults: 127.0.0.1:14550 (MAVProxy, QGroundControl) and 127.0.0.1:14540 (MAVSDK).
* ``--tcp PORT``: a TCP server on 127.0.0.1:PORT like ArduPilot SITL's 5760; every client is a peer,
  at most ``tcp_clients`` of them (``--tcp-clients``, default :data:`MAX_TCP_CLIENTS`; one more is
  accepted and closed at once, said once in the log); the listen backlog holds a burst of connects;
  an accept that fails for want of descriptors or memory is logged once and retried after
  :data:`ACCEPT_BACKOFF_S` (the server socket out of the wait meanwhile: no busy loop).
* **Learned GCSs**: every address heard on an output is sent that output's broadcasts (telemetry),
  up to :data:`MAX_LEARNED` of them; a newcomer takes the place of the least recently heard of those
  silent for :data:`SILENT_S` (a GCS that keeps beating is never evicted), and is not learned while
  none is silent (it is still answered).
* **Who is heard**: a datagram is handed to the core only if it comes from the host its output
  talks to (HOST; any port) or from an address of ``allow`` (``--allow HOST[/PREFIX]``); a TCP client
  only from the loopback or ``allow``. Everything else is dropped unread (``refused`` counts it).

Non-blocking; :meth:`Adapter.service` sleeps in one ``selectors`` wait (epoll where there is one) on
every socket, registered once (TCP clients as they come and go), until input arrives or its timeout
passes. The wall clock is read here (and in the runner), never in the core.
"""
from __future__ import annotations

import errno
import ipaddress
import logging
import math
import selectors
import socket
import termios
import time
from fcntl import ioctl

log = logging.getLogger(__name__)

DEFAULT_OUTS = (("127.0.0.1", 14550), ("127.0.0.1", 14540))
MAX_TCP_BACKLOG = 1 << 20  # bytes queued for a slow TCP client before it is dropped
BULK_TCP_QUEUE = 32 * 1024 # bytes waiting for a TCP client (ours and the kernel's unsent) beyond which bulk waits
TCP_SNDBUF = 32 * 1024     # a TCP client's kernel send buffer: what is queued stays where bulk can see it
MAX_TCP_CLIENTS = 16       # TCP clients at once (--tcp-clients)
LISTEN_BACKLOG = 128       # connections the kernel queues before accept(): a burst of connects waits no SYN retry
ACCEPT_BATCH = 64          # accepts per readiness of the server socket
ACCEPT_BACKOFF_S = 1.0     # wall s the server is left alone after accept() failed for want of resources
MAX_LEARNED = 8
SILENT_S = 3.0             # wall s without a datagram after which a learned GCS may give its place
MAX_DATAGRAM = 1400        # bytes of frames per UDP datagram (under a 1500-byte Ethernet MTU)


def parse_out(spec: str) -> tuple[str, int]:
    """``udp:HOST:PORT`` (or ``HOST:PORT``) -> (host, port)."""
    s = spec.strip()
    if s.startswith("udp:"):
        s = s[4:]
    elif s.startswith("udpout:"):
        s = s[7:]
    host, _, port = s.rpartition(":")
    if not host or not port.isdigit() or not (0 < int(port) < 65536):
        raise ValueError(f"bad output {spec!r}: expected udp:HOST:PORT")
    return host, int(port)


def parse_allow(spec: str):
    """``HOST`` or ``HOST/PREFIX`` (``--allow``) -> an ip_network; ValueError naming the spec."""
    try:
        return ipaddress.ip_network(socket.gethostbyname(spec) if "/" not in spec else spec, strict=False)
    except (ValueError, OSError) as e:
        raise ValueError(f"bad --allow {spec!r}: expected an IPv4 address or network ({e})") from None


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(socket.gethostbyname(host)).is_loopback
    except (ValueError, OSError):
        return False


def local_address_for(host: str, port: int) -> str:
    """The address of the interface that routes to ``host`` (what a connected UDP socket picks)."""
    if is_loopback(host):
        return "127.0.0.1"
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.connect((host, int(port)))     # no packet is sent: this only asks the routing table
        return probe.getsockname()[0]
    except OSError as e:
        raise ValueError(f"output {host}:{port}: no interface reaches it ({e.strerror or e})") from None
    finally:
        probe.close()


def instance_ports(outs, tcp_port, instance: int):
    """ArduPilot's ``-I N``: every port + 10*N."""
    off = 10 * int(instance)
    return [(h, p + off) for h, p in outs], (tcp_port + off if tcp_port else tcp_port)


class _UdpOut:
    def __init__(self, index: int, target: tuple[str, int], allow=()):
        self.index = index
        self.target = (target[0], int(target[1]))
        try:
            resolved = socket.gethostbyname(target[0])
        except OSError as e:
            raise ValueError(f"output {target[0]}:{target[1]}: unknown host ({e.strerror or e})") from None
        self.bind_host = local_address_for(resolved, target[1])
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((self.bind_host, 0))
        self.sock.setblocking(False)
        self.learned: dict[tuple[str, int], float] = {}   # address -> wall time last heard
        self.not_learned = 0
        self.allow = tuple(allow)
        self._peer_host = ipaddress.ip_address(resolved)
        self._loopback = self._peer_host.is_loopback

    def hears(self, addr) -> bool:
        """A datagram from ``addr`` is taken: the host this output talks to, or an allowed address."""
        try:
            a = ipaddress.ip_address(addr[0])
        except ValueError:
            return False
        if a == self._peer_host or (self._loopback and a.is_loopback):
            return True
        return any(a in net for net in self.allow)

    def learn(self, addr, now: float) -> None:
        """``addr`` was heard at wall time ``now`` (see the module's "Learned GCSs")."""
        learned = self.learned
        if addr in learned:
            learned[addr] = now
            return
        if addr == self.target:
            return
        if len(learned) >= MAX_LEARNED:
            silent = [a for a, t in learned.items() if now - t > SILENT_S]
            if not silent:
                self.not_learned += 1
                return
            del learned[min(silent, key=learned.__getitem__)]
        learned[addr] = now

    def sendto(self, data: bytes, addr) -> None:
        try:
            self.sock.sendto(data, addr)
        except OSError as e:  # nobody listening, buffer full: UDP may lose frames
            if e.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.EWOULDBLOCK, errno.ENOBUFS):
                log.debug("udp send to %s failed: %s", addr, e)


def _unsent(sock) -> int:
    """Bytes the kernel holds for ``sock`` not yet taken by the other end (Linux TIOCOUTQ; 0 unknown)."""
    try:
        return int.from_bytes(ioctl(sock.fileno(), termios.TIOCOUTQ, b"\0\0\0\0"), "little", signed=True)
    except (OSError, ValueError):
        return 0


class _TcpClient:
    def __init__(self, cid: int, sock: socket.socket, addr):
        self.cid = cid
        self.sock = sock
        self.addr = addr
        self.out = bytearray()
        self.events = 0     # the selector events registered for it


class Adapter:
    def __init__(self, core, outs=DEFAULT_OUTS, tcp_port: int | None = None, tcp_host: str = "127.0.0.1",
                 clock=time.time, allow=(), selector: selectors.BaseSelector | None = None,
                 tcp_clients: int = MAX_TCP_CLIENTS):
        """``allow``: ip_networks (see :func:`parse_allow`) heard besides each output's own host;
        ``tcp_clients``: TCP clients served at once.
        A TCP port in use, or an output no interface reaches, is a ValueError naming it.
        ``selector``: wait in this one (shared by several adapters: a fleet in one loop, see
        :class:`gcs_bridge.runner.FleetRunner`) instead of one of its own; each of its keys' data is
        ``(adapter, kind, object)`` and goes to :meth:`handle`."""
        self.core = core
        self.clock = clock
        self.allow = tuple(allow)
        self.refused = 0
        self.outs = []
        try:
            self.outs = [_UdpOut(i, (h, int(p)), self.allow) for i, (h, p) in enumerate(outs)]
        except OSError as e:
            self.close()
            raise ValueError(f"cannot open the UDP outputs: {e.strerror or e}") from None
        except ValueError:
            self.close()
            raise
        self.tcp_server: socket.socket | None = None
        self.tcp_clients: dict[int, _TcpClient] = {}
        self.max_tcp_clients = max(1, int(tcp_clients))
        self.tcp_refused = 0          # connections closed at once: over the cap
        self.accept_failures = 0
        self._accept_resume: float | None = None   # monotonic time the paused server is waited on again
        self._next_cid = 0
        # every socket registered once; the key's data says whose and what it is: (self, "udp", out),
        # (self, "tcp", client) or (self, "srv", None)
        self._own_sel = selector is None
        self._sel = selectors.DefaultSelector() if selector is None else selector
        self._closed = False
        for o in self.outs:
            self._sel.register(o.sock, selectors.EVENT_READ, (self, "udp", o))
        if tcp_port:
            srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                srv.bind((tcp_host, int(tcp_port)))
                srv.listen(LISTEN_BACKLOG)
            except OSError as e:
                srv.close()
                self.close()
                raise ValueError(f"--tcp {tcp_port}: cannot listen on {tcp_host}:{tcp_port} "
                                 f"({e.strerror or e})") from None
            srv.setblocking(False)
            self.tcp_server = srv
            self._sel.register(srv, selectors.EVENT_READ, (self, "srv", None))
        self.rx_datagrams = 0
        use = getattr(core, "use_tx_space", None)
        if use is not None:
            use(self.tx_space)

    # ------------------------------------------------------------------------- info
    def exposure(self) -> list[str]:
        """The non-loopback addresses this vehicle can be reached from (its outputs' hosts and the
        allowed networks); empty when only the loopback hears it."""
        hosts = [str(o._peer_host) for o in self.outs if not o._loopback]
        return hosts + [str(n) for n in self.allow if not n.is_loopback]

    @property
    def local_ports(self) -> list[int]:
        return [o.sock.getsockname()[1] for o in self.outs]

    @property
    def tcp_port(self) -> int | None:
        return self.tcp_server.getsockname()[1] if self.tcp_server else None

    def tx_space(self, peer) -> float:
        """Bytes a bulk answer (a log download, an FTP burst, a parameter list) may still queue for
        ``peer`` now: for a TCP client, :data:`BULK_TCP_QUEUE` less what waits for it (in our queue and
        unsent in the kernel's), so that its heartbeat and telemetry queue behind little (a client
        reading 200 kB/s: 0.3 s) and never push it past :data:`MAX_TCP_BACKLOG`; inf for UDP (nothing
        queues: the kernel's buffer)."""
        if isinstance(peer, tuple) and peer and peer[0] == "tcp":
            c = self.tcp_clients.get(peer[1])
            return 0.0 if c is None else float(BULK_TCP_QUEUE - len(c.out) - _unsent(c.sock))
        return math.inf

    # ------------------------------------------------------------------------- send
    def send(self, outputs) -> None:
        """Send ``[(peer | None, frame)]`` (None: every output, the GCSs learned on it and every TCP
        client; ``("udp", output, None)``: that output's HOST:PORT and the GCSs learned on it). The
        frames of one call for one UDP address go out together, packed into as few
        datagrams of at most ``MAX_DATAGRAM`` bytes as they fit in, in order (MAVLink over UDP
        allows several frames per datagram, as ArduPilot sends them): one system call per address
        per poll instead of one per frame."""
        if self._accept_resume is not None:
            self._resume_accept()
        if not outputs:
            return
        batches: dict = {}          # (out index, address) -> frames, in order
        tcp = self.tcp_clients
        for peer, frame in outputs:
            if peer is None:
                for o in self.outs:
                    batches.setdefault((o.index, o.target), []).append(frame)
                    for a in o.learned:
                        batches.setdefault((o.index, a), []).append(frame)
                for c in list(tcp.values()):
                    self._tcp_queue(c, frame)
            elif peer[0] == "udp":
                _, idx, addr = peer
                if 0 <= idx < len(self.outs):
                    if addr is not None:
                        batches.setdefault((idx, addr), []).append(frame)
                        continue
                    o = self.outs[idx]
                    batches.setdefault((idx, o.target), []).append(frame)
                    for a in o.learned:
                        batches.setdefault((idx, a), []).append(frame)
            elif peer[0] == "tcp":
                c = tcp.get(peer[1])
                if c is not None:
                    self._tcp_queue(c, frame)
        for (idx, addr), frames in batches.items():
            o = self.outs[idx]
            buf = b""
            for f in frames:
                if buf and len(buf) + len(f) > MAX_DATAGRAM:
                    o.sendto(buf, addr)
                    buf = f
                else:
                    buf += f
            o.sendto(buf, addr)
        for c in list(tcp.values()):
            self._tcp_flush(c)

    def _tcp_queue(self, c: _TcpClient, frame: bytes) -> None:
        c.out += frame
        if len(c.out) > MAX_TCP_BACKLOG:
            log.warning("TCP client %s too slow; dropping it", c.addr)
            self._tcp_close(c)

    def _tcp_flush(self, c: _TcpClient) -> None:
        if not c.out:
            return
        try:
            n = c.sock.send(c.out)
            del c.out[:n]
        except (BlockingIOError, InterruptedError):
            pass
        except OSError:
            self._tcp_close(c)
            return
        self._tcp_interest(c)

    def _tcp_interest(self, c: _TcpClient) -> None:
        """Wait for writability only while bytes are queued for ``c``."""
        want = selectors.EVENT_READ | (selectors.EVENT_WRITE if c.out else 0)
        if want != c.events and c.cid in self.tcp_clients:
            self._sel.modify(c.sock, want, (self, "tcp", c))
            c.events = want

    def _tcp_close(self, c: _TcpClient) -> None:
        if self.tcp_clients.pop(c.cid, None) is not None:
            try:
                self._sel.unregister(c.sock)
            except (KeyError, ValueError, OSError):
                pass
        try:
            c.sock.close()
        except OSError:
            pass

    # ---------------------------------------------------------------------- receive
    def service(self, timeout: float, sim_time: float) -> int:
        """Sleep up to ``timeout`` s until input arrives and feed all of it to the core (queued TCP
        output is written as its socket takes it). Returns the number of frames read."""
        try:
            events = self._sel.select(max(0.0, timeout))
        except (OSError, ValueError):
            return 0
        n = 0
        for key, mask in events:
            n += key.data[0].handle(key, mask, sim_time)
        return n

    def handle(self, key, mask: int, sim_time: float) -> int:
        """One ready socket of this adapter (a key of its selector): read, accept or write.
        Returns the number of frames read."""
        _, kind, obj = key.data
        if kind == "udp":
            return self._read_udp(obj, sim_time)
        n = 0
        if kind == "tcp":
            if mask & selectors.EVENT_READ:
                n = self._read_tcp(obj, sim_time)
            if mask & selectors.EVENT_WRITE and obj.cid in self.tcp_clients:
                self._tcp_flush(obj)
        else:
            self._accept()
        return n

    def _read_udp(self, o: _UdpOut, sim_time: float) -> int:
        n = 0
        for _ in range(256):  # bounded: never starve the simulation
            try:
                data, addr = o.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break  # e.g. ECONNREFUSED reported by the kernel: ignore
            if not o.hears(addr):
                self.refused += 1
                if self.refused == 1:
                    log.warning("datagrams from %s:%d ignored: not a host this vehicle talks to (--allow)", *addr[:2])
                continue
            now = self.clock()
            o.learn(addr, now)
            self.rx_datagrams += 1
            self.core.receive(data, ("udp", o.index, addr), now, sim_time)
            n += 1
        return n

    def _accept(self) -> None:
        """Accept what waits (at most ACCEPT_BATCH): refuse a client from elsewhere or over the cap;
        on a shortage of descriptors or memory, log once and leave the server alone for a while."""
        for _ in range(ACCEPT_BATCH):
            try:
                sock, addr = self.tcp_server.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError as e:
                if e.errno in (errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM):
                    self._pause_accept(e)
                return
            try:
                a = ipaddress.ip_address(addr[0])
            except ValueError:
                a = None
            if a is None or not (a.is_loopback or any(a in net for net in self.allow)):
                self.refused += 1
                sock.close()
                continue
            if len(self.tcp_clients) >= self.max_tcp_clients:
                self.tcp_refused += 1
                if self.tcp_refused == 1:
                    log.warning("TCP client %s refused: %d clients connected already (--tcp-clients); "
                                "further refusals are not logged", addr, len(self.tcp_clients))
                sock.close()
                continue
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, TCP_SNDBUF)
            self._next_cid += 1
            c = _TcpClient(self._next_cid, sock, addr)
            self.tcp_clients[c.cid] = c
            c.events = selectors.EVENT_READ
            self._sel.register(sock, c.events, (self, "tcp", c))
            log.info("TCP client %s connected", addr)

    def _pause_accept(self, e: OSError) -> None:
        self.accept_failures += 1
        if self.accept_failures == 1:
            log.warning("TCP accept failed (%s) with %d clients connected: accepting again every %g s; "
                        "further failures are not logged", e.strerror or e, len(self.tcp_clients), ACCEPT_BACKOFF_S)
        try:
            self._sel.unregister(self.tcp_server)
        except (KeyError, ValueError, OSError):
            pass
        self._accept_resume = time.monotonic() + ACCEPT_BACKOFF_S

    def _resume_accept(self) -> None:
        if time.monotonic() < self._accept_resume or self.tcp_server is None:
            return
        self._accept_resume = None
        try:
            self._sel.register(self.tcp_server, selectors.EVENT_READ, (self, "srv", None))
        except (KeyError, ValueError, OSError):
            pass

    def _read_tcp(self, c: _TcpClient, sim_time: float) -> int:
        try:
            data = c.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return 0
        except OSError:
            data = b""
        if not data:
            self._tcp_close(c)
            return 0
        self.core.receive(data, ("tcp", c.cid), self.clock(), sim_time, stream=True)
        return 1

    def drop_tcp_clients(self) -> None:
        """Disconnect every TCP client (a restarting vehicle's connections end)."""
        for c in list(self.tcp_clients.values()):
            self._tcp_close(c)

    def close(self) -> None:
        """Close every socket (and the selector if it is this adapter's own). Idempotent."""
        if self._closed:
            return
        self._closed = True
        for o in self.outs:
            try:
                self._sel.unregister(o.sock)
            except (KeyError, ValueError, OSError):
                pass
            try:
                o.sock.close()
            except OSError:
                pass
        for c in list(self.tcp_clients.values()):
            self._tcp_close(c)
        if self.tcp_server is not None:
            self._accept_resume = None
            try:
                self._sel.unregister(self.tcp_server)
            except (KeyError, ValueError, OSError):
                pass
            try:
                self.tcp_server.close()
            except OSError:
                pass
            self.tcp_server = None
        if self._own_sel:
            self._sel.close()
