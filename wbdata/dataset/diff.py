"""What changed from one published dataset version to another (``wbdata datasets diff``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from wbdata.dataset.metadata import DEFAULT_FEATURES, LINEAGE_PATH
from wbdata.dataset.published import PublishedVersion, data_files
from wbdata.dataset.refs import VersionRef
from wbdata.dataset.registry import open_version


def _lineage_episodes(version: PublishedVersion) -> dict[str, dict[str, Any]]:
    data = json.loads((version.path / LINEAGE_PATH).read_text())
    return {e["episode_id"]: e for e in data["episodes"]}


def diff_versions(a: str | VersionRef, b: str | VersionRef, root: str | Path) -> dict[str, Any]:
    """What changed from version ``a`` to ``b``: counts, features, tasks, episodes (by episode_id and per-episode
    content hash), stats means, files and dataset-level lineage. JSON-able."""
    va, vb = open_version(a, root), open_version(b, root)
    ra, rb = va.reader(), vb.reader()
    fa, fb = ra.features, rb.features
    changed_features = {}
    for key in sorted(set(fa) & set(fb)):
        if fa[key] != fb[key]:
            changed_features[key] = {
                "a": {k: fa[key].get(k) for k in ("dtype", "shape", "names")},
                "b": {k: fb[key].get(k) for k in ("dtype", "shape", "names")},
            }
    ea, eb = _lineage_episodes(va), _lineage_episodes(vb)
    common = sorted(set(ea) & set(eb))
    stats = {}
    for key in sorted(set(fa) & set(fb)):
        if key in DEFAULT_FEATURES or fa[key].get("shape") != fb[key].get("shape"):
            continue
        ma, mb = ra.stats.get(key, {}).get("mean"), rb.stats.get(key, {}).get("mean")
        if ma is not None and mb is not None:
            delta = max(abs(x - y) for x, y in zip(ma, mb))
            if delta > 0:
                stats[key] = {"max_abs_mean_change": delta}
    files_a, files_b = data_files(va.record["files"]), data_files(vb.record["files"])
    lin_a = json.loads((va.path / LINEAGE_PATH).read_text())["dataset"]
    lin_b = json.loads((vb.path / LINEAGE_PATH).read_text())["dataset"]
    return {
        "a": str(va.ref),
        "b": str(vb.ref),
        "content_hash": {"a": va.content_hash, "b": vb.content_hash},
        "same_content": va.content_hash == vb.content_hash,
        "b_parent": vb.parent,
        "counts": {k: {"a": va.record[k], "b": vb.record[k]} for k in ("episodes", "frames")}
        | {"tasks": {"a": len(ra.tasks), "b": len(rb.tasks)}},
        "info": {
            k: {"a": ra.info.get(k), "b": rb.info.get(k)}
            for k in ("codebase_version", "fps", "robot_type")
            if ra.info.get(k) != rb.info.get(k)
        },
        "features": {
            "added": sorted(set(fb) - set(fa)),
            "removed": sorted(set(fa) - set(fb)),
            "changed": changed_features,
        },
        "tasks": {"added": sorted(set(rb.tasks) - set(ra.tasks)), "removed": sorted(set(ra.tasks) - set(rb.tasks))},
        "episodes": {
            "added": sorted(set(eb) - set(ea)),
            "removed": sorted(set(ea) - set(eb)),
            "changed": [
                i
                for i in common
                if ea[i]["content_sha256"] != eb[i]["content_sha256"] or ea[i]["task"] != eb[i]["task"]
            ],
            "unchanged": sum(
                ea[i]["content_sha256"] == eb[i]["content_sha256"] and ea[i]["task"] == eb[i]["task"] for i in common
            ),
        },
        "stats": stats,
        "files": {
            "added": sorted(set(files_b) - set(files_a)),
            "removed": sorted(set(files_a) - set(files_b)),
            "changed": sorted(k for k in set(files_a) & set(files_b) if files_a[k]["sha256"] != files_b[k]["sha256"]),
        },
        "lineage": {
            k: {"a": lin_a.get(k), "b": lin_b.get(k)}
            for k in sorted(set(lin_a) | set(lin_b))
            if lin_a.get(k) != lin_b.get(k)
        },
    }
