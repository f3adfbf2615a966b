"""Every script in examples/ runs against a real vehicle (the `sitl` fixture at --speedup max), as a
user would run it against `slung-sitl run`: the script is its own process and connects to `sitl.url`."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from mission.builtin import builtin_mission_yaml

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def run_example(name: str, sitl, *args: str, timeout: float = 300.0) -> str:
    r = subprocess.run([sys.executable, str(EXAMPLES / name), *args, "--url", sitl.url], capture_output=True,
                       text=True, timeout=timeout, check=False)
    assert r.returncode == 0, f"{name} exited {r.returncode}:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r.stdout


def test_fly_plan_flies_the_sampling_plan_and_prints_progress(sitl, tmp_path):
    plan = tmp_path / "plan.yaml"
    plan.write_text(builtin_mission_yaml())
    out = run_example("fly_plan.py", sitl, str(plan))
    assert "uploaded 5 items" in out
    assert re.search(r"SAMPLE 4: fill", out) and re.search(r"reached item 4", out)
    assert "1 of 1 samples filled" in out
    assert sitl.report()["samples"][0]["outcome"] == "filled"


def test_the_plain_mavutil_mission_flies_the_square_and_lands(sitl):
    """examples/mission_mavutil.py imports pymavlink and nothing of slung-sitl's (so it runs against
    ArduCopter SITL as written); here it flies examples/square.waypoints on a real vehicle."""
    source = (EXAMPLES / "mission_mavutil.py").read_text()
    imports = set(re.findall(r"^(?:from|import) (\w+)", source, re.MULTILINE))
    assert imports == {"__future__", "argparse", "sys", "time", "pymavlink"}, imports
    out = run_example("mission_mavutil.py", sitl, str(EXAMPLES / "square.waypoints"))
    assert "uploaded 5 items" in out and "pre-arm checks passed" in out and "mission started" in out
    assert [int(s) for s in re.findall(r"current item (\d+) of 5", out)][-1] == 5
    assert re.search(r"reached items \[.*2, 3, 4", out), out
    assert re.search(r"disarmed after [\d.]+ s", out)
    report = sitl.report()
    assert report["landed"] and report["disarmed"]


def test_fly_plan_refuses_a_bad_plan_naming_the_field(tmp_path):
    plan = tmp_path / "bad.yaml"
    plan.write_text(builtin_mission_yaml().replace("volume_ml: 250", "volume_ml: 5000"))
    r = subprocess.run([sys.executable, str(EXAMPLES / "fly_plan.py"), str(plan), "--url", "udpin:127.0.0.1:9"],
                       capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode != 0
    assert "samples[0].volume_ml" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.sitl(speedup=10)   # at "max" the 50 msg/s wall cap of each stream leaves ~20 samples of a flight
def test_watch_canister_plots_the_canister(sitl, tmp_path):
    png = tmp_path / "canister.png"
    out = run_example("watch_canister.py", sitl, "--png", str(png), "--leg", "15")
    assert png.stat().st_size > 10_000
    counts = re.search(r"(\d+) swing, (\d+) tension, (\d+) canister positions", out)
    assert counts and all(int(x) > 20 for x in counts.groups()), out
    tension = float(re.search(r"mean tension while hanging ([\d.]+) N", out).group(1))
    assert 0.5 < tension < 3.0   # the empty canister's weight on the cable


@pytest.mark.sitl(speedup=20)   # the swing's 2 Hz NAMED_VALUE_FLOAT: at "max" (~270x) a poll every 20 ms of wall
# time samples it every ~5 simulated s, too seldom to catch a 15 m leg's peak
def test_param_sweep_swings_more_with_a_harder_acceleration(sitl):
    out = run_example("param_sweep.py", sitl, "--param", "WPNAV_ACCEL", "--values", "50,500", "--leg", "15")
    rows = re.findall(r"^\| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|$", out, re.MULTILINE)
    assert [r[0] for r in rows] == ["50", "500"], out
    (_, swing_soft, t_soft), (_, swing_hard, t_hard) = rows
    assert float(swing_hard) > float(swing_soft)
    assert float(t_hard) < float(t_soft)
    assert sitl.client().get_param("WPNAV_ACCEL") == 150      # put back


@pytest.mark.parametrize("action, mode", [("rtl", "RTL"), ("land", "LAND")])
def test_gcs_loss_drill(sitl, action, mode):
    out = run_example("gcs_loss_drill.py", sitl, "--action", action)
    assert "'Failsafe: GCS link lost: " in out and f"mode {mode}" in out
    assert "drill passed" in out
    # (the report's failsafe list is sampled at 10 Hz and misses a loss shorter than that: the drill
    # resumes its heartbeat at once; the message log has every STATUSTEXT)
    assert any("Failsafe: GCS link lost" in m["text"] for m in sitl.report()["messages"])
