import hashlib
import json
import math
from dataclasses import replace

import pytest

from app.config.loader import (
    ConfigError,
    apply_overrides,
    config_digest,
    config_to_dict,
    flatten,
    load_config,
    parse_value,
)
from app.config.presets import PRESETS
from app.config.schema import RunConfig


def test_presets_are_valid_and_described():
    paper = {"case1", "case2", "case2-literal", "case2-large-disturbance"}
    beyond = {
        *("case1-ltv", "case2-ltv", "remus-spiral", "case2-smooth"),
        *("remus-spiral-thrusters", "remus-dock", "remus-dock-fins"),
    }
    frozen = paper | {"case2-smooth"}  # the paper's prediction, its FTTSMC and weights changed
    assert set(PRESETS) == paper | beyond
    for name, cfg in PRESETS.items():
        assert cfg.name == name and len(cfg.description) > 40
        assert (cfg.pmpc.prediction == "frozen-J") == (name in frozen), name
        assert (name in beyond) == ("beyond the paper" in cfg.description.lower()), name
    assert PRESETS["case2-large-disturbance"].disturbance.amplitude == (20.0,) * 6
    assert PRESETS["case1"].constraints.z_max == 0.0


def test_dotted_overrides_and_units():
    cfg = load_config(
        "case2",
        {
            "pmpc.Np": 20,
            "allocator.k_T1": 1300,
            "fttsmc.k1": 0.5,
            "duration": 3,
            "constraints.docking.roll_max": parse_value("3deg"),
        },
    )
    assert cfg.pmpc.Np == 20 and cfg.allocator.k_T1 == 1300 and cfg.duration == 3.0
    assert cfg.fttsmc.k1 == (0.5,) * 6, "a scalar broadcasts to every axis"
    assert math.isclose(cfg.constraints.docking.roll_max, math.radians(3))


def test_an_indexed_override_sets_one_entry_of_a_vector():
    base = PRESETS["case2"]
    cfg = apply_overrides(base, {"disturbance.phases[5]": 0.3, "fttsmc.k1[0]": 0.5})
    assert cfg.disturbance.phases == (*base.disturbance.phases[:5], 0.3)
    assert cfg.fttsmc.k1 == (0.5, *base.fttsmc.k1[1:])
    whole = apply_overrides(base, {"disturbance.phases": [*base.disturbance.phases[:5], 0.3]})
    assert whole == replace(cfg, fttsmc=base.fttsmc), "an entry sets what its whole vector would"
    later = apply_overrides(base, {"disturbance.phases": [0.1] * 6, "disturbance.phases[2]": 0.2})
    assert later.disturbance.phases == (0.1, 0.1, 0.2, 0.1, 0.1, 0.1), "overrides apply in order"


def test_config_digest_names_what_a_config_sets_apart_from_the_defaults():
    """The sha256 of the sorted dotted fields that differ from the schema's defaults: any change of a
    field changes it, and a field at its default (one added later, say) is not part of it."""
    cfg = PRESETS["case2"]
    defaults = flatten(config_to_dict(RunConfig()))
    changed = {k: v for k, v in flatten(config_to_dict(cfg)).items() if defaults[k] != v}
    assert "initial.perturbation" not in changed and "trajectory.kind" in changed
    canonical = json.dumps(changed, sort_keys=True, separators=(",", ":"))
    assert config_digest(cfg) == hashlib.sha256(canonical.encode()).hexdigest()
    assert config_digest(apply_overrides(cfg, {"initial.perturbation": 1e-9})) != config_digest(cfg)
    assert config_digest(apply_overrides(cfg, {"pmpc.Np": cfg.pmpc.Np + 1})) != config_digest(cfg)


@pytest.mark.parametrize(
    "overrides, field, words",
    [
        ({"pmpc.Np": 500}, "pmpc.Np", "less than or equal to 200"),
        ({"pmpc.Nc": 40, "pmpc.Np": 20}, "pmpc", "Nc (40) must not exceed Np (20)"),
        ({"T": -0.01}, "T", "greater than or equal"),
        ({"duration": float("nan")}, "duration", "finite"),
        ({"pmpc.foo": 1}, "pmpc.foo", "unknown field"),
        ({"allocator.k_T1": 1700}, "allocator", "k_T2 (1600) must not be before k_T1 (1700)"),
        ({"fttsmc.r_e": 1.5}, "fttsmc.r_e", "less than 1"),  # a scalar: one error, not six
        ({"fttsmc.r_e": [0.5, 1.5, 0.5, 0.5, 0.5, 0.5]}, "fttsmc.r_e[1]", "less than 1"),
        ({"solver.name": "cplex"}, "solver.name", "daqp"),
        ({"pmpc.Np": "many"}, "pmpc.Np", "integer"),
        ({"fttsmc.r_e[1]": 1.5}, "fttsmc.r_e[1]", "less than 1"),  # an entry's bad value, at the entry
        ({"disturbance.phases[6]": 0.3}, "disturbance.phases[6]", "index 6 is out of range"),
        ({"pmpc.Np[0]": 3}, "pmpc.Np[0]", "is not a vector"),
        ({"disturbance.phase[0]": 0.3}, "disturbance.phase[0]", "unknown field"),
        ({"disturbance.phases[-1]": 0.3}, "disturbance.phases[-1]", "not a field name"),
        ({"disturbance.phases[1": 0.3}, "disturbance.phases[1", "not a field name"),
    ],
)
def test_bad_values_name_the_field_and_reason(overrides, field, words):
    with pytest.raises(ConfigError) as err:
        apply_overrides(PRESETS["case2"], overrides)
    fields = dict(err.value.errors)
    assert field in fields, err.value.errors
    assert words in fields[field], fields[field]


def test_json_and_yaml_files(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps({"preset": "case1", "pmpc": {"Np": 25}, "duration": 5}))
    cfg = load_config(str(tmp_path / "a.json"))
    assert cfg.name == "case1" and cfg.pmpc.Np == 25 and cfg.duration == 5
    (tmp_path / "b.yaml").write_text("duration: 4\ntrajectory:\n  kind: search-dock\n")
    cfg = load_config(str(tmp_path / "b.yaml"), {"pmpc.Nc": 2})
    assert cfg.trajectory.kind == "search-dock" and cfg.pmpc.Nc == 2
    (tmp_path / "c.yaml").write_text("duration: [oops\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(str(tmp_path / "c.yaml"))
    with pytest.raises(ConfigError, match="neither a preset"):
        load_config("case9")


def test_paper_presets_keep_the_papers_method():
    """The options beyond the paper stay at the paper's defaults in its presets (uuv reproduce's numbers)."""
    defaults = RunConfig()
    for name in ("case1", "case2", "case2-literal", "case2-large-disturbance"):
        cfg = PRESETS[name]
        for group in ("vehicle", "fttsmc", "pmpc", "current", "navigation", "observer", "solver"):
            assert getattr(cfg, group) == getattr(defaults, group), f"{name}: {group}"
        assert cfg.allocator.trigger == "time" and cfg.disturbance.phases == defaults.disturbance.phases, name
