"""The slung-sitl test kit: a vehicle in a child process and a pymavlink ground client, for your own
scripts and tests (docs/testing.md).

* :class:`SitlVehicle` -- ``slung-sitl run`` on free loopback ports, state in one directory, stopped
  and reaped on exit; ``.url`` for your client, ``.mavlink()`` for the kit's.
* :class:`GroundClient` -- a pymavlink client: missions, modes, arming, take-off, parameters, and waits
  counted in simulated time that say what they waited for and what arrived (:class:`SitlError`); a
  :class:`VehicleLink` (``slung_sitl.testing.link``), so pymavlink's connection API is there too
  (``gcs.mav.command_long_send(...)``, ``gcs.recv_match(...)``, ``gcs.messages``).
* the pytest plugin (:mod:`slung_sitl.testing.plugin`, registered as ``slung_sitl``): fixture ``sitl``
  and marker ``@pytest.mark.sitl(...)``; it needs no conftest.
"""
from slung_sitl.testing.client import (
           GroundClient,
           GroundClientError,
           SitlError,
           mavlink,
           read_mission,
)
from slung_sitl.testing.link import VehicleLink
from slung_sitl.testing.vehicle import SitlVehicle, VehicleStartError, free_port

__all__ = ["GroundClient", "GroundClientError", "SitlError", "SitlVehicle", "VehicleLink", "VehicleStartError",
           "free_port", "mavlink", "read_mission"]
