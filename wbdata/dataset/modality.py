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


def _groups(schema: DatasetSchema, block: ModalityBlock) -> dict[str, dict[str, Any]]:
    key = block.original_key
    if not any(f.key == key for f in schema.features):
        return {}
    out: dict[str, dict[str, Any]] = {}
    if block.groups == "uwbc_fields":
        uspec = default_spec()
        for f in uspec.fields:
            out[f.name] = {"start": f.start, "end": f.stop, "original_key": key}
        for r in uspec.residuals:
            out[r.name] = {"start": r.slot, "end": r.slot + 1, "original_key": key}
        return out
    for name, (start, stop) in block.groups.items():
        out[name] = {"start": start, "end": stop, "original_key": key}
    offset = max(v["end"] for v in out.values())
    width = schema.feature(key).width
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
