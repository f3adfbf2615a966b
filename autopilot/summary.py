"""The summary of one flight (arm -> disarm) for the flight report: the recorder's statistics plus the
controller, the seed, the mission's sample results and the status messages of the flight."""
from __future__ import annotations

from autopilot.recorder import FlightRecorder


def flight_summary(rec: FlightRecorder | None, home, controller: str, seed: int, samples=None) -> dict:
    """``samples``: the mission executor's :class:`mission.sample.SampleResult` s (None: no mission)."""
    s = rec.summary(home=home) if rec is not None else {}
    s["controller"] = controller
    s["seed"] = seed
    if samples is not None:
        s["samples"] = [{"seq": r.seq, "volume_ml": r.volume_ml, "target_ml": r.target_ml,
                         "outcome": r.outcome, "text": r.text} for r in samples]
    s["messages"] = [{"t": round(t, 2), "severity": sev, "text": txt} for t, sev, txt in rec.messages] if rec else []
    return s
