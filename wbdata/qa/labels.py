"""UWBC labels in a QA recording: the shared fields, residuals, masks, the gate and the manipulation stream.

Input: the label file contract (``schemas/labels/uwbc_labels.yaml``) as a mapping of arrays (``Labels.to_arrays()[0]``
or the arrays of a label file): ``uwbc`` (T, 56), ``uwbc_valid`` (T, 56), ``mask_<profile>`` (56,),
``residuals_<profile>`` / ``residuals_valid_<profile>`` (T, 10), ``gate`` / ``gate_valid`` (T,), the gate parts
``gate_g_arm`` / ``gate_c_arm`` / ``gate_c_ref_arm`` (T, 2), ``manipulation`` / ``manipulation_valid`` (T, M) with
``manipulation_names`` (M,), ``slot_names`` (56,), ``fps``. The slot layout comes from the slot table
(``schemas/uwbc/uwbc1.yaml`` via :mod:`wbdata.uwbc.spec`); a label file of another slot table is refused.

Output (time series at the robot motion's frame times): one entity per shared field ``uwbc/<field>`` (one series per
component, named ``component [unit]``, sent on the frames where the whole field is valid), per profile and
registered residual ``uwbc/residuals/<profile>/<name>``, the gate ``gate/g`` and its parts per arm, one entity per
manipulation column ``manipulation/<name>``, and the masks as a markdown document ``labels/masks``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import rerun as rr

from wbdata.qa import entities
from wbdata.qa.errors import QaError
from wbdata.qa.series import send_scalars
from wbdata.qa.timeline import TimeIndex
from wbdata.uwbc.spec import UwbcSpec

ARMS = ("left", "right")
#: Gate parts of the label contract -> (entity under gate/, unit).
GATE_PARTS = {
    "gate_g_arm": ("g_arm", "1"),
    "gate_c_arm": ("c_arm_m_s", "m/s"),
    "gate_c_ref_arm": ("c_ref_arm_m_s", "m/s"),
}


def _array(labels: Mapping[str, Any], key: str, shape: tuple[int | None, ...], kind: str) -> np.ndarray:
    if key not in labels:
        raise QaError(f"labels: key '{key}': missing")
    arr = np.asarray(labels[key])
    if arr.dtype.kind not in kind:
        raise QaError(f"labels: key '{key}': unexpected dtype {arr.dtype}")
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise QaError(f"labels: key '{key}': expected shape {want}, got {arr.shape}")
    return arr


def profiles_of(labels: Mapping[str, Any]) -> tuple[str, ...]:
    """The controller profiles of the labels (``mask_<profile>`` keys), sorted."""
    return tuple(sorted(k[len("mask_") :] for k in labels if k.startswith("mask_")))


def check_labels(labels: Mapping[str, Any], spec: UwbcSpec, num_frames: int, fps: float) -> None:
    """The labels must be of ``spec``'s slot table, with ``num_frames`` frames at ``fps``.

    Raises:
        QaError: naming the key that does not fit.
    """
    _array(labels, "uwbc", (num_frames, spec.dim), "f")
    _array(labels, "uwbc_valid", (num_frames, spec.dim), "b")
    if "slot_names" in labels:
        names = tuple(str(n) for n in _array(labels, "slot_names", (spec.dim,), "U"))
        if names != spec.slot_names:
            raise QaError(f"labels: key 'slot_names': not the slots of {spec.name} ({spec.slots_path})")
    if "fps" in labels:
        label_fps = float(_array(labels, "fps", (), "fi"))
        if not math.isclose(label_fps, fps, rel_tol=1e-9):
            raise QaError(f"labels: key 'fps': {label_fps:g} Hz, the robot motion is at {fps:g} Hz")


def _send_fields(rec: rr.RecordingStream, labels: Mapping[str, Any], spec: UwbcSpec, index: TimeIndex) -> list[str]:
    values = np.asarray(labels["uwbc"], dtype=np.float64)
    valid = np.asarray(labels["uwbc_valid"], bool)
    sent = []
    for f in spec.fields:
        rows = valid[:, f.start : f.stop].all(axis=1)
        names = [f"{c} [{f.unit}]" for c in f.components]
        if send_scalars(rec, entities.uwbc_field_entity(f.name), index, values[:, f.start : f.stop], names, rows):
            sent.append(entities.uwbc_field_entity(f.name))
    return sent


def _send_residuals(
    rec: rr.RecordingStream, labels: Mapping[str, Any], spec: UwbcSpec, index: TimeIndex, profiles: tuple[str, ...]
) -> list[str]:
    width = spec.dim - spec.residual_start
    sent = []
    for profile in profiles:
        key = f"residuals_{profile}"
        if key not in labels:
            continue
        values = _array(labels, key, (len(index), width), "f")
        valid = _array(labels, f"residuals_valid_{profile}", (len(index), width), "b")
        for entry in spec.residuals:
            col = entry.slot - spec.residual_start
            entity = f"{entities.UWBC_RESIDUALS}/{profile}/{entry.name}"
            if send_scalars(rec, entity, index, values[:, col], [f"{entry.name} [{entry.unit}]"], valid[:, col]):
                sent.append(entity)
    return sent


def _send_gate(rec: rr.RecordingStream, labels: Mapping[str, Any], index: TimeIndex) -> list[str]:
    if "gate" not in labels:
        return []
    num = len(index)
    gate = _array(labels, "gate", (num,), "f")
    rows = _array(labels, "gate_valid", (num,), "b") & np.isfinite(gate)
    sent = []
    if send_scalars(rec, f"{entities.GATE}/g", index, gate, ["g [1]"], rows):
        sent.append(f"{entities.GATE}/g")
    for key, (name, unit) in GATE_PARTS.items():
        if key in labels:
            part = _array(labels, key, (num, len(ARMS)), "f")
            entity = f"{entities.GATE}/{name}"
            if send_scalars(rec, entity, index, part, [f"{arm} [{unit}]" for arm in ARMS], rows):
                sent.append(entity)
    return sent


def _send_manipulation(rec: rr.RecordingStream, labels: Mapping[str, Any], index: TimeIndex) -> list[str]:
    if "manipulation" not in labels:
        return []
    values = _array(labels, "manipulation", (len(index), None), "f")
    valid = _array(labels, "manipulation_valid", values.shape, "b")
    names = [str(n) for n in _array(labels, "manipulation_names", (values.shape[1],), "U")]
    sent = []
    for k, name in enumerate(names):
        entity = f"{entities.MANIPULATION}/{name}"
        if send_scalars(rec, entity, index, values[:, k], [name], valid[:, k]):
            sent.append(entity)
    return sent


def masks_markdown(labels: Mapping[str, Any], spec: UwbcSpec) -> str:
    """Markdown: per profile, the active slots grouped by field (components listed), and the residuals."""
    lines = [
        f"# UWBC masks ({spec.name})",
        "",
        "Active slots: consumed by the controller profile AND provided by the motion.",
        "",
    ]
    for profile in profiles_of(labels):
        mask = _array(labels, f"mask_{profile}", (spec.dim,), "b")
        lines += [f"## {profile}: {int(mask.sum())} of {spec.dim} slots", ""]
        for f in spec.fields:
            on = [c for i, c in enumerate(f.components) if mask[f.start + i]]
            if on:
                lines.append(
                    f"- `{f.name}` ({f.unit}, {f.frame} frame): " + ("all" if len(on) == f.width else ", ".join(on))
                )
        residuals = [r.name for r in spec.residuals if mask[r.slot]]
        if residuals:
            lines.append("- residuals: " + ", ".join(f"`{r}`" for r in residuals))
        lines.append("")
    return "\n".join(lines)


def log_labels(
    rec: rr.RecordingStream, labels: Mapping[str, Any], spec: UwbcSpec, index: TimeIndex, fps: float
) -> list[str]:
    """Log every part of the labels; returns the time-series entity paths written.

    Args:
        index: the robot motion's T frame times (the labels' frames).
        fps: the robot motion's rate, Hz (the labels' ``fps`` must equal it).

    Raises:
        QaError: labels of another slot table, frame count or rate, or a malformed array (naming the key).
    """
    check_labels(labels, spec, len(index), fps)
    profiles = profiles_of(labels)
    sent = _send_fields(rec, labels, spec, index)
    sent += _send_residuals(rec, labels, spec, index, profiles)
    sent += _send_gate(rec, labels, index)
    sent += _send_manipulation(rec, labels, index)
    rec.log(
        entities.LABEL_MASKS,
        rr.TextDocument(masks_markdown(labels, spec), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )
    return sent
