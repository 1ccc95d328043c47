"""LeRobot's ``action``: the manipulation stream, then the UWBC slots (all, or one controller's with
``--action-profile``), 0 where invalid, per-column validity in ``label.action_valid``, names and statistics that
follow the columns."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.dataset.helpers import episodes
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.publishing import publish
from wbdata.uwbc.profiles import load_profile


def _expected(ep, slots):
    values = np.concatenate([ep.labels.manipulation, ep.labels.uwbc[:, slots]], axis=1)
    valid = np.concatenate([ep.labels.manipulation_valid, ep.labels.uwbc_valid[:, slots]], axis=1)
    return np.where(valid, values, 0).astype(np.float32), valid


def test_action_is_manipulation_then_every_uwbc_slot_zero_where_invalid(tmp_path):
    eps = episodes(2, 80)
    version = publish("g1", "1.0.0", eps, tmp_path / "reg")
    reader = version.reader()
    cols = reader.read_all(["action", "label.action_valid", "action.manipulation", "action.uwbc", "episode_index"])
    slots = list(range(56))
    for i, ep in enumerate(eps):
        rows = cols["episode_index"] == i
        values, valid = _expected(ep, slots)
        np.testing.assert_array_equal(cols["action"][rows], values)
        np.testing.assert_array_equal(cols["label.action_valid"][rows], valid)
    assert not cols["label.action_valid"].all()  # the sample labels have invalid entries: they read 0
    assert (cols["action"][~cols["label.action_valid"]] == 0).all()
    names = reader.features["action"]["names"]
    assert names == reader.features["action.manipulation"]["names"] + reader.features["action.uwbc"]["names"]
    assert reader.features["label.action_valid"]["names"] == names
    # statistics over each column's valid frames only, like action.uwbc's
    st = reader.stats["action"]
    m = len(reader.features["action.manipulation"]["names"])
    np.testing.assert_allclose(st["mean"][m:], reader.stats["action.uwbc"]["mean"], rtol=1e-6, atol=1e-7)
    meta = json.loads((version.path / "meta" / "uwbc.json").read_text())["action"]
    assert meta["profile"] is None and meta["uwbc_slots"] == slots and meta["manipulation_columns"] == m


def test_action_profile_keeps_only_its_consumed_slots(tmp_path):
    eps = episodes(2, 80)
    slots = [int(i) for i in np.flatnonzero(load_profile("amo").consumed)]
    version = publish("g1", "1.0.0", eps, tmp_path / "reg", action_profile="amo")
    reader = version.reader()
    uwbc_meta = json.loads((version.path / "meta" / "uwbc.json").read_text())
    assert uwbc_meta["target_profile"] == "amo"  # the action profile's own residual derivation
    assert uwbc_meta["action"]["profile"] == "amo" and uwbc_meta["action"]["uwbc_slots"] == slots
    m = len(reader.features["action.manipulation"]["names"])
    names = reader.features["action"]["names"]
    assert names[m:] == [uwbc_meta["slot_names"][i] for i in slots]
    cols = reader.read_all(["action", "label.action_valid", "episode_index"])
    for i, ep in enumerate(eps):
        published = ep.labels.for_dataset(tuple(sorted(ep.labels.masks)), "amo")
        want, valid = _expected(type(ep)(ep.episode_id, ep.motion, published), slots)
        rows = cols["episode_index"] == i
        np.testing.assert_array_equal(cols["action"][rows], want)
        np.testing.assert_array_equal(cols["label.action_valid"][rows], valid)
    # the binary residual slot keeps identity statistics (not normalised), as in action.uwbc
    comps = uwbc_meta["normalization"]["features"]["action"]["components"]
    turning = names.index("turning_flag")
    assert comps[turning]["normalize"] is False and reader.stats["action"]["std"][turning] == 1.0


def test_action_profile_errors_name_the_profile(tmp_path):
    eps = episodes(1)
    with pytest.raises(DatasetError, match="action profile 'amo' and target profile 'sonic' differ"):
        publish("g1", "1.0.0", eps, tmp_path / "reg", action_profile="amo", target_profile="sonic")
    with pytest.raises(DatasetError, match="action profile 'amo' is not one of the profiles \\(sonic\\)"):
        publish("g1", "1.0.0", eps, tmp_path / "reg", action_profile="amo", profiles=["sonic"])
    with pytest.raises(DatasetError, match="action profile: .*nosuch"):
        publish("g1", "1.0.0", eps, tmp_path / "reg", action_profile="nosuch")
    assert not (tmp_path / "reg" / "g1" / "1.0.0").exists()


def test_publish_cli_action_profile(tmp_path):
    """``wbdata publish --action-profile``: the flag reaches the writer; a conflicting target is one error line."""
    from click.testing import CliRunner

    from pipelines.ingest import ingest_paths
    from pipelines.label import label_workspace
    from tests.dataset.test_workspace_lineage import _csv_config, robot_csv
    from wbdata.cli import cli
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp_path / "ws")
    assert [r.status for r in ingest_paths(ws, [robot_csv(tmp_path / "a.csv")], _csv_config(), jobs=1)] == ["accepted"]
    assert [r.status for r in label_workspace(ws, ["amo", "sonic"], jobs=1)] == ["labelled"]
    args = ["publish", "--ws", str(ws.root), "--name", "w", "--version", "1.0.0", "--root", str(tmp_path / "reg")]
    bad = CliRunner().invoke(cli, [*args, "--action-profile", "sonic", "--target-profile", "amo"])
    assert bad.exit_code == 1 and "action profile 'sonic' and target profile 'amo' differ" in bad.output
    ok = CliRunner().invoke(cli, [*args, "--action-profile", "sonic", "--json"])
    assert ok.exit_code == 0, ok.output
    info = json.loads((tmp_path / "reg" / "w" / "1.0.0" / "meta" / "info.json").read_text())
    consumed = int(np.count_nonzero(load_profile("sonic").consumed))
    assert info["features"]["action"]["shape"] == [info["features"]["action.manipulation"]["shape"][0] + consumed]


def test_one_dataset_has_one_action_layout():
    import dataclasses

    from tests.dataset.helpers import episode
    from wbdata.dataset.columns import resolve_schema
    from wbdata.dataset.errors import EpisodeInputError
    from wbdata.dataset.feature_spec import load_feature_spec

    first = dataclasses.replace(episode(0), action_slots=(0, 1, 46))
    schema = resolve_schema(load_feature_spec(), first)
    assert schema.feature("action").width == schema.feature("action.manipulation").width + 3
    with pytest.raises(DatasetError, match="episode 'capture0001/0': action carries UWBC slots .*one action layout"):
        schema.columns(episode(1))
    with pytest.raises(EpisodeInputError, match="action_slots: expected distinct ascending UWBC slots in \\[0, 56\\)"):
        dataclasses.replace(episode(2), action_slots=(3, 1))
