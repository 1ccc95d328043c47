"""Loading hand models: a packaged one by name (:func:`hand_model`, cached) or a file."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from wbdata.errors import SchemaError
from wbdata.schema import load_yaml, schemas_root

from .contract import parse_hand_model
from .model import HANDS_DIR, HandModel


def load_hand_model(path: str | Path) -> HandModel:
    """Load and validate a hand model file (any path; its ``name`` must equal the file stem)."""
    path = Path(path)
    return parse_hand_model(load_yaml(path), path, expected_name=path.stem)


def hand_model_names() -> tuple[str, ...]:
    """Ids of the packaged hand models (``schemas/hands/*.yaml``), sorted."""
    return tuple(sorted(p.stem for p in (schemas_root() / HANDS_DIR).glob("*.yaml")))


@cache
def hand_model(name: str) -> HandModel:
    """The packaged hand model ``name`` (cached; immutable). Raises SchemaError listing the known ids."""
    path = schemas_root() / HANDS_DIR / f"{name}.yaml"
    if not path.is_file():
        raise SchemaError(path, "<file>", f"no hand model '{name}'; available: {list(hand_model_names())}")
    return load_hand_model(path)
