"""A MAVSDK-Python (mavsdk-grpc, its bundled mavsdk_server) log download as a new user writes it, run in
its own process by tests/system/test_log_download.py (a hang is bounded by the subprocess timeout).

    python mavsdk_logfiles_client.py UDP_PORT GRPC_PORT OUT_DIR

connect, ``log_files.get_entries()``, then each entry's ``download_log_file`` into OUT_DIR/log-ID.bin
(MAVSDK asks chunk by chunk and asks again for what it missed). One line per step, "DONE" last.
"""
from __future__ import annotations

import asyncio
import sys
from pathlib import Path

import mavsdk_grpc as mavsdk


def say(*a):
    print(*a, flush=True)


async def main(udp_port: int, grpc_port: int, out_dir: str) -> int:
    drone = mavsdk.System(port=grpc_port)
    await drone.connect(system_address=f"udpin://0.0.0.0:{udp_port}")
    async for state in drone.core.connection_state():
        if state.is_connected:
            say("OK connected")
            break
    entries = await drone.log_files.get_entries()
    for e in entries:
        say("ENTRY", e.id, e.size_bytes, e.date)
    for e in entries:
        last = None
        async for p in drone.log_files.download_log_file(e, str(Path(out_dir) / f"log-{e.id}.bin")):
            last = p.progress
        say("DOWNLOADED", e.id, last)
    say("DONE")
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(asyncio.wait_for(main(int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]), 150)))
