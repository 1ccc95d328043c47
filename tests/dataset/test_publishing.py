"""Publishing versions: atomic publish, immutability, parents, content hashes, pinned opening, a failed publish."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.dataset.helpers import episode, episodes
from wbdata.dataset.errors import (
    DatasetError,
    IntegrityError,
    RegistryError,
    VersionExistsError,
    VersionNotFoundError,
)
from wbdata.dataset.published import RECORD_FILE, content_hash_of
from wbdata.dataset.publishing import publish
from wbdata.dataset.registry import STAGING_DIR, list_versions, open_version


def test_publish_open_and_read(tmp_path):
    eps = episodes(3)
    v = publish("g1", "1.0.0", eps, tmp_path / "reg")
    assert v.path == tmp_path / "reg" / "g1" / "1.0.0" and v.parent is None
    assert v.record["episodes"] == 3 and v.record["frames"] == sum(e.num_frames for e in eps)
    assert v.content_hash == content_hash_of(v.path)
    opened = open_version("g1@1.0.0", tmp_path / "reg", verify=True)
    assert opened.record == v.record
    data = opened.reader().episode(1)
    np.testing.assert_array_equal(data["action.uwbc"], eps[1].labels.uwbc)
    assert (v.path / "README.md").is_file() and (v.path / RECORD_FILE).is_file()
    assert all(oct(p.stat().st_mode & 0o777) == "0o444" for p in v.path.rglob("*") if p.is_file())
    assert not any((tmp_path / "reg" / STAGING_DIR).iterdir())


def test_published_versions_are_immutable(tmp_path):
    root = tmp_path / "reg"
    first = publish("g1", "1.0.0", episodes(2), root)
    with pytest.raises(VersionExistsError, match="g1@1.0.0 is published already.*immutable"):
        publish("g1", "1.0.0", episodes(4), root)
    again = open_version("g1@1.0.0", root, verify=True)
    assert again.content_hash == first.content_hash and again.record["episodes"] == 2


def test_parents(tmp_path):
    root = tmp_path / "reg"
    publish("g1", "1.0.0", episodes(2), root)
    v11 = publish("g1", "1.1.0", episodes(3), root)
    assert v11.parent == "g1@1.0.0"  # default: the newest of the same name
    v20 = publish("g1", "2.0.0", episodes(3), root, parent="1.0.0")
    assert v20.parent == "g1@1.0.0"
    other = publish("g1_small", "0.1.0", episodes(1), root, parent="g1@2.0.0")
    assert other.parent == "g1@2.0.0"
    assert publish("g1_fresh", "1.0.0", episodes(1), root, parent=None).parent is None
    with pytest.raises(RegistryError, match="newer than its parent g1@2.0.0"):
        publish("g1", "1.5.0", episodes(1), root)
    with pytest.raises(VersionNotFoundError, match=r"no version g1@9.9.9.*published g1 versions: 1.0.0, 1.1.0, 2.0.0"):
        publish("g1", "3.0.0", episodes(1), root, parent="9.9.9")
    assert [str(v.ref) for v in list_versions(root)] == [
        "g1@1.0.0",
        "g1@1.1.0",
        "g1@2.0.0",
        "g1_fresh@1.0.0",
        "g1_small@0.1.0",
    ]
    assert [v.version for v in list_versions(root, "g1")] == ["1.0.0", "1.1.0", "2.0.0"]


def test_versions_sort_numerically(tmp_path):
    root = tmp_path / "reg"
    for version in ("1.2.0", "1.10.0", "1.9.3"):
        publish("g1", version, episodes(1), root, parent=None)
    assert [v.version for v in list_versions(root, "g1")] == ["1.2.0", "1.9.3", "1.10.0"]


def test_content_hash_is_stable_and_content_addressed(tmp_path):
    root = tmp_path / "reg"
    a = publish("g1", "1.0.0", episodes(3), root)
    b = publish("g1", "1.0.1", episodes(3), root)
    c = publish("g1_copy", "1.0.0", episodes(3), tmp_path / "other_root")
    assert a.content_hash == b.content_hash == c.content_hash  # not the name, version, parent or time
    changed = episodes(3)
    changed[1] = dataclasses.replace(changed[1], task="a different instruction")
    d = publish("g1", "1.0.2", changed, root)
    assert d.content_hash != a.content_hash


def test_a_failed_publish_leaves_nothing_visible(tmp_path):
    root = tmp_path / "reg"
    good = publish("g1", "1.0.0", episodes(2), root)
    bad = [episode(0), episode(1), episode(2, fps=30.0)]
    with pytest.raises(DatasetError, match="capture0002/0"):
        publish("g1", "1.1.0", iter(bad), root)
    assert [v.version for v in list_versions(root)] == ["1.0.0"]
    assert not (root / "g1" / "1.1.0").exists() and not any((root / STAGING_DIR).iterdir())
    open_version("g1@1.0.0", root, verify=True)
    assert publish("g1", "1.1.0", episodes(2), root).parent == str(good.ref)


def test_verify_detects_changed_files(tmp_path):
    v = publish("g1", "1.0.0", episodes(2), tmp_path / "reg")
    info = v.path / "meta" / "info.json"
    info.chmod(0o644)
    info.write_text(info.read_text().replace('"fps": 50', '"fps": 51'))
    with pytest.raises(IntegrityError, match="meta/info.json was modified after publishing"):
        open_version("g1@1.0.0", tmp_path / "reg", verify=True)
    (v.path / "data" / "extra.parquet").write_bytes(b"")
    with pytest.raises(IntegrityError, match="data/extra.parquet was added"):
        v.verify()
