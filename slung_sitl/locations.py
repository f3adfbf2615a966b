"""Named home locations, as ArduPilot SITL's ``sim_vehicle.py -L NAME``: ArduPilot's own table
(``locations.txt`` beside this module: its ``Tools/autotest/locations.txt``), the user's
``~/.config/ardupilot/locations.txt`` first (sim_vehicle.py reads it first too), and the embedded site's
home under ``RoundPond`` (and its full name). A name matches exactly, else ignoring case.

:func:`parse_home` is what ``--home`` takes: a name, or ``LAT,LON,ALT[,HDG]`` (deg, deg, m AMSL, deg).
"""
from __future__ import annotations

import difflib
import math
import os
import re
from pathlib import Path

from physics.site import DEFAULT_SITE

TABLE = Path(__file__).with_name("locations.txt")
SITE_NAME = "RoundPond"                                     # the embedded site (physics/site.py)
_COMMENT = re.compile(r"\s*#.*")


def user_table() -> Path:
    """The user's own table, as sim_vehicle.py's (``$XDG_CONFIG_HOME/ardupilot/locations.txt``)."""
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(base) / "ardupilot" / "locations.txt"


def read_table(path: Path) -> dict[str, str]:
    """``NAME=lat,lon,alt,heading`` lines of ``path`` (comments and blank lines skipped; missing: {})."""
    out: dict[str, str] = {}
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return out
    for line in text.splitlines():
        line = _COMMENT.sub("", line).strip()
        if "=" in line:
            name, _, loc = line.partition("=")
            out.setdefault(name.strip(), loc.strip())
    return out


def locations() -> dict[str, str]:
    """Every known name -> its ``lat,lon,alt,heading`` text (the user's table wins)."""
    if not TABLE.is_file():      # package data: without it, "--home CMAC" would read as an unknown name
        raise FileNotFoundError(f"{TABLE}: ArduPilot's locations table is missing from this install")
    h = DEFAULT_SITE.home
    table = {SITE_NAME: ",".join(f"{v:.9g}" for v in h), DEFAULT_SITE.name: ",".join(f"{v:.9g}" for v in h)}
    for name, loc in {**read_table(TABLE), **read_table(user_table())}.items():
        table[name] = loc
    return table


def _numbers(text: str) -> tuple[float, float, float, float]:
    try:
        parts = [float(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"--home expects LAT,LON,ALT[,HDG] or a location name, not {text!r}") from None
    if len(parts) == 3:
        parts.append(0.0)
    if len(parts) != 4 or not all(math.isfinite(x) for x in parts):
        raise ValueError(f"--home expects LAT,LON,ALT[,HDG] (deg, deg, m AMSL, deg), not {text!r}")
    lat, lon, alt, hdg = parts
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ValueError(f"--home latitude/longitude out of range in {text!r}")
    return (lat, lon, alt, hdg)


def parse_home(s: str | None):
    """A location name or ``LAT,LON,ALT[,HDG]`` -> (lat, lon, alt, heading), None for no ``--home``; a
    ValueError names what is wrong (an unknown name with the closest known ones)."""
    if not s:
        return None
    s = s.strip()
    table = locations()
    loc = table.get(s) or next((v for k, v in table.items() if k.lower() == s.lower()), None)
    if loc is not None:
        return _numbers(loc)
    if not re.match(r"^[-+.\d]", s):
        close = difflib.get_close_matches(s, list(table), n=3, cutoff=0.5)
        raise ValueError(f"--home: unknown location {s!r}" + (f" (did you mean {', '.join(close)}?)" if close else "")
                         + f"; known: {', '.join(sorted(table, key=str.lower)[:12])}, ... "
                         f"(`slung-sitl run --list-locations`), or LAT,LON,ALT[,HDG]")
    return _numbers(s)
