"""wbdata/retarget/avoidance.py: the per-frame selection's segment distance against the reference closest points."""

from __future__ import annotations

import numpy as np

from wbdata.retarget.avoidance import segment_distances_m
from wbdata.robot.collision_geometry import closest_points_segments


def test_segment_distances_match_the_closest_points_including_degenerate_segments():
    rng = np.random.default_rng(7)
    p0, p1, q0, q1 = (rng.normal(size=(3000, 3)) for _ in range(4))
    p1[:300] = p0[:300]  # a point against a segment
    q1[300:600] = q0[300:600]  # a segment against a point
    p1[600:700], q1[600:700] = p0[600:700], q0[600:700]  # two points
    q1[700:1000] = q0[700:1000] + 0.5 * (p1[700:1000] - p0[700:1000])  # parallel segments
    c_p, c_q = closest_points_segments(p0, p1, q0, q1)
    np.testing.assert_allclose(segment_distances_m(p0, p1, q0, q1), np.linalg.norm(c_q - c_p, axis=1), atol=1e-12)
    # crossing segments: distance 0
    assert segment_distances_m(
        np.array([[-1.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0, -1.0, 0]]), np.array([[0, 1.0, 0]])
    ) == [0.0]
