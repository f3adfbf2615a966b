"""Nothing lost silently (issue 10, hole 5): a mission that cannot be saved is refused and the previous
one stays in force (memory and disk agree, also after a restart); temporary files left by a killed
process are removed at start. Both fail on the old main (the mission was flown from memory and gone
after a restart; temporaries piled up)."""
from __future__ import annotations

import errno

import autopilot.sitl as sitl
from mission.builtin import builtin_mission_items


def test_a_mission_that_cannot_be_saved_is_refused_and_the_previous_one_stays(tmp_path, monkeypatch):
    v = sitl.build_vehicle(seed=0, state_dir=tmp_path)
    first = builtin_mission_items()
    assert v.set_mission(first).ok
    second = first[:-1]

    def disk_full(path, text):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(sitl, "atomic_write_text", disk_full)
    r = v.set_mission(second)
    assert not r.ok and r.code == "failed" and "No space left" in r.reason
    assert v.get_mission() == first and "mission" in v.storage_faults
    texts = [e.text for e in v.drain_events()]
    assert any("Mission not saved, previous mission kept" in t for t in texts)
    monkeypatch.undo()
    again = sitl.build_vehicle(seed=0, state_dir=tmp_path)
    assert again.get_mission() == first                      # what was in force is what was on disk


def test_stale_temporary_files_are_removed_at_start(tmp_path):
    for name in (".params.json.k3j9x0ab.tmp", ".mission.json.Zq81_pLm", ".signing.json.aaaaaaaa.tmp"):
        (tmp_path / name).write_text("half a file")
    (tmp_path / ".keepme").write_text("not ours")
    v = sitl.build_vehicle(seed=0, state_dir=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".keepme"]
    assert any("stale temporary" in e.text for e in v.drain_events())
