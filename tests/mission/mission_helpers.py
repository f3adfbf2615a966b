"""Mission building blocks for the tests (items with the default site's frame)."""
from __future__ import annotations

from mission.items import Cmd, Frame, MissionItem
from physics.site import DEFAULT_SITE

FRAME = DEFAULT_SITE.frame
HOME_LAT, HOME_LON, HOME_ALT = DEFAULT_SITE.home[:3]


def ll(east: float, north: float) -> tuple[float, float]:
    lat, lon, _ = FRAME.to_geodetic(east, north, 0.0)
    return lat, lon


def home_item() -> MissionItem:
    return MissionItem(0, Cmd.NAV_WAYPOINT, Frame.GLOBAL, x=HOME_LAT, y=HOME_LON, z=HOME_ALT)


def mk(*specs) -> list[MissionItem]:
    """specs: (Cmd, dict of fields); east/north keys are converted to x/y."""
    items = [home_item()]
    for cmd, kw in specs:
        kw = dict(kw)
        if "east" in kw:
            kw["x"], kw["y"] = ll(kw.pop("east"), kw.pop("north", 0.0))
        frame = kw.pop("frame", Frame.GLOBAL_RELATIVE_ALT if cmd not in (Cmd.DO_JUMP, Cmd.DO_CHANGE_SPEED,
                                                                          Cmd.CONDITION_DELAY) else Frame.MISSION)
        items.append(MissionItem(len(items), int(cmd), frame, **kw))
    return items


def sampling_mission(volume=250.0, depth=0.0, tmax=0.0, radius=0.0, east=-45.0, transit=8.0):
    """Take-off, a waypoint, the sample point's waypoint and the SAMPLE there (item 4), RTL."""
    return mk((Cmd.NAV_TAKEOFF, dict(z=transit)),
              (Cmd.NAV_WAYPOINT, dict(east=-10.0, z=transit)),
              (Cmd.NAV_WAYPOINT, dict(east=east, z=transit)),
              (Cmd.SAMPLE, dict(frame=Frame.MISSION, param1=volume, param2=depth, param3=tmax, param4=radius)),
              (Cmd.NAV_RETURN_TO_LAUNCH, dict()),
              )
