"""Ingest config (``schemas/capture/ingest.yaml``): packaged defaults and limits load; bad keys and values are
named; a --config file overlays the packaged options but cannot turn unpickling on."""

import pytest

from wbdata.capture.config import IngestConfig, input_limits
from wbdata.errors import SchemaError


def test_defaults_load_from_schema():
    config = IngestConfig.defaults()
    assert config.target_fps is None and config.gap_policy == "split" and config.trust_pickle is False


def test_unknown_key_is_named(tmp_path):
    (tmp_path / "my.yaml").write_text("max_gap: 0.1\n")
    with pytest.raises(SchemaError, match=r"my\.yaml: key 'max_gap': unknown key"):
        IngestConfig.defaults().with_user_file(tmp_path / "my.yaml")


@pytest.mark.parametrize(
    "key, value",
    [
        ("gap_policy", "ignore"),
        ("max_gap_s", -1),
        ("target_fps", 0),
        ("max_invalid_fraction", 2.0),
        ("pico_handedness", "up"),
    ],
)
def test_bad_values_are_named(key, value):
    with pytest.raises(SchemaError, match=f"key '{key}'"):
        IngestConfig.defaults().with_overrides(**{key: value})


def test_smpl_model_dir_from_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("WBDATA_SMPL_MODELS", str(tmp_path))
    assert IngestConfig.defaults().smpl_model_path == tmp_path


def test_a_complete_mapping_round_trips_and_a_partial_one_names_the_missing_key():
    config = IngestConfig.defaults()
    assert IngestConfig.from_mapping(config.as_dict()) == config
    values = config.as_dict()
    del values["max_gap_s"]
    with pytest.raises(SchemaError, match="key 'max_gap_s': missing"):
        IngestConfig.from_mapping(values, "stage config")


def test_limits_are_data_and_validated():
    lim = input_limits()
    assert lim.min_fps < lim.max_fps and lim.max_joints >= 100 and lim.max_hierarchy_depth >= 30


def test_trust_pickle_cannot_come_from_a_config_file(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("trust_pickle: true\n")
    with pytest.raises(SchemaError, match="trust_pickle.*--trust-pickle"):
        IngestConfig.defaults().with_user_file(cfg)
    cfg.write_text("max_gap_s: 0.5\n")
    config = IngestConfig.defaults().with_user_file(cfg)
    assert config.max_gap_s == 0.5 and config.trust_pickle is False
    cfg.write_text("max_gap_s: fast\n")
    with pytest.raises(SchemaError, match=r"c\.yaml: key 'max_gap_s'"):
        IngestConfig.defaults().with_user_file(cfg)
