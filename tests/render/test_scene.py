"""The scene contract: props placed in the motion's start frame, and errors that name the file and key."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from wbdata.errors import SchemaError
from wbdata.render.renderer import RobotViewRenderer
from wbdata.render.scene import PREFIX, load_scene, place_props, start_frame
from wbdata.robot.description import g1

from .conftest import default_scene_data, standing_motion, write_yaml


def test_motion_start_props_follow_the_first_frame_heading_and_world_props_stay():
    motion = standing_motion(num_frames=2, yaw_rad=np.pi / 2)
    motion = motion.replace(root_pos_world_m=motion.root_pos_world_m + [2.0, 3.0, 0.0])
    origin, quat = start_frame(motion)
    np.testing.assert_allclose(origin, [2.1, 2.8, 0.0])
    np.testing.assert_allclose(quat, [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)], atol=1e-12)
    with RobotViewRenderer(width=32, height=32) as renderer:
        model = renderer.build_spec(g1()).compile()
    data = mujoco.MjData(model)
    scene = load_scene()
    place_props(model, data, scene, motion)
    table = next(p for p in scene.props if p.name == "table")
    assert table.frame == "motion_start" and table.pos_m == [1.2, 0.0, 0.37]
    mocap = model.body(PREFIX + "table").mocapid[0]
    np.testing.assert_allclose(data.mocap_pos[mocap], [2.1, 2.8 + 1.2, 0.37], atol=1e-12)  # 1.2 m ahead = +y


def test_bad_scene_entries_name_the_key(tmp_path):
    data = default_scene_data()
    data["props"][0]["size_m"] = [0.6, 1.2]
    with pytest.raises(SchemaError, match=r"key 'props\[0\]': .*size_m of a box has 3 numbers, found 2"):
        load_scene(write_yaml(tmp_path / "a.yaml", data))
    data = default_scene_data()
    data["lights"][0]["dir"] = [0.0, 0.0, 0.0]
    with pytest.raises(SchemaError, match=r"key 'lights\[0\]\.dir'"):
        load_scene(write_yaml(tmp_path / "b.yaml", data))
    data = default_scene_data()
    data["ground"]["rgb1"] = [1.2, 0.0, 0.0]
    with pytest.raises(SchemaError, match=r"key 'ground\.rgb1\[0\]'"):
        load_scene(write_yaml(tmp_path / "c.yaml", data))
