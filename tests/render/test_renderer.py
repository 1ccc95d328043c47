"""RobotViewRenderer: the camera MuJoCo renders from is our FK's, pixels land where the intrinsics say, a turn
changes the view as it should, and frames stream at the requested rate."""

from __future__ import annotations

import types

import numpy as np
import pytest

from wbdata.io import save_npz_atomic
from wbdata.render.errors import RenderError
from wbdata.render.renderer import RobotViewRenderer
from wbdata.render.scene import load_object_track
from wbdata.rotations import quat_wxyz_to_matrix, rotation_angle_rad

from .conftest import default_rig_data, default_scene_data, standing_motion, write_yaml


def dark_scene(props: list[dict]) -> dict:
    """A black world lit only by a full-ambient headlight: a white prop renders white, everything else near black."""
    data = default_scene_data()
    data["quality"] = {"multisamples": 0, "shadow_map_px": 0, "shadow_extent_m": 4.0}
    data["sky"] = {"rgb_top": [0.0, 0.0, 0.0], "rgb_bottom": [0.0, 0.0, 0.0]}
    data["headlight"] = {"ambient": [1.0, 1.0, 1.0], "diffuse": [0.0, 0.0, 0.0], "specular": [0.0, 0.0, 0.0]}
    data["ground"].update(rgb1=[0.05, 0.05, 0.05], rgb2=[0.05, 0.05, 0.05], reflectance=0.0)
    data["lights"] = []
    data["props"] = props
    return data


def prop(name: str, pos_m, *, type_: str = "sphere", size_m=(0.005,), rgba=(1.0, 1.0, 1.0, 1.0)) -> dict:
    return {
        "name": name,
        "type": type_,
        "frame": "world",
        "size_m": [float(s) for s in size_m],
        "pos_m": [float(v) for v in pos_m],
        "quat_wxyz": [1.0, 0.0, 0.0, 0.0],
        "rgba": list(rgba),
    }


@pytest.fixture(scope="module")
def renderer():
    with RobotViewRenderer(width=96, height=64) as r:
        yield r


def test_render_streams_one_dict_of_images_per_frame_at_the_requested_rate(renderer):
    motion = standing_motion(num_frames=10, fps=30.0)
    frames = renderer.render(motion, ["head", "right_wrist"], fps=15.0)
    assert isinstance(frames, types.GeneratorType)  # nothing rendered until asked: a stream, not an episode
    images = list(frames)
    assert len(images) == 5  # 10 frames at 30 Hz span 0.3 s: 0, 1/15, ..., 4/15 s
    for frame in images:
        assert set(frame) == {"head", "right_wrist"}
        assert all(im.shape == (64, 96, 3) and im.dtype == np.uint8 and im.flags.c_contiguous for im in frame.values())
    assert renderer.info.gl.platform in ("egl", "osmesa") and renderer.info.gl.renderer
    with pytest.raises(RenderError, match="unknown camera 'nose'"):
        next(renderer.render(motion, ["nose"]))


@pytest.mark.parametrize("camera", ["head", "left_wrist", "right_wrist"])
def test_rendered_camera_pose_equals_our_forward_kinematics_of_its_mount(renderer, camera):
    motion = standing_motion(num_frames=4, yaw_rad=np.linspace(0.0, 2.0, 4), seed=3)
    pos_mj, quat_mj = renderer.mujoco_camera_pose_world(motion, camera)
    pos_fk, quat_fk = renderer.camera_pose_world(motion, camera)
    np.testing.assert_allclose(pos_mj, pos_fk, atol=1e-9)
    angle = rotation_angle_rad(quat_wxyz_to_matrix(quat_mj), quat_wxyz_to_matrix(quat_fk))
    assert np.max(angle) < 1e-7
    # The wrists move with the random joint angles: the check is not of one fixed pose.
    assert camera == "head" or np.ptp(pos_fk, axis=0).max() > 0.05


def _marker_centroid(image: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(image.min(axis=2) > 128)
    assert len(xs) > 3, "the marker is not in the image"
    return np.array([xs.mean(), ys.mean()])


@pytest.mark.parametrize(
    ("size", "principal_shift_px"),
    [((224, 224), (0.0, 0.0)), ((320, 176), (0.0, 0.0)), ((160, 120), (120.0, -60.0))],
    ids=["224x224", "320x176", "off-centre-principal-point"],
)
def test_marker_appears_at_the_pixel_the_intrinsics_predict(tmp_path, size, principal_shift_px):
    motion = standing_motion(num_frames=2, yaw_rad=0.7)
    rig_data = default_rig_data()
    sensor = rig_data["sensors"]["d435i_rgb"]
    sensor["cx_px"] += principal_shift_px[0]
    sensor["cy_px"] += principal_shift_px[1]
    rig_path = write_yaml(tmp_path / "rig.yaml", rig_data)
    with RobotViewRenderer(rig_path, width=size[0], height=size[1]) as probe:
        pos, quat = probe.camera_pose_world(motion, "head")
        intrinsics = probe.intrinsics("head")
    rot = quat_wxyz_to_matrix(quat[0])
    points_cam = np.array([[0.06, 0.03, -0.35], [-0.04, -0.05, -0.3]])  # in front of the camera, off its axis
    expected = intrinsics.project(points_cam)
    for i, point in enumerate(points_cam):  # one marker per scene, so each centroid is its own
        scene_path = write_yaml(tmp_path / f"scene{i}.yaml", dark_scene([prop("marker", pos[0] + rot @ point)]))
        with RobotViewRenderer(rig_path, scene_path, width=size[0], height=size[1]) as r:
            image = next(r.render(motion, ["head"]))["head"]
        assert np.linalg.norm(_marker_centroid(image) - expected[i]) < 2.0


def _colour_pixels(image: np.ndarray, channel: int) -> int:
    others = [c for c in range(3) if c != channel]
    return int(np.sum((image[..., channel] > 150) & (image[..., others].max(axis=2) < 90)))


def test_turning_90_degrees_turns_the_head_view(tmp_path):
    motion0 = standing_motion(num_frames=2, yaw_rad=0.0)
    root = motion0.root_pos_world_m[0]
    ahead, left = root + [1.2, 0.0, 0.0], root + [0.0, 1.2, 0.0]
    props = [
        prop("red", [ahead[0], ahead[1], 0.15], type_="box", size_m=(0.3, 0.3, 0.3), rgba=(0.9, 0.1, 0.1, 1.0)),
        prop("blue", [left[0], left[1], 0.15], type_="box", size_m=(0.3, 0.3, 0.3), rgba=(0.1, 0.1, 0.9, 1.0)),
    ]
    scene_path = write_yaml(tmp_path / "scene.yaml", dark_scene(props))
    with RobotViewRenderer(scene=scene_path, width=128, height=72) as r:
        facing_x = next(r.render(motion0, ["head"]))["head"]
        facing_y = next(r.render(standing_motion(num_frames=2, yaw_rad=np.pi / 2), ["head"]))["head"]
    assert _colour_pixels(facing_x, 0) > 200 and _colour_pixels(facing_x, 2) == 0  # the red box ahead
    assert _colour_pixels(facing_y, 2) > 200 and _colour_pixels(facing_y, 0) == 0  # turned left: the blue box
    assert np.abs(facing_x.astype(int) - facing_y.astype(int)).mean() > 5


def test_object_track_draws_the_tracked_object_and_must_cover_the_motion(tmp_path):
    motion = standing_motion(num_frames=6, fps=30.0)
    with RobotViewRenderer(width=96, height=64) as r:
        pos, quat = r.camera_pose_world(motion, "head")
        in_view = pos[0] + quat_wxyz_to_matrix(quat[0]) @ np.array([0.0, 0.0, -0.5])
        track = tmp_path / "track.npz"
        save_npz_atomic(
            track,
            {"pos_world_m": np.tile(in_view, (5, 1)), "quat_world_wxyz": np.tile([1.0, 0, 0, 0], (5, 1)), "fps": 20.0},
            {},
        )
        loaded = load_object_track(track)
        plain = next(r.render(motion, ["head"]))["head"]
        drawn = next(r.render(motion, ["head"], object_track=loaded))["head"]
        orange = lambda im: int(np.sum((im[..., 0] > 180) & (im[..., 1] > 70) & (im[..., 1] < 160) & (im[..., 2] < 80)))  # noqa: E731
        assert orange(drawn) > 20 + orange(plain)
        short = tmp_path / "short.npz"
        save_npz_atomic(
            short,
            {"pos_world_m": np.zeros((2, 3)), "quat_world_wxyz": np.tile([1.0, 0, 0, 0], (2, 1)), "fps": 20.0},
            {},
        )
        with pytest.raises(RenderError, match=r"motion: the object track covers 0\.050 s, the motion 0\.167 s"):
            next(r.render(motion, ["head"], object_track=load_object_track(short)))


def test_bad_object_track_names_file_and_key(tmp_path):
    path = tmp_path / "bad.npz"
    save_npz_atomic(path, {"pos_world_m": np.zeros((3, 3)), "quat_world_wxyz": np.zeros((3, 4)), "fps": 30.0}, {})
    with pytest.raises(RenderError, match=r"bad\.npz: key 'quat_world_wxyz': not a unit quaternion at sample 0"):
        load_object_track(path)


def test_interleaved_renderers_give_the_images_each_gives_alone(tmp_path):
    motion = standing_motion(num_frames=3, yaw_rad=np.linspace(0.0, 1.0, 3))
    other_scene = write_yaml(tmp_path / "scene.yaml", dark_scene([prop("ball", [1.0, 0.0, 0.5], size_m=(0.2,))]))
    with RobotViewRenderer(width=64, height=48) as a, RobotViewRenderer(scene=other_scene, width=96, height=64) as b:
        alone_a = [f["head"] for f in a.render(motion, ["head"])]
        alone_b = [f["head"] for f in b.render(motion, ["head"])]
        stream_a, stream_b = a.render(motion, ["head"]), b.render(motion, ["head"])
        for t in range(3):
            np.testing.assert_array_equal(next(stream_a)["head"], alone_a[t])
            np.testing.assert_array_equal(next(stream_b)["head"], alone_b[t])


@pytest.mark.needs_shared("robots/unitree_g1/meshes", what="official G1 meshes")
def test_official_meshes_draw_the_robot_with_its_visual_meshes(shared_dir):
    import mujoco

    from wbdata.robot.description import g1

    official = shared_dir / "robots" / "unitree_g1"
    motion = standing_motion(num_frames=2)
    with (
        RobotViewRenderer(width=64, height=48, official_dir=official) as meshes,
        RobotViewRenderer(width=64, height=48) as embedded,
    ):
        model = meshes.build_spec(g1()).compile()
        is_mesh = model.geom_type == mujoco.mjtGeom.mjGEOM_MESH
        assert is_mesh.sum() > 20 and not (is_mesh & (model.geom_contype != 0)).any()  # visual meshes only
        with_meshes = next(meshes.render(motion, ["head"]))["head"]
        without = next(embedded.render(motion, ["head"]))["head"]
        assert meshes.info.robot_meshes and not embedded.info.robot_meshes
    # The hands, in the lower half of the head view at the zero pose, are drawn from the meshes.
    assert np.abs(with_meshes[24:].astype(int) - without[24:].astype(int)).mean() > 3
