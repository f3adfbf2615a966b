"""``slung-sitl logs``: the onboard log's message list (docs/logs.md), and the logs of a state dir."""
from __future__ import annotations

import sys
import time

from gcs_bridge.dataflash.messages import MESSAGES, markdown
from gcs_bridge.dataflash.store import LogStore
from mission.fileio import atomic_write_text


def configure(p) -> None:
    p.add_argument("--markdown", metavar="FILE", help="write the message list as Markdown to FILE ('-' = stdout)")
    p.add_argument("--state-dir", metavar="DIR", help="list the logs in DIR/logs (id, file, size, time)")


def run(args) -> int:
    if args.markdown:
        text = markdown() + "\n"
        if args.markdown == "-":
            sys.stdout.write(text)
        else:
            atomic_write_text(args.markdown, text)
        return 0
    if args.state_dir:
        for e in LogStore(f"{args.state_dir}/logs").entries():
            when = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(e.time_utc)) if e.time_utc else "-"
            print(f"{e.id:4d}  {e.path.name}  {e.size:10d} B  {when} UTC")
        return 0
    for m in MESSAGES:
        print(f"{m.name:5s} {m.type:3d}  {m.format:16s} {m.rate:45s} {m.doc}")
    return 0
