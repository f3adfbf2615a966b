"""The plant's fault inputs: what ArduPilot's SIM_* parameters (and this vehicle's own, SIM_SLNG_*) change
in the plant, as methods of :class:`physics.plant.Plant` (this class is its mixin): the wind and the
current (live: the kernels' environment vector rewritten in place), a motor weakened or dead, the battery
re-initialised to a voltage or given another capacity, the canister's inlet clogged, a snag holding the
canister. (The cable parting is :meth:`physics.plant.Plant.release_load`, the gripper's mechanism.)

Each writes the kernels' own vectors (``layout.P``, ``layout.ENV``), so that a caller stepping the plant in
its own kernel (the control loop) sees it at its next step; every default leaves the plant as it was, bit
for bit (docs/physics.md, "Faults").
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from physics import drive
from physics import layout as Lx
from physics.environment import FluidLaw


class FaultInputs:
    """The fault inputs of a :class:`physics.plant.Plant` (which provides ``_p``, ``_env``, ``environment``,
    ``params``)."""

    def set_fluid(self, which: str, law: FluidLaw) -> None:
        """Replace the ``"wind"`` or the ``"current"`` law from now on (:class:`FluidLaw`; its sines keep
        their phase against absolute time)."""
        off = {"wind": Lx.ENV.WIND, "current": Lx.ENV.CUR}[which]
        self._env[off:off + Lx.LAW.SIZE] = law.pack()
        self.environment = replace(self.environment, **{which: law})
        self._env_src = self.environment

    @property
    def motor_multipliers(self) -> tuple[float, float, float, float]:
        """The fraction of its commanded voltage each motor (1 front, 2 right, 3 rear, 4 left) gets:
        1 healthy, 0 dead (SIM_ENGINE_FAIL / SIM_ENGINE_MUL)."""
        return tuple(float(v) for v in self._p[Lx.P.MOT_MUL:Lx.P.MOT_MUL + 4])

    @motor_multipliers.setter
    def motor_multipliers(self, muls) -> None:
        m = [float(v) for v in muls]
        if len(m) != 4 or not all(0.0 <= v <= 1.0 for v in m):
            raise ValueError(f"motor multipliers {muls!r}: four values in [0, 1]")
        self._p[Lx.P.MOT_MUL:Lx.P.MOT_MUL + 4] = m

    def set_inlet_clog(self, clog: float) -> None:
        """The inlet passes ``1 - clog`` of the orifice law's flow (0 clear, 1 shut: SIM_SLNG_CLOG)."""
        if not 0.0 <= clog <= 1.0:
            raise ValueError(f"inlet clog {clog!r}: a fraction in [0, 1]")
        self._p[Lx.P.FILL_MUL] = 1.0 - float(clog)

    def set_battery(self, charge_drawn: float, voltage: float | None = None, capacity_mah: float | None = None) -> None:
        """The simulated battery as ArduPilot's SIM_BATT_VOLTAGE / SIM_BATT_CAP_AH set it: a new
        ``capacity_mah`` (0: unlimited, the voltage then stays), and the state of charge re-initialised
        to the one whose open-circuit voltage is ``voltage`` (V, at most full), at the present
        ``charge_drawn`` (C, the state's): the charge drawn goes on counting, the voltage starts from there."""
        p = self._p
        if capacity_mah is not None:
            p[Lx.P.CAP_C] = math.inf if capacity_mah <= 0.0 else float(capacity_mah) * 3.6
        if voltage is not None:
            per_cell = float(voltage) / self.params.battery_cells
            soc = float(np.interp(per_cell, drive._OCV, drive._SOC))      # the OCV curve rises
            p[Lx.P.SOC_OFS] = (1.0 - float(charge_drawn) / float(p[Lx.P.CAP_C])) - soc

    def snag(self, breaking_force: float) -> None:
        """Arm a snag (SIM_SLNG_SNAG): the next time the canister touches the ground or the bottom or is in
        the water it is held there (:func:`physics.canister.snag_force`, ``contact.snag_stiffness``) until
        the pull on it exceeds ``breaking_force`` (N), then it is free for good (the event registers
        count both). 0 frees it now."""
        p = self._p
        if breaking_force <= 0.0:
            p[Lx.P.SNAG_F] = 0.0
            p[Lx.P.SNAG_ON] = 0.0
        else:
            p[Lx.P.SNAG_F] = float(breaking_force)

    @property
    def snagged(self) -> bool:
        """The canister is held by a snag now."""
        return bool(self._p[Lx.P.SNAG_ON] > 0.5)
