"""The data card states the coordination gate's distribution over the frames with a task direction."""

from __future__ import annotations

import numpy as np

from tests.dataset.helpers import episode, episodes
from wbdata.dataset.publishing import publish
from wbdata.uwbc.gate import format_gate_distribution, gate_distribution


def test_card_gate_distribution_line(tmp_path):
    eps = episodes(3)
    # The helper's gate parts: c_arm in [0, 1) m/s; frames where both arms' c is 0 count as "no direction".
    gate = np.concatenate([np.nan_to_num(e.labels.gate, nan=0.0) for e in eps])
    c_arm = np.concatenate([e.labels.gate_parts["c_arm"] for e in eps])
    valid = np.concatenate([np.isfinite(e.labels.gate) for e in eps]) & (c_arm.astype(np.float32) > 0).any(axis=1)
    expected = format_gate_distribution(gate_distribution(gate.astype(np.float32), valid))
    card = (publish("g1", "1.0.0", eps, tmp_path / "reg").path / "README.md").read_text()
    assert f"- coordination gate distribution: {expected}" in card
    assert "g = 0 on" in expected

    plain = (publish("g1", "1.0.0", [episode(0, gate_parts=False)], tmp_path / "reg2").path / "README.md").read_text()
    assert "- coordination gate distribution: not computed" in plain
