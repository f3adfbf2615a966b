"""The console script: every subcommand has --help; bad input gives one clear line and exit 2."""
from __future__ import annotations

import subprocess
import sys

import pytest

SLUNG = [sys.executable, "-m", "slung_sitl.cli"]


@pytest.mark.parametrize("cmd", ["run", "demo", "plan", "experiments", "bench", "params", "plant-demo", "warmup"])
def test_help(cmd):
    r = subprocess.run(SLUNG + [cmd, "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "usage" in r.stdout


@pytest.mark.parametrize("text, expect", [
    ("broken: [\n", "not valid YAML at line 2"),
    ("plant:\n  cable:\n    length: -3\n", "'cable.length' = -3 is out of range [0.05, 20] m"),
    ("plant:\n  cable:\n    lenght: 0.3\n", "unknown key 'cable.lenght'"),
    ("params:\n  RTL_ALT: 1e9\n", "RTL_ALT: 1e+09 outside [0, 8000] cm"),
    ("sim:\n  control_hz: 300\n", "must divide sim.physics_hz"),
])
@pytest.mark.parametrize("cmd", ["run", "demo"])
def test_bad_config_is_one_clear_line(tmp_path, text, expect, cmd):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(text)
    r = subprocess.run(SLUNG + [cmd, "--config", str(cfg)] + (["--duration", "1"] if cmd == "run" else []),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert expect in r.stderr and str(cfg) in r.stderr
    assert "Traceback" not in r.stderr


def test_a_config_plant_key_overrides_one_default_and_keeps_the_rest(tmp_path):
    """A user's `plant:` keys override the embedded default's one by one (the realistic terms stay on);
    `plant: seed` is the seed's model."""
    from autopilot.config import load
    from physics import PlantParams

    default = load().plant
    f = tmp_path / "c.yaml"
    f.write_text("plant:\n  cable: {length: 0.5}\n")
    p = load(f).plant
    assert p.cable_length == 0.5 and p.cable_elastic == default.cable_elastic == 1
    assert p.contact_legs == default.contact_legs == 1
    f.write_text("plant: seed\n")
    seed = load(f).plant
    assert seed.cable_elastic == seed.contact_legs == PlantParams.from_seed().cable_elastic == 0


def test_bench_measures_the_micro_figures():
    """`slung-sitl bench` runs (the plant and controller groups, short): positive figures in its JSON.
    The long groups (stack, demo, realtime, fleet, kit) are measured by hand for docs/performance.md."""
    import json
    r = subprocess.run(SLUNG + ["bench", "--only", "plant", "--only", "controller", "--quick", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    figures = json.loads(r.stdout.strip().splitlines()[-1])
    for key in ("plant_rtf", "plant_derivatives_per_s", "controller_steps_per_s", "harness_rtf_adrc"):
        assert figures[key] > 0, (key, figures)


def _run_once(*args):
    """``slung-sitl run ARGS`` for no time at all (to a free port), as a user types it."""
    from slung_sitl.testing import free_port

    port = free_port(__import__("socket").SOCK_DGRAM)
    return subprocess.run(SLUNG + ["run", "--duration", "0", "--out", f"udp:127.0.0.1:{port}", *args],
                          capture_output=True, text=True, timeout=240)


@pytest.mark.parametrize("home", [["--home", "-35.363261,149.165230,584,353"], ["--home", "CMAC"], ["-L", "CMAC"],
                                  ["-L", "-35.363261,149.165230,584,353"], ["--home=cmac"]])
def test_home_as_arducopter_users_type_it(home):
    """A southern latitude is a value, not an option; ArduPilot's named locations (sim_vehicle.py -L)."""
    r = _run_once(*home)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "home -35.3632610,149.1652300,584 m" in r.stdout, r.stdout


def test_home_names_the_embedded_site_and_refuses_an_unknown_name():
    r = _run_once("--home", "RoundPond")
    assert r.returncode == 0 and "home 51.50555" in r.stdout, r.stdout + r.stderr
    r = subprocess.run(SLUNG + ["run", "--home", "CMACC", "--duration", "0"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "unknown location 'CMACC' (did you mean CMAC" in r.stdout + r.stderr
    assert "Traceback" not in r.stderr


def test_list_locations_is_arducopters_table_plus_the_site():
    r = subprocess.run(SLUNG + ["run", "--list-locations"], capture_output=True, text=True, timeout=60)
    lines = r.stdout.splitlines()
    assert r.returncode == 0 and "CMAC=-35.363261,149.165230,584,353" in lines and "Kingaroy=-26.583528,151.840440,444,169" in lines
    assert any(line.startswith("RoundPond=51.50") for line in lines) and len(lines) > 60
