"""The slot table and residual registry (wbdata/uwbc/spec.py): content and schema errors naming the bad key."""

from __future__ import annotations

import copy

import pytest
import yaml

from wbdata.errors import SchemaError
from wbdata.schema import load_yaml, schemas_root
from wbdata.skeleton import g1_joint_names
from wbdata.uwbc.labels import check_spec_supported
from wbdata.uwbc.spec import default_spec, load_spec, parse_spec

SLOTS = schemas_root() / "uwbc" / "uwbc1.yaml"
REGISTRY = schemas_root() / "uwbc" / "residuals.yaml"


def test_packaged_spec_matches_the_paper_table():
    spec = default_spec()
    assert spec.name == "uwbc-1" and spec.dim == 56 and spec.residual_start == 46
    ranges = {f.name: (f.start, f.stop) for f in spec.fields}
    assert ranges == {
        "base_lin_vel": (0, 3),
        "base_ang_vel": (3, 6),
        "heading": (6, 8),
        "pelvis_xy": (8, 10),
        "pelvis_height": (10, 11),
        "pelvis_tilt": (11, 13),
        "torso_orient": (13, 16),
        "lower_q": (16, 31),
        "lower_dq": (31, 46),
    }
    assert {r.name: r.slot for r in spec.residuals} == {
        "turning_flag": 46,
        "stand_flag": 47,
        "locomotion_mode": 48,
        "upper_body_override": 49,
    }
    assert spec.residual("locomotion_mode").codes == {
        "idle": 0,
        "walk": 1,
        "run": 2,
        "squat": 3,
        "kneel": 4,
        "crawl": 5,
    }
    assert len(spec.slot_names) == 56 and len(set(spec.slot_names)) == 56
    assert spec.slot_names[5] == "base_ang_vel.z" and spec.slot_names[28] == "lower_q.waist_yaw_joint"
    assert spec.slot_names[55] == "unassigned_55"
    assert spec.arm_joints == g1_joint_names()[15:]
    assert spec.resolve("torso_orient") == (13, 14, 15)
    assert spec.resolve("base_lin_vel.y") == (1,)
    assert spec.resolve("stand_flag") == (47,)
    assert spec.residual("stand_flag").consumers == ()  # AMO and GEAR decide standing themselves
    assert "psi_dot - phi_dot sin(theta)" in spec.field("base_ang_vel").meaning
    check_spec_supported(spec)
    assert load_spec(SLOTS, REGISTRY).content_hash == spec.content_hash


def _mutated(slots_edit=None, registry_edit=None):
    slots, registry = load_yaml(SLOTS), load_yaml(REGISTRY)
    slots, registry = copy.deepcopy(slots), copy.deepcopy(registry)
    if slots_edit:
        slots_edit(slots)
    if registry_edit:
        registry_edit(registry)
    return slots, registry


def _field(data, name):
    return next(f for f in data["fields"] if f["name"] == name)


def _entry(data, name):
    return next(e for e in data["entries"] if e["name"] == name)


@pytest.mark.parametrize(
    "edit, where, key",
    [
        (lambda s: _field(s, "pelvis_xy").update(slots=[9, 11]), "slots", "fields[pelvis_xy].slots"),
        (lambda s: _field(s, "heading").update(components=["sin"]), "slots", "fields[heading].components"),
        (lambda s: _field(s, "heading").update(frame="camera"), "slots", "fields[heading].frame"),
        (lambda s: _field(s, "lower_q")["components"].reverse(), "slots", "fields[lower_q].components"),
        (lambda s: _field(s, "base_lin_vel").pop("unit"), "slots", "fields[base_lin_vel].unit"),
        (lambda s: s.update(residual_slots=[40, 56]), "slots", "residual_slots"),
        (lambda s: s["manipulation"]["arm_joints"].pop(), "slots", "manipulation.arm_joints"),
        (lambda s: s.update(version=2), "slots", "version"),
        (lambda s: _field(s, "heading").update(colour="red"), "slots", "fields[heading].colour"),
    ],
)
def test_slot_table_errors_name_the_bad_key(edit, where, key):
    slots, registry = _mutated(slots_edit=edit)
    with pytest.raises(SchemaError) as info:
        parse_spec(slots, SLOTS, registry, REGISTRY)
    assert info.value.key == key
    assert info.value.source == str(SLOTS)
    assert key in str(info.value)


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda r: _entry(r, "stand_flag").update(slot=46), "entries[stand_flag].slot"),
        (lambda r: _entry(r, "stand_flag").update(slot=60), "entries[stand_flag].slot"),
        (lambda r: _entry(r, "stand_flag").update(type="boolean"), "entries[stand_flag].type"),
        (lambda r: _entry(r, "stand_flag")["derivation"].update(kind="magic"), "entries[stand_flag].derivation.kind"),
        (
            lambda r: _entry(r, "stand_flag")["derivation"]["parameters"].pop(),
            "entries[stand_flag].derivation.parameters",
        ),
        (lambda r: _entry(r, "locomotion_mode")["codes"].pop("crawl"), "entries[locomotion_mode].codes"),
        (lambda r: _entry(r, "turning_flag").update(codes={"a": 0}), "entries[turning_flag].codes"),
        (
            lambda r: _entry(r, "turning_flag")["derivation"].update(parameters_location="x"),
            "entries[turning_flag].derivation.parameters_location",
        ),
        (
            lambda r: _entry(r, "locomotion_mode")["derivation"].update(
                kind="standing", parameters=["max_planar_speed_m_s", "max_abs_heading_rate_rad_s"]
            ),
            "entries[locomotion_mode].type",
        ),
    ],
)
def test_registry_errors_name_the_bad_key(edit, key):
    slots, registry = _mutated(registry_edit=edit)
    with pytest.raises(SchemaError) as info:
        parse_spec(slots, SLOTS, registry, REGISTRY)
    assert info.value.key == key and info.value.source == str(REGISTRY)


def test_load_spec_from_files(tmp_path):
    slots, registry = _mutated(slots_edit=lambda s: _field(s, "pelvis_tilt").update(unit=""))
    (tmp_path / "slots.yaml").write_text(yaml.safe_dump(slots))
    (tmp_path / "reg.yaml").write_text(yaml.safe_dump(registry))
    with pytest.raises(SchemaError, match=r"slots.yaml: key 'fields\[pelvis_tilt\].unit'"):
        load_spec(tmp_path / "slots.yaml", tmp_path / "reg.yaml")


def test_a_field_the_labeller_cannot_derive_is_a_schema_error():
    def rename(s):
        _field(s, "pelvis_tilt")["name"] = "pelvis_wobble"

    slots, registry = _mutated(slots_edit=rename)
    spec = parse_spec(slots, SLOTS, registry, REGISTRY)
    with pytest.raises(SchemaError) as info:
        check_spec_supported(spec)
    assert info.value.key == "fields[pelvis_wobble]"
