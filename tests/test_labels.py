"""The one labels type (wbdata/labels.py): validated on construction, immutable, saved and read back exactly as the
label file contract (schemas/labels/uwbc_labels.yaml) says, errors naming the source and the key; and
``wbdata.api.label`` (the motion at the label rate and its labels)."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from tests.uwbc.helpers import random_joint_motion, walk
from wbdata.errors import LabelValidationError
from wbdata.io import load_npz_safe, save_npz_atomic
from wbdata.labels import LabelResult, Labels, is_label_file, label_file_contract
from wbdata.uwbc.gate_map import GateParams, build_gate_map
from wbdata.uwbc.labels import label_motion
from wbdata.uwbc.profiles import load_profiles


@pytest.fixture(scope="module")
def gated():
    """Labels of a 30-frame motion with a (small) gate map: every key of the contract is written."""
    params = GateParams.defaults().with_overrides(num_samples=3000, voxel_size_m=0.1)
    motion = random_joint_motion(num_frames=30, seed=2)
    return label_motion(motion, load_profiles("sonic,amo"), gate_map=build_gate_map(params), gate_params=params)


def _members(path):
    """Name -> bytes of each npz member, in file order (the zip timestamps left out)."""
    with zipfile.ZipFile(path) as z:
        return [(info.filename, z.read(info.filename)) for info in z.infolist()]


def test_round_trip_is_exact_and_a_second_save_writes_the_same_bytes(tmp_path, gated):
    gated.save(tmp_path / "a.npz")
    back = Labels.load(tmp_path / "a.npz")
    for name in ("uwbc", "uwbc_valid", "manipulation", "manipulation_valid", "gate", "gate_valid"):
        np.testing.assert_array_equal(getattr(back, name), getattr(gated, name))
        assert getattr(back, name).dtype == getattr(gated, name).dtype
    assert back.profiles == gated.profiles == ("amo", "sonic")
    for p in back.profiles:
        np.testing.assert_array_equal(back.masks[p], gated.masks[p])
        np.testing.assert_array_equal(back.uwbc_for(p)[0], gated.uwbc_for(p)[0])
    assert (
        set(back.gate_parts)
        == set(gated.gate_parts)
        == {"g_arm", "c_arm", "c_ref_arm", "direction_torso", "direction_valid"}
    )
    np.testing.assert_array_equal(back.gate_parts["c_ref_arm"], gated.gate_parts["c_ref_arm"])
    assert back.manipulation_names == gated.manipulation_names and back.slot_names == gated.slot_names
    assert back.fps == 50.0 and back.has_gate and back.meta["smoothing"] == "none"
    assert back.residual_source == gated.residual_source and back.hand_model == gated.hand_model == ""
    assert back.source == str(tmp_path / "a.npz")
    back.save(tmp_path / "b.npz")
    assert _members(tmp_path / "a.npz") == _members(tmp_path / "b.npz")
    with np.load(tmp_path / "a.npz", allow_pickle=False) as data:  # loads without pickle
        assert data["uwbc"].dtype == np.float32


def test_written_keys_are_the_contract_in_its_order(tmp_path, gated):
    contract = label_file_contract()
    gated.save(tmp_path / "a.npz")
    arrays, meta = load_npz_safe(tmp_path / "a.npz")
    assert meta["format"] == contract.format == "wbdata.uwbc_labels/2"
    assert list(arrays) == contract.write_order(("amo", "sonic"))  # every key: a gated file has them all
    dims = {"T": 30, "D": 56, "M": 14, "R": 10}
    for key, value in arrays.items():
        spec = contract.key(key)
        assert value.shape == tuple(d if isinstance(d, int) else dims[d] for d in spec.shape), key
        assert value.dtype.kind == {"float32": "f", "float64": "f", "bool": "b", "str": "U"}[spec.dtype], key
        assert spec.dtype == "str" or value.dtype == np.dtype(spec.dtype), key


def test_ungated_labels_write_a_nan_gate_and_no_parts(tmp_path):
    labels = label_motion(walk(num_frames=20), load_profiles("amo"))
    assert not labels.has_gate and not labels.gate_parts and labels.meta["gate"] is None
    labels.save(tmp_path / "l.npz")
    arrays, _ = load_npz_safe(tmp_path / "l.npz")
    assert np.isnan(arrays["gate"]).all() and not arrays["gate_valid"].any()
    assert not [k for k in arrays if k.startswith("gate_") and k != "gate_valid"]


def test_format_1_and_unformatted_files_read_other_formats_do_not(tmp_path, gated):
    gated.with_meta(format="wbdata.uwbc_labels/1").save(tmp_path / "v1.npz")
    assert Labels.load(tmp_path / "v1.npz").meta["format"] == "wbdata.uwbc_labels/1"
    assert is_label_file(tmp_path / "v1.npz")
    arrays, _ = gated.to_arrays()
    arrays["uwbc_names"] = arrays.pop("slot_names")
    save_npz_atomic(tmp_path / "bare.npz", arrays, {})
    bare = Labels.load(tmp_path / "bare.npz")  # another labeller's file: no metadata, the older slot-names key
    assert bare.slot_names == gated.slot_names and not is_label_file(tmp_path / "bare.npz")
    save_npz_atomic(tmp_path / "other.npz", {"x": np.zeros(3)}, {"format": "something/1"})
    with pytest.raises(LabelValidationError, match=r"other\.npz: not a UWBC label file \(format 'something/1'\)"):
        Labels.load(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(LabelValidationError, match=r"junk\.npz: cannot read as a label npz"):
        Labels.load(tmp_path / "junk.npz")
    with pytest.raises(LabelValidationError, match=r"junk\.npz: cannot read as a label npz"):
        Labels.load(tmp_path / "junk.npz", b"not a zip either")


def test_reads_from_bytes_like_from_the_path(tmp_path, gated):
    gated.save(tmp_path / "x.npz")
    from_bytes = Labels.load(tmp_path / "x.npz", (tmp_path / "x.npz").read_bytes())
    np.testing.assert_array_equal(from_bytes.uwbc, Labels.load(tmp_path / "x.npz").uwbc)
    assert from_bytes.source == str(tmp_path / "x.npz")


@pytest.mark.parametrize(
    "change, message",
    [
        ({"uwbc_valid": np.zeros((30, 55), bool)}, r"key 'uwbc_valid': expected shape \(30, 56\), found \(30, 55\)"),
        ({"masks": {"amo": np.zeros(56)}}, "key 'mask_amo': expected dtype kind 'b', found float64"),
        ({"manipulation_names": ("a",)}, "key 'manipulation_names': 1 names for 14 columns"),
        ({"gate": np.zeros(29, np.float32)}, r"key 'gate': expected shape \(30,\), found \(29,\)"),
        ({"gate_parts": {"c_arm": np.zeros((30, 3))}}, r"key 'gate_c_arm': expected shape \(30, 2\)"),
        ({"gate_parts": {"speed": np.zeros((30, 2))}}, "key 'gate_speed': unknown gate part"),
        ({"fps": 0.0}, "key 'fps': expected a positive rate"),
        ({"slot_names": ("a", "b")}, "key 'slot_names': 2 names for 56 slots"),
        ({"residuals_valid": {}}, "residuals and residuals_valid name different profiles"),
    ],
)
def test_bad_arrays_name_the_source_and_key(gated, change, message):
    with pytest.raises(LabelValidationError, match=f"<test labels>: {message}"):
        gated.replace(source="<test labels>", **change)


def test_missing_key_names_the_file(tmp_path, gated):
    arrays, meta = gated.to_arrays()
    del arrays["manipulation"]
    save_npz_atomic(tmp_path / "m.npz", arrays, meta)
    with pytest.raises(LabelValidationError, match=r"m\.npz: key 'manipulation': missing"):
        Labels.load(tmp_path / "m.npz")


def test_labels_are_immutable(gated):
    with pytest.raises(ValueError):
        gated.uwbc[0, 0] = 1.0
    with pytest.raises(TypeError):
        gated.masks["amo"] = np.zeros(56, bool)


def test_each_profile_gets_its_own_residuals_and_a_dataset_its_target(gated):
    start = 56 - gated.residual_width
    for p in ("amo", "sonic"):
        values, valid = gated.uwbc_for(p)
        np.testing.assert_array_equal(values[:, start:], gated.residuals[p])
        np.testing.assert_array_equal(valid[:, :start], gated.uwbc_valid[:, :start])
    published = gated.for_dataset(("sonic", "amo"), "sonic")
    np.testing.assert_array_equal(published.uwbc, gated.uwbc_for("sonic")[0])
    assert published.meta["target_profile"] == "sonic" and published.profiles == ("amo", "sonic")
    assert gated.profile_residuals[0].shape == (30, 20)
    active = gated.active_slots()
    assert "base_lin_vel.x" in active["amo"] and "lower_q.left_knee_joint" not in active["amo"]  # AMO: no joints
    assert active["sonic"] == [gated.slot_names[i] for i in np.flatnonzero(gated.masks["sonic"])]
    with pytest.raises(LabelValidationError, match="no profile 'gear_wbc' in these labels"):
        gated.uwbc_for("gear_wbc")
    with pytest.raises(LabelValidationError, match="no mask for profile 'gear_wbc'"):
        gated.for_dataset(("amo", "gear_wbc"), "amo")
    with pytest.raises(LabelValidationError, match="target profile 'sonic' is not one of"):
        gated.for_dataset(("amo",), "sonic")


def test_api_label_resamples_to_the_label_rate_and_records_the_ranges():
    from wbdata import api

    motion = walk(num_frames=101, speed_m_s=0.4, travel_dir_rad=0.0, heading_rad=0.0, fps=100.0)
    result = api.label(motion, "sonic,amo", gate=False)
    assert isinstance(result, LabelResult) and isinstance(result.labels, Labels)
    at_rate, labels = result
    assert at_rate.fps == labels.fps == 50.0 and at_rate.num_frames == labels.num_frames == 51
    values, valid = labels.uwbc_for("amo")
    np.testing.assert_allclose(values[valid[:, 0], 0], 0.4, atol=1e-5)  # base_lin_vel.x = the walking speed
    assert list(labels.meta["ranges"]) == ["amo", "sonic"]
    kept = api.label(motion, ["amo"], gate=False, fps="source")
    assert kept.motion is motion and kept.labels.fps == 100.0
