"""Emulator configuration: site, environment, plant constants, rates and parameter overrides.

A YAML file (``--config``) with the sections of ``autopilot/default_config.yaml``; every section is
optional and falls back to the embedded default. Errors name the key and the file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from autopilot.params import ParamError, ParamStore
from physics.environment import Environment
from physics.params import PlantParams
from physics.schema import ConfigError, Field, parse_yaml, read_yaml_file
from physics.site import DEFAULT_SITE, Site

KNOWN = {"site", "environment", "plant", "sim", "params"}
SIM_FIELDS = {
    "physics_hz": Field("physics_hz", "int", 500, 100, 10000, "Hz", "plant integration rate"),
    "control_hz": Field("control_hz", "int", 500, 10, 5000, "Hz", "controller rate (divides physics_hz)"),
    "nav_hz": Field("nav_hz", "int", 50, 1, 500, "Hz", "navigation/mission rate (divides control_hz)"),
    "seed": Field("seed", "int", 0, 0, 2**31 - 1, "", "random seed"),
}


@dataclass(frozen=True)
class SimConfig:
    site: Site
    environment: Environment
    plant: PlantParams
    physics_hz: int = 500
    control_hz: int = 500
    nav_hz: int = 50
    seed: int = 0
    params: dict[str, float] = field(default_factory=dict)
    source: str = "<embedded default>"


def default_text() -> str:
    return resources.files("autopilot").joinpath("default_config.yaml").read_text(encoding="utf-8")


def _site(d: Any, src: str) -> Site:
    if d in (None, "default"):
        return DEFAULT_SITE
    return Site.from_dict(d, src)


def load(path: str | Path | None = None, overrides: dict | None = None) -> SimConfig:
    base = dict(parse_yaml(default_text(), "<embedded default>") or {})
    src = "<embedded default>"
    if path is not None:
        src = str(path)
        user = read_yaml_file(path)
        if user is None:   # an empty file is a mistake (a wrong file, a truncated copy), not "defaults"
            raise ConfigError(f"{src}: the file is empty (give at least one section, or leave out --config)")
        if not isinstance(user, dict):
            raise ConfigError(f"{src}: top level must be a mapping")
        for k in user:
            if k not in KNOWN:
                raise ConfigError(f"{src}: unknown section '{k}' (known: {', '.join(sorted(KNOWN))})")
        _merge(base, user)
    if overrides:
        _merge(base, overrides)
    site = _site(base.get("site"), src)
    env = Environment.from_dict(base.get("environment"), src, site.water_bodies())
    plant = PlantParams.from_dict(base.get("plant"), src)   # (``plant: seed`` left None: the seed's model)
    sim = base.get("sim") or {}
    if not isinstance(sim, dict):
        raise ConfigError(f"{src}: 'sim' must be a mapping")
    unknown = set(sim) - set(SIM_FIELDS)
    if unknown:
        raise ConfigError(f"{src}: unknown key 'sim.{sorted(unknown)[0]}'")
    vals = {k: f.check(sim.get(k, f.default), f"{src}: 'sim.{k}'") for k, f in SIM_FIELDS.items()}
    if vals["physics_hz"] % vals["control_hz"]:
        raise ConfigError(f"{src}: sim.control_hz ({vals['control_hz']}) must divide sim.physics_hz ({vals['physics_hz']})")
    if vals["control_hz"] % vals["nav_hz"]:
        raise ConfigError(f"{src}: sim.nav_hz ({vals['nav_hz']}) must divide sim.control_hz ({vals['control_hz']})")
    if not math.isclose(1.0 / vals["physics_hz"], plant.integration_dt) and "plant" in (base or {}) and \
            "integration" in (base.get("plant") or {}):
        raise ConfigError(f"{src}: plant.integration.dt must equal 1/sim.physics_hz")
    plant = PlantParams.from_dict({"integration": {"dt": 1.0 / vals["physics_hz"]}}, src, plant)
    params = base.get("params") or {}
    if not isinstance(params, dict):
        raise ConfigError(f"{src}: 'params' must be a mapping of NAME: value")
    check = ParamStore()
    for k, v in params.items():
        try:
            check.check(str(k), v)
        except ParamError as e:
            raise ConfigError(f"{src}: params.{e}") from None
    params = dict(params)
    if plant.winch_enabled:       # a fitted drum is the autopilot's winch unless the params say otherwise
        params.setdefault("WINCH_TYPE", 1)
    elif params.get("WINCH_TYPE", 0) != 0:
        raise ConfigError(f"{src}: params.WINCH_TYPE {params['WINCH_TYPE']}: no winch fitted (plant: winch: "
                          f"enabled is 0): only 0 is valid")
    return SimConfig(site, env, plant, vals["physics_hz"], vals["control_hz"], vals["nav_hz"], vals["seed"],
                     params, src)


def _merge(base: dict, user: dict) -> None:
    """A user's sections over the embedded default's: ``plant`` key by key within each of its sections,
    ``sim`` and ``params`` key by key, ``site`` and ``environment`` as a whole (each describes a whole
    world). ``plant: seed`` flies the seed's model (no realistic term of the default)."""
    for k, v in user.items():
        if k == "plant" and v == "seed":
            base[k] = None
        elif k == "plant" and isinstance(v, dict) and isinstance(base.get(k), dict):
            merged = {s: dict(b) if isinstance(b, dict) else b for s, b in base[k].items()}
            for sec, body in v.items():
                if isinstance(body, dict) and isinstance(merged.get(sec), dict):
                    merged[sec].update(body)
                else:
                    merged[sec] = body
            base[k] = merged
        elif k in ("sim", "params") and isinstance(v, dict) and isinstance(base.get(k), dict):
            base[k] = {**base[k], **v}
        else:
            base[k] = v
