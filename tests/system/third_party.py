"""Where the third-party example scripts the conformance tests run are found.

Their code is not in this repository (a project's examples stay in its own repository): point the
tests at a checkout's ``examples/`` folder with an environment variable, or put the checkout under
``tests/third_party/checkouts/`` (git-ignored). A test whose scripts are absent is skipped, naming the
variable and the repository (docs/testing.md, "Third-party scripts")."""
from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

CHECKOUTS = Path(__file__).resolve().parents[1] / "third_party" / "checkouts"
PROJECTS = {   # name -> (environment variable, repository, its folder under CHECKOUTS)
    "dronekit": ("DRONEKIT_EXAMPLES", "https://github.com/dronekit/dronekit-python", "dronekit-python"),
    "mavsdk": ("MAVSDK_EXAMPLES", "https://github.com/mavlink/MAVSDK-Python", "MAVSDK-Python"),
}


def examples(project: str) -> Path:
    """The ``examples/`` folder of ``project`` ("dronekit", "mavsdk"), or skip the test saying how to
    give it."""
    var, repo, folder = PROJECTS[project]
    d = Path(os.environ.get(var) or CHECKOUTS / folder / "examples")
    if not d.is_dir():
        pytest.skip(f"{repo}'s examples/ not here: set {var} to a checkout's examples/ folder "
                    f"(or clone it into {CHECKOUTS.relative_to(Path.cwd()) if CHECKOUTS.is_relative_to(Path.cwd()) else CHECKOUTS})")
    return d


def script(project: str, relpath: str) -> Path:
    """One script of ``project``'s examples (skip if it is not there)."""
    p = examples(project) / relpath
    if not p.exists():
        pytest.skip(f"{p} not found (a checkout of {PROJECTS[project][1]} at another version?)")
    return p


def _free(port: int, kind) -> bool:
    s = socket.socket(socket.AF_INET, kind)
    if kind == socket.SOCK_STREAM:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # (as gRPC binds: TIME_WAIT is no conflict)
    try:
        s.bind(("0.0.0.0", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def need_mavsdk_example_ports() -> None:
    """MAVSDK-Python's examples listen on UDP 14540 and start mavsdk_server on gRPC 50051: skip the
    test if either is taken."""
    if not (_free(14540, socket.SOCK_DGRAM) and _free(50051, socket.SOCK_STREAM)):
        pytest.skip("UDP 14540 or TCP 50051 is in use (the example's fixed ports)")
