"""model/data/source.py: a training run opens only a pinned version, verifies its file hashes before the first step
(a file changed after publishing is refused, named) and carries the content hash for checkpoints."""

from __future__ import annotations

import json
import os

import pytest

from model.data.source import IntegrityError, RegistryError, VersionNotFoundError, open_pinned, parse_pinned
from tests.model.conftest import TINY_LENGTHS, TINY_NAME, copy_registry
from wbdata.dataset.published import content_hash_of


@pytest.mark.parametrize("ref", [TINY_NAME, f"{TINY_NAME}@latest", f"{TINY_NAME}@1.0", f"{TINY_NAME}@v1.0.0", ""])
def test_an_unpinned_name_is_refused(published, ref):
    with pytest.raises(RegistryError, match="pinned") as info:
        open_pinned(ref, published.root)
    assert "\n" not in str(info.value)


def test_a_bare_name_says_how_to_pin_it():
    with pytest.raises(RegistryError, match=rf"'{TINY_NAME}' is not pinned.*{TINY_NAME}@1.0.0"):
        parse_pinned(TINY_NAME)


def test_a_version_that_does_not_exist_lists_the_published_ones(published):
    with pytest.raises(VersionNotFoundError, match="published model_tiny versions: 1.0.0"):
        open_pinned(f"{TINY_NAME}@9.9.9", published.root)


def test_open_verifies_and_carries_the_content_hash(published):
    source = open_pinned(published.ref, published.root)
    record = json.loads((published.path / "wbdata_version.json").read_text())
    assert source.verified and source.ref == published.ref
    assert source.content_hash == record["content_hash"] == content_hash_of(published.path)
    assert len(source.content_hash) == 64
    assert [e["length"] for e in source.episodes] == list(TINY_LENGTHS)
    assert len({e["data_file"] for e in source.episodes}) == 3  # two episodes per data file
    assert source.target_profile == "amo" and source.profiles == ["amo", "sonic"]


def _tamper_same_size_and_mtime(path):
    """Flip one byte in the middle of ``path``, keeping its size and mtime (only a full hash notices)."""
    st = os.stat(path)
    os.chmod(path, 0o644)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))


def test_a_file_changed_after_publishing_refuses_the_run_naming_it(published, tmp_path):
    root = copy_registry(published, tmp_path / "reg")
    rel = "data/chunk-000/file-001.parquet"
    _tamper_same_size_and_mtime(root / TINY_NAME / "1.0.0" / rel)
    open_pinned(published.ref, root, verify=False)  # the cheap check of every open cannot see it
    with pytest.raises(IntegrityError, match=rf"{rel} was modified after publishing \(sha256 differs\)"):
        open_pinned(published.ref, root)  # the default before training: every hash


def test_a_metadata_file_changed_after_publishing_is_named_too(published, tmp_path):
    root = copy_registry(published, tmp_path / "reg")
    stats = root / TINY_NAME / "1.0.0" / "meta/stats.json"
    os.chmod(stats, 0o644)
    stats.write_text(stats.read_text().replace('"mean"', '"mea_"', 1))
    with pytest.raises(IntegrityError, match="meta/stats.json was modified after publishing"):
        open_pinned(published.ref, root, verify=False)


def test_a_profile_that_is_not_in_the_version_is_refused(published):
    from model.data.source import DatasetError

    source = open_pinned(published.ref, published.root)
    with pytest.raises(DatasetError, match="no profile 'gear_wbc' \\(profiles: amo, sonic\\)"):
        source.profile_mask("gear_wbc")


def test_a_checkpoint_records_the_data_and_refuses_other_data(published, tmp_path):
    from model.data.loader import WamDataset, check_data_record, data_record
    from model.data.source import DatasetError
    from tests.dataset.helpers import episode
    from wbdata.dataset.publishing import publish

    source = open_pinned(published.ref, published.root)
    ds = WamDataset(source, "amo", 8)
    record = data_record(ds)
    assert json.loads(json.dumps(record)) == record  # JSON-able, for the checkpoint's metadata
    assert record["dataset"] == published.ref and record["dataset_content_hash"] == source.content_hash
    assert record["profile"] == "amo" and record["horizon"] == 8 and record["episodes"] == "all"
    assert len(record["state_names"]) == 82 and record["state_names"][0] == "kLeftHipPitch.q"
    check_data_record(record, ds)  # the same data: resumes
    with pytest.raises(DatasetError, match="profile is 'amo' in the checkpoint, 'sonic' now"):
        check_data_record(record, WamDataset(source, "sonic", 8))
    with pytest.raises(DatasetError, match="episodes is 'all' in the checkpoint, \\[0, 1\\] now"):
        check_data_record(record, WamDataset(source, "amo", 8, episodes=[0, 1]))
    other_root = tmp_path / "reg"
    publish(TINY_NAME, "1.0.0", [episode(7, 30)], other_root, parent=None)  # same name and version, other data
    other = WamDataset(open_pinned(published.ref, other_root), "amo", 8)
    with pytest.raises(DatasetError, match="dataset_content_hash is '[0-9a-f]{64}' in the checkpoint"):
        check_data_record(record, other)
