"""meta/modality.json (GR00T style): index ranges of the state and action groups of a dataset."""

from __future__ import annotations

from typing import Any

import numpy as np

from wbdata.dataset.columns import DatasetSchema
from wbdata.dataset.errors import DatasetError
from wbdata.dataset.feature_spec import ModalityBlock
from wbdata.dataset.sources import hand_model_of
from wbdata.uwbc.spec import default_spec


def _hand_sides(schema: DatasetSchema) -> dict[str, tuple[int, int]] | None:
    """Side -> [start, stop) within the hand joints (left first), or None when the sides are unknown."""
    if not schema.hand_joint_names:
        return {}
    model = hand_model_of(schema.hand_model)
    if model is None or model.joint_names != schema.hand_joint_names:
        return None
    side = np.asarray(model.side_index)
    num_left = int((side == 0).sum())
    if not (np.all(side[:num_left] == 0) and np.all(side[num_left:] == 1)):
        return None
    return {"left": (0, num_left), "right": (num_left, len(side))}


def _part_range(schema: DatasetSchema, block: ModalityBlock) -> tuple[int, int]:
    """[start, stop) of the block's part within its feature (the whole feature without ``part``)."""
    feature = schema.feature(block.original_key)
    if block.part is None:
        return 0, feature.width
    start = sum(feature.widths[: block.part])
    return start, start + feature.widths[block.part]


def _uwbc_field_groups(schema: DatasetSchema, block: ModalityBlock, base: int) -> dict[str, dict[str, Any]]:
    """A group per UWBC field / residual over the slots the part carries (all 56 for ``labels.uwbc``, the action
    profile's for ``labels.action_uwbc``); fields with no slot there are left out."""
    feature = schema.feature(block.original_key)
    source = feature.parts[block.part or 0].source
    slots = schema.action_uwbc_slots if source == "labels.action_uwbc" else tuple(range(schema.uwbc_dim))
    column = {slot: base + i for i, slot in enumerate(slots)}
    uspec = default_spec()
    ranges = [(f.name, f.start, f.stop) for f in uspec.fields] + [(r.name, r.slot, r.slot + 1) for r in uspec.residuals]
    out: dict[str, dict[str, Any]] = {}
    for name, start, stop in ranges:
        cols = [column[s] for s in range(start, stop) if s in column]
        if cols:  # a field's carried slots are consecutive columns (slots ascend)
            out[name] = {"start": cols[0], "end": cols[-1] + 1, "original_key": block.original_key}
    return out


def _groups(schema: DatasetSchema, block: ModalityBlock) -> dict[str, dict[str, Any]]:
    key = block.original_key
    if not any(f.key == key for f in schema.features):
        return {}
    base, width = _part_range(schema, block)
    if block.groups == "uwbc_fields":
        return _uwbc_field_groups(schema, block, base)
    out: dict[str, dict[str, Any]] = {}
    for name, (start, stop) in block.groups.items():
        out[name] = {"start": base + start, "end": base + stop, "original_key": key}
    offset = max(v["end"] for v in out.values())
    if block.hand_groups is not None and width > offset:
        sides = _hand_sides(schema)
        if sides is None:
            out["hands"] = {"start": offset, "end": width, "original_key": key}
        else:
            for side, (start, stop) in sides.items():
                out[getattr(block.hand_groups, side)] = {
                    "start": offset + start,
                    "end": offset + stop,
                    "original_key": key,
                }
    for name, group in out.items():
        if group["end"] > width:
            raise DatasetError(
                f"{schema.spec.path}: modality group {name} ends at {group['end']}, beyond the "
                f"{width} components of {key}"
            )
    return out


def modality_json(schema: DatasetSchema) -> dict[str, Any]:
    """meta/modality.json (GR00T style): index ranges of state and action groups, plus the joint name mapping."""
    mod = schema.spec.modality
    action: dict[str, Any] = {}
    for block in mod.action:
        action.update(_groups(schema, block))
    return {
        "state": _groups(schema, mod.state),
        "action": action,
        "video": {v.key.removeprefix("observation.images."): {"original_key": v.key} for v in schema.videos},
        "annotation": {"human.task_description": {"original_key": "task_index"}},
    }
