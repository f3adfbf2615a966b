"""slung_sitl.experiments.tuning: the cost it minimises, the margin constraint, the search space (the
optimisation itself takes minutes of CPU and is not run here)."""
import pytest

from autopilot.control import table
from autopilot.control.params import defaults
from slung_sitl.experiments import tuning as T

KINDS = table.names()


@pytest.mark.parametrize("kind", KINDS)
def test_default_gains_fly_every_tuning_scenario_without_the_divergence_penalty(kind):
    for sc in T.SCENARIOS:
        cost = T.scenario_cost(kind, {}, sc)
        assert 0.0 < cost < 1e3, (sc.name, cost)


def test_diverging_gains_pay_the_penalty():
    wild = {"PID_P_ROLL": 50.0, "PID_P_PITCH": 50.0, "PID_D_ROLL": 0.01, "PID_D_PITCH": 0.01}
    sc = T.SCENARIOS[0]
    assert T.scenario_cost("PID", wild, sc) > 1e3 > T.scenario_cost("PID", {}, sc)


@pytest.mark.parametrize("kind", KINDS)
def test_default_gains_meet_the_margin_requirement_on_the_flown_plant(kind):
    """The tuner's penalty starts 2 deg / 2 ms above the requirement (32 deg, 22 ms): the shipped gains
    pay at most that band (PD-ADRC: its Z loop at 31.7 deg, 6.8), i.e. every loop keeps 30 deg / 20 ms
    on the plant the emulator flies. On the seed's plant they pay more (they were not tuned for it)."""
    pen, seen = T.margin_penalty(kind, {})
    assert pen < 40.0, seen
    assert T.margin_penalty(kind, {}, plant="seed")[0] >= pen


def test_the_former_adrc_gains_violate_it():
    old = {k: v for k, v in {"ADRC_K1_RP": 120.0, "ADRC_W0_RP": 73.0, "ADRC_K1_YAW": 15.0,
                             "ADRC_W0_YAW": 40.0}.items()}
    pen, _ = T.margin_penalty("ADRC", old)
    assert pen > 100.0


@pytest.mark.parametrize("kind", KINDS)
def test_the_search_space_round_trips_and_covers_the_tuned_gains(kind):
    base = defaults()
    g = T.to_gains(kind, T.to_vector(kind, base))
    assert g and all(g[k] == pytest.approx(base[k], rel=1e-9, abs=1e-12) for k in g)
    assert set(g) <= set(base)


def test_shipped_defaults_are_3_significant_digits():
    base = defaults()
    for kind in KINDS:
        for k in T.to_gains(kind, T.to_vector(kind, base)):
            assert T.rounded({k: base[k]})[k] == base[k], k


def test_unknown_controller_is_one_clear_line(capsys, tmp_path):
    assert T.main(["--controller", "fuzzy", "--out", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err
    assert "fuzzy" in err and err.count("\n") == 1
