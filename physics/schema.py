"""The value schema and the one YAML reader, shared by every layer (this is the lowest that needs them).

A :class:`Field` describes one bounded value: name, type (``"float"`` or ``"int"``), default, min,
max, units and description. The plant's constants (``physics.params.SPEC``), the environment, the
emulator configuration (``autopilot.config``), the sampling-plan format (``mission.plan``) and the
parameter table (``mission.params.ParamDef`` is a Field) all check their values with
:meth:`Field.check`, so a refusal always reads the same way: where, the value, the range, the units.

:func:`read_yaml_file` / :func:`parse_yaml` read YAML with errors that name the file and the line,
never a traceback. :func:`to_si` converts a value in a Field's units (cm, cm/s, cdeg, ms, deg, %) to SI.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

FIELD_TYPES = ("float", "int")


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
       "deg": (1.0, math.pi / 180.0), "ms": (1000.0, 1.0), "%": (100.0, 1.0), "mAh": (1.0, 3.6)}


def to_si(value: float, units: str) -> float:
    """A value in ``units`` converted to SI (m, m/s, m/s^2, rad, s, fraction, C); other units are SI."""
    div, factor = _SI.get(units, (1.0, 1.0))
    v = float(value)
    if div != 1.0:
        v = v / div
    return v * factor if factor != 1.0 else v


def parse_yaml(text: str, source: str = "<yaml>") -> Any:
    """YAML text -> Python data; bad syntax is a :class:`ConfigError` naming ``source`` and the line."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"{source}: not valid YAML{where}: {problem}") from None


def read_yaml_file(path: str | Path) -> Any:
    """Read and parse a YAML file; an unreadable file is a :class:`ConfigError` naming it."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot read ({getattr(e, 'strerror', None) or e})") from None
    return parse_yaml(text, str(path))
