"""Errors of the UWBC labeller (subclasses of :class:`wbdata.errors.WbdataError`, so the CLI prints them as one
line)."""

from __future__ import annotations

from wbdata.errors import WbdataError


class LabelError(WbdataError):
    """A motion cannot be labelled as asked: missing hand data, a hand model that does not match, bad arrays."""
