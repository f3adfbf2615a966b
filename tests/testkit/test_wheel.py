"""The install path docs/testing.md gives a user (slung-sitl is on no package index): a wheel built from
a checkout (``pip wheel --no-deps -w dist .``, what ``python -m build --wheel`` makes too), installed
into a fresh virtual environment, and a test file of the user's, outside this repository, that gets the
``sitl`` fixture from it.

* fast: the wheel (built from a copy of the working tree, so the checkout stays clean) goes into a new
  venv with ``--no-deps``, its dependencies borrowed from this environment through a ``.pth`` line (not
  installed again). Proves the wheel's contents: every module, the package data (default config,
  ArduPilot's locations table), the ``slung-sitl`` console script, the ``pytest11`` entry point that
  makes ``sitl`` a fixture with no conftest, and that its declared dependencies are met (``pip check`` has nothing to say about slung-sitl).
* slow (-m slow): a real install, the wheel and its declared dependencies (and the user's pytest)
  resolved by pip from the configured indexes into an empty venv (~30 s from a local index, ~650 MB), then the user's test file
  flies a take-off and landing there (the numerical kernels compile once for the new install). Proves
  the dependency list is complete. Measured: the fast test ~17 s, the slow one ~190 s on a loaded
  2-core machine.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PIP = [sys.executable, "-m", "pip"]

USER_TEST = '''
def test_take_off_and_land(sitl):
    gcs = sitl.mavlink()
    assert 2.5 <= gcs.takeoff(3.0) <= 3.5
    gcs.set_mode("LAND")
    gcs.wait_landed(timeout=60)
    assert gcs.armed is False
'''


def _source_copy(dest: Path) -> Path:
    """The working tree's files (tracked and new, not ignored) copied to ``dest``."""
    try:
        files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                               capture_output=True, check=True).stdout.decode().split("\0")
    except (OSError, subprocess.CalledProcessError):
        shutil.copytree(REPO, dest, ignore=shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info",
                                                                  "__pycache__", "reports"))
        return dest
    for f in filter(None, files):
        src = REPO / f
        if src.is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)
    return dest


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("wheel")
    src = _source_copy(root / "slung-sitl")
    subprocess.run([*PIP, "wheel", "--no-deps", "-q", "-w", str(root / "dist"), str(src)], check=True,
                   capture_output=True, timeout=300)
    (whl,) = (root / "dist").glob("slung_sitl-*.whl")
    return whl


def _user_env(venv: Path) -> dict[str, str]:
    """A user's shell with the venv activated: nothing of this repository on the path."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["VIRTUAL_ENV"] = str(venv)
    return env


def _venv(path: Path) -> Path:
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(path)], check=True, timeout=120)
    return path


def _site_packages(venv: Path) -> Path:
    out = subprocess.run([str(venv / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                         capture_output=True, text=True, check=True, env=_user_env(venv)).stdout.strip()
    return Path(out)


def test_the_wheel_installs_the_cli_the_data_and_the_pytest_plugin(wheel, tmp_path):
    venv = _venv(tmp_path / "venv")
    py, env = str(venv / "bin" / "python"), _user_env(venv)
    subprocess.run([*PIP, "--python", py, "install", "-q", "--no-deps", "--no-index", str(wheel)], check=True,
                   capture_output=True, timeout=300)
    site = _site_packages(venv)
    # the dependencies, borrowed: this environment's site-packages after the venv's own (a .pth line adds
    # a directory; the .pth files inside it, this checkout's editable install among them, are not run)
    (site / "_borrowed_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    user = tmp_path / "project"
    user.mkdir()

    def run(*cmd: str) -> str:
        r = subprocess.run(list(cmd), cwd=user, env=env, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, f"{cmd}: exit {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
        return r.stdout

    where = run(py, "-c", "import slung_sitl, autopilot, gcs_bridge; print(slung_sitl.__file__, autopilot.__file__)")
    assert all(Path(p).is_relative_to(site) for p in where.split()), where      # the wheel's, not this checkout's
    assert "CMAC" in run(str(venv / "bin" / "slung-sitl"), "run", "--list-locations")   # package data
    assert "WPNAV_SPEED" in run(str(venv / "bin" / "slung-sitl"), "params")          # autopilot/default_config.yaml
    check = subprocess.run([*PIP, "--python", py, "check"], env=env, capture_output=True, text=True, timeout=300)
    assert not [line for line in check.stdout.splitlines() if line.startswith("slung-sitl ")], check.stdout
    (user / "test_mine.py").write_text(USER_TEST)
    fixtures = run(py, "-m", "pytest", "-p", "no:cacheprovider", "--fixtures", "test_mine.py")
    # the plugin, from the venv (pytest prints the path relative to the project)
    assert re.search(r"^sitl -- \.\./venv/lib/[^/]+/site-packages/slung_sitl/testing/plugin\.py", fixtures,
                     re.MULTILINE), fixtures[-3000:]


@pytest.mark.slow
def test_a_fresh_venv_installs_the_wheel_and_its_dependencies_and_runs_a_users_test(wheel, tmp_path):
    venv = _venv(tmp_path / "venv")
    py, env = str(venv / "bin" / "python"), _user_env(venv)
    try:
        # the user's environment: their pytest, and the wheel with what it declares
        subprocess.run([*PIP, "--python", py, "install", "-q", str(wheel), "pytest"], check=True,
                       capture_output=True, timeout=900)
        user = tmp_path / "project"
        user.mkdir()
        (user / "test_mine.py").write_text(USER_TEST)
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
        r = subprocess.run([py, "-m", "pytest", "-p", "no:cacheprovider", "-q", "test_mine.py"], cwd=user, env=env,
                           capture_output=True, text=True, timeout=900)
        assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout[-4000:] + r.stderr[-2000:]
    finally:
        shutil.rmtree(venv, ignore_errors=True)       # ~650 MB
