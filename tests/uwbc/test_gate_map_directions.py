"""Direction sets of the gate map (wbdata/uwbc/gate_map/directions.py): unit and spread."""

from __future__ import annotations

import numpy as np

from wbdata.uwbc.gate_map import (
    GateParams,
    fibonacci_directions,
    hemisphere_directions,
    orientation_directions,
)


def test_direction_sets_are_unit_and_spread():
    fib, hemi = fibonacci_directions(64), hemisphere_directions(64)
    for dirs in (fib, hemi):
        assert dirs.shape == (64, 3)
        np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(fib.mean(axis=0), 0.0, atol=1e-2)  # no preferred side
    assert np.all(hemi[:, 2] > 0)
    # Every point of a dense test set is within 20 degrees of the sphere set, and (up to sign) of the hemisphere set.
    probe = np.random.default_rng(0).normal(size=(5000, 3))
    probe /= np.linalg.norm(probe, axis=1, keepdims=True)
    assert np.degrees(np.arccos((probe @ fib.T).max(axis=1))).max() < 20.0
    assert np.degrees(np.arccos(np.abs(probe @ hemi.T).max(axis=1))).max() < 15.0
    assert orientation_directions(GateParams.defaults()).shape == (1, 3)
    assert orientation_directions(GateParams.defaults().with_overrides(orientation_bins=12)).shape == (12, 3)
