"""Tampering with a published version is noticed on open (sizes, mtimes, links, extra files: cheap), by list, show,
diff and a child's publish, and by full hashes on verify (the card included); a symlinked registry staging
directory is refused and its target survives."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.dataset.helpers import episodes
from wbdata.dataset.diff import diff_versions
from wbdata.dataset.errors import IntegrityError, RegistryError
from wbdata.dataset.published import CARD_FILE, RECORD_FILE, RECORD_FORMAT
from wbdata.dataset.publishing import publish
from wbdata.dataset.registry import STAGING_DIR, list_versions, open_version

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture()
def registry(tmp_path):
    root = tmp_path / "reg"
    publish("g1", "1.0.0", episodes(2), root)
    publish("g1", "1.1.0", episodes(2), root)
    return root


def _data_file(version_path: Path) -> Path:
    return next(p for p in sorted(version_path.rglob("*.parquet")) if p.parts[-3] == "data")


def _flip_byte(path: Path, *, keep_mtime: bool = False) -> None:
    st = path.stat()
    path.chmod(0o644)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))
    path.chmod(0o444)
    if keep_mtime:
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "wbdata.cli", *map(str, args)], capture_output=True, text=True, cwd=REPO, timeout=300
    )


def test_the_record_lists_every_file_with_size_hash_and_mtime(registry):
    v = open_version("g1@1.1.0", registry, verify=True)
    files = v.record["files"]
    on_disk = {p.relative_to(v.path).as_posix() for p in v.path.rglob("*") if p.is_file()} - {RECORD_FILE}
    assert v.record["format"] == RECORD_FORMAT and set(files) == on_disk and CARD_FILE in files
    assert all(set(e) == {"bytes", "sha256", "mtime_ns"} for e in files.values())
    assert files[CARD_FILE]["bytes"] == (v.path / CARD_FILE).stat().st_size
    # the content hash is of the data only: two versions of the same data have the same hash, different cards
    other = open_version("g1@1.0.0", registry)
    assert other.content_hash == v.content_hash and other.record["files"][CARD_FILE] != files[CARD_FILE]
    assert diff_versions("g1@1.0.0", "g1@1.1.0", registry)["files"]["changed"] == []


@pytest.mark.parametrize("which", ["data", "card"])
def test_a_flipped_byte_is_refused_by_open_diff_show_and_a_child_and_flagged_by_list(registry, which):
    v = open_version("g1@1.1.0", registry)
    target = _data_file(v.path) if which == "data" else v.path / CARD_FILE
    rel = target.relative_to(v.path).as_posix()
    _flip_byte(target)
    with pytest.raises(IntegrityError, match=f"g1@1.1.0: file {rel} was modified after publishing"):
        open_version("g1@1.1.0", registry)
    with pytest.raises(IntegrityError, match=f"file {rel} was modified"):
        diff_versions("g1@1.0.0", "g1@1.1.0", registry)
    with pytest.raises(IntegrityError, match=f"file {rel} was modified"):
        publish("g1", "1.2.0", episodes(1), registry)  # the default parent is the tampered 1.1.0
    with pytest.raises(IntegrityError, match=f"file {rel} was modified"):
        publish("g1", "2.0.0", episodes(1), registry, parent="1.1.0")
    listed = {str(v.ref): v.problem for v in list_versions(registry)}
    assert listed["g1@1.0.0"] is None and f"file {rel} was modified" in listed["g1@1.1.0"]
    open_version("g1@1.0.0", registry, verify=True)  # the untouched version still opens

    shown = _cli("datasets", "show", "g1@1.1.0", "--root", registry)
    assert shown.returncode == 1 and shown.stderr.count("\n") == 1 and f"file {rel} was modified" in shown.stderr
    diffed = _cli("datasets", "diff", "g1@1.0.0", "g1@1.1.0", "--root", registry)
    assert diffed.returncode == 1 and "same content" not in diffed.stdout and "was modified" in diffed.stderr
    listed_cli = _cli("datasets", "list", "--root", registry)
    assert listed_cli.returncode == 1 and "MODIFIED" in listed_cli.stdout and "g1@1.0.0" in listed_cli.stdout
    assert "was modified" in listed_cli.stderr and "Traceback" not in listed_cli.stderr
    as_json = [json.loads(line) for line in _cli("datasets", "list", "--root", registry, "--json").stdout.splitlines()]
    assert [bool(row["problem"]) for row in as_json] == [False, True]


def test_a_flip_that_restores_the_mtime_is_caught_by_verify(registry):
    """The cheap check trusts an unchanged (size, mtime_ns); the full hashes (verify=True, trainers) do not."""
    v = open_version("g1@1.1.0", registry)
    _flip_byte(v.path / CARD_FILE, keep_mtime=True)
    open_version("g1@1.1.0", registry)
    with pytest.raises(IntegrityError, match=f"file {CARD_FILE} was modified"):
        open_version("g1@1.1.0", registry, verify=True)


def test_links_and_extra_files_inside_a_version_are_refused(registry, tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "file-000.parquet").write_bytes(b"not yours")
    v = open_version("g1@1.1.0", registry)
    (v.path / "data" / "chunk-999").symlink_to(outside, target_is_directory=True)
    with pytest.raises(IntegrityError, match=r"data/chunk-999 is a symbolic link .*regular files"):
        open_version("g1@1.1.0", registry)
    with pytest.raises(IntegrityError, match="data/chunk-999 is a symbolic link"):
        open_version("g1@1.1.0", registry, verify=True)
    (v.path / "data" / "chunk-999").unlink()
    (v.path / "meta" / "extra.json").write_text("{}")
    with pytest.raises(IntegrityError, match="file meta/extra.json was added after publishing"):
        open_version("g1@1.1.0", registry)
    (v.path / "meta" / "extra.json").unlink()
    data = _data_file(v.path)
    data.unlink()
    with pytest.raises(IntegrityError, match="is missing"):
        open_version("g1@1.1.0", registry)


def test_a_symlinked_version_directory_is_refused(registry, tmp_path):
    moved = tmp_path / "elsewhere"
    (registry / "g1" / "1.1.0").rename(moved)
    (registry / "g1" / "1.1.0").symlink_to(moved, target_is_directory=True)
    with pytest.raises(IntegrityError, match="1.1.0 is a symbolic link"):
        open_version("g1@1.1.0", registry)
    assert "symbolic link" in {str(v.ref): v.problem for v in list_versions(registry)}["g1@1.1.0"]


def test_format_1_records_stay_readable(registry):
    """A version published before record format 2: no card entry, no mtimes: sizes checked on open, hashes on
    verify, the card unchecked."""
    v = open_version("g1@1.1.0", registry)
    record = json.loads((v.path / RECORD_FILE).read_text())
    record["format"] = "wbdata.dataset_version/1"
    record["files"] = {
        rel: {"bytes": e["bytes"], "sha256": e["sha256"]} for rel, e in record["files"].items() if rel != CARD_FILE
    }
    (v.path / RECORD_FILE).chmod(0o644)
    (v.path / RECORD_FILE).write_text(json.dumps(record))
    _flip_byte(v.path / CARD_FILE)
    assert open_version("g1@1.1.0", registry, verify=True).content_hash == v.content_hash
    _flip_byte(_data_file(v.path))
    open_version("g1@1.1.0", registry)  # same size, no mtime recorded: only verify hashes
    with pytest.raises(IntegrityError, match="was modified"):
        open_version("g1@1.1.0", registry, verify=True)


def test_a_symlinked_registry_staging_is_refused_and_its_target_survives(tmp_path):
    root = tmp_path / "reg"
    publish("g1", "1.0.0", episodes(1), root)
    outside = tmp_path / "outside"
    (outside / "sub").mkdir(parents=True)
    (outside / "keep.txt").write_text("mine")
    (outside / "keep.txt").chmod(0o444)
    (outside / "sub" / "deep.txt").write_text("also mine")
    (root / STAGING_DIR).rmdir()
    (root / STAGING_DIR).symlink_to(outside, target_is_directory=True)
    with pytest.raises(RegistryError, match=r"\.staging is a symbolic link"):
        publish("g1", "1.1.0", episodes(1), root)
    assert (outside / "keep.txt").read_text() == "mine" and (outside / "sub" / "deep.txt").is_file()
    assert oct((outside / "keep.txt").stat().st_mode & 0o777) == "0o444"  # not made writable
    assert [str(v.ref) for v in list_versions(root)] == ["g1@1.0.0"]
    # a symlinked dataset-name directory is never renamed into either
    (root / STAGING_DIR).unlink()
    (root / "g2").symlink_to(outside, target_is_directory=True)
    with pytest.raises(RegistryError, match="g2 is a symbolic link"):
        publish("g2", "1.0.0", episodes(1), root)
    assert sorted(p.name for p in outside.iterdir()) == ["keep.txt", "sub"]
