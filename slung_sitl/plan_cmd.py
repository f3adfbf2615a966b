"""``slung-sitl plan FILE [-o OUT ...]``: validate a sampling mission and write .waypoints / .plan.

FILE is a sampling-mission YAML (docs/missions.md), a QGC WPL 110 file or a QGC .plan. Problems are
printed one a line naming the field (exit 1); an unreadable file is one clear line (exit 2), never a
traceback. ``--example`` prints the built-in mission's YAML. The fence and rally points (a .plan's
``geoFence`` / ``rallyPoints``, the YAML's ``fence`` / ``rally``) are checked as the vehicle checks an
upload and go into a .plan output; ``--fence-pond [MARGIN]`` adds the site's water outline grown by
MARGIN m of shore as an inclusion fence; ``--fence FILE`` / ``--rally FILE`` add a MAVProxy fence or
rally file's (:mod:`mission.fence_files`); ``--fence-out`` / ``--rally-out`` write them as the QGC WPL
110 files MAVProxy's ``fence load`` / ``rally load`` read.
"""
from __future__ import annotations

import sys

from dataclasses import replace

from autopilot.params import ParamStore
from mission.builtin import builtin_mission_yaml
from mission.fence_files import merged, read_fence_file, read_rally_file
from mission.formats import read_mission_file, sniff, write_items_file, write_mission_file
from mission.geofence import (GeoFence, RallyPoint, breach_at, fence_problems, local_zones, numbered,
                              rally_limit_problems)
from mission.items import LOAD_HANG_M, LOCATION_COMMANDS, Cmd, command_name, sample_anchor
from mission.plan import POND_MARGIN_M, check_items_over_water, parse_plan, pond_zone
from physics.geo import LocalFrame
from physics.site import DEFAULT_SITE
from physics.schema import ConfigError, parse_yaml, read_text_file, read_yaml_file
from physics.site import Site


def configure(p) -> None:
    p.add_argument("file", nargs="?", help="mission: .yaml (sampling format), .waypoints (QGC WPL 110) or .plan")
    p.add_argument("-o", "--output", action="append", default=[], metavar="OUT",
                   help="write the mission: OUT.plan = QGC plan JSON, otherwise QGC WPL 110 (repeatable)")
    p.add_argument("--example", action="store_true", help="print the built-in mission's YAML and exit")
    p.add_argument("--site", metavar="SITE.yaml",
                   help="site file (name, home: [lat, lon, alt], water: [...]) instead of the built-in Round Pond")
    p.add_argument("--battery-v", type=float, default=None,
                   help="check the lift margin at this battery voltage (default: the plan's battery_v, 11.5 V)")
    p.add_argument("--fence-pond", nargs="?", type=float, const=POND_MARGIN_M, default=None, metavar="MARGIN",
                   help=f"make the site's water outline grown by MARGIN m of shore (default {POND_MARGIN_M:g}) an "
                        f"inclusion fence (with the plan's own fence)")
    p.add_argument("--fence", metavar="FILE", dest="fence_in",
                   help="add the fence of a MAVProxy fence file (fence save, QGC WPL 110, or its old lat/lon list)")
    p.add_argument("--rally", metavar="FILE", dest="rally_in",
                   help="add the rally points of a MAVProxy rally file (rally save, QGC WPL 110, or RALLY lines)")
    p.add_argument("--fence-out", metavar="FILE", help="write the fence as QGC WPL 110 (MAVProxy: fence load FILE)")
    p.add_argument("--rally-out", metavar="FILE",
                   help="write the rally points as QGC WPL 110 (MAVProxy: rally load FILE)")
    p.add_argument("-q", "--quiet", action="store_true", help="print only problems")


def load_site(path):
    """A :class:`physics.site.Site` from a YAML file (the format of a config's ``site:`` section)."""

    return Site.from_dict(read_yaml_file(path), str(path), key="site file")


def describe(items) -> list[str]:
    out = []
    items = list(items)
    for it in items:
        if it.seq == 0:
            out.append(f"  0 HOME            {it.x:.7f} {it.y:.7f} {it.z:g} m AMSL")
            continue
        s = f"  {it.seq} {command_name(it.command):15s}"
        if it.command == Cmd.SAMPLE:
            at = sample_anchor(items, it.seq)
            s += (f" at item {at.seq if at is not None else '?'}'s point: {it.param1:g} mL at {it.param2:g} m, "
                  f"<= {it.param3:g} s, radius {it.param4:g} m")
        elif it.command == Cmd.DO_CHANGE_SPEED:
            s += f" {it.param2:g} m/s"
        elif it.command in (Cmd.NAV_TAKEOFF, Cmd.NAV_WAYPOINT, Cmd.NAV_LAND):
            s += f" {it.x:.7f} {it.y:.7f} {it.z:g} m"
        out.append(s)
    return out


def describe_fence(fence: GeoFence, rally) -> list[str]:
    out = [f"  fence: {z.describe()}, " + (f"radius {z.radius_m:g} m" if z.circle else f"{len(z.vertices)} vertices")
           for z in fence.zones]
    if fence.alt_max_m is not None:
        out.append(f"  fence: ceiling {fence.alt_max_m:g} m above home")
    if fence.return_point is not None:
        out.append("  fence: return point %.7f %.7f" % fence.return_point[:2])
    out += [f"  rally point {p.seq}: {p.lat:.7f} {p.lon:.7f} {p.alt_m:g} m above home" for p in rally]
    return out


def _fence_and_rally(items, fence: GeoFence, rally, site, pond):
    """The file's fence (with the pond's zone when asked) checked as the vehicle checks an upload, home
    (item 0) and every point the mission flies to inside it (as a YAML's samples); the rally points'
    distance from home. (fence, errors, warnings)."""
    lat, lon, alt = items[0].x, items[0].y, items[0].z
    frame = LocalFrame(lat, lon, alt if alt == alt else 0.0)
    to_en = (lambda la, lo: frame.to_enu(la, lo, frame.alt0)[:2])
    errors, warnings = [], []
    if pond is not None:
        try:
            zone = pond_zone((site or DEFAULT_SITE).water_bodies(frame), frame, pond)
            fence = replace(fence, zones=numbered((zone,) + fence.zones))
        except ValueError as e:
            errors.append(f"--fence-pond: {e}")
    errors += [f"fence: {why}" for _, why in (fence_problems(fence, to_en) if fence.zones else [])]
    if fence.zones and not errors:
        local = local_zones(fence, to_en)
        zone = breach_at(local, (0.0, 0.0), (0.0, 0.0), LOAD_HANG_M)
        if zone is not None:
            errors.append(f"fence: home is {'outside' if zone.inclusion else 'inside'} the {zone.describe()}")
        for it in items[1:]:
            if it.command in LOCATION_COMMANDS and (it.x, it.y) != (0.0, 0.0):
                zone = breach_at(local, to_en(it.x, it.y), (0.0, 0.0), LOAD_HANG_M)
                if zone is not None:
                    errors.append(f"item {it.seq} ({command_name(it.command)}): its point is "
                                  f"{'outside' if zone.inclusion else 'inside'} the fence's {zone.describe()} "
                                  f"(with the canister's {LOAD_HANG_M:g} m reach): the vehicle would breach the "
                                  f"fence there")
    limit = ParamStore().si("RALLY_LIMIT_KM")
    warnings += [f"rally: {why} (RALLY_LIMIT_KM's default: the vehicle refuses it unless RALLY_LIMIT_KM is raised)"
                for _, why in rally_limit_problems(rally, (lat, lon), limit, to_en)]
    return fence, errors, warnings


def _with(fence: GeoFence, more: GeoFence, source) -> GeoFence:
    """``fence`` and the zones of ``--fence FILE``; a return point in both is refused (a fence has one)."""
    if fence.return_point is not None and more.return_point is not None:
        raise ConfigError(f"{source}: a second return point (the mission's fence has one; a fence has one at most)")
    return merged(fence, more)


def _renumbered(points):
    return [RallyPoint(p.lat, p.lon, p.alt_m, k) for k, p in enumerate(points)]


def run(args) -> int:
    if args.example:
        sys.stdout.write(builtin_mission_yaml())
        return 0
    if not args.file:
        print("plan: give a mission file (or --example)", file=sys.stderr)
        return 2
    try:
        site = load_site(args.site) if args.site else None
        text = read_text_file(args.file)
        kind = sniff(text)
        warnings: list[str] = []
        fence, speed, rally = GeoFence(), 3.0, []
        more_fence = read_fence_file(args.fence_in) if args.fence_in else GeoFence()
        more_rally = read_rally_file(args.rally_in) if args.rally_in else []
        if kind == "yaml":
            doc = parse_yaml(text, args.file)
            if isinstance(doc, dict):
                if args.battery_v is not None:
                    doc = dict(doc, battery_v=args.battery_v)
                if args.fence_pond is not None:
                    fd = doc.get("fence") if isinstance(doc.get("fence"), dict) else {}
                    doc = dict(doc, fence=dict(fd, pond=args.fence_pond))
            plan = parse_plan(doc, site=site)
            errors, warnings, items = plan.errors, plan.warnings, plan.items
            fence, speed, rally = plan.fence, plan.speed_mps, plan.rally
            rally = _renumbered(rally + more_rally)
            extra = bool(more_fence.zones) or more_fence.return_point is not None
            if not errors:
                checked = _with(fence, more_fence, args.fence_in) if extra else GeoFence()
                checked, errors, more = _fence_and_rally(items, checked, rally, site, None)
                warnings = list(warnings) + more
                fence = checked if extra else fence
        else:
            mf = read_mission_file(args.file)
            items, fence, rally = mf.items, mf.fence, mf.rally
            warnings = list(mf.notes) + ([f"{args.file} is in the old SAMPLE encoding: write it out with -o "
                                          f"to upload it"] if mf.notes else []) + list(mf.ignored)
            speed = mf.cruise_speed or 3.0
            errors = check_items_over_water(items, site=site, battery_v=args.battery_v or 11.5)
            rally = _renumbered(rally + more_rally)
            fence, more_errors, more = _fence_and_rally(items, _with(fence, more_fence, args.fence_in), rally,
                                                        site, args.fence_pond)
            errors, warnings = list(errors) + more_errors, warnings + more
    except ConfigError as e:
        print(f"plan: {e}", file=sys.stderr)
        return 2
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    if errors:
        for e in errors:
            print(f"{args.file}: {e}", file=sys.stderr)
        print(f"plan: {len(errors)} problem(s); nothing written", file=sys.stderr)
        return 1
    if not args.quiet:
        print(f"{args.file}: OK, {len(items) - 1} items")
        print("\n".join(describe(items) + describe_fence(fence, rally)))
    outs = [(out, lambda out: write_mission_file(out, items, fence, speed, rally)) for out in args.output]
    if args.fence_out:
        outs.append((args.fence_out, lambda out: write_items_file(out, fence.items()) or "fence"))
    if args.rally_out:
        outs.append((args.rally_out, lambda out: write_items_file(out, [p.item(i) for i, p in enumerate(rally)])
                     or "rally"))
    for out, write in outs:
        try:
            fmt = write(out)
        except OSError as e:
            print(f"plan: cannot write {out} ({e.strerror})", file=sys.stderr)
            return 2
        if not args.quiet:
            what = {"plan": "QGC plan JSON", "wpl": "QGC WPL 110", "fence": "the fence as QGC WPL 110",
                    "rally": "the rally points as QGC WPL 110"}[fmt]
            print(f"wrote {out} ({what})")
    return 0
