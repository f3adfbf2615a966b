"""``slung-sitl`` console script: one subcommand per job, each in the module that owns it.

Each command module provides ``configure(parser)`` (adds its arguments) and ``run(args) -> int`` (the
exit status). Only the module of the command given is imported (a command's imports cost nothing to
the others); a module that cannot be imported makes its command say "not available".
"""
from __future__ import annotations

import argparse
import importlib
import sys

from physics.schema import ConfigError

COMMANDS: list[tuple[str, str, str]] = [
    ("run", "slung_sitl.run", "start the emulated vehicle (MAVLink 2 over UDP/TCP)"),
    ("fleet", "slung_sitl.fleet", "start N emulated vehicles (ArduPilot's instance convention)"),
    ("demo", "slung_sitl.demo", "fly the built-in sampling mission over real UDP and report"),
    ("plan", "slung_sitl.plan_cmd", "validate a sampling-mission YAML and write .waypoints/.plan"),
    ("experiments", "slung_sitl.experiments.cli", "reproduce the thesis' chapter 4 (PID vs PD-ADRC)"),
    ("margins", "slung_sitl.margins_cli", "gain, phase and delay margins of every control loop (linearised, python-control)"),
    ("bench", "slung_sitl.bench", "measure speed (plant, controller, stack, demo)"),
    ("params", "slung_sitl.params_cmd", "list the parameter table (or write it as Markdown)"),
    ("logs", "slung_sitl.logs_cmd", "list the onboard log's messages (or write them as Markdown), or a state dir's logs"),
    ("plant-demo", "slung_sitl.plant_demo", "hover trim then a load swing, printing plant state"),
    ("warmup", "slung_sitl.warmup", "compile the numerical kernels once (make does it after installing)"),
]

# exceptions that mean "your input is wrong" (their messages name the key, value and file)
USER_ERRORS: tuple[type, ...] = (ConfigError,)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand; ``command``'s module is imported and its arguments added."""
    parser = argparse.ArgumentParser(prog="slung-sitl", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, modname, helptext in COMMANDS:
        p = sub.add_parser(name, help=helptext, description=helptext)
        if name != command:
            continue
        try:
            mod = importlib.import_module(modname)
        except ImportError as e:  # a command whose module is missing says so instead of crashing
            p.set_defaults(_missing=f"{name}: not available ({e})")
            continue
        mod.configure(p)
        p.set_defaults(_run=mod.run)
    return parser


#: options whose value may start with "-" (a southern latitude, a western longitude first: argparse
#: would take ``--home -35.36,149.17,584,353`` for two options); given as ``--home=VALUE`` instead
VALUE_OPTIONS = ("--home", "-L")


def join_values(argv: list[str]) -> list[str]:
    """``argv`` with each of :data:`VALUE_OPTIONS` joined to the value after it."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in VALUE_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            out.append(f"{a}={argv[i + 1]}" if a.startswith("--") else a + argv[i + 1])
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _command_of(argv: list[str]) -> str | None:
    """The subcommand named in ``argv`` (the first word that is not an option), if any."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: list[str] | None = None) -> int:
    argv = join_values(sys.argv[1:] if argv is None else list(argv))
    parser = build_parser(_command_of(argv))
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 2
    if getattr(args, "_missing", None):
        print(args._missing, file=sys.stderr)
        return 2
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `slung-sitl params | head`
        try:
            sys.stdout.close()
        except OSError:
            pass
        return 0
    except USER_ERRORS as e:  # bad input: one clear line, no traceback
        print(f"slung-sitl {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
