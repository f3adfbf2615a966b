"""ArduPilot's DataFlash binary log format, pure (bytes in memory, no I/O).

A log is a sequence of messages, each ``0xA3 0x95 <type>`` followed by the fields of its type packed
little-endian without padding. The log describes itself (``libraries/AP_Logger/LogStructure.h``): an
FMT message per type (type, length, name <= 4 characters, format characters, comma-separated labels),
UNIT and MULT messages mapping one character to a unit name or a multiplier, and an FMTU message per
type giving each field's unit and multiplier character. pymavlink's ``DFReader`` (MAVExplorer,
mavlogdump), UAV Log Viewer and Mission Planner read exactly this.

Values are given to :meth:`MessageType.pack` in the field's *unit* (the UNIT of its FMTU entry: SI,
or degrees where ArduPilot's unit is degrees) and stored raw as the format defines: a format
character with its own scale (``c C e E``: x100, ``L``: x1e7) is stored as value / its scale, any
other numeric field as value / its multiplier (``TimeUS``: s / 1e-6 = microseconds; ``BAT.CurrTot``:
A.s / 3.6 = mAh). Integers are rounded (half away from zero) and clamped into their type (not finite: 0);
strings are ASCII,
NUL-padded and cut to their length.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

from physics.jit import kernel

HEAD = b"\xa3\x95"
FMT_TYPE = 128          # the FMT message's own type (LogStructure.h: LOG_FORMAT_MSG, "must remain #128")

# format character -> (struct code, inherent scale or None, integer range or None)
FORMAT_CHARS: dict[str, tuple[str, float | None, tuple[int, int] | None]] = {
    "a": ("64s", None, None),          # int16_t[32] (given as 64 raw bytes)
    "b": ("b", None, (-128, 127)),
    "B": ("B", None, (0, 255)),
    "h": ("h", None, (-32768, 32767)),
    "H": ("H", None, (0, 65535)),
    "i": ("i", None, (-2 ** 31, 2 ** 31 - 1)),
    "I": ("I", None, (0, 2 ** 32 - 1)),
    "f": ("f", None, None),
    "d": ("d", None, None),
    "n": ("4s", None, None),
    "N": ("16s", None, None),
    "Z": ("64s", None, None),
    "c": ("h", 0.01, (-32768, 32767)),
    "C": ("H", 0.01, (0, 65535)),
    "e": ("i", 0.01, (-2 ** 31, 2 ** 31 - 1)),
    "E": ("I", 0.01, (0, 2 ** 32 - 1)),
    "L": ("i", 1e-7, (-2 ** 31, 2 ** 31 - 1)),
    "M": ("B", None, (0, 255)),
    "q": ("q", None, (-2 ** 63, 2 ** 63 - 1)),
    "Q": ("Q", None, (0, 2 ** 64 - 1)),
}
STRING_CHARS = frozenset("anNZ")

# LogStructure.h log_Units (ArduPilot's, all base units), and the few this vehicle adds: the newton
# and the litre (commented out in ArduPilot's table), a torque and the LQR's integrals
UNITS: dict[str, str] = {
    "-": "", "?": "UNKNOWN", "A": "A", "a": "Ah", "d": "deg", "b": "B", "k": "deg/s", "D": "deglatitude",
    "e": "deg/s/s", "E": "rad/s", "G": "Gauss", "h": "degheading", "i": "A.s", "J": "W.s", "L": "rad/s/s",
    "m": "m", "n": "m/s", "o": "m/s/s", "O": "degC", "%": "%", "S": "satellites", "s": "s", "q": "rpm",
    "r": "rad", "U": "deglongitude", "u": "ppm", "v": "V", "P": "Pa", "w": "Ohm", "W": "Watt", "X": "W.h",
    "Y": "us", "z": "Hz", "#": "instance",
    # this vehicle's
    "N": "N", "l": "l", "T": "N.m", "M": "m.s", "R": "rad.s",
}
# LogStructure.h log_Multipliers: '-' no multiplier (strings, enums), '?' not worked out (1)
MULTIPLIERS: dict[str, float] = {
    "-": 0.0, "?": 1.0, "2": 1e2, "1": 1e1, "0": 1e0, "A": 1e-1, "B": 1e-2, "C": 1e-3, "D": 1e-4,
    "E": 1e-5, "F": 1e-6, "G": 1e-7, "I": 1e-9, "!": 3.6, "/": 3600.0,
}


@dataclass(frozen=True)
class Field:
    """One field of a message: its label, format character, unit and multiplier characters, and
    what it holds (for the generated message list)."""

    label: str
    fmt: str
    unit: str = "-"
    mult: str = "-"
    doc: str = ""


@dataclass(frozen=True)
class MessageType:
    """A message type: its number in the log (0..254), name (<= 4 characters), fields, what it is,
    when it is written (the LOG_BITMASK bit and rate, for the docs and the writer)."""

    type: int
    name: str
    fields: tuple[Field, ...]
    doc: str = ""
    bit: str = ""              # LOG_BITMASK bit name that enables it ("" = whenever logging)
    rate: str = ""             # when it is written, as the docs say it
    _struct: struct.Struct = field(init=False, repr=False, compare=False)
    _scales: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not (0 <= self.type <= 254):
            raise ValueError(f"{self.name}: type {self.type} outside 0..254")
        if not (1 <= len(self.name) <= 4) or not self.name.isascii():
            raise ValueError(f"{self.name!r}: a name has 1..4 ASCII characters")
        if len(self.fields) > 16 or len(self.labels) > 64:
            raise ValueError(f"{self.name}: at most 16 fields and 64 characters of labels")
        labels = [f.label for f in self.fields]
        if len(set(labels)) != len(labels):
            raise ValueError(f"{self.name}: duplicate labels")
        scales = []
        for f in self.fields:
            if f.fmt not in FORMAT_CHARS or f.unit not in UNITS or f.mult not in MULTIPLIERS:
                raise ValueError(f"{self.name}.{f.label}: unknown format {f.fmt!r}, unit {f.unit!r} "
                                 f"or multiplier {f.mult!r}")
            code, inherent, rng = FORMAT_CHARS[f.fmt]
            if f.fmt in STRING_CHARS:
                scales.append(("s", int(code[:-1]), None))
            else:
                m = MULTIPLIERS[f.mult]
                scale = inherent if inherent is not None else (m if m > 0.0 else 1.0)
                scales.append(("f" if rng is None else "i", scale, rng))
        object.__setattr__(self, "_struct", struct.Struct("<" + "".join(FORMAT_CHARS[f.fmt][0] for f in self.fields)))
        object.__setattr__(self, "_scales", tuple(scales))
        if self.length > 255:
            raise ValueError(f"{self.name}: {self.length} bytes (at most 255)")

    @property
    def format(self) -> str:
        return "".join(f.fmt for f in self.fields)

    @property
    def labels(self) -> str:
        return ",".join(f.label for f in self.fields)

    @property
    def units(self) -> str:
        return "".join(f.unit for f in self.fields)

    @property
    def mults(self) -> str:
        return "".join(f.mult for f in self.fields)

    @property
    def length(self) -> int:
        """Bytes of one message, its 3-byte header included."""
        return 3 + self._struct.size

    def pack(self, *values) -> bytes:
        """One message of this type from its field values (in the field's unit, see the module doc)."""
        if len(values) != len(self.fields):
            raise ValueError(f"{self.name}: {len(values)} values for {len(self.fields)} fields")
        raw = []
        for v, (kind, scale, rng) in zip(values, self._scales):
            if kind == "s":
                b = v if isinstance(v, bytes) else str(v).encode("ascii", "replace")
                raw.append(b[:scale])
            elif kind == "f":
                raw.append(float(v) / scale if scale != 1.0 else float(v))
            else:
                raw.append(_int(v, scale, rng))
        return HEAD + bytes((self.type,)) + self._struct.pack(*raw)


# format character -> the packing kernel's raw type code (integers by size and sign, then floats)
_RAW = {"B": 0, "M": 0, "b": 1, "H": 2, "C": 2, "h": 3, "c": 3, "I": 4, "E": 4, "i": 5, "e": 5, "L": 5,
        "Q": 6, "q": 7, "f": 8, "d": 9}
_SIZE = (1, 1, 2, 2, 4, 4, 8, 8, 4, 8)


@kernel
def _pack_rows(values, inv_scale, code, lo, hi, offset, head_pos, head_val, record, out):
    """Row r of ``values`` (one value per column) into ``out[r * record:]``: each column scaled by
    ``inv_scale``, integers rounded (half away from zero), clamped to [lo, hi] (not finite: 0) and written
    little-endian at ``offset`` (``code``: raw type, see ``_RAW``); the constant header bytes at
    ``head_pos``."""
    f4 = np.empty(1, np.float32)
    f4b = f4.view(np.uint8)
    f8 = np.empty(1, np.float64)
    f8b = f8.view(np.uint8)
    for r in range(values.shape[0]):
        base = r * record
        for j in range(head_pos.shape[0]):
            out[base + head_pos[j]] = head_val[j]
        for c in range(values.shape[1]):
            v = values[r, c] * inv_scale[c]
            o = base + offset[c]
            k = code[c]
            if k == 8:
                f4[0] = v
                for b in range(4):
                    out[o + b] = f4b[b]
            elif k == 9:
                f8[0] = v
                for b in range(8):
                    out[o + b] = f8b[b]
            else:
                if not (abs(v) < np.inf):      # NaN and infinities: 0
                    v = 0.0
                v = min(max(v, lo[c]), hi[c])
                n = np.int64(np.floor(v + 0.5)) if v >= 0.0 else -np.int64(np.floor(-v + 0.5))
                if k == 6 and v >= 9.2e18:
                    n = np.int64(-1)
                u = np.uint64(n)
                for b in range((1, 1, 2, 2, 4, 4, 8, 8)[k]):
                    out[o + b] = np.uint8((u >> np.uint64(8 * b)) & np.uint64(255))


class RowPacker:
    """Many messages at once: for each of ``k`` instants one message of each of ``types`` (in that
    order, back to back), from a ``k x width`` matrix of field values (every type's fields in order;
    numeric fields only), byte for byte as :meth:`MessageType.pack` makes them one by one, in one
    compiled call."""

    def __init__(self, types):
        self.types = tuple(types)
        code, inv, lo, hi, offset, head_pos, head_val = [], [], [], [], [], [], []
        pos = 0
        for m in self.types:
            for b in (HEAD[0], HEAD[1], m.type):
                head_pos.append(pos)
                head_val.append(b)
                pos += 1
            for f, (kind, scale, rng) in zip(m.fields, m._scales):
                if kind == "s":
                    raise ValueError(f"{m.name}.{f.label}: a string field cannot be packed in rows")
                k = _RAW[f.fmt]
                code.append(k)
                inv.append(1.0 / scale)
                a, b = rng if rng is not None else (-math.inf, math.inf)
                lo.append(float(a))
                hi.append(float(b))
                offset.append(pos)
                pos += _SIZE[k]
        self.width = len(code)
        self.record = pos           # bytes of one instant's messages
        self._args = (np.array(inv), np.array(code, dtype=np.int64), np.array(lo), np.array(hi),
                      np.array(offset, dtype=np.int64), np.array(head_pos, dtype=np.int64),
                      np.array(head_val, dtype=np.uint8), np.int64(pos))

    def pack(self, values: np.ndarray) -> np.ndarray:
        """The ``k x width`` ``values`` as ``k * record`` bytes (uint8, instant after instant)."""
        out = np.empty(values.shape[0] * self.record, dtype=np.uint8)
        _pack_rows(np.ascontiguousarray(values, dtype=np.float64), *self._args, out)
        return out


def _int(v, scale: float, rng: tuple[int, int]) -> int:
    try:
        x = float(v) / scale
    except (TypeError, ValueError):
        return 0
    if not math.isfinite(x):
        return 0
    lo, hi = rng
    x = max(lo, min(hi, x))
    return int(max(lo, min(hi, math.floor(x + 0.5) if x >= 0.0 else -math.floor(-x + 0.5))))


# ---- the self-description ------------------------------------------------------------------------
FMT = MessageType(FMT_TYPE, "FMT", (
    Field("Type", "B", doc="unique-to-this-log identifier of the message being defined"),
    Field("Length", "B", "b", doc="bytes of the message, header included"),
    Field("Name", "n", doc="name of the message being defined"),
    Field("Format", "N", doc="format characters of its fields"),
    Field("Columns", "Z", doc="its labels, comma-separated")),
    doc="the format of a message type (the log describes itself)", rate="at the start of the log")


def fmt_message(m: MessageType) -> bytes:
    """The FMT message defining ``m``."""
    return FMT.pack(m.type, m.length, m.name, m.format, m.labels)


def unit_message(unit_type: MessageType, t_s: float, ch: str) -> bytes:
    return unit_type.pack(t_s, ord(ch), UNITS[ch])


def mult_message(mult_type: MessageType, t_s: float, ch: str) -> bytes:
    return mult_type.pack(t_s, ord(ch), MULTIPLIERS[ch])


def fmtu_message(fmtu_type: MessageType, t_s: float, m: MessageType) -> bytes:
    return fmtu_type.pack(t_s, m.type, m.units, m.mults)


def header(types, unit_type: MessageType, mult_type: MessageType, fmtu_type: MessageType,
           t_s: float = 0.0) -> bytes:
    """The start of a log as ArduPilot's LoggerMessageWriter writes it: an FMT per type (FMT's own
    first), then a UNIT per unit character and a MULT per multiplier character the types use, then
    an FMTU per type."""
    types = [FMT] + [m for m in types if m.type != FMT_TYPE]
    units = sorted({c for m in types for c in m.units})
    mults = sorted({c for m in types for c in m.mults})
    out = bytearray()
    for m in types:
        out += fmt_message(m)
    for c in units:
        out += unit_message(unit_type, t_s, c)
    for c in mults:
        out += mult_message(mult_type, t_s, c)
    for m in types:
        out += fmtu_message(fmtu_type, t_s, m)
    return bytes(out)
