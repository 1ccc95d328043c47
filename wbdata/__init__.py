"""wbdata: human whole-body motion captures -> G1 retargets, UWBC labels, versioned LeRobot datasets.

Conventions everywhere (see ``../shared/docs/UWBC_SPEC.md``): right-handed Z-up world, metres, radians,
seconds; quaternions are wxyz in every public type and file; robot joints in Unitree SDK order.
"""

__version__ = "0.1.0"

# The public API (wbdata/api.py), re-exported lazily so that ``import wbdata`` stays cheap (no numpy/placo). Its
# ``retarget`` and ``qa`` are not re-exported here: ``wbdata.retarget`` and ``wbdata.qa`` are subpackages, and the
# import system binds a subpackage over a package attribute of the same name as soon as it is imported, so such a
# re-export would silently change meaning. Use ``from wbdata import api`` (``api.retarget``, ``api.qa``).
_API = ("RetargetResult", "label", "open_version", "publish", "read_capture", "segment_output")
__all__ = ["__version__", *_API]


def __getattr__(name: str) -> object:
    """PEP 562 hook: the API names, imported on first use."""
    if name in _API:
        from wbdata import api

        return getattr(api, name)
    raise AttributeError(f"module 'wbdata' has no attribute {name!r}")
