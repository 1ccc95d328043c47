"""``wbdata render FILE -o OUT_DIR``: decodable videos of the requested size, rate and frame count, one per camera;
bad requests are one error line and leave nothing behind."""

from __future__ import annotations

import json

import av
from click.testing import CliRunner

from wbdata.cli import cli
from wbdata.sample_data import sample_capture_path

from .conftest import standing_motion


def _decoded(path):
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
        return stream.codec_context.name, stream.pix_fmt, float(stream.average_rate), frames


def test_render_writes_one_decodable_video_per_camera(tmp_path):
    motion_path = tmp_path / "robot.npz"
    standing_motion(num_frames=10, yaw_rad=[0.1 * i for i in range(10)], fps=30.0).save(motion_path)
    out = tmp_path / "views"
    args = ["render", str(motion_path), "-o", str(out), "--cameras", "head,left_wrist", "--size", "64x48"]
    result = CliRunner().invoke(cli, [*args, "--fps", "15", "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["frames"] == 5 and summary["fps"] == 15.0 and summary["gl_platform"] in ("egl", "osmesa")
    assert sorted(p.name for p in out.iterdir()) == ["head.mp4", "left_wrist.mp4"]  # no temporary file left
    for camera in ("head", "left_wrist"):
        codec, pix_fmt, rate, frames = _decoded(out / f"{camera}.mp4")
        assert (codec, pix_fmt, rate) == ("h264", "yuv420p", 15.0)  # the recorded PICO video's encoding
        assert len(frames) == 5 and all(f.shape == (48, 64, 3) for f in frames)
    # The robot turns: the head view changes from the first frame to the last.
    frames = _decoded(out / "head.mp4")[3]
    assert abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 3
    text = CliRunner().invoke(cli, args)
    assert text.exit_code == 0 and "backend  " in text.output and "10 frames, 30 fps, 64x48" in text.output


def test_help_names_the_backend():
    result = CliRunner().invoke(cli, ["render", "--help"])
    assert result.exit_code == 0 and "Rendering backend" in result.output
    assert "EGL" in result.output or "OSMesa" in result.output


def test_bad_requests_exit_1_or_2_and_write_nothing(tmp_path):
    motion_path = tmp_path / "robot.npz"
    standing_motion(num_frames=4).save(motion_path)
    out = tmp_path / "views"
    result = CliRunner().invoke(cli, ["render", str(motion_path), "-o", str(out), "--cameras", "head,nose"])
    assert result.exit_code == 1
    assert "error: unknown camera 'nose'" in result.output and "Traceback" not in result.output
    assert not out.exists() or not list(out.iterdir())
    result = CliRunner().invoke(cli, ["render", str(motion_path), "-o", str(out), "--size", "65x48"])
    assert result.exit_code == 2 and "width and height must be even" in result.output
    result = CliRunner().invoke(cli, ["render", str(sample_capture_path()), "-o", str(out)])
    assert result.exit_code == 1 and "retarget it first" in result.output


def test_rig_and_scene_by_packaged_name_or_by_a_path_relative_to_the_working_directory(tmp_path, monkeypatch):
    from wbdata.render.rig import load_rig
    from wbdata.render.scene import load_scene

    assert load_rig("g1_d435i").rig.name == "g1_d435i" and load_scene("default").name == "default"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "my_rig.yaml").write_text(load_rig().path.read_text(encoding="utf-8"), encoding="utf-8")
    standing_motion(num_frames=2).save(tmp_path / "robot.npz")
    args = ["render", "robot.npz", "-o", "views", "--size", "32x32", "--cameras", "head", "--json"]
    result = CliRunner().invoke(cli, [*args, "--rig", "my_rig.yaml", "--scene", "default"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output.strip().splitlines()[-1])["rig_path"] == str(tmp_path / "my_rig.yaml")
    result = CliRunner().invoke(cli, [*args, "--scene", "no_such_scene"])
    assert result.exit_code == 1 and "no_such_scene.yaml: key '<file>': file not found" in result.output
