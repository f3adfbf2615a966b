"""The project's numba decorator, with a compile cache that goes stale when anything a kernel was
compiled from changes.

numba's ``cache=True`` re-checks only the source file of the decorated function; a kernel that reads
layout constants or calls kernels of other files would load a stale machine-code cache after those files
change. :func:`kernel` therefore caches each module's kernels in a directory named by a hash of the
module's source *and* of every kernel source it imports, directly or not (a "kernel source" is a module
that carries :data:`MARKER` on a line of its own: the modules that define numba functions or layouts).
numba's documented ``NUMBA_CACHE_DIR`` is honoured as the parent; the default is
``~/.cache/slung-sitl/numba`` (``$XDG_CACHE_HOME`` if set). Old hash directories of a module are pruned.

    from physics.jit import kernel

    @kernel
    def f(x): ...

    @kernel(inline="always")
    def g(x): ...
"""
# slung-sitl: kernel source
from __future__ import annotations

import ast
import contextlib
import hashlib
import importlib.util
import json
import os
import shutil
import tempfile
from functools import lru_cache
from pathlib import Path

import numba

MARKER = "# slung-sitl: kernel source"
_KEEP = 3   # hash directories kept per module (the newest)


def cache_root() -> Path:
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env) / "slung-sitl"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "slung-sitl" / "numba"


def _is_kernel_source(path: str) -> bool:
    try:
        with open(path, encoding="utf-8") as f:
            return any(line.rstrip("\n") == MARKER for line in f)
    except OSError:
        return False


@lru_cache(maxsize=None)
def _imported_modules(path: str) -> tuple[str, ...]:
    """Absolute names of the modules ``path`` imports (``from a.b import c`` gives a.b and a.b.c).

    Parsing every kernel source at every start cost ~0.3-0.5 s of each process's start-up, so the
    answer is kept per source text (its SHA-256) in ``imports.json`` under :func:`cache_root`: a file
    is parsed again only when its text changed."""
    with open(path, "rb") as f:
        src = f.read()
    key = hashlib.sha256(src).hexdigest()
    memo = _imports_memo()
    hit = memo.get(key)
    if isinstance(hit, list) and all(isinstance(m, str) for m in hit):
        return tuple(hit)
    tree = ast.parse(src.decode("utf-8"), path)
    out: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(node.module)
            out += [f"{node.module}.{a.name}" for a in node.names]
    memo[key] = out
    _save_imports_memo(memo)
    return tuple(out)


_IMPORTS_FILE = "imports.json"
_IMPORTS_KEEP = 512    # entries kept (the newest): old versions of the sources age out


@lru_cache(maxsize=None)
def _imports_memo() -> dict:
    """The persistent memo of :func:`_imported_modules` (empty when missing or unreadable)."""
    try:
        with open(cache_root() / _IMPORTS_FILE, encoding="utf-8") as f:
            memo = json.load(f)
        return memo if isinstance(memo, dict) else {}
    except (OSError, ValueError):
        return {}


def _save_imports_memo(memo: dict) -> None:
    """Write the memo atomically (a temporary file renamed over it); an unwritable cache is skipped."""
    while len(memo) > _IMPORTS_KEEP:
        memo.pop(next(iter(memo)))
    root = cache_root()
    try:
        root.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=root, prefix=".imports-", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(memo, f)
            os.replace(tmp, root / _IMPORTS_FILE)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    except OSError:
        pass


def _origin(module: str) -> str | None:
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError, AttributeError):
        return None
    return spec.origin if spec is not None and spec.origin and spec.origin.endswith(".py") else None


@lru_cache(maxsize=None)
def dependencies(path: str) -> tuple[str, ...]:
    """The kernel sources ``path`` depends on (itself included), sorted: a module's own file and, through
    imports, every file carrying :data:`MARKER`."""
    path = os.path.abspath(path)
    seen = {path}
    todo = [path]
    while todo:
        for mod in _imported_modules(todo.pop()):
            dep = _origin(mod)
            if dep is not None:
                dep = os.path.abspath(dep)
                if dep not in seen and _is_kernel_source(dep):
                    seen.add(dep)
                    todo.append(dep)
    return tuple(sorted(seen))


def stamp(path: str) -> str:
    """Hash of the sources of :func:`dependencies` of ``path``."""
    h = hashlib.sha256()
    for dep in dependencies(path):
        h.update(dep.encode())
        with open(dep, "rb") as f:
            h.update(f.read())
    return h.hexdigest()[:16]


@lru_cache(maxsize=None)
def _cache_dir(path: str) -> str:
    path = os.path.abspath(path)
    mod_dir = cache_root() / hashlib.sha256(path.encode()).hexdigest()[:12]
    d = mod_dir / stamp(path)
    try:
        d.mkdir(parents=True, exist_ok=True)
        old = sorted((p for p in mod_dir.iterdir() if p != d), key=lambda p: p.stat().st_mtime)
        for p in old[:max(0, len(old) - (_KEEP - 1))]:
            shutil.rmtree(p, ignore_errors=True)
    except OSError:   # an unwritable cache: numba falls back to its own locators
        pass
    return str(d)


def kernel(fn=None, **options):
    """``numba.njit(cache=True, **options)`` with the dependency-stamped cache directory."""
    def wrap(f):
        old = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = _cache_dir(f.__code__.co_filename)
        try:
            return numba.njit(cache=True, **options)(f)
        finally:
            numba.config.CACHE_DIR = old
    return wrap(fn) if fn is not None else wrap
