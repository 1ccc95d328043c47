"""The data card: every section states what the version holds; template fields are checked."""

from __future__ import annotations

import dataclasses

import pytest

from tests.dataset.helpers import episode, episodes
from wbdata.dataset.cards import PLACEHOLDERS, default_template, source_licences, train_command
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.publishing import publish


def test_card_sections(tmp_path):
    eps = episodes(5)
    eps[1] = dataclasses.replace(eps[1], task="", source_format="amass")
    eps[2] = dataclasses.replace(eps[2], quality=None, lineage={**eps[2].lineage, "licence": "CC-BY-4.0"})
    v = publish(
        "g1",
        "1.0.0",
        eps,
        tmp_path / "reg",
        description="Walks and picks.",
        known_issues=["capture 3 has a wobbly headset"],
        cards_dir=tmp_path / "cards",
    )
    card = (v.path / "README.md").read_text()
    assert card == (tmp_path / "cards" / "g1@1.0.0.md").read_text()
    assert card.startswith("---\nlicense: other\n") and "- LeRobot" in card
    assert "# g1@1.0.0" in card and "Walks and picks." in card and v.content_hash in card and "data-1.0.0" in card
    frames = sum(e.num_frames for e in eps)
    assert "| episodes | 5 |" in card and f"| frames | {frames} |" in card
    assert f"| hours | {frames / 50 / 3600:.3f} ({frames / 50:.1f} s) |" in card
    assert "| amass | 1 | " in card and "AMASS licence" in card and "| CC-BY-4.0 | recorded per capture |" in card
    assert "| task 0 | 2 |" in card and "no instruction recorded" in card
    assert "| amo | " in card and "| sonic | " in card  # per-profile masks
    assert "`uwbc-1`" in card  # label spec version
    assert "| verdict suspect | 2 |" in card and "| no quality report | 1 |" in card
    assert "keypoint_pos_err_m.mean" in card
    assert "| 10 | pelvis_height.z | m |" in card  # per-slot stats with units
    assert "- capture 3 has a wobbly headset" in card and "1 of 5 episodes have no recorded instruction" in card
    assert "no known licence" in card and "no video" in card
    assert "## How to train (stock LeRobot policies)" in card
    assert "```bash\n" + " \\\n  ".join(train_command(v.record)) + "\n```" in card  # the exact command
    assert "84 columns: the 28 manipulation columns, then every UWBC slot" in card
    assert "This version has no camera" in card and "--render-cameras head,left_wrist,right_wrist" in card
    assert "{{" not in card


def test_card_training_section_of_an_action_profile(tmp_path):
    """With --action-profile the card counts that controller's slots and names the never-valid ones."""
    import numpy as np

    from wbdata.uwbc.profiles import load_profile

    v = publish("g1", "1.0.0", episodes(2), tmp_path / "reg", action_profile="amo")
    card = (v.path / "README.md").read_text()
    k = int(np.count_nonzero(load_profile("amo").consumed))
    assert f"{28 + k} columns: the 28 manipulation columns, then the {k} UWBC slots controller `amo` consumes" in card
    reader = v.reader()
    names = reader.features["action"]["names"]
    never = [n for n, m in zip(names, reader.stats["label.action_valid"]["mean"]) if m == 0]
    if never:
        assert f"Never valid in this version (0 throughout): `{never[0]}`" in card
    else:
        assert "Never valid" not in card
    assert "--policy.type=act" in card


def test_card_template_fields_are_checked(tmp_path):
    text = default_template().read_text()
    assert set(PLACEHOLDERS) <= {f.strip() for f in text.replace("}}", "{{").split("{{")[1::2]}
    bad = tmp_path / "T.md"
    bad.write_text("# {{ref}}\n{{episode_count}}\n")
    with pytest.raises(DatasetError, match=r"unknown card field \{\{episode_count\}\}"):
        publish("g1", "1.0.0", [episode(0)], tmp_path / "reg", card_template=bad)
    with pytest.raises(DatasetError, match="cannot read the data card template"):
        publish("g1", "1.0.0", [episode(0)], tmp_path / "reg", card_template=tmp_path / "none.md")
    assert not (tmp_path / "reg" / "g1" / "1.0.0").exists()


def test_licences_schema_loads():
    licences = source_licences()
    assert {"pico", "amass", "bvh", "robot_csv"} <= set(licences)
    assert licences["amass"].hub_license == "other" and licences["pico"].licence == "unknown"
