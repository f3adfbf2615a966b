"""``slung-sitl plan FILE [-o OUT ...]``: validate a sampling mission and write .waypoints / .plan.

FILE is a sampling-mission YAML (docs/missions.md), a QGC WPL 110 file or a QGC .plan. Problems are
printed one a line naming the field (exit 1); an unreadable file is one clear line (exit 2), never a
traceback. ``--example`` prints the built-in mission's YAML.
"""
from __future__ import annotations

import sys

from mission.builtin import builtin_mission_yaml
from mission.formats import Fence, read_mission_file, sniff, write_mission_file
from mission.items import Cmd, command_name, sample_anchor
from mission.plan import check_items_over_water, parse_plan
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
        fence, speed = Fence(), 3.0
        if kind == "yaml":
            doc = parse_yaml(text, args.file)
            if args.battery_v is not None and isinstance(doc, dict):
                doc = dict(doc, battery_v=args.battery_v)
            plan = parse_plan(doc, site=site)
            errors, warnings, items = plan.errors, plan.warnings, plan.items
            fence, speed = plan.fence, plan.speed_mps
        else:
            mf = read_mission_file(args.file)
            items, fence = mf.items, mf.fence
            warnings = list(mf.notes) + ([f"{args.file} is in the old SAMPLE encoding: write it out with -o "
                                          f"to upload it"] if mf.notes else []) + list(mf.ignored)
            speed = mf.cruise_speed or 3.0
            errors = check_items_over_water(items, site=site, battery_v=args.battery_v or 11.5)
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
        print("\n".join(describe(items)))
    for out in args.output:
        try:
            fmt = write_mission_file(out, items, fence, speed)
        except OSError as e:
            print(f"plan: cannot write {out} ({e.strerror})", file=sys.stderr)
            return 2
        if not args.quiet:
            print(f"wrote {out} ({'QGC plan JSON' if fmt == 'plan' else 'QGC WPL 110'})")
    return 0
