"""References to dataset versions: ``NAME@X.Y.Z``, the name and version rules, and the Hub tag of a version.

Hub tags: a version is tagged ``data-X.Y.Z`` on the Hub. LeRobot parses any ref that reads as a version number (v3.0,
1.2.0, v1.2) as a *codebase* version and picks revisions by it; ``data-1.2.0`` is not a valid PEP 440 version, so
LeRobot never mistakes it for one. Trainers pin ``revision="data-X.Y.Z"``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from wbdata.dataset.errors import RegistryError

HUB_TAG_PREFIX = "data-"
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")
VERSION_RE = re.compile(r"^(0|[1-9][0-9]*)\.(0|[1-9][0-9]*)\.(0|[1-9][0-9]*)$")


class _Latest:
    def __repr__(self) -> str:
        return "LATEST"


#: ``publish(parent=LATEST)`` (the default): the parent is the newest published version of the same name, if any.
LATEST: Any = _Latest()


@dataclass(frozen=True, order=True)
class VersionRef:
    """``NAME@X.Y.Z``."""

    name: str
    version: str

    @property
    def key(self) -> tuple[str, tuple[int, int, int]]:
        return self.name, version_tuple(self.version)

    def __str__(self) -> str:
        return f"{self.name}@{self.version}"

    @classmethod
    def parse(cls, text: str, default_name: str | None = None) -> VersionRef:
        """Parse ``NAME@X.Y.Z`` (or ``X.Y.Z`` when ``default_name`` is given).

        Raises:
            RegistryError: malformed name or version.
        """
        name, sep, version = str(text).partition("@")
        if not sep:
            if default_name is None:
                raise RegistryError(f"'{text}': expected NAME@X.Y.Z (e.g. g1_walks@1.0.0)")
            name, version = default_name, text
        check_name(name)
        check_version(version)
        return cls(name, version)


def check_name(name: str) -> str:
    if not isinstance(name, str) or not NAME_RE.fullmatch(name):
        raise RegistryError(
            f"dataset name {name!r}: use letters, digits, '_', '-', '.' (starting with a letter or "
            "digit, at most 100 characters)"
        )
    return name


def check_version(version: str) -> str:
    if not isinstance(version, str) or not VERSION_RE.fullmatch(version):
        raise RegistryError(
            f"version {version!r}: expected X.Y.Z (three non-negative integers, e.g. 1.2.0); "
            "no 'v' prefix (LeRobot reads v-prefixed refs as codebase versions)"
        )
    return version


def version_tuple(version: str) -> tuple[int, int, int]:
    major, minor, patch = check_version(version).split(".")
    return int(major), int(minor), int(patch)


def hub_tag(version: str) -> str:
    """The Hub tag of a data version: ``data-X.Y.Z`` (never parsed by LeRobot as a codebase version)."""
    return HUB_TAG_PREFIX + check_version(version)
