"""Ingest config: packaged defaults load; bad keys and values are named."""

import pytest

from wbdata.capture.config import IngestConfig
from wbdata.errors import SchemaError


def test_defaults_load_from_schema():
    config = IngestConfig.defaults()
    assert config.target_fps is None and config.gap_policy == "split" and config.trust_pickle is False


def test_unknown_key_is_named():
    with pytest.raises(SchemaError, match="key 'max_gap'"):
        IngestConfig.from_mapping({"max_gap": 0.1}, "my.yaml")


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
        IngestConfig.from_mapping({key: value})


def test_smpl_model_dir_from_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("WBDATA_SMPL_MODELS", str(tmp_path))
    assert IngestConfig.defaults().smpl_model_path == tmp_path
