"""slung_sitl.experiments.tuning: the cost it minimises and the --start file it continues from (the
optimisation itself takes minutes and is not run here)."""
import json

import pytest

from autopilot.control.params import defaults
from slung_sitl.experiments import tuning as T


@pytest.mark.parametrize("kind", ["PID", "ADRC"])
def test_default_gains_fly_every_tuning_scenario_without_the_divergence_penalty(kind):
    for sc in T.SCENARIOS:
        cost = T.scenario_cost(kind, {}, sc)
        assert 0.0 < cost < 1e3, (sc[0], cost)


def test_diverging_gains_pay_the_penalty():
    wild = {"PID_P_ROLL": 50.0, "PID_P_PITCH": 50.0}       # ~60x the tuned attitude gain
    attitude = next(sc for sc in T.SCENARIOS if sc[0] == "attitude")
    assert T.scenario_cost("PID", wild, attitude) > 1e3 > T.scenario_cost("PID", {}, attitude)


@pytest.mark.parametrize("kind", ["PID", "ADRC"])
def test_the_search_starts_from_the_given_gains(kind):
    base = defaults()
    g = T._vector_to_gains(kind, T._gains_to_vector(kind, base))
    assert g and all(g[k] == pytest.approx(base[k], rel=1e-9, abs=1e-12) for k in g)


def test_start_file_merges_the_gains_of_a_previous_run(tmp_path):
    f = tmp_path / "round1.json"
    f.write_text(json.dumps([{"controller": "PID", "gains": {"PID_P_Z": 12.0}},
                             {"controller": "ADRC", "gains": {"ADRC_K1_Z": 5.0}}]))
    assert T.load_start(str(f)) == {"PID_P_Z": 12.0, "ADRC_K1_Z": 5.0}


@pytest.mark.parametrize("text, expect", [(None, "cannot read it"), ("[{", "not valid JSON"),
                                          ('{"gains": {}}', "expected a list of results")])
def test_bad_start_file_is_one_clear_line(tmp_path, capsys, text, expect):
    f = tmp_path / "start.json"
    if text is not None:
        f.write_text(text)
    assert T.main(["--start", str(f), "--out", str(tmp_path / "out.json")]) == 2
    err = capsys.readouterr().err
    assert expect in err and str(f) in err and err.count("\n") == 1
    assert not (tmp_path / "out.json").exists()
