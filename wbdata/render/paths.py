"""Where a rig or scene file comes from: a packaged name, a path relative to ``schemas/``, or any path."""

from __future__ import annotations

from pathlib import Path

from wbdata.schema import schemas_root


def contract_path(ref: str | Path | None, folder: str, default: str) -> Path:
    """The file a rig/scene reference names (absolute).

    Args:
        ref: None (the packaged ``default``); a bare name without a suffix or a directory (``g1_d435i``: the
            packaged ``schemas/<folder>/<name>.yaml``); an absolute path; or a path relative to ``schemas/``.
        folder: the packaged files' folder under ``schemas/`` (``render/rigs``).
        default: the packaged default, relative to ``schemas/``.
    """
    if ref is None:
        return schemas_root() / default
    path = Path(ref)
    if path.is_absolute():
        return path
    if len(path.parts) == 1 and not path.suffix:
        return schemas_root() / folder / f"{path.name}.yaml"
    return schemas_root() / path
