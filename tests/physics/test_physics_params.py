"""Parameter files: good ones load, bad ones are refused with messages naming key, value, range, file."""
import re

import pytest

from physics import ConfigError, PlantParams
from physics.params import SPEC, spec_markdown


def _write(tmp_path, text, name="plant.yaml"):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_yaml_overrides_and_plant_section(tmp_path):
    f = _write(tmp_path, "cable:\n  length: 0.5\nbattery:\n  cells: 4\n")
    P = PlantParams.from_yaml(f)
    assert P.cable_length == 0.5 and P.battery_cells == 4 and isinstance(P.battery_cells, int)
    assert P.vehicle_mass == 1.0  # untouched keys keep the seed values
    g = _write(tmp_path, "plant:\n  vehicle: {mass: 1.2}\nother_section: 3\n", "full.yaml")
    assert PlantParams.from_yaml(g).vehicle_mass == 1.2
    assert PlantParams.from_dict(PlantParams.from_seed().to_dict()) == PlantParams.from_seed()


def test_unknown_key_names_key_and_file(tmp_path):
    f = _write(tmp_path, "cable:\n  lenght: 0.5\n")
    with pytest.raises(ConfigError) as e:
        PlantParams.from_yaml(f)
    msg = str(e.value)
    assert str(f) in msg and "cable.lenght" in msg and "length" in msg  # lists the known keys


def test_unknown_section_names_section_and_file(tmp_path):
    f = _write(tmp_path, "cabel:\n  length: 0.5\n")
    with pytest.raises(ConfigError, match=re.escape(str(f)) + ".*cabel"):
        PlantParams.from_yaml(f)


def test_out_of_range_names_key_value_range_and_file(tmp_path):
    f = _write(tmp_path, "vehicle:\n  mass: 80\n")
    with pytest.raises(ConfigError) as e:
        PlantParams.from_yaml(f)
    msg = str(e.value)
    assert str(f) in msg and "vehicle.mass" in msg and "80" in msg and "[0.05, 50]" in msg and "kg" in msg


def test_broken_yaml_names_file_and_line(tmp_path):
    f = _write(tmp_path, "vehicle:\n  mass: 1.0\n  ixx: [1, 2\ncable:\n  length: 0.3\n")
    with pytest.raises(ConfigError) as e:
        PlantParams.from_yaml(f)
    msg = str(e.value)
    assert str(f) in msg and re.search(r"line [45]", msg), msg


def test_missing_file_named(tmp_path):
    with pytest.raises(ConfigError, match="nope.yaml"):
        PlantParams.from_yaml(tmp_path / "nope.yaml")


@pytest.mark.parametrize("value", ["'heavy'", "true", "[1, 2]", ".nan"])
def test_non_number_refused(tmp_path, value):
    f = _write(tmp_path, f"vehicle:\n  mass: {value}\n")
    with pytest.raises(ConfigError) as e:
        PlantParams.from_yaml(f)
    assert str(f) in str(e.value) and "vehicle.mass" in str(e.value)


def test_integer_key_refuses_fraction(tmp_path):
    f = _write(tmp_path, "battery:\n  cells: 3.5\n")
    with pytest.raises(ConfigError, match="battery.cells.*whole"):
        PlantParams.from_yaml(f)


def test_section_must_be_mapping(tmp_path):
    f = _write(tmp_path, "vehicle: 3\n")
    with pytest.raises(ConfigError, match=re.escape(str(f)) + ".*vehicle"):
        PlantParams.from_yaml(f)


def test_spec_defaults_in_range_and_table():
    for f in SPEC:
        assert f.min <= f.default <= f.max, f.name
    table = spec_markdown()
    assert table.count("\n") == len(SPEC) + 1 and "`cable.r_pen`" in table
    # J_TP = J_P + eta N^2 J_M = 1.04e-4 (App. 5.6)
    assert PlantParams.from_seed().j_tp == pytest.approx(1.04e-4, rel=2e-3)


def test_docs_parameter_table_is_current():
    """docs/physics.md carries the generated table (regenerate with physics.params.spec_markdown())."""
    from pathlib import Path

    doc = Path(__file__).resolve().parents[2] / "docs" / "physics.md"
    assert spec_markdown() in doc.read_text(encoding="utf-8")
