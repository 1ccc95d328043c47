"""The label file (``OUT.npz`` of ``wbdata label-uwbc``): pickle-free npz, written atomically.

Keys (T frames, M manipulation columns, P profiles)
---------------------------------------------------
``uwbc``                      (T, 56) float32  UWBC labels (slot names/units in ``slot_names`` and the metadata)
``uwbc_valid``                (T, 56) bool     per-slot validity
``mask_<profile>``            (56,) bool       consumed by the profile AND provided by the motion
``residuals_<profile>``       (T, 10) float32  residual slots [46, 56) as that profile derives them
``residuals_valid_<profile>`` (T, 10) bool
``manipulation``              (T, M) float32   14 arm joint targets (rad, SDK 15..28), then the hand's joints
``manipulation_names``        (M,) str
``manipulation_valid``        (T, M) bool
``gate``                      (T,) float32     coordination gate g(t) in [0, 1]; NaN everywhere when not computed
``gate_valid``                (T,) bool        False everywhere when not computed
``gate_g_arm``, ``gate_c_arm``, ``gate_c_ref_arm`` (T, 2) float32, ``gate_direction_torso`` (T, 2, 3) float32,
``gate_direction_valid`` (T, 2) bool           the gate's parts (only when computed; arm 0 = left)
``fps``                       () float64       Hz
``slot_names``                (56,) str
plus a JSON metadata record (format ``wbdata.uwbc_labels/2``, spec/profile/model hashes, smoothing, episode frame,
residual sources, gate parameters, range reports).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wbdata.io import load_npz_safe, save_npz_atomic
from wbdata.uwbc.errors import LabelError
from wbdata.uwbc.labels import READABLE_LABELS_FORMATS, Labels


@dataclass(frozen=True, eq=False)
class LabelFile:
    """A label file read back: the arrays of the module docstring, by meaning."""

    uwbc: np.ndarray
    uwbc_valid: np.ndarray
    masks: dict[str, np.ndarray]
    residuals: dict[str, np.ndarray]
    residuals_valid: dict[str, np.ndarray]
    manipulation: np.ndarray
    manipulation_names: tuple[str, ...]
    manipulation_valid: np.ndarray
    gate: np.ndarray
    gate_valid: np.ndarray
    fps: float
    slot_names: tuple[str, ...]
    meta: dict[str, Any] = field(default_factory=dict)
    gate_parts: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def profiles(self) -> tuple[str, ...]:
        return tuple(self.masks)

    def uwbc_for(self, profile: str) -> tuple[np.ndarray, np.ndarray]:
        """(T, 56) labels and validity with ``profile``'s own residual derivations in the residual slots."""
        if profile not in self.residuals:
            raise LabelError(f"the label file has no profile '{profile}' (profiles: {', '.join(self.profiles)})")
        start = self.uwbc.shape[1] - self.residuals[profile].shape[1]
        values, valid = self.uwbc.copy(), self.uwbc_valid.copy()
        values[:, start:], valid[:, start:] = self.residuals[profile], self.residuals_valid[profile]
        return values, valid


def label_arrays(labels: Labels, slot_names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The npz arrays of ``labels`` (the module docstring's keys)."""
    num_frames = labels.num_frames
    arrays: dict[str, np.ndarray] = {
        "uwbc": labels.uwbc.astype(np.float32),
        "uwbc_valid": labels.uwbc_valid.astype(bool),
        "manipulation": labels.manipulation.astype(np.float32),
        "manipulation_names": np.array(labels.manipulation_names, dtype=np.str_),
        "manipulation_valid": labels.manipulation_valid.astype(bool),
        "fps": np.array(labels.fps, dtype=np.float64),
        "slot_names": np.array(slot_names, dtype=np.str_),
    }
    for name in labels.profiles:
        arrays[f"mask_{name}"] = labels.masks[name].astype(bool)
        arrays[f"residuals_{name}"] = labels.residuals[name].astype(np.float32)
        arrays[f"residuals_valid_{name}"] = labels.residuals_valid[name].astype(bool)
    gate = labels.gate
    if gate is None:
        arrays["gate"] = np.full(num_frames, np.nan, np.float32)
        arrays["gate_valid"] = np.zeros(num_frames, bool)
    else:
        arrays["gate"] = gate.gate.astype(np.float32)
        arrays["gate_valid"] = labels.frame_valid & np.isfinite(gate.gate)
        arrays["gate_g_arm"] = gate.g_arm.astype(np.float32)
        arrays["gate_c_arm"] = gate.c_arm.astype(np.float32)
        arrays["gate_c_ref_arm"] = gate.c_ref_arm.astype(np.float32)
        arrays["gate_direction_torso"] = gate.direction_torso.astype(np.float32)
        arrays["gate_direction_valid"] = gate.direction_valid.astype(bool)
    return arrays


def save_labels(
    path: str | Path, labels: Labels, slot_names: tuple[str, ...], extra_meta: dict[str, Any] | None = None
) -> None:
    """Write ``labels`` to ``path`` atomically (pickle-free npz); ``extra_meta`` is merged into the metadata."""
    meta = {**labels.meta, **(extra_meta or {})}
    save_npz_atomic(path, label_arrays(labels, slot_names), meta)


def _get(path: Path, arrays: dict[str, np.ndarray], key: str, dtype_kind: str, shape: tuple[int | None, ...]):
    if key not in arrays:
        raise LabelError(f"{path}: key '{key}': missing")
    arr = arrays[key]
    if arr.dtype.kind not in dtype_kind:
        raise LabelError(f"{path}: key '{key}': unexpected dtype {arr.dtype}")
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        raise LabelError(f"{path}: key '{key}': expected shape {shape}, got {arr.shape}")
    return arr


def load_labels(path: str | Path) -> LabelFile:
    """Read a label file written by :func:`save_labels` (never unpickles).

    Raises:
        LabelError: not a label file, or a key missing / of the wrong shape (naming the file and key).
    """
    path = Path(path)
    try:
        arrays, meta = load_npz_safe(path)
    except (OSError, ValueError) as exc:
        raise LabelError(f"{path}: cannot read as a label file: {exc}") from None
    if meta.get("format") not in READABLE_LABELS_FORMATS:
        raise LabelError(f"{path}: not a UWBC label file (format {meta.get('format')!r})")
    uwbc = _get(path, arrays, "uwbc", "f", (None, None))
    num_frames, dim = uwbc.shape
    profiles = sorted(k[len("mask_") :] for k in arrays if k.startswith("mask_"))
    manip = _get(path, arrays, "manipulation", "f", (num_frames, None))
    parts = {k: arrays[k] for k in arrays if k.startswith("gate_") and k != "gate_valid"}
    return LabelFile(
        uwbc=uwbc,
        uwbc_valid=_get(path, arrays, "uwbc_valid", "b", (num_frames, dim)),
        masks={p: _get(path, arrays, f"mask_{p}", "b", (dim,)) for p in profiles},
        residuals={p: _get(path, arrays, f"residuals_{p}", "f", (num_frames, None)) for p in profiles},
        residuals_valid={p: _get(path, arrays, f"residuals_valid_{p}", "b", (num_frames, None)) for p in profiles},
        manipulation=manip,
        manipulation_names=tuple(str(n) for n in _get(path, arrays, "manipulation_names", "U", (manip.shape[1],))),
        manipulation_valid=_get(path, arrays, "manipulation_valid", "b", manip.shape),
        gate=_get(path, arrays, "gate", "f", (num_frames,)),
        gate_valid=_get(path, arrays, "gate_valid", "b", (num_frames,)),
        fps=float(_get(path, arrays, "fps", "f", ())),
        slot_names=tuple(str(n) for n in _get(path, arrays, "slot_names", "U", (dim,))),
        meta=meta,
        gate_parts=parts,
    )


NATIVE_FORMAT = "wbdata.native_commands/1"


def save_native(
    path: str | Path,
    uwbc: np.ndarray,
    uwbc_valid: np.ndarray,
    profile: Any,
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
    from wbdata.uwbc.native import native_valid, uwbc_to_native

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
