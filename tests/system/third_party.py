"""Where the third-party example scripts the conformance tests run are found.

Their code is not in this repository (a project's examples stay in its own repository): point the
tests at a checkout's ``examples/`` folder with an environment variable, or put the checkout under
``tests/third_party/checkouts/`` (git-ignored). A test whose scripts are absent is skipped, naming the
variable and the repository (docs/testing.md, "Third-party scripts")."""
from __future__ import annotations

import os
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
