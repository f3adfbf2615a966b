"""Sign sweep: every sign-bearing term of the plant's and the controllers' kernels flipped in turn, each
mutant judged by a fast battery of the suite's own behavioural tests. Not a test itself (pytest does not
collect it): a tool whose table is kept in docs/physics.md ("Sign sweep").

    python tests/physics/sign_sweep.py [--list] [--files physics/dynamics.py,...] [--only N,M-K]
                                       [--out FILE]

A "sign-bearing term" is a ``+``, ``-``, ``+=`` or ``-=`` (binary or unary) inside the body of a numba
kernel (a function decorated ``@kernel``) that is not index arithmetic: not inside ``[...]``, not an
argument of ``range``, not between a loop index or an integer literal and another. Its flip is ``+`` <->
``-`` (a unary minus is dropped). Each mutant is written to a copy of the code packages in a temporary
directory (the working tree is never touched) and the battery (:data:`BATTERY`: the fast tests of the
suite that pin behaviour of the file) runs there in pure Python (``NUMBA_DISABLE_JIT=1``: no compile
per mutant), first failure stops it. A mutant is

* **killed** when a battery test fails,
* **ERROR** when the copy does not import or run (a flip that breaks the code itself: also a kill, but
  not by a behavioural test),
* **survived** when every battery test passes: either no behaviour a test can see depends on that sign
  (an equivalent mutant: the term is zero on every path the tests take), or a test is missing.

Each battery runs in a child forked from this process after it has imported the libraries (numpy, scipy,
sympy, pytest: not the project, which the child imports from the mutated copy), under a time limit (a
flip can make a loop run forever: that mutant is **HUNG**). About 3-10 s per mutant.
"""
from __future__ import annotations

import argparse
import ast
import io
import os
import shutil
import sys
import tempfile
import time
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("physics", "mission", "autopilot", "gcs_bridge", "slung_sitl")

PHYS = ["tests/physics/test_physics_signs.py", "tests/physics/test_physics_seed_model.py"]
CTRL = ["tests/autopilot/test_control_signs.py"]
#: the battery per file: the suite's fast tests that pin the file's behaviour
BATTERY = {
    "physics/dynamics.py": PHYS, "physics/canister.py": PHYS, "physics/events.py": PHYS,
    "physics/integrator.py": PHYS, "physics/rotor.py": PHYS, "physics/drive.py": PHYS, "physics/hull.py": PHYS,
    "physics/terrain.py": PHYS, "physics/geometry.py": PHYS + CTRL,
    "autopilot/control/pid.py": CTRL, "autopilot/control/adrc.py": CTRL, "autopilot/control/eso.py": CTRL,
    "autopilot/control/lqr.py": CTRL, "autopilot/control/common.py": CTRL, "autopilot/control/sensors.py": CTRL,
}
INDEX_NAMES = {"i", "j", "k", "n", "b", "e", "o", "s0", "off", "idx", "wb", "ib", "m", "nn", "lo", "hi"}


def _kernel_spans(src: str) -> list[tuple[int, int]]:
    """(first, last) line of every function decorated ``@kernel`` / ``@kernel(...)``."""
    spans = []
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.FunctionDef):
            for d in node.decorator_list:
                f = d.func if isinstance(d, ast.Call) else d
                if isinstance(f, ast.Name) and f.id == "kernel":
                    spans.append((node.body[0].lineno, node.end_lineno))
    return spans


def _is_int(tok) -> bool:
    return tok is not None and tok.type == tokenize.NUMBER and tok.string.isdigit()


def sign_sites(rel: str) -> list[dict]:
    """The sign-bearing terms of ``rel`` (see the module doc): {file, line, col, op, text}."""
    src = (ROOT / rel).read_text()
    spans = _kernel_spans(src)
    toks = [t for t in tokenize.generate_tokens(io.StringIO(src).readline)
            if t.type not in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT)]
    lines = src.splitlines()
    out, depth, range_depth, paren = [], 0, [], 0
    for i, t in enumerate(toks):
        if t.type == tokenize.OP and t.string in "([{":
            paren += 1
            if t.string == "[":
                depth += 1
            if t.string == "(" and i > 0 and toks[i - 1].string == "range":
                range_depth.append(paren)
            continue
        if t.type == tokenize.OP and t.string in ")]}":
            if t.string == "]":
                depth -= 1
            if range_depth and range_depth[-1] == paren:
                range_depth.pop()
            paren -= 1
            continue
        if t.type != tokenize.OP or t.string not in ("+", "-", "+=", "-="):
            continue
        line = t.start[0]
        if not any(a <= line <= b for a, b in spans) or depth > 0 or range_depth:
            continue
        prev = toks[i - 1] if i > 0 else None
        nxt = toks[i + 1] if i + 1 < len(toks) else None
        unary = t.string == "-" and (prev is None or prev.type == tokenize.OP and prev.string not in (")", "]", "}")
                                     or prev.type == tokenize.NAME and prev.string in ("return", "in", "and", "or", "not",
                                                                                        "if", "else", "lambda"))
        if t.string in ("+", "-") and not unary:
            # index arithmetic: i + 1, off + LAW.X, k - 1 ...
            if (prev is not None and prev.type == tokenize.NAME and prev.string in INDEX_NAMES) or _is_int(nxt) \
                    and prev is not None and (prev.type == tokenize.NAME and prev.string in INDEX_NAMES or _is_int(prev)):
                continue
            if nxt is not None and nxt.type == tokenize.NAME and nxt.string.isupper() and len(nxt.string) <= 5 \
                    and i + 2 < len(toks) and toks[i + 2].string == ".":
                continue      # a layout offset: X.POS, SC.OM, LAW.SPEED ...
            if i >= 3 and prev.type == tokenize.NAME and toks[i - 2].string == "." and \
                    toks[i - 3].type == tokenize.NAME and toks[i - 3].string.isupper() and len(toks[i - 3].string) <= 5:
                continue      # ... and one after it: LAW.SPEED_SINES + 3 * k
        out.append({"file": rel, "line": line, "col": t.start[1], "op": t.string, "unary": unary,
                    "text": lines[line - 1].strip()})
    return out


def flipped(rel: str, site: dict) -> str:
    """The source of ``rel`` with ``site``'s sign flipped."""
    lines = (ROOT / rel).read_text().splitlines(keepends=True)
    ln, col, op = site["line"] - 1, site["col"], site["op"]
    s = lines[ln]
    assert s[col:col + len(op)] == op, (site, s)
    new = {"+": "-", "-": "+", "+=": "-=", "-=": "+="}[op]
    if site["unary"]:
        new = ""
    lines[ln] = s[:col] + new + s[col + len(op):]
    return "".join(lines)


def _battery(work: Path, tests: list[str], timeout: float) -> tuple[int, str]:
    """(exit code, pytest's output) of ``tests`` run in a forked child importing the project from ``work``
    (-1: killed at ``timeout`` s)."""
    import signal
    rfd, wfd = os.pipe()
    pid = os.fork()
    if pid == 0:                                            # the child
        os.close(rfd)
        os.dup2(wfd, 1)
        os.dup2(wfd, 2)
        signal.alarm(int(timeout))
        sys.path.insert(0, str(work))
        import pytest
        code = pytest.main(["-q", "-x", "-p", "no:cacheprovider", "--rootdir", str(work)]
                           + [str(work / t) for t in tests])
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(int(code))
    os.close(wfd)
    chunks = []
    with os.fdopen(rfd, "rb") as f:
        for chunk in iter(lambda: f.read(65536), b""):
            chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    out = b"".join(chunks).decode(errors="replace")
    if os.WIFSIGNALED(status):
        return -1, out
    return os.WEXITSTATUS(status), out


def run(args) -> int:
    files = args.files.split(",") if args.files else list(BATTERY)
    sites = [s for f in files for s in sign_sites(f)]
    for n, s in enumerate(sites):
        s["n"] = n
    if args.list:
        for s in sites:
            print(f"{s['n']:4d} {s['file']}:{s['line']} {'unary ' if s['unary'] else ''}{s['op']}  {s['text']}")
        print(f"{len(sites)} sign-bearing terms")
        return 0
    if args.only:
        keep = set()
        for part in args.only.split(","):
            a, _, b = part.partition("-")
            keep.update(range(int(a), int(b or a) + 1))
        sites = [s for s in sites if s["n"] in keep]
    base = Path(tempfile.mkdtemp(prefix="slung-signs-"))
    work = base / "repo"
    env = dict(PYTHONPATH=str(work), NUMBA_DISABLE_JIT="1", PYTHONDONTWRITEBYTECODE="1",
               NUMBA_CACHE_DIR=str(base / "cache"))
    rows = []
    try:
        for pkg in PACKAGES:
            shutil.copytree(ROOT / pkg, work / pkg, ignore=shutil.ignore_patterns("__pycache__"))
        for d in ("tests/physics", "tests/autopilot"):
            shutil.copytree(ROOT / d, work / d, ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copy(ROOT / "pyproject.toml", work / "pyproject.toml")
        os.environ.update(env)
        os.chdir(work)
        for s in sites:
            path = work / s["file"]
            original = path.read_text()
            path.write_text(flipped(s["file"], s))
            t0 = time.perf_counter()
            code, out = _battery(work, BATTERY[s["file"]], args.timeout)
            path.write_text(original)
            last = (out.strip().splitlines() or [""])[-1]
            failed = next((ln.split(" ", 1)[1].split(" - ")[0] for ln in out.splitlines()
                           if ln.startswith("FAILED ")), "")
            if code == 0:
                verdict = "SURVIVED"
            elif code == -1:
                verdict = "HUNG"
            elif " failed" in last and failed:
                verdict = f"killed by {failed.split('::')[-1]}"
            else:
                verdict = f"ERROR ({last[:60]})"
            s["verdict"], s["secs"] = verdict, time.perf_counter() - t0
            rows.append(s)
            print(f"{s['n']:4d} {s['file']}:{s['line']:<4d} {s['op']:2s} {verdict}  ({s['secs']:.0f} s)  {s['text'][:70]}",
                  flush=True)
    finally:
        shutil.rmtree(base, ignore_errors=True)
    killed = sum(1 for s in rows if s["verdict"].startswith("killed"))
    errors = sum(1 for s in rows if s["verdict"].startswith("ERROR"))
    surv = [s for s in rows if s["verdict"] == "SURVIVED"]
    summary = [f"{len(rows)} flips: {killed} killed by a battery test, {errors} broke the code, {len(surv)} survived", "",
               "| # | file:line | term | result |", "|---|---|---|---|"]
    for s in surv:
        summary.append(f"| {s['n']} | `{s['file']}:{s['line']}` | `{s['text'][:80]}` | survived |")
    text = "\n".join(summary) + "\n"
    print("\n" + text)
    if args.out:
        Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    os.environ["NUMBA_DISABLE_JIT"] = "1"        # before any import of numba (the children inherit it)
    sys.dont_write_bytecode = True
    import numpy, scipy.linalg, scipy.optimize, scipy.stats, sympy, pytest  # noqa: F401,E401 (loaded once)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--list", action="store_true", help="only list the sign-bearing terms")
    ap.add_argument("--files", default="", help="comma-separated files (default: every file of BATTERY)")
    ap.add_argument("--only", default="", help="term numbers (as --list shows them): 3,7,10-20")
    ap.add_argument("--out", default="", help="also write the summary there")
    ap.add_argument("--timeout", type=float, default=180.0, help="s per mutant before it counts as hung")
    sys.exit(run(ap.parse_args()))
