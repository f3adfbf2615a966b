"""The table of flight controllers: ``CTRL_TYPE`` -> name, step kernel, reset kernel, Python class.

Every controller is one module with

* ``step(S, G, est, sp, flags, dt, out)``: one control step (numba) over its state vector ``S`` and gain
  vector ``G`` (layouts in :mod:`autopilot.layout`: a common part, then its own), the estimate ``est``
  (layout ``E``), the set-point ``sp`` (``SP``) with its ``flags`` word (``SPF``) and the period ``dt``
  (s); ``out`` (``OUT``) receives the voltages, U and the desired attitude;
* ``reset(S, G, est, U0, has_u0, So, outer)``: the bumpless start (numba): the first step then outputs
  ``U0`` (if ``has_u0``; else the hover trim); ``outer`` hands over from the outgoing controller's state
  ``So`` (a switch in flight);
* ``CONTROLLER``: its Python class (gains from the parameter table, discretisation, read-only views).

Adding a controller = such a module and one row of :data:`TABLE`. :func:`step` and :func:`reset` are
the numba dispatchers the control loop calls; :func:`parse` is the one controller-name parser.
"""
# slung-sitl: kernel source
from __future__ import annotations

import warnings
from dataclasses import dataclass
from types import ModuleType

from numba import literal_unroll
from numba.core.errors import NumbaExperimentalFeatureWarning

from autopilot.control import adrc, lqr, pid
from physics.jit import kernel

# the dispatchers below call the table's kernels as first-class function values (numba marks the
# feature experimental; it is what makes "one table row" enough): the note is printed at compile time
warnings.filterwarnings("ignore", message="First-class function type feature is experimental",
                        category=NumbaExperimentalFeatureWarning)


@dataclass(frozen=True)
class ControllerType:
    """One row: ``CTRL_TYPE`` value, name (as reported), accepted spellings, the prefix of its
    parameters in the table (applied live), the module."""

    type: int
    name: str
    aliases: tuple[str, ...]
    prefix: str
    module: ModuleType

    @property
    def cls(self):
        return self.module.CONTROLLER

    @property
    def step(self):
        return self.module.step

    @property
    def reset(self):
        return self.module.reset


TABLE: tuple[ControllerType, ...] = (
    ControllerType(0, "PID", ("PID",), "PID_", pid),
    ControllerType(1, "ADRC", ("ADRC", "PDADRC", "PD-ADRC"), "ADRC_", adrc),
    ControllerType(2, "LQR", ("LQR",), "LQR_", lqr),
)
assert all(r.type == i for i, r in enumerate(TABLE)), "CTRL_TYPE values are the rows' positions"

_STEPS = tuple(r.step for r in TABLE)
_RESETS = tuple(r.reset for r in TABLE)


#: parameters every controller reads (applied live to all of them)
COMMON_PREFIXES = ("CTRL_", "ANGLE_MAX")


def parse(kind) -> int:
    """The ``CTRL_TYPE`` of ``kind``: a number, a row's name or alias (any case), or a controller
    class; ValueError naming the known ones otherwise."""
    if isinstance(kind, type):
        for r in TABLE:
            if issubclass(kind, r.cls):
                return r.type
    else:
        k = str(kind).strip().upper()
        for r in TABLE:
            if k == str(r.type) or k == r.name or k in r.aliases:
                return r.type
    known = ", ".join(f"{r.type} {r.name}" for r in TABLE)
    raise ValueError(f"unknown controller {kind!r} (known: {known})")


def names() -> tuple[str, ...]:
    """The controllers' names, lower case, in ``CTRL_TYPE`` order (for command-line choices)."""
    return tuple(r.name.lower() for r in TABLE)


def type_of(controller) -> int:
    """The ``CTRL_TYPE`` of a controller object."""
    return parse(type(controller))


def make_controller(kind, frame=None, params=None, **overrides):
    """A controller of ``kind`` (see :func:`parse`) with gains from ``params`` and ``overrides``."""
    return TABLE[parse(kind)].cls(frame, params, **overrides)


@kernel
def step(kind, S, G, est, sp, flags, dt, out):
    """The step kernel of ``TABLE[kind]``."""
    i = 0
    for f in literal_unroll(_STEPS):
        if i == kind:
            f(S, G, est, sp, flags, dt, out)
        i += 1


@kernel
def reset(kind, S, G, est, U0, has_u0, So, outer):
    """The reset kernel of ``TABLE[kind]``."""
    i = 0
    for f in literal_unroll(_RESETS):
        if i == kind:
            f(S, G, est, U0, has_u0, So, outer)
        i += 1
