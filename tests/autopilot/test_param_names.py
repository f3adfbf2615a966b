"""Every parameter name the code reads is a row of the one parameter table.

A misspelt name in code is otherwise found only when that line runs (a ``KeyError`` from the store,
a ``ParamError`` from a GCS's PARAM_SET, or a listener that silently never fires). This test reads
the source of the packages with :mod:`ast` and collects the upper-case names
(``^[A-Z][A-Z0-9_]{1,15}$``) that stand where a parameter name stands:

* the key of a subscript of a store (``params["X"]``, ``p["X"]``, ``prm["X"]``, a controller's
  gain dict ``g["X"]`` / ``self.g["X"]``, ``self.vehicle.params["X"]`` ...), a store being an
  expression whose last identifier is one of :data:`STORES`;
* the first argument of a store's ``get`` / ``set`` / ``si`` / ``definition`` / ``index`` /
  ``check``, of a bound ``si`` alias, or of a name reader (:data:`READERS`);
* the left of ``in`` on a store (``"X" in params``);
* for a function of these packages that takes a ``name`` with a store or a ``value``
  (``action(params, name)``, ``_param_changed(self, name, value)``): what a call passes as
  ``name``, and the constants ``name`` is compared with inside it;
* the keys of a dict literal passed as a store (``from_params({"SENS_LATENCY": 5})``);
* the constants a row's ``.name`` is compared with (``d.name == "X" for d in MISSION_PARAMS``);
* a literal collection (tuple, list, set, a dict's keys; nested ones included) of such names
  of which at least one is a row: tuned gains, reboot-flagged rows, failsafe action rows.

A conditional expression counts as both its branches; a name ending in ``_`` is a prefix, not a name.
"""
from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

from autopilot.params import all_params

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("physics", "autopilot", "mission", "gcs_bridge", "slung_sitl")
NAME = re.compile(r"^[A-Z][A-Z0-9_]{1,15}$")

#: the last identifier of an expression that holds a parameter store (or a dict keyed like one)
STORES = {"params", "p", "prm", "g", "store"}
#: methods of a store whose first argument is a parameter name
STORE_METHODS = {"get", "set", "si", "definition", "index", "check"}
#: callables (functions, methods, bound aliases) whose first argument is a parameter name
READERS = {"si", "_si", "_raw", "_param_def", "get_param", "set_param"}
#: a function with a ``name`` argument and one of these takes a parameter name
NAME_COMPANIONS = STORES | {"src", "value"}
#: arguments that take a store (a dict literal passed there is keyed by parameter names)
STORE_ARGS = STORES | {"overrides"}
#: what a loop over the table's rows iterates (``d.name`` is then a parameter name)
ROW_LISTS = re.compile(r"^([A-Z_]*PARAMS|defs|all_params)$")
_COLLECTIONS = (ast.Tuple, ast.List, ast.Set, ast.Dict)


def _last(node: ast.expr) -> str | None:
    """``params`` of ``params``, ``self.vehicle.params``, ``self.ctrls[0].g`` and ``all_params()``."""
    while isinstance(node, (ast.Subscript, ast.Call)):
        node = node.value if isinstance(node, ast.Subscript) else node.func
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    return None


def _names(node) -> list[ast.Constant]:
    """The upper-case string constants ``node`` stands for (both branches of ``a if c else b``)."""
    if isinstance(node, ast.IfExp):
        return _names(node.body) + _names(node.orelse)
    if isinstance(node, ast.Constant) and isinstance(node.value, str) and NAME.match(node.value) \
            and not node.value.endswith("_"):
        return [node]
    return []


def _members(node) -> list[ast.Constant]:
    """The names in a (nested) collection literal: its elements, or a dict's keys."""
    elts = [k for k in node.keys if k is not None] if isinstance(node, ast.Dict) else node.elts
    return [c for e in elts for c in (_members(e) if isinstance(e, _COLLECTIONS) else _names(e))]


def _args(fn) -> list[str]:
    names = [a.arg for a in fn.args.posonlyargs + fn.args.args]
    return names[1:] if names[:1] in (["self"], ["cls"]) else names


def _signatures(trees) -> tuple[dict[str, set[int]], dict[str, set[int]]]:
    """Of the functions defined in ``trees``: name -> positions (in a call) of a ``name`` argument that
    is a parameter name, and name -> positions of an argument that takes a store."""
    takes_name: dict[str, set[int]] = {}
    takes_store: dict[str, set[int]] = {}
    for tree in trees:
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                args = _args(fn)
                if "name" in args and NAME_COMPANIONS & set(args):
                    takes_name.setdefault(fn.name, set()).add(args.index("name"))
                takes_store.setdefault(fn.name, set()).update(i for i, a in enumerate(args) if a in STORE_ARGS)
    return takes_name, takes_store


def _reads(tree: ast.AST, takes_name, takes_store) -> tuple[list[ast.Constant], list[list[ast.Constant]]]:
    """The names ``tree`` reads as parameters, and apart its literal collections of names."""
    used: list[ast.Constant] = []
    collections: list[list[ast.Constant]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript) and _last(node.value) in STORES:
            used += _names(node.slice)
        elif isinstance(node, ast.Call):
            f, last = node.func, _last(node.func)
            if node.args and (last in READERS or (isinstance(f, ast.Attribute) and f.attr in STORE_METHODS
                                                  and _last(f.value) in STORES)):
                used += _names(node.args[0])
            used += [c for i, a in enumerate(node.args) if i in takes_name.get(last, ()) for c in _names(a)]
            stores = [a for i, a in enumerate(node.args) if i in takes_store.get(last, ())]
            stores += [k.value for k in node.keywords if k.arg in STORE_ARGS]
            used += [c for a in stores if isinstance(a, ast.Dict) for c in _members(a)]
        elif isinstance(node, ast.Compare) and isinstance(node.ops[0], (ast.In, ast.NotIn)) \
                and _last(node.comparators[0]) in STORES:
            used += _names(node.left)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name in takes_name \
                and "name" in _args(node):
            used += _compared(node, lambda left: isinstance(left, ast.Name) and left.id == "name")
        elif isinstance(node, (ast.For, ast.comprehension)) and isinstance(node.target, ast.Name) \
                and ROW_LISTS.match(_last(node.iter) or ""):
            row = node.target.id
            scope = node if isinstance(node, ast.For) else _parent_of(tree, node)
            used += _compared(scope, lambda left: isinstance(left, ast.Attribute) and left.attr == "name"
                              and isinstance(left.value, ast.Name) and left.value.id == row)
        if isinstance(node, _COLLECTIONS):
            names = _members(node)
            if len(names) >= 2:
                collections.append(names)
    return used, collections


def _compared(scope, is_name) -> list[ast.Constant]:
    """The constants compared (``==``, ``!=``, ``in`` a literal) in ``scope`` with what ``is_name`` picks."""
    out = []
    for c in ast.walk(scope):
        if isinstance(c, ast.Compare) and is_name(c.left):
            for op, right in zip(c.ops, c.comparators):
                if isinstance(op, (ast.Eq, ast.NotEq)):
                    out += _names(right)
                elif isinstance(op, (ast.In, ast.NotIn)) and isinstance(right, _COLLECTIONS):
                    out += _members(right)
    return out


def _parent_of(tree, child):
    """The comprehension expression (ListComp, GeneratorExp ...) holding the ``comprehension`` child."""
    for node in ast.walk(tree):
        if child in getattr(node, "generators", ()):
            return node
    raise LookupError(child)


def read_names(files) -> list[tuple[str, int, str]]:
    """(file, line, NAME) of every parameter name read in ``files`` (a literal collection's names
    included when one of them is a row of the table)."""
    rows = {d.name for d in all_params()}
    parsed = [(f, ast.parse(f.read_text(encoding="utf-8"), filename=str(f))) for f in files]
    takes_name, takes_store = _signatures(tree for _, tree in parsed)
    found = set()
    for f, tree in parsed:
        used, collections = _reads(tree, takes_name, takes_store)
        used += [c for names in collections if any(c.value in rows for c in names) for c in names]
        rel = f.relative_to(ROOT) if f.is_relative_to(ROOT) else f
        found |= {(str(rel), c.lineno, c.value) for c in used}
    return sorted(found)


def missing(reads) -> list[str]:
    """``file:line: NAME`` for each of ``reads`` (from :func:`read_names`) that is not a row of the table."""
    rows = {d.name for d in all_params()}
    return [f"{f}:{line}: {n}" for f, line, n in reads if n not in rows]


@functools.cache
def _tree_reads() -> tuple[tuple[str, int, str], ...]:
    return tuple(read_names(sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))))


def test_every_parameter_name_in_code_is_a_row_of_the_table():
    names = missing(_tree_reads())
    assert not names, "parameter names read in code but not rows of autopilot.params.all_params():\n" \
        + "\n".join(names)


def test_the_scan_sees_the_reads_it_is_meant_to():
    """An empty result above means something only if the scan sees the code's reads: one of each kind."""
    found = {(f, n) for f, _, n in _tree_reads()}
    for where in [("autopilot/failsafe.py", "BATT_LOW_VOLT"),          # si = p.si; si("...")
                  ("autopilot/failsafe.py", "BATT_FS_CRT_ACT"),        # action(p, "..." if ... else "...")
                  ("autopilot/failsafe.py", "SAMPLE_FS_GCS"),          # action(params, "...") and ACTIONS' keys
                  ("autopilot/flight.py", "RTL_LOIT_TIME"),            # self.params.si("...")
                  ("autopilot/control/switching.py", "CTRL_TYPE"),     # name == "..." in a listener
                  ("autopilot/control/base.py", "PID_IMAX_XY"),        # a tuple of names looked up in a loop
                  ("autopilot/control/lqr.py", "LQR_Q_IYAW"),          # g["..."]
                  ("autopilot/params.py", "SENS_LATENCY"),             # READ_AT_START
                  ("mission/plan.py", "SAMPLE_DEPTH"),                 # d.name == "..." over MISSION_PARAMS
                  ("mission/sample.py", "SAMPLE_SNAG_ACT"),            # self._raw("...")
                  ("gcs_bridge/runner.py", "SIM_SPEEDUP"),             # "..." in params
                  ("slung_sitl/experiments/tuning.py", "SENS_LATENCY")]:   # from_params({"...": ...})
        assert where in found, where


def test_a_misspelt_name_in_each_reading_position_is_reported(tmp_path):
    src = tmp_path / "misspelt.py"
    src.write_text('''\
def f(params, p, si, self, value):
    a = params["RTL_ALTT"]                               # 2 subscript of a store
    b = self.vehicle.params.si("WPNAV_SPED")             # 3 a store's method
    c = si("BATT_LOW_VOLTS")                             # 4 a bound alias
    d = "FS_GCS_TIMEOT" in params                        # 5 membership
    e = action(params, "FENCE_ACTON" if a else "RTL_ALT")  # 6 a function taking a name
    g = {"FENCE_ACTION": 1, "FENCE_ENABEL": 2}           # 7 a collection with a row
    h = ("CTRL_", "ANGLE_MAX")                           # 8 a prefix is not a name
    i = environ.get("HOME_DIR")                          # 9 not a store: ignored
    j = p.set_mode("GUIDED")                             # 10 not a store's method: ignored
    k = from_params({"SENS_LATENCYY": 5})                # 11 a dict passed as a store
    m = [d for d in MISSION_PARAMS if d.name == "SAMPLE_DEPHT"]   # 12 a row's name

def action(params, name):
    return name == "SAMPLE_FS_GCZ"                       # 15 compared with the name argument

def from_params(params=None):
    return params

def send_stream(self, name, peer):
    return name == "SYS_STATUS"                          # 21 a message name, not a parameter
''')
    got = [m.split(":", 1)[1] for m in missing(read_names([src]))]
    assert got == ["2: RTL_ALTT", "3: WPNAV_SPED", "4: BATT_LOW_VOLTS", "5: FS_GCS_TIMEOT", "6: FENCE_ACTON",
                   "7: FENCE_ENABEL", "11: SENS_LATENCYY", "12: SAMPLE_DEPHT", "15: SAMPLE_FS_GCZ"]
