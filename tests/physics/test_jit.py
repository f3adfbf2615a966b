"""The numba cache of a kernel goes stale when any kernel source it was compiled from changes."""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

from physics import jit

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("physics", "mission", "autopilot", "gcs_bridge", "slung_sitl")


def _write_pkg(tmp_path, dep_body: str):
    pkg = tmp_path / "jitprobe"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "consts.py").write_text(f"{jit.MARKER}\n{dep_body}\n")
    (pkg / "plain.py").write_text("Y = 1\n")                       # imported but not a kernel source
    (pkg / "kern.py").write_text(f"{jit.MARKER}\nfrom jitprobe.consts import K\nfrom jitprobe import plain\n")
    return pkg


def test_stamp_follows_marked_dependencies(tmp_path):
    pkg = _write_pkg(tmp_path, "K = 1")
    sys.path.insert(0, str(tmp_path))
    try:
        kern = str(pkg / "kern.py")
        deps = jit.dependencies(kern)
        assert str(pkg / "consts.py") in deps and str(pkg / "plain.py") not in deps
        before = jit.stamp(kern)
        (pkg / "plain.py").write_text("Y = 2\n")
        assert jit.stamp(kern) == before          # an unmarked import does not invalidate
        (pkg / "consts.py").write_text(f"{jit.MARKER}\nK = 2\n")
        assert jit.stamp(kern) != before          # a changed layout/kernel dependency does
    finally:
        sys.path.remove(str(tmp_path))


def test_every_module_with_kernels_or_layouts_is_marked():
    """A module that defines numba kernels or layouts must carry the marker, or the kernels compiled
    from it would not see it change."""
    unmarked = []
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            text = f.read_text(encoding="utf-8")
            uses = ("from physics.jit import" in text or "import numba" in text or "from numba" in text
                    or "= layout(" in text)
            if uses and not jit._is_kernel_source(str(f)):
                unmarked.append(str(f.relative_to(ROOT)))
    assert not unmarked, f"add '{jit.MARKER}' to {unmarked}"


def _fresh_process_caches():
    """What a new process starts with: nothing remembered in memory (the files under cache_root stay)."""
    for f in (jit.dependencies, jit._imported_modules, jit._imports_memo):
        f.cache_clear()
    for name in [m for m in sys.modules if m == "jitprobe" or m.startswith("jitprobe.")]:
        del sys.modules[name]          # (another test's probe package of the same name)
    importlib.invalidate_caches()


def test_the_remembered_imports_follow_the_sources_text(tmp_path, monkeypatch):
    """A process start reads each kernel source's imports from imports.json instead of parsing it; a
    source whose text changed is parsed again (a new marked import is seen at the next start), and a
    broken imports.json is only a slower start."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "src").mkdir()
    pkg = _write_pkg(tmp_path / "src", "K = 1")
    sys.path.insert(0, str(tmp_path / "src"))
    try:
        kern = str(pkg / "kern.py")
        _fresh_process_caches()
        assert str(pkg / "consts.py") in jit.dependencies(kern)
        memo = jit.cache_root() / "imports.json"
        assert memo.exists()
        (pkg / "more.py").write_text(f"{jit.MARKER}\nM = 1\n")
        (pkg / "kern.py").write_text(f"{jit.MARKER}\nfrom jitprobe.consts import K\nimport jitprobe.more\n")
        _fresh_process_caches()
        assert str(pkg / "more.py") in jit.dependencies(kern)       # the changed text was parsed again
        memo.write_text("{not json")
        _fresh_process_caches()
        assert str(pkg / "more.py") in jit.dependencies(kern)       # parsed; the memo written anew
        assert "jitprobe.more" in memo.read_text()
    finally:
        sys.path.remove(str(tmp_path / "src"))
        _fresh_process_caches()
