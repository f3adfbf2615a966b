"""The built-in sampling mission: one sample 45 m west of the default home, over the Round Pond."""
from __future__ import annotations

from mission.plan import parse_plan
from physics.schema import parse_yaml

BUILTIN_YAML = """\
# slung-sitl sampling mission (slung-sitl plan --example)
name: Round Pond, one sample
home: current            # the vehicle's home: the default site's, on the pond's east shore
transit_alt_m: 8         # m above home: take-off, transit and the climb-out after each dip
speed_mps: 3             # horizontal speed between points
battery_v: 11.5          # expected battery voltage at the dip: volumes are checked against the lift there
samples:
  - name: west of home
    east_m: -45          # offsets from home (m); or lat:/lon: in degrees
    north_m: 0
    volume_ml: 250       # target fill
    depth_m: 0.05        # immersion depth of the canister's centre
    max_time_s: 120      # give up filling after this long
    radius_m: 1.0        # hold radius around the point
return: rtl              # rtl = RETURN_TO_LAUNCH (climb to RTL_ALT, home, land); land = fly home and LAND
"""


def builtin_mission_yaml() -> str:
    return BUILTIN_YAML


def builtin_plan(max_fill_ml=None, site=None):
    """The parsed built-in plan (lift margin checked when a lift function is available)."""

    return parse_plan(parse_yaml(BUILTIN_YAML, "<builtin>"), site=site, max_fill_ml=max_fill_ml)


def builtin_mission_items(site=None) -> list:
    """Mission items of the built-in plan (item 0 = home). The lift check is left to the vehicle."""

    plan = parse_plan(parse_yaml(BUILTIN_YAML, "<builtin>"), site=site, check_lift=False)
    if not plan.ok:  # pragma: no cover - the built-in plan is tested
        raise ValueError("built-in mission invalid: " + "; ".join(plan.errors))
    return plan.items
