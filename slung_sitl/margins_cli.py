"""``slung-sitl margins``'s command line: the table of :mod:`slung_sitl.margins` for the controllers,
latencies, fills, anti-swing gains and plants asked for, as Markdown (docs/control.md)."""
from __future__ import annotations

import math
import sys

from autopilot.control import table
from mission.fileio import atomic_write_text
from slung_sitl.margins import CONTROL_HZ, PLANTS, plant_params, table_rows, with_length


def markdown(rows: list[dict]) -> str:
    L = ["| plant | controller | canister | cable (m) | anti-swing (1/s) | latency (ms) | loop | closed loop | GM (dB) | PM (deg) | DM (ms) | crossover (rad/s) |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        L.append(f"| {r.get('plant', 'seed')} | {r['controller']} | {r['fill']} | {r['length']:g} | {r['swing']:g} | {r['latency_ms']:g} | {r['loop']} | "
                 f"{'stable' if r['stable'] else 'UNSTABLE'} | {_f(r['gm_db'], 1)} | {_f(r['pm_deg'], 1)} | "
                 f"{_f(r['dm_s'] * 1000, 1)} | {_f(r['wc'], 1)} |")
    return "\n".join(L) + "\n"


def _check_rate(config_path) -> None:
    """The margins are computed at CONTROL_HZ: a configuration flying another control rate is refused."""
    from autopilot import config as cfgmod
    hz = cfgmod.load(config_path).control_hz
    if hz != CONTROL_HZ:
        raise ValueError(f"{config_path}: sim.control_hz {hz} Hz; the margins are computed at {CONTROL_HZ:g} Hz")


def _f(v, nd):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if math.isinf(v):
        return "∞"
    return f"{v:.{nd}f}"


def configure(p) -> None:
    p.add_argument("--controller", default=None, help=f"comma-separated ({', '.join(table.names())}; default all)")
    p.add_argument("--latency", default="0,1,5", help="sensor latencies in control ticks of 2 ms (default 0,1,5)")
    p.add_argument("--fill", default="empty,full", help="canister empty and/or full (default both)")
    p.add_argument("--swing", default="0", help="anti-swing gains in the loop, 1/s (default 0: the vehicle's "
                   "SWING_DAMP default; e.g. 0,1 to see what the anti-swing term does)")
    p.add_argument("--plant", default="flown,seed", help="flown (the configuration's plant, what the emulator "
                   "flies) and/or seed (PlantParams.from_seed(), the chapter-4 experiments'); default both")
    p.add_argument("--length", default=None, metavar="L[,L2..]", help="cable lengths in m, one table per "
                   "length (the plant linearised with the canister that far below: a winch braked there; "
                   "default the configuration's cable.length)")
    p.add_argument("--config", default=None, metavar="FILE", help="the configuration whose plant is 'flown' "
                   "(default: the embedded default configuration)")
    p.add_argument("--markdown", default=None, metavar="FILE", help="also write the table there (atomically)")


def run(args) -> int:
    try:
        kinds = [table.TABLE[table.parse(k)].name for k in args.controller.split(",")] if args.controller else None
        lats = [int(x) for x in str(args.latency).split(",") if x.strip()]
        if any(x < 0 or x > 50 for x in lats):
            raise ValueError(f"--latency {args.latency!r}: whole ticks from 0 to 50")
        fills = [f.strip() for f in args.fill.split(",") if f.strip()]
        swings = [float(x) for x in str(args.swing).split(",") if x.strip()]
        if any(not (0.0 <= x <= 5.0) for x in swings):
            raise ValueError(f"--swing {args.swing!r}: gains from 0 to 5 1/s")
        for f in fills:
            if f not in ("empty", "full"):
                raise ValueError(f"--fill {f!r}: 'empty' or 'full'")
        plants = [x.strip() for x in str(args.plant).split(",") if x.strip()]
        for x in plants:
            if x not in PLANTS:
                raise ValueError(f"--plant {x!r}: one of {', '.join(PLANTS)}")
        params = {x: plant_params(x, getattr(args, "config", None)) for x in plants}
        arg = getattr(args, "length", None)
        lengths = [float(x) for x in str(arg).split(",") if x.strip()] if arg else [None]
        if not lengths:
            raise ValueError(f"--length {arg!r}: one or more lengths in m")
        for x in plants:
            for L in lengths:
                try:
                    with_length(params[x], L)
                except ValueError as e:
                    raise ValueError(f"--length {arg}: {e}") from None
        if "flown" in params:
            _check_rate(getattr(args, "config", None))
    except (ValueError, OSError) as e:       # (physics.ConfigError is a ValueError)
        print(f"margins: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    rows = []
    for x in plants:
        for L in lengths:
            for sw in swings:
                for f in fills:
                    rows += table_rows(kinds, lats, f, sw, plant=x, params=params[x], length=L)
    md = markdown(rows)
    print(md, end="")
    if args.markdown:
        atomic_write_text(args.markdown, md)
    return 0
