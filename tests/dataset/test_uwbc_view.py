"""A controller's UWBC target and mask read back from a published version, whatever the profile order.

Two workspaces ingest the same robot motion (walking 0.07 m/s while turning at 0.15 rad/s: GEAR WBC calls it
turning in place, AMO, whose yaw threshold is 0.2 rad/s, does not) and label it with ``--profiles amo,gear_wbc`` and ``gear_wbc,amo``: both publish byte-identical data
files, and ``uwbc_for_profile`` gives each controller exactly the labeller's own vector.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from tests.dataset.test_workspace import CSV_FPS
from wbdata.commands.dataset import publish
from wbdata.commands.uwbc import label_uwbc
from wbdata.dataset.registry import open_version


def turning_csv(path, num_frames=90, speed_m_s=0.07, yaw_rate_rad_s=0.15):
    """A robot CSV (x y z qx qy qz qw + 29 joints) creeping forward while turning."""
    t = np.arange(num_frames) / CSV_FPS
    yaw = yaw_rate_rad_s * t
    rows = np.zeros((num_frames, 36))
    rows[:, 0], rows[:, 1] = speed_m_s * t, 0.0
    rows[:, 2] = 0.78
    rows[:, 5], rows[:, 6] = np.sin(yaw / 2), np.cos(yaw / 2)  # qz, qw
    rows[:, 7:] = 0.1 * np.sin(t[:, None] + np.arange(29))
    np.savetxt(path, rows, delimiter=",")
    return path


def _labelled_ws(tmp, order: str):
    from pipelines.ingest import ingest_paths
    from wbdata.capture.config import IngestConfig
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp / f"ws-{order.replace(',', '-')}")
    config = IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS)
    csv = turning_csv(tmp / "slow.csv")
    assert [r.status for r in ingest_paths(ws, [csv], config, jobs=1, instruction="walk slowly")] == ["accepted"]
    out = CliRunner().invoke(
        label_uwbc, ["--ws", str(ws.root), "--profiles", order, "--no-gate"], catch_exceptions=False
    )
    assert out.exit_code == 0, out.output
    return ws


def _publish(ws, root, version, *extra):
    out = CliRunner().invoke(
        publish,
        ["--ws", str(ws.root), "--name", "slow", "--version", version, "--root", str(root), "--parent", "none", *extra],
        catch_exceptions=False,
    )
    assert out.exit_code == 0, out.output
    return open_version(f"slow@{version}", root)


@pytest.fixture(scope="module")
def published(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("order")
    first, second = _labelled_ws(tmp, "amo,gear_wbc"), _labelled_ws(tmp, "gear_wbc,amo")
    return tmp, first, _publish(first, tmp / "reg1", "1.0.0"), _publish(second, tmp / "reg2", "1.0.0")


def _data_files(version):
    return sorted(p.relative_to(version.path) for p in version.path.glob("data/**/*.parquet"))


def test_profile_order_publishes_byte_identical_data(published):
    _, _, a, b = published
    assert _data_files(a) == _data_files(b) and _data_files(a)
    for rel in _data_files(a):
        assert (a.path / rel).read_bytes() == (b.path / rel).read_bytes(), rel
    assert a.reader().meta_json("meta/uwbc.json")["profiles"] == b.reader().meta_json("meta/uwbc.json")["profiles"]


def test_the_residual_thresholds_really_disagree_on_this_walk(published):
    """Guard: the test above means something only if the two profiles derive the residual slots differently."""
    _, _, a, _ = published
    reader = a.reader()
    amo, _, _ = reader.uwbc_for_profile("amo", 0)
    gear, _, _ = reader.uwbc_for_profile("gear_wbc", 0)
    assert (gear[:, 46] == 1).mean() > 0.9 and (amo[:, 46] == 0).all()


def test_each_controller_gets_the_labellers_own_vector(published):
    from wbdata.dataset.workspace import plan_workspace_episodes
    from wbdata.labels import Labels

    _, ws, version, _ = published
    labels = Labels.load(plan_workspace_episodes(ws)[0][0].label_path)
    reader = version.reader()
    meta = reader.meta_json("meta/uwbc.json")
    assert meta["target_profile"] == "amo" and meta["residuals_feature"] == "label.uwbc_residuals"
    names = reader.features["label.uwbc_residuals"]["names"]
    assert names[0] == "amo.turning_flag" and names[10] == "gear_wbc.turning_flag" and len(names) == 20
    for profile in ("amo", "gear_wbc"):
        values, valid, mask = reader.uwbc_for_profile(profile, 0)
        want, want_valid = labels.uwbc_for(profile)
        np.testing.assert_array_equal(values, want)
        np.testing.assert_array_equal(valid, want_valid)
        np.testing.assert_array_equal(mask, labels.masks[profile])


def test_an_explicit_target_profile_fills_action_uwbc(published):
    tmp, ws, default, _ = published
    gear = _publish(ws, tmp / "reg3", "1.0.0", "--target-profile", "gear_wbc")
    assert gear.reader().meta_json("meta/uwbc.json")["target_profile"] == "gear_wbc"
    action = gear.reader().episode(0, ["action.uwbc"])["action.uwbc"]
    want, _, _ = default.reader().uwbc_for_profile("gear_wbc", 0)
    np.testing.assert_array_equal(action, want)
    out = CliRunner().invoke(
        publish,
        [
            "--ws",
            str(ws.root),
            "--name",
            "slow",
            "--version",
            "2.0.0",
            "--root",
            str(tmp / "reg3"),
            "--target-profile",
            "sonic",
        ],
    )
    assert out.exit_code == 1 and "target profile 'sonic'" in out.output and "Traceback" not in out.output


def test_labels_of_another_spec_revision_are_refused(tmp_path):
    import dataclasses

    from tests.dataset.helpers import episode
    from wbdata.dataset.errors import DatasetError
    from wbdata.dataset.feature_spec import load_feature_spec
    from wbdata.dataset.writer import write_dataset

    ep = episode(0)
    old = dataclasses.replace(ep.labels, meta={**dict(ep.labels.meta), "spec_hash": "0" * 64, "spec_revision": 1})
    with pytest.raises(DatasetError, match=r"labelled under uwbc-1 revision 1 .*label it again"):
        write_dataset(tmp_path / "ds", [dataclasses.replace(ep, labels=old)], load_feature_spec())
