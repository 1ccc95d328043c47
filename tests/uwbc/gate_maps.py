"""Parameters of the small gate maps the uwbc tests build (correctness, not resolution)."""

from __future__ import annotations

#: Small maps: these tests need correctness, not resolution. K = 16 so that some cells keep all their samples and
#: others must choose.
SMALL = {"num_samples": 30000, "voxel_size_m": 0.1, "samples_per_voxel": 16, "probe_directions": 16}
#: Relative tolerance of a c_ref from the float32 C^-1 against a float64 brute force.
RTOL = 2e-3
#: Pose-aware: the same positions, 6 bins of the hand (x) axis.
POSE = {**SMALL, "orientation_bins": 6}
