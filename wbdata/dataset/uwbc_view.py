"""The UWBC target and mask of one controller, read back from a published dataset's columns.

A dataset's ``action.uwbc`` carries the shared slots and, in the residual slots, the derivation of its
``target_profile`` (meta/uwbc.json); every profile's own residuals are in ``label.uwbc_residuals`` as
``<profile>.<slot name>`` components. :func:`uwbc_for_profile` puts the two together, so a trainer asking for
controller X gets X's vector and mask whatever profile the dataset targets and whatever order the labels were
computed in. Datasets of format ``wbdata.dataset_uwbc/1`` (no per-profile residuals) answer for the profile their
``residual_source`` names for every residual X consumes, and refuse otherwise.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from wbdata.dataset.errors import DatasetError

UWBC_FEATURE = "action.uwbc"
UWBC_VALID_FEATURE = "label.uwbc_valid"
RESIDUALS_FEATURE = "label.uwbc_residuals"
RESIDUALS_VALID_FEATURE = "label.uwbc_residuals_valid"


def _profile_meta(uwbc_meta: Mapping[str, Any], profile: str) -> Mapping[str, Any]:
    profiles = uwbc_meta.get("profiles") or {}
    if profile not in profiles:
        raise DatasetError(
            f"meta/uwbc.json: no profile '{profile}' (profiles: {', '.join(sorted(profiles)) or 'none'})"
        )
    return profiles[profile]


def residual_columns(uwbc_meta: Mapping[str, Any], residual_names: tuple[str, ...], profile: str) -> np.ndarray:
    """Indices into ``label.uwbc_residuals`` of ``profile``'s residual slots, in slot order.

    Args:
        uwbc_meta: the dataset's meta/uwbc.json.
        residual_names: the component names of ``label.uwbc_residuals`` (info.json ``features[...].names``).

    Raises:
        DatasetError: the dataset has no residual slots of that profile.
    """
    slot_names = list(uwbc_meta["slot_names"])
    start = min(r["slot"] for r in uwbc_meta.get("residuals", [])) if uwbc_meta.get("residuals") else len(slot_names)
    index = {name: i for i, name in enumerate(residual_names)}
    wanted = [f"{profile}.{slot}" for slot in slot_names[start:]]
    missing = [w for w in wanted if w not in index]
    if missing:
        raise DatasetError(f"{RESIDUALS_FEATURE}: no component '{missing[0]}' (profile '{profile}' not labelled)")
    return np.array([index[w] for w in wanted], dtype=np.int64)


def uwbc_for_profile(
    columns: Mapping[str, np.ndarray], uwbc_meta: Mapping[str, Any], profile: str, residual_names: tuple[str, ...] = ()
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``profile``'s (T, D) UWBC values, (T, D) validity and (D,) mask from a dataset's columns.

    Args:
        columns: feature key -> (T, k) arrays of some frames: ``action.uwbc``, ``label.uwbc_valid`` and, for a
            dataset that has them, ``label.uwbc_residuals`` and ``label.uwbc_residuals_valid``.
        uwbc_meta: the dataset's meta/uwbc.json.
        profile: the controller profile.
        residual_names: the component names of ``label.uwbc_residuals`` (info.json).

    Raises:
        DatasetError: the profile is not in the dataset, or (format /1) its residuals were not published.
    """
    mask = np.asarray(_profile_meta(uwbc_meta, profile)["mask"], dtype=bool)
    values = np.array(columns[UWBC_FEATURE], dtype=np.float32)
    valid = np.array(columns[UWBC_VALID_FEATURE], dtype=bool)
    if values.ndim != 2 or values.shape != valid.shape or values.shape[1] != mask.shape[0]:
        raise DatasetError(
            f"{UWBC_FEATURE}: shape {values.shape}, {UWBC_VALID_FEATURE} {valid.shape}, mask "
            f"{mask.shape}: not one dataset's columns"
        )
    if uwbc_meta.get("target_profile") == profile:
        return values, valid, mask
    if uwbc_meta.get("residuals_feature") and RESIDUALS_FEATURE in columns:
        cols = residual_columns(uwbc_meta, residual_names, profile)
        start = values.shape[1] - cols.shape[0]
        values[:, start:] = np.asarray(columns[RESIDUALS_FEATURE])[:, cols]
        valid[:, start:] = np.asarray(columns[RESIDUALS_VALID_FEATURE], dtype=bool)[:, cols]
        return values, valid, mask
    sources = uwbc_meta.get("residual_source") or {}
    consumed = {r["name"]: r["slot"] for r in uwbc_meta.get("residuals", []) if mask[r["slot"]]}
    other = sorted(name for name in consumed if sources.get(name) != profile)
    if other:
        raise DatasetError(
            f"this dataset's action.uwbc holds the residual '{other[0]}' as profile "
            f"'{sources.get(other[0])}' derives it, and it has no {RESIDUALS_FEATURE} (format "
            f"{uwbc_meta.get('format')}): republish it to get '{profile}''s own"
        )
    return values, valid, mask
