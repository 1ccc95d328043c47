"""The camera rig contract: loading, intrinsics at other sizes, and errors that name the file and key."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.errors import SchemaError
from wbdata.render.rig import CameraIntrinsics, check_rig_for, load_rig
from wbdata.robot.description import g1

from .conftest import default_rig_data, write_yaml


def test_packaged_rig_has_the_three_d435i_cameras_on_g1_frames():
    loaded = load_rig()
    assert loaded.rig.camera_names == ("head", "left_wrist", "right_wrist")
    assert loaded.rig.camera("head").mount.parent == "d435_link"  # the official G1 URDF's camera frame
    check_rig_for(loaded, g1())
    check_rig_for(loaded, g1("dex3"))
    fov_h, fov_v = loaded.rig.sensors["d435i_rgb"].intrinsics.fov_deg
    assert abs(fov_h - 69.0) < 1.0 and abs(fov_v - 42.0) < 1.0  # the D435i datasheet's RGB field of view


def test_scaled_intrinsics_cover_and_crop_the_centre():
    native = CameraIntrinsics(1920, 1080, 1400.0, 1400.0, 959.5, 539.5)
    square = native.scaled(224, 224)
    s = 224 / 1080
    assert square.fx_px == pytest.approx(1400.0 * s) and square.fy_px == pytest.approx(1400.0 * s)
    assert (square.cx_px, square.cy_px) == pytest.approx((111.5, 111.5))
    # Same aspect: a pure scale, and a point projects to the scaled pixel (continuous coordinates scale).
    wide = native.scaled(320, 180)
    point = np.array([[0.3, -0.1, -2.0]])
    assert wide.project(point)[0] + 0.5 == pytest.approx((native.project(point)[0] + 0.5) / 6)
    off = CameraIntrinsics(640, 480, 600.0, 600.0, 300.0, 250.0).scaled(320, 240)
    assert (off.cx_px, off.cy_px) == pytest.approx((149.75, 124.75))


def test_fov_that_disagrees_with_the_focal_length_names_the_key(tmp_path):
    data = default_rig_data()
    data["sensors"]["d435i_rgb"]["fov_deg"] = [90.0, 42.0]
    with pytest.raises(SchemaError, match=r"key 'sensors\.d435i_rgb': .*fov_deg horizontal 90"):
        load_rig(write_yaml(tmp_path / "rig.yaml", data))


def test_mount_on_an_unknown_frame_names_the_camera(tmp_path):
    data = default_rig_data()
    data["cameras"][1]["mount"]["parent"] = "left_antenna_link"
    loaded = load_rig(write_yaml(tmp_path / "rig.yaml", data))
    with pytest.raises(SchemaError, match=r"cameras\[left_wrist\]\.mount\.parent"):
        check_rig_for(loaded, g1())


def test_non_unit_mount_quaternion_and_unknown_sensor_are_refused(tmp_path):
    data = default_rig_data()
    data["cameras"][0]["mount"]["quat_wxyz"] = [1.0, 0.1, 0.0, 0.0]
    with pytest.raises(SchemaError, match=r"cameras\[0\]\.mount\.quat_wxyz"):
        load_rig(write_yaml(tmp_path / "a.yaml", data))
    data = default_rig_data()
    data["cameras"][2]["sensor"] = "d455"
    with pytest.raises(SchemaError, match="unknown sensor 'd455'"):
        load_rig(write_yaml(tmp_path / "b.yaml", data))
