"""Direction sets of the gate map: Fibonacci spheres and hemispheres (probe directions, orientation bin centres)
and the nearest member of a set."""

from __future__ import annotations

import numpy as np

from wbdata.uwbc.arm_kinematics import BLOCK_CONFIGURATIONS

from .params import GateParams


def fibonacci_directions(count: int) -> np.ndarray:
    """(count, 3) unit vectors of a Fibonacci sphere (near-uniform; z from 1 - 1/count down to -1 + 1/count)."""
    i = np.arange(count, dtype=np.float64)
    z = 1.0 - (2.0 * i + 1.0) / count
    radius = np.sqrt(1.0 - z * z)
    azimuth = i * np.pi * (3.0 - np.sqrt(5.0))  # the golden angle
    return np.stack([radius * np.cos(azimuth), radius * np.sin(azimuth), z], axis=1)


def hemisphere_directions(count: int) -> np.ndarray:
    """(count, 3) unit vectors of a Fibonacci hemisphere (z > 0): near-uniform over directions up to sign, which is
    all a quadratic form d^T A d can tell apart."""
    i = np.arange(count, dtype=np.float64)
    z = 1.0 - (i + 0.5) / count
    radius = np.sqrt(1.0 - z * z)
    azimuth = i * np.pi * (3.0 - np.sqrt(5.0))
    return np.stack([radius * np.cos(azimuth), radius * np.sin(azimuth), z], axis=1)


def orientation_directions(params: GateParams) -> np.ndarray:
    """(orientation_bins, 3) the bin centres of the end-effector axis, torso frame (a Fibonacci sphere; [[0, 0, 1]]
    for position-only voxels, where every axis falls in bin 0)."""
    if not params.pose_aware:
        return np.array([[0.0, 0.0, 1.0]])
    return fibonacci_directions(params.orientation_bins)


def nearest_direction(directions: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(N,) index into ``directions`` (D, 3) of the set member nearest (largest cosine) to each row of ``direction``
    (N, 3; need not be unit length). Computed in blocks, so memory stays bounded for long inputs."""
    direction = np.asarray(direction, dtype=np.float64)
    out = np.empty(len(direction), dtype=np.int64)
    for start in range(0, len(direction), BLOCK_CONFIGURATIONS):
        block = slice(start, start + BLOCK_CONFIGURATIONS)
        out[block] = np.argmax(direction[block] @ directions.T, axis=1)
    return out
