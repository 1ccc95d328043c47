"""Errors of the robot-view renderer."""

from __future__ import annotations

from wbdata.errors import WbdataError


class RenderError(WbdataError):
    """A render request cannot be carried out: an unknown camera, a bad size, an object track that does not fit."""


class RenderBackendError(RenderError):
    """No offscreen OpenGL platform is usable in this process (names what to install or which variable to fix)."""
