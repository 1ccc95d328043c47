"""Loading robot descriptions: the packaged G1 (:func:`g1`, cached) or a file."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from wbdata.schema import load_yaml, schemas_root

from .contract import parse_description
from .model import G1_DESCRIPTION, RobotDescription


def load_description(path: str | Path | None = None, *, hands: str | None = None) -> RobotDescription:
    """Load and validate a robot description file (default: the packaged G1, ``schemas/robots/unitree_g1.yaml``).

    Args:
        path: a ``wbdata.robot_description`` YAML file; None for the packaged G1.
        hands: name of a hand model in the file's ``hands`` section to compose in (e.g. ``"dex3"``), or None.
    """
    if path is None:
        return g1(hands)
    return parse_description(load_yaml(path), path, hands)


@cache
def g1(hands: str | None = None) -> RobotDescription:
    """The packaged Unitree G1 29-DoF description (cached; the result is immutable). ``hands='dex3'`` adds Dex3."""
    path = schemas_root() / G1_DESCRIPTION
    return parse_description(load_yaml(path), path, hands)
