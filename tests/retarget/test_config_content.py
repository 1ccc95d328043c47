"""The validated retarget config content (wbdata/retarget/config/content.py): the content hash ignores formatting and
changes with content; with_self_collision recomputes it."""

from __future__ import annotations

import yaml

from wbdata.retarget.config import load_config, with_self_collision

from .config_files import packaged_data, write_config


def test_content_hash_ignores_formatting_and_changes_with_content(tmp_path):
    packaged = load_config("smpl24_pico")
    data = packaged_data()
    reformatted = tmp_path / "smpl24_pico.yaml"
    reformatted.write_text("# no comments here\n" + yaml.safe_dump(data, default_flow_style=True, width=60))
    assert load_config(reformatted).sha256 == packaged.sha256
    data["targets"][0]["position_cost"] = [100, 99]
    assert load_config(write_config(tmp_path, data)).sha256 != packaged.sha256


def test_with_self_collision_switches_the_option_and_recomputes_the_hash():
    packaged = load_config("smpl24_pico")
    assert packaged.solver.self_collision.enabled  # on by default
    off = with_self_collision(packaged, enabled=False)
    assert not off.solver.self_collision.enabled and off.sha256 != packaged.sha256
    assert "self_collision" not in off.canonical()["solver"]
    assert packaged.canonical()["solver"]["self_collision"]["margin_m"] == packaged.solver.self_collision.margin_m
    back = with_self_collision(off)
    assert back.sha256 == packaged.sha256 and back == packaged
