"""The diff of two published versions."""

from __future__ import annotations

from tests.dataset.helpers import episodes
from wbdata.dataset.diff import diff_versions
from wbdata.dataset.publishing import publish


def test_diff_of_two_versions(tmp_path):
    root = tmp_path / "reg"
    publish("g1", "1.0.0", episodes(4, gate_parts=False), root)
    eps = episodes(5)  # adds episode 4, adds the gate parts (every episode's content changes), removes none
    eps = [e for e in eps if e.episode_id != "capture0001/0"]
    publish("g1", "1.1.0", eps, root)
    d = diff_versions("g1@1.0.0", "g1@1.1.0", root)
    assert not d["same_content"] and d["b_parent"] == "g1@1.0.0"
    assert d["counts"]["episodes"] == {"a": 4, "b": 4}
    assert d["episodes"]["added"] == ["capture0004/0"] and d["episodes"]["removed"] == ["capture0001/0"]
    assert sorted(d["episodes"]["changed"]) == ["capture0000/0", "capture0002/0", "capture0003/0"]
    assert d["features"]["added"] == ["label.gate_c_arm_m_s", "label.gate_c_ref_arm_m_s", "label.gate_g_arm"]
    assert d["features"]["removed"] == [] and "meta/info.json" in d["files"]["changed"]
    same = publish("g1", "1.1.1", eps, root)
    d2 = diff_versions("g1@1.1.0", str(same.ref), root)
    assert d2["same_content"] and d2["episodes"]["unchanged"] == 4 and not d2["episodes"]["changed"]
    assert d2["files"] == {"added": [], "removed": [], "changed": []} and d2["lineage"] == {}
