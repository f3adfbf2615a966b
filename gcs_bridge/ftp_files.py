"""What the MAVLink FTP server (:mod:`gcs_bridge.ftp`) serves: a small tree of directories and files.

A node is a :class:`Directory` (named children) or a file: anything with ``size()`` (bytes, for a
listing) and ``open(query)`` (the contents as a read-only buffer the server slices: ``bytes``, or a
:class:`gcs_bridge.dataflash.store.FileView` of a real file, read by ``pread`` at the size it had when
opened; so a file is packed once per open, never re-packed between the packets of a transfer). Paths
are ArduPilot's: ``@PARAM/param.pck`` or ``/@PARAM/param.pck``, an optional ``?query`` after a file's
name.

Served now (:func:`vehicle_files`):

* ``/@PARAM/param.pck``: the parameter table packed as ArduPilot's ``AP_Filesystem_Param`` packs it
  (:func:`pack_params`), with its query options ``withdefaults=1`` (magic 0x671c, the default after
  each value that differs from it, as QGroundControl and Mission Planner ask for it), ``start=N`` and
  ``count=C``;
* ``/APM/LOGS``: the onboard logs, ``00000001.BIN`` ... and ``LASTLOG.TXT``, as an ArduPilot board's SD
  card holds them (:class:`LogDirectory`: the log folder listed at each request; QGroundControl's
  FTP log page lists ``@MAV_LOG`` first, and on its NAK, ArduPilot's ``/APM/LOGS``).

Another directory of real files is a ``Directory`` subclass like :class:`LogDirectory` mounted in
:func:`vehicle_files`; nothing in the server changes.
"""
from __future__ import annotations

import struct
import zlib

from gcs_bridge.dataflash.store import FileView

PARAM_MAGIC = 0x671B
PARAM_MAGIC_DEFAULTS = 0x671C
PTYPE_INT32, PTYPE_FLOAT = 3, 4


# MAVLink FTP error codes (the NAK's first data byte), for the server and its files
ERR_FAIL, ERR_FAIL_ERRNO, ERR_INVALID_DATA_SIZE, ERR_INVALID_SESSION, ERR_NO_SESSIONS = 1, 2, 3, 4, 5
ERR_EOF, ERR_UNKNOWN_COMMAND, ERR_FILE_NOT_FOUND = 6, 7, 10


class FtpFileError(Exception):
    """A path that cannot be served: ``code`` is the FTP error (ERR_*) to NAK with."""

    def __init__(self, code: int, why: str):
        super().__init__(why)
        self.code = code


def _value_bytes(d, value) -> tuple[int, bytes]:
    if d.type == "int" and -2 ** 31 <= value < 2 ** 31:
        return PTYPE_INT32, struct.pack("<i", int(value))
    return PTYPE_FLOAT, struct.pack("<f", float(value))


def pack_params(store, with_defaults: bool = False, start: int = 0, count: int = 0) -> bytes:
    """``@PARAM/param.pck`` for a ParamStore (in its index order), as AP_Filesystem_Param packs it:
    header ``<HHH`` (magic, number in the file, total), then per parameter a byte ``type | flags << 4``
    (type 3 int32, 4 float; flag 1: a default follows the value), a byte
    ``common_prefix_len | (suffix_len - 1) << 4``, the name's new suffix, the little-endian value
    (and its default). ``start``/``count``: a slice of the table (count 0: to the end)."""
    names = [name for name, _ in store.items()]
    total = len(names)
    chosen = names[start:start + count] if count else names[start:]
    out = bytearray(struct.pack("<HHH", PARAM_MAGIC_DEFAULTS if with_defaults else PARAM_MAGIC,
                                len(chosen), total))
    last = b""
    for name in chosen:
        d = store.definition(name)
        value = store[name]
        nb = name.encode("ascii")
        common = 0
        while common < min(len(nb), len(last), 15) and nb[common] == last[common]:
            common += 1
        if common == len(nb):  # the name must contribute at least one byte
            common -= 1
        suffix = nb[common:]
        ptype, vbytes = _value_bytes(d, value)
        flags = 0
        if with_defaults and float(value) != float(d.default):
            flags = 1
            is_int = ptype == PTYPE_INT32
            vbytes += struct.pack("<i" if is_int else "<f", int(d.default) if is_int else float(d.default))
        out += bytes([ptype | flags << 4, ((len(suffix) - 1) << 4) | common]) + suffix + vbytes
        last = nb
    return bytes(out)


CRC_CHUNK = 1 << 20     # bytes of a file read at a time for its CRC


def crc32(data) -> int:
    """ArduPilot's ``crc_crc32`` of ``data`` (the reflected CRC-32 table from a zero seed, no final
    inversion), what MAVProxy's ``ftp crc`` and MAVSDK compare with their own; ``data``: bytes or a
    buffer read by slices (a :class:`FileView`), a megabyte at a time."""
    crc = 0xFFFFFFFF
    for ofs in range(0, len(data), CRC_CHUNK):
        crc = zlib.crc32(data[ofs:ofs + CRC_CHUNK], crc)
    return crc ^ 0xFFFFFFFF


class Directory:
    """A directory of named nodes (``entries``: name -> Directory or file)."""

    def __init__(self, entries: dict | None = None):
        self.entries = dict(entries or {})

    def children(self) -> list[tuple[str, object]]:
        return list(self.entries.items())


class ParamFile:
    """``@PARAM/param.pck`` of a ParamStore (its contents at the moment it is opened)."""

    OPTIONS = {"withdefaults": (0, 1), "start": (0, 65534), "count": (0, 65534)}

    def __init__(self, store):
        self.store = store

    def size(self) -> int:
        return len(pack_params(self.store))

    def open(self, query: str) -> bytes:
        opts = {"withdefaults": 0, "start": 0, "count": 0}
        for part in filter(None, query.split("&")):
            key, _, value = part.partition("=")
            lo, hi = self.OPTIONS.get(key, (None, None))
            if lo is None or not value.isdigit() or not lo <= int(value) <= hi:
                raise FtpFileError(ERR_FAIL, f"param.pck: bad option {part!r}")
            opts[key] = int(value)
        if opts["start"] >= len(self.store):
            raise FtpFileError(ERR_FAIL, f"param.pck: start={opts['start']} past the last parameter")
        return pack_params(self.store, bool(opts["withdefaults"]), opts["start"], opts["count"])


class RealFile:
    """A file on disk: its size now; opened, a :class:`FileView` of it (FileNotFound once it went)."""

    def __init__(self, path):
        self.path = path

    def size(self) -> int:
        try:
            return self.path.stat().st_size
        except OSError:
            return 0

    def open(self, query: str) -> FileView:
        try:
            return FileView(self.path)
        except OSError as e:
            raise FtpFileError(ERR_FILE_NOT_FOUND, f"{self.path.name}: {e.strerror or e}") from None


class LogDirectory(Directory):
    """The onboard logs (a :class:`gcs_bridge.dataflash.store.LogStore`): what its folder holds now."""

    def __init__(self, store):
        super().__init__()
        self.store = store

    def children(self) -> list[tuple[str, object]]:
        return [(name, RealFile(path)) for name, path in self.store.files()]


class FtpFiles:
    """The served tree: :meth:`open` a file, :meth:`listing` a directory, :meth:`crc32` of a file."""

    def __init__(self, root: Directory):
        self.root = root

    def _node(self, path: str):
        node = self.root
        for part in filter(None, path.strip().split("/")):
            if not isinstance(node, Directory):
                raise FtpFileError(ERR_FILE_NOT_FOUND, f"{path}: not found")
            node = dict(node.children()).get(part)
            if node is None:
                raise FtpFileError(ERR_FILE_NOT_FOUND, f"{path}: not found")
        return node

    def open(self, path: str):
        """The contents of the file at ``path`` (``?query`` passed to it); FtpFileError otherwise."""
        name, _, query = path.partition("?")
        node = self._node(name)
        if isinstance(node, Directory):
            raise FtpFileError(ERR_FAIL, f"{name}: a directory")
        return node.open(query)

    def listing(self, path: str) -> list[bytes]:
        """ArduPilot's list entries of a directory, in order: ``D<name>`` and ``F<name>\\t<size>``."""
        node = self._node(path)
        if not isinstance(node, Directory):
            raise FtpFileError(ERR_FAIL, f"{path}: not a directory")
        return [(f"D{name}" if isinstance(child, Directory) else f"F{name}\t{child.size()}").encode()
                for name, child in node.children()]

    def crc32(self, path: str) -> int:
        data = self.open(path)
        try:
            return crc32(data)
        finally:
            release(data)


def release(data) -> None:
    """Give back what an opened file holds (a :class:`FileView`'s descriptor; bytes hold nothing)."""
    close = getattr(data, "close", None)
    if close is not None:
        close()


def vehicle_files(store, logs=None) -> FtpFiles:
    """What the vehicle serves: ``/@PARAM/param.pck`` of its parameter table ``store``, and with a log
    store ``logs`` (:class:`gcs_bridge.dataflash.store.LogStore`) its logs under ``/APM/LOGS``."""
    tree = {"@PARAM": Directory({"param.pck": ParamFile(store)})}
    if logs is not None:
        tree["APM"] = Directory({"LOGS": LogDirectory(logs)})
    return FtpFiles(Directory(tree))
