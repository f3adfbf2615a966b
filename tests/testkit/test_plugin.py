"""The pytest plugin as a user's project meets it: a test file in a directory of its own (no conftest,
no rootdir of ours), the plugin found through its pytest11 entry point, run by a separate pytest
process, also under pytest-xdist (-n 2)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def run_user_tests(project: Path, *args: str) -> tuple[subprocess.CompletedProcess, dict[str, str]]:
    """pytest in ``project`` (its own rootdir); returns the run and {test name: failure/error message}."""
    junit = project / "junit.xml"
    r = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "--rootdir", str(project),
                        f"--junitxml={junit}", "-q", *args], cwd=project, capture_output=True, text=True,
                       timeout=600, check=False)
    problems = {}
    if junit.exists():
        for case in ET.parse(junit).getroot().iter("testcase"):
            for tag in ("failure", "error"):
                el = case.find(tag)
                if el is not None:
                    problems[case.get("name")] = (el.get("message") or "") + "\n" + (el.text or "")
    return r, problems


def test_a_users_test_file_needs_no_conftest_and_runs_under_xdist(tmp_path):
    shutil.copy(EXAMPLES / "test_my_ground_station.py", tmp_path / "test_gcs.py")
    r, problems = run_user_tests(tmp_path, "-n", "2", "-k", "sees or take_off or tcp or refused")
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "4 passed" in r.stdout and not problems
    assert not (tmp_path / "conftest.py").exists()


BAD_USE = '''
import os
import pytest

@pytest.mark.sitl(config={"plant": {"bogus": 1}})
def test_bad_config(sitl):
    pass

@pytest.mark.sitl(controller="mpc")
def test_bad_controller(sitl):
    pass

@pytest.mark.sitl(params={"NO_SUCH_PARAM": 1})
def test_unknown_param(sitl):
    pass

@pytest.mark.sitl(params={"WPNAV_SPEED": 99999})
def test_refused_param(sitl):
    pass

@pytest.mark.sitl(spedup=10)
def test_misspelt_option(sitl):
    pass

@pytest.mark.sitl("pid")
def test_positional(sitl):
    pass

def test_failing_test_still_stops_the_vehicle(sitl):
    open("pid.txt", "w").write(str(sitl.proc.pid))
    assert False, "the user's assertion"

def test_a_wait_says_what_it_waited_for(sitl):
    sitl.mavlink().wait_mode("AUTO", timeout=2)

def test_no_report_before_a_flight(sitl):
    sitl.report(timeout=0.2)

@pytest.mark.sitl(faults=[{"at": 5, "gps": "off", "colour": "red"}])
def test_bad_fault_file(sitl):
    pass

def test_bad_inject(sitl):
    sitl.inject("gpz", "off")
'''


def test_bad_use_fails_at_once_with_a_clear_message(tmp_path):
    (tmp_path / "test_bad.py").write_text(BAD_USE)
    r, problems = run_user_tests(tmp_path, "-n", "2")
    out = r.stdout
    assert r.returncode == 1, out
    assert len(problems) == 11, (sorted(problems), out[-3000:])
    for name in problems:
        assert "Traceback" not in problems[name].splitlines()[0], problems[name]
    # the CLI's own one-line messages, from a vehicle that exited at once (not a start timeout)
    assert "slung-sitl run: " in problems["test_bad_config"] and "'bogus'" in problems["test_bad_config"]
    assert "invalid choice: 'mpc'" in problems["test_bad_controller"]
    assert all("sent no HEARTBEAT" not in m for m in problems.values())
    assert "Unknown parameter NO_SUCH_PARAM" in problems["test_unknown_param"]
    assert "WPNAV_SPEED" in problems["test_refused_param"] and "stays 300" in problems["test_refused_param"]
    assert "unknown option 'spedup'" in problems["test_misspelt_option"]
    assert "options by name only" in problems["test_positional"]
    # a failing test: the user's message, the vehicle's log in the report, the vehicle reaped
    assert "the user's assertion" in problems["test_failing_test_still_stops_the_vehicle"]
    assert "slung-sitl vehicle log" in out
    pid = int((tmp_path / "pid.txt").read_text())
    assert not _running(pid)
    # a failed wait names what it awaited and what came instead
    msg = problems["test_a_wait_says_what_it_waited_for"]
    assert "waited 2 s of simulated time for mode AUTO" in msg and "modes seen: LOITER" in msg
    assert "no flight report" in problems["test_no_report_before_a_flight"]
    # a fault file's unknown key: the CLI's one line; a fault that does not exist: its name and the known ones
    assert "slung-sitl run: " in problems["test_bad_fault_file"] and "'colour'" in problems["test_bad_fault_file"]
    assert "unknown fault 'gpz'" in problems["test_bad_inject"] and "gps_glitch" in problems["test_bad_inject"]


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:   # a zombie (exited, not yet reaped by its new parent) is not running either
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False
