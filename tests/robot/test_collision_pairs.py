"""The G1 capsule pair list (schemas/robots/unitree_g1_collision_pairs.yaml): what the tool produces, and sane."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from wbdata.errors import SchemaError
from wbdata.robot.collision_geometry import G1_COLLISION, G1_COLLISION_HULLS, g1_collision_capsules
from wbdata.robot.collision_pairs import (
    G1_COLLISION_PAIRS,
    g1_collision_pairs,
    geometry_sha256,
    load_collision_pairs,
)
from wbdata.schema import load_yaml, schemas_root

REPO = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location("collision_pairs_tool", REPO / "tools" / "collision_pairs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_file_is_the_tool_output():
    path = schemas_root() / G1_COLLISION_PAIRS
    assert path.read_text(encoding="utf-8") == _tool().render(), "run: python tools/collision_pairs.py"


def test_the_file_records_the_geometry_it_was_derived_from():
    """A changed capsule or hull file without a regenerated pair list fails here (the regeneration test is slow)."""
    recorded = load_yaml(schemas_root() / G1_COLLISION_PAIRS)["geometry_sha256"]
    assert recorded == geometry_sha256(), "run: python tools/collision_pairs.py"
    assert geometry_sha256(G1_COLLISION) != geometry_sha256(G1_COLLISION, G1_COLLISION_HULLS)


def test_pairs_that_can_touch_are_listed_and_adjacent_links_are_not():
    pairs = set(g1_collision_pairs().link_pairs)
    # the penetrations: wrists inside the hips, the upper arm against the torso... and the legs together
    for pair in [
        ("right_hip_roll_link", "right_wrist_yaw_link"),
        ("left_hip_roll_link", "left_wrist_yaw_link"),
        ("left_knee_link", "right_knee_link"),
        ("left_wrist_yaw_link", "right_wrist_yaw_link"),
    ]:
        assert pair in pairs, pair
    assert ("left_hip_pitch_link", "pelvis") not in pairs  # parent and child
    assert ("left_elbow_link", "left_shoulder_yaw_link") not in pairs
    links = set(g1_collision_capsules().links)
    assert all(a < b and a in links and b in links for a, b in pairs)


def test_bad_files_name_the_key(tmp_path):
    data = load_yaml(schemas_root() / G1_COLLISION_PAIRS)
    pair = data["pairs"][0]
    import yaml

    bad = dict(data, pairs=[pair, pair])
    path = tmp_path / "pairs.yaml"
    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(SchemaError, match=r"pairs\[1\]\.links.*twice"):
        load_collision_pairs(path)
    bad = dict(data, pairs=[{**pair, "links": list(reversed(pair["links"]))}])
    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(SchemaError, match=r"pairs\[0\]\.links.*sorted"):
        load_collision_pairs(path)
