"""Pushing a published dataset version to the Hugging Face Hub, tagged ``data-X.Y.Z`` (:mod:`wbdata.dataset.refs`)."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any

from huggingface_hub import HfApi
from huggingface_hub.utils import RevisionNotFoundError

from wbdata.dataset.errors import RegistryError
from wbdata.dataset.refs import VersionRef, hub_tag
from wbdata.dataset.registry import open_version


def push_to_hub(
    ref: str | VersionRef, root: str | Path, repo_id: str, *, private: bool | None = None, token: str | None = None
) -> dict[str, Any]:
    """Upload a published version to the Hugging Face Hub dataset repo ``repo_id`` and tag it ``data-X.Y.Z``.

    The commit also moves the ``v3.0`` tag (as ``LeRobotDataset.push_to_hub`` does), so a plain
    ``LeRobotDataset(repo_id)`` resolves; trainers should pin ``revision="data-X.Y.Z"``. Needs network access; never called by the tests.

    Raises:
        RegistryError: the tag exists on the Hub already, or the upload failed.
    """
    version = open_version(ref, root, verify=True)
    api = HfApi(token=token)
    tag = hub_tag(version.version)
    try:
        api.create_repo(repo_id=repo_id, repo_type="dataset", private=private, exist_ok=True)
        refs = api.list_repo_refs(repo_id, repo_type="dataset")
        if any(t.name == tag for t in refs.tags):
            raise RegistryError(f"{repo_id} already has tag {tag}: Hub tags of published versions are immutable")
        commit = api.upload_folder(
            repo_id=repo_id,
            repo_type="dataset",
            folder_path=str(version.path),
            commit_message=f"{version.ref} (content {version.content_hash[:12]})",
        )
        api.create_tag(repo_id, tag=tag, revision=commit.oid, repo_type="dataset")
        with contextlib.suppress(RevisionNotFoundError):
            api.delete_tag(repo_id, tag="v3.0", repo_type="dataset")
        api.create_tag(repo_id, tag="v3.0", revision=commit.oid, repo_type="dataset")
    except (OSError, ValueError) as exc:  # HTTP errors of huggingface_hub are OSErrors
        raise RegistryError(f"pushing {version.ref} to {repo_id} failed: {exc}") from None
    return {"repo_id": repo_id, "tag": tag, "commit": commit.oid, "ref": str(version.ref)}
