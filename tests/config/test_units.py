"""One parser of angles for every entry point: the config validation reads "3deg" itself, so the
CLI, REST bodies, files and the dashboard's form give the same radians (app/config/units.py)."""

from __future__ import annotations

import math

import pytest

from app.config.loader import ConfigError, apply_overrides, load_config, load_file, parse_value, validate
from app.config.presets import PRESETS
from app.config.units import angle


@pytest.mark.parametrize(
    ("text", "radians"),
    [("3deg", math.radians(3)), (" -2.5 deg ", math.radians(-2.5)), ("0.05rad", 0.05), ("0.05", 0.05), ("1e-2", 0.01)],
)
def test_an_angle_is_read_in_degrees_or_radians(text, radians):
    assert angle(text) == pytest.approx(radians, abs=0, rel=1e-15)


def test_a_number_is_radians_and_passes_unchanged():
    assert angle(0.1) == 0.1 and angle(None) is None


def test_the_cli_a_file_and_a_request_body_give_the_same_radians(tmp_path):
    from_cli = load_config("case2", {"constraints.docking.roll_max": parse_value("2deg")})
    path = tmp_path / "run.yaml"
    path.write_text("preset: case2\nconstraints:\n  docking:\n    roll_max: 2deg\n")
    from_file = load_file(path)
    from_body = apply_overrides(PRESETS["case2"], {"constraints.docking.roll_max": "2deg"})
    values = {c.constraints.docking.roll_max for c in (from_cli, from_file, from_body)}
    assert values == {math.radians(2)}, values


def test_a_vector_of_angles_takes_degrees_per_entry_or_one_for_all():
    cfg = apply_overrides(PRESETS["case1"], {"disturbance.phases": ["0deg", "90deg", 0, 0, "1rad", 0]})
    assert cfg.disturbance.phases[:2] == (0.0, math.pi / 2) and cfg.disturbance.phases[4] == 1.0
    assert apply_overrides(PRESETS["case1"], {"disturbance.phases": "30deg"}).disturbance.phases == (math.pi / 6,) * 6


def test_degrees_outside_the_bounds_are_refused_in_radians_terms():
    with pytest.raises(ConfigError) as err:
        apply_overrides(PRESETS["case2"], {"constraints.docking.roll_max": "100deg"})
    assert err.value.errors[0][0] == "constraints.docking.roll_max", err.value.errors
    assert "less than or equal to 1.57" in err.value.errors[0][1], err.value.errors


@pytest.mark.parametrize(
    ("overrides", "field", "words"),
    [
        ({"constraints.docking.roll_max": "2 degrees"}, "constraints.docking.roll_max", "not an angle"),
        ({"duration": "3deg"}, "duration", "valid number"),  # only angles take degrees
    ],
)
def test_a_bad_angle_names_the_field(overrides, field, words):
    with pytest.raises(ConfigError) as err:
        apply_overrides(PRESETS["case2"], overrides)
    assert any(f == field and words in m for f, m in err.value.errors), err.value.errors


def test_a_stored_config_reads_back_in_radians():
    cfg = apply_overrides(PRESETS["case2"], {"constraints.search.pitch_min": "-10deg"})
    from app.config.loader import config_to_dict

    again = validate(config_to_dict(cfg))
    assert again.constraints.search.pitch_min == pytest.approx(math.radians(-10), rel=1e-15)
