"""Episode inputs: from objects in memory (``(motion, labels)``), from the files the real labeller wrote, explicit
episode directories, and errors that name the file and key."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.dataset.helpers import labels_for, robot_motion
from wbdata.dataset.episode import EpisodeInput, episode_files, episode_inputs, episodes_from_dir, load_episode
from wbdata.dataset.errors import EpisodeInputError
from wbdata.io import save_npz_atomic, sha256_file


def _real_label_file(path, motion):
    """A label file written by the UWBC labeller itself (wbdata.uwbc), no gate."""
    from wbdata.uwbc.labels import label_motion
    from wbdata.uwbc.profiles import load_profiles

    labels = label_motion(motion, load_profiles(["sonic", "amo"]))
    labels.save(path)
    return labels


def test_reads_the_labellers_file(tmp_path):
    motion = robot_motion(80, seed=1)
    motion.save(tmp_path / "walk.npz")
    labels = _real_label_file(tmp_path / "walk.labels.npz", motion)
    ep = load_episode(tmp_path / "walk.npz", tmp_path / "walk.labels.npz", task="walk forward")
    np.testing.assert_array_equal(ep.labels.uwbc, labels.uwbc)
    np.testing.assert_array_equal(ep.labels.uwbc_valid, labels.uwbc_valid)
    assert set(ep.labels.masks) == {"sonic", "amo"}
    np.testing.assert_array_equal(ep.labels.masks["amo"], labels.masks["amo"])
    assert ep.labels.manipulation_names == labels.manipulation_names
    assert not ep.labels.gate_valid.any() and not ep.labels.gate_parts  # no gate map: gate NaN, not valid
    assert ep.labels.meta["spec"] == "uwbc-1" and ep.labels.fps == motion.fps
    assert ep.lineage["files"]["labels"]["sha256"] == sha256_file(tmp_path / "walk.labels.npz")
    assert ep.episode_id == "walk" and ep.task == "walk forward"


def test_publishes_real_labels(tmp_path):
    from wbdata.dataset.publishing import publish

    for i in range(2):
        motion = robot_motion(60 + i, seed=i)
        motion.save(tmp_path / "in" / f"clip{i}.npz")
        _real_label_file(tmp_path / "in" / f"clip{i}.labels.npz", motion)
    (tmp_path / "in" / "clip1.episode.json").write_text(json.dumps({"task": "pick the box", "source_format": "bvh"}))
    v = publish("real", "1.0.0", episodes_from_dir(tmp_path / "in", task="walk"), tmp_path / "reg")
    reader = v.reader()
    assert reader.tasks == ["walk", "pick the box"] and reader.num_frames == 121
    uwbc = reader.meta_json("meta/uwbc.json")
    assert uwbc["residual_source"] and uwbc["labels"]["smoothing"] == "none"
    assert "label.gate_g_arm" not in reader.features


def test_episode_dir_layout(tmp_path):
    motion = robot_motion(40, seed=2)
    motion.save(tmp_path / "a.robot.npz")
    arrays = _arrays(labels_for(motion, 2))
    save_npz_atomic(tmp_path / "a.labels.npz", arrays, {})
    (tmp_path / "a.episode.json").write_text(json.dumps({"episode_id": "cap/7", "lineage": {"licence": "CC0"}}))
    assert [t[0].name for t in episode_files(tmp_path)] == ["a.robot.npz"]
    (ep,) = list(episodes_from_dir(tmp_path, task="t"))
    assert ep.episode_id == "cap/7" and ep.lineage["licence"] == "CC0" and ep.task == "t"
    np.testing.assert_array_equal(ep.labels.gate_parts["c_ref_arm"], arrays["gate_c_ref_arm"].astype(np.float32))
    save_npz_atomic(tmp_path / "b.labels.npz", arrays, {})
    with pytest.raises(EpisodeInputError, match="b.labels.npz: no robot motion beside it"):
        episode_files(tmp_path)
    (tmp_path / "a.episode.json").write_text(json.dumps({"instruction": "x"}))
    (tmp_path / "b.labels.npz").unlink()
    with pytest.raises(EpisodeInputError, match="a.episode.json: key 'instruction': unknown"):
        list(episodes_from_dir(tmp_path))
    with pytest.raises(EpisodeInputError, match="no episode files"):
        (tmp_path / "empty").mkdir()
        episode_files(tmp_path / "empty")


def _arrays(labels):
    arrays = {
        "uwbc": labels.uwbc,
        "uwbc_valid": labels.uwbc_valid,
        "manipulation": labels.manipulation,
        "manipulation_names": np.array(labels.manipulation_names),
        "gate": labels.gate,
        "fps": np.array(labels.fps),
        "slot_names": np.array(labels.slot_names),
    }
    arrays.update({f"mask_{k}": v for k, v in labels.masks.items()})
    arrays.update({f"gate_{k}": v for k, v in labels.gate_parts.items()})
    return arrays


def test_label_file_errors_name_file_and_key(tmp_path):
    motion = robot_motion(30, seed=3)
    motion.save(tmp_path / "x.npz")
    arrays = _arrays(labels_for(motion, 3))
    for key, value, message in [
        ("uwbc", None, "key 'uwbc': missing"),
        ("uwbc_valid", np.zeros((30, 55), bool), r"key 'uwbc_valid': expected shape \(30, 56\)"),
        ("mask_sonic", np.zeros(56), "key 'mask_sonic': expected dtype kind 'b'"),
        ("manipulation_names", np.array(["a"]), "key 'manipulation_names': 1 names for 28 columns"),
        ("gate_c_arm", np.zeros((30, 3)), r"key 'gate_c_arm': expected shape \(30, 2\)"),
    ]:
        bad = dict(arrays)
        if value is None:
            bad.pop(key)
        else:
            bad[key] = value
        save_npz_atomic(tmp_path / "x.labels.npz", bad, {})
        with pytest.raises(EpisodeInputError, match=f"x.labels.npz: {message}"):
            load_episode(tmp_path / "x.npz", tmp_path / "x.labels.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(EpisodeInputError, match="junk.npz: cannot read as a label npz"):
        load_episode(tmp_path / "x.npz", tmp_path / "junk.npz")
    with pytest.raises(EpisodeInputError, match="junk.npz: cannot read as a RobotMotion"):
        load_episode(tmp_path / "junk.npz", tmp_path / "x.labels.npz")


def test_episode_input_checks_frames_and_rate():
    motion = robot_motion(30, seed=4)
    with pytest.raises(EpisodeInputError, match="episode 'e': the labels have 31 frames, the motion 30"):
        EpisodeInput("e", motion, labels_for(robot_motion(31, seed=4), 4))
    with pytest.raises(EpisodeInputError, match="labels at 25 fps, motion at 50 fps"):
        EpisodeInput("e", motion, labels_for(robot_motion(30, seed=4, fps=25.0), 4))
    with pytest.raises(EpisodeInputError, match="JSON-able"):
        EpisodeInput("e", motion, labels_for(motion, 4), lineage={"x": object()})


def test_lineage_hashes_exactly_the_bytes_parsed_even_if_the_files_are_rewritten_meanwhile(tmp_path, monkeypatch):
    """Both files are rewritten with other episodes right after the robot file is parsed (the moment a separate
    hash-then-read would see the new bytes): the episode holds the first content and its lineage names that
    content's sha256, never a mixture."""
    from wbdata.motion import RobotMotion

    robot, label = tmp_path / "walk.npz", tmp_path / "walk.labels.npz"
    first = robot_motion(70, seed=1)
    first.save(robot)
    first_labels = _real_label_file(label, first)
    first_sha = {"robot_motion": sha256_file(robot), "labels": sha256_file(label)}
    other = robot_motion(90, seed=2)
    other.save(tmp_path / "other.npz")
    _real_label_file(tmp_path / "other.labels.npz", other)
    real_load = RobotMotion.load.__func__

    def load_then_rewrite(cls, *args, **kwargs):
        motion = real_load(cls, *args, **kwargs)
        (tmp_path / "other.npz").replace(robot)
        (tmp_path / "other.labels.npz").replace(label)
        return motion

    monkeypatch.setattr(RobotMotion, "load", classmethod(load_then_rewrite))
    ep = load_episode(robot, label)
    assert sha256_file(robot) != first_sha["robot_motion"] and sha256_file(label) != first_sha["labels"]
    assert {k: v["sha256"] for k, v in ep.lineage["files"].items()} == first_sha
    assert ep.motion.num_frames == 70 and ep.labels.num_frames == 70
    np.testing.assert_array_equal(ep.motion.joint_pos_rad, first.joint_pos_rad)
    np.testing.assert_array_equal(ep.labels.uwbc, first_labels.uwbc)


def test_publishes_motion_and_labels_from_memory(tmp_path):
    """(RobotMotion, Labels) pairs publish as they are, no file on disk: the LabelResult of wbdata.api.label is one;
    a task may come third."""
    from wbdata import api

    first = api.label(robot_motion(60, seed=5, fps=50.0), "sonic,amo", gate=False)
    second = robot_motion(70, seed=6)
    v = api.publish(
        [first, (second, labels_for(second, 6, gate_parts=False), "wave")],
        name="mem",
        version="1.0.0",
        root=tmp_path / "reg",
    )
    reader = v.reader()
    assert reader.num_frames == 130 and reader.tasks[-1] == "wave"
    lineage = reader.meta_json("meta/lineage.json")
    assert [e["episode_id"] for e in lineage["episodes"]] == ["episode-000000", "episode-000001"]
    with pytest.raises(EpisodeInputError, match="episode 0: expected an EpisodeInput or a .RobotMotion, Labels"):
        list(episode_inputs([first.labels]))
    with pytest.raises(EpisodeInputError, match="labelled at 50 fps, not --fps 25"):
        api.publish([first], name="mem", version="1.0.1", root=tmp_path / "reg", fps=25.0)
