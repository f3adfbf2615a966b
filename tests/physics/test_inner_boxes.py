"""The open-water shortcut (physics.environment._inner_boxes, layout.WB.IBOX): every inner box lies inside
its waterline and farther than the bank's reach from it, so the kernels' flat-bottom shortcut there gives
what resolving the shore would; the default mission's sample point is inside one (docs/physics.md, Shores)."""
from __future__ import annotations

import numpy as np
import pytest

from autopilot import config as cfgmod
from autopilot.sitl import build_vehicle
from mission.builtin import builtin_mission_items
from mission.items import Cmd
from physics import Plant, PlantParams
from physics import layout as Lx
from physics.environment import Environment, WaterBody, _inner_boxes, _pack_water
from physics.geometry import distance_to_polygon_edge, point_in_polygon
from physics.terrain import BANK_MARGIN, inner_box

L_SHAPE = ((0.0, 0.0), (60.0, 0.0), (60.0, 20.0), (20.0, 20.0), (20.0, 50.0), (0.0, 50.0))   # concave


def _boxes(poly, margin):
    return [b for b in _inner_boxes(poly, margin) if b[0] <= b[1] and b[2] <= b[3]]


@pytest.mark.parametrize("which", ["default pond", "L-shaped pool"])
def test_every_inner_box_is_inside_and_clear_of_the_banks(which):
    if which == "default pond":
        poly = cfgmod.load().environment.water[0].polygon
    else:
        poly = L_SHAPE
    margin = 3.0
    boxes = _boxes(poly, margin)
    assert len(boxes) >= 3
    rng = np.random.default_rng(4)
    for x0, x1, y0, y1 in boxes:
        for x, y in zip(rng.uniform(x0, x1, 300), rng.uniform(y0, y1, 300)):
            assert point_in_polygon(x, y, poly)
            assert distance_to_polygon_edge(x, y, poly) >= margin - 1e-9, (x, y)
        for x, y in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
            assert distance_to_polygon_edge(x, y, poly) >= margin - 1e-9


def test_the_shortcut_gives_what_resolving_the_shore_gives():
    """Inside a box, the plant's terrain query returns the flat bottom and the water surface that the
    shore's profile gives a point farther than the bank's reach from the waterline."""
    water = (WaterBody("L", L_SHAPE, surface_z=0.0, bottom_z=-1.5, bank_deg=30.0),)
    poly, start, surf, tab = _pack_water(water)
    plant = Plant(PlantParams.from_seed(), Environment.preset("calm", water))
    rng = np.random.default_rng(5)
    hits = 0
    for x, y in zip(rng.uniform(0, 60, 3000), rng.uniform(0, 50, 3000)):
        if inner_box(tab, 0, x, y) < 0:
            continue
        hits += 1
        assert point_in_polygon(x, y, L_SHAPE)
        reach = 1.5 / np.tan(np.radians(30.0)) + BANK_MARGIN
        assert distance_to_polygon_edge(x, y, L_SHAPE) >= reach - 1e-9
        assert plant.surface_below(x, y, 5.0) == 0.0          # the water surface, not the ground
    assert hits > 300


def test_the_default_sample_point_is_over_open_water():
    """The built-in mission's sample point (45 m off the east shore) is inside an inner box: over the pond
    the plant does no polygon work (it had cost 1.7x a step over land)."""
    cfg = cfgmod.load()
    v = build_vehicle(config=cfg)
    items = builtin_mission_items()
    anchor = next(items[i.seq - 1] for i in items if i.command == Cmd.SAMPLE)
    x, y, _ = v.origin.to_enu(anchor.x, anchor.y, 0.0)
    tab = v.loop.plant.water_table.tab
    assert any(inner_box(tab, b, x, y) >= 0 for b in range(tab.shape[0])), (x, y)
    assert Lx.N_INNER >= 2
