"""The value schema and the one YAML reader, shared by every layer (this is the lowest that needs them).

A :class:`Field` describes one bounded value: name, type (``"float"`` or ``"int"``), default, min,
max, units and description. The plant's constants (``physics.params.SPEC``), the environment, the
emulator configuration (``autopilot.config``), the sampling-plan format (``mission.plan``) and the
parameter table (``mission.params.ParamDef`` is a Field) all check their values with
:meth:`Field.check`, so a refusal always reads the same way: where, the value, the range, the units.

:func:`read_yaml_file` / :func:`parse_yaml` read YAML with errors that name the file and the line,
never a traceback, within limits: at most :data:`MAX_YAML_BYTES` and :data:`MAX_DEPTH` levels of
nesting (a hostile file is refused at once instead of parsed for minutes or recursing until Python
gives up). :func:`read_text_file` is the one way a user's text file is read (size limit, UTF-8 with
or without BOM, no binary). :func:`to_si` converts a value in a Field's units (cm, cm/s, cdeg, ms,
deg, %) to SI.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

FIELD_TYPES = ("float", "int")
MAX_YAML_BYTES = 64 * 1024      # configs and sampling plans are a few KB; YAML parsing is slow
MAX_TEXT_BYTES = 4 * 1024 * 1024  # mission files (.waypoints, .plan): 724 items are ~300 KB
MAX_DEPTH = 32                  # nesting of lists/mappings ([ and {) in any file we read
# libyaml's parser when present (several times faster; same YAML 1.1 resolver as SafeLoader)
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class ConfigError(ValueError):
    """A configuration value or file was refused; the message names the file, key, value and why."""


@dataclass(frozen=True)
class Field:
    name: str
    type: str            # "float" or "int"
    default: float
    min: float
    max: float
    units: str
    description: str
    min_exclusive: bool = False   # the value must be > min (not >=)

    def __post_init__(self) -> None:
        if self.type not in FIELD_TYPES:
            raise ValueError(f"{self.name}: type must be one of {FIELD_TYPES}")
        if not (self.min <= self.default <= self.max):
            raise ValueError(f"{self.name}: default {self.default} outside [{self.min}, {self.max}]")

    def in_range(self, v: float) -> bool:
        return math.isfinite(v) and (self.min < v if self.min_exclusive else self.min <= v) and v <= self.max

    def check(self, value: Any, where: str = "") -> float:
        """``value`` as this field's number (an int for ``"int"`` fields), or :class:`ConfigError`
        naming ``where`` (default: the field's name), the value and the range."""
        where = where or self.name
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {value!r}")
        v = float(value)
        if not self.in_range(v):
            lo = "(" if self.min_exclusive else "["
            raise ConfigError(f"{where} = {value!r} is out of range {lo}{self.min:g}, {self.max:g}] "
                              f"{self.units}".rstrip())
        if self.type == "int":
            if v != int(v):
                raise ConfigError(f"{where} must be a whole number, got {value!r}")
            return int(v)
        return v

    def problem(self, value: Any) -> str:
        """Why ``value`` is refused, in the words of a field-by-field report ("0.5 m must be >= 1.35 m",
        "'fast' is not a number"), or "" when it is acceptable."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
            return f"{value!r} is not a number"
        v = float(value)
        u = f" {self.units}" if self.units else ""
        if self.min_exclusive and v <= self.min:
            return f"{v:g}{u} must be > {self.min:g}{u}"
        if v < self.min:
            return f"{v:g}{u} must be >= {self.min:g}{u}"
        if v > self.max:
            return f"{v:g}{u} must be <= {self.max:g}{u}"
        if self.type == "int" and v != int(v):
            return f"{v:g} must be a whole number"
        return ""

    def si(self, value: float) -> float:
        """``value`` (in this field's units) in SI units."""
        return to_si(value, self.units)


# units of the parameter table (ArduPilot's where a ground station relies on them) -> SI as
# (divisor, factor): a decimal prefix divides (300 cm / 100 is exactly the double nearest 3 m; times
# 0.01, which is no binary fraction, it may be one bit off), an angle then multiplies by pi/180 as
# math.radians does
_SI = {"cm": (100.0, 1.0), "cm/s": (100.0, 1.0), "cm/s/s": (100.0, 1.0), "cdeg": (100.0, math.pi / 180.0),
       "deg": (1.0, math.pi / 180.0), "deg/s": (1.0, math.pi / 180.0), "ms": (1000.0, 1.0), "us": (1e6, 1.0), "%": (100.0, 1.0), "mAh": (1.0, 3.6),
       "km": (1.0, 1000.0)}


def to_si(value: float, units: str) -> float:
    """A value in ``units`` converted to SI (m, m/s, m/s^2, rad, s, fraction, C); other units are SI."""
    div, factor = _SI.get(units, (1.0, 1.0))
    v = float(value)
    if div != 1.0:
        v = v / div
    return v * factor if factor != 1.0 else v


def nesting_depth(text: str) -> int:
    """The deepest nesting of ``[``/``{`` in ``text`` (brackets inside quotes count too: an upper
    bound, which is what a limit needs)."""
    depth = top = 0
    for ch in text:
        if ch in "[{":
            depth += 1
            if depth > top:
                top = depth
        elif ch in "]}":
            depth = max(0, depth - 1)
    return top


def check_nesting(text: str, source: str) -> None:
    """:class:`ConfigError` if ``text`` nests deeper than :data:`MAX_DEPTH`."""
    if "[" in text or "{" in text:
        d = nesting_depth(text)
        if d > MAX_DEPTH:
            raise ConfigError(f"{source}: nested {d} levels deep (limit {MAX_DEPTH})")


def parse_yaml(text: str, source: str = "<yaml>") -> Any:
    """YAML text -> Python data; bad syntax, a file over :data:`MAX_YAML_BYTES` or nested deeper
    than :data:`MAX_DEPTH` is a :class:`ConfigError` naming ``source`` (and the line)."""
    n = len(text.encode("utf-8", "surrogatepass"))
    if n > MAX_YAML_BYTES:
        raise ConfigError(f"{source}: {n} bytes is too large for a YAML file (limit {MAX_YAML_BYTES // 1024} KiB)")
    check_nesting(text, source)
    try:
        return yaml.load(text, Loader=_LOADER)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"{source}: not valid YAML{where}: {problem}") from None
    except RecursionError:   # deep block nesting (indentation) passes the bracket count
        raise ConfigError(f"{source}: nested too deeply") from None


def read_text_file(path: str | Path, limit: int = MAX_TEXT_BYTES) -> str:
    """A user's text file (UTF-8, a BOM allowed), or a :class:`ConfigError` naming it and why:
    missing or unreadable, larger than ``limit`` bytes, binary (NUL bytes) or not UTF-8."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > limit:
            raise ConfigError(f"{path}: {size} bytes is too large (limit {limit // 1024} KiB)")
        data = path.read_bytes()
    except OSError as e:
        raise ConfigError(f"{path}: cannot read ({e.strerror or e})") from None
    if b"\x00" in data:
        hint = " (UTF-16? save it as UTF-8)" if data[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        raise ConfigError(f"{path}: not a text file (NUL bytes){hint}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not UTF-8 text (byte {e.start}: {data[e.start:e.start + 1]!r})") from None


def read_yaml_file(path: str | Path) -> Any:
    """Read and parse a YAML file; an unreadable, oversized, binary or bad file is a
    :class:`ConfigError` naming it."""
    return parse_yaml(read_text_file(path, MAX_YAML_BYTES), str(path))
