"""How each feature component's statistics are computed and whether a trainer should normalise it.

The contract ``schemas/dataset/normalization.yaml`` (:class:`Normalization`): per value type whether to normalise
(and why), and the identity statistics of components that must not be normalised. The plans (:class:`ColumnPlan`):
per feature of a dataset, its validity feature and the value type of each component (UWBC slots typed by the
residual registry of the slot table).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pydantic

from wbdata.dataset.errors import DatasetError
from wbdata.schema import Contract, load_contract
from wbdata.uwbc.spec import UwbcSpec, default_spec

NORMALIZATION_FILE = "dataset/normalization.yaml"
NORMALIZATION_KIND = "wbdata.dataset_normalization"
#: Value types of a feature component (``unassigned``: a residual slot without a registered field).
ValueType = Literal["continuous", "binary", "categorical", "unassigned"]
BINARY_CODES: Mapping[str, int] = {"0": 0, "1": 1}


class Decision(Contract):
    """Whether to normalise, and why (recorded per slot in meta/uwbc.json)."""

    normalize: bool
    reason: Annotated[str, pydantic.StringConstraints(min_length=1)]


class Types(Contract):
    continuous: Decision
    binary: Decision
    categorical: Decision
    unassigned: Decision


class Identity(Contract):
    """The statistics published for a component that must not be normalised (LeRobot's normalisation then leaves
    it unchanged): mean, std, min, max and the quantiles below, at and above the median."""

    mean: float
    std: Annotated[float, pydantic.Field(gt=0)]
    min: float
    max: float
    below_median: float
    median: float
    above_median: float

    @pydantic.model_validator(mode="after")
    def _max_above_min(self) -> Identity:
        if not self.max > self.min:
            raise ValueError("max must be > min (normalising divides by max - min)")
        return self


class Normalization(Contract):
    """``schemas/dataset/normalization.yaml``: per value type whether to normalise (and why), identity stats.

    Attributes:
        types: value type -> :class:`Decision`.
        no_valid_frame: the decision for a component without a valid frame.
        identity: the identity statistics.
    """

    types: Types
    no_valid_frame: Decision
    identity: Identity

    def decision(self, value_type: str) -> Decision:
        return getattr(self.types, value_type)

    def identity_stats(
        self, width: int, quantiles: Sequence[float], quantile_keys: Sequence[str]
    ) -> dict[str, np.ndarray]:
        """stat -> (width,) float64 identity values (no ``count``)."""
        ident = self.identity
        out = {k: np.full(width, float(getattr(ident, k))) for k in ("min", "max", "mean", "std")}
        for q, key in zip(quantiles, quantile_keys):
            side = "median" if q == 0.5 else ("below_median" if q < 0.5 else "above_median")
            out[key] = np.full(width, float(getattr(ident, side)))
        return out


def load_normalization(path: str | Path | None = None) -> Normalization:
    """The normalisation contract (default: the packaged ``schemas/dataset/normalization.yaml``, cached)."""
    if path is None:
        return _default_normalization()
    return load_contract(Normalization, path, kind=NORMALIZATION_KIND)


@lru_cache(maxsize=1)
def _default_normalization() -> Normalization:
    return load_contract(Normalization, NORMALIZATION_FILE, kind=NORMALIZATION_KIND)


@dataclass(frozen=True)
class ColumnPlan:
    """How one feature's statistics are computed.

    Attributes:
        key: the feature.
        valid_key: the bool feature whose True entries select the frames used (None: every frame).
        types: (k,) value type per component (:data:`ValueType`).
        codes: (k,) label -> code for binary / categorical components, None for the others.
    """

    key: str
    valid_key: str | None
    types: tuple[str, ...]
    codes: tuple[Mapping[str, int] | None, ...]

    def normalize(self, contract: Normalization) -> np.ndarray:
        """(k,) bool: the components a trainer should normalise (by type; ignores valid counts)."""
        return np.array([contract.decision(t).normalize for t in self.types], dtype=bool)

    @property
    def code_components(self) -> tuple[int, ...]:
        return tuple(i for i, c in enumerate(self.codes) if c is not None)


def uwbc_slot_types(uspec: UwbcSpec) -> tuple[tuple[str, Mapping[str, int] | None], ...]:
    """(dim,) (type, codes) of each UWBC slot of a :class:`wbdata.uwbc.spec.UwbcSpec`: shared-field slots are
    continuous; residual slots take the registry's type (binary codes ``{"0": 0, "1": 1}``); unregistered residual
    slots are ``unassigned``."""
    out: list[tuple[str, Mapping[str, int] | None]] = []
    for slot in range(uspec.dim):
        if slot < uspec.residual_start:
            out.append(("continuous", None))
            continue
        entry = uspec.residual_at(slot)
        if entry is None:
            out.append(("unassigned", None))
        elif entry.type == "binary":
            out.append(("binary", BINARY_CODES))
        elif entry.type == "categorical":
            out.append(("categorical", dict(entry.codes)))
        else:
            out.append(("continuous", None))
    return tuple(out)


def column_plans(
    schema: Any, uwbc_types: Sequence[tuple[str, Mapping[str, int] | None]] | None, residual_start: int = 0
) -> dict[str, ColumnPlan]:
    """The plan of every feature of a :class:`~wbdata.dataset.columns.DatasetSchema` that has a validity feature
    or typed (UWBC) components; features without a plan get plain LeRobot statistics.

    Args:
        uwbc_types: :func:`uwbc_slot_types` of the slot table (None: UWBC slots are continuous). They type the
            ``labels.uwbc`` parts slot by slot (``labels.action_uwbc``: the slots ``action`` carries), and the ``labels.profile_residuals`` parts (every profile's
            residual slots ``[residual_start, dim)``, profile after profile).
        residual_start: the slot table's first residual slot.

    Raises:
        DatasetError: a feature's ``valid`` feature is not in the dataset or has another width (not 1, not k).
    """
    by_key = {f.key: f for f in schema.features}
    plans: dict[str, ColumnPlan] = {}
    for feat in schema.features:
        valid = feat.definition.valid
        if valid is not None:
            target = by_key.get(valid)
            if target is None:
                raise DatasetError(
                    f"{schema.spec.path}: features[{feat.key}].valid: {valid} is not in this dataset "
                    f"(features: {', '.join(by_key)})"
                )
            if target.width not in (1, feat.width):
                raise DatasetError(
                    f"{schema.spec.path}: features[{feat.key}].valid: {valid} has {target.width} "
                    f"components, expected 1 (per frame) or {feat.width} (per component)"
                )
        types: list[str] = []
        codes: list[Mapping[str, int] | None] = []
        residual_types = tuple(uwbc_types or ())[residual_start:]
        for part, width in zip(feat.parts, feat.widths):
            if part.source == "labels.uwbc" and uwbc_types is not None and len(uwbc_types) == width:
                types += [t for t, _ in uwbc_types]
                codes += [c for _, c in uwbc_types]
            elif part.source == "labels.action_uwbc" and uwbc_types is not None:  # the slots action carries
                slots = getattr(schema, "action_uwbc_slots", ()) or tuple(range(width))
                types += [uwbc_types[i][0] for i in slots]
                codes += [uwbc_types[i][1] for i in slots]
            elif (
                part.source == "labels.profile_residuals" and residual_types and width % len(residual_types) == 0
            ):  # <profile>.<residual slot>, profile after profile
                types += [t for t, _ in residual_types] * (width // len(residual_types))
                codes += [c for _, c in residual_types] * (width // len(residual_types))
            else:
                types += ["continuous"] * width
                codes += [None] * width
        if valid is not None or any(t != "continuous" for t in types):
            plans[feat.key] = ColumnPlan(feat.key, valid, tuple(types), tuple(codes))
    return plans


def dataset_column_plans(schema: Any) -> dict[str, ColumnPlan]:
    """:func:`column_plans` with the packaged UWBC slot table's types."""
    uspec = default_spec()
    return column_plans(schema, uwbc_slot_types(uspec), uspec.residual_start)
