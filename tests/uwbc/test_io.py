"""The native command file (wbdata/uwbc/io.py): a controller's commands in its own order and units, pickle-free."""

from __future__ import annotations

import numpy as np

from wbdata.uwbc.io import save_native
from wbdata.uwbc.labels import label_motion
from wbdata.uwbc.profiles import load_profile

from .helpers import walk


def test_native_file(tmp_path):
    amo = load_profile("amo")
    labels = label_motion(walk(num_frames=20, speed_m_s=0.3), [amo])
    values, valid = labels.uwbc_for("amo")
    meta = save_native(tmp_path / "amo.npz", values, valid, amo, labels.fps)
    with np.load(tmp_path / "amo.npz", allow_pickle=False) as data:
        assert data["native"].shape == (20, 8) and data["native"].dtype == np.float32
        assert tuple(data["native_names"]) == amo.native_names
        np.testing.assert_allclose(data["native"][:, 0], 0.3 * np.cos(0.0), atol=1e-6)
    assert meta["control_rate_hz"] == 50.0 and meta["profile"] == "amo"
