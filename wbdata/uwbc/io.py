"""The native command file (``OUT.npz`` of ``wbdata export-native``): a controller's commands in its own order and
units, pickle-free npz, written atomically. (The label file is :class:`wbdata.labels.Labels`' ``save`` / ``load``.)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from wbdata.io import save_npz_atomic
from wbdata.uwbc.native import native_valid, uwbc_to_native
from wbdata.uwbc.profiles import Profile

NATIVE_FORMAT = "wbdata.native_commands/1"


def save_native(
    path: str | Path,
    uwbc: np.ndarray,
    uwbc_valid: np.ndarray,
    profile: Profile,
    fps: float,
    extra_meta: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write a controller's native command arrays (``wbdata export-native``) atomically, pickle-free.

    Keys: ``native`` (T, N) float32 in the controller's order and units, ``native_valid`` (T, N) bool,
    ``native_names`` (N,) str, ``native_units`` (N,) str, ``fps`` () Hz (the labels' rate; the controller runs at
    ``control_rate_hz`` in the metadata). Returns the metadata written.

    Args:
        uwbc, uwbc_valid: (T, 56) labels with the profile's own residual derivation (``uwbc_for(profile)``).
    """
    valid = native_valid(uwbc_valid, profile)
    native = uwbc_to_native(uwbc, profile, uwbc_valid)
    meta = {
        "format": NATIVE_FORMAT,
        "profile": profile.name,
        "profile_hash": profile.content_hash,
        "control_rate_hz": profile.control_rate_hz,
        "fps": float(fps),
        **(extra_meta or {}),
    }
    arrays = {
        "native": native.astype(np.float32),
        "native_valid": valid,
        "native_names": np.array(profile.native_names, dtype=np.str_),
        "native_units": np.array([c.unit for c in profile.native], dtype=np.str_),
        "fps": np.array(float(fps)),
    }
    save_npz_atomic(path, arrays, meta)
    return meta
