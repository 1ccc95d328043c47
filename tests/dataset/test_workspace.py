"""Publishing the labelled episodes of a workspace (ingest -> label stage -> publish), through the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from wbdata.commands.dataset import datasets, publish

CSV_FPS = 30.0


def robot_csv(path, num_frames=60, speed_m_s=0.4):
    """A robot CSV (x y z qx qy qz qw + 29 joints) walking along +x."""
    t = np.arange(num_frames) / CSV_FPS
    rows = np.zeros((num_frames, 36))
    rows[:, 0] = speed_m_s * t
    rows[:, 2] = 0.78
    rows[:, 6] = 1.0
    rows[:, 7:] = 0.2 * np.sin(t[:, None] + np.arange(29))
    np.savetxt(path, rows, delimiter=",")
    return path


def invoke(command, *args):
    return CliRunner().invoke(command, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def labelled_ws(tmp_path_factory):
    from pipelines.ingest import ingest_paths
    from pipelines.label import label_workspace
    from wbdata.capture.config import IngestConfig
    from wbdata.workspace import Workspace

    tmp = tmp_path_factory.mktemp("wsdata")
    ws = Workspace.init(tmp / "ws")
    config = IngestConfig.defaults().with_overrides(robot_csv_fps=CSV_FPS)
    paths = [robot_csv(tmp / "a.csv"), robot_csv(tmp / "b.csv", 75, 0.2)]
    assert all(r.status == "accepted" for r in ingest_paths(ws, paths, config, jobs=1, instruction="walk ahead"))
    assert all(r.status == "labelled" for r in label_workspace(ws, ["sonic", "amo"], jobs=1))
    robot_csv(tmp / "c.csv", 45)  # ingested but never labelled
    assert [r.status for r in ingest_paths(ws, [tmp / "c.csv"], config, jobs=1)] == ["accepted"]
    return ws


def test_plan_finds_labelled_segments(labelled_ws):
    from wbdata.dataset.workspace import plan_workspace_episodes

    sources, skipped = plan_workspace_episodes(labelled_ws)
    assert len(sources) == 2 and len(skipped) == 1 and "not labelled" in skipped[0]["reason"]
    src = sources[0]
    assert src.task == "walk ahead" and src.source_format == "robot_csv"
    assert set(src.lineage["artifact_keys"]) == {"ingest", "label"}
    from pipelines.label import LABEL_STAGE_VERSION

    assert src.lineage["stage_versions"]["label"] == LABEL_STAGE_VERSION
    assert isinstance(src.lineage["stage_versions"]["ingest"], int)
    assert src.lineage["configs"]["label"]["profiles"] == ["amo", "sonic"]  # name order, whatever was asked
    # labelled at the profiles' common control rate (50 Hz): the episode's motion is the one the labels were made of
    assert src.lineage["configs"]["label"]["fps"] == 50.0
    assert src.lineage["labelled_motion"] == {"resampled_from_fps": CSV_FPS, "fps": 50.0, "file": "robot.npz"}
    assert src.robot_path.name == "robot.npz" and src.load().motion.fps == 50.0
    assert plan_workspace_episodes(labelled_ws, fps=50.0)[0] == sources
    at_30, skipped_30 = plan_workspace_episodes(labelled_ws, fps=30.0)
    assert not at_30 and "no labels at 30 fps" in skipped_30[0]["reason"] and "--fps 30" in skipped_30[0]["reason"]
    with labelled_ws.catalog() as catalog:
        capture = catalog.find_capture(src.lineage["capture_id"])
        assert src.lineage["raw_sha256"] == capture.raw_sha256
    none, skipped = plan_workspace_episodes(labelled_ws, profiles=["gear_wbc"])
    assert not none and all("no labels with profiles gear_wbc" in s["reason"] for s in skipped[:2])
    one, _ = plan_workspace_episodes(labelled_ws, select=[sources[1].lineage["capture_id"][:8]])
    assert [s.episode_id for s in one] == [sources[1].episode_id]


def test_publish_from_workspace_cli(labelled_ws, tmp_path):
    root = tmp_path / "reg"
    out = invoke(
        publish,
        "--ws",
        labelled_ws.root,
        "--name",
        "g1_walks",
        "--version",
        "1.0.0",
        "--root",
        root,
        "--profiles",
        "sonic,amo",
        "--json",
    )
    assert out.exit_code == 0, out.output
    line = json.loads(out.output)
    assert {"name", "version", "path", "episodes", "frames", "content_hash"} <= set(line)
    # 60 and 75 frames at 30 Hz span 59/30 and 74/30 s: 99 + 124 frames at the 50 Hz label rate
    assert (line["name"], line["version"], line["episodes"], line["frames"]) == ("g1_walks", "1.0.0", 2, 223)
    assert len(line["skipped"]) == 1
    from wbdata.dataset.registry import open_version

    v = open_version("g1_walks@1.0.0", root, verify=True)
    reader = v.reader()
    assert reader.tasks == ["walk ahead"] and reader.fps == 50 and reader.info["robot_type"] == "unitree_g1"
    lineage = reader.meta_json("meta/lineage.json")
    assert lineage["dataset"]["selection"]["workspace"] == str(labelled_ws.root)
    assert lineage["episodes"][0]["lineage"]["files"]["labels"]["name"] == "labels.npz"
    assert set(reader.meta_json("meta/uwbc.json")["profiles"]) == {"sonic", "amo"}

    again = invoke(publish, "--ws", labelled_ws.root, "--name", "g1_walks", "--version", "1.0.0", "--root", root)
    assert again.exit_code == 1 and "published already" in again.stderr and "Traceback" not in again.output

    one = invoke(
        publish,
        "--ws",
        labelled_ws.root,
        "--name",
        "g1_walks",
        "--version",
        "1.1.0",
        "--root",
        root,
        "--select",
        reader.meta_json("meta/lineage.json")["episodes"][0]["lineage"]["capture_id"],
    )
    assert one.exit_code == 0, one.output
    listing = invoke(datasets, "list", "--root", root, "--json")
    assert [json.loads(x)["version"] for x in listing.output.splitlines()] == ["1.0.0", "1.1.0"]
    assert json.loads(listing.output.splitlines()[1])["parent"] == "g1_walks@1.0.0"
    shown = invoke(datasets, "show", "g1_walks@1.1.0", "--root", root, "--verify")
    assert shown.exit_code == 0 and "verified" in shown.output and "episodes: 1" in shown.output
    diff = invoke(datasets, "diff", "g1_walks@1.0.0", "g1_walks@1.1.0", "--root", root, "--json")
    d = json.loads(diff.output)
    assert len(d["episodes"]["removed"]) == 1 and d["episodes"]["unchanged"] == 1
    text = invoke(datasets, "diff", "g1_walks@1.0.0", "g1_walks@1.1.0", "--root", root)
    assert "episodes: +0 -1 ~0 =1" in text.output


def test_cli_usage_and_bad_input(tmp_path, labelled_ws):
    root = tmp_path / "reg"
    both = CliRunner().invoke(
        publish,
        [
            "--ws",
            str(labelled_ws.root),
            "--episodes",
            str(tmp_path),
            "--name",
            "x",
            "--version",
            "1.0.0",
            "--root",
            str(root),
        ],
    )
    assert both.exit_code == 2 and "exactly one of --ws WS or --episodes DIR" in both.stderr
    empty = invoke(publish, "--episodes", tmp_path, "--name", "x", "--version", "1.0.0", "--root", root)
    assert empty.exit_code == 1 and "no episode files" in empty.stderr
    bad_version = invoke(publish, "--ws", labelled_ws.root, "--name", "x", "--version", "1.0", "--root", root)
    assert bad_version.exit_code == 1 and "expected X.Y.Z" in bad_version.stderr
    missing = invoke(datasets, "show", "x@1.0.0", "--root", root)
    assert missing.exit_code == 1 and "no version x@1.0.0" in missing.stderr
    assert "no published versions" in invoke(datasets, "list", "--root", tmp_path / "nothing").output


def test_publish_a_retargeted_human_capture(tmp_path):
    """The bundled PICO sample: ingest -> retarget (Dex3 hands) -> label -> publish; lineage names every stage and
    the card carries the retarget quality report."""
    from pipelines.ingest import ingest_paths
    from pipelines.label import label_workspace
    from pipelines.retarget import retarget_workspace
    from wbdata.capture.config import IngestConfig
    from wbdata.dataset.registry import open_version
    from wbdata.dataset.workspace import plan_workspace_episodes
    from wbdata.retarget.quality import metric_names
    from wbdata.sample_data import sample_capture_path
    from wbdata.workspace import Workspace

    ws = Workspace.init(tmp_path / "ws")
    (report,) = ingest_paths(ws, [sample_capture_path()], IngestConfig.defaults(), jobs=1, instruction="pick it up")
    assert report.status == "accepted"
    sources, skipped = plan_workspace_episodes(ws)
    assert not sources and "not retargeted" in skipped[0]["reason"]
    assert all(r.status == "done" for r in retarget_workspace(ws, hand_model="dex3", jobs=1))
    sources, skipped = plan_workspace_episodes(ws)
    assert not sources and "not labelled" in skipped[0]["reason"]
    assert all(r.status == "labelled" for r in label_workspace(ws, ["sonic"], jobs=1, hand_model="dex3"))
    (src,), skipped = plan_workspace_episodes(ws)
    assert not skipped and set(src.lineage["artifact_keys"]) == {"ingest", "retarget", "label"}
    assert src.lineage["configs"]["retarget"]["hand_model"] == "dex3"
    quality = src.load().quality
    assert quality["verdict"] in ("ok", "suspect", "reject") and set(quality["metrics"]) <= set(metric_names())

    out = invoke(
        publish, "--ws", ws.root, "--name", "sample", "--version", "1.0.0", "--root", tmp_path / "reg", "--json"
    )
    assert out.exit_code == 0, out.output
    v = open_version("sample@1.0.0", tmp_path / "reg", verify=True)
    reader = v.reader()
    assert reader.info["robot_type"] == "Unitree_G1_Dex3" and reader.features["observation.state"]["shape"] == [43]
    assert reader.tasks == ["pick it up"] and reader.num_frames == json.loads(out.output)["frames"]
    card = (v.path / "README.md").read_text()
    assert f"| verdict {quality['verdict']} | 1 |" in card and "keypoint_pos_err_m.mean" in card
    assert "| pico | 1 |" in card
