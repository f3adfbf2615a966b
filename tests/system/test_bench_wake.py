"""The wake-cost tool (python -m slung_sitl.bench.wake; docs/history/performance.md, "The third pass")."""
from slung_sitl.bench import wake


def test_wake_cost_tool_measures_a_hovering_vehicles_wakes():
    r = wake.measure(ground=False, wakes=5, runs=1)
    assert set(r) == {"warm", "after_10ms", "after_100ms", "sleep_100ms"}
    # one run each, in whole microseconds of thread CPU time: a wake (five navigation periods, a poll,
    # a datagram) costs tens of microseconds at the very least, on any machine
    assert all(len(v) == 1 and isinstance(v[0], int) and v[0] > 20 for k, v in r.items() if k != "sleep_100ms")
    assert r["sleep_100ms"][0] >= 0


def test_wake_cost_tool_main_prints_every_figure(capsys):
    assert wake.main(["--ground", "--wakes", "5", "--runs", "1"]) == 0
    out = capsys.readouterr().out
    assert all(k in out for k in ("warm", "after_10ms", "after_100ms", "sleep_100ms"))
