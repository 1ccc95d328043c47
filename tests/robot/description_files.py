"""The packaged G1 description as text and parsed YAML, for the description tests to change."""

from __future__ import annotations

import copy
from functools import lru_cache

import yaml

from wbdata.robot.description import G1_DESCRIPTION
from wbdata.schema import schemas_root


@lru_cache(maxsize=1)
def raw_text() -> str:
    return (schemas_root() / G1_DESCRIPTION).read_text(encoding="utf-8")


@lru_cache(maxsize=1)
def _raw() -> dict:
    return yaml.safe_load(raw_text())


def raw() -> dict:
    """A fresh, mutable copy of the packaged YAML mapping."""
    return copy.deepcopy(_raw())


def entry(items: list, name: str) -> dict:
    return next(item for item in items if item["name"] == name)
