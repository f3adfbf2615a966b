"""The slung-sitl pytest plugin (entry point ``pytest11: slung_sitl``): after ``pip install slung-sitl``
a test file needs no conftest to fly a vehicle.

Fixtures:

* ``sitl`` -- a started :class:`slung_sitl.testing.SitlVehicle` (``slung-sitl run`` in a child process
  on free ports, its state in the test's ``tmp_path``), stopped and reaped after the test, also when
  it fails. Options come from the marker ``@pytest.mark.sitl(controller="pid", speedup=10, seed=0,
  home=(lat, lon, alt), config="my.yaml" or {...}, params={"RTL_ALT": 1500}, tcp=True,
  wait_armable=True, args=[...], start_timeout=120, faults="scenario.yaml" or [{"phase": "fill", "after": 10,
  "gps": "off"}, ...])``; a marker on the module or class applies to each
  test, the closest one wins key by key.
* ``sitl_factory`` -- ``sitl_factory(**options)`` starts one more vehicle (same options as the marker),
  for tests that need several or decide the options at run time; all are stopped after the test.

Bad use fails the test at once: an unknown marker option, or the CLI's own one-line message when
``slung-sitl run`` refuses its configuration or arguments. When a test fails, the last lines of each
vehicle's output are added to the report ("slung-sitl vehicle log").
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pytest

from slung_sitl.testing.vehicle import SitlVehicle, VehicleStartError

OPTIONS = ("controller", "speedup", "seed", "home", "config", "params", "tcp", "wait_armable", "args",
           "start_timeout", "faults")
_VEHICLES = pytest.StashKey[list]()


def pytest_configure(config) -> None:
    config.addinivalue_line(
        "markers", "sitl(controller='adrc', speedup='max', seed=0, home=None, config=None, params=None, "
                   "tcp=False, wait_armable=True, args=(), start_timeout=120, faults=None): the vehicle of the "
                   "`sitl` fixture (slung-sitl, docs/testing.md)")


def marker_options(node) -> dict:
    """The ``sitl`` marker options that apply to ``node`` (module, then class, then function: the
    closest wins); a positional argument, an unknown option or a wrong type fails the test."""
    opts: dict = {}
    for mark in reversed(list(node.iter_markers("sitl"))):
        if mark.args:
            pytest.fail(f"@pytest.mark.sitl takes options by name only (got {mark.args!r}); "
                        f"options: {', '.join(OPTIONS)}", pytrace=False)
        unknown = [k for k in mark.kwargs if k not in OPTIONS]
        if unknown:
            pytest.fail(f"@pytest.mark.sitl: unknown option {unknown[0]!r}; options: {', '.join(OPTIONS)}",
                        pytrace=False)
        opts.update(mark.kwargs)
    check_options(opts)
    return opts


def check_options(opts: dict) -> None:
    """Type checks the command line cannot make (values themselves are checked by ``slung-sitl run``)."""
    if "params" in opts and opts["params"] is not None and not isinstance(opts["params"], Mapping):
        pytest.fail(f"@pytest.mark.sitl: params must be a mapping name -> value, got {opts['params']!r}",
                    pytrace=False)
    for name, value in (opts.get("params") or {}).items():
        if not isinstance(name, str) or isinstance(value, bool) or not isinstance(value, (int, float)):
            pytest.fail(f"@pytest.mark.sitl: params[{name!r}] = {value!r}: a parameter name and a number "
                        f"are needed", pytrace=False)
    if "config" in opts and opts["config"] is not None and not isinstance(opts["config"], (str, Path, Mapping)):
        pytest.fail(f"@pytest.mark.sitl: config must be a YAML path or a mapping, got {opts['config']!r}",
                    pytrace=False)
    if "faults" in opts and opts["faults"] is not None and not isinstance(opts["faults"], (str, Path, list, Mapping)):
        pytest.fail(f"@pytest.mark.sitl: faults must be a fault file's path, a list of entries or a mapping, "
                    f"got {opts['faults']!r}", pytrace=False)
    if "args" in opts and isinstance(opts["args"], str):
        pytest.fail(f"@pytest.mark.sitl: args must be a list of arguments, got the string {opts['args']!r}",
                    pytrace=False)
    for key in ("tcp", "wait_armable"):
        if key in opts and not isinstance(opts[key], bool):
            pytest.fail(f"@pytest.mark.sitl: {key} must be True or False, got {opts[key]!r}", pytrace=False)


def _start(request, state_dir: Path, opts: dict) -> SitlVehicle:
    vehicle = SitlVehicle(state_dir, **opts)
    request.node.stash.setdefault(_VEHICLES, []).append(vehicle)
    try:
        return vehicle.start()
    except VehicleStartError as e:
        why = str(e)
    pytest.fail(why, pytrace=False)


@pytest.fixture
def sitl(request, tmp_path):
    """A running vehicle configured by ``@pytest.mark.sitl(...)``: ``.url``, ``.mavlink()``, ``.tcp_url``,
    ``.state_dir``, ``.report()``, ``.sleep(sim_s)`` (docs/testing.md)."""
    vehicle = _start(request, tmp_path / "sitl", marker_options(request.node))
    try:
        yield vehicle
    finally:
        vehicle.stop()


@pytest.fixture
def sitl_factory(request, tmp_path):
    """``sitl_factory(**options)`` -> one more started vehicle (state in ``tmp_path/sitl-N``)."""
    made: list[SitlVehicle] = []

    def make(**opts) -> SitlVehicle:
        unknown = [k for k in opts if k not in OPTIONS]
        if unknown:
            pytest.fail(f"sitl_factory: unknown option {unknown[0]!r}; options: {', '.join(OPTIONS)}",
                        pytrace=False)
        check_options(opts)
        v = _start(request, tmp_path / f"sitl-{len(made) + 1}", opts)
        made.append(v)
        return v
    try:
        yield make
    finally:
        for v in made:
            v.stop()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if rep.failed:
        for i, v in enumerate(item.stash.get(_VEHICLES, [])):
            rep.sections.append((f"slung-sitl vehicle log{f' {i + 1}' if i else ''} ({v.log_path})",
                                 v.log_tail(30)))
